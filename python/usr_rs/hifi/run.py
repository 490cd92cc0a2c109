"""The high-fidelity closed loop: the Rust coupled solver (Algorithm 1) driven by the adjusted
controllers (Sec. VI-C), with recording, checkpoints, field dumps and progress.

Per control period ``control_dt`` Python is called once (:class:`~usr_rs.hifi.loop.ControlLoop`, the
same period the Gym env runs): it reads the MBS state, runs the outer loops
(:class:`~usr_rs.hifi.controller.AdjustedController`) and hands joint references to the in-loop
joint law (13), which Rust evaluates at every MBS sub-step of every fluid step. The joint
work of each period is the difference of Rust's exact work counter (``period_work``), so the recorded
``power`` (= ``period_work / period_dt``) integrates to the counter exactly, whatever the torques do
inside the period (saturation switching included).

The rooms of the run, one module each: the plan check before the run and the times of the side
events (:mod:`usr_rs.hifi.plan`), why a run stopped early (:mod:`usr_rs.hifi.stop`:
``"stopped at t = …: <reason>; likely cause: <parameters>"``), the checkpoint format and its
integrity (:mod:`usr_rs.hifi.checkpoint`), Ctrl-C at a period's end (:mod:`usr_rs.hifi.interrupt`).

Checkpoints (``checkpoint.npz``) are written every ``checkpoint_every`` simulated seconds (default
``TableII.checkpoint_every``), at the end, and when Ctrl-C stops the run. ``resume=True`` continues
from the last one and reproduces the uninterrupted trajectory exactly (tested, also after
``kill -9``). It refuses a checkpoint of another scenario, grid or parameter set (the resume rule
:func:`usr_rs.results.changed_parameters`: only ``duration`` may differ), or one that fails its
checksum or record invariants; a longer ``duration`` extends the run, a shorter or equal one just
finishes. A refused resume changes no file.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from types import EllipsisType
from typing import Any

import numpy as np

from usr_rs.coupled import CoupledSim
from usr_rs.hifi.checkpoint import (  # noqa: F401 (CHECKPOINT_FORMAT, read_checkpoint re-exported)
    CHECKPOINT_FORMAT,
    read_checkpoint,
    restore,
    stack_records,
    write_checkpoint,
)
from usr_rs.hifi.controller import AdjustedController
from usr_rs.hifi.interrupt import Interrupted, StopRequest
from usr_rs.hifi.loop import RECORDS, SIGNALS, STOP_ERRORS, ControlLoop  # noqa: F401 (SIGNALS re-exported)
from usr_rs.hifi.plan import At, Every, check_plan, plan_warnings
from usr_rs.hifi.stop import SWIMMER_TOP_SPEED, stop_hint, stop_reason  # noqa: F401 (re-exported)
from usr_rs.io.vtk import write_vti
from usr_rs.params.hifi import TableII
from usr_rs.progress import sim_progress
from usr_rs.results import atomic_savez, remove_stale_temporaries

Obstacles = tuple[tuple[float, float, float], ...]
Records = dict[str, list[Any]]


@dataclass
class HifiRun:
    """Time series of a high-fidelity run (one row per control period)."""

    params: TableII
    arrays: dict[str, np.ndarray]
    snapshots: list[dict[str, Any]] = field(default_factory=list)
    wall_time_s: float = 0.0
    steps: int = 0
    status: str = "ok"
    warnings: list[str] = field(default_factory=list)


def build_sim(p: TableII, *, obstacles: Obstacles = ()) -> CoupledSim:
    """The coupled solver for ``p``: :meth:`usr_rs.coupled.CoupledSim.from_params` (see there)."""
    return CoupledSim.from_params(p, obstacles=obstacles)


def resolution_warning(p: TableII) -> str | None:
    """A warning when the links are thinner than the grid resolves well (< 4 cells across, on the
    refinement patch when there is one)."""
    cells = p.link_cells
    if cells < 4.0:
        return (
            f"links are {cells:.1f} grid cells thick (2b = {2 * p.b * 1e3:.1f} mm, "
            f"h = {p.body_h * 1e3:.2f} mm): "
            "forces are resolution-limited; refine nx, ny or set patch_ratio (docs/refinement.md)"
        )
    return None


def _output_dir(out_dir: str | Path | None, resume: bool) -> Path | None:
    """The run's directory (created for a new run); ``ValueError`` if it cannot be written."""
    if out_dir is None:
        if resume:
            raise ValueError("resume needs out_dir, the directory of the run's checkpoint.npz")
        return None
    out = Path(out_dir)
    if resume and not (out / "checkpoint.npz").exists():
        raise ValueError(f"--resume: no checkpoint.npz in {out_dir}")
    out.mkdir(parents=True, exist_ok=True)
    if not os.access(out, os.W_OK):
        raise ValueError(f"out_dir {out} is not writable")
    return out


