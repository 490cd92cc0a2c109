"""High-fidelity loop: result contract, checkpoints/resume, field dumps and bad input (coarse grid)."""

import json

import numpy as np
import pytest
from usr_rs.hifi.checkpoint import checksum
from usr_rs.hifi.run import resolution_warning, run_hifi
from usr_rs.io.vtk import read_vti, write_vti
from usr_rs.params import TableII

# The run machinery (records, checkpoints, stops) on one level: on a coarse grid the default
# refinement patch is too tight for the swimmer (tests/test_patched.py runs the patched loop).
COARSE = dict(nx=256, ny=128, Vx=-0.05, patch_ratio=0)


def test_vti_round_trip(tmp_path):
    w = np.arange(12.0).reshape(3, 4)
    path = write_vti(tmp_path / "f.vti", {"vorticity": w}, h=0.5, origin=(0.0, 0.0), time=1.5)
    assert np.array_equal(read_vti(path)["vorticity"], w)
    with pytest.raises(ValueError, match="2-D"):
        write_vti(tmp_path / "g.vti", {"a": np.zeros(3)}, h=1.0, origin=(0, 0), time=0.0)


def test_thin_links_are_reported_with_the_cell_count():
    msg = resolution_warning(TableII(patch_ratio=0))
    assert msg is not None and "3.2 grid cells thick" in msg and "h = 3.91 mm" in msg
    msg = resolution_warning(TableII(nx=256, ny=128))  # the ×2 patch's cells are counted
    assert msg is not None and "3.2 grid cells thick" in msg and "h = 3.91 mm" in msg
    assert resolution_warning(TableII()) is None  # 6.4 cells on the default patch
    assert resolution_warning(TableII(nx=2048, ny=1024, patch_ratio=0)) is None


def test_square_cells_are_required():
    with pytest.raises(ValueError, match="square"):
        TableII(nx=512, ny=512)


def test_short_run_records_and_resumes(tmp_path):
    p = TableII(**COARSE, duration=0.4)
    full = run_hifi(p)
    assert full.status == "ok"
    a = full.arrays
    assert a["t"].size == 40 and a["phi"].shape == (40, 7) and a["loads"].shape == (40, 8, 3)
    assert np.all(np.isfinite(a["vt"])) and np.all(np.isfinite(a["u"]))
    # interrupted at 0.2 s (checkpoint), resumed to 0.4 s
    half = run_hifi(p.replace(duration=0.2), out_dir=tmp_path, checkpoint_every=0.1)
    assert (tmp_path / "checkpoint.npz").exists() and half.arrays["t"].size == 20
    resumed = run_hifi(p, out_dir=tmp_path, resume=True, checkpoint_every=0.1)
    b = resumed.arrays
    assert b["t"].size == 40 and np.allclose(b["t"], a["t"])
    # the records before the checkpoint are carried over exactly
    assert np.array_equal(b["px"][:20], half.arrays["px"])
    assert np.array_equal(b["phi"][:20], half.arrays["phi"])
    # the checkpoint holds the full solver state (projection history, forces, added-mass
    # accelerations): the resumed trajectory is the uninterrupted one, bit for bit
    for key in ("px", "py", "vt", "phi", "u", "loads"):
        assert np.array_equal(b[key], a[key]), key


def test_cli_contract(tmp_path):
    from usr_rs.cli import main

    out = tmp_path / "hifi"
    sets = [f"--set={k}={v}" for k, v in COARSE.items()]
    assert main(["run", "paper-hifi", "--out", str(out), "--duration", "0.3", "--no-progress", *sets]) == 0
    with np.load(out / "result.npz") as z:
        for key in ("t", "px", "py", "ex", "ey", "vt", "Vd", "r", "rd", "phi", "u", "link_forces", "power"):
            assert key in z.files, key
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"]["status"] == "ok"
    assert summary["metrics"]["cells_across_link"] == pytest.approx(1.6)
    assert any("grid cells thick" in w for w in summary["warnings"])
    assert (out / "fig8.png").exists() and (out / "fig7.png").exists()
    assert list((out / "fields").glob("omega_*.vti"))


def test_resume_without_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no checkpoint"):
        run_hifi(TableII(**COARSE, duration=0.1), out_dir=tmp_path, resume=True)


