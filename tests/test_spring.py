"""Elastically mounted bodies from Python (usr_rs.spring, CoupledSim.add_spring_body) and the VIV
benchmark's definitions (scenarios/viv.py). The physics references (in-fluid natural frequency,
exact mount step, checkpoints) are in crates/fsi (tests/spring_body.rs, spring_body.rs,
spring_sim.rs); here: the binding, the errors, the benchmark's formulas and metrics."""

import math

import numpy as np
import pytest
from usr_rs import _core
from usr_rs.coupled import CoupledSim
from usr_rs.params.hifi import TableII
from usr_rs.scenarios.viv import REFERENCE_AMPLITUDE, REFERENCE_U_RED, VivParams, viv_metrics
from usr_rs.spring import SpringMount, SpringSim, potential_added_mass


def test_a_mount_out_of_range_names_the_field():
    with pytest.raises(ValueError, match="mass must be finite and > 0, got -1"):
        SpringMount(-1.0, 1.0)
    with pytest.raises(ValueError, match=r"damping\[y\] must be finite and >= 0"):
        SpringMount(1.0, 1.0, damping=(0.0, -0.5, 0.0))
    with pytest.raises(ValueError, match=r"stiffness\[theta\]"):
        SpringMount(1.0, 1.0, stiffness=(0.0, 0.0, math.nan))
    with pytest.raises(ValueError, match="either r"):
        potential_added_mass(1000.0, r=0.1, a=0.2, b=0.1)


def test_transverse_mount_and_potential_added_mass():
    m = SpringMount.transverse(2.0, 8.0 * math.pi**2, 0.3, added_mass=1.5)
    assert m.free == (False, True, False) and m.stiffness == (0.0, 8.0 * math.pi**2, 0.0)
    assert m.damping == (0.0, 0.3, 0.0) and m.added_mass == (0.0, 1.5, 0.0)
    assert m.natural_frequency(1) == pytest.approx(1.0, rel=1e-14)
    with pytest.raises(ValueError, match="dof"):
        m.natural_frequency(3)
    r = 0.05
    assert potential_added_mass(1000.0, r=r) == pytest.approx((1000 * math.pi * r * r,) * 2 + (0.0,))
    a, b = 0.1, 0.02
    ma = potential_added_mass(1000.0, a=a, b=b)
    assert ma[0] == pytest.approx(500 * math.pi * (a * a + b * b))
    assert ma[2] == pytest.approx(1000 * math.pi * (a * a - b * b) ** 2 / 8)


def test_spring_sim_moves_the_fluid_in_and_a_released_body_oscillates_about_its_anchor():
    """Still water, D/h = 8: released 0.1 D off its anchor, the body swings back through the anchor
    within the in-fluid half period (1/2 s by construction) and its energy does not grow."""
    rho, d = 1000.0, 0.1
    fluid = _core.FluidSolver(64, 64, 0.8, 0.8, 1e-5, rho_f=rho, dt_max=2e-3)
    sim = SpringSim(fluid)
    with pytest.raises(ValueError, match="was given to a CoupledSim or SpringSim"):
        fluid.step()
    ma = rho * math.pi * d * d / 4
    m = 2.0 * ma
    k = sim.add_body(SpringMount.transverse(m, (m + ma) * (2 * math.pi) ** 2), 0.4, 0.4, r=d / 2,
                     offset=(0.0, 0.1 * d, 0.0))  # fmt: skip
    assert sim.n_bodies == 1 and repr(sim).startswith("SpringSim(64x64")
    e0 = sim.body(k)["energy"]
    ys = []
    while sim.t < 0.75:
        sim.step()
        b = sim.body(k)
        ys.append(b["y"] - 0.4)
        assert b["energy"] <= e0 * (1 + 1e-9)
        assert b["x"] == 0.4 and b["theta"] == 0.0
    ys = np.array(ys)
    assert ys.min() < -0.05 * d, "it swings through the anchor"
    assert ys[0] > 0 and ys[-1] < 0.1 * d


