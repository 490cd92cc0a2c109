"""Controllers: closed-loop identities (14), (20), (31) at random states, derivatives of the guidance
references, the reference filter, Xλ < 0, the saturations, and the singular-point guards.

Time derivatives "along the closed loop" are computed independently of the controllers' chain rules:
an 8th-order central difference of the state function h along the vector field f,

    Lf h(X, t) = d/ds h(X + s f(X, t), t + s) |_{s=0},

which is exactly ∇h·f + ∂h/∂t (f is frozen at (X, t)). Its error is ~1e-13 relative here.
"""

import math

import numpy as np
import pytest
from scipy import signal
from usr_rs.controllers import filters
from usr_rs.controllers.gait import g2, gait, phid_rate, velocity_gains, x_lambda, x_phi_tilde
from usr_rs.controllers.guidance import guidance, point, position_point, saturate
from usr_rs.ideal import ClosedLoop, SingularityError, simulate
from usr_rs.model import matrices
from usr_rs.params import TableI

REL = 1e-9  # required relative accuracy of the identities


def lie(h, f, X, t, s=1e-3):
    """8th-order central difference of h along the field f at (X, t)."""
    F = f(X, t)
    acc = 0.0
    for k, ck in enumerate((4 / 5, -1 / 5, 4 / 105, -1 / 280), 1):
        acc = acc + ck * (h(X + k * s * F, t + k * s) - h(X - k * s * F, t - k * s))
    return acc / s


def random_states(f: ClosedLoop, rng, B):
    n = f.n
    X = np.zeros((f.nx, B))
    X[:n] = rng.normal(0, 0.05, (n, B))
    X[n : 2 * n] = rng.normal(0, 0.1, (n, B))
    X[2 * n] = rng.uniform(-0.5, 0.5, B)  # η
    X[2 * n + 1] = rng.uniform(-3, -1, B)  # px
    X[2 * n + 2] = rng.uniform(-1, 1, B)  # py
    X[2 * n + 3] = rng.normal(0, 0.05, B)  # r
    X[2 * n + 4] = rng.uniform(0.05, 0.2, B)  # vt
    X[2 * n + 5] = rng.normal(0, 0.02, B)  # vn
    X[2 * n + 6] = rng.uniform(0, 2 * np.pi, B)  # λ
    X[2 * n + 7] = rng.uniform(1, 4, B)  # λ̇
    X[2 * n + 8] = rng.normal(0, 0.05, B)  # φ0
    X[2 * n + 9] = rng.normal(0, 0.05, B)  # φ̇0
    X[2 * n + 10 :] = rng.normal(0, 0.01, (3, B))  # filter
    return X


def loop_at(mode, seed, t):
    """A random batch (:func:`batch`) at random states (:func:`random_states`), same seed for both."""
    rng = np.random.default_rng(seed)
    f = batch(mode, rng)
    return f, random_states(f, rng, f.B), t


def batch(mode, rng, B=6, **kw):
    ks = rng.uniform(0.02, 0.2, B)
    vms = [None, 0.15, 0.3, 0.2, 0.12, None][:B]  # some cases in the saturated branch of Vd
    plist = [TableI(k=float(k), derivatives=mode, vd_max=vm, **kw) for k, vm in zip(ks, vms, strict=True)]
    return ClosedLoop(plist)


def independent_terms(f: ClosedLoop, X, t):
    """Xλ, X̃φ, φd, φ̇d, Vd, eR, g1, g3 recomputed here from the state (not from the controllers)."""
    bp, M, n = f.bp, matrices(f.bp.n_links), f.n
    N = n + 1
    phi, vphi = X[:n], X[n : 2 * n]
    eta, px, py, r, vt, vn, lam, dlam, phi0, dphi0 = X[2 * n : 2 * n + 10]
    j = np.arange(n)[:, None]
    M0 = bp.phi0_max
    phid = bp.alpha * np.sin(lam + j * bp.delta) + M0 * np.tanh(phi0 / M0)
    dphid_dl = bp.alpha * np.cos(lam + j * bp.delta)
    g2p = 1.0 / np.cosh(phi0 / M0) ** 2
    dphid = dphid_dl * dlam + g2p * dphi0
    cpNm = bp.cp / (N * bp.m)
    Xl = cpNm * np.einsum("ib,ij,jb->b", phid, M.B_bar, dphid_dl)
    Xt = cpNm * np.einsum("ib,ij,j->b", phid, M.B_bar, np.ones(n)) * g2p
    ex = px + bp.epsilon * np.cos(eta) - bp.xd
    ey = py + bp.epsilon * np.sin(eta) - bp.yd
    ux, uy = -bp.k * ex, -bp.k * ey
    rho = np.hypot(ux - bp.Vx, uy)
    Vd = saturate(rho, 0 * rho, 0 * rho, bp.vd_max, bp.vd_knee)[0]
    eR = np.sin(eta - np.arctan2(uy, ux - bp.Vx))
    g1 = -cpNm * (
        np.einsum("ib,ij,jb->b", phi, M.B_bar, vphi) - np.einsum("ib,ij,jb->b", phid, M.B_bar, dphid)
    )
    z1 = vt - Vd
    g3 = bp.lambda2 / (N - 1) * ((z1 + Vd) * (phi - phid).sum(0) + z1 * phid.sum(0))
    return dict(Xl=Xl, Xt=Xt, phid=phid, dphid=dphid, Vd=Vd, eR=eR, g1=g1, g3=g3, z1=z1, g2p=g2p)