def test_animation_frames_survive_resume_and_make_a_gif(tmp_path):
    from PIL import Image
    from usr_rs.plots.animation import load_frames, write_animation

    p = TableII(**COARSE, duration=0.2)
    run_hifi(p.replace(duration=0.1), out_dir=tmp_path, checkpoint_every=0.05, frame_every=0.05)
    run_hifi(p, out_dir=tmp_path, resume=True, checkpoint_every=0.05, frame_every=0.05)
    frames = load_frames(tmp_path / "frames")
    # t = 0.05, 0.10 (first run) and 0.15, 0.20 (resumed), each once
    assert [round(float(f["t"]), 2) for f in frames] == [0.05, 0.1, 0.15, 0.2]
    assert frames[0]["omega"].shape == (64, 128) and frames[0]["poses"].shape == (8, 3)
    gif = write_animation(tmp_path / "frames", tmp_path / "a.gif", a=p.a, b=p.b, target=(p.xd, p.yd))
    with Image.open(gif) as im:
        assert im.n_frames == 4
    with pytest.raises(ValueError, match=".gif or .mp4"):
        write_animation(tmp_path / "frames", tmp_path / "a.avi", a=p.a, b=p.b)
    with pytest.raises(ValueError, match="frame_every"):
        run_hifi(p, frame_every=0.1)


def test_obstacle_force_is_recorded_and_matches_the_solver():
    p = TableII(**COARSE, duration=0.05)
    run = run_hifi(p, obstacles=((1.6, 0.5, 0.05),))
    f = run.arrays["obstacle_forces"]
    assert f.shape == (5, 1, 3) and np.all(np.isfinite(f))
    # the current flows toward -x: the drag on the fixed cylinder points along -x once the flow is set up
    assert f[-1, 0, 0] < 0.0
    assert run_hifi(TableII(**COARSE, duration=0.02)).arrays["obstacle_forces"].shape == (2, 0, 3)


@pytest.mark.parametrize(("kw", "body"), [(dict(x0=1.95), "body 4"), (dict(y0=0.02), "body 0")])
def test_links_outside_the_domain_are_a_value_error(kw, body):
    from usr_rs.hifi.run import build_sim

    with pytest.raises(ValueError, match=f"{body} .* is not inside the domain"):
        build_sim(TableII(**COARSE).replace(**kw)).step(np.zeros(7))


def test_bad_torques_references_and_folded_chains_are_clear_errors():
    from usr_rs.hifi.run import build_sim

    sim = build_sim(TableII(**COARSE))
    with pytest.raises(ValueError, match=r"joint_torques\[0\] must be finite, got NaN"):
        sim.step(np.full(7, np.nan))
    with pytest.raises(ValueError, match="joint_torques must have length 7"):
        sim.step(np.zeros(6))
    with pytest.raises(ValueError, match=r"phi_d\[0\] must be finite"):
        sim.set_joint_reference(np.full(7, np.nan), np.zeros(7), np.zeros(7))
    p_cm, _, p_dot, th_dot = sim.state()
    folded = np.cumsum(np.r_[0.0, np.full(7, np.radians(100.0))])  # the chain curls onto itself
    sim.set_state(p_cm, folded, p_dot, th_dot)
    with pytest.raises(RuntimeError, match="links 0 and 3 overlap"):
        sim.step(np.zeros(7))
    # the state is untouched by the refused step: still finite
    assert all(np.all(np.isfinite(x)) for x in sim.state())


def test_initial_vorticity_starts_the_run_in_a_given_flow():
    p = TableII(**COARSE, duration=0.05)
    y, x = np.mgrid[0 : p.ny, 0 : p.nx]
    h = p.h
    r2 = ((x + 0.5) * h - 1.5) ** 2 + ((y + 0.5) * h - 0.5) ** 2
    omega0 = 50.0 * np.exp(-r2 / 0.05**2)  # a vortex ahead of the robot
    quiet = run_hifi(p).arrays
    swirled = run_hifi(p, initial_vorticity=omega0).arrays
    assert np.all(np.isfinite(swirled["px"])) and not np.array_equal(quiet["py"], swirled["py"])
    with pytest.raises(ValueError, match=r"initial_vorticity must be a finite \(128, 256\) array"):
        run_hifi(p, initial_vorticity=np.zeros((10, 10)))


