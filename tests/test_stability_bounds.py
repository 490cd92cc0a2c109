"""Ultimate bounds over tail windows, time outside a ball, Lyapunov functions along a trajectory."""

import math

import numpy as np
import pytest
from usr_rs.params import TableI
from usr_rs.stability import bounds as B
from usr_rs.stability import lyapunov, tail_effect, time_outside_ball, ultimate_bound


def test_ultimate_bound_of_decaying_sine():
    t = np.linspace(0.0, 300.0, 3001)
    x = (0.1 + np.exp(-t / 10.0)) * np.sin(t)
    assert ultimate_bound(t, x, tail=100.0) == pytest.approx(0.1, rel=1e-3)
    # leading case axis; a diverged case reports inf
    xs = np.stack([x, 2 * x, np.where(t > 250, np.nan, x)])
    ub = ultimate_bound(t, xs, tail=50.0)
    assert ub[0] == pytest.approx(0.1, rel=1e-3) and ub[1] == pytest.approx(0.2, rel=1e-3)
    assert math.isinf(ub[2])
    te = tail_effect(t, x, (100.0, 50.0))
    assert set(te) == {100.0, 50.0} and te[50.0] <= te[100.0]


@pytest.mark.parametrize("tail", [0.0, -1.0, 1e6, math.nan])
def test_ultimate_bound_bad_tail(tail):
    t = np.linspace(0, 10, 11)
    with pytest.raises(ValueError, match="tail"):
        ultimate_bound(t, t, tail=tail)


def test_time_outside_ball():
    t = np.arange(0.0, 10.0, 0.5)
    x = np.where(t < 3.0, 2.0, 0.5)
    out = time_outside_ball(t, x, 1.0)
    assert out["time_outside"] == pytest.approx(3.0)
    assert out["entered_at"] == pytest.approx(3.0) and out["last_exit"] == pytest.approx(2.5)
    with pytest.raises(ValueError, match="radius"):
        time_outside_ball(t, x, -1.0)


def test_lyapunov_functions():
    t = np.linspace(0, 10, 101)
    tr = {
        "t": t,
        "z1": np.cos(t),
        "z2": np.sin(t),
        "y1": 0.1 * t,
        "y2": 0 * t,
        "y3": 0 * t,
        "Psi": 0.5 + 0 * t,
        "eR": 0.2 + 0 * t,
        "vbar_n": 0.3 + 0 * t,
        "ex": 3 + 0 * t,
        "ey": 4 + 0 * t,
    }
    V = lyapunov(tr, params=TableI(k_R=2.0), beta=0.5)
    assert np.allclose(V["V1"], 0.5)
    assert np.allclose(V["V2"], 0.5 * (0.1 * t) ** 2 + 2.0 * 0.5)
    assert np.allclose(V["V3"], V["V2"] + 0.5 * 0.2 * 0.1 * t)
    assert np.allclose(V["V4"], 0.045) and np.allclose(V["V5"], 12.5)
    # default β is the Q(β) maximiser of check_gains, inside (0, 0.04) for Table I
    Vd = lyapunov({**tr, "Vd": 0.08 + 0 * t}, params=TableI(vd_max=None))
    assert 0 < float(Vd["beta"]) < 0.04
    with pytest.raises(ValueError, match="beta"):
        lyapunov(tr, beta=-1.0)


def test_predicted_bounds_formulae():
    assert B.norm_bound_23(
        g1_m=1.0, ct=4.45, m=1.56, k_lambda1=2.0, k_lambda2=2.0, x_ratio=3.0, uphi_m=0.1
    ) == pytest.approx(1.0 / (4.45 / 1.56 + 2.0) + 0.15)
    assert B.sway_bound_47(v_alpha=0.004, x_m=1.0, r_m=0.01, cn=17.3, m=1.56) == pytest.approx(
        0.024 / (17.3 / 1.56)
    )
    eps = TableI().epsilon
    xm = B.x_m_bound(epsilon=eps, cn=17.3, m=1.56, lambda1=6.0, Vx=-0.08, vy_amp=0.02)
    eta = np.linspace(0, 2 * np.pi, 10001)
    X = eps * (17.3 / 1.56 - 6) + -0.08 * np.cos(eta) + 0.02 * np.sin(eta)
    assert np.abs(X).max() <= xm + 1e-12 and np.abs(X).max() == pytest.approx(xm, rel=1e-6)
