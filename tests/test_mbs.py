"""usr_rs.mbs through the Rust binding: conservation laws, kinematics (61)/(62), work-energy,
rigid rotation, convergence order, input validation."""

from __future__ import annotations

import numpy as np
import pytest
from usr_rs.mbs import SnakeMBS, StepWork

A, C, RHO = 0.03125, 0.01, 997.0
B = 0.2 * A


def table_ii(n: int = 8, **kw) -> SnakeMBS:
    return SnakeMBS(n, A, B, C, RHO, **kw)


def wiggly(s: SnakeMBS, rate: float = 1.0) -> None:
    n = s.n_links
    i = np.arange(n)
    s.set_state(
        [0.4, 0.2],
        0.5 * np.sin(0.8 * i),
        [0.1 * rate, -0.05 * rate],
        1.5 * rate * np.cos(1.3 * i + 0.4),
    )


def test_table_ii_mass_and_geometry() -> None:
    s = table_ii()
    assert s.mass == pytest.approx(RHO * np.pi * A * B)
    assert s.mass == pytest.approx(0.61, abs=0.005)
    assert s.inertia == pytest.approx(s.mass * (A**2 + B**2) / 4)
    assert s.half_length == pytest.approx(A + C)


def test_from_params_table_ii() -> None:
    from usr_rs.params import TableII

    p = TableII()
    s = SnakeMBS.from_params(p)
    assert s.n_links == p.n_links
    assert s.half_length == pytest.approx(p.a + p.c)


@pytest.mark.parametrize("n", [2, 8, 10])
def test_free_floating_conserves_momenta_energy_and_cm_drifts_uniformly(n: int) -> None:
    # RK4, dt = 1 ms, 1 s: P exact (1e-13), L and T to 1e-9 relative.
    s = table_ii(n)
    wiggly(s)
    st0 = s.state
    p0, l0, t0 = s.linear_momentum(), s.angular_momentum(), s.kinetic_energy()
    u = np.zeros(n - 1)
    for _ in range(1000):
        s.step(1e-3, u)
    l_scale = s.mass * s.half_length**2 * n * 1.5
    np.testing.assert_allclose(s.linear_momentum(), p0, atol=1e-13)
    assert abs(s.angular_momentum() - l0) < 1e-9 * l_scale
    assert abs(s.kinetic_energy() - t0) < 1e-9 * t0
    np.testing.assert_allclose(s.state["p_cm"], st0["p_cm"] + st0["p_cm_dot"] * s.time, atol=1e-12)
    assert np.linalg.norm(s.state["theta"] - st0["theta"]) > 0.1


def test_internal_torques_leave_cm_at_rest_and_angular_momentum_zero() -> None:
    n = 8
    s = table_ii(n)
    wiggly(s, rate=0.0)
    p0 = s.state["p_cm"].copy()
    dt = 1e-3
    l_max = 0.0
    for k in range(1000):
        t = (k + 0.5) * dt
        u = 2e-3 * np.sin(2 * np.pi * t + 0.9 * np.arange(n - 1))
        s.step(dt, u)
        l_max = max(l_max, abs(s.angular_momentum()))
    np.testing.assert_allclose(s.state["p_cm"], p0, atol=1e-14)
    np.testing.assert_allclose(s.linear_momentum(), 0.0, atol=1e-14)
    assert np.linalg.norm(s.joint_velocities()) > 0.1
    l_scale = s.mass * s.half_length**2 * np.linalg.norm(s.state["theta_dot"])
    assert l_max < 1e-10 * l_scale


def forward_kinematics(l: float, x1: float, y1: float, theta: np.ndarray) -> np.ndarray:
    """Independent chain: walk from link 1's CM through each joint (tail → head)."""
    pts = [np.array([x1, y1])]
    for i in range(len(theta) - 1):
        joint = pts[-1] + l * np.array([np.cos(theta[i]), np.sin(theta[i])])
        pts.append(joint + l * np.array([np.cos(theta[i + 1]), np.sin(theta[i + 1])]))
    return np.array(pts)


