"""Scenario properties of the ideal case on shortened runs (the full 300 s figures are in docs/results.md).

One batch of 100 s at dt = 20 ms (RK4; identical to dt = 5 ms to ~1e-8 m on these runs):
case 0 is Table I's k = 0.05 from the scenario's default start (-2.34, 1.0) m; cases 1-3 are
k = 0.05, 0.1, 0.2 started closer, at (-0.5, 0.3) m, so that the ey oscillation is in its steady
regime after ~50 s and the tail amplitudes can be compared within the time budget.
"""

import matplotlib
import numpy as np
import pytest
from usr_rs.ideal import simulate
from usr_rs.params import TableI
from usr_rs.results import Result
from usr_rs.scenarios import get, run_scenario

matplotlib.use("Agg")

T_END = 100.0


@pytest.fixture(scope="module")
def run():
    base = TableI(dt=0.02, record_dt=0.1)
    plist = [base.replace(k=0.05)] + [base.replace(k=k, x0=-0.5, y0=0.3) for k in (0.05, 0.1, 0.2)]
    return simulate(plist, t_end=T_END)


def test_all_cases_regular(run):
    assert run.status.tolist() == [0, 0, 0, 0]
    for k, v in run.arrays.items():
        assert np.all(np.isfinite(v)), k


def test_x_converges_to_the_target(run):
    t = run.t
    ex = np.abs(run["ex"])
    assert ex[0, 0] > 2.5  # started 2.68 m away (position point)
    assert np.max(ex[0, t > 80]) < 0.03  # default start, k = 0.05
    assert np.max(ex[2:, t > 80]) < 0.01  # k = 0.1, 0.2
    assert np.all(np.abs(run["ex"][:, -1]) < 0.01)


def test_y_oscillates_about_the_target(run):
    tail = run.t > 50
    for i in (1, 2, 3):
        ey = run["ey"][i, tail]
        assert ey.min() < 0 < ey.max(), i
        assert np.count_nonzero(np.diff(np.sign(ey))) >= 2, i
        assert np.max(np.abs(ey)) < 0.3, i


def test_vt_tracks_Vd_within_about_2_s(run):
    t = run.t
    e = np.abs(run["vt"] - run["Vd"])
    assert np.all(e[:, 0] > 0.1)  # starts at rest, Vd ≈ 0.2 m/s
    assert np.max(e[:, t >= 2.0]) < 0.012  # ≤ 5 % of Vd after 2 s
    assert np.max(e[:, t >= 5.0]) < 1e-3
    assert np.max(e[:, t >= 50.0]) < 6e-4


def test_r_tracks_rd_slowly(run):
    t = run.t
    e = np.abs(run["r"] - run["rd"])
    early, late = e[:, t < 20].max(axis=1), e[:, t > 80].max(axis=1)
    assert np.all(late < early / 2)
    assert np.all(late < 5e-3)


def test_ey_tail_amplitude_shrinks_as_k_grows(run):
    # the UPAS signature: the ultimate bound of ey decreases with the guidance gain
    tail = run.t > 50
    mx = np.max(np.abs(run["ey"][1:, tail]), axis=1)
    amp = 0.5 * np.ptp(run["ey"][1:, tail], axis=1)
    assert mx[0] > mx[1] > mx[2]
    assert amp[0] > amp[1] > amp[2]


def test_scenario_result_contract():
    p = TableI(duration=20.0, dt=0.02, record_dt=0.2, k_cases=(0.05, 0.2))
    res = get("paper-ideal").fn(p, progress=False)
    assert isinstance(res, Result) and res.cases == {"k": [0.05, 0.2]}
    T = int(round(20.0 / 0.2)) + 1
    keys = (
        "t px py ex ey eta vt vn Vd r rd u_norm z1 z2 y1 y2 y3 Psi eR vbar_n phi_tilde_norm uphi ulambda g2"
    )
    for key in keys.split() + ["status"]:
        assert res[key].shape == (2, T), key
    assert res["phi"].shape == (2, T, 9)
    cases = res.metrics["cases"]
    assert [c["k"] for c in cases] == [0.05, 0.2] and all(c["status"] == "ok" for c in cases)
    keys = "tail_max_abs_ex tail_max_abs_ey tail_max_abs_vt_minus_Vd tail_max_abs_r_minus_rd settle_time_x"
    for key in keys.split() + ["settle_time_vt", "settle_time_r", "saturated_fraction", "status"]:
        assert key in cases[0]
    # k = 0.2 from 2.7 m: Vd = 0.65 m/s unsaturated; the saturation is active and reported
    assert cases[1]["saturated_fraction"] > 0 and cases[0]["saturated_fraction"] > 0
    assert any("k = 0.2: Vd saturated" in w for w in res.warnings)
    assert np.max(res["Vd"][1]) < p.vd_max
    fig = res.figures["fig5"]
    titles = [a.get_title() for a in fig.axes]
    for s in ("(a)", "(b)", "(c)", "(d)", "(e)", "(f)"):
        assert any(t.startswith(s) for t in titles), s
    assert all(a.get_xlabel() and a.get_ylabel() for a in fig.axes if a.get_title()[:1] == "(")


def test_run_scenario_from_python():
    res = run_scenario("paper-ideal", duration=2.0, dt=0.02, record_dt=0.2, k_cases=(0.1,))
    assert res["px"].shape == (1, 11) and res.metrics["cases"][0]["k"] == 0.1
