"""Model (10): structural matrices from the Rust core, the batched right-hand side against a naive
per-case implementation, the current terms of (10g-h), ε of (44), and the current models."""

import numpy as np
import pytest
from usr_rs.current import CallableCurrent, SinusoidalCurrent, check_current
from usr_rs.model import Coefficients, matrices, model_rhs
from usr_rs.params import TableI


@pytest.mark.parametrize("N", [2, 3, 8, 10])
def test_matrices_from_rust_core(N):
    M = matrices(N)
    n = N - 1
    assert M.D.shape == M.A.shape == (n, N)
    assert np.allclose(M.DDt_inv @ M.DDt, np.eye(n), atol=1e-12)
    assert np.allclose(M.D_bar, M.D.T @ M.DDt_inv, atol=1e-12)
    assert np.allclose(M.B_bar, M.A @ M.D_bar, atol=1e-12)
    assert np.allclose(M.Bbar_e[:, 0], M.B_bar.sum(axis=1))


def _naive_rhs(x, u, t, p: TableI, Vy, dVy):
    """Eq. (10) for one case, written element by element (independent of the batched code)."""
    N = p.n_links
    n = N - 1
    phi, vphi = x[:n], x[n : 2 * n]
    eta, _, _, r, vt, vn = x[2 * n :]
    D = np.zeros((n, N))
    A = np.zeros((n, N))
    for i in range(n):
        D[i, i], D[i, i + 1] = 1.0, -1.0
        A[i, i], A[i, i + 1] = 1.0, 1.0
    Dbar = D.T @ np.linalg.inv(D @ D.T)
    Bbar = A @ Dbar
    s_phi = sum(phi)
    out = np.empty_like(x)
    out[:n] = vphi
    out[n : 2 * n] = -p.cn / p.m * vphi + p.cp / p.m * vt * (A @ D.T @ phi) + (D @ D.T @ u) / p.m
    out[2 * n] = r
    out[2 * n + 1] = vt * np.cos(eta) - vn * np.sin(eta) + p.Vx
    out[2 * n + 2] = vt * np.sin(eta) + vn * np.cos(eta) + Vy
    out[2 * n + 3] = -p.lambda1 * r + p.lambda2 / (N - 1) * vt * s_phi
    out[2 * n + 4] = (
        -p.ct / p.m * vt
        + 2 * p.cp / (N * p.m) * s_phi * vn
        - p.cp / (N * p.m) * phi @ Bbar @ vphi
        + r * (p.Vx * np.sin(eta) - Vy * np.cos(eta))
        - dVy * np.sin(eta)
    )
    out[2 * n + 5] = (
        -p.cn / p.m * vn
        + 2 * p.cp / (N * p.m) * s_phi * vt
        + r * (p.Vx * np.cos(eta) + Vy * np.sin(eta))
        - dVy * np.cos(eta)
    )
    return out


def test_batched_rhs_matches_naive_per_case():
    rng = np.random.default_rng(3)
    plist = [
        TableI(m=1.56, cp=35.7),
        TableI(m=2.0, ct=3.0, cn=20.0, cp=30.0, lambda1=4.0, lambda2=100.0, Vx=-0.1),
    ]
    n = 9
    B = len(plist)
    X = rng.normal(size=(2 * n + 6, B))
    U = rng.normal(size=(n, B))
    cur = SinusoidalCurrent(np.array([p.Vx for p in plist]), 0.03, 0.2)
    coef = Coefficients(
        10, *(np.array([getattr(p, k) for p in plist]) for k in ("m", "ct", "cn", "cp", "lambda1", "lambda2"))
    )
    t = 2.7
    got = model_rhs(X, U, t, coef, cur)
    Vy, dVy, _ = cur.vy(t)
    for b, p in enumerate(plist):
        ref = _naive_rhs(X[:, b], U[:, b], t, p, Vy, dVy)
        assert np.allclose(got[:, b], ref, rtol=1e-12, atol=1e-12)
    drift = model_rhs(X, None, t, coef, cur)
    assert np.allclose(got[n : 2 * n] - drift[n : 2 * n], (matrices(10).DDt @ U) / coef.m, atol=1e-12)


def test_current_terms_are_the_rotation_of_the_current_into_the_body_frame():
    # (10g-h): with V the current and (t̂, n̂) the body axes, the current terms of v̇t, v̇n must be
    # -d/dt(Vᵀt̂(η)) and -d/dt(Vᵀn̂(η)) (velocities relative to the current). Checked by differencing.
    p = TableI()
    cur = SinusoidalCurrent(p.Vx, 0.05, 0.7)
    n = 9
    coef = Coefficients(10, p.m, p.ct, p.cn, p.cp, p.lambda1, p.lambda2)
    eta, r, t = 0.4, 0.3, 1.9
    x = np.zeros((2 * n + 6, 1))
    x[2 * n], x[2 * n + 3] = eta, r  # φ = v_φ = 0, vt = vn = 0: only current terms remain
    d = model_rhs(x, None, t, coef, cur)

    def V_body(s):
        Vy = cur.vy(t + s)[0]
        e = eta + r * s
        return p.Vx * np.cos(e) + Vy * np.sin(e), -p.Vx * np.sin(e) + Vy * np.cos(e)

    h = 1e-5
    dt_, dn_ = ((a - b) / (2 * h) for a, b in zip(V_body(h), V_body(-h), strict=True))
    assert d[2 * n + 4, 0] == pytest.approx(-dt_, rel=1e-7)
    assert d[2 * n + 5, 0] == pytest.approx(-dn_, rel=1e-7)


def test_epsilon_table_i():
    # ε = -2(N-1)cp/(N m λ2) = -0.343 m for Table I (eq. 44)
    p = TableI()
    assert p.epsilon == pytest.approx(-2 * 9 * 35.7 / (10 * 1.56 * 120))
    assert round(p.epsilon, 3) == -0.343


def test_sinusoidal_current_derivatives():
    c = SinusoidalCurrent(-0.08, 0.02, 0.2)
    t, h = 3.1, 1e-4
    Vy, dVy, ddVy = c.vy(t)
    assert Vy == pytest.approx(-0.02 * np.sin(0.2 * t))
    assert dVy == pytest.approx((c.vy(t + h)[0] - c.vy(t - h)[0]) / (2 * h), rel=1e-7)
    assert ddVy == pytest.approx((c.vy(t + h)[1] - c.vy(t - h)[1]) / (2 * h), rel=1e-6)


def test_check_current_rejects_bad_currents():
    with pytest.raises(TypeError, match="Vx"):
        check_current(object())
    with pytest.raises(ValueError, match="non-finite dVy"):
        check_current(CallableCurrent(-0.08, lambda t: 0.0, lambda t: np.nan, lambda t: 0.0))