def _sig(f, name):
    return lambda X, t: f.signals(X, t)[name]


def _close(a, b, rel=REL):
    scale = np.maximum(np.abs(b), np.abs(b).max() * 1e-3)
    assert np.all(np.abs(a - b) <= rel * scale), f"max rel err {np.max(np.abs(a - b) / scale):.2e}"


@pytest.mark.parametrize("mode", ["exact", "lpf"])
def test_velocity_closed_loop_is_eq20(mode):
    f, X, t = loop_at(mode, 11, 7.3)
    S, I = f.signals(X, t), independent_terms(f, X, t)
    _close(S["z1"], I["z1"], 1e-14)
    bp = f.bp
    z1, z2 = S["z1"], S["z2"]
    uphi = f(X, t)[2 * f.n + 9]  # φ̈0 as integrated
    dz1 = lie(_sig(f, "z1"), f, X, t)
    dz2 = lie(_sig(f, "z2"), f, X, t)
    _close(dz1, -(bp.ct / bp.m + bp.k_lambda1) * z1 - I["Xl"] * z2 + I["g1"])
    _close(dz2, -bp.k_lambda2 * z2 + I["Xl"] * z1 + I["Xt"] / I["Xl"] * uphi)
    assert np.all(np.abs(I["g1"]) > 1e-6)  # random states have φ̃ ≠ 0: g1 is really exercised


def test_attitude_closed_loop_is_eq31_exact_mode():
    f, X, t = loop_at("exact", 12, 3.1)
    S, I = f.signals(X, t), independent_terms(f, X, t)
    bp, n = f.bp, f.n
    r, rf = X[2 * n + 3], X[2 * n + 10]
    y1 = r - rf  # exact mode: rd enters through the reference filter
    W = bp.lambda2 * I["Vd"]
    # χ1 and y2 rebuilt here; χ2 from an independent derivative of χ1
    abar = bp.alpha * np.sin(X[2 * n + 6] + np.arange(n)[:, None] * bp.delta).sum(0) / n
    chi1 = (bp.lambda1 * rf + X[2 * n + 11] - bp.K1 * y1 - bp.k_R * I["eR"]) / W - abar
    g2v = bp.phi0_max * np.tanh(X[2 * n + 8] / bp.phi0_max)
    y2 = g2v - chi1
    dchi1 = lie(lambda X, t: f.signals(X, t)["chi1"], f, X, t)
    chi2 = (dchi1 - W * y1 - bp.K2 * y2) / I["g2p"]
    y3 = X[2 * n + 9] - chi2
    _close(S["y1"], y1, 1e-13)
    _close(S["y2"], y2, 1e-12)
    _close(S["y3"], y3, 1e-9)
    dy = [lie(_sig(f, k), f, X, t) for k in ("y1", "y2", "y3")]
    _close(dy[0], -(bp.lambda1 + bp.K1) * y1 + W * y2 - bp.k_R * I["eR"] + I["g3"])
    _close(dy[1], I["g2p"] * y3 - W * y1 - bp.K2 * y2)
    _close(dy[2], -I["g2p"] * y2 - bp.K3 * y3)


def test_attitude_closed_loop_lpf_mode():
    # lpf mode: (31b-c) exact; (31a) up to the filter error λ2 Vd (χ̂1 - χ1)
    f, X, t = loop_at("lpf", 13, 5.0)
    S, I = f.signals(X, t), independent_terms(f, X, t)
    bp, n = f.bp, f.n
    W = bp.lambda2 * I["Vd"]
    y1, y2, y3 = S["y1"], S["y2"], S["y3"]
    dy = [lie(_sig(f, k), f, X, t) for k in ("y1", "y2", "y3")]
    filt_err = W * (X[2 * n + 10] - S["chi1"])
    _close(dy[0], -(bp.lambda1 + bp.K1) * y1 + W * y2 - bp.k_R * I["eR"] + I["g3"] + filt_err)
    _close(dy[1], I["g2p"] * y3 - W * y1 - bp.K2 * y2)
    _close(dy[2], -I["g2p"] * y2 - bp.K3 * y3)
    assert np.all(np.abs(filt_err) > 1e-3)  # the filter error term is really there