def test_a_spring_body_beside_the_snake_is_coupled_and_checkpointed():
    sim = CoupledSim.from_params(TableII(nx=256, ny=128, patch_follow=False))  # the fixed ×2 box holds both
    n0 = sim.export_state().size
    mount = SpringMount(0.5, 1e-4, stiffness=(5.0, 5.0, 0.0), free=(True, True, False))
    k = sim.add_spring_body(mount, 1.3, 0.5, r=0.03)  # inside the default refinement patch
    s = sim.export_state()
    assert s.size > n0 + 15 and tuple(s[-15:-12]) == (1.3, 0.5, 0.0)  # fluid body history + 15
    sim.advance_pd(0.02)
    b = sim.spring_body(k)
    assert math.isfinite(b["x"]) and b["force"][0] != 0.0  # the current drags it
    with pytest.raises(ValueError, match="spring body index"):
        sim.spring_body(1)


def test_viv_mount_follows_the_benchmark_definitions():
    p = VivParams(m_red=2.0, u_red=5.0, zeta=0.01)
    mt = p.mount()
    m = 2.0 * p.rho_f * p.d**2
    assert mt.mass == pytest.approx(m)
    fn = p.u / (5.0 * p.d)
    assert mt.natural_frequency(1) == pytest.approx(fn, rel=1e-12)
    assert mt.damping[1] == pytest.approx(0.01 * 2 * math.sqrt(mt.stiffness[1] * m))
    assert p.nu == pytest.approx(p.u * p.d / 150)
    with pytest.raises(ValueError, match="window_start"):
        VivParams(duration=10.0, window_start=20.0)
    assert len(REFERENCE_U_RED) == 6 and all(len(v) == 6 for v in REFERENCE_AMPLITUDE.values())


def test_viv_metrics_of_a_known_sinusoid():
    p = VivParams(window_start=10.0, duration=60.0)
    t = np.arange(0.0, 60.0, 0.001)
    f = 0.95 * p.mount().natural_frequency(1)
    arrays = {"t": t, "y": p.d * (0.02 + 0.5 * np.sin(2 * math.pi * f * t)), "fx": np.ones_like(t),
              "fy": np.sin(2 * math.pi * f * t)}  # fmt: skip
    m = viv_metrics(arrays, p)
    assert m["amplitude_max"] == pytest.approx(0.5, rel=1e-3)
    assert m["amplitude_mean"] == pytest.approx(0.5, rel=1e-3)
    assert m["frequency_ratio"] == pytest.approx(0.95, rel=1e-3)
    q = 0.5 * p.rho_f * p.u**2 * p.d
    assert m["cd_mean"] == pytest.approx(1 / q) and m["cl_rms"] == pytest.approx(math.sqrt(0.5) / q, rel=1e-3)


def test_viv_response_saves_each_point_and_resume_runs_only_the_missing_ones(tmp_path):
    """Each reduced velocity is saved as it finishes (points/, checkpoint.npz); --resume reuses the
    points whose parameters match, recomputes their metrics from the saved series, runs the rest."""
    import json
    import subprocess
    import sys

    out = tmp_path / "viv"
    cmd = [sys.executable, "-m", "usr_rs", "run", "viv-response", "--no-progress"]
    sets = ["--set", "d_over_h=8", "--duration", "4", "--set", "window_start=1", "--set", "u_reds=4,6",
            "--set", "workers=1", "--set", "length=8", "--set", "width=4"]  # fmt: skip
    subprocess.run([*cmd, "--out", str(out), *sets], check=True, capture_output=True)
    pts = out / "points"
    assert sorted(p.name for p in pts.iterdir()) == [
        "u_red=4.json", "u_red=4.npz", "u_red=6.json", "u_red=6.npz",
    ]  # fmt: skip
    assert (out / "checkpoint.npz").is_file() and (out / "viv_response.png").is_file()
    first = json.loads((out / "summary.json").read_text())["metrics"]
    kept = (pts / "u_red=4.npz").stat().st_mtime_ns
    (pts / "u_red=6.json").unlink()  # as if the run was killed before that point finished
    subprocess.run([*cmd, "--resume", str(out)], check=True, capture_output=True)
    assert (pts / "u_red=4.npz").stat().st_mtime_ns == kept, "a finished point is not recomputed"
    assert (pts / "u_red=6.json").is_file()
    again = json.loads((out / "summary.json").read_text())["metrics"]
    assert again["points"][1]["amplitude_max"] == first["points"][1]["amplitude_max"]  # deterministic
    with np.load(out / "result.npz") as z:
        assert list(z["u_red"]) == [4.0, 6.0]