def _start(
    p: TableII, out: Path | None, resume: bool, scenario: str, obstacles: Obstacles,
    initial_vorticity: np.ndarray | None,
) -> tuple[CoupledSim, AdjustedController, Records, list[dict[str, Any]], dict[str, Any]]:  # fmt: skip
    """The solver and controller at the run's start (restored from the checkpoint on resume), the
    records and snapshots so far and what the earlier parts of the run took (steps, wall time)."""
    try:
        sim = build_sim(p, obstacles=obstacles)
    except ValueError as e:  # e.g. the start pose outside the domain
        raise ValueError(stop_reason(e, p)) from None
    ctl = AdjustedController(p)
    if resume and out is not None:
        rec, snapshots, meta = restore(out / "checkpoint.npz", p, scenario, obstacles, sim, ctl)
        return sim, ctl, rec, snapshots, meta
    if initial_vorticity is not None:
        omega0 = np.asarray(initial_vorticity, dtype=float)
        if omega0.shape != (p.ny, p.nx) or not np.all(np.isfinite(omega0)):
            raise ValueError(
                f"initial_vorticity must be a finite ({p.ny}, {p.nx}) array, got shape {omega0.shape}"
            )
        sim.set_vorticity(omega0, 0.0)
    return sim, ctl, {k: [] for k in RECORDS}, [], {"fluid_steps": 0, "wall_time_s": 0.0}


class _Clock:
    """Fluid steps and wall time of the whole run across resumes, and the checkpoint's metadata."""

    def __init__(self, p: TableII, scenario: str, obstacles: Obstacles, sim: CoupledSim,
                 prior: dict[str, Any]) -> None:  # fmt: skip
        from usr_rs import __version__

        self.sim, self.steps0, self.w0 = sim, sim.steps, time.perf_counter()
        self.prior_steps, self.prior_wall = int(prior["fluid_steps"]), float(prior["wall_time_s"])
        self.run_meta = {
            "format": CHECKPOINT_FORMAT, "scenario": scenario, "params": json.loads(p.to_json()),
            "usr_rs_version": __version__, "grid": {"nx": p.nx, "ny": p.ny, "lx": p.lx, "ly": p.ly},
            "obstacles": [list(map(float, o)) for o in obstacles],
        }  # fmt: skip

    def steps_per_s(self) -> float:
        return (self.sim.steps - self.steps0) / max(time.perf_counter() - self.w0, 1e-9)

    def meta(self) -> dict[str, Any]:
        return {**self.run_meta, "fluid_steps": self.prior_steps + self.sim.steps - self.steps0,
                "wall_time_s": self.prior_wall + time.perf_counter() - self.w0}  # fmt: skip


class _Events:
    """The side events after each control period, in this order: vorticity snapshots, animation
    frames, field dumps (the last three need the run's directory ``out``) and checkpoints."""

    def __init__(self, out: Path | None, sim: CoupledSim, snapshots: list[dict[str, Any]],
                 snapshot_times: tuple[float, ...], frame_every: float | None, dump_every: float | None,
                 checkpoint_every: float | None) -> None:  # fmt: skip
        self.out, self.sim, self.snapshots = out, sim, snapshots
        self.snaps = At(snapshot_times, sim.t, taken=[s["t"] for s in snapshots])
        self.frames = Every(frame_every if out is not None else None, sim.t)
        self.dumps = Every(dump_every if out is not None else None, sim.t)
        self.checkpoints = Every(checkpoint_every if out is not None else None, sim.t)

    def after_period(self, save) -> None:
        sim, out, t = self.sim, self.out, self.sim.t
        if self.snaps.due(t):
            self.snapshots.append({"t": t, "omega": sim.vorticity(), "poses": sim.link_poses()})
        frame = self.frames.due(t)
        if frame is not None:
            _write_frame(out / "frames", frame, sim)  # type: ignore[operator]
        if self.dumps.due(t) is not None:
            nx_, ny_, h, x0, y0 = sim.grid()
            write_vti(out / "fields" / f"omega_{t:08.3f}.vti", {"vorticity": sim.vorticity(),  # type: ignore[operator]
                      "chi": sim.chi()}, h=h, origin=(x0, y0), time=t)  # fmt: skip
        if self.checkpoints.due(t) is not None:
            save()


# ------------------------------------------------------------------------------------------------
# the run


