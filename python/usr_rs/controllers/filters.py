"""Third-order reference filter (reference model) used for reference derivatives.

    H(s) = ω³ / ((s + ω)(s² + 2ζωs + ω²)) = ω³ / (s³ + c2 s² + c1 s + ω³),  c2 = (2ζ+1)ω, c1 = (2ζ+1)ω²

Realised in controllable canonical form with states (x, ẋ, ẍ): the states are the filtered signal
and its first two derivatives *exactly*, and x⃛ = ω³(u - x) - c1 ẋ - c2 ẍ is algebraic in the input.
DC gain 1; with ζ = 1 (default) H = (ω/(s+ω))³, a triple real pole, no overshoot.
Bandwidth: the paper gives none; the default ω = 10 rad/s (TableI.filter_omega) is ten times the
fastest closed-loop gain of the attitude loop (K1 = 2 1/s) and 50 times the current frequency.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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


@dataclass
class ReferenceFilter3:
    """The filter H(s) above as a discrete-time system for a sampled loop (the hi-fi study, Sec. VI-C:
    the LPFs on ĝ2, on r̂d (Sec. VII-A) and on the measurements, docs/hifi.md item 4).

    The state ``x`` = (y, ẏ, ÿ) is advanced *exactly* for an input held over the step (zero-order
    hold): x ← e^{A dt} x + ∫₀^dt e^{As} ds B u, from one 4×4 matrix exponential per step length
    (cached). Stable for any step, with no discretisation error of the linear dynamics.
    """

    omega: float
    zeta: float = 1.0
    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    _cache: dict = field(default_factory=dict, repr=False)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the filter (:func:`state_space`), B as a vector."""
        a, b, _, _ = state_space(self.omega, self.zeta)
        return a, b[:, 0]

    def reset(self, y0: float) -> None:
        """At rest at ``y0``: (y, ẏ, ÿ) = (y0, 0, 0)."""
        self.x = np.array([y0, 0.0, 0.0])

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(A_d, B_d) of the exact zero-order-hold step of length ``dt``."""
        key = round(dt, 15)
        if key not in self._cache:
            from scipy.linalg import expm  # only the sampled (hi-fi) loops need scipy here

            a, b = self.matrices()
            m = np.zeros((4, 4))
            m[:3, :3] = a * dt
            m[:3, 3] = b * dt
            e = expm(m)
            self._cache[key] = (e[:3, :3], e[:3, 3])
        return self._cache[key]

    def step(self, u: float, dt: float) -> None:
        """Advance the state by ``dt`` with the input ``u`` held."""
        ad, bd = self.discrete(dt)
        self.x = ad @ self.x + bd * u
