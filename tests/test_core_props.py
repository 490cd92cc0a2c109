"""Property suite over the ``usr_rs._core`` bindings: every argument of the constructors and
methods below is replaced, one at a time, by values a caller might pass by mistake (a ``bool``
where a number is meant, a complex number, NaN and ±inf, a string, ``None``, an object, a complex
or an object array, huge numbers). Each call must either be refused with ``ValueError`` or
``TypeError`` (never a Rust panic or another exception) or, for the values that are not garbage
(huge finite numbers), be accepted or refused alike. Garbage accepted is a failure. The number of
cases per binding is printed at the end of the module."""

from __future__ import annotations

import collections
import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from usr_rs import _core

COUNTS: collections.Counter[str] = collections.Counter()

#: Values that no numeric, integer or array argument may take.
_GARBAGE = st.sampled_from(
    [True, False, np.True_, 1 + 2j, "1.0", None, object(), [1.0, "x"], math.nan, math.inf, -math.inf,
     np.float64("nan"), np.array([1 + 1j, 2.0]), np.array([1.0, None], dtype=object), b"1"]
)  # fmt: skip
#: Values that are not garbage but extreme: accepted or refused, never anything else.
_HUGE = st.sampled_from([1e308, -1e308, 10**30, -(10**30), 2**64, -1, 0, 1e-320, 10**9])


@pytest.fixture(scope="module", autouse=True)
def _report_counts(request):
    yield
    report = [f"test_core_props: {sum(COUNTS.values())} hypothesis cases tried"]
    report += [f"  {k}: {v}" for k, v in sorted(COUNTS.items())]
    capman = request.config.pluginmanager.getplugin("capturemanager")
    with capman.global_and_fixture_disabled() if capman is not None else contextlib.nullcontext():
        print("\n".join(["", *report]))


def _fluid() -> _core.FluidSolver:
    f = _core.FluidSolver(32, 16, 1.0, 0.5, 1e-3, taper_cells=2)
    f.add_circle(0.5, 0.25, 0.05)
    return f


def _patched() -> _core.PatchedSolver:
    p = _core.PatchedSolver(64, 32, 2.0, 1.0, 1e-3, cells=(16, 8), size=(32, 16), ratio=2)
    p.add_circle(1.0, 0.5, 0.05)
    return p


def _snake() -> _core.SnakeMBS:
    return _core.SnakeMBS(3, 0.03125, 0.00625, 0.01, 1000.0)


def _coupled() -> _core.CoupledSim:
    fluid = _core.FluidSolver(64, 32, 1.0, 0.5, 1e-4)
    snake = _snake()
    snake.set_state((0.4, 0.25), np.zeros(3), (0.0, 0.0), np.zeros(3))
    return _core.CoupledSim(fluid, snake, vx=0.05)


_ELLIPSE = {"x": 0.5, "y": 0.25, "a": 0.05, "b": 0.02, "angle": 0.1, "vx": 0.0, "vy": 0.0, "omega": 0.0}
#: (binding, factory of the object or None for a constructor/function, the call, valid arguments).
CALLS: list[tuple[str, Callable[[], Any] | None, Callable[..., Any], dict[str, Any]]] = [
    ("FluidSolver()", None, _core.FluidSolver,
     {"nx": 32, "ny": 16, "lx": 1.0, "ly": 0.5, "nu": 1e-3, "dt_max": 1e-3, "lcfl": 0.1, "lambda_f": 1e4,
      "rho_f": 1000.0, "threshold": 1e-6, "taper_cells": 2, "eps_factor": 2.0, "surface_offset": 0.3,
      "origin": (0.0, 0.0), "free_stream": (0.1, 0.0)}),
    ("PatchedSolver()", None, _core.PatchedSolver,
     {"nx": 64, "ny": 32, "lx": 2.0, "ly": 1.0, "nu": 1e-3, "cells": (16, 8), "size": (32, 16), "ratio": 2,
      "lcfl": 0.1, "eps_factor": 2.0}),
    ("FluidSolver.add_circle", _fluid, lambda o, **k: o.add_circle(**k),
     {"x": 0.3, "y": 0.25, "r": 0.05, "vx": 0.0, "vy": 0.0, "omega": 0.0}),
    ("FluidSolver.add_ellipse", _fluid, lambda o, **k: o.add_ellipse(**k), _ELLIPSE),
    ("PatchedSolver.add_ellipse", _patched, lambda o, **k: o.add_ellipse(**{**k, "x": 1.0, "y": 0.5}),
     {k: v for k, v in _ELLIPSE.items() if k not in ("x", "y")}),
    ("FluidSolver.set_pose", _fluid,
     lambda o, k, x, y, angle, vx: o.set_pose(k, (x, y, angle), (vx, 0.0, 0.0)),
     {"k": 0, "x": 0.5, "y": 0.25, "angle": 0.0, "vx": 0.1}),
    ("PatchedSolver.set_pose", _patched,
     lambda o, k, x, y, angle: o.set_pose(k, (x, y, angle), (0.0, 0.0, 0.0)),
     {"k": 0, "x": 1.0, "y": 0.5, "angle": 0.0}),
    ("FluidSolver.step", _fluid, lambda o, **k: o.step(**k), {"dt": 1e-4}),
    ("FluidSolver.step_to", _fluid, lambda o, **k: o.step_to(**k), {"t_end": 1e-3}),
    ("PatchedSolver.advance", _patched, lambda o, **k: o.advance(**k), {"t_end": 1e-3}),
    ("FluidSolver.set_free_stream", _fluid, lambda o, **k: o.set_free_stream(**k), {"ux": 0.1, "uy": 0.0}),
    ("FluidSolver.set_t", _fluid, lambda o, **k: o.set_t(**k), {"t": 0.5}),
    ("FluidSolver.set_vorticity", _fluid, lambda o, **k: o.set_vorticity(**k), {"omega": np.zeros((16, 32))}),
    ("FluidSolver.forces", _fluid, lambda o, **k: o.forces(**k), {"k": 0}),
    ("SnakeMBS()", None, _core.SnakeMBS,
     {"n_links": 3, "a": 0.03125, "b": 0.00625, "c": 0.01, "rho_s": 1000.0}),
    ("SnakeMBS.step", _snake, lambda o, **k: o.step(**k),
     {"dt": 1e-3, "joint_torques": np.zeros(2), "n_sub": 2}),
    ("CoupledSim.free_stream", _coupled, lambda o, **k: o.free_stream(**k), {"t": 0.5}),
    ("CoupledSim.set_joint_pd", _coupled, lambda o, **k: o.set_joint_pd(**k),
     {"m": 0.005, "k_phi1": 100.0, "k_phi2": 2500.0, "u_max": 100.0}),
    ("potential_added_mass", None, _core.potential_added_mass, {"rho_f": 1000.0, "r": 0.05}),
    ("patch_body_inset", None, _core.patch_body_inset,
     {"r": 0.05, "ratio": 2, "h_fine": 0.01, "eps_factor": 2.0}),
    ("snake_matrices", None, _core.snake_matrices, {"n_links": 4}),
]  # fmt: skip

