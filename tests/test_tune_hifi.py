"""usr_rs.tune.hifi (a tuned ideal design carried onto the App. D controller) and usr_rs.tune.coupled
(the verification metrics of a coupled run), with ``usr-rs tune-hifi`` and benches/hifi_tuned_gains.py."""

from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from usr_rs.params import TableI
from usr_rs.params.hifi import TableIIWeakCurrent
from usr_rs.tune import coupled, hifi

ROOT = Path(__file__).resolve().parents[1]
#: A tuned design: every searched field changed (values of the order the search finds).
TUNED = {"k": 0.044, "k_R": 2.2, "K1": 0.48, "K2": 11.0, "K3": 2.0, "k_phi1": 5.0, "k_phi2": 10.0,
         "k_lambda1": 1.6, "k_lambda2": 2.8, "alpha": 0.086, "vd_max": 0.165}  # fmt: skip


def _report(tmp_path: Path, values: dict[str, float]) -> Path:
    path = tmp_path / "report.json"
    path.write_text(json.dumps({"configuration": {"base": TableI().to_dict()}, "chosen": {"values": values}}))
    return path


def test_counterparts_scale_by_the_ideal_factor_and_kr_meets_115_at_its_margin():
    ref, ideal = TableIIWeakCurrent(), TableI()
    g = hifi.map_gains(TUNED, ideal_ref=ideal, hifi_ref=ref)
    for h, i in hifi.COUNTERPARTS.items():
        assert g[h] / getattr(ref, h) == pytest.approx(TUNED[i] / getattr(ideal, i), rel=1e-14), h
    assert g["vd_max"] == TUNED["vd_max"]
    # (115): KR > (λ1 + Kθ)/2, held at exactly its margin
    assert g["k_R"] == pytest.approx((ref.lambda1 + g["K1"]) / 2 + hifi.MARGINS["(115)"], rel=1e-14)
    rows = hifi.hifi_conditions(ref.replace(**g))
    assert rows["short"] == {}
    assert rows["margins"]["(115)"] == pytest.approx(hifi.MARGINS["(115)"], abs=1e-12)
    # the reference gains miss (115): KR = 5 against (6 + 5)/2
    assert hifi.hifi_conditions(ref)["margins"]["(115)"] == pytest.approx(5.0 - 5.5)


def test_the_reference_design_maps_onto_the_reference_gains_but_kr():
    ref = TableIIWeakCurrent()
    same = {n: getattr(TableI(), n) for n in TUNED}
    g = hifi.map_gains(same, hifi_ref=ref)
    for h in hifi.COUNTERPARTS:
        assert g[h] == pytest.approx(getattr(ref, h), rel=1e-15)
    assert g["vd_max"] == TableI().vd_max
    assert g["k_R"] == pytest.approx(6.0, rel=1e-14)  # (6 + 5)/2 + 0.5


def test_map_gains_bad_input():
    ref = TableIIWeakCurrent()
    with pytest.raises(ValueError, match="not TableI's"):
        hifi.map_gains({"k_theta": 1.0}, hifi_ref=ref)
    with pytest.raises(ValueError, match="tuned k must be a finite number > 0"):
        hifi.map_gains({"k": -0.1}, hifi_ref=ref)
    with pytest.raises(TypeError, match="hifi_ref must be a TableII"):
        hifi.map_gains(TUNED, hifi_ref=TableI())
    with pytest.raises(ValueError, match=r"miss App\. D rows.*geom"):
        hifi.map_gains(TUNED, hifi_ref=ref, margins={"geom": 0.99})
    with pytest.raises(ValueError, match="no chosen design"):
        hifi.tuned_values({"chosen": None})


def test_cli_prints_the_mapped_sets_and_both_rows(tmp_path):
    rep = _report(tmp_path, TUNED)
    exe = [sys.executable, "-m", "usr_rs.cli", "tune-hifi", str(rep)]
    sets = subprocess.run([*exe, "--sets"], capture_output=True, text=True, check=True).stdout.split()
    got = dict(s.split("=", 1) for s in sets if s != "--set")
    want = hifi.map_gains(TUNED, hifi_ref=TableIIWeakCurrent())
    assert {k: float(v) for k, v in got.items()} == want  # repr round-trips every float exactly
    out = json.loads(subprocess.run([*exe, "--json"], capture_output=True, text=True, check=True).stdout)
    assert out["conditions"]["reference"]["(115)"] < 0 < out["conditions"]["tuned"]["(115)"]
    assert out["reference"]["k_R"] == TableIIWeakCurrent().k_R
    bad = subprocess.run([*exe, "--margin", "(115)=big"], capture_output=True, text=True)
    assert bad.returncode == 2 and "(115) must be a number" in bad.stderr
    (tmp_path / "other.json").write_text("{}")
    bad = subprocess.run([*exe[:-1], str(tmp_path / "other.json")], capture_output=True, text=True)
    assert bad.returncode == 2 and "no configuration.base" in bad.stderr


