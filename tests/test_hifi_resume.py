"""Hi-fi runs survive ``kill -9``: the installed ``usr-rs`` console script is SIGKILLed at a random
moment after its first checkpoint, ``usr-rs run paper-hifi --resume DIR`` finishes it, and the result
is bit-identical to the uninterrupted run (a refused resume before it changes no file); a kill during a
checkpoint write never leaves an unreadable checkpoint. Also the default-grid smoke run of ``paper-hifi``.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from usr_rs.hifi.run import read_checkpoint
from usr_rs.params import TableII

USR_RS = shutil.which("usr-rs")
SETS = ["nx=256", "ny=128", "checkpoint_every=0.25"]
DURATION = "1.5"

needs_cli = pytest.mark.skipif(USR_RS is None, reason="the usr-rs console script is not on PATH")
needs_interval = pytest.mark.skipif(
    "checkpoint_every" not in {f.name for f in TableII.flat_fields()},
    reason="TableII has no checkpoint_every parameter yet (--set checkpoint_every=...)",
)


def _run_args(out: Path) -> list[str]:
    args = [USR_RS, "run", "paper-hifi", "--out", str(out), "--duration", DURATION, "--no-progress"]
    return args + [f"--set={s}" for s in SETS]


def _resume(out: Path, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([USR_RS, "run", "paper-hifi", "--resume", str(out), "--no-progress"], cwd=cwd,
                          capture_output=True, text=True, timeout=900)  # fmt: skip


def _extension_build() -> tuple[int, int]:
    """(mtime, size) of the compiled extension: other work may rebuild it while the tests run."""
    import usr_rs._core

    st = Path(usr_rs._core.__file__).stat()
    return st.st_mtime_ns, st.st_size


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The reference: the same run without interruption (and its wall time)."""
    build = _extension_build()
    cwd = tmp_path_factory.mktemp("ref")
    out = cwd / "full"
    t0 = time.perf_counter()
    proc = subprocess.run(_run_args(out), cwd=cwd, capture_output=True, text=True, timeout=900)
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr
    return out, wall, build


def _kill_after_first_checkpoint(out: Path, cwd: Path, rng: random.Random, wall: float) -> float:
    """Start the run, wait for its first checkpoint, SIGKILL it after a random delay; returns the
    delay (retries with a shorter one if the run finished first)."""
    for frac in (0.6, 0.3, 0.1):
        shutil.rmtree(out, ignore_errors=True)
        proc = subprocess.Popen(_run_args(out), cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            t0 = time.perf_counter()
            while not (out / "checkpoint.npz").exists():
                assert proc.poll() is None, "the run ended before its first checkpoint"
                assert time.perf_counter() - t0 < 900
                time.sleep(0.02)
            delay = rng.uniform(0.0, frac * wall)
            time.sleep(delay)
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
                assert proc.wait(timeout=60) == -signal.SIGKILL
                return delay
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    pytest.fail("the run always finished before the kill")


def _hashes(d: Path) -> dict[str, str]:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*"))
            if p.is_file()}  # fmt: skip


def _assert_identical(full: Path, resumed: Path) -> None:
    with np.load(full / "result.npz") as a, np.load(resumed / "result.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            assert np.array_equal(a[k], b[k]), k
    ma = json.loads((full / "summary.json").read_text())["metrics"]
    mb = json.loads((resumed / "summary.json").read_text())["metrics"]
    assert mb["status"] == "ok" and mb["fluid_steps"] == ma["fluid_steps"]  # pre-kill steps counted
    assert mb["sim_wall_time_s"] > 0
    # the Fig. 7 snapshots taken before the kill are restored
    sa, sb = read_checkpoint(full / "checkpoint.npz"), read_checkpoint(resumed / "checkpoint.npz")
    assert np.array_equal(sa["snap_t"], sb["snap_t"]) and np.array_equal(sa["snap_omega"], sb["snap_omega"])
    assert (resumed / "fig7.png").exists()
    assert not [p for p in resumed.rglob("*.tmp")], "orphan temporaries after the resume"


def _kill_and_resume(tmp_path: Path, uninterrupted, seed: int) -> None:
    full, wall, build = uninterrupted
    rng = random.Random(seed)
    out = tmp_path / f"killed{seed}"
    delay = _kill_after_first_checkpoint(out, tmp_path, rng, wall)
    ck = read_checkpoint(out / "checkpoint.npz")  # what the kill left is readable, its checksum holds
    before = _hashes(out)
    argv = [USR_RS, "run", "paper-hifi", "--resume", str(out), "--no-progress", "--set", "ky=0.3"]
    refused = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "ky" in refused.stderr, refused.stderr
    assert _hashes(out) == before  # a refused resume changes no file (stale temporaries included)
    proc = _resume(out, tmp_path)
    assert proc.returncode == 0, (
        f"seed {seed}, killed {delay:.2f} s after the first checkpoint: {proc.stderr}"
    )
    assert float(ck["t"]) >= 0.25
    if _extension_build() != build:  # a rebuilt solver need not reproduce the reference bit for bit
        pytest.skip("the compiled extension was rebuilt during the test; rerun it")
    _assert_identical(full, out)


@needs_cli
@needs_interval
def test_kill_9_then_resume_is_bit_identical(tmp_path, uninterrupted):
    _kill_and_resume(tmp_path, uninterrupted, seed=int.from_bytes(os.urandom(2), "little"))


@needs_cli
@needs_interval
@pytest.mark.slow
@pytest.mark.parametrize("trial", range(5))
def test_kill_9_then_resume_is_bit_identical_5_trials(tmp_path, uninterrupted, trial):
    _kill_and_resume(tmp_path, uninterrupted, seed=1000 + trial)


WRITER = """
import sys
from usr_rs.hifi.run import run_hifi
from usr_rs.params import TableIIWeakCurrent
out, resume = sys.argv[1], sys.argv[2] == "1"
run_hifi(TableIIWeakCurrent(nx=256, ny=128, duration=1.0), out_dir=out, resume=resume, checkpoint_every=0.01)
"""


def test_kill_during_checkpoint_writes_never_leaves_an_unreadable_checkpoint(tmp_path):
    """A checkpoint every control period, SIGKILLed at short random delays after a write: the
    checkpoint on disk always loads (atomic replace), and the next start clears the temporaries."""
    rng = random.Random(int.from_bytes(os.urandom(2), "little"))
    out = tmp_path / "w"
    ck = out / "checkpoint.npz"
    t_seen = []
    for _ in range(6):
        resume = "1" if ck.exists() else "0"
        before = ck.stat().st_mtime_ns if ck.exists() else 0
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out), resume], cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
        try:
            t0 = time.perf_counter()
            while not (ck.exists() and ck.stat().st_mtime_ns != before):
                assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
                assert time.perf_counter() - t0 < 600
                time.sleep(0.005)
            time.sleep(rng.uniform(0.0, 0.15))
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        t_seen.append(float(read_checkpoint(ck)["t"]))  # never unreadable
    assert t_seen == sorted(t_seen) and t_seen[-1] > t_seen[0]  # each restart resumed and went on


@needs_cli
def test_paper_hifi_default_grid_two_seconds(tmp_path):
    out = tmp_path / "Y"
    args = [USR_RS, "run", "paper-hifi", "--out", str(out), "--duration", "2", "--no-progress"]
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "paper-hifi" and s["metrics"]["status"] == "ok"
    assert s["params"]["nx"] == 512 and s["params"]["Vx"] == -0.05
