"""Faults at the command line, each through the installed console script (cwd outside the tree):

- output directories never mix runs (refuse, --overwrite clears run files only, --resume checks
  the stored parameters, --resume of a scenario without checkpoints is refused from the registry);
- a run that stops early saves its results and exits 1 with one line saying why; an undefined
  metric is a warning;
- bad paths and corrupt files are one line ``usr-rs: error: ...`` with status 2, a Rust panic one
  line with status 3, never a traceback;
- stale temporaries of a killed writer are removed when a run starts;
- check-gains does not claim (34) holds without a trajectory.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from usr_rs import scenarios
from usr_rs.results import is_stale_temporary, remove_stale_temporaries

USR_RS = shutil.which("usr-rs")
pytestmark = pytest.mark.skipif(USR_RS is None, reason="the usr-rs console script is not installed")


def usr_rs(*args, cwd, timeout=300, env=None):
    return subprocess.run(
        [USR_RS, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


def one_line_error(proc, code, *needles):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("usr-rs: "), proc.stderr
    for n in needles:
        assert n in last, (n, last)
    return last


IDEAL = ("--duration", "1", "--no-progress")


def fake_hifi_run(d):
    """A directory as a finished hi-fi run leaves it."""
    d.mkdir()
    for f in ("params.json", "summary.json"):
        (d / f).write_text("{}")
    (d / "checkpoint.npz").write_bytes(b"PK")
    (d / "result.npz").write_bytes(b"PK")
    for f in ("fig7.png", "fig8.png"):
        (d / f).write_bytes(b"\x89PNG")
    (d / "fields").mkdir()
    (d / "fields" / "omega_0001.000.vti").write_text("<VTKFile/>")
    (d / ".result.npz.abcd1234.tmp").write_bytes(b"half")
    return d


# --- output directories ------------------------------------------------------------------------
def test_out_dir_holding_another_run_is_refused_then_overwritten(tmp_path):
    d = fake_hifi_run(tmp_path / "run")
    before = sorted(p.name for p in d.rglob("*"))
    one_line_error(usr_rs("run", "paper-ideal", "--out", d, *IDEAL, cwd=tmp_path), 2, "already holds a run",
                   "--overwrite")  # fmt: skip
    assert sorted(p.name for p in d.rglob("*")) == before  # nothing touched
    proc = usr_rs("run", "paper-ideal", "--out", d, "--overwrite", *IDEAL, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    left = {p.name for p in d.iterdir()}
    assert {"params.json", "summary.json", "result.npz", "fig5.png"} <= left
    assert not left & {"checkpoint.npz", "fields", "fig7.png", "fig8.png", ".result.npz.abcd1234.tmp"}
    assert json.loads((d / "summary.json").read_text())["scenario"] == "paper-ideal"


def test_overwrite_never_deletes_foreign_files(tmp_path):
    d = fake_hifi_run(tmp_path / "run")
    (d / "notes.txt").write_text("mine")
    one_line_error(usr_rs("run", "paper-ideal", "--out", d, "--overwrite", *IDEAL, cwd=tmp_path), 2,
                   "notes.txt", "not deleting")  # fmt: skip
    assert (d / "notes.txt").read_text() == "mine" and (d / "checkpoint.npz").exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.csv").write_text("1,2")
    for extra in ((), ("--overwrite",)):
        one_line_error(usr_rs("run", "paper-ideal", "--out", other, *extra, *IDEAL, cwd=tmp_path), 2,
                       "not a usr_rs run directory", "data.csv")  # fmt: skip
    assert (other / "data.csv").exists()
    # a sweep directory is not a run's either (summary.json, but also points.jsonl ...)
    sw = tmp_path / "sw"
    sw.mkdir()
    for f in ("summary.json", "sweep.json", "points.jsonl", "sweep.csv"):
        (sw / f).write_text("{}")
    one_line_error(
        usr_rs("run", "paper-ideal", "--out", sw, "--overwrite", *IDEAL, cwd=tmp_path), 2, "points.jsonl"
    )
    assert (sw / "points.jsonl").exists()


def test_resume_is_decided_by_the_registry(tmp_path):
    assert not scenarios.get("paper-ideal").resumable
    assert scenarios.get("paper-hifi").resumable and scenarios.get("paper-hifi").writes_out_dir
    d = tmp_path / "ideal"
    assert usr_rs("run", "paper-ideal", "--out", d, *IDEAL, cwd=tmp_path).returncode == 0
    one_line_error(usr_rs("run", "paper-ideal", "--resume", d, cwd=tmp_path), 2, "does not support --resume")


def _stored_hifi(tmp_path, **changes):
    d = tmp_path / "hifi"
    d.mkdir()
    p = scenarios.make_params("paper-hifi", changes)
    (d / "params.json").write_text(p.to_json())
    return d, p


def test_resume_refuses_changed_parameters_and_a_shorter_duration(tmp_path):
    d, p = _stored_hifi(tmp_path, duration=5.0)
    other_ky = p.ky * 1.5
    last = one_line_error(
        usr_rs(
            "run",
            "paper-hifi",
            "--resume",
            d,
            "--duration",
            "6",
            "--set",
            f"ky={other_ky}",
            "--set",
            f"kx={p.kx * 2}",
            cwd=tmp_path,
        ),  # fmt: skip
        2,
        "--set changes parameters",
    )
    assert f"ky: {p.ky!r} in params.json, {other_ky!r} requested" in last and "kx:" in last
    one_line_error(usr_rs("run", "paper-hifi", "--resume", d, "--duration", "4", cwd=tmp_path), 2, "shorter")
    # --set of the stored value and a longer --duration pass the check; without a checkpoint the
    # resume is refused before anything is written
    proc = usr_rs("run", "paper-hifi", "--resume", d, "--set", f"ky={p.ky}", "--duration", "6", cwd=tmp_path)
    one_line_error(proc, 2, "no checkpoint.npz", "--overwrite")
    assert json.loads((d / "params.json").read_text())["duration"] == 5.0


def test_resume_params_extends_the_duration(tmp_path):
    from usr_rs.cli import resume_params

    d, p = _stored_hifi(tmp_path, duration=5.0)
    (d / "checkpoint.npz").write_bytes(b"")
    sc = scenarios.get("paper-hifi")
    assert resume_params(sc, d, [], None) == p
    assert resume_params(sc, d, [f"ky={p.ky}"], 8.0) == p.replace(duration=8.0)
    assert resume_params(sc, d, ["duration=7"], None).duration == 7.0
    with pytest.raises(ValueError, match="ky"):
        resume_params(sc, d, [f"ky={p.ky + 0.1}"], None)


def test_resume_needs_a_run_directory(tmp_path):
    one_line_error(
        usr_rs("run", "paper-hifi", "--resume", tmp_path / "nope", cwd=tmp_path), 2, "no such directory"
    )
    (tmp_path / "empty").mkdir()
    one_line_error(
        usr_rs("run", "paper-hifi", "--resume", tmp_path / "empty", cwd=tmp_path), 2, "no params.json"
    )
    d, _ = _stored_hifi(tmp_path)
    (d / "summary.json").write_text(json.dumps({"scenario": "paper-ideal"}))
    one_line_error(usr_rs("run", "paper-hifi", "--resume", d, cwd=tmp_path), 2, "'paper-ideal'")


# --- exit status of runs -----------------------------------------------------------------------
def test_a_run_that_stops_early_saves_and_exits_1(tmp_path):
    proc = usr_rs("run", "paper-ideal", "--out", "o", "--set", "eta0_deg=170", *IDEAL, cwd=tmp_path)
    last = one_line_error(proc, 1, "usr-rs: run stopped early:", "k = 0.025", "heading error")
    assert "at t = " in last
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert any(c["status"] != "ok" for c in summary["metrics"]["cases"])
    assert (tmp_path / "o" / "result.npz").exists()


def test_run_status_reads_metrics_and_cases():
    from usr_rs.cli import run_status
    from usr_rs.results import Result

    assert run_status(Result("x", {}, metrics={"status": "ok"})) == "ok"
    assert run_status(
        Result("x", {}, metrics={"status": "stopped at t = 0.25 s: links 0 and 2 overlap"})
    ) == ("stopped at t = 0.25 s: links 0 and 2 overlap")
    res = Result("x", {}, metrics={"cases": [{"status": "ok"}, {"status": "bad", "fail_time": 1.5}]},
                 cases={"k": [0.1, 0.2]})  # fmt: skip
    assert run_status(res) == "k = 0.2: bad at t = 1.500 s"


def test_cylinder_without_shedding_warns_instead_of_a_silent_nan(tmp_path):
    proc = usr_rs("run", "cylinder-re100", "--out", "cyl", "--duration", "2", "--set", "window_start=1",
                  "--set", "d_over_h=8", "--no-progress", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "warning: no periodic vortex shedding" in proc.stderr
    s = json.loads((tmp_path / "cyl" / "summary.json").read_text())
    assert s["metrics"]["strouhal"] is None
    assert any("strouhal" in w and "undefined" in w for w in s["warnings"])


# --- one-line errors -----------------------------------------------------------------------------
def test_bad_out_paths_are_one_line_errors(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("x")
    one_line_error(
        usr_rs("run", "paper-ideal", "--out", f / "out", *IDEAL, cwd=tmp_path), 2, "Not a directory"
    )
    one_line_error(usr_rs("run", "paper-ideal", "--out", f, *IDEAL, cwd=tmp_path), 2, "not a directory")
    assert f.read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_unwritable_out_is_a_one_line_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        one_line_error(
            usr_rs("run", "paper-ideal", "--out", ro / "o", *IDEAL, cwd=tmp_path), 2, "Permission denied"
        )
    finally:
        ro.chmod(0o700)


@pytest.fixture(scope="module")
def saved_ideal(tmp_path_factory):
    d = tmp_path_factory.mktemp("saved")
    proc = usr_rs("run", "paper-ideal", "--out", d / "ideal", *IDEAL, cwd=d)
    assert proc.returncode == 0, proc.stderr
    return d / "ideal"


def _flip(data: bytes, at: int) -> bytes:
    b = bytearray(data)
    for i in range(at, min(at + 64, len(b))):
        b[i] ^= 0xFF
    return bytes(b)


@pytest.mark.parametrize("damage", ["truncated", "flipped", "missing-member", "not-a-zip", "summary"])
def test_corrupt_saved_results_are_one_line_errors(tmp_path, saved_ideal, damage):
    import zipfile

    d = tmp_path / "r"
    shutil.copytree(saved_ideal, d)
    npz = d / "result.npz"
    data = npz.read_bytes()
    if damage == "truncated":
        npz.write_bytes(data[: len(data) // 2])
    elif damage == "flipped":
        npz.write_bytes(_flip(data, len(data) // 3))
    elif damage == "missing-member":
        with zipfile.ZipFile(npz) as zin, zipfile.ZipFile(d / "x.npz", "w") as zout:
            for n in zin.namelist():
                if n != "ex.npy":
                    zout.writestr(n, zin.read(n))
        (d / "x.npz").replace(npz)
    elif damage == "not-a-zip":
        npz.write_text("hello")
    else:
        (d / "summary.json").write_text('{"scenario": "paper-ideal", "par')
    proc = usr_rs("check-gains", "--result", d, "--case", "0", "--tail", "0.5", cwd=tmp_path)
    if damage == "missing-member":  # a readable result without ex: the rows needing it are n/a
        assert proc.returncode in (0, 2) and "Traceback" not in proc.stderr, proc.stderr
    else:
        one_line_error(proc, 2, "usr-rs: error:", "summary.json" if damage == "summary" else "result.npz")


def test_a_rust_panic_is_a_one_line_internal_error_with_status_3(tmp_path):
    # pyo3 raises pyo3_runtime.PanicException (a BaseException); inject one into `usr-rs list`
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        textwrap.dedent(
            """
            import usr_rs.cli

            class PanicException(BaseException):
                pass

            def _panic(args):
                raise PanicException("index out of bounds: the len is 3 but the index is 7")

            usr_rs.cli._cmd_list = _panic
            """
        )
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    proc = usr_rs("list", cwd=tmp_path, env=env)
    if proc.returncode == 0:
        pytest.skip("sitecustomize is not honoured by this interpreter")
    one_line_error(proc, 3, "internal error", "index out of bounds")


# --- stale temporaries ---------------------------------------------------------------------------
def test_stale_temporaries_of_a_killed_writer_are_removed(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    # a writer SIGKILLed between creating its temporary and the rename
    child = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import os, time
        import usr_rs.results as r
        os.fsync = lambda fd: time.sleep(60)
        r.atomic_write_bytes(r.Path({str(d)!r}) / "summary.json", b"x" * 1000)
        """)])  # fmt: skip
    try:
        for _ in range(300):
            tmps = [p for p in d.iterdir() if is_stale_temporary(p.name)]
            if tmps:
                break
            time.sleep(0.05)
        assert tmps, "the writer did not start"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert tmps[0].exists() and not (d / "summary.json").exists()
    (d / "keep.tmp").write_text("not ours")
    (d / ".hidden.tmp").write_text("not ours either")
    (d / "frames").mkdir()
    (d / "frames" / ".frame_0001.npz.zzzz_999.tmp").write_text("ours")
    removed = remove_stale_temporaries(d)
    assert sorted(p.name for p in removed) == sorted([tmps[0].name, ".frame_0001.npz.zzzz_999.tmp"])
    assert (d / "keep.tmp").exists() and (d / ".hidden.tmp").exists()
    assert remove_stale_temporaries(tmp_path / "missing") == []


