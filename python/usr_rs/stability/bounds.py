"""Practical (ultimate) bounds: lim sup over tail windows, time outside a ball, and the predicted
bounds (23) and (47) of the paper evaluated from parameters and a trajectory.

The UPAS statements (11) are ``lim sup_{t→∞} |e(t)| ≤ δ``. From a finite run the lim sup is
estimated as ``max |e|`` over a tail window ``[t_end − tail, t_end]``; the estimate is only
meaningful when it no longer depends on the window, so :func:`tail_effect` reports several windows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usr_rs.trajectory import check_time_signal, ultimate_bound  # ultimate_bound: also this module's API


def tail_effect(
    t: np.ndarray, signal: np.ndarray, tails: Sequence[float] = (100.0, 50.0)
) -> dict[float, float]:
    """Ultimate-bound estimates for several tail windows (one case): ``{tail: bound}``."""
    return {float(w): float(ultimate_bound(t, signal, w)) for w in tails}


def time_outside_ball(t: np.ndarray, norm: np.ndarray, radius: float) -> dict[str, float]:
    """Time spent with ``norm > radius`` and the last time the ball was left (trapezoid-free: sample-hold).

    Returns ``{"time_outside": s, "fraction_outside": -, "last_exit": s or nan, "entered_at": s or nan}``
    where ``entered_at`` is the first time after which the signal stays inside the ball.
    """
    t, x = check_time_signal(t, norm)
    if x.ndim != 1:
        raise ValueError(f"norm must be 1-D (one case), got shape {x.shape}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a finite number > 0, got {radius!r}")
    dt = np.diff(t, append=t[-1])  # sample i holds over [t_i, t_{i+1}); the last sample has no width
    out = ~(np.abs(x) <= radius)  # NaN counts as outside
    idx = np.flatnonzero(out)
    last = float(t[idx[-1]]) if idx.size else math.nan
    entered = math.nan
    if not out[-1]:
        entered = float(t[idx[-1] + 1]) if idx.size else float(t[0])
    total = float(np.sum(dt[out]))
    return {
        "time_outside": total,
        "fraction_outside": total / float(np.sum(dt)),
        "last_exit": last,
        "entered_at": entered,
    }


def norm_bound_23(
    *, g1_m: float, ct: float, m: float, k_lambda1: float, k_lambda2: float, x_ratio: float, uphi_m: float
) -> float:
    """Eq. (23): V̇1 < 0 for |x1| > g1,m/(ct/m + Kλ1) + (Xφ,m/Xλ,m)|uφ,m|/Kλ2.

    The ultimate bound of x1 = (z1, z2).
    """
    return g1_m / (ct / m + k_lambda1) + x_ratio * abs(uphi_m) / k_lambda2


def sway_bound_47(*, v_alpha: float, x_m: float, r_m: float, cn: float, m: float) -> float:
    """Eq. (47): V̇4 < 0 for |v̄n| > (|Vα| + 2|XM||rM|)/Y with Y = cn/m, Vα = sup|V̇y|."""
    return (abs(v_alpha) + 2.0 * abs(x_m) * abs(r_m)) / (cn / m)


def x_m_bound(*, epsilon: float, cn: float, m: float, lambda1: float, Vx: float, vy_amp: float) -> float:
    """sup_η |X(η)| with X = ε(cn/m − λ1) + Vx cos η + Vy sin η (44c): |ε(cn/m−λ1)| + √(Vx² + A²).

    The paper's "XM = |X| + |Vx| + |Vα|" is garbled; this is the tight bound of the printed X(η).
    """
    return abs(epsilon * (cn / m - lambda1)) + math.hypot(Vx, vy_amp)