@pytest.mark.parametrize("n", [2, 5, 8, 20])
def test_eq61_eq62_match_link_by_link_forward_kinematics(n: int) -> None:
    rng = np.random.default_rng(7)
    theta = rng.uniform(-1.5, 1.5, n)
    s = table_ii(n)
    l = s.half_length
    pts = forward_kinematics(l, 0.3, -0.7, theta)
    s.set_state(pts.mean(axis=0), theta)
    poses = s.link_poses()
    np.testing.assert_allclose(poses[:, :2], pts, atol=1e-14)
    np.testing.assert_allclose(poses[:, 2], theta)
    assert s.heading() == pytest.approx(theta.mean())
    np.testing.assert_allclose(s.joint_angles(), np.diff(theta), atol=1e-15)
    # velocities of (61) against a finite difference of the independent chain
    theta_dot = rng.normal(size=n)
    p_dot = np.array([0.2, -0.1])
    s.set_state(pts.mean(axis=0), theta, p_dot, theta_dot)
    h = 1e-6

    def chain(t: float) -> np.ndarray:
        q = forward_kinematics(l, 0.0, 0.0, theta + theta_dot * t)
        return q - q.mean(axis=0) + p_dot * t

    fd = (chain(h) - chain(-h)) / (2 * h)
    v = s.link_velocities()
    np.testing.assert_allclose(v[:, :2], fd, atol=1e-8)
    np.testing.assert_allclose(v[:, 2], theta_dot)
    q, qd = s.generalized_coordinates()
    np.testing.assert_allclose(q[:2], pts.mean(axis=0), atol=1e-14)
    np.testing.assert_allclose(q[2:], np.concatenate([[theta[0]], np.diff(theta)]), atol=1e-14)
    np.testing.assert_allclose(qd[3:], np.diff(theta_dot), atol=1e-14)


def test_straight_chain_rotates_rigidly_without_torque() -> None:
    n, w = 10, 2.0
    s = table_ii(n)
    s.set_state([1.0, 0.5], np.full(n, 0.3), [-0.2, 0.1], np.full(n, w))
    for _ in range(500):
        s.step(1e-3, np.zeros(n - 1))
    t = s.time
    np.testing.assert_allclose(s.state["theta"], 0.3 + w * t, atol=1e-12)
    np.testing.assert_allclose(s.state["theta_dot"], w, atol=1e-12)
    r = (2 * np.arange(n) - (n - 1)) * s.half_length
    pc = np.array([1.0, 0.5]) + np.array([-0.2, 0.1]) * t
    poses = s.link_poses()
    np.testing.assert_allclose(poses[:, 0], pc[0] + r * np.cos(0.3 + w * t), atol=1e-12)
    np.testing.assert_allclose(poses[:, 1], pc[1] + r * np.sin(0.3 + w * t), atol=1e-12)


@pytest.mark.parametrize("with_external", [False, True])
def test_joint_work_equals_kinetic_energy_change(with_external: bool) -> None:
    """∫P dt = ΔT in vacuum (plus external work when link loads act). RK4, dt = 1 ms, 1 s."""
    n = 8
    s = table_ii(n)
    wiggly(s, rate=0.2)
    t0 = s.kinetic_energy()
    dt = 1e-3
    i = np.arange(n)
    forces = np.column_stack([0.01 * np.cos(i), -0.02 * np.sin(0.3 * i)]) if with_external else None
    torques = 1e-4 * (i - 3.5) if with_external else None
    w_joint = w_ext = p_trap = 0.0
    t_max = t0
    for k in range(1000):
        u = 3e-3 * np.sin(2 * np.pi * (k + 0.5) * dt - 1.1 * np.arange(n - 1))
        p_start = s.joint_power(u)
        w = s.step(dt, u, link_forces=forces, link_torques=torques)
        assert isinstance(w, StepWork)
        p_trap += 0.5 * dt * (p_start + s.joint_power(u))
        w_joint += w.joint
        w_ext += w.external
        t_max = max(t_max, s.kinetic_energy())
    d_t = s.kinetic_energy() - t0
    assert abs(w_joint) > 1e-3 * t_max
    assert abs(d_t - (w_joint + w_ext)) < 1e-8 * t_max
    # the exact per-step work and the trapezoid rule of P = u·φ̇ agree to O(dt²)
    assert abs(p_trap - w_joint) < 1e-4 * abs(w_joint)
    if not with_external:
        assert w_ext == 0.0


def _free_run(steps: int, integrator: str = "rk4") -> np.ndarray:
    n = 6
    s = table_ii(n, integrator=integrator)
    i = np.arange(n)
    s.set_state([0.0, 0.0], 0.6 * np.sin(0.9 * i), [0.0, 0.0], 4.0 * np.cos(1.7 * i + 0.3))
    u = np.zeros(n - 1)
    dt = 0.5 / steps
    for _ in range(steps):
        s.step(dt, u)
    return s.state["theta"]


