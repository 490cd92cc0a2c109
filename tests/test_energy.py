"""usr_rs.energy: analytic signals, batching, the work-energy balance of the multibody model in
vacuum (joint work = ΔT), and input validation."""

from __future__ import annotations

import numpy as np
import pytest
from usr_rs import energy as en
from usr_rs.mbs import SnakeMBS

# ------------------------------------------------------------------------------------------------
# analytic signals


def _periods(k: int = 5, per: int = 400) -> np.ndarray:
    return np.linspace(0.0, 2 * np.pi * k, k * per + 1)


def test_mean_power_of_sin_times_sin_is_one_half() -> None:
    t = _periods()
    u = np.sin(t)[:, None]
    P = en.joint_power(u, np.sin(t)[:, None])
    # the trapezoid rule is exact (to rounding) for trigonometric polynomials over whole periods
    assert en.mean_power(P, t) == pytest.approx(0.5, abs=1e-12)
    assert en.energy(P, t) == pytest.approx(0.5 * t[-1], abs=1e-10)
    assert en.mean_power(en.positive_power(u, np.sin(t)[:, None]), t) == pytest.approx(0.5, abs=1e-12)


def test_positive_part_of_sin_times_cos() -> None:
    """u = sin t, φ̇ = cos t: P = sin(2t)/2 has mean 0, its positive part mean 1/(2π)."""
    t = _periods(per=4000)
    u, v = np.sin(t)[:, None], np.cos(t)[:, None]
    assert en.mean_power(en.joint_power(u, v), t) == pytest.approx(0.0, abs=1e-12)
    # trapezoid error on the smooth pieces ≈ h²/12 · mean|P''| (the kinks sit on grid points)
    assert en.mean_power(en.positive_power(u, v), t) == pytest.approx(1 / (2 * np.pi), abs=5e-7)


def test_per_joint_positive_power_does_not_pass_energy_between_joints() -> None:
    u = np.tile([1.0, 1.0], (11, 1))
    v = np.tile([2.0, -2.0], (11, 1))  # joint 1 delivers 2 W, joint 2 absorbs 2 W
    assert np.all(en.joint_power(u, v) == 0.0)
    assert np.all(en.positive_power(u, v) == 2.0)
    assert np.all(en.positive_power(u, v, per_joint=False) == 0.0)
    assert en.joint_power(u, v, per_joint=True).shape == (11, 2)


def test_batched_leading_case_axis_matches_case_by_case() -> None:
    rng = np.random.default_rng(1)
    B, T, n = 3, 50, 4
    t = np.cumsum(rng.uniform(0.01, 0.1, T))
    u, v = rng.normal(size=(B, T, n)), rng.normal(size=(B, T, n))
    ex, ey = rng.normal(size=(B, T)), rng.normal(size=(B, T))
    px, py = np.cumsum(rng.normal(size=(B, T)), -1), np.cumsum(rng.normal(size=(B, T)), -1)
    m = en.energy_metrics(t=t, u=u, phi_dot=v, ex=ex, ey=ey, px=px, py=py, total_mass=2.0, radius=1.0)
    for i in range(B):
        mi = en.energy_metrics(
            t=t, u=u[i], phi_dot=v[i], ex=ex[i], ey=ey[i], px=px[i], py=py[i], total_mass=2.0, radius=1.0
        )
        for a, b in zip(m, mi, strict=True):
            assert a[i] == pytest.approx(float(b), rel=1e-14, nan_ok=True)
    assert len(m.as_dicts()) == B
    # (B, T) time axis is accepted as well
    assert np.allclose(en.mean_power(en.joint_power(u, v), np.tile(t, (B, 1))), m.mean_power)
    arr = en.energy_arrays(u, v, t)
    assert arr["power"].shape == arr["energy"].shape == (B, T)
    assert np.allclose(arr["energy"][:, -1], m.energy_pos)


def test_cumulative_energy_is_the_running_integral() -> None:
    t = np.linspace(0, 2, 201)
    E = en.cumulative_energy(3 * t**2, t)  # ∫ 3t² = t³; trapezoid error ≤ (T h²/12)·max|P''|
    assert E[0] == 0.0
    assert np.allclose(E, t**3, atol=2 * 6 * 1e-4 / 12 + 1e-12)


def test_window_restricts_the_mean() -> None:
    t = np.linspace(0, 10, 1001)
    P = np.where(t < 5, 1.0, 3.0)
    assert en.mean_power(P, t, window=(6.0, 10.0)) == pytest.approx(3.0)
    assert en.energy(P, t, window=(0.0, 4.0)) == pytest.approx(4.0)


def test_station_power_averages_only_inside_the_disc() -> None:
    t = np.linspace(0, 10, 1001)  # h = 0.01
    P = 1.0 + t
    ex, ey = 0.6 * t, 0.8 * t  # |e| = t
    # inside: samples t <= 5.00 (|e| < 5.005): mean of 1 + t over [0, 5] = 3.5, exact for linear P
    assert en.station_power(P, t, ex, ey, radius=5.005) == pytest.approx(3.5, rel=1e-12)
    assert en.time_on_station(t, ex, ey, radius=5.005) == pytest.approx(5.0, rel=1e-12)
    assert np.isnan(en.station_power(P, t, ex + 100, ey, radius=1.0))
    assert en.station_power(P, t, t, radius=5.005) == pytest.approx(3.5)  # ey=None: ex is |e|


