"""Uniform access to trajectories (a :class:`~usr_rs.results.Result`, an ``IdealRun`` or a dict of
arrays) and the lim sup estimate over a tail window.

Generic signal handling without any physics: it sits below both :mod:`usr_rs.stability` (the proofs'
conditions and bounds) and :mod:`usr_rs.sweep` (the grid runner, whose default metrics use it), and
imports neither.
"""

from __future__ import annotations

import math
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


def check_time_signal(t: Any, signal: Any) -> tuple[np.ndarray, np.ndarray]:
    """(t, signal) as float arrays; ``ValueError`` unless t is 1-D, strictly increasing and as long as
    signal's last axis."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(signal, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 samples, got shape {t.shape}")
    if x.shape[-1] != t.size:
        raise ValueError(f"signal's last axis must match t ({t.size} samples), got shape {x.shape}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    return t, x


def ultimate_bound(t: np.ndarray, signal: np.ndarray, tail: float = 100.0) -> np.ndarray | float:
    """lim sup |signal| estimated as max |signal| over the last ``tail`` seconds.

    ``signal`` may carry leading case axes (time last): the result then has those axes. Non-finite
    samples in the window (a diverged case) give ``inf``.
    """
    t, x = check_time_signal(t, signal)
    span = t[-1] - t[0]
    if not (isinstance(tail, (int, float)) and math.isfinite(tail) and 0 < tail <= span + 1e-9):
        raise ValueError(f"tail must be in (0, {span:g}] s (the trajectory's span), got {tail!r}")
    mask = t >= t[-1] - tail - 1e-9
    w = np.abs(x[..., mask])
    out = np.where(np.all(np.isfinite(w), axis=-1), np.max(np.nan_to_num(w, nan=np.inf), axis=-1), np.inf)
    return float(out) if out.ndim == 0 else out
