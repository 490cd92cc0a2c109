"""Position point (44), guidance law (24) and the forward-velocity saturation (Sec. VIII-A).

Position point: a point ε ahead of the CM along the heading, ε = -2(N-1)cp/(N m λ2) (< 0, behind):

    ex = px + ε cos η - xd,  ey = py + ε sin η - yd,  v̄n = vn + ε r           (44)

Guidance: ux = -k ex, uy = -k ey,  Vd = √((ux - Vx)² + uy²),  ηd = atan2(uy, ux - Vx),  rd = η̇d.
Everything is returned with its first two time derivatives along the closed loop, from the state
derivatives (ṗx, ṗy, ṙ and p̈x, p̈y, which need v̇t, v̇n: all state-only in model (10)).

Saturation (for far targets): Vd = σ(ρ) with ρ the raw √(...) and

    σ(ρ) = ρ                                 for ρ ≤ ρ0 = knee·vd_max
    σ(ρ) = ρ0 + w tanh((ρ - ρ0)/w), w = vd_max - ρ0   otherwise

σ is C² (σ' = 1, σ'' = 0 at the knee), increasing, bounded by vd_max, and the identity near the
target (ρ ≈ |Vx|), so unlike vd_max·tanh(ρ/vd_max) it leaves no steady-state position bias.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def position_point(px, py, ce, se, r, dr, dpx, dpy, ddpx, ddpy, *, eps, xd, yd):
    """(ex, ėx, ëx, ey, ėy, ëy) of the position point (44); ce, se = cos η, sin η."""
    ex = px + eps * ce - xd
    ey = py + eps * se - yd
    dex = dpx - eps * se * r
    dey = dpy + eps * ce * r
    r2 = r * r
    ddex = ddpx - eps * (ce * r2 + se * dr)
    ddey = ddpy - eps * (se * r2 - ce * dr)
    return ex, dex, ddex, ey, dey, ddey


def saturate(rho, drho, ddrho, vd_max, knee):
    """σ(ρ) and its first two time derivatives (see module docstring); ``vd_max=None``: identity."""
    if vd_max is None:
        return rho, drho, ddrho
    rho0 = knee * vd_max
    w = (1.0 - knee) * vd_max
    th = np.tanh(np.maximum(rho - rho0, 0.0) / w)
    s1 = 1.0 - th * th  # σ'(ρ) (1 below the knee)
    s2 = -2.0 * th * s1 / w  # σ''(ρ) (0 below the knee)
    v = np.where(rho > rho0, rho0 + w * th, rho)
    return v, s1 * drho, s1 * ddrho + s2 * drho * drho


class Guidance(NamedTuple):
    a: np.ndarray  # ux - Vx (must stay > 0: approach against the current)
    b: np.ndarray  # uy
    rho: np.ndarray  # unsaturated Vd
    Vd: np.ndarray
    dVd: np.ndarray
    ddVd: np.ndarray
    etad: np.ndarray
    rd: np.ndarray  # η̇d
    drd: np.ndarray  # η̈d


def guidance(ex, dex, ddex, ey, dey, ddey, *, k, Vx, vd_max=None, knee=0.5) -> Guidance:
    """Guidance law (24) with Vd, ηd and their derivatives (rd = η̇d, ṙd = η̈d; V̇d, V̈d)."""
    a, da, dda = -k * ex - Vx, -k * dex, -k * ddex
    b, db, ddb = -k * ey, -k * dey, -k * ddey
    q = a * a + b * b
    rho = np.sqrt(q)
    adb = a * da + b * db
    drho = adb / rho
    ddrho = (da * da + db * db + a * dda + b * ddb - drho * drho) / rho
    num = a * db - b * da  # q η̇d
    rd = num / q
    drd = (a * ddb - b * dda - 2.0 * rd * adb) / q
    Vd, dVd, ddVd = saturate(rho, drho, ddrho, vd_max, knee)
    return Guidance(a, b, rho, Vd, dVd, ddVd, np.arctan2(b, a), rd, drd)
