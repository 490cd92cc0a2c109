"""Control-oriented model of the underwater snake robot, eq. (10), batched over cases.

N links, n = N-1 prismatic joints (displacements φ in metres; docs/ideal.md):

    φ̇ = v_φ,  η̇ = r
    ṗx = vt cos η - vn sin η + Vx,   ṗy = vt sin η + vn cos η + Vy(t)
    v̇_φ = -(cn/m) v_φ + (cp/m) vt A Dᵀ φ + (1/m) D Dᵀ u
    ṙ   = -λ1 r + λ2/(N-1) vt ēᵀφ
    v̇t  = -(ct/m) vt + 2cp/(Nm) (ēᵀφ) vn - cp/(Nm) φᵀ B̄ v_φ + r(Vx sin η - Vy cos η) - V̇y sin η
    v̇n  = -(cn/m) vn + 2cp/(Nm) (ēᵀφ) vt + r(Vx cos η + Vy sin η) - V̇y cos η

Layout: a batch of B cases is stored *column-wise*, state X of shape (nx, B) (one column per case),
so per-case coefficients of shape (B,) broadcast over rows and B̄ @ v_φ is one matmul for the batch.
The model state is (φ, v_φ, η, px, py, r, vt, vn): nx = 2n + 6 (see :data:`MODEL_STATES`).
The matrices D, A, (DDᵀ)⁻¹, D̄, B̄ = A D̄ come from the Rust core (``usr_rs._core.snake_matrices``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from usr_rs import _core

MODEL_STATES = ("phi", "vphi", "eta", "px", "py", "r", "vt", "vn")


@dataclass(frozen=True)
class Matrices:
    """Structural matrices for ``n_links`` links (n = n_links - 1 joints)."""

    n_links: int
    D: np.ndarray  # (n, N)
    A: np.ndarray  # (n, N)
    DDt: np.ndarray  # (n, n) D Dᵀ
    DDt_inv: np.ndarray  # (n, n)
    D_bar: np.ndarray  # (N, n) Dᵀ(DDᵀ)⁻¹
    B_bar: np.ndarray  # (n, n) A D̄
    ADt: np.ndarray  # (n, n) A Dᵀ
    Bbar_e: np.ndarray  # (n, 1) B̄ ē

    @property
    def n(self) -> int:
        return self.n_links - 1


@lru_cache(maxsize=16)
def matrices(n_links: int) -> Matrices:
    """The structural matrices of (10), computed by the Rust core and cached per link count."""
    if int(n_links) != n_links or n_links < 2:
        raise ValueError(f"n_links must be an integer >= 2, got {n_links!r}")
    mats = {k: np.asarray(v, dtype=float) for k, v in _core.snake_matrices(int(n_links))}
    D, A = mats["D"], mats["A"]
    out = Matrices(
        int(n_links),
        D,
        A,
        D @ D.T,
        mats["DDt_inv"],
        mats["D_bar"],
        mats["B_bar"],
        A @ D.T,
        mats["B_bar"].sum(axis=1, keepdims=True),
    )
    for a in (out.D, out.A, out.DDt, out.DDt_inv, out.D_bar, out.B_bar, out.ADt, out.Bbar_e):
        a.setflags(write=False)
    return out


@dataclass(frozen=True)
class Coefficients:
    """Model coefficients, each a float or a (B,) array (one value per case)."""

    n_links: int
    m: object
    ct: object
    cn: object
    cp: object
    lambda1: object
    lambda2: object


def model_rhs(X, u, t, coef: Coefficients, current, mats: Matrices | None = None, out=None):
    """Ẋ of model (10): X (2n+6, B) column-stacked states (extra rows below are ignored), u (n, B)
    joint forces or None (drift only: the u-free part, which is all the controllers' Lie derivatives
    need), ``current`` with ``Vx`` and ``vy(t)`` (:mod:`usr_rs.current`). Returns (2n+6, B), written
    into ``out`` when given."""
    mats = mats or matrices(coef.n_links)
    n = mats.n
    N = coef.n_links
    phi, vphi = X[:n], X[n : 2 * n]
    eta, _px, _py, r, vt, vn = X[2 * n : 2 * n + 6]
    m, cp = coef.m, coef.cp
    Vx = current.Vx
    Vy, dVy, _ = current.vy(t)
    se, ce = np.sin(eta), np.cos(eta)
    sum_phi = phi.sum(axis=0)
    if out is None:
        out = np.empty((2 * n + 6,) + X.shape[1:])
    out[:n] = vphi
    out[n : 2 * n] = -(coef.cn / m) * vphi + (cp / m) * vt * (mats.ADt @ phi)
    if u is not None:
        out[n : 2 * n] += (mats.DDt @ u) / m
    out[2 * n] = r
    out[2 * n + 1] = vt * ce - vn * se + Vx
    out[2 * n + 2] = vt * se + vn * ce + Vy
    out[2 * n + 3] = -coef.lambda1 * r + coef.lambda2 / (N - 1) * vt * sum_phi
    out[2 * n + 4] = (
        -(coef.ct / m) * vt
        + 2 * cp / (N * m) * sum_phi * vn
        - cp / (N * m) * (phi * (mats.B_bar @ vphi)).sum(axis=0)
        + r * (Vx * se - Vy * ce)
        - dVy * se
    )
    out[2 * n + 5] = (
        -(coef.cn / m) * vn + 2 * cp / (N * m) * sum_phi * vt + r * (Vx * ce + Vy * se) - dVy * ce
    )
    return out
