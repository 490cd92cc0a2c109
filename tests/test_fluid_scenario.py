"""Scenario ``cylinder-re100`` (result contract) and a reduced literature validation (slow)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from usr_rs.scenarios import run_scenario
from usr_rs.scenarios.cylinder import CylinderParams, shedding_metrics


def test_params_validate_with_named_errors():
    with pytest.raises(ValueError, match="re"):
        CylinderParams(re=-1.0)
    with pytest.raises(ValueError, match="d_over_h"):
        CylinderParams(d_over_h=4)
    with pytest.raises(ValueError, match="window_start"):
        CylinderParams(duration=10.0, window_start=20.0)
    assert CylinderParams().nu == pytest.approx(1e-4)


def test_shedding_metrics_of_a_known_signal():
    t = np.linspace(0, 100, 20001)
    st, d, u = 0.165, 0.1, 0.1
    f = st * u / d
    cl = 0.33 * np.sin(2 * np.pi * f * t)
    cd = 1.34 + 0.01 * np.sin(4 * np.pi * f * t)
    m = shedding_metrics(t, cd, cl, 20.0, d, u)
    assert m["strouhal"] == pytest.approx(st, rel=1e-3)
    assert m["cd_mean"] == pytest.approx(1.34, abs=1e-3)
    assert m["cl_amplitude"] == pytest.approx(0.33, rel=1e-3)


def test_short_run_writes_the_result_contract(tmp_path):
    r = run_scenario("cylinder-re100", duration=2.0, window_start=1.0, d_over_h=12, length=8.0, width=4.0)
    assert set(r.arrays) >= {"t", "cd", "cl"}
    assert r.arrays["t"].shape == r.arrays["cd"].shape == r.arrays["cl"].shape
    assert np.all(np.isfinite(r.arrays["cd"]))
    for key in ("strouhal", "cd_mean", "cl_amplitude", "d_over_h", "grid"):
        assert key in r.metrics
    assert {"vorticity", "forces"} <= set(r.figures)
    out = r.save(tmp_path)
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "cylinder-re100" and s["metrics"]["d_over_h"] == 12
    assert (out / "vorticity.png").stat().st_size > 10_000
    with np.load(out / "result.npz") as z:
        assert {"t", "cd", "cl"} <= set(z.files)


@pytest.mark.slow
def test_cylinder_re100_reduced_validation():
    # D/h = 24 on the 20 D × 5 D domain, 50 D/U: St within 3 % of 0.164–0.165; mean Cd within
    # 8 % of 1.33–1.35 at this coarse grid (it converges to within 5 % at D/h = 32, 2 % at 64;
    # see benches/validate.py and docs/fluid.md).
    r = run_scenario("cylinder-re100", d_over_h=24, duration=50.0, window_start=25.0, snapshot=False)
    m = r.metrics
    assert 0.164 * 0.97 <= m["strouhal"] <= 0.165 * 1.03, m
    assert 1.33 * 0.92 <= m["cd_mean"] <= 1.35 * 1.08, m