@pytest.mark.parametrize("mode", ["exact", "lpf"])
def test_joint_errors_obey_eq14(mode):
    f, X, t = loop_at(mode, 14, 1.0)
    n, bp = f.n, f.bp

    def phit(X, t):
        return X[:n] - independent_terms(f, X, t)["phid"]

    def dphit(X, t):
        return X[n : 2 * n] - independent_terms(f, X, t)["dphid"]

    _close(lie(phit, f, X, t), dphit(X, t), 1e-10)
    lhs = lie(dphit, f, X, t) + bp.k_phi1 * dphit(X, t) + bp.k_phi2 * phit(X, t)
    assert np.max(np.abs(lhs)) < 1e-9 * np.max(np.abs(bp.k_phi2 * phit(X, t)))


@pytest.mark.parametrize("mode", ["exact", "lpf"])
def test_guidance_reference_derivatives(mode):
    f, X, t = loop_at(mode, 15, 2.0)
    S = f.signals(X, t)
    _close(lie(_sig(f, "etad"), f, X, t), S["rd"])
    _close(lie(_sig(f, "rd"), f, X, t), S["drd"])
    _close(lie(_sig(f, "Vd"), f, X, t), S["dVd"])
    _close(lie(_sig(f, "dVd"), f, X, t), S["ddVd"], 1e-8)
    _close(lie(_sig(f, "ex"), f, X, t), S["dex"])
    _close(lie(_sig(f, "ey"), f, X, t), S["dey"])


@pytest.mark.parametrize("N, delta_deg", [(10, 40.0), (8, 60.0)])
def test_x_lambda_negative_over_a_gait_period(N, delta_deg):
    p = TableI(n_links=N, delta_deg=delta_deg)
    M = matrices(N)
    lam = np.linspace(0, 2 * np.pi, 721)
    j = np.arange(N - 1)[:, None]
    cpNm = p.cp / (N * p.m)
    for phi0 in (0.0, 0.03, -0.03):
        t = gait(lam, np.full_like(lam, phi0), j=j, alpha_gamma=p.alpha, delta=p.delta, phi0_max=p.phi0_max)
        Xl = x_lambda(t.phid, t.phid_l, M.B_bar, cpNm)
        assert np.all(Xl < 0), (N, delta_deg, phi0, Xl.max())
        assert np.min(np.abs(Xl)) > 10 * p.x_lambda_min
    if (N, delta_deg) == (10, 40.0):  # 9δ = 360°: Xλ does not depend on λ at φ0 = 0
        t = gait(lam, 0 * lam, j=j, alpha_gamma=p.alpha, delta=p.delta, phi0_max=p.phi0_max)
        Xl = x_lambda(t.phid, t.phid_l, M.B_bar, cpNm)
        assert np.ptp(Xl) < 1e-12


def test_g2_and_its_derivatives():
    x = np.linspace(-0.5, 0.5, 101)
    h = 1e-6
    g, gp, gpp = g2(x, 0.126)
    assert np.all(np.abs(g) < 0.126) and np.all(gp > 0)
    assert np.allclose(gp, (g2(x + h, 0.126)[0] - g2(x - h, 0.126)[0]) / (2 * h), atol=1e-7)
    assert np.allclose(gpp, (g2(x + h, 0.126)[1] - g2(x - h, 0.126)[1]) / (2 * h), atol=1e-5)


def test_vd_saturation_is_c2_bounded_and_identity_below_the_knee():
    vmax, knee = 0.3, 0.5
    rho = np.linspace(0.0, 2.0, 20001)
    one = np.ones_like(rho)
    v, d1, d2 = saturate(rho, one, 0 * rho, vmax, knee)  # σ, σ' (drho = 1), σ'' (from drho² term)
    assert np.all(v < vmax) and np.all(np.diff(v) > 0)
    below = rho <= knee * vmax
    assert np.array_equal(v[below], rho[below])
    # continuity of σ, σ', σ'' across the knee
    i = np.searchsorted(rho, knee * vmax)
    for arr, tol in ((v, 3e-4), (d1, 1e-3), (d2, 5e-2)):  # grid step 1e-4; σ‴ ≈ -89 at the knee
        assert abs(arr[i + 1] - arr[i - 1]) < tol
    assert np.allclose(np.gradient(v, rho)[1:-1], d1[1:-1], atol=1e-4)
    assert np.allclose(np.gradient(d1, rho)[2:-2], d2[2:-2], atol=1e-2)


