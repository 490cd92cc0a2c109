"""Attitude controller (30): backstepping from the yaw rate r through g2(φ0) to φ̈0 = uφ.

With y1 = r - rd, ᾱ(λ) = ēᵀα1(λ)/(N-1) (docs/ideal.md, correcting typos of the printed (30a)):

    χ1 = [λ1 rd - λ2 Vd ᾱ(λ) + ṙd - K1 y1 - KR eR]/(λ2 Vd),   y2 = g2(φ0) - χ1
    χ2 = [χ̇1 - λ2 Vd y1 - K2 y2]/g2'(φ0),                      y3 = φ̇0 - χ2
    uφ = χ̇2 - g2' y2 - K3 y3

χ̇2 needs χ̈1, hence r⃛d — which along the closed loop depends on the inputs (an algebraic loop,
see docs/ideal.md). Two well-defined resolutions:

``exact``: rd enters through the third-order reference filter (:mod:`.filters`): r_f, ṙ_f, r̈_f are
states and r⃛_f is algebraic in rd. The law uses r_f in place of rd (y1 = r - r_f); χ̇1 and χ̈1 are
then exact chain-rule (Lie) derivatives, and the closed loop (31) holds exactly:

    ẏ1 = -(λ1+K1)y1 + λ2Vd y2 - KR eR + g3,  ẏ2 = g2' y3 - λ2Vd y1 - K2 y2,  ẏ3 = -g2' y2 - K3 y3

``lpf`` (the paper's MATLAB approach, Sec. VII-A): y1 = r - rd with rd, ṙd exact; χ1 is passed
through the filter, whose states give χ̂1, χ̂̇1, χ̂̈1; y2 = g2 - χ̂1. (31b-c) then hold exactly and
(31a) up to the filter error: ẏ1 = (31a) + λ2Vd(χ̂1 - χ1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from usr_rs.controllers.filters import jerk


class Attitude(NamedTuple):
    y1: np.ndarray
    y2: np.ndarray
    y3: np.ndarray
    chi1: np.ndarray  # the (unfiltered) χ1
    chi2: np.ndarray
    uphi: np.ndarray
    filter_input: np.ndarray  # rd (exact mode) or χ1 (lpf mode)
    filter_jerk: np.ndarray  # third derivative of the filter output


def _tail(y1, dy1, y2, dy2, dchi1, ddchi1, W, dW, g2p, g2pp, dphi0, K2, K3):
    chi2 = (dchi1 - W * y1 - K2 * y2) / g2p
    dchi2 = (ddchi1 - dW * y1 - W * dy1 - K2 * dy2 - chi2 * g2pp * dphi0) / g2p
    y3 = dphi0 - chi2
    return chi2, y3, dchi2 - g2p * y2 - K3 * y3


def attitude_exact(
    *, r, dr, ddr, eR, deR, ddeR, rd, filt, abar, dabar_dl, dlam, ulam, Vd, dVd, ddVd, g2, g2p, g2pp,
    dphi0, lambda1, lambda2, k_R, K1, K2, K3, omega, zeta,
) -> Attitude:  # fmt: skip
    """Exact mode; ``filt`` = (r_f, ṙ_f, r̈_f) are the reference-filter states, input rd."""
    rf, drf, ddrf = filt
    dddrf = jerk(rf, drf, ddrf, rd, omega, zeta)
    y1, dy1, ddy1 = r - rf, dr - drf, ddr - ddrf
    M = lambda1 * rf + drf - K1 * y1 - k_R * eR
    dM = lambda1 * drf + ddrf - K1 * dy1 - k_R * deR
    ddM = lambda1 * ddrf + dddrf - K1 * ddy1 - k_R * ddeR
    W, dW, ddW = lambda2 * Vd, lambda2 * dVd, lambda2 * ddVd
    q = M / W
    dq = (dM - q * dW) / W
    ddq = (ddM - 2.0 * dq * dW - q * ddW) / W
    # ᾱ'' = -ᾱ for the sinusoidal gait; λ̈ = uλ
    chi1 = q - abar
    dchi1 = dq - dabar_dl * dlam
    ddchi1 = ddq + abar * dlam * dlam - dabar_dl * ulam
    y2 = g2 - chi1
    dy2 = g2p * dphi0 - dchi1
    chi2, y3, uphi = _tail(y1, dy1, y2, dy2, dchi1, ddchi1, W, dW, g2p, g2pp, dphi0, K2, K3)
    return Attitude(y1, y2, y3, chi1, chi2, uphi, rd, dddrf)


def attitude_lpf(
    *, r, dr, eR, rd, drd, filt, abar, Vd, dVd, g2, g2p, g2pp, dphi0,
    lambda1, lambda2, k_R, K1, K2, K3, omega, zeta,
) -> Attitude:  # fmt: skip
    """LPF mode; ``filt`` = (χ̂1, χ̂̇1, χ̂̈1) are the filter states, input χ1."""
    c0, c1, c2 = filt
    y1, dy1 = r - rd, dr - drd
    W, dW = lambda2 * Vd, lambda2 * dVd
    chi1 = (lambda1 * rd + drd - K1 * y1 - k_R * eR) / W - abar
    y2 = g2 - c0
    dy2 = g2p * dphi0 - c1
    chi2, y3, uphi = _tail(y1, dy1, y2, dy2, c1, c2, W, dW, g2p, g2pp, dphi0, K2, K3)
    return Attitude(y1, y2, y3, chi1, chi2, uphi, chi1, jerk(c0, c1, c2, chi1, omega, zeta))
