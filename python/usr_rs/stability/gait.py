"""Gait-dependent coefficients the stability proofs bound: Xλ, X̃φ (16), ᾱ(λ) (30a), B̄ (10).

Computed here from the parameters alone (a grid over the gait phase λ and the turning offset g2),
independently of the simulator, so the gain report does not depend on a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def snake_matrices(n_links: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """D, A (n×N) and B̄ = A D̄ with D̄ = Dᵀ(DDᵀ)⁻¹ (n×n), eq. (10)."""
    if n_links < 2:
        raise ValueError(f"n_links must be an integer >= 2, got {n_links!r}")
    n = n_links - 1
    D = np.zeros((n, n_links))
    A = np.zeros((n, n_links))
    for i in range(n):
        D[i, i], D[i, i + 1] = 1.0, -1.0
        A[i, i] = A[i, i + 1] = 1.0
    Dbar = D.T @ np.linalg.inv(D @ D.T)
    return D, A, A @ Dbar


@dataclass(frozen=True)
class GaitBounds:
    """Bounds over λ ∈ [0, 2π) and g2 ∈ [-φ0,max, φ0,max] (with g2′ ≤ 1 for g2 = φ0,max·tanh)."""

    x_lambda_min: float  # inf |Xλ|
    x_lambda_max: float  # sup |Xλ|
    x_phi_max: float  # sup |X̃φ| (g2′ = 1)
    alpha_bar_max: float  # sup |ᾱ(λ)| = sup |ēᵀα1(λ)|/(N-1)
    x_lambda_sign: float  # sign of Xλ over the grid (0 if it changes sign)

    @property
    def ratio(self) -> float:
        """sup|X̃φ| / inf|Xλ|, the coefficient of uφ in (20b) and (23)."""
        return self.x_phi_max / self.x_lambda_min if self.x_lambda_min > 0 else math.inf


def gait_bounds(
    *,
    n_links: int,
    m: float,
    cp: float,
    alpha: float,
    gamma1: float,
    delta: float,
    phi0_max: float,
    n_lambda: int = 721,
    n_g2: int = 41,
) -> GaitBounds:
    """Grid bounds of Xλ = cp/(Nm) φdᵀB̄ ∂φd/∂λ, X̃φ = cp/(Nm) φdᵀB̄ē g2′, ᾱ (angles in rad, lengths in m)."""
    _, _, Bbar = snake_matrices(n_links)
    n = n_links - 1
    lam = np.linspace(0.0, 2.0 * math.pi, n_lambda, endpoint=False)[:, None, None]
    g2 = np.linspace(-phi0_max, phi0_max, n_g2)[None, :, None]
    i = np.arange(n)[None, None, :]
    alpha1 = alpha * gamma1 * np.sin(lam + i * delta)  # (L, 1, n)
    dalpha1 = alpha * gamma1 * np.cos(lam + i * delta)
    phid = alpha1 + g2  # (L, G, n)
    c = cp / (n_links * m)
    xl = c * np.einsum("lgi,ij,lgj->lg", phid, Bbar, np.broadcast_to(dalpha1, phid.shape))
    xp = c * np.einsum("lgi,ij,j->lg", phid, Bbar, np.ones(n))
    # ēᵀα1(λ) = αγ1 Σ sin(λ + iδ) is one sinusoid of amplitude αγ1|Σ e^{jiδ}|: its sup exactly
    abar_max = alpha * gamma1 * abs(np.exp(1j * delta * np.arange(n)).sum()) / n
    sign = float(np.sign(xl).max()) if np.all(np.sign(xl) == np.sign(xl).flat[0]) else 0.0
    return GaitBounds(
        x_lambda_min=float(np.abs(xl).min()),
        x_lambda_max=float(np.abs(xl).max()),
        x_phi_max=float(np.abs(xp).max()),
        alpha_bar_max=float(abar_max),
        x_lambda_sign=sign,
    )


def gait_bounds_for(params) -> GaitBounds:
    """:func:`gait_bounds` for a TableI (prismatic, metres) or TableII (revolute, degrees) parameter set."""
    if hasattr(params, "alpha_deg"):
        alpha = math.radians(params.alpha_deg)
        phi0_max = math.radians(params.phi0_max_deg)
    else:
        alpha, phi0_max = params.alpha, params.phi0_max
    return gait_bounds(
        n_links=params.n_links,
        m=params.m,
        cp=params.cp,
        alpha=alpha,
        gamma1=params.gamma1,
        delta=math.radians(params.delta_deg),
        phi0_max=phi0_max,
    )