def test_reference_filter():
    w = 10.0
    A, Bm, C, D = filters.state_space(w)
    assert -(C @ np.linalg.solve(A, Bm))[0, 0] == pytest.approx(1.0)  # DC gain 1
    assert np.all(np.linalg.eigvals(A).real < 0)
    # the filter states integrated with the library's jerk equal the output of H, sH, s²H (scipy)
    t = np.linspace(0, 3, 3001)
    u = np.sin(3 * t) + (t > 1.0)
    c0, c1, c2 = filters.coefficients(w)
    den = [1.0, c2, c1, c0]
    x = np.zeros(3)
    states = [x.copy()]
    for i in range(len(t) - 1):  # RK4 with the input held at the left end (as lsim's zoh)
        h, ui = t[i + 1] - t[i], u[i]

        def fx(x, ui=ui):
            return np.array([x[1], x[2], filters.jerk(x[0], x[1], x[2], ui, w)])

        k1 = fx(x)
        k2 = fx(x + h / 2 * k1)
        k3 = fx(x + h / 2 * k2)
        k4 = fx(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x.copy())
    states = np.array(states)
    for k, num in enumerate(([c0], [c0, 0.0], [c0, 0.0, 0.0])):
        _, y, _ = signal.lsim((num, den), u, t, interp=False)
        assert np.max(np.abs(states[:, k] - y)) < 1e-6 * max(1.0, np.max(np.abs(y)))
    _, y, _ = signal.lsim((A, Bm, C, D), np.ones_like(t), t)
    assert np.allclose(y, filters.step_response(t, w), atol=1e-8)
    assert np.all(np.diff(filters.step_response(t, w)) >= 0)  # ζ = 1: no overshoot


# ---- singular points -------------------------------------------------------------------------------


def test_start_with_current_too_strong_for_the_approach_is_a_value_error():
    with pytest.raises(ValueError, match=r"ux - Vx .* <= 0 .*Vx = 0\.2 m/s, k = 0\.05.*x0 = -2\.34"):
        simulate(TableI(Vx=0.2), t_end=1.0)


@pytest.mark.parametrize(
    "params, states, code, quantity",
    [
        (TableI(), {"phi0": 0.6}, 3, "g2'"),
        (TableI(x_lambda_min=1.0), None, 2, "X_lambda"),
        (TableI(vd_min=0.25), None, 1, "Vd < vd_min"),
        (TableI(), {"eta": math.pi - 0.25}, 4, "Psi"),
    ],
)
def test_singular_points_are_reported_not_nan(params, states, code, quantity):
    run = simulate(params, initial_states=states, t_end=0.5)
    assert run.status.tolist() == [code] and quantity in run.reason[0]
    assert run.fail_time[0] == 0.0 and run.warnings
    for k, v in run.arrays.items():
        assert np.all(np.isfinite(v)), k
    with pytest.raises(SingularityError, match=r"case 0 at t = 0\.000 s") as e:
        simulate(params, initial_states=states, t_end=0.5, on_singularity="raise")
    assert isinstance(e.value, ValueError) and quantity in e.value.quantity


def test_a_stopped_case_does_not_disturb_the_others():
    good = simulate(TableI(), t_end=2.0)
    both = simulate(TableI(), initial_states={"phi0": np.array([0.0, 0.6])}, t_end=2.0)
    assert both.status.tolist() == [0, 3]
    assert np.array_equal(both["px"][0], good["px"][0])
    assert np.all(both["px"][1] == both["px"][1][0])  # frozen at its last regular state


def test_singularity_during_the_run_is_caught():
    # g2 driven to its bound by a large turning command: stop when g2' < g2_prime_min
    run = simulate(TableI(g2_prime_min=0.9), initial_states={"phi0": 0.0, "dphi0": 0.2}, t_end=3.0)
    assert run.status[0] == 3 and 0.0 < run.fail_time[0] < 3.0
    g2p = run["g2_prime"][0]
    assert np.all(g2p >= 0.9 - 0.02)  # never integrated far beyond the guard


def test_guidance_one_gain_is_both_gains_bit_for_bit():
    rng = np.random.default_rng(21)
    e = [rng.uniform(-2, 2, 7) for _ in range(6)]
    a = guidance(*e, k=0.07, Vx=-0.08, vd_max=0.3, knee=0.5)
    b = guidance(*e, kx=0.07, ky=0.07, Vx=-0.08, vd_max=0.3, knee=0.5)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    with pytest.raises(TypeError, match="not both"):
        guidance(*e, k=0.1, kx=0.1, ky=0.1, Vx=-0.08)
    with pytest.raises(TypeError, match="needs a gain"):
        guidance(*e, kx=0.1, Vx=-0.08)


