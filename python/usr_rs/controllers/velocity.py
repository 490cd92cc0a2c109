"""Velocity controller (15)-(19): integrator backstepping on the gait frequency, λ̈ = uλ.

Errors z1 = vt - Vd, z2 = λ̇ - ζ1, with (docs/ideal.md, correcting sign slips of (17)-(19))

    ψ1  = 2cp/(Nm)(ēᵀφ)vn + r(Vx sin η - Vy cos η) - V̇y sin η - V̇d
    ζ1* = -(ct/m)Vd + ψ1 + Kλ1 z1,     ζ1 = (ζ1* - X̃φ φ̇0)/Xλ
    uλ  = ζ̇1|_{φ̈0=0} - Kλ2 z2 + Xλ z1

and the closed loop (20): ż1 = -(ct/m + Kλ1)z1 - Xλ z2 + g1,  ż2 = -Kλ2 z2 + Xλ z1 + (X̃φ/Xλ)uφ,
g1 = -cp/(Nm)(φᵀB̄v_φ - φdᵀB̄φ̇d) (zero when φ̃ = φ̃̇ = 0).

ζ̇1|_{φ̈0=0} is computed exactly by the chain rule: every factor is a function of the state whose
derivative is state-only (v̇t, v̇n, ṙ, V̇d, V̈d, Ẋλ, X̃̇φ), so uλ does not depend on any input.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Velocity(NamedTuple):
    z1: np.ndarray
    z2: np.ndarray
    zeta1: np.ndarray
    psi1: np.ndarray
    ulam: np.ndarray


def psi1(*, sum_phi, vn, r, ce, se, Vx, Vy, dVy, dVd, cpNm):
    """ψ1 of (17), ψ1 = 2cp/(Nm)(ēᵀφ)vn + r(Vx sin η - Vy cos η) - V̇y sin η - V̇d; ``sum_phi`` = ēᵀφ.

    The ideal law (:func:`velocity_control`) and the hi-fi one (:mod:`.velocity_adjusted`) both use it."""
    return 2.0 * cpNm * sum_phi * vn + r * (Vx * se - Vy * ce) - dVy * se - dVd


def velocity_control(
    *,
    vt,
    dvt,
    vn,
    dvn,
    r,
    dr,
    ce,
    se,
    sum_phi,
    sum_vphi,
    dlam,
    dphi0,
    Vd,
    dVd,
    ddVd,
    Vx,
    Vy,
    dVy,
    ddVy,
    X_l,
    dX_l,
    X_t,
    dX_t,
    ct_m,
    cpNm,
    k_lambda1,
    k_lambda2,
) -> Velocity:
    """ζ1 (17) and uλ (19) with ζ̇1 by the chain rule; ``ct_m`` = ct/m, ``cpNm`` = cp/(N m)."""
    z1 = vt - Vd
    dz1 = dvt - dVd
    cur = Vx * se - Vy * ce
    psi = psi1(sum_phi=sum_phi, vn=vn, r=r, ce=ce, se=se, Vx=Vx, Vy=Vy, dVy=dVy, dVd=dVd, cpNm=cpNm)
    dcur = (Vx * ce + Vy * se) * r - dVy * ce
    dpsi1 = (
        2.0 * cpNm * (sum_vphi * vn + sum_phi * dvn) + dr * cur + r * dcur - ddVy * se - dVy * ce * r - ddVd
    )
    zs = -ct_m * Vd + psi + k_lambda1 * z1
    dzs = -ct_m * dVd + dpsi1 + k_lambda1 * dz1
    zeta1 = (zs - X_t * dphi0) / X_l
    dzeta1 = (dzs - dX_t * dphi0 - zeta1 * dX_l) / X_l  # at φ̈0 = 0
    z2 = dlam - zeta1
    ulam = dzeta1 - k_lambda2 * z2 + X_l * z1
    return Velocity(z1, z2, zeta1, psi, ulam)
