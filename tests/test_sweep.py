"""Sweeps: the toy UPAS system's exact ultimate bound, backends agree, resume does not recompute,
a Dask LocalCluster (separate worker processes) gives identical numbers and survives a killed worker."""

import json
import math
import os
import signal
import threading

import pytest
from usr_rs.sweep import monotone, parse_grid, run_sweep
from usr_rs.sweep.store import read_csv
from usr_rs.sweep.toy import ToyParams

KS = [0.025, 0.05, 0.1, 0.2, 0.4]


def numbers(tab):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in tab.rows]


def test_toy_sweep_exact_bound_and_monotone(tmp_path):
    tab = run_sweep("toy-upas", {"k": KS}, out_dir=tmp_path, backend="serial", duration=600.0)
    assert tab.column("k") == KS
    for r in tab.rows:
        exact = 0.02 / math.hypot(r["k"], 0.2)
        assert r["ub_ey_100s"] == pytest.approx(exact, rel=2e-3)
        assert r["status"] == "ok"
        # the scenario's own scalar metrics become columns m_<name>
        assert r["m_exact_bound_ey"] == pytest.approx(exact, rel=1e-12)
    assert monotone(tab.rows, "k", "ub_ey_100s")["monotone_decreasing"]
    assert (tmp_path / "bound_vs_k.png").stat().st_size > 1000
    back = read_csv(tab.csv_path)
    assert [r["ub_ey_50s"] for r in back] == tab.column("ub_ey_50s")  # exact float round trip
    assert json.loads((tmp_path / "sweep.json").read_text())["grid"] == {"k": KS}


def test_monotone_reports_violations():
    rows = [{"k": 1, "b": 3.0}, {"k": 2, "b": 4.0}, {"k": 3, "b": 1.0}]
    m = monotone(rows, "k", "b")
    assert not m["monotone_decreasing"] and m["violations"] == [{"k": [1, 2], "b": [3.0, 4.0]}]
    rows[1]["status"] = "non-finite state"
    m = monotone(rows, "k", "b")
    assert m["monotone_decreasing"] and m["excluded"][0]["k"] == 2
    assert monotone(rows[:2], "k", "b")["monotone_decreasing"] is None  # one finished point only


def test_local_pool_equals_serial_and_resume(tmp_path):
    grid = {"k": KS[:3], "amp": [0.01, 0.02]}
    ser = run_sweep("toy-upas", grid, out_dir=tmp_path / "s", backend="serial", plot=False)
    loc = run_sweep("toy-upas", grid, out_dir=tmp_path / "l", backend="local", workers=2, plot=False)
    assert len(loc) == 6 and numbers(loc) == numbers(ser)
    again = run_sweep("toy-upas", grid, out_dir=tmp_path / "l", backend="local", workers=2, plot=False)
    assert again.computed == 0 and numbers(again) == numbers(loc)
    # a crash mid-write leaves a partial last line: that point (only) is recomputed
    j = tmp_path / "l" / "points.jsonl"
    lines = j.read_bytes().splitlines(keepends=True)
    j.write_bytes(b"".join(lines[:4]) + lines[4][:10])
    part = run_sweep("toy-upas", grid, out_dir=tmp_path / "l", backend="serial", plot=False)
    assert part.computed == 2 and numbers(part) == numbers(ser)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep("toy-upas", grid, out_dir=tmp_path / "l", backend="serial", sets=["omega=0.3"])


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(grid={"kk": [1.0]}), "kk"),
        (dict(grid={"k": []}), "grid"),
        (dict(grid={"k": [-1.0]}), "k must be"),
        (dict(backend="ray"), "backend"),
        (dict(backend="local", scheduler="tcp://x:1"), "scheduler"),
        (dict(workers=0), "workers"),
        (dict(tails=[0.0]), "tails"),
    ],
)
def test_bad_inputs(tmp_path, kw, match):
    args = dict(grid={"k": [0.1]}, out_dir=tmp_path)
    args.update(kw)
    grid = args.pop("grid")
    with pytest.raises(ValueError, match=match):
        run_sweep("toy-upas", grid, **args)


def test_parse_grid_typed():
    assert parse_grid(ToyParams, ["k=0.1,0.2", "amp=1"]) == {"k": [0.1, 0.2], "amp": [1.0]}
    with pytest.raises(ValueError, match="--grid"):
        parse_grid(ToyParams, ["k"])


