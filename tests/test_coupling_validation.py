"""Coupling validation through the Python API (coarse and fast; the studies are in
benches/validate_coupled.py and docs/coupling.md)."""

from __future__ import annotations

import math

import numpy as np
from usr_rs.fluid import FluidSolver
from usr_rs.hifi.run import build_sim
from usr_rs.params.hifi import TableII


def _impulse(fs: FluidSolver) -> np.ndarray:
    """Vortex impulse I = ∫ (y ω, −x ω) dA (m³/s)."""
    w = fs.vorticity
    X, Y = np.meshgrid(fs.x, fs.y)
    return np.array([(Y * w).sum(), -(X * w).sum()]) * fs.h**2


def test_penalization_force_matches_the_vortex_impulse_momentum_balance() -> None:
    # Ellipse towed broadside at 0.16 m/s through still fluid: F_pen (55c) = −ρ dI/dt over the run.
    rho, u = 997.0, 0.16
    fs = FluidSolver(128, 64, 1.0, 0.5, 1e-4, rho_f=rho)
    k = fs.add_ellipse(0.75, 0.25, 0.08, 0.016, math.pi / 2, velocity=(-u, 0.0, 0.0))
    f_pen, i0, t0 = 0.0, None, None
    while fs.t < 0.3 - 1e-12:
        # Pose for t + Δt set before the step (Δt = 1 ms fixed), so the penalization sees χⁿ⁺¹.
        fs.set_pose(k, 0.75 - u * (fs.t + 1e-3), 0.25, math.pi / 2, -u, 0.0, 0.0)
        if fs.t >= 0.1 - 1e-12 and i0 is None:
            i0, t0 = _impulse(fs), fs.t
        dt = fs.step(1e-3)
        if i0 is not None:
            f_pen += fs.forces(k)["fx_pen"] * dt
    f_pen /= fs.t - t0
    f_imp = -rho * (_impulse(fs)[0] - i0[0]) / (fs.t - t0)
    assert f_pen > 0.0  # drag opposes the tow (−x)
    # Measured ~4e-3: advection by u_λ (not the Biot–Savart velocity of ω_λ) does not conserve I exactly.
    assert abs(f_pen - f_imp) < 1e-2 * abs(f_pen), (f_pen, f_imp)


def test_free_swimmer_with_a_fixed_gait_swims_towards_its_head() -> None:
    # 512×256: links 3.2 cells thick (at 256×128 the coupling has bursts, docs/coupling.md).
    p = TableII(nx=512, ny=256, Vx=0.0, vy_amp=0.0, x0=0.6, y0=0.5)
    sim = build_sim(p)
    al, de, w = math.radians(p.alpha_deg), math.radians(p.delta_deg), 2 * math.pi
    i = np.arange(p.n_links - 1)
    xs = []
    for k in range(150):
        t = k * p.control_dt
        r = min(t / 0.5, 1.0)
        ph = w * t + i * de
        sim.set_joint_reference(al * r * np.sin(ph), al * r * w * np.cos(ph), -al * r * w * w * np.sin(ph))
        sim.advance_pd((k + 1) * p.control_dt)
        if k + 1 in (100, 150):
            xs.append(sim.state()[0][0])
    u = (xs[1] - xs[0]) / 0.5
    assert u > 0.05, f"mean speed over t in [1.0, 1.5] s: {u} m/s"
