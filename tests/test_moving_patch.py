"""A refinement patch that follows its bodies (docs/moving-patch.md): Python entry points, the
coupled option ``patch_follow`` and the transit scenario on a reduced grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from usr_rs.params.hifi import TableII
from usr_rs.patched import FOLLOW_AHEAD, FOLLOW_SIDE, FOLLOW_WAKE, PatchedSolver, follow_box


def test_the_patch_follows_a_towed_circle_and_keeps_it_inside():
    ps = PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=(0.2, 0.95, 0.2, 0.8), ratio=2, dt_max=0.01)
    x = 0.45
    k = ps.add_circle(x, 0.5, 0.05, velocity=(0.5, 0.0, 0.0))
    ps.follow(0.02)
    x_patch = ps.fine_grid[3]
    while x < 1.5:
        dt = ps.step()
        x += 0.5 * dt
        ps.set_pose(k, x, 0.5, 0.0, 0.5, 0.0, 0.0)  # raises if the body left the patch
    nxf, _, hf, x0f, _ = ps.fine_grid
    # Anchored 0.25 m from the patch's left edge, 0.45 m from its right one: each shift moves it
    # 0.45 − 0.25 − clearance − trigger ≈ 0.36 m, 1.05 m of towing makes two.
    assert ps.shifts == 2
    assert x0f - x_patch == pytest.approx(0.71875)  # 46 coarse cells
    assert x0f < x < x0f + nxf * hf
    assert math.isfinite(ps.circulation())


def test_the_dirichlet_patch_solve_follows_a_towed_circle_as_the_superposition_does():
    runs = {}
    for method in ("superposition", "dirichlet"):
        ps = PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=(0.2, 0.95, 0.2, 0.8), ratio=2, dt_max=0.01,
                           patch_poisson=method)  # fmt: skip
        assert ps.patch_poisson == method
        x = 0.45
        k = ps.add_circle(x, 0.5, 0.05, velocity=(0.5, 0.0, 0.0))
        ps.follow(0.02)
        while x < 1.5:
            x += 0.5 * ps.step()
            ps.set_pose(k, x, 0.5, 0.0, 0.5, 0.0, 0.0)
        runs[method] = (ps.shifts, ps.fine_grid, ps.forces(k)["fx_pen"] + ps.forces(k)["fx_proj"])
    (s_shifts, s_grid, s_drag), (d_shifts, d_grid, d_drag) = runs["superposition"], runs["dirichlet"]
    # The same re-placements; the drag within 0.5 % (the methods differ by the 5-point operator's
    # second-order error, docs/refinement.md "Patch Poisson methods").
    assert (d_shifts, d_grid) == (s_shifts, s_grid) and d_shifts == 2
    assert d_drag == pytest.approx(s_drag, rel=5e-3)


def test_a_bad_patch_poisson_names_the_parameter_and_the_methods():
    box = (0.2, 0.95, 0.2, 0.8)
    with pytest.raises(ValueError, match=r"patch_poisson.*superposition.*dirichlet"):
        PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=box, ratio=2, patch_poisson="spectral")
    with pytest.raises(TypeError, match="patch_poisson"):
        PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=box, ratio=2, patch_poisson=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"patch_poisson.*superposition.*dirichlet"):
        TableII(patch_poisson="spectral").validate()


def test_patch_poisson_reaches_the_coupled_solver_and_its_saved_parameters():
    from usr_rs.coupled import CoupledSim

    p = TableII(nx=256, ny=128, duration=0.1, patch_follow=True, patch_poisson="dirichlet")
    assert TableII().patch_poisson == "dirichlet" and TableII().patch_follow  # the swimmer's default
    assert p.to_dict()["patch_poisson"] == "dirichlet"
    assert TableII.from_dict(p.to_dict()) == p
    sup = CoupledSim.from_params(p.replace(patch_poisson="superposition"))
    sim = CoupledSim.from_params(p)
    for s in (sup, sim):
        s.advance_pd(0.005)
    # The state carries the method (one value more than the superposition's).
    assert len(sim.export_state()) == len(sup.export_state()) + 1
    assert np.allclose(sim.link_poses(), sup.link_poses(), atol=1e-6)


def test_a_fixed_patch_refuses_a_body_that_a_following_one_keeps():
    ps = PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=(0.2, 0.95, 0.2, 0.8), ratio=2, dt_max=0.01)
    k = ps.add_circle(0.45, 0.5, 0.05)
    with pytest.raises(ValueError):
        ps.set_pose(k, 0.9, 0.5, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("trigger", [-0.01, math.nan, 0.5])
def test_a_bad_trigger_names_the_parameter(trigger):
    ps = PatchedSolver(128, 64, 2.0, 1.0, nu=1e-3, patch=(0.2, 0.95, 0.2, 0.8), ratio=2)
    ps.add_circle(0.45, 0.5, 0.05)
    with pytest.raises(ValueError, match="trigger"):
        ps.follow(trigger)


def test_follow_box_is_the_swimmer_and_its_margins_in_its_own_frame():
    inside = (0.01, 2.99, 0.01, 0.99)
    box = follow_box(1.0, 0.5, 0.0, 0.33, domain=inside)
    expect = (1.0 - 0.33 - FOLLOW_WAKE, 1.0 + 0.33 + FOLLOW_AHEAD, 0.5 - FOLLOW_SIDE, 0.5 + FOLLOW_SIDE)
    assert np.allclose(box, expect, atol=1e-15)
    # Heading +y: the wake goes below, the sides become x.
    up = follow_box(1.0, 0.5, math.pi / 2, 0.2, domain=inside)
    assert np.allclose(
        up,
        (1.0 - FOLLOW_SIDE, 1.0 + FOLLOW_SIDE, 0.5 - 0.2 - FOLLOW_WAKE, 0.5 + 0.2 + FOLLOW_AHEAD),
        atol=1e-12,
    )
    # Clipped to the domain.
    assert follow_box(0.3, 0.5, 0.0, 0.33, domain=inside)[0] == 0.01


def test_patch_follow_off_builds_the_fixed_patch_and_on_builds_one_around_the_swimmer():
    from usr_rs.coupled import CoupledSim

    fixed = CoupledSim.from_params(TableII(nx=256, ny=128, duration=0.1))
    moving = CoupledSim.from_params(TableII(nx=256, ny=128, duration=0.1, patch_follow=True))
    for sim in (fixed, moving):
        sim.advance_pd(0.005)
    # Same swimmer, same first steps: the patch's placement changes the flow only at rounding level
    # while the vorticity is near the bodies.
    assert np.allclose(fixed.link_poses(), moving.link_poses(), atol=1e-9)


def test_the_transit_scenario_starts_far_from_its_target_and_runs_on_a_following_patch(tmp_path):
    from usr_rs.scenarios import run_scenario

    res = run_scenario("paper-hifi-transit", nx=384, ny=128, duration=0.5, checkpoint_every=None)
    assert res.metrics["start_distance"] == pytest.approx(1.7, abs=0.01)
    assert res.params["patch_follow"] is True
    assert "fig8" in res.figures
    assert res.metrics["status"] == "ok"


#: The transit on a coarse grid in still water (the swimmer leaves the patch's starting place sooner).
TRANSIT_SETS = ["--set=nx=192", "--set=ny=64", "--set=Vx=0.0", "--set=checkpoint_every=0.5", "--no-progress"]


def _transit(cwd, *args: str) -> None:
    import shutil
    import subprocess

    usr_rs = shutil.which("usr-rs")
    if usr_rs is None:
        pytest.skip("the usr-rs console script is not on PATH")
    proc = subprocess.run([usr_rs, "run", "paper-hifi-transit", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr


def test_a_transit_resumed_after_the_patch_moved_is_the_uninterrupted_run_bit_for_bit(tmp_path):
    from usr_rs.coupled import CoupledSim
    from usr_rs.hifi.checkpoint import read_checkpoint
    from usr_rs.scenarios.transit import TableIITransit

    part, straight = tmp_path / "part", tmp_path / "straight"
    _transit(tmp_path, "--out", str(part), "--duration", "2.0", *TRANSIT_SETS)
    ck = read_checkpoint(part / "checkpoint.npz")
    # The patch's place and re-placements end the fluid part of the solver state, before the
    # Dirichlet solve's tag (crates/fsi/src/checkpoint.rs: then MBS aux 1 + 3N, work 2, loads 6N).
    n = ck["theta"].size
    s = ck["solver_state"]
    tag = 1 if TableIITransit().patch_poisson == "dirichlet" else 0
    shifts = s[s.size - (1 + 3 * n + 2 + 6 * n) - 4 - tag]
    assert shifts >= 1, "the patch moved before the checkpoint"
    # Posed in the patch where it starts, the swimmer of the checkpoint is refused: the resume
    # has to put the patch back first.
    sim = CoupledSim.from_params(TableIITransit(nx=192, ny=64, Vx=0.0))
    sim.set_vorticity(ck["omega"], float(ck["t"]))
    with pytest.raises(ValueError):
        sim.set_state(ck["p_cm"], ck["theta"], ck["p_cm_dot"], ck["theta_dot"])

    _transit(tmp_path, "--resume", str(part), "--duration", "2.5", "--no-progress")
    _transit(tmp_path, "--out", str(straight), "--duration", "2.5", *TRANSIT_SETS)
    a, b = np.load(part / "result.npz"), np.load(straight / "result.npz")
    assert sorted(a.files) == sorted(b.files)
    assert float(a["t"][-1]) > 2.4
    for k in a.files:
        assert np.array_equal(a[k], b[k]), k
