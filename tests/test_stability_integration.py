"""Stability tooling on the real ideal-case simulator (short runs): the report's trajectory rows,
the Lyapunov functions along a run, and a paper-ideal sweep (batched and per point agree)."""

import math

import numpy as np
import pytest

pytest.importorskip("usr_rs.ideal")
pytest.importorskip("usr_rs.scenarios.paper_ideal")

from usr_rs import ideal, scenarios  # noqa: E402
from usr_rs.params import TableI  # noqa: E402
from usr_rs.stability import check_gains, lyapunov, time_outside_ball  # noqa: E402
from usr_rs.sweep import run_sweep  # noqa: E402


@pytest.fixture(scope="module")
def run():
    return ideal.simulate(TableI(), t_end=8.0)


def test_report_along_real_run(run):
    rep = check_gains(TableI(), trajectory=run, tail=5.0)
    for lab in ("(33a)", "(33b)", "(34)", "(23)", "(47)", "(48)", "Vd>0", "ux−Vx>0"):
        assert rep[lab].holds is not None, (lab, rep.table())
        assert rep[lab].source == "trajectory" or lab == "(33a)"
    assert rep["(33a)"].holds and rep["(33b)"].holds and rep["(48)"].holds and rep["Vd>0"].holds
    assert rep.vm == pytest.approx(TableI().vd_max) if TableI().vd_max else rep.vm > 0
    # same run passed as a dict of arrays gives the same report
    d = {"t": run.t, **run.arrays}
    assert check_gains(TableI(), trajectory=d, tail=5.0).to_dict() == rep.to_dict()


def test_lyapunov_along_real_run(run):
    V = lyapunov(run)
    for k in ("V1", "V2", "V3", "V4", "V5"):
        assert V[k].shape == run.arrays["ex"].shape and np.all(np.isfinite(V[k])), k
        assert np.all(V[k] >= -1e-12) or k == "V3"
    assert V["V5"][0, -1] < V["V5"][0, 0]  # the robot approaches the target
    # V3 with the report's β stays positive (Mφ,1 ≻ 0 for β < √KR)
    assert np.all(V["V3"] > 0)
    d = np.hypot(run["ex"][0], run["ey"][0])
    out = time_outside_ball(run.t, d, 1.0)
    assert 0 <= out["time_outside"] <= 8.0 + 1e-9


def test_paper_ideal_sweep_batched_equals_per_point(tmp_path):
    grid = {"k": [0.05, 0.1]}
    a = run_sweep("paper-ideal", grid, out_dir=tmp_path / "a", backend="serial", duration=3.0, tails=(1.0,))
    b = run_sweep(
        "paper-ideal", grid, out_dir=tmp_path / "b", backend="serial", duration=3.0, tails=(1.0,), batch=2
    )
    for ra, rb in zip(a.rows, b.rows, strict=True):
        assert ra["status"] == rb["status"] == "ok"
        for key in ("ub_ex_1s", "ub_ey_1s"):
            assert math.isfinite(ra[key]) and ra[key] == pytest.approx(rb[key], rel=1e-9)


def test_report_uses_the_case_gain():
    res = scenarios.run_scenario("paper-ideal", duration=2.0, k_cases=(0.05, 0.2))
    rep = check_gains(TableI(), trajectory=res, case=1, tail=1.0)
    exp = float(np.min(-0.2 * res["ex"][1] - TableI().Vx))
    assert rep["ux−Vx>0"].margin == pytest.approx(exp) and "k = 0.2" in rep.notes[0]
