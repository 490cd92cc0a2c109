"""High-fidelity loop: result contract, checkpoints/resume, field dumps and bad input (coarse grid)."""

import json

import numpy as np
import pytest
from usr_rs.hifi.run import resolution_warning, run_hifi
from usr_rs.io.vtk import read_vti, write_vti
from usr_rs.params import TableII

COARSE = dict(nx=256, ny=128, Vx=-0.05)


def test_vti_round_trip(tmp_path):
    w = np.arange(12.0).reshape(3, 4)
    path = write_vti(tmp_path / "f.vti", {"vorticity": w}, h=0.5, origin=(0.0, 0.0), time=1.5)
    assert np.array_equal(read_vti(path)["vorticity"], w)
    with pytest.raises(ValueError, match="2-D"):
        write_vti(tmp_path / "g.vti", {"a": np.zeros(3)}, h=1.0, origin=(0, 0), time=0.0)


def test_thin_links_are_reported_with_the_cell_count():
    msg = resolution_warning(TableII())
    assert msg is not None and "3.2 grid cells thick" in msg
    assert resolution_warning(TableII(nx=2048, ny=1024)) is None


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
