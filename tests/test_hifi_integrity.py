"""A failed command changes nothing: a refused ``--resume`` (corrupt or tampered checkpoint, changed
parameter, shorter duration) leaves every file of the run directory byte-identical; Ctrl-C during a
coupled run ends it with exit 130 and a checkpoint from which ``--resume`` gives the uninterrupted
result bit for bit; plans that cannot finish are refused before the first step, naming the parameter.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from usr_rs.cli import main
from usr_rs.hifi.checkpoint import checksum

USR_RS = shutil.which("usr-rs")
needs_cli = pytest.mark.skipif(USR_RS is None, reason="the usr-rs console script is not on PATH")
# one level on a coarse grid: the run machinery, not the physics
COARSE = ["--set", "nx=256", "--set", "ny=128", "--set", "patch_ratio=0"]


def _main(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(list(argv))
    return rc, err.getvalue()


def _hashes(d: Path) -> dict[str, str]:
    """SHA-256 of every file under ``d`` (hidden ones included), by relative path."""
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*"))
            if p.is_file()}  # fmt: skip


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A finished 0.2 s paper-hifi run with checkpoints every 0.05 s."""
    d = tmp_path_factory.mktemp("run") / "D"
    rc, err = _main("run", "paper-hifi", "--out", str(d), "--duration", "0.2", "--no-progress", *COARSE,
                    "--set", "checkpoint_every=0.05")  # fmt: skip
    assert rc == 0, err
    return d


def _tamper(ck: Path, change, sign: bool) -> None:
    with np.load(ck) as z:
        data = {k: z[k] for k in z.files}
    change(data)
    if sign:
        data["checksum"] = np.asarray(checksum(data))
    buf = io.BytesIO()
    np.savez_compressed(buf, **data)
    ck.write_bytes(buf.getvalue())


def _nan_in_rec_px(data):
    data["rec_px"] = data["rec_px"].copy()
    data["rec_px"][3] = np.nan


def _drop_last_rows(data):
    for k in [k for k in data if k.startswith("rec_")]:
        data[k] = data[k][:-1]