def test_rk4_convergence_order_is_four() -> None:
    ref = _free_run(4096)
    errs = [np.abs(_free_run(k) - ref).max() for k in (100, 200, 400)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


def test_substeps_match_smaller_steps() -> None:
    a, b = table_ii(4), table_ii(4)
    u = np.array([1e-3, -2e-3, 5e-4])
    f = np.array([[0.01, 0.0], [0.0, 0.01], [-0.01, 0.0], [0.02, 0.0]])
    a.step(4e-3, u, link_forces=f, n_sub=4)
    for _ in range(4):
        b.step(1e-3, u, link_forces=f)
    np.testing.assert_allclose(a.state["theta"], b.state["theta"], atol=1e-15)
    np.testing.assert_allclose(a.state["p_cm"], b.state["p_cm"], atol=1e-15)


def test_link_forces_move_the_cm_by_eq57b() -> None:
    n = 5
    s = table_ii(n)
    f = np.tile([0.02, -0.01], (n, 1))
    s.step(0.1, np.zeros(n - 1), link_forces=f)
    acc = f.sum(axis=0) / (n * s.mass)
    np.testing.assert_allclose(s.state["p_cm"], 0.5 * acc * 0.1**2, atol=1e-15)


def test_added_mass_enters_the_inertia() -> None:
    s0 = table_ii(4)
    s = table_ii(4, added_mass=0.3, added_inertia=1e-4)
    assert s.mass == pytest.approx(s0.mass + 0.3)
    assert s.inertia == pytest.approx(s0.inertia + 1e-4)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_links": 1}, "n_links must be an integer >= 2"),
        ({"n_links": 2.5}, "n_links must be an integer"),
        ({"a": 0.0}, "a must be a finite number > 0"),
        ({"b": -1.0}, "b must be a finite number > 0"),
        ({"c": -0.1}, "c must be a finite number >= 0"),
        ({"rho_s": float("nan")}, "rho_s must be a finite number > 0"),
        ({"added_mass": -1.0}, "added_mass must be a finite number >= 0"),
        ({"integrator": "euler"}, "integrator must be"),
    ],
)
def test_constructor_errors_name_the_parameter(kwargs: dict, match: str) -> None:
    args = {"n_links": 8, "a": A, "b": B, "c": C, "rho_s": RHO}
    args.update(kwargs)
    extra = {k: args.pop(k) for k in list(args) if k in ("added_mass", "integrator")}
    with pytest.raises(ValueError, match=match):
        SnakeMBS(args["n_links"], args["a"], args["b"], args["c"], args["rho_s"], **extra)


