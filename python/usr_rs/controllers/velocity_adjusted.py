"""The implementation-adjusted velocity loop of the high-fidelity study (Sec. VI-C, App. D).

Departures from the ideal law (15)-(19) (:mod:`.velocity`), for one case in Python floats:

(i)  no cancellation of the drag term: ζ1* = ψ1 + Kλ1 z1 + Ki ∫z1 (no -(ct/m)Vd), with integral
     action (VI-C (ii)); the turning offset is commanded directly (g2 := ĝ2, so g2' = 1):

         z1 = vt - Vd,   ζ1 = (ψ1 + Kλ1 z1 + Ki ∫z1 - X̃φ ĝ̇2)/Xλ                 (17)

(ii) λ̈ = uλ = -Kλ2 z2 + Xλ z1 (19) without ζ̇1 (not available from sampled measurements), i.e.
     λ̈ = Kλ2(λ̇* - λ̇) with the target λ̇* = ζ1 + Xλ z1/Kλ2, clamped to the physical range
     [0, λ̇max] (docs/hifi.md item 5: with Table II's Kλ1 a 1 cm/s error otherwise commands a gait
     of several hertz);
(iii) λ, λ̇ advanced exactly over a control period for the held target (the first-order lag is very
     stiff, 1/Kλ2 = 0.5 ms), and ∫z1 with anti-windup (frozen while the target is clamped).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from usr_rs.controllers.velocity import psi1

#: Bound of the velocity-loop integral ∫z1 [m] (beyond the anti-windup).
INTEGRAL_BOUND = 100.0


class AdjustedVelocity(NamedTuple):
    z1: float
    psi1: float
    zeta1: float


def velocity_adjusted(
    *, vt, vn, r, ce, se, sum_phi, Vd, dVd, Vx, Vy, dVy, X_l, X_t, dg2, integral, k_lambda1, k_i, cpNm
) -> AdjustedVelocity:
    """z1, ψ1 and ζ1 of (i); ``dg2`` = ĝ̇2, ``integral`` = ∫z1, ``cpNm`` = cp/(N m)."""
    z1 = vt - Vd
    psi = psi1(sum_phi=sum_phi, vn=vn, r=r, ce=ce, se=se, Vx=Vx, Vy=Vy, dVy=dVy, dVd=dVd, cpNm=cpNm)
    zeta1 = (psi + k_lambda1 * z1 + k_i * integral - X_t * dg2) / X_l
    return AdjustedVelocity(z1, psi, zeta1)


def lam_dot_target(zeta1, X_l, z1, *, k_lambda2, lam_dot_max) -> float:
    """λ̇* of (ii): the equilibrium of λ̈ = -Kλ2(λ̇ - ζ1) + Xλ z1, clamped to [0, λ̇max]."""
    return float(np.clip(zeta1 + X_l * z1 / k_lambda2, 0.0, lam_dot_max))


def advance_phase(lam, lam_dot, target, dt, *, k_lambda2) -> tuple[float, float]:
    """(λ, λ̇) after ``dt`` of λ̈ = Kλ2(target - λ̇), exactly (λ the exact integral of λ̇)."""
    decay = math.exp(-k_lambda2 * dt)
    lam_dot_new = target + (lam_dot - target) * decay
    lam_new = lam + (target * dt + (lam_dot - target) * (1.0 - decay) / k_lambda2)
    return lam_new, lam_dot_new


def advance_integral(integral, z1, dt, target, *, lam_dot_max, bound=INTEGRAL_BOUND) -> float:
    """∫z1 after ``dt`` (forward Euler), frozen while the target λ̇* is clamped (anti-windup)."""
    if 0.0 < target < lam_dot_max:
        return float(np.clip(integral + z1 * dt, -bound, bound))
    return integral
