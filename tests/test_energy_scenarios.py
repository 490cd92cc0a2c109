"""Energy accounting wired into the scenarios: arrays in result.npz, metrics in summary.json, figure.

paper-ideal on a shortened batch (100 s, dt = 20 ms, two gains, start (-1.2, 0.5) m): the measured
property is that the robot pays more per second while it travels to the target than while it holds
station there (on station the gait only has to make vt ≈ |Vx| against the current; in transit Vd is
larger). For the full 300 s defaults: 2.27 / 2.25 / 2.24 W on station against 3.5 / 4.7 / 8.3 W in transit for
k = 0.025 / 0.05 / 0.1 (docs/energy.md).
"""

import json

import numpy as np
import pytest
from usr_rs import energy as en
from usr_rs.params import TableI
from usr_rs.scenarios import run_scenario


@pytest.fixture(scope="module")
def ideal():
    p = TableI(dt=0.02, record_dt=0.1, duration=100.0, tail_window=40.0, k_cases=(0.05, 0.1), x0=-1.2, y0=0.5)
    return run_scenario("paper-ideal", params=p)


def test_ideal_energy_arrays_match_the_recorded_torques_and_rates(ideal):
    a = ideal.arrays
    B, T = a["ex"].shape
    for k in ("power", "power_pos", "energy"):
        assert a[k].shape == (B, T), k
        assert np.all(np.isfinite(a[k])), k
    assert a["u"].shape == a["vphi"].shape == (B, T, 9)
    assert np.allclose(a["power"], np.sum(a["u"] * a["vphi"], axis=-1), rtol=1e-12, atol=1e-12)
    assert np.all(a["power_pos"] >= np.maximum(a["power"], 0.0) - 1e-12)
    assert np.all(np.diff(a["energy"], axis=1) >= -1e-12)  # running ∫P⁺ dt never decreases
    assert a["energy"][:, 0].tolist() == [0.0, 0.0]


def test_ideal_energy_metrics_mean_power_positive_and_station_cheaper_than_transit(ideal):
    for c in ideal.metrics["cases"]:
        assert c["energy_mean_power"] > 0.0
        assert c["energy_mean_power_pos"] >= c["energy_mean_power"]
        assert c["energy_time_on_station"] > 20.0, c["k"]
        assert c["energy_station_power_pos"] < c["energy_transit_power_pos"], c["k"]
        assert c["energy_cost_of_transport"] > 0.0
        e = ideal.arrays["energy"][ideal.cases["k"].index(c["k"]), -1]
        assert c["energy_energy_pos"] == pytest.approx(e, rel=1e-12)
    # the larger gain pays more in transit (it drives a larger Vd while far from the target)
    lo, hi = ideal.metrics["cases"]
    assert hi["energy_transit_power_pos"] > lo["energy_transit_power_pos"]


def test_ideal_energy_in_summary_and_figure(ideal, tmp_path):
    ideal.save(tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert all("energy_station_power_pos" in c for c in s["metrics"]["cases"])
    with np.load(tmp_path / "result.npz") as z:
        assert {"power", "power_pos", "energy"} <= set(z.files)
    assert (tmp_path / "power.png").exists()


def test_hifi_metrics_energy_keys_kept_and_consistent():
    from usr_rs.params import TableII
    from usr_rs.scenarios.paper_hifi import hifi_metrics, synced_joint_signals

    p = TableII()
    T, n = 400, 7
    t = np.arange(T) * p.control_dt
    w = 2 * np.pi
    phi = 0.5 * np.sin(w * t[:, None] + np.arange(n))
    # u recorded at the end of each period (t_{k+1}), in phase with φ̇: P = 2 W·(cos² ...) >= 0
    u = 4.0 * np.cos(w * (t[:, None] + p.control_dt) + np.arange(n))
    a = {"t": t, "ex": np.full(T, 0.01), "ey": np.zeros(T), "vt": np.zeros(T), "Vd": np.zeros(T),
         "u": u, "phi": phi, "power": np.sum(u * np.gradient(phi, t, axis=0), axis=1),
         "px": np.linspace(0, 0.1, T), "py": np.zeros(T), "joint_work": np.asarray(3.0)}  # fmt: skip
    m = hifi_metrics(a, p)
    for k in ("mean_joint_power_W_per_m", "mean_positive_joint_power_W_per_m", "joint_work_J_per_m"):
        assert k in m
    assert m["mean_joint_power_W_per_m"] == pytest.approx(float(en.mean_power(a["power"], t)))
    assert m["mean_joint_power_exact_W_per_m"] == pytest.approx(3.0 / (t[-1] + p.control_dt))
    # synced: u(t_k) = recorded u_{k-1}, so u·φ̇ = 4·0.5·w·cos² summed over 7 joints -> mean 7 w
    us, vs = synced_joint_signals(a)
    assert np.allclose(us[1:], u[:-1]) and np.all(us[0] == 0)
    assert m["energy_mean_power"] == pytest.approx(7 * w, rel=2e-3)
    assert m["energy_station_power_pos"] == pytest.approx(m["energy_mean_power_pos"], rel=2e-2)
    assert m["energy_time_on_station"] == pytest.approx(t[-1], rel=1e-9)