def test_step_and_state_errors_name_the_parameter() -> None:
    s = table_ii(4)
    with pytest.raises(ValueError, match=r"joint_torques\[1\] must be finite"):
        s.step(1e-3, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r"joint_torques must have shape \(3,\)"):
        s.step(1e-3, [0.0, 0.0])
    with pytest.raises(ValueError, match=r"link_forces must have shape \(4, 2\)"):
        s.step(1e-3, np.zeros(3), link_forces=np.zeros(4))
    with pytest.raises(ValueError, match=r"link_forces\[2, 1\] must be finite"):
        f = np.zeros((4, 2))
        f[2, 1] = np.inf
        s.step(1e-3, np.zeros(3), link_forces=f)
    with pytest.raises(ValueError, match=r"link_torques must have shape \(4,\)"):
        s.step(1e-3, np.zeros(3), link_torques=np.zeros(3))
    with pytest.raises(ValueError, match="dt must be a finite number > 0"):
        s.step(0.0, np.zeros(3))
    with pytest.raises(ValueError, match=r"n_sub must be an integer in \[1, 1000\]"):
        s.step(1e-3, np.zeros(3), n_sub=0)
    with pytest.raises(ValueError, match=r"theta must have length 4"):
        s.set_state([0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match=r"theta_dot\[0\] must be finite"):
        s.set_state([0, 0], [0, 0, 0, 0], [0, 0], [np.nan, 0, 0, 0])
    assert s.time == 0.0


def test_added_mass_correction_stabilises_emulated_explicit_coupling() -> None:
    """Stand-in fluid returns the lagged added-mass reaction −m_f Δv/Δt (cf. projection (52)).

    With m_f = 3m the plain explicit coupling diverges; with ``added_mass=m_f,
    added_mass_correction=True`` it tracks the chain of mass m + m_f (relative error < 2e-3).
    """
    n, dt, steps = 6, 1e-3, 1000
    i = np.arange(n)
    m_f = 3.0 * table_ii(n).mass
    start = dict(
        p_cm=[0.0, 0.0],
        theta=0.3 * np.sin(i),
        p_cm_dot=[0.05, 0.0],
        theta_dot=0.5 * np.cos(0.7 * i),
    )
    fy_drive = 5e-3 * (i - 2.5)

    def u_at(k: int) -> np.ndarray:
        return 2e-3 * np.sin(2 * np.pi * (k + 0.5) * dt - np.arange(n - 1))

    ref = table_ii(n, added_mass=m_f)
    ref.set_state(**start)
    for k in range(steps):
        ref.step(dt, u_at(k), link_forces=np.column_stack([np.zeros(n), fy_drive]))

    def coupled(s: SnakeMBS) -> np.ndarray | None:
        s.set_state(**start)
        v_old = s.link_velocities()[:, :2]
        f_fluid = np.zeros((n, 2))
        for k in range(steps):
            f = f_fluid + np.column_stack([np.zeros(n), fy_drive])
            try:
                s.step(dt, u_at(k), link_forces=f)
            except ValueError:
                return None
            v_new = s.link_velocities()[:, :2]
            f_fluid = -m_f * (v_new - v_old) / dt
            v_old = v_new
            if s.kinetic_energy() > 1e6:
                return None
        return s.state["theta"]

    assert coupled(table_ii(n)) is None
    theta = coupled(table_ii(n, added_mass=m_f, added_mass_correction=True))
    assert theta is not None
    moved = np.abs(ref.state["theta"] - start["theta"]).max()
    assert np.abs(theta - ref.state["theta"]).max() < 2e-3 * moved


def _swim(phi0: float, duration: float = 4.0, dt: float = 1e-3) -> tuple[np.ndarray, float]:
    """Lateral-undulation gait φ_d,i = α sin(ωt + (i−1)δ) + φ0 tracked by joint PD torques, with
    a resistive anisotropic drag (c_n > c_t) as a stand-in fluid. Returns (Δp_cm, Δheading)."""
    n = 8
    s = table_ii(n)
    ct, cn = 0.5, 5.0
    alpha, omega, delta = np.deg2rad(30), 2 * np.pi, np.deg2rad(40)
    kp, kd = 0.5, 0.05
    j = np.arange(n - 1)
    p0, h0 = s.state["p_cm"].copy(), s.heading()
    for k in range(int(duration / dt)):
        t = k * dt
        phi_d = alpha * np.sin(omega * t + j * delta) + phi0
        phi_d_dot = alpha * omega * np.cos(omega * t + j * delta)
        u = kp * (phi_d - s.joint_angles()) + kd * (phi_d_dot - s.joint_velocities())
        th = s.link_poses()[:, 2]
        v = s.link_velocities()
        tangent = np.column_stack([np.cos(th), np.sin(th)])
        normal = np.column_stack([-np.sin(th), np.cos(th)])
        vt = (v[:, :2] * tangent).sum(axis=1)
        vn = (v[:, :2] * normal).sum(axis=1)
        f = -(ct * vt)[:, None] * tangent - (cn * vn)[:, None] * normal
        s.step(dt, u, link_forces=f, link_torques=-1e-4 * v[:, 2])
    return s.state["p_cm"] - p0, s.heading() - h0


def test_sign_conventions_gait_swims_toward_the_head_and_offset_turns_ccw() -> None:
    """Locks the conventions the controllers rely on: with φᵢ = θᵢ₊₁ − θᵢ and u conjugate to φ,
    (i) a PD torque u = Kp(φ_d − φ) + Kd(φ̇_d − φ̇) tracks the gait, (ii) the gait of (12) with
    λ̇ > 0 propels the snake along +heading (toward link N), (iii) a positive offset φ0 turns it
    counter-clockwise, as ṙ ∝ ēᵀφ in (10e) and uθ = g2(φ0) in (109) assume."""
    dp, dh = _swim(0.0)
    assert dp[0] > 0.3 and abs(dp[1]) < 0.1 * dp[0]
    _, dh_pos = _swim(0.1)
    _, dh_neg = _swim(-0.1)
    assert dh_pos > 0.3 > abs(dh) and dh_neg < -0.3