def run_hifi(
    p: TableII,
    *,
    progress: bool = False,
    out_dir: str | Path | None = None,
    resume: bool = False,
    obstacles: Obstacles = (),
    checkpoint_every: float | None | EllipsisType = ...,
    dump_every: float | None = None,
    snapshot_times: tuple[float, ...] = (),
    frame_every: float | None = None,
    initial_vorticity: np.ndarray | None = None,
    desc: str = "hifi",
    scenario: str = "",
    progress_position: int | None = None,
) -> HifiRun:
    """Run the coupled closed loop for ``p.duration`` seconds (see the module docstring).

    ``checkpoint_every`` [s of simulated time] defaults to ``p.checkpoint_every``; ``None``
    writes only the final one; checkpoints need ``out_dir``. ``scenario`` is stored in the
    checkpoint, and a resume must name the same. ``obstacles`` are fixed penalized circles
    ``(x, y, R)``; their force ``[Fx, Fy, M]`` (projection plus penalization, eq. 52 and 55c–d) is recorded
    each control period as ``obstacle_forces`` ``(T, n_obstacles, 3)``. ``frame_every`` (needs
    ``out_dir``) writes an animation frame (vorticity at half resolution, float32, with the link
    poses) to ``out_dir/frames/`` at that interval of simulated time;
    :func:`usr_rs.plots.animation.write_animation` assembles them. Frames sit on disk, so a resumed
    run keeps the ones written before the interruption. ``initial_vorticity`` ``(ny, nx)`` replaces
    the quiescent start (e.g. an established cylinder wake; the robot is then inserted into that
    flow at t = 0); ignored on resume. Ctrl-C stops the run at the end of the control period,
    writes the checkpoint (with ``out_dir``) and raises :class:`~usr_rs.hifi.interrupt.Interrupted`.

    ``HifiRun.steps``, ``wall_time_s`` and ``snapshots`` cover the whole run across resumes.
    ``progress_position`` puts the bar on that terminal line (several runs in parallel processes).
    """
    ck_every: float | None = p.checkpoint_every if checkpoint_every is ... else checkpoint_every  # type: ignore[assignment]
    check_plan(p, checkpoint_every=ck_every, frame_every=frame_every, dump_every=dump_every,
               has_out_dir=out_dir is not None)  # fmt: skip
    warnings = [w for w in [resolution_warning(p)] if w] + plan_warnings(p, snapshot_times)
    out = _output_dir(out_dir, resume)
    # Ctrl-C from here on (the set-up included) ends the run at a control period's end
    with ExitStack() as stack:
        stop = stack.enter_context(StopRequest())
        sim, ctl, rec, snapshots, prior = _start(p, out, resume, scenario, obstacles, initial_vorticity)
        if out is not None:  # after the checkpoint was accepted: a refused resume changes no file
            remove_stale_temporaries(out)
        n_ctrl = round(p.duration / p.control_dt)
        k0 = round(sim.t / p.control_dt)
        if resume and k0 > n_ctrl:
            warnings.append(
                f"the checkpoint is at t = {sim.t:.3f} s, past duration = {p.duration:g} s: nothing to run, "
                "the records end at the checkpoint"
            )
        clock = _Clock(p, scenario, obstacles, sim, prior)
        ckpt = out / "checkpoint.npz" if out is not None else None

        def save() -> None:
            write_checkpoint(ckpt, sim, ctl, rec, snapshots, clock.meta(), p)  # type: ignore[arg-type]

        events = _Events(out, sim, snapshots, snapshot_times, frame_every, dump_every, ck_every)
        status, interrupted, work_done = "ok", False, sim.total_work()[0]
        loop = ControlLoop(sim, ctl, p.control_dt, n_obstacles=len(obstacles))
        bar = stack.enter_context(sim_progress(n_ctrl * p.control_dt, enabled=progress, desc=desc, t0=sim.t,
                                           position=progress_position))  # fmt: skip
        for k in range(k0, n_ctrl):
            if stop.requested:
                interrupted = True
                break
            t = sim.t
            try:
                period = loop.period(k)
            except STOP_ERRORS as e:
                status = f"stopped at t = {t:.3f} s: {stop_reason(e, p)}"
                warnings.append(status)
                break
            for name, v in period.row().items():
                rec[name].append(v)
            work_done = period.work_total  # the exact joint work (the counter integrates every sub-step)
            bar.update(sim.t - bar.n)
            bar.set_postfix(steps_per_s=f"{clock.steps_per_s():.0f}", x=f"{period.m.p[0]:.3f}",
                            y=f"{period.m.p[1]:.3f}")  # fmt: skip
            events.after_period(save)
        if ckpt is not None and status == "ok":
            save()
    if interrupted:
        saved = f"checkpoint {ckpt} written" if ckpt is not None else "no checkpoint (no out_dir)"
        raise Interrupted(f"interrupted at t = {sim.t:.3f} s; {saved}")
    arrays = stack_records(rec, p, len(obstacles))
    # the counter at the end of the last recorded period (a stopped run's partial period excluded)
    arrays["joint_work"] = np.asarray(work_done)
    done = clock.meta()
    return HifiRun(
        params=p, arrays=arrays, snapshots=snapshots, wall_time_s=done["wall_time_s"],
        steps=done["fluid_steps"], status=status, warnings=warnings,
    )  # fmt: skip


def _write_frame(folder: Path, index: int, sim: CoupledSim) -> None:
    """One animation frame: vorticity averaged over 2×2 cells (float32), link poses and time."""
    w = sim.vorticity()
    ny, nx = (w.shape[0] // 2) * 2, (w.shape[1] // 2) * 2
    half = w[:ny, :nx].reshape(ny // 2, 2, nx // 2, 2).mean(axis=(1, 3)).astype(np.float32)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_savez(folder / f"frame_{index:06d}.npz", {"omega": half, "poses": sim.link_poses(),
                 "t": np.asarray(sim.t), "grid": np.asarray(sim.grid())})  # fmt: skip