# ---- controller state, checkpoints, resume, stop reasons, plan, energy ------------------------------

SMALL = dict(nx=256, ny=128)


def test_controller_state_round_trip_and_bad_states():
    from usr_rs.hifi.controller import AdjustedController, Measurement
    from usr_rs.params import TableIIWeakCurrent

    p = TableIIWeakCurrent()
    a, b = AdjustedController(p), AdjustedController(p)
    n = p.n_links
    th = np.linspace(0.0, 0.3, n)
    m = Measurement(
        0.0, np.array([0.5, 0.5]), np.array([0.01, 0.0]), th, np.zeros(n), np.diff(th), np.zeros(n - 1)
    )
    a.references(m, p.control_dt)
    s = a.state()
    assert s.shape == (a.state_size(),) and s[3] == 1.0
    b.set_state(s)
    assert np.array_equal(b.state(), s)
    # identical next references from the restored controller
    for r1, r2 in zip(a.references(m, p.control_dt), b.references(m, p.control_dt), strict=True):
        assert np.array_equal(r1, r2)
    with pytest.raises(ValueError, match=r"shape \(22,\)"):
        b.set_state(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        b.set_state(np.full(22, np.nan))


@pytest.fixture(scope="module")
def ckpt_dir(tmp_path_factory):
    """A finished 0.1 s run with its checkpoint (records, snapshots, metadata)."""
    d = tmp_path_factory.mktemp("ckpt")
    run = run_hifi(TableII(**COARSE, duration=0.1), out_dir=d, checkpoint_every=0.05, snapshot_times=(0.05,))
    assert run.status == "ok"
    return d


def _broken(tmp_path, ckpt_dir, kind):
    import shutil
    import zipfile

    d = tmp_path / kind
    d.mkdir()
    raw = (ckpt_dir / "checkpoint.npz").read_bytes()
    path = d / "checkpoint.npz"
    if kind == "truncated":
        path.write_bytes(raw[: len(raw) // 2])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(b"not a checkpoint at all\n" * 100)
    elif kind == "flipped":  # damage the compressed payload (CRC / zlib error)
        b = bytearray(raw)
        for i in range(len(b) // 3, len(b) // 3 + 2000):
            b[i] ^= 0xFF
        path.write_bytes(bytes(b))
    elif kind == "npy":
        with path.open("wb") as fh:
            np.save(fh, np.zeros(3))
    elif kind == "foreign":
        np.savez(path, a=np.zeros(3))
    elif kind == "old-format":  # a checkpoint without metadata
        with np.load(ckpt_dir / "checkpoint.npz") as z:
            np.savez_compressed(path, **{k: z[k] for k in z.files if k != "meta"})
    elif kind == "missing-member":
        with np.load(ckpt_dir / "checkpoint.npz") as z:
            np.savez_compressed(path, **{k: z[k] for k in z.files if k != "solver_state"})
    elif kind in TAMPERED:
        with np.load(ckpt_dir / "checkpoint.npz") as z:
            data = {k: z[k] for k in z.files}
        TAMPERED[kind](data)
        if not kind.startswith("unsigned"):  # a well-formed file: the checksum matches the change
            data["checksum"] = np.asarray(checksum(data))
        np.savez_compressed(path, **data)
    else:
        raise AssertionError(kind)
    assert zipfile is not None and shutil is not None
    return d, path


def _set(key, f):
    return lambda data: data.__setitem__(key, f(data[key]))


def _nan_at_end(a):
    a = a.copy()
    a[-1] = np.nan
    return a


def _drop_last_rows(data):
    for k in [k for k in data if k.startswith("rec_")]:
        data[k] = data[k][:-1]


#: Changes to a valid checkpoint, saved with a matching checksum unless the name says "unsigned".
TAMPERED = {
    "wrong-shape": _set("omega", lambda a: a[:, :-1]),
    "nan-state": _set("theta", lambda a: np.full_like(a, np.nan)),
    "short-record": _set("rec_phi", lambda a: a[:-1]),
    "nan-rec_px": _set("rec_px", _nan_at_end),
    "dropped-last-rows": _drop_last_rows,
    "unsigned-nan-rec_px": _set("rec_px", _nan_at_end),
    "shifted-t": _set("rec_t", lambda a: a + 1e-3),
}


BROKEN = {
    "truncated": "truncated or corrupt",
    "empty": "empty or truncated",
    "garbage": "not a checkpoint archive",
    "flipped": "corrupt|unreadable",
    "npy": "single .npy array",
    "foreign": "no metadata",
    "old-format": "no metadata",
    "missing-member": "lacks solver_state",
    "wrong-shape": r"omega has shape \(128, 255\)",
    "nan-state": "theta must hold finite floats",
    "short-record": "rec_phi has shape",
    "nan-rec_px": "rec_px must hold finite floats",
    "dropped-last-rows": "holds 9 control periods of records, its t = 0.1 s needs 10",
    "unsigned-nan-rec_px": "checksum does not match",
    "shifted-t": "rec_t is not the control periods",
}


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_unreadable_checkpoints_are_one_line_value_errors_naming_the_file(tmp_path, ckpt_dir, kind):
    d, path = _broken(tmp_path, ckpt_dir, kind)
    with pytest.raises(ValueError) as ei:
        run_hifi(TableII(**COARSE, duration=0.2), out_dir=d, resume=True)
    msg = str(ei.value)
    assert msg.startswith(f"checkpoint {path}: ") and "\n" not in msg, msg
    import re

    assert re.search(BROKEN[kind], msg), msg


def test_checkpoint_metadata_and_refused_resumes(tmp_path, ckpt_dir):
    import shutil

    from usr_rs import __version__
    from usr_rs.hifi.run import CHECKPOINT_FORMAT, read_checkpoint

    meta = read_checkpoint(ckpt_dir / "checkpoint.npz")["meta"]
    assert meta["format"] == CHECKPOINT_FORMAT and meta["usr_rs_version"] == __version__
    assert meta["grid"] == {"nx": 256, "ny": 128, "lx": 2.0, "ly": 1.0} and meta["scenario"] == ""
    assert meta["params"] == json.loads(TableII(**COARSE, duration=0.1).to_json())
    assert meta["fluid_steps"] > 0 and meta["wall_time_s"] > 0
    d = tmp_path / "r"
    shutil.copytree(ckpt_dir, d)
    p = TableII(**COARSE, duration=0.2)
    with pytest.raises(ValueError, match=r"parameters differ .* in k_R \(checkpoint 200\.0, run 7\.0\); ky"):
        run_hifi(p.replace(k_R=7.0, ky=0.3), out_dir=d, resume=True)
    with pytest.raises(ValueError, match=r"grid 256×128 on 2.0×1.0 m, this run 128×64"):
        run_hifi(p.replace(nx=128, ny=64), out_dir=d, resume=True)
    with pytest.raises(ValueError, match="written by scenario '', this run is 'paper-hifi'"):
        run_hifi(p, out_dir=d, resume=True, scenario="paper-hifi")
    with pytest.raises(ValueError, match="obstacles"):
        run_hifi(p, out_dir=d, resume=True, obstacles=((1.6, 0.5, 0.05),))


def test_resume_counts_the_whole_run_and_a_shorter_duration_just_finishes(tmp_path):
    p = TableII(**COARSE, duration=0.3)
    snaps = (0.05, 0.25)
    full = run_hifi(p, snapshot_times=snaps)
    run_hifi(p.replace(duration=0.1), out_dir=tmp_path, checkpoint_every=0.05, snapshot_times=snaps)
    res = run_hifi(p, out_dir=tmp_path, resume=True, checkpoint_every=0.05, snapshot_times=snaps)
    assert res.steps == full.steps  # fluid steps before the resume are counted
    assert [round(s["t"], 3) for s in res.snapshots] == [0.05, 0.25]  # the one before the resume restored
    assert np.array_equal(res.snapshots[0]["omega"], full.snapshots[0]["omega"])
    assert res.wall_time_s > 0
    for k in full.arrays:
        assert np.array_equal(res.arrays[k], full.arrays[k]), k
    # resuming a finished run with the same or a shorter duration runs nothing and keeps the records
    again = run_hifi(p, out_dir=tmp_path, resume=True, checkpoint_every=0.05, snapshot_times=snaps)
    assert again.steps == full.steps and np.array_equal(again.arrays["px"], full.arrays["px"])
    shorter = run_hifi(p.replace(duration=0.2), out_dir=tmp_path, resume=True, checkpoint_every=0.05)
    assert shorter.status == "ok" and shorter.arrays["t"].size == 30
    assert any("past duration" in w for w in shorter.warnings)


def test_stale_temporaries_are_removed_at_start(tmp_path):
    (tmp_path / "frames").mkdir()
    stale = [
        tmp_path / ".checkpoint.npz.ab12cd34.tmp",
        tmp_path / "frames" / ".frame_000001.npz.zz9_y8x7.tmp",
    ]
    for f in stale:
        f.write_bytes(b"half a file")
    keep = tmp_path / "notes.txt"
    keep.write_text("mine")
    run_hifi(TableII(**COARSE, duration=0.02), out_dir=tmp_path)
    assert not any(f.exists() for f in stale) and keep.exists()
    assert not list(tmp_path.rglob("*.tmp"))


def test_checkpoint_interval_comes_from_the_parameters(tmp_path):
    if "checkpoint_every" not in {f.name for f in TableII.flat_fields()}:
        pytest.skip("TableII has no checkpoint_every yet")
    p = TableII(**COARSE, duration=0.2, checkpoint_every=0.05)
    seen = []
    import usr_rs.hifi.run as hr

    orig = hr.write_checkpoint

    def spy(path, sim, *a, **k):
        seen.append(round(sim.t, 3))
        return orig(path, sim, *a, **k)

    hr.write_checkpoint = spy
    try:
        run_hifi(p, out_dir=tmp_path)
    finally:
        hr.write_checkpoint = orig
    assert seen == [0.05, 0.1, 0.15, 0.2, 0.2]  # periodic, then the final one


def test_plan_checks():
    from usr_rs.hifi.plan import check_plan, plan_warnings

    ok = dict(checkpoint_every=None, frame_every=None, dump_every=None, has_out_dir=True)
    with pytest.raises(ValueError, match=r"^checkpoint_every must be None or a finite number > 0"):
        check_plan(TableII(duration=1.0), **{**ok, "checkpoint_every": 0.0})
    with pytest.raises(ValueError, match="^dump_every must be a finite number > 0"):
        check_plan(TableII(duration=1.0), **{**ok, "dump_every": float("nan")})
    with pytest.raises(ValueError, match=r"^animation_every must be in \[control_dt, duration\]"):
        check_plan(TableII(duration=1.0), **{**ok, "frame_every": 2.0})  # the table's own check
    with pytest.raises(ValueError, match="^frame_every needs out_dir"):
        check_plan(TableII(duration=1.0), **{**ok, "frame_every": 0.1, "has_out_dir": False})
    w = plan_warnings(TableII(duration=0.105), snapshot_times=(0.05, 2.0))
    assert any("not a multiple of control_dt" in x for x in w) and any("[2.0]" in x for x in w)
    assert plan_warnings(TableII(duration=0.1), snapshot_times=(0.05, 0.1)) == []
    with pytest.raises(ValueError, match="checkpoint_every"):
        run_hifi(TableII(**COARSE, duration=0.05), checkpoint_every=-1.0)


def test_event_times_use_one_tolerance():
    from usr_rs.hifi.plan import TIME_TOL, At, Every

    e = Every(0.25, 0.0)
    fired = [e.due(k * 0.01) for k in range(1, 101)]
    assert [i for i in fired if i is not None] == [1, 2, 3, 4]  # at 0.25, 0.5, 0.75, 1.0
    assert Every(0.25, 0.5).due(0.5 + 0.5 * TIME_TOL) is None  # resumed at an event: the next one
    assert Every(None, 0.0).due(1e9) is None
    a = At((0.3, 0.1, 0.2), 0.0, taken=[0.1])
    assert [a.due(t) for t in (0.1, 0.2 - 0.5 * TIME_TOL, 0.25, 0.3)] == [False, True, False, True]


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        # (λf = 1e12 used to stop with an indefinite MBS step; since the projection-limit
        # penalization, docs/fluid.md "Body representation", λf beyond 1/Δt changes nothing)
        (dict(kx=0.5, x0=1.6), ["ux - Vx", "likely cause: the guidance gain kx = 0.5"]),
        (
            dict(Vx=-0.5, x0=0.36, nx=256, ny=128),
            ["not inside the domain", "likely cause: the current Vx = -0.5"],
        ),
        (  # a tight fixed patch: the swimmer turns out of it (as printed, KR = 200)
            dict(nx=256, ny=128, patch_ratio=2, patch_follow=False, patch_y1=0.62),
            ["not inside the domain", "of the swimmer reached the edge of the refinement patch"],
        ),
    ],
)
def test_early_stops_name_the_likely_parameter(kw, words):
    run = run_hifi(TableII(**{"nx": 128, "ny": 64, "Vx": -0.05, "duration": 0.3, "patch_ratio": 0, **kw}))
    assert run.status.startswith("stopped at t = "), run.status
    for w in words:
        assert w in run.status, run.status
    assert run.arrays["phi"].shape == (run.arrays["t"].size, 7)
    # a start outside the domain is refused before the run, with the same hint
    with pytest.raises(
        ValueError, match=r"not inside the domain.*likely cause: the start \(x0, y0\) = \(1.95"
    ):
        run_hifi(TableII(**COARSE, x0=1.95, duration=0.05))


def _error(cls: type[BaseException], message: str, **attrs: object) -> BaseException:
    """An error as the bindings raise it: the message and its attributes."""
    e = cls(message)
    for k, v in attrs.items():
        setattr(e, k, v)
    return e


def test_stop_hints_for_the_known_reasons():
    from usr_rs import _core
    from usr_rs.hifi.run import stop_hint

    p = TableII()
    overlap = _error(_core.LinkOverlapError, "links 5 and 7 overlap at t = 0.1265 s", links=(4, 6))
    over = stop_hint(overlap, p)
    assert "k_phi1 = 100" in over and "alpha_deg = 40" in over and "nx = 512" in over
    # the class decides, not the words
    assert stop_hint(RuntimeError("links 5 and 7 overlap at t = 0.1265 s"), p) is None
    out = stop_hint(ValueError("body 0 (bounding box ...) is not inside the domain x in [0, 2]"), p)
    assert out.startswith("the current Vx = -0.5 m/s is faster than the swimmer")
    assert "kx = 0.1" in stop_hint(ValueError("ux - Vx = -0.01 <= 0 at t = 1.000 s: ..."), p)
    assert stop_hint(ValueError("something new"), p) is None
    # on the patch (a current the swimmer can beat): the body the error names
    q = TableII(Vx=-0.05)
    edge = "body {} (bounding box ...) is not inside x in [0.1, 1.6], y in [0.3, 0.75]"
    assert stop_hint(_error(_core.PatchEdgeError, edge.format(7), body=7), q).startswith(
        "link 8 of 8 of the swimmer reached the edge of the refinement"
    )
    assert stop_hint(_error(_core.PatchEdgeError, edge.format(8), body=8), q).startswith(
        "body 8 (an obstacle or a spring body, added after the 8 links)"
    )
    assert stop_hint(_core.PatchEdgeError("a body is outside the patch"), q).startswith(
        "a body (link, obstacle or spring body)"
    )
    # leaving the coarse domain on a patched run is the domain's edge, not the patch's
    assert stop_hint(ValueError("body 3 is not inside the domain"), q).startswith("the start")


def test_per_period_power_is_the_exact_work_counter():
    from usr_rs.scenarios.paper_hifi import hifi_metrics, synced_joint_signals

    p = TableII(**COARSE, duration=0.3)
    a = run_hifi(p).arrays
    dt = a["period_dt"]
    assert np.allclose(dt, p.control_dt, rtol=1e-9)
    exact = float(a["joint_work"]) / (a["t"][-1] + p.control_dt)
    mean = np.sum(a["power"] * dt) / np.sum(dt)
    assert mean == pytest.approx(exact, rel=1e-9)
    assert np.sum(a["period_work"]) == pytest.approx(float(a["joint_work"]), rel=1e-9)
    # the synced signals do the exact work of every period (their sum; the split is an estimate)
    u, rate = synced_joint_signals(a)
    assert np.allclose(np.sum(u * rate, axis=1), a["power"], rtol=1e-9, atol=1e-9)
    m = hifi_metrics(a, p, tail_fraction=1.0)
    assert m["energy_mean_power"] == pytest.approx(m["mean_joint_power_exact_W_per_m"], rel=1e-9)
    assert m["mean_joint_power_W_per_m"] == pytest.approx(m["mean_joint_power_exact_W_per_m"], rel=1e-9)
    assert m["energy_mean_power_pos"] >= max(m["energy_mean_power"], 0.0)
    assert m["energy_window_start_s"] == 0.0


def test_saturating_torques_no_longer_flip_the_sampled_power():
    """With a low torque bound the joint law switches at the bound within each period: the period's
    last torque times its mean rate misstates the work; the per-period counter is exact."""
    from usr_rs.scenarios.paper_hifi import hifi_metrics

    p = TableII(**COARSE, duration=0.5, u_max=1.0)
    a = run_hifi(p).arrays
    assert np.mean(np.abs(a["u"]) >= 0.999 * p.u_max) > 0.3  # saturated most of the time
    m = hifi_metrics(a, p, tail_fraction=1.0)
    assert m["energy_mean_power"] == pytest.approx(m["mean_joint_power_exact_W_per_m"], rel=1e-9)
    last_torque_estimate = np.sum(a["u"] * a["dphi"]) / np.sum(a["period_dt"])
    # (the misstatement was 10-20 % with the implicit penalization; 5 % with the explicit one)
    assert abs(last_torque_estimate - m["mean_joint_power_exact_W_per_m"]) > 0.03 * abs(
        m["mean_joint_power_exact_W_per_m"]
    )


def test_scenario_names_and_the_as_printed_warning(caplog):
    import logging

    import usr_rs.scenarios.paper_hifi  # noqa: F401  (registers all three names)
    from usr_rs import scenarios
    from usr_rs.params import TableIIWeakCurrent

    assert scenarios.get("paper-hifi").params_cls is TableIIWeakCurrent
    assert scenarios.get("paper-hifi-weak-current").fn is scenarios.get("paper-hifi").fn
    assert scenarios.get("paper-hifi-as-printed").params_cls is TableII
    fast = dict(nx=128, ny=64, duration=0.03)
    with caplog.at_level(logging.WARNING, logger="usr_rs.scenarios.paper_hifi"):
        res = scenarios.get("paper-hifi-as-printed").fn(TableII(**fast))
    assert res.scenario == "paper-hifi-as-printed"
    first = caplog.records[0].getMessage()
    assert first.startswith(
        "paper-hifi-as-printed: the current |Vx| = 0.5 m/s exceeds the swimmer's top speed"
    )
    assert res.warnings[0] in first
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="usr_rs.scenarios.paper_hifi"):
        res = scenarios.get("paper-hifi-weak-current").fn(TableIIWeakCurrent(**fast))
    assert res.scenario == "paper-hifi" and not caplog.records
    assert not any("top speed" in w for w in res.warnings)


def test_run_hifi_records_are_the_rows_of_the_shared_control_loop():
    from usr_rs.hifi.controller import AdjustedController
    from usr_rs.hifi.loop import RECORDS, ControlLoop
    from usr_rs.hifi.run import build_sim

    p = TableII(**COARSE, duration=0.05)
    run = run_hifi(p).arrays
    loop = ControlLoop(build_sim(p), AdjustedController(p), p.control_dt)
    rows = [loop.period(k).row() for k in range(5)]
    for name in RECORDS:
        assert np.array_equal(np.array([r[name] for r in rows]).reshape(run[name].shape), run[name]), name


def test_hifi_metrics_live_in_hifi_metrics_and_stay_importable_from_the_scenario():
    import usr_rs.hifi.metrics as hm
    import usr_rs.scenarios.paper_hifi as ph

    for name in ("hifi_metrics", "hifi_energy_metrics", "synced_joint_signals", "period_energy_arrays",
                 "STATION_RADIUS"):  # fmt: skip
        assert getattr(ph, name) is getattr(hm, name), name
