"""The ``usr-rs`` command line end to end on paper-ideal, and its error exits."""

import json
import subprocess
import sys

import numpy as np
import pytest
from usr_rs import cli


def test_run_paper_ideal_end_to_end(tmp_path):
    out = tmp_path / "tmp"
    proc = subprocess.run(
        [sys.executable, "-m", "usr_rs.cli", "run", "paper-ideal", "--out", str(out), "--duration", "5"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    with np.load(out / "result.npz") as z:
        for key in ("t", "px", "py", "ex", "ey", "eta", "vt", "Vd", "r", "rd", "u_norm", "case_k"):
            assert key in z.files, key
        assert z["px"].shape == (3, 51) and z["case_k"].tolist() == [0.025, 0.05, 0.1]
        assert np.all(np.isfinite(z["px"]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "paper-ideal" and summary["params"]["duration"] == 5.0
    cases = summary["metrics"]["cases"]
    assert len(cases) == 3 and all(c["status"] == "ok" for c in cases)
    assert all(c["tail_max_abs_vt_minus_Vd"] < 0.05 for c in cases)
    assert (out / "fig5.png").stat().st_size > 10_000
    assert json.loads((out / "params.json").read_text())["k_cases"] == [0.025, 0.05, 0.1]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "paper-ideal", "--set", "m=-1"], "m must be"),
        (["run", "paper-ideal", "--set", "n_links=0"], "n_links must be"),
        (["run", "paper-ideal", "--set", "cp=nan"], "cp must be"),
        (["run", "paper-ideal", "--set", "Vx=0.2"], "Vx = 0.2"),
        (["run", "paper-ideal", "--set", "kk=1"], "unknown parameter 'kk'"),
        (["run", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["run", "paper-ideal", "--set", "k_cases=0.1,-0.2"], r"k_cases[1] must be"),
    ],
)
def test_bad_input_exits_nonzero_naming_the_parameter(tmp_path, capsys, argv, message):
    code = cli.main(argv + ["--out", str(tmp_path / "o"), "--duration", "0.5", "--no-progress"])
    assert code != 0
    assert message in capsys.readouterr().err
