"""Scenario registry: named, runnable studies reachable from Python and the CLI.

A scenario is a function ``fn(params, *, progress: bool) -> Result`` registered with::

    @register("paper-ideal", TableI, "Table I / Fig. 5: ideal-case position control")
    def paper_ideal(params: TableI, *, progress: bool = False) -> Result: ...

``run_scenario(name, **overrides)`` validates the overrides against the scenario's parameter class
and runs it.

:data:`SCENARIOS` is the one table of scenario names: name → the module that registers it. Modules
are imported lazily, on the first :func:`get` of one of their names, so that importing ``usr_rs``
stays cheap; :func:`register` refuses a name that is not in the table. :data:`ALIASES` maps old
names to current ones.

Capabilities (read by the CLI, never guessed from the function's signature):

- ``writes_out_dir``: the function takes ``out_dir=`` and writes files there itself while running
  (checkpoints, field dumps, animation frames); otherwise it is called without ``out_dir`` and only
  the :class:`~usr_rs.results.Result` is saved.
- ``resumable``: the function takes ``resume=True`` and continues from ``out_dir/checkpoint.npz``
  (implies ``writes_out_dir``).
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from usr_rs.params.base import Params
from usr_rs.results import Result

#: The scenario names, each once: name -> module that registers it.
SCENARIOS: dict[str, str] = {
    "paper-ideal": "usr_rs.scenarios.paper_ideal",
    "cylinder-re100": "usr_rs.scenarios.cylinder",
    "paper-hifi": "usr_rs.scenarios.paper_hifi",
    "paper-hifi-as-printed": "usr_rs.scenarios.paper_hifi",
    "paper-hifi-transit": "usr_rs.scenarios.transit",
    "toy-upas": "usr_rs.sweep.toy",
    "wake-station-keeping": "usr_rs.scenarios.wake",
    "viv-cylinder": "usr_rs.scenarios.viv",
    "viv-response": "usr_rs.scenarios.viv",
}

#: Old names still accepted: alias -> current name. A module may still register an alias name
#: itself (then that registration wins), e.g. while a rename is under way.
ALIASES: dict[str, str] = {
    "paper-hifi-weak-current": "paper-hifi",
}


def module_of(name: str) -> str | None:
    """The module registering scenario (or alias) ``name``; None for an unknown name."""
    return SCENARIOS.get(name) or SCENARIOS.get(ALIASES.get(name, ""))


@dataclass(frozen=True)
class Scenario:
    """A registered scenario: its name, parameter class, description, runner and capabilities."""

    name: str
    params_cls: type[Params]
    description: str
    fn: Callable[..., Result]
    resumable: bool = False
    writes_out_dir: bool = False


_REGISTRY: dict[str, Scenario] = {}


def register(
    name: str,
    params_cls: type[Params],
    description: str,
    *,
    resumable: bool = False,
    writes_out_dir: bool = False,
) -> Callable[[Callable[..., Result]], Callable[..., Result]]:
    """Decorator registering a scenario function under ``name`` (which must be in :data:`SCENARIOS`
    or :data:`ALIASES`). ``resumable`` / ``writes_out_dir`` (default False): see the module docstring."""
    if name not in SCENARIOS and name not in ALIASES:
        raise ValueError(
            f"scenario {name!r} is not in usr_rs.scenarios.SCENARIOS: add it there (name -> module)"
        )
    res, wod = resumable, writes_out_dir or resumable

    def deco(fn: Callable[..., Result]) -> Callable[..., Result]:
        _REGISTRY[name] = Scenario(name, params_cls, description, fn, resumable=res, writes_out_dir=wod)
        return fn

    return deco


def _present(mod: str) -> bool:
    try:
        return importlib.util.find_spec(mod) is not None
    except ModuleNotFoundError:  # a parent package is missing
        return False


def available(*, aliases: bool = False) -> list[str]:
    """Names of scenarios whose module is present in this installation (and the aliases, if asked)."""
    names = [name for name, mod in SCENARIOS.items() if _present(mod)]
    if aliases:
        names += [a for a, target in ALIASES.items() if target in names]
    return names


def get(name: str) -> Scenario:
    """The scenario registered as ``name`` (or an alias of it); ``ValueError`` listing the valid names
    otherwise."""
    mod = module_of(name)
    if name not in _REGISTRY:
        if mod is None or not _present(mod):
            raise ValueError(f"unknown scenario {name!r}; available: {', '.join(available())}")
        importlib.import_module(mod)
    if name in _REGISTRY:
        return _REGISTRY[name]
    target = ALIASES.get(name)
    if target is not None:
        return get(target)
    raise ValueError(
        f"scenario {name!r} is listed in usr_rs.scenarios.SCENARIOS but {mod} does not register it"
    )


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
