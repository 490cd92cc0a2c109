"""Third-order reference filter (reference model) used for reference derivatives.

    H(s) = ω³ / ((s + ω)(s² + 2ζωs + ω²)) = ω³ / (s³ + c2 s² + c1 s + ω³),  c2 = (2ζ+1)ω, c1 = (2ζ+1)ω²

Realised in controllable canonical form with states (x, ẋ, ẍ): the states are the filtered signal
and its first two derivatives *exactly*, and x⃛ = ω³(u - x) - c1 ẋ - c2 ẍ is algebraic in the input.
DC gain 1; with ζ = 1 (default) H = (ω/(s+ω))³, a triple real pole, no overshoot.
Bandwidth: the paper gives none; the default ω = 10 rad/s (TableI.filter_omega) is ten times the
fastest closed-loop gain of the attitude loop (K1 = 2 1/s) and 50 times the current frequency.
"""

from __future__ import annotations

import numpy as np


def coefficients(omega, zeta=1.0):
    """(c0, c1, c2) of the denominator s³ + c2 s² + c1 s + c0."""
    c = 2.0 * zeta + 1.0
    return omega**3, c * omega**2, c * omega


def jerk(x, dx, ddx, u, omega, zeta=1.0):
    """x⃛ of the filter for input ``u`` (states x, ẋ, ẍ)."""
    c0, c1, c2 = coefficients(omega, zeta)
    return c0 * (u - x) - c1 * dx - c2 * ddx


def state_space(omega: float, zeta: float = 1.0):
    """(A, B, C, D) of the filter with states (x, ẋ, ẍ) and output x (for scipy.signal and tests)."""
    c0, c1, c2 = coefficients(omega, zeta)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-c0, -c1, -c2]])
    return A, np.array([[0.0], [0.0], [c0]]), np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 1))


def step_response(t, omega: float):
    """Unit-step response of the ζ = 1 filter: 1 - e^{-ωt}(1 + ωt + (ωt)²/2)."""
    s = omega * np.asarray(t, dtype=float)
    return 1.0 - np.exp(-s) * (1.0 + s + 0.5 * s * s)
