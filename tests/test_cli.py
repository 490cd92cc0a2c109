"""The ``usr-rs`` command line through the installed console script: every subcommand end to end,
paper-ideal's result contract, and the one-line error exits for bad input.

Always the console script (``shutil.which("usr-rs")``) in a directory outside the source tree, never
``cli.main()`` in-process: an import that only fails in a fresh interpreter must fail here.
"""

import json
import shutil
import subprocess

import numpy as np
import pytest

USR_RS = shutil.which("usr-rs")
pytestmark = pytest.mark.skipif(USR_RS is None, reason="the usr-rs console script is not installed")


def usr_rs(*args, cwd, timeout=300, env=None):
    """Run the console script; returns the CompletedProcess (text mode)."""
    return subprocess.run(
        [USR_RS, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


def assert_one_line_error(proc, code=2, *needles):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr.strip().splitlines()
    assert err and err[-1].startswith("usr-rs: "), proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    for n in needles:
        assert n in err[-1], (n, err[-1])


def scenario_names(cwd) -> list[str]:
    proc = usr_rs("list", cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    return [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]


def test_every_subcommand_through_the_console_script(tmp_path):
    names = scenario_names(tmp_path)
    for required in ("paper-ideal", "cylinder-re100", "paper-hifi", "toy-upas", "wake-station-keeping"):
        assert required in names, names
    assert "paper-hifi-weak-current" in names  # an alias (or, before the rename, its own registration)
    for name in names:
        proc = usr_rs("params", name, cwd=tmp_path)
        assert proc.returncode == 0 and "duration" in proc.stdout, (name, proc.stderr)
        proc = usr_rs("params", name, "--json", cwd=tmp_path)
        assert proc.returncode == 0 and "duration" in json.loads(proc.stdout), (name, proc.stderr)

    proc = usr_rs("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("usr_rs "), proc.stderr

    proc = usr_rs("check-gains", cwd=tmp_path)
    assert proc.returncode == 0 and "(36a)" in proc.stdout, proc.stderr

    proc = usr_rs("sweep", "toy-upas", "--grid", "k=0.1,0.2", "--out", "sweep", "--duration", "20",
                  "--tail", "5", "--backend", "serial", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert '"monotone"' in proc.stdout and (tmp_path / "sweep" / "sweep.csv").exists()

    proc = usr_rs("roa", "--n", "2", "--duration", "2", "--backend", "serial", "--chunks", "1",
                  "--out", "roa", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["out"]

    out = tmp_path / "ideal"
    proc = usr_rs("run", "paper-ideal", "--out", "ideal", "--duration", "5", "--no-progress", cwd=tmp_path)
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

    # the saved result feeds check-gains: (34) is evaluated along it
    proc = usr_rs("check-gains", "--result", "ideal", "--case", "1", "--json", "--tail", "2", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = {r["label"]: r for r in json.loads(proc.stdout)["rows"]}
    assert rows["(34)"]["status"] in ("holds", "FAILS") and rows["(34)"]["source"] == "trajectory"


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
def test_bad_input_exits_2_with_one_line_naming_the_parameter(tmp_path, argv, message):
    proc = usr_rs(*argv, "--out", "o", "--duration", "0.5", "--no-progress", cwd=tmp_path)
    assert_one_line_error(proc, 2, "usr-rs: error:", message)
    assert not (tmp_path / "o" / "summary.json").exists()
