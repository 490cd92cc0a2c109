"""Sinusoidal gait (12) and the turning saturation g2.

    φd,i = α γ1(i) sin(λ + (i-1)δ) + g2(φ0),  i = 1..n = N-1,      g2(φ0) = φ0,max tanh(φ0/φ0,max)

All functions are batched in the *column* layout used throughout the ideal-case code: joint vectors
have shape (n, B), scalars per case have shape (B,), so per-case parameters (B,) broadcast over joints.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def g2(phi0, phi0_max):
    """g2, g2', g2'' of the turning saturation g2(φ0) = φ0,max tanh(φ0/φ0,max) (docs/ideal.md).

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


def phid_rate(terms: GaitTerms, dlam, dphi0):
    """φ̇d = ∂φd/∂λ λ̇ + g2'(φ0) φ̇0 (φ̈d: :func:`usr_rs.controllers.joint.reference_derivatives`)."""
    return terms.phid_l * dlam + terms.g2p * dphi0


def _cdot(x, y):
    """Column-wise dot products xᵀy of (n, B) arrays: (B,)."""
    return (x * y).sum(axis=0)


def x_lambda(phid, phid_l, Bbar, cpNm):
    """Xλ = cp/(Nm) φdᵀ B̄ ∂φd/∂λ (16), the gain of λ̇ in v̇t."""
    return cpNm * _cdot(phid, Bbar @ phid_l)


def x_phi_tilde(phid, g2p, Bbar_e, cpNm):
    """X̃φ = cp/(Nm) φdᵀ B̄ ē g2'(φ0) (16); ``Bbar_e`` = B̄ē as an (n, 1) column."""
    return cpNm * _cdot(phid, Bbar_e) * g2p


class VelocityGains(NamedTuple):
    """Xλ, X̃φ of (16) and their time derivatives along the closed loop (at φ̈0 = 0 for Ẋλ, X̃̇φ)."""

    X_l: np.ndarray
    dX_l: np.ndarray
    X_t: np.ndarray
    dX_t: np.ndarray


def velocity_gains(terms: GaitTerms, dphid, dlam, dphi0, Bbar, Bbar_e, cpNm) -> VelocityGains:
    """Xλ, Ẋλ, X̃φ, X̃̇φ; ``dphid`` = :func:`phid_rate`. With ∂²φd/∂λ² = -α1:

    Ẋλ = cp/(Nm)(φ̇dᵀB̄ ∂φd/∂λ - φdᵀB̄α1 λ̇),   X̃̇φ = cp/(Nm)(φ̇dᵀB̄ē g2' + φdᵀB̄ē g2'' φ̇0)
    """
    X_l = x_lambda(terms.phid, terms.phid_l, Bbar, cpNm)
    dX_l = cpNm * (_cdot(dphid, Bbar @ terms.phid_l) - _cdot(terms.phid, Bbar @ terms.a1) * dlam)
    X_t = x_phi_tilde(terms.phid, terms.g2p, Bbar_e, cpNm)
    dX_t = cpNm * (_cdot(dphid, Bbar_e) * terms.g2p + _cdot(terms.phid, Bbar_e) * terms.g2pp * dphi0)
    return VelocityGains(X_l, dX_l, X_t, dX_t)
