"""Local refinement from Python (``usr_rs.patched.PatchedSolver``, docs/refinement.md): the cylinder
with a patch follows the fine grid, and bad set-ups are refused with the parameter named."""

import numpy as np
import pytest
from usr_rs.patched import PatchedSolver, body_inset
from usr_rs.scenarios.cylinder import CylinderParams, simulate_cylinder


def _mean_cd(**kw) -> float:
    # Impulsive start at Re = 100, mean Cd over t* in [2, 4] (the drag has peaked and settles).
    p = CylinderParams(impulsive=True, duration=4.0, window_start=2.0, snapshot=False, **kw)
    t, cd, _, _, _ = simulate_cylinder(p)
    w = t >= 2.0
    return float(np.trapezoid(cd[w], t[w]) / (t[w][-1] - t[w][0]))


def test_a_patch_gives_the_drag_of_the_fine_grid():
    # Within 4 D/U the vorticity made at the cylinder stays in the patch (7.5 D downstream), so the
    # patch's velocity is the fine grid's own free-space solution and the drag is the fine grid's
    # (measured: 1.464056 both, to 7 digits; the coarse grid alone 1.5204).
    coarse = _mean_cd(d_over_h=12)
    fine = _mean_cd(d_over_h=24)
    patched = _mean_cd(d_over_h=12, patch_ratio=2)
    assert abs(patched - fine) < 1e-5 * fine, (coarse, fine, patched)
    assert abs(coarse - fine) > 0.03 * fine, (coarse, fine)


@pytest.mark.parametrize(
    ("table", "fields", "named"),
    [
        ("cylinder", {"patch_ratio": 1}, "patch_ratio"),
        ("cylinder", {"patch_ratio": 2, "patch_half": 2.5}, "patch_half"),
        ("cylinder", {"patch_ratio": 2, "patch_up": 2.5}, "patch_up"),
        ("hifi", {"patch_ratio": 1}, "patch_ratio"),
        ("hifi", {"patch_ratio": 2, "patch_x1": 2.5}, "patch_x1"),
        ("hifi", {"patch_ratio": 2, "patch_y0": 0.0}, "patch_y0"),
    ],
)
def test_a_bad_patch_of_a_table_names_the_field(table: str, fields: dict, named: str):
    from usr_rs.params.hifi import TableII

    cls = {"cylinder": CylinderParams, "hifi": TableII}[table]
    with pytest.raises(ValueError, match=named):
        cls(**fields).validate()


def test_a_bad_patch_of_the_solver_names_the_parameter():
    with pytest.raises(ValueError, match="patch"):
        PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.0, 1.0, 0.25, 0.75), ratio=2)
    with pytest.raises(ValueError, match="ratio"):
        PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.5, 1.5, 0.25, 0.75), ratio=1)
    ps = PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.5, 1.5, 0.25, 0.75), ratio=2)
    with pytest.raises(ValueError, match="body 0"):
        ps.add_circle(0.55, 0.5, 0.05)  # closer to the patch edge than the clearance
    k = ps.add_circle(1.0, 0.5, 0.05)
    assert ps.forces(k)["fx_pen"] == 0.0
    assert ps.fine_grid[:2] == (64, 32)


def test_body_inset_is_the_rule_add_circle_enforces():
    # Patch (0.5, 1.5, 0.25, 0.75) on whole coarse cells (h = 1/32), fine h = 1/64, default ε.
    m = body_inset(0.05, ratio=2, h_fine=1.0 / 64, eps_factor=2.0 * np.sqrt(2.0))
    assert m == pytest.approx(0.05 + np.sqrt(2.0) / 64 + 1.0 / 64 + 8.0 / 64)  # box + (2·2 + 4) cells
    ps = PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.5, 1.5, 0.25, 0.75), ratio=2)
    with pytest.raises(ValueError, match="body 0"):
        ps.add_circle(0.5 + m - 1e-6, 0.5, 0.05)
    ps.add_circle(0.5 + m + 1e-9, 0.5, 0.05)
    ps.add_circle(1.0, 0.75 - m - 1e-9, 0.05)
    for kw, name in ((dict(r=-1.0), "r"), (dict(ratio=1), "ratio"), (dict(h_fine=0.0), "h_fine"),
                     (dict(eps_factor=9.0), "eps_factor")):  # fmt: skip
        args = {"r": 0.05, "ratio": 2, "h_fine": 0.01, "eps_factor": 2.0, **kw}
        with pytest.raises(ValueError, match=f"invalid {name} ="):
            body_inset(args.pop("r"), **args)


def test_advance_is_the_loop_of_step_to_in_one_call():
    def solver() -> PatchedSolver:
        box = (0.5, 1.5, 0.25, 0.75)
        ps = PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=box, ratio=2, free_stream=(0.1, 0.0))
        ps.add_circle(1.0, 0.5, 0.05)
        return ps

    a, b = solver(), solver()
    n = a.advance(0.37)
    m = 0
    while b._core.step_to(0.37) is not None:
        m += 1
    assert n == m == a.steps > 1 and a.t == b.t == pytest.approx(0.37, abs=1e-12)
    assert np.array_equal(a.vorticity, b.vorticity)
    assert a.advance(0.37) == 0  # reached: no step
    with pytest.raises(ValueError, match="t_end"):
        a.advance(float("nan"))


def test_the_coupled_snake_runs_on_a_patch_and_resumes_exactly():
    """``TableII.patch_ratio`` puts the swimmer's fluid on a patch (``CoupledSim`` over a
    ``PatchedSolver``); a checkpoint (composite ω, MBS state, ``export_state`` with both levels'
    fields) resumes it bit for bit."""
    from usr_rs.hifi.run import build_sim
    from usr_rs.params.hifi import TableII

    p = TableII(nx=128, ny=64, patch_ratio=2, patch_x0=0.05, patch_y0=0.25, patch_y1=0.8)
    p.validate()
    a = build_sim(p)
    for k in range(3):
        a.advance_pd((k + 1) * 0.01)
    w, st, s = a.vorticity(), a.export_state(), a.state()
    assert w.shape == (64, 128) and a.chi().shape == (64, 128)
    b = build_sim(p)
    b.set_state(*s)
    b.set_vorticity(w, a.t)
    b.import_state(st)
    for k in range(3, 6):
        a.advance_pd((k + 1) * 0.01)
        b.advance_pd((k + 1) * 0.01)
    assert np.array_equal(a.link_poses(), b.link_poses())
    # The same snake on one level moves differently (the patch is not a no-op).
    one = build_sim(p.replace(patch_ratio=0))
    one.advance_pd(0.06)
    assert not np.allclose(one.link_poses(), a.link_poses(), rtol=0, atol=1e-9)


def test_a_callable_free_stream_is_evaluated_at_every_step_on_both_levels():
    """A constant callable gives the constant stream's bits on both levels; a varying one changes
    the flow (it is not ignored)."""

    def run(stream):
        ps = PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.5, 1.5, 0.25, 0.75), ratio=2, free_stream=stream)
        ps.add_circle(1.0, 0.5, 0.05)
        return ps.advance(0.05), ps.vorticity, ps.fine_vorticity

    n, w, wf = run((0.1, 0.0))
    n_c, w_c, wf_c = run(lambda t: (0.1, 0.0))
    assert n == n_c > 1
    np.testing.assert_array_equal(w, w_c)
    np.testing.assert_array_equal(wf, wf_c)
    _, w_v, _ = run(lambda t: (0.1 + 2.0 * t, 0.0))
    assert not np.allclose(w_v, w, rtol=0.0, atol=1e-9)
