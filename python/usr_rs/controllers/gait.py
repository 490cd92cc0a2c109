"""Sinusoidal gait (12) and the turning saturation g2.

    φd,i = α γ1(i) sin(λ + (i-1)δ) + g2(φ0),  i = 1..n = N-1,      g2(φ0) = φ0,max tanh(φ0/φ0,max)

All functions are batched in the *column* layout used throughout the ideal-case code: joint vectors
have shape (n, B), scalars per case have shape (B,), so per-case parameters (B,) broadcast over joints.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def g2(phi0, phi0_max):
    """g2, g2', g2'' of the turning saturation g2(φ0) = φ0,max tanh(φ0/φ0,max) (DESIGN.md §3).

    C², strictly increasing (g2' = sech²(φ0/φ0,max) > 0) and bounded by φ0,max. χ2 divides by g2',
    which decays like 4 exp(-2|φ0|/φ0,max): the simulator stops a case when g2' < ``g2_prime_min``.
    """
    th = np.tanh(phi0 / phi0_max)
    d1 = 1.0 - th * th
    return phi0_max * th, d1, -2.0 * th * d1 / phi0_max


class GaitTerms(NamedTuple):
    """φd and its partial derivatives; the sinusoid α1 = αγ1 sin(λ + jδ) and its λ-derivative."""

    phid: np.ndarray  # (n, B) φd
    phid_l: np.ndarray  # (n, B) ∂φd/∂λ = αγ1 cos(λ + jδ)
    a1: np.ndarray  # (n, B) α1 = αγ1 sin(λ + jδ);  ∂²φd/∂λ² = -α1
    g2: np.ndarray  # (B,) g2(φ0)
    g2p: np.ndarray  # (B,) g2'(φ0)
    g2pp: np.ndarray  # (B,) g2''(φ0)


def gait(lam, phi0, *, j, alpha_gamma, delta, phi0_max) -> GaitTerms:
    """Gait (12) at phase λ (B,) and offset φ0 (B,).

    ``j`` is the column of joint indices 0..n-1 with shape (n, 1); ``alpha_gamma`` is α·γ1(i) as a
    scalar, (B,) or (n, 1) array (γ1 may vary along the body).
    """
    th = lam + j * delta
    a1 = alpha_gamma * np.sin(th)
    phid_l = alpha_gamma * np.cos(th)
    g, gp, gpp = g2(phi0, phi0_max)
    return GaitTerms(a1 + g, phid_l, a1, g, gp, gpp)


def alpha_bar(terms: GaitTerms, n: int):
    """ᾱ(λ) = ēᵀα1(λ)/(N-1) and ∂ᾱ/∂λ (the second λ-derivative is -ᾱ)."""
    return terms.a1.sum(axis=0) / n, terms.phid_l.sum(axis=0) / n


def x_lambda(phid, phid_l, Bbar, cpNm):
    """Xλ = cp/(Nm) φdᵀ B̄ ∂φd/∂λ (velocity controller, DESIGN.md §3)."""
    return cpNm * np.einsum("ib,ib->b", phid, Bbar @ phid_l)


def x_phi_tilde(phid, g2p, Bbar_e, cpNm):
    """X̃φ = cp/(Nm) φdᵀ B̄ ē g2'(φ0); ``Bbar_e`` = B̄ē as an (n, 1) column."""
    return cpNm * (phid * Bbar_e).sum(axis=0) * g2p
