"""usr_rs.tune: design space, ensemble, constraints, Pareto fronts, and a seeded CMA-ES search that
reproduces bit for bit and resumes from its journal."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from usr_rs.current import SinusoidalCurrent
from usr_rs.params import TableI
from usr_rs.stability.conditions import check_gains
from usr_rs.tune import constraints
from usr_rs.tune.cost import CostSettings, evaluate_batch
from usr_rs.tune.ensemble import EnsembleRanges, sample_ensemble
from usr_rs.tune.pareto import nondominated
from usr_rs.tune.space import VARIABLES, DesignSpace, Variable


def test_design_space_maps_the_unit_box_onto_the_bounds_log_uniformly():
    space = DesignSpace()
    x = space.coordinates(TableI())
    assert np.all((x >= 0) & (x <= 1))
    p = space.params(x)
    for v in VARIABLES:  # Table I's gains lie inside the default bounds and come back
        assert getattr(p, v.name) == pytest.approx(getattr(TableI(), v.name), rel=1e-12)
    v = Variable("K2", 0.1, 10.0)
    assert v.value(0.5) == pytest.approx(1.0, rel=1e-14)  # geometric midpoint
    assert v.value(0.0) == 0.1 and v.value(1.0) == pytest.approx(10.0)


def test_design_space_bad_input():
    with pytest.raises(ValueError, match="not a TableI field"):
        Variable("gain", 1.0, 2.0)
    with pytest.raises(ValueError, match="0 < lo < hi"):
        Variable("K2", 2.0, 1.0)
    with pytest.raises(ValueError, match="unknown design variable"):
        DesignSpace().restrict(["K2", "K9"])
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        DesignSpace().restrict(["K2", "k"]).params([0.5])


def test_ensemble_is_reproducible_and_contains_table_i_current():
    a, b = sample_ensemble(16, seed=3), sample_ensemble(16, seed=3)
    np.testing.assert_array_equal(a.current.Vx, b.current.Vx)
    np.testing.assert_array_equal(a.initial["py"], b.initial["py"])
    assert not np.array_equal(a.current.Vx, sample_ensemble(16, seed=4).current.Vx)
    # a degenerate range at Table I's current: the ensemble current is Table I's, sample for sample
    r = EnsembleRanges(speed=(0.08, 0.08), direction_deg=(0.0, 0.0), amplitude=(0.02, 0.02), omega=(0.2, 0.2))
    e = sample_ensemble(4, seed=0, ranges=r)
    ref = SinusoidalCurrent(TableI().Vx, TableI().vy_amp, TableI().vy_freq)
    for t in (0.0, 1.3, 17.0):
        for got, want in zip(e.current.vy(t), ref.vy(t), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(e.current.Vx, ref.Vx, rtol=1e-15)
    with pytest.raises(ValueError, match="direction_deg"):
        EnsembleRanges(direction_deg=(10.0, -10.0))


def test_table_i_violates_36a_by_the_published_gap():
    # K2 = 1 against λ2·Vm/2 = 120·0.3/2 = 18 (docs/stability.md): margin -17, so with the default
    # required margin the violation is required - margin
    rep = check_gains(TableI())
    margins = {r.label: r.margin for r in rep.rows if r.holds is not None}
    req = constraints.required_margins()
    v = constraints.violations(margins, req, u_max=10.0, u_limit=20.0)
    assert margins["(36a)"] == pytest.approx(1.0 - 18.0)
    assert v["(36a)"] == pytest.approx(req["(36a)"] + 17.0)
    assert v["Q(β)"] == 0.0  # the tight condition holds (7.7e-4 > 1e-4)
    assert v["u"] == 0.0
    loose = constraints.required_margins(constraints.TIGHT)
    assert "(36a)" not in constraints.violations(margins, loose, u_max=10.0, u_limit=20.0)
    with pytest.raises(ValueError, match="unknown condition"):
        constraints.required_margins({"(99)": 1.0})


def test_nondominated_matches_brute_force():
    rng = np.random.default_rng(1)
    P = rng.uniform(size=(200, 2))
    got = set(nondominated(P).tolist())
    want = {i for i in range(len(P)) if not np.any(np.all(P <= P[i], axis=1) & np.any(P < P[i], axis=1))}
    assert got == want


def test_fronts_skip_journaled_non_finite_values(tmp_path):
    from usr_rs.tune.pareto import fronts, plot_fronts

    def rec(P, ey, slack, feasible=True):
        return {"mean_power": P, "tail_ey_mean": ey, "min_slack": slack, "feasible": feasible}

    # None is how the journal stores inf/nan (a diverged design)
    recs = [rec(3.0, 0.2, 0.1), rec(2.0, 0.3, 0.05), rec(4.0, 0.1, None), rec(None, None, None, False)]
    fr = fronts(recs)
    assert [r["mean_power"] for r in fr["power_vs_ey"]] == [4.0, 3.0, 2.0]
    assert [r["mean_power"] for r in fr["power_vs_margin"]] == [3.0, 2.0]  # largest slack first
    ref = {**rec(5.0, 0.3, -1.0, False), "binding": "(36b)", "violations": {"(36b)": 1.0}}
    assert plot_fronts(recs, ref, tmp_path / "f.png").stat().st_size > 0


def test_a_designs_cost_does_not_depend_on_its_batch_neighbours():
    ens = sample_ensemble(2, seed=0)
    s = CostSettings(duration=6.0, tail=2.0, check_cases=1)
    req = constraints.required_margins()
    a = TableI()
    b = TableI(K2=5.0, k=0.1)
    alone = evaluate_batch(dict(params=[a], ensemble=ens, settings=s, margins=req))[0]
    pair = evaluate_batch(dict(params=[b, a], ensemble=ens, settings=s, margins=req))[1]
    for k in ("mean_power", "tail_ey_mean", "tail_ey_max", "u_max"):
        assert pair[k] == pytest.approx(alone[k], rel=1e-12)
    assert pair["margins"] == pytest.approx(alone["margins"], rel=1e-12)
    assert alone["mean_power"] > 0 and not alone["feasible"]  # Table I fails (36a)


pytest.importorskip("cma")

TUNE = [
    sys.executable,
    "-m",
    "usr_rs",
    "tune",
    "--popsize",
    "4",
    "--ensemble",
    "2",
    "--duration",
    "6",
    "--tail",
    "2",
    "--vars",
    "K2,vd_max,k",
    "--check-cases",
    "1",
    "--seed",
    "3",
]


def _run(out, *extra):
    r = subprocess.run([*TUNE, "--out", str(out), *extra], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return (out / "generations.jsonl").read_text()


def test_usr_rs_tune_is_reproducible_bit_for_bit_and_resumes(tmp_path):
    full = _run(tmp_path / "a", "--generations", "2")
    assert _run(tmp_path / "b", "--generations", "2") == full  # same seed: the same journal, every bit
    _run(tmp_path / "c", "--generations", "1")
    assert _run(tmp_path / "c", "--generations", "2") == full  # resumed: replayed, then continued
    lines = [json.loads(x) for x in full.splitlines()]
    assert [g["generation"] for g in lines] == [0, 1] and all(len(g["designs"]) == 4 for g in lines)
    front = json.loads((tmp_path / "a" / "front.json").read_text())
    assert front["reference"]["binding"] is not None
    assert all(math.isfinite(d["score"]) for g in lines for d in g["designs"])
    assert (tmp_path / "a" / "front.png").stat().st_size > 0
    with pytest.raises(AssertionError, match="another configuration"):
        _run(tmp_path / "a", "--generations", "2", "--popsize", "5")


def test_usr_rs_tune_bad_input_exits_2_naming_the_setting(tmp_path):
    for extra, message in (
        (["--duration", "-1"], "duration must be"),
        (["--vars", "K9"], "unknown design variable"),
        (["--margin", "(99)=1"], "unknown condition"),
    ):
        r = subprocess.run(
            [*TUNE, "--out", str(tmp_path / "x"), *extra], capture_output=True, text=True, timeout=120
        )
        assert r.returncode == 2 and message in r.stderr, (extra, r.stderr)
        assert "Traceback" not in r.stderr