def test_a_run_start_removes_stale_temporaries(tmp_path):
    d = tmp_path / "new"
    d.mkdir()
    (d / ".params.json.abcdefgh.tmp").write_text("{")  # only a temporary: an empty run directory
    with pytest.raises(FileExistsError):  # no run marker: not ours to clear...
        from usr_rs.results import prepare_out_dir

        prepare_out_dir(d)
    (d / ".params.json.abcdefgh.tmp").unlink()
    assert usr_rs("run", "paper-ideal", "--out", d, *IDEAL, cwd=tmp_path).returncode == 0
    assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]


# --- check-gains (34) --------------------------------------------------------------------------
def test_check_gains_does_not_claim_34_without_a_trajectory(tmp_path, saved_ideal):
    proc = usr_rs("check-gains", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = {r["label"]: r for r in json.loads(proc.stdout)["rows"]}
    assert rows["(34)"]["status"] == "n/a" and rows["(34)"]["margin"] is None
    assert rows["(34)"]["detail"].startswith("not checked (needs a trajectory")
    # the other rows keep their margins
    assert rows["(33a)"]["status"] == "holds" and rows["Q(β)"]["margin"] is not None
    text = usr_rs("check-gains", cwd=tmp_path).stdout
    line = next(ln for ln in text.splitlines() if ln.startswith("(34)"))
    assert "holds" not in line and "not checked" in line
    proc = usr_rs(
        "check-gains", "--result", saved_ideal, "--case", "0", "--tail", "0.5", "--json", cwd=tmp_path
    )
    rows = {r["label"]: r for r in json.loads(proc.stdout)["rows"]}
    assert rows["(34)"]["status"] in ("holds", "FAILS") and rows["(34)"]["source"] == "trajectory"


def test_check_gains_of_a_scenario_without_the_paper_controller(tmp_path):
    one_line_error(usr_rs("check-gains", "--scenario", "toy-upas", cwd=tmp_path), 2, "toy-upas")


# --- registry ------------------------------------------------------------------------------------
def test_registry_is_one_table_with_capabilities():
    pending = {"paper-hifi-as-printed"}  # registered by paper_hifi.py once the rename lands
    for name, mod in scenarios.SCENARIOS.items():
        try:
            sc = scenarios.get(name)
        except ValueError:
            assert name in pending, name
            continue
        assert sc.name == name and sc.fn.__module__ == mod, name
        assert sc.writes_out_dir or not sc.resumable
    for alias, target in scenarios.ALIASES.items():
        assert target in scenarios.SCENARIOS
        assert scenarios.get(alias).params_cls is not None
    assert not scenarios.get("paper-ideal").writes_out_dir and not scenarios.get("toy-upas").resumable
    with pytest.raises(ValueError, match="SCENARIOS"):
        scenarios.register("not-in-the-table", object, "x")
    with pytest.raises(ValueError, match="unknown scenario"):
        scenarios.get("nope")


def test_shedding_warnings_name_the_cause():
    from usr_rs.scenarios.cylinder import shedding_metrics, shedding_warnings

    t = np.linspace(0, 10, 501)
    m = shedding_metrics(t, np.ones_like(t), np.zeros_like(t), 5.0, 0.1, 0.1)
    assert np.isnan(m["strouhal"])
    (w,) = shedding_warnings(m, 5.0, 10.0)
    assert "no periodic vortex shedding" in w
    m = shedding_metrics(t, np.ones_like(t), np.sin(2 * np.pi * t), 2.0, 0.1, 0.1)
    assert m["strouhal"] == pytest.approx(1.0, rel=1e-3) and shedding_warnings(m, 2.0, 10.0) == []