def test_cli_sweep_through_the_console_script(tmp_path):
    import shutil
    import subprocess

    exe = shutil.which("usr-rs")
    if exe is None:
        pytest.skip("the usr-rs console script is not installed")

    def cli(*args):
        return subprocess.run([exe, "sweep", "toy-upas", *args], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)  # fmt: skip

    proc = cli(
        "--grid", "k=0.1,0.2", "--out", "sw", "--backend", "serial", "--duration", "50", "--tail", "10"
    )
    assert proc.returncode == 0, proc.stderr
    assert '"monotone"' in proc.stdout and (tmp_path / "sw" / "sweep.csv").exists()
    proc = cli("--grid", "zz=1", "--out", "sw2")
    assert proc.returncode == 2 and proc.stderr.strip().startswith("usr-rs: error:") and "zz" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_local_pool_survives_a_killed_worker(tmp_path, monkeypatch):
    """A worker SIGKILLed on one point (the first time only) breaks the pool: it is rebuilt, the
    points not yet journaled are resubmitted, and the sweep completes with the serial numbers."""
    grid = {"k": KS}
    ref = run_sweep("toy-upas", grid, out_dir=tmp_path / "ref", backend="serial", duration=50.0, plot=False)
    marker = tmp_path / "killed-once"
    monkeypatch.setenv("USR_RS_TOY_KILL", f"0.1:{marker}")
    tab = run_sweep("toy-upas", grid, out_dir=tmp_path / "l", backend="local", workers=2, duration=50.0,
                    sets=["sleep=0.2"], plot=False)  # fmt: skip
    assert marker.exists()  # the worker did die once
    assert len(tab) == 5 and all(r["status"] == "ok" for r in tab.rows)
    assert numbers(tab) == numbers(ref)


def test_local_pool_gives_up_a_point_that_always_kills_its_worker(tmp_path, monkeypatch):
    from usr_rs.sweep.store import WORKER_DIED

    grid = {"k": [0.05, 0.1, 0.2]}
    monkeypatch.setenv("USR_RS_TOY_KILL", "0.1")
    tab = run_sweep("toy-upas", grid, out_dir=tmp_path, backend="local", workers=2, duration=50.0, plot=False)
    by_k = {r["k"]: r for r in tab.rows}
    assert by_k[0.1]["status"] == "failed" and by_k[0.1]["reason"].startswith(WORKER_DIED)
    assert "3 attempts" in by_k[0.1]["reason"]
    assert by_k[0.05]["status"] == by_k[0.2]["status"] == "ok"  # run alone, the innocent ones pass
    # a resumed sweep computes the given-up point again (a lost worker is not the point's result)
    monkeypatch.delenv("USR_RS_TOY_KILL")
    again = run_sweep("toy-upas", grid, out_dir=tmp_path, backend="serial", duration=50.0, plot=False)
    assert again.computed == 1 and all(r["status"] == "ok" for r in again.rows)


def test_map_tasks_on_the_local_pool():
    from usr_rs.sweep import backends

    got = backends.map_tasks(abs, [-1, -2, -3], backend="local", workers=2)
    assert got == [1, 2, 3]


def test_sweep_imports_no_physics():
    import subprocess
    import sys

    code = (
        "import sys, usr_rs.sweep, usr_rs.sweep.backends, usr_rs.sweep.store, usr_rs.sweep.cli; "
        "print(' '.join(m for m in sys.modules if m.startswith('usr_rs')))"
    )
    mods = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    physics = tuple(
        f"usr_rs.{m}"
        for m in (
            "stability",
            "ideal",
            "model",
            "fluid",
            "mbs",
            "hifi",
            "energy",
            "plots",
            "controllers",
            "scenarios.",
        )
    )
    assert not [m for m in mods if m.startswith(physics)], mods


def test_dask_localcluster_identical_and_survives_killed_worker(tmp_path):
    distributed = pytest.importorskip("distributed")
    grid = {"k": KS, "amp": [0.01, 0.02]}
    ref = run_sweep("toy-upas", grid, out_dir=tmp_path / "ref", backend="serial", plot=False)
    # --backend dask alone: a LocalCluster started (and closed) by run_sweep
    own = run_sweep("toy-upas", {"k": KS}, out_dir=tmp_path / "own", backend="dask", workers=2, plot=False)
    own_ref = run_sweep("toy-upas", {"k": KS}, out_dir=tmp_path / "own-ref", backend="serial", plot=False)
    assert numbers(own) == numbers(own_ref)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)
        assert len(set(pids.values()) | {os.getpid()}) == 3  # workers are separate processes
        victim = sorted(pids.values())[0]
        killed = threading.Event()

        def on_point(row):
            if not killed.is_set():
                os.kill(victim, signal.SIGKILL)  # mid-sweep: other points are running / queued
                killed.set()

        tab = run_sweep(
            "toy-upas",
            grid,
            out_dir=tmp_path / "dask",
            backend="dask",
            scheduler=cluster.scheduler_address,
            sets=["sleep=0.3"],
            plot=False,
            on_point=on_point,
        )
        assert killed.is_set()
    got = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in tab.rows]
    assert len(got) == len(ref) == 10
    assert got == numbers(ref)