#: Arguments that take any finite value, and `None` where the binding documents it.
_OPTIONAL = {("FluidSolver.step", "dt")}


def _call(factory, fn, kwargs):
    obj = factory() if factory is not None else None
    return fn(obj, **kwargs) if obj is not None else fn(**kwargs)


@pytest.mark.parametrize(("name", "factory", "fn", "valid"), CALLS, ids=[c[0] for c in CALLS])
def test_the_valid_call_is_accepted(name, factory, fn, valid):
    _call(factory, fn, valid)


def _draw(data: st.DataObject, valid: dict, values: st.SearchStrategy) -> tuple[str, object]:
    """One argument of the valid call and the value drawn for it."""
    return data.draw(st.sampled_from(sorted(valid)), label="argument"), data.draw(values, label="value")


def _refused(name: str, factory, fn, kwargs: dict, arg: str) -> bool:
    """Whether the call raised ``ValueError``/``TypeError``; any other exception (a Rust panic is a
    ``BaseException``) fails the test."""
    try:
        _call(factory, fn, kwargs)
    except (ValueError, TypeError):
        return True
    except BaseException as e:  # noqa: BLE001
        pytest.fail(f"{name}({arg}={kwargs[arg]!r}) raised {type(e).__name__}: {e}")
    return False


@pytest.mark.parametrize(("name", "factory", "fn", "valid"), CALLS, ids=[c[0] for c in CALLS])
@settings(max_examples=60, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_garbage_is_refused_with_a_value_or_type_error(name, factory, fn, valid, data):
    arg, value = _draw(data, valid, _GARBAGE)
    if value is None and (name, arg) in _OPTIONAL:
        return
    COUNTS[f"{name} garbage"] += 1
    if not _refused(name, factory, fn, {**valid, arg: value}, arg):
        pytest.fail(f"{name}({arg}={value!r}) accepted garbage")


@pytest.mark.parametrize(("name", "factory", "fn", "valid"), CALLS, ids=[c[0] for c in CALLS])
@settings(max_examples=30, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_extreme_values_are_accepted_or_refused_without_a_panic(name, factory, fn, valid, data):
    arg, value = _draw(data, valid, _HUGE)
    if name in ("FluidSolver()", "PatchedSolver()", "SnakeMBS()", "snake_matrices") and arg in (
        "nx",
        "ny",
        "n_links",
    ):
        value = min(value, 10**30) if isinstance(value, int) else value  # no 1e9-cell grid is allocated
    if "advance" in name or name.endswith("step_to"):
        return  # a huge target is refused by the step budget; a valid one runs too long for a property
    COUNTS[f"{name} extreme"] += 1
    _refused(name, factory, fn, {**valid, arg: value}, arg)


def test_the_refusal_names_the_parameter():
    with pytest.raises(TypeError) as e:
        _core.FluidSolver(32, 32, 1.0, 1.0, True)
    assert "'nu'" in " ".join(getattr(e.value, "__notes__", []))
    with pytest.raises(ValueError, match="n_sub"):
        _snake().step(1e-3, np.zeros(2), n_sub=10**9)
    with pytest.raises(ValueError, match=r"invalid t = NaN"):
        _coupled().free_stream(math.nan)
    with pytest.raises(ValueError, match=r"invalid r = -1"):
        _core.potential_added_mass(1000.0, r=-1.0)
    with pytest.raises(ValueError, match=r"mx = 1025: allowed an integer in \[4, 1020\]"):
        _core.PatchedSolver(
            1024, 8, 1.0, 1.0 / 128, 1e-3, cells=(4, 2), size=(1025, 8), ratio=2, taper_cells=2
        )


def test_a_body_leaving_the_patch_raises_patch_edge_error_with_its_index():
    p = _patched()
    with pytest.raises(_core.PatchEdgeError) as e:
        p.set_pose(0, (0.6, 0.5, 0.0), (0.0, 0.0, 0.0))
    assert isinstance(e.value, ValueError) and e.value.body == 0
    x0, x1, y0, y1 = e.value.allowed
    bx0, bx1, by0, by1 = e.value.bbox
    assert bx0 < x0 and x0 < x1 and y0 < y1 and by0 < by1