def _synthetic_run(T: float = 40.0, dt: float = 0.01, P: float = 0.8, A: float = 0.03, B: float = 0.05):
    t = np.arange(0.0, T, dt)
    n = 7
    dphi = np.full((t.size, n), 1e-3)
    return {
        "t": t, "ex": A * np.sin(t), "ey": B * np.cos(t), "ex_hat": 0.5 * A * np.sin(t),
        "ey_hat": 0.5 * B * np.cos(t), "px": np.full(t.size, 1.0), "py": np.full(t.size, 0.5),
        "vt": np.full(t.size, 0.05), "Vd": np.full(t.size, 0.05), "power": np.full(t.size, P),
        "period_work": np.full(t.size, P * dt), "period_dt": np.full(t.size, dt), "dphi": dphi,
        "u": np.full((t.size, n), P * dt / (n * 1e-3)), "phi": np.cumsum(dphi, axis=0),
        "joint_work": np.float64(P * dt * t.size), "lambda_dot": np.full(t.size, 3.0),
    }  # fmt: skip


def test_run_metrics_of_a_known_signal():
    p = TableIIWeakCurrent()
    a = _synthetic_run()
    tail = 8 * math.pi  # four periods of ex, ey: the RMS of a sine is its amplitude/√2
    m = coupled.run_metrics(a, p, tail)
    assert m["tail_rms_e"] == pytest.approx(math.hypot(0.03, 0.05) / math.sqrt(2), rel=2e-3)
    assert m["tail_rms_e_hat"] == pytest.approx(0.5 * m["tail_rms_e"], rel=1e-12)
    assert m["tail_max_abs_ey"] == pytest.approx(0.05, rel=1e-4)
    assert m["joint_energy_J_per_m"] == pytest.approx(0.8 * 40.0, rel=1e-12)
    assert m["mean_joint_power_W_per_m"] == pytest.approx(0.8, rel=1e-12)
    assert m["positive_joint_work_J_per_m"] == pytest.approx(0.8 * 40.0, rel=1e-9)
    assert coupled.saving(m, {**m, "joint_energy_J_per_m": 24.0}, "joint_energy_J_per_m") == pytest.approx(
        0.25
    )
    with pytest.raises(ValueError, match="tail must be in"):
        coupled.run_metrics(a, p, 100.0)
    with pytest.raises(ValueError, match="nonzero"):
        coupled.saving({"e": 0.0}, {"e": 1.0}, "e")


@pytest.mark.parametrize("tail", [0.1])
def test_bench_writes_a_source_from_two_coupled_runs(tmp_path, tail):
    from usr_rs.cli import main

    coarse = ["--set=nx=256", "--set=ny=128", "--set=patch_ratio=0", "--duration", "0.2", "--no-progress"]
    rep = _report(tmp_path, TUNED)
    sets = subprocess.run([sys.executable, "-m", "usr_rs.cli", "tune-hifi", str(rep), "--sets"],
                          capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert main(["run", "paper-hifi", "--out", str(tmp_path / "a"), *coarse]) == 0
    assert main(["run", "paper-hifi", "--out", str(tmp_path / "b"), *coarse, *shlex.split(sets)]) == 0
    src = tmp_path / "source.json"
    subprocess.run([sys.executable, str(ROOT / "benches" / "hifi_tuned_gains.py"), str(tmp_path / "a"),
                    str(tmp_path / "b"), "--tail", str(tail), "--json", str(src)], check=True,
                   capture_output=True)  # fmt: skip
    doc = json.loads(src.read_text())
    assert all(doc[k] for k in ("command", "commit", "date", "machine", "source"))
    rows = {r["quantity"]: r for r in doc["data"]["rows"]}
    assert rows["App. D (115) margin"]["paper"] == pytest.approx(-0.5)
    assert rows["App. D (115) margin"]["tuned"] == pytest.approx(hifi.MARGINS["(115)"], abs=1e-12)
    with np.load(tmp_path / "b" / "result.npz") as z:
        work = float(z["joint_work"])
    assert rows["joint energy ∫P dt"]["tuned"] == work
    e = [rows["joint energy ∫P dt"][k] for k in ("paper", "tuned")]
    assert doc["data"]["saving"]["joint_energy"] == pytest.approx(1 - e[1] / e[0], rel=1e-12)
