"""Scenario registry: named, runnable studies reachable from Python and the CLI.

A scenario is a function ``fn(params, *, progress: bool) -> Result`` registered with::

    @register("paper-ideal", TableI, "Table I / Fig. 5: ideal-case position control")
    def paper_ideal(params: TableI, *, progress: bool = False) -> Result: ...

``run_scenario(name, **overrides)`` validates the overrides against the scenario's parameter class
and runs it. Scenario modules are imported lazily by name (see ``_MODULES``) so that importing
``usr_rs`` stays cheap.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from usr_rs.params.base import Params
from usr_rs.results import Result

# scenario name -> module that registers it
_MODULES: dict[str, str] = {
    "paper-ideal": "usr_rs.scenarios.paper_ideal",
    "cylinder-re100": "usr_rs.scenarios.cylinder",
    "paper-hifi": "usr_rs.scenarios.paper_hifi",
    "paper-hifi-weak-current": "usr_rs.scenarios.paper_hifi",
    "toy-upas": "usr_rs.sweep.toy",
    "wake-station-keeping": "usr_rs.scenarios.wake",
}


@dataclass(frozen=True)
class Scenario:
    """A registered scenario: its name, parameter class, description and runner."""

    name: str
    params_cls: type[Params]
    description: str
    fn: Callable[..., Result]


_REGISTRY: dict[str, Scenario] = {}


def register(
    name: str, params_cls: type[Params], description: str
) -> Callable[[Callable[..., Result]], Callable[..., Result]]:
    """Decorator registering a scenario function under ``name``."""

    def deco(fn: Callable[..., Result]) -> Callable[..., Result]:
        _REGISTRY[name] = Scenario(name, params_cls, description, fn)
        return fn

    return deco


def available() -> list[str]:
    """Names of scenarios whose module is present in this installation."""
    names = []
    for name, mod in _MODULES.items():
        if importlib.util.find_spec(mod) is not None:
            names.append(name)
    return names


def get(name: str) -> Scenario:
    """The scenario registered as ``name``; ``ValueError`` listing the valid names otherwise."""
    if name not in _REGISTRY:
        mod = _MODULES.get(name)
        if mod is None or importlib.util.find_spec(mod) is None:
            raise ValueError(f"unknown scenario {name!r}; available: {', '.join(available())}")
        importlib.import_module(mod)
    return _REGISTRY[name]


def make_params(name: str, overrides: dict[str, Any] | None = None, sets: list[str] | None = None):
    """Default parameters of scenario ``name`` with keyword overrides and ``key=value`` strings."""
    sc = get(name)
    p = sc.params_cls()
    if sets:
        p = p.with_overrides(sets)
    if overrides:
        p = p.replace(**overrides)
    return p


def run_scenario(
    name: str,
    *,
    params: Params | None = None,
    progress: bool = False,
    **overrides: Any,
) -> Result:
    """Run scenario ``name`` with its defaults, ``params`` if given, and keyword overrides.

    Example::

        import usr_rs
        res = usr_rs.run_scenario("paper-ideal", duration=60.0)
        res.metrics, res["px"]
    """
    sc = get(name)
    if params is None:
        params = sc.params_cls()
    elif not isinstance(params, sc.params_cls):
        raise TypeError(f"params for {name!r} must be {sc.params_cls.__name__}, got {type(params).__name__}")
    if overrides:
        params = params.replace(**overrides)
    return sc.fn(params, progress=progress)