def _flip_bytes(ck: Path) -> None:
    b = bytearray(ck.read_bytes())
    for i in range(len(b) // 3, len(b) // 3 + 500):
        b[i] ^= 0xFF
    ck.write_bytes(bytes(b))


DAMAGE = {
    "corrupt": (lambda ck: _flip_bytes(ck), "checkpoint.npz"),
    "nan-rec_px": (lambda ck: _tamper(ck, _nan_in_rec_px, sign=True), "rec_px must hold finite floats"),
    "unsigned-nan": (lambda ck: _tamper(ck, _nan_in_rec_px, sign=False), "checksum does not match"),
    "dropped-rows": (lambda ck: _tamper(ck, _drop_last_rows, sign=True), "holds 19 control periods"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_refused_resume_of_a_damaged_checkpoint_changes_no_file(tmp_path, run_dir, damage):
    d = tmp_path / "D"
    shutil.copytree(run_dir, d)
    make, words = DAMAGE[damage]
    make(d / "checkpoint.npz")
    (d / ".result.npz.ab12cd34.tmp").write_bytes(b"a killed writer's temporary")
    before = _hashes(d)
    rc, err = _main("run", "paper-hifi", "--resume", str(d), "--duration", "0.4", "--no-progress")
    assert rc == 2 and words in err and str(d / "checkpoint.npz") in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert _hashes(d) == before  # params.json still says 0.2 s; the temporary is still there


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--set", "ky=0.3"], "ky: 0.1 in params.json, 0.3 requested"),
        (["--duration", "0.1"], "duration 0.1 s is shorter than the stored run's 0.2 s"),
        (["--set", "duration=0.5", "--duration", "0.4"], "duration is given twice"),
    ],
)
def test_a_refused_resume_of_other_parameters_changes_no_file(tmp_path, run_dir, argv, words):
    d = tmp_path / "D"
    shutil.copytree(run_dir, d)
    before = _hashes(d)
    rc, err = _main("run", "paper-hifi", "--resume", str(d), "--no-progress", *argv)
    assert rc == 2 and words in err, err
    assert _hashes(d) == before


def test_an_accepted_resume_extends_and_records_the_new_duration(tmp_path, run_dir):
    d = tmp_path / "D"
    shutil.copytree(run_dir, d)
    rc, err = _main("run", "paper-hifi", "--resume", str(d), "--duration", "0.3", "--no-progress")
    assert rc == 0, err
    assert json.loads((d / "params.json").read_text())["duration"] == 0.3
    with np.load(d / "result.npz") as z:
        assert z["t"].size == 30
    assert not list(d.glob(".*.tmp"))


# --- Ctrl-C -----------------------------------------------------------------------------------------


def _cli(out: Path, *extra: str) -> list[str]:
    return [USR_RS, "run", "paper-hifi", "--no-progress", *COARSE, "--set", "checkpoint_every=none", *extra]


@needs_cli
def test_sigint_ends_the_run_with_130_and_a_checkpoint_that_resumes_bit_identically(tmp_path):
    full = tmp_path / "full"
    ref = subprocess.run([*_cli(full), "--out", str(full), "--duration", "2.0"], capture_output=True,
                         text=True, timeout=900)  # fmt: skip
    assert ref.returncode == 0, ref.stderr
    out = tmp_path / "cut"
    proc = subprocess.Popen([*_cli(out), "--out", str(out), "--duration", "2.0"], stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        t0 = time.perf_counter()
        while not (out / "params.json").exists():  # written just before the first step
            assert proc.poll() is None and time.perf_counter() - t0 < 120
            time.sleep(0.02)
        time.sleep(1.0)
        assert proc.poll() is None, "the run finished before the interrupt"
        proc.send_signal(signal.SIGINT)
        t_sig = time.perf_counter()
        rc = proc.wait(timeout=30)
        waited = time.perf_counter() - t_sig
        err = proc.stderr.read() if proc.stderr else ""
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 130, err
    assert "interrupted at t = " in err and "checkpoint.npz written" in err, err
    assert f"continue with: usr-rs run paper-hifi --resume {out}" in err, err
    assert "Traceback" not in err
    assert waited < 5.0, f"the run took {waited:.2f} s to stop"  # one control period at most (loaded host)
    resumed = subprocess.run([USR_RS, "run", "paper-hifi", "--resume", str(out), "--no-progress"],
                             capture_output=True, text=True, timeout=900)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    with np.load(full / "result.npz") as a, np.load(out / "result.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            assert np.array_equal(a[k], b[k]), k


def test_interrupt_request_outside_the_main_thread_changes_nothing():
    import threading

    from usr_rs.hifi.interrupt import StopRequest

    seen = []

    def body():
        with StopRequest() as s:
            seen.append((s._installed, signal.getsignal(signal.SIGINT) is signal.default_int_handler))

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == [(False, True)]
    with StopRequest() as s:
        assert signal.getsignal(signal.SIGINT) == s._handler
        signal.raise_signal(signal.SIGINT)  # the first one only asks
        assert s.requested
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)  # the second one stops at once
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# --- plans that cannot finish ----------------------------------------------------------------------


@needs_cli
@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (
            ["paper-hifi", "--duration", "1", "--set", "nx=128", "--set", "ny=64", "--set", "lcfl=1e-12"],
            "lcfl",
        ),
        (
            [
                "viv-cylinder",
                "--duration",
                "1",
                "--set",
                "d_over_h=8",
                "--set",
                "window_start=0.5",
                "--set",
                "u_red=1e-30",
            ],
            "u_red",
        ),  # fmt: skip
        (["paper-hifi", "--set", "Re=1e-30"], "Re"),
    ],
)
def test_plans_that_cannot_finish_exit_2_before_the_first_step(tmp_path, argv, name):
    t0 = time.perf_counter()
    proc = subprocess.run([USR_RS, "run", *argv, "--out", str(tmp_path / "o"), "--no-progress"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    wall = time.perf_counter() - t0
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"usr-rs: error: {name} "), lines[0]
    assert wall < 5.0, wall
    assert not (tmp_path / "o").exists()  # refused before the run directory was made


def test_the_work_budget_counts_every_step_limit():
    from usr_rs.params import TableII
    from usr_rs.params.budget import swimmer_step_limits
    from usr_rs.scenarios.viv import VivParams

    p = TableII()
    lim = {x.parameter: x.dt for x in swimmer_step_limits(p)}
    assert lim["dt_max"] == p.dt_max
    assert lim["Re"] == pytest.approx(0.9 * p.body_h**2 / (4 * p.nu))  # vpm_core's stable_dt
    assert lim["lcfl"] == pytest.approx(p.lcfl * 2 * p.b / max(p.Vm, abs(p.Vx) + p.vy_amp))
    assert min(lim.values()) == p.dt_max  # the defaults: the cap sets the step
    with pytest.raises(ValueError, match=r"^duration must be <= 10000 s .*step cap"):
        TableII(duration=1e5)  # dt_max binds: the step-cap message
    with pytest.raises(ValueError, match=r"^lcfl makes the fluid step"):
        TableII(lcfl=1e-6)
    assert TableII(lcfl=1e-3).lcfl == 1e-3  # 100 s at ~2.5e-5 s: 4e6 steps, within the cap
    # the spring's period must span 10 steps of dt_max = 0.0028 s: u_red·d/u >= 0.028 s
    assert VivParams(u_red=0.03).u_red == 0.03
    with pytest.raises(ValueError, match=r"^u_red gives a natural period u_red·d/u = 0.02 s"):
        VivParams(u_red=0.02)
    with pytest.raises(ValueError, match=r"^re makes the fluid step 0.9 h²/\(4ν\)"):
        VivParams(re=1e-9)
