"""Uniform access to trajectories: a :class:`~usr_rs.results.Result`, an ``IdealRun`` or a dict of arrays."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

# the array names of the ideal-case contract (usr_rs.ideal.IdealRun / scenario paper-ideal)
KNOWN = (
    "t px py ex ey eta vt vn Vd r rd u_norm z1 z2 y1 y2 y3 Psi eR vbar_n phi phi_tilde_norm "
    "uphi ulambda g2 status lam phi0 dphi0 eta_d ux uy g3"
).split()


def arrays_of(obj: Any) -> dict[str, np.ndarray]:
    """Named arrays of a Result (``.arrays``), a mapping, or an object with array attributes."""
    if isinstance(obj, Mapping):
        return {k: v for k, v in obj.items()}
    arrs = getattr(obj, "arrays", None)
    if isinstance(arrs, Mapping):
        return dict(arrs)
    out = {}
    for name in KNOWN:
        v = getattr(obj, name, None)
        if v is not None and not callable(v):
            out[name] = v
    if not out:
        raise TypeError(
            f"trajectory must be a Result, a run object with arrays (t, ex, ey, ...) or a dict of arrays; "
            f"got {type(obj).__name__}"
        )
    return out


def params_of(obj: Any) -> Any:
    """The parameters attached to a Result (dict) or a run (``.params``), if any."""
    return getattr(obj, "params", None)


def n_cases(arrs: Mapping[str, Any]) -> int:
    """Number of cases: 1 when ``ex`` is one-dimensional, else its leading length."""
    ref = np.asarray(arrs.get("ex", arrs.get("Vd", arrs.get("y1"))))
    return 1 if ref.ndim <= 1 else int(ref.shape[0])


def select_case(arrs: Mapping[str, Any], case: int | None) -> dict[str, np.ndarray]:
    """Arrays of one case (the leading axis removed; a one-dimensional ``t`` is shared)."""
    nc = n_cases(arrs)
    ref = np.asarray(arrs.get("ex", arrs.get("Vd", arrs.get("y1"))))
    if ref.ndim <= 1:
        if case not in (None, 0):
            raise ValueError(f"case must be 0 or None for a single-case trajectory, got {case!r}")
        return {k: np.asarray(v) for k, v in arrs.items()}
    if case is None:
        if nc != 1:
            raise ValueError(f"case must be given (0..{nc - 1}): the trajectory holds {nc} cases")
        case = 0
    if not 0 <= case < nc:
        raise ValueError(f"case must be in 0..{nc - 1}, got {case!r}")
    out = {}
    for k, v in arrs.items():
        a = np.asarray(v)
        if k == "t" and a.ndim == 1:
            out[k] = a
        elif a.ndim >= 1 and a.shape[0] == nc:
            out[k] = a[case]
        else:
            out[k] = a
    return out


def time_axis(arrs: Mapping[str, Any]) -> np.ndarray:
    if "t" not in arrs:
        raise ValueError("trajectory has no time array 't'")
    t = np.asarray(arrs["t"], dtype=float)
    return t if t.ndim == 1 else t.reshape(-1, t.shape[-1])[0]