def test_cost_of_transport_of_steady_travel() -> None:
    """P⁺ = P0 while moving at speed v for T: CoT = P0 T / (M v T) = P0 / (M v)."""
    t = np.linspace(0, 20, 401)
    P0, v, M = 2.5, 0.15, 15.6
    cot = en.cost_of_transport(np.full_like(t, P0), t, v * t * 0.6, v * t * 0.8, total_mass=M)
    assert cot == pytest.approx(P0 / (M * v), rel=1e-12)
    assert np.isnan(en.cost_of_transport(np.full_like(t, P0), t, 0 * t, 0 * t, total_mass=M))


def test_held_work_is_exact_for_piecewise_constant_loads() -> None:
    phi = np.array([[0.0, 0.0], [0.1, -0.2], [0.3, -0.1]])
    u = np.array([[2.0, 1.0], [-1.0, 3.0], [9.9, 9.9]])  # last sample unused
    assert en.held_work(u, phi) == pytest.approx(2 * 0.1 + 1 * (-0.2) + (-1) * 0.2 + 3 * 0.1)


# ------------------------------------------------------------------------------------------------
# work-energy balance of the multibody model in vacuum


def _vacuum_gait(dt: float, duration: float = 1.0, n: int = 6):
    """Prescribed joint motion (the gait (12) in joint angles) tracked by PD joint torques on the
    SnakeMBS, no fluid and no external loads, torques held over each step. Returns samples."""
    s = SnakeMBS(n, 0.03125, 0.00625, 0.01, 997.0)
    alpha, omega, delta = np.deg2rad(30), 2 * np.pi, np.deg2rad(40)
    kp, kd = 0.05, 0.005
    j = np.arange(n - 1)
    K = round(duration / dt)
    t = np.arange(K + 1) * dt
    us, vs, ps = np.empty((K + 1, n - 1)), np.empty((K + 1, n - 1)), np.empty((K + 1, n - 1))
    T0, T_max, w_step, w_ext = s.kinetic_energy(), 0.0, 0.0, 0.0
    for k in range(K + 1):
        phi_d = alpha * np.sin(omega * t[k] + j * delta)
        dphi_d = alpha * omega * np.cos(omega * t[k] + j * delta)
        ps[k], vs[k] = s.joint_angles(), s.joint_velocities()
        us[k] = kp * (phi_d - ps[k]) + kd * (dphi_d - vs[k])
        if k == 0:
            assert s.joint_power(us[k]) == pytest.approx(float(en.joint_power(us[k], vs[k])), abs=1e-15)
        if k < K:
            w = s.step(dt, us[k])
            w_step += w.joint
            w_ext += w.external
            T_max = max(T_max, s.kinetic_energy())
    return t, us, vs, ps, s.kinetic_energy() - T0, T_max, w_step, w_ext


def test_vacuum_joint_work_equals_kinetic_energy_change() -> None:
    """In vacuum the joints are the only source of work: ∫P dt = ΔT.

    - the exact work of the held torques (Σ StepWork.joint, and held_work from sampled φ) equals ΔT
      to RK4 accuracy (1e-8 of T_max);
    - the trapezoid of the held power from sampled u, φ̇ (``joint_energy(hold=True)``) converges to
      ΔT with order 2; the plain trapezoid of P_k = u_k·φ̇_k only with order 1 (its error is
      ≈ -(Δt/2)∫u̇·φ̇ dt, see docs/energy.md).
    """
    err_held, err_plain = [], []
    for dt in (1e-3, 5e-4):
        t, u, v, phi, dT, T_max, w_step, w_ext = _vacuum_gait(dt)
        assert w_ext == 0.0 and T_max > 0 and abs(w_step) > 1e-2 * T_max
        assert w_step == pytest.approx(dT, abs=1e-8 * T_max)
        assert float(en.held_work(u, phi)) == pytest.approx(w_step, abs=1e-12 * T_max)
        err_held.append(abs(float(en.joint_energy(u, v, t, hold=True)) - dT) / T_max)
        e_plain = float(en.energy(en.joint_power(u, v), t))
        assert e_plain == pytest.approx(float(en.joint_energy(u, v, t)), rel=1e-12)
        err_plain.append(abs(e_plain - dT) / T_max)
    assert err_held[1] < 1e-4, err_held
    assert 1.7 < np.log2(err_held[0] / err_held[1]) < 2.3, err_held
    assert 0.8 < np.log2(err_plain[0] / err_plain[1]) < 1.2, err_plain


# ------------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: en.joint_power(np.ones((3, 2)), np.ones((3, 3))), "u and phi_dot"),
        (lambda: en.joint_power("abc", np.ones(3)), "u must be a numeric"),
        (lambda: en.mean_power(np.ones(3), [0.0, 2.0, 1.0]), "t must be strictly increasing"),
        (lambda: en.mean_power(np.ones(3), [0.0, 1.0]), "t must have 3 samples"),
        (lambda: en.mean_power(np.ones(3), [0.0, 1.0, 2.0], window=(2.0, 1.0)), "window"),
        (lambda: en.mean_power(np.ones(3), [0.0, 1.0, 2.0], window=(5.0, 6.0)), "window"),
        (lambda: en.station_power(np.ones(3), [0, 1, 2], np.ones(3), radius=-1.0), "radius"),
        (lambda: en.station_power(np.ones(3), [0, 1, 2], np.ones(4), radius=1.0), "position error"),
        (lambda: en.cost_of_transport([1, 1], [0, 1], [0, 1], [0, 0], total_mass=0), "total_mass"),
        (lambda: en.path_length([0, 1], [0, 1, 2]), "px and py"),
        (lambda: en.held_work(np.ones((3, 2)), np.ones((2, 2))), "u and phi"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(call, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()