def test_guidance_separate_gains_formulas_and_derivatives():
    # ux = -kx ex, uy = -ky ey, a = ux - Vx, rd = (a u̇y - uy u̇x)/(a² + uy²); derivatives along a
    # smooth (ex, ey)(t) checked against central differences
    kx, ky, Vx = 0.1, 0.25, -0.05

    def traj(t):
        ex = -1.5 + 0.3 * np.sin(0.7 * t)
        ey = 0.4 * np.cos(0.5 * t)
        return (ex, 0.21 * np.cos(0.7 * t), -0.147 * np.sin(0.7 * t), ey, -0.2 * np.sin(0.5 * t),
                -0.1 * np.cos(0.5 * t))  # fmt: skip

    t = np.linspace(0.0, 10.0, 9)
    g = guidance(*traj(t), kx=kx, ky=ky, Vx=Vx)
    ex, dex, _, ey, dey, _ = traj(t)
    ux, uy = -kx * ex, -ky * ey
    a = ux - Vx
    np.testing.assert_allclose(g.a, a, rtol=1e-15)
    np.testing.assert_allclose(g.b, uy, rtol=1e-15)
    np.testing.assert_allclose(g.Vd, np.hypot(a, uy), rtol=1e-14)
    np.testing.assert_allclose(g.etad, np.arctan2(uy, a), rtol=1e-14)
    np.testing.assert_allclose(g.rd, (a * (-ky * dey) - uy * (-kx * dex)) / (a * a + uy * uy), rtol=1e-13)
    h = 1e-5
    gp, gm = guidance(*traj(t + h), kx=kx, ky=ky, Vx=Vx), guidance(*traj(t - h), kx=kx, ky=ky, Vx=Vx)
    for val, der in (("etad", "rd"), ("rd", "drd"), ("Vd", "dVd"), ("dVd", "ddVd")):
        fd = (getattr(gp, val) - getattr(gm, val)) / (2 * h)
        np.testing.assert_allclose(getattr(g, der), fd, rtol=1e-6, atol=1e-9)


def test_position_point_without_derivatives():
    ex, dex, ddex, ey, dey, ddey = position_point(1.0, 2.0, 0.6, 0.8, eps=-0.5, xd=0.25, yd=-1.0)
    assert (ex, ey) == (1.0 - 0.5 * 0.6 - 0.25, 2.0 - 0.5 * 0.8 + 1.0)
    assert dex == dey == ddex == ddey == 0.0
    assert point(1.0, 2.0, 0.6, 0.8, -0.5) == (1.0 - 0.5 * 0.6, 2.0 - 0.5 * 0.8)


def test_velocity_gains_are_the_time_derivatives_of_x_lambda_and_x_phi_tilde():
    p = TableI(n_links=8, delta_deg=60.0)  # Xλ depends on λ here (not for 9δ = 360°)
    M = matrices(p.n_links)
    j = np.arange(p.n_links - 1)[:, None]
    cpNm = p.cp / (p.n_links * p.m)
    lam0, dlam, phi00, dphi0 = np.array([0.3, 2.0]), np.array([1.1, -0.4]), np.array([0.01, -0.02]), 0.05

    def at(t):
        lam, phi0 = lam0 + dlam * t, phi00 + dphi0 * t
        gt = gait(lam, phi0, j=j, alpha_gamma=p.alpha, delta=p.delta, phi0_max=p.phi0_max)
        return gt, velocity_gains(gt, phid_rate(gt, dlam, dphi0), dlam, dphi0, M.B_bar, M.Bbar_e, cpNm)

    gt, vg = at(0.0)
    assert np.array_equal(vg.X_l, x_lambda(gt.phid, gt.phid_l, M.B_bar, cpNm))
    assert np.array_equal(vg.X_t, x_phi_tilde(gt.phid, gt.g2p, M.Bbar_e, cpNm))
    h = 1e-6
    (_, vp), (_, vm) = at(h), at(-h)
    np.testing.assert_allclose(vg.dX_l, (vp.X_l - vm.X_l) / (2 * h), rtol=1e-6)
    # X̃̇φ at φ̈0 = 0: φ0 moves linearly here, so it is the full derivative
    np.testing.assert_allclose(vg.dX_t, (vp.X_t - vm.X_t) / (2 * h), rtol=1e-6)
