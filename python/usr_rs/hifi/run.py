"""The high-fidelity closed loop: the Rust coupled solver (Algorithm 1) driven by the adjusted
controllers (Sec. VI-C), with recording, checkpoints, field dumps and progress.

Per control period ``control_dt`` Python is called once: it reads the MBS state, runs the outer
loops (:class:`~usr_rs.hifi.controller.AdjustedController`) and hands joint references to the
in-loop joint law (13), which Rust evaluates at every MBS sub-step of every fluid step.

Checkpoints (``checkpoint.npz``, written atomically every ``checkpoint_every`` simulated seconds)
hold the vorticity, the MBS state, the solver state the next step depends on (projection-momentum
history and forces of every body, the MBS's added-mass accelerations, work counters), the controller
states and the records so far; ``resume=True`` continues from the last one and reproduces the
uninterrupted trajectory exactly (tested).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs._core import CoupledSim
from usr_rs.hifi.controller import AdjustedController, ControllerError, Measurement
from usr_rs.io.vtk import write_vti
from usr_rs.params.hifi import TableII
from usr_rs.progress import sim_progress
from usr_rs.results import atomic_savez

#: Signals recorded once per control period (besides t and the arrays below).
SIGNALS = ("px", "py", "ex", "ey", "eta", "vt", "vn", "Vd", "r", "rd", "rd_hat", "eR", "g2", "lambda_dot",
           "eta_raw", "r_raw")  # fmt: skip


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


def build_sim(p: TableII, *, obstacles: tuple[tuple[float, float, float], ...] = ()) -> CoupledSim:
    """The coupled solver for ``p``, swimmer straight at (x0, y0) moving with the current."""
    n = p.n_links
    b = p.b
    sim = CoupledSim(
        nx=p.nx, ny=p.ny, lx=p.lx, ly=p.ly, nu=p.nu, n_links=n, a=p.a, b=b, c=p.c,
        rho_s=p.rho_s, rho_f=p.rho_f, lambda_f=p.lambda_f, dt_max=p.dt_max, lcfl=p.lcfl,
        vx=p.Vx, vy_amp=p.vy_amp, vy_freq=p.vy_freq,
        added_mass=p.added_mass, added_inertia=p.added_mass * p.half_length**2 / 3.0,
        added_mass_correction=p.added_mass > 0.0, n_sub=p.n_sub, obstacles=list(obstacles),
        p0=(p.x0, p.y0), heading=math.radians(p.eta0_deg),
    )  # fmt: skip
    sim.set_joint_pd(p.joint_scale, p.k_phi1, p.k_phi2, p.u_max)
    return sim


def resolution_warning(p: TableII) -> str | None:
    """A warning when the links are thinner than the grid resolves well (< 4 cells across)."""
    cells = 2 * p.b / p.h
    if cells < 4.0:
        return (
            f"links are {cells:.1f} grid cells thick (2b = {2 * p.b * 1e3:.1f} mm, h = {p.h * 1e3:.2f} mm): "
            "forces are resolution-limited; refine nx, ny for converged values"
        )
    return None


def _controller_state(c: AdjustedController) -> np.ndarray:
    filt = [f.x for f in (c.g2_filter, c.rd_filter, *c.meas_filters)]
    return np.concatenate([[c.lam, c.lam_dot, c.integral, float(c._initialised)], *filt])


def _set_controller_state(c: AdjustedController, s: np.ndarray) -> None:
    c.lam, c.lam_dot, c.integral = float(s[0]), float(s[1]), float(s[2])
    c._initialised = bool(s[3])
    for i, f in enumerate((c.g2_filter, c.rd_filter, *c.meas_filters)):
        f.x = np.array(s[4 + 3 * i : 7 + 3 * i])


def run_hifi(
    p: TableII,
    *,
    progress: bool = False,
    out_dir: str | Path | None = None,
    resume: bool = False,
    obstacles: tuple[tuple[float, float, float], ...] = (),
    checkpoint_every: float | None = 5.0,
    dump_every: float | None = None,
    snapshot_times: tuple[float, ...] = (),
    frame_every: float | None = None,
    initial_vorticity: np.ndarray | None = None,
    desc: str = "hifi",
) -> HifiRun:
    """Run the coupled closed loop for ``p.duration`` seconds (see the module docstring).

    ``obstacles`` are fixed penalized circles ``(x, y, R)``; their force ``[Fx, Fy, M]`` (projection
    plus penalization, eq. 52 and 55c–d) is recorded each control period as ``obstacle_forces``
    ``(T, n_obstacles, 3)``. ``frame_every`` (needs ``out_dir``) writes an animation frame (vorticity
    at half resolution, float32, with the link poses) to ``out_dir/frames/`` at that interval of
    simulated time; :func:`usr_rs.plots.animation.write_animation` assembles them. Frames sit on
    disk, so a resumed run keeps the ones written before the interruption. ``initial_vorticity``
    ``(ny, nx)`` replaces the quiescent start (e.g. an established cylinder wake; the robot is then
    inserted into that flow at t = 0); ignored on resume.
    """
    out = Path(out_dir) if out_dir is not None else None
    sim = build_sim(p, obstacles=obstacles)
    ctl = AdjustedController(p)
    warnings = [w for w in [resolution_warning(p)] if w]
    rec: dict[str, list[Any]] = {
        k: [] for k in ("t", *SIGNALS, "phi", "u", "power", "loads", "obstacle_forces")
    }
    n_obst = len(obstacles)
    if frame_every is not None and (out is None or not frame_every > 0):
        raise ValueError(f"frame_every must be > 0 s and needs out_dir, got {frame_every!r}")
    ckpt = out / "checkpoint.npz" if out is not None else None
    if resume:
        if ckpt is None or not ckpt.exists():
            raise ValueError(f"--resume: no checkpoint.npz in {out_dir}")
        with np.load(ckpt) as z:
            sim.set_vorticity(z["omega"], float(z["t"]))
            sim.set_state(z["p_cm"], z["theta"], z["p_cm_dot"], z["theta_dot"])
            sim.import_state(z["solver_state"])
            _set_controller_state(ctl, z["controller"])
            for k in rec:
                if f"rec_{k}" in z:
                    rec[k] = list(z[f"rec_{k}"])
                else:  # checkpoints written before the signal was recorded
                    shape = (n_obst, 3) if k == "obstacle_forces" else ()
                    rec[k] = [np.full(shape, np.nan)] * len(z["rec_t"])
    elif initial_vorticity is not None:
        omega0 = np.asarray(initial_vorticity, dtype=float)
        if omega0.shape != (p.ny, p.nx) or not np.all(np.isfinite(omega0)):
            raise ValueError(
                f"initial_vorticity must be a finite ({p.ny}, {p.nx}) array, got shape {omega0.shape}"
            )
        sim.set_vorticity(omega0, 0.0)
    t_end = p.duration
    n_ctrl = int(round(t_end / p.control_dt))
    k0 = int(round(sim.t / p.control_dt))
    next_ckpt = (
        (math.floor(sim.t / checkpoint_every) + 1) * checkpoint_every if checkpoint_every else math.inf
    )
    next_dump = (math.floor(sim.t / dump_every) + 1) * dump_every if dump_every else math.inf
    # frames at the multiples of frame_every after the start (1e-6 s absorbs the rounding of sim.t)
    next_frame = (math.floor((sim.t + 1e-6) / frame_every) + 1) * frame_every if frame_every else math.inf
    pending_snaps = sorted(ts for ts in snapshot_times if ts > sim.t)
    snapshots: list[dict[str, Any]] = []
    status = "ok"
    w0 = time.perf_counter()
    steps0 = sim.steps
    with sim_progress(t_end, enabled=progress, desc=desc, t0=sim.t) as bar:
        for k in range(k0, n_ctrl):
            t = sim.t
            p_cm, th, p_dot, th_dot = sim.state()
            phi, phi_dot = np.diff(th), np.diff(th_dot)
            try:
                refs = ctl.references(Measurement(t, p_cm, p_dot, th, th_dot, phi, phi_dot), p.control_dt)
                sim.set_joint_reference(*refs)
                sim.advance_pd((k + 1) * p.control_dt)
            except (ControllerError, RuntimeError, ValueError) as e:
                status = f"stopped at t = {t:.3f} s: {e}"
                warnings.append(status)
                break
            s = ctl.signals
            rec["t"].append(t)
            s = {**s, "px": p_cm[0], "py": p_cm[1]}
            for name in SIGNALS:
                rec[name].append(s[name])
            u = sim.last_torques()
            rec["phi"].append(phi)
            rec["u"].append(u)
            # u is the torque of the period's last sub-step: pair it with φ̇ at the period's end
            rec["power"].append(float(u @ np.diff(sim.state()[3])))
            rec["loads"].append(sim.loads().sum(axis=1))
            rec["obstacle_forces"].append(
                np.array([sim.body_force(j) for j in range(n_obst)]).reshape(n_obst, 3)
            )
            bar.update(sim.t - bar.n)
            bar.set_postfix(steps_per_s=f"{(sim.steps - steps0) / max(time.perf_counter() - w0, 1e-9):.0f}",
                            x=f"{p_cm[0]:.3f}", y=f"{p_cm[1]:.3f}")  # fmt: skip
            if pending_snaps and sim.t >= pending_snaps[0] - 1e-9:
                pending_snaps.pop(0)
                snapshots.append({"t": sim.t, "omega": sim.vorticity(), "poses": sim.link_poses()})
            if out is not None and sim.t >= next_frame - 1e-6:
                _write_frame(out / "frames", round(next_frame / frame_every), sim)  # type: ignore[operator]
                next_frame += frame_every  # type: ignore[operator]
            if out is not None and sim.t >= next_dump - 1e-9:
                next_dump += dump_every  # type: ignore[operator]
                nx_, ny_, h, x0, y0 = sim.grid()
                write_vti(out / "fields" / f"omega_{sim.t:08.3f}.vti", {"vorticity": sim.vorticity(),
                          "chi": sim.chi()}, h=h, origin=(x0, y0), time=sim.t)  # fmt: skip
            if ckpt is not None and sim.t >= next_ckpt - 1e-9:
                next_ckpt += checkpoint_every  # type: ignore[operator]
                _checkpoint(ckpt, sim, ctl, rec)
    if ckpt is not None and status == "ok":
        _checkpoint(ckpt, sim, ctl, rec)
    arrays = {k: np.asarray(v) for k, v in rec.items()}
    arrays["joint_work"] = np.asarray(sim.total_work()[0])
    return HifiRun(
        params=p, arrays=arrays, snapshots=snapshots, wall_time_s=time.perf_counter() - w0,
        steps=sim.steps - steps0, status=status, warnings=warnings,
    )  # fmt: skip


def _write_frame(folder: Path, index: int, sim: CoupledSim) -> None:
    """One animation frame: vorticity averaged over 2×2 cells (float32), link poses and time."""
    w = sim.vorticity()
    ny, nx = (w.shape[0] // 2) * 2, (w.shape[1] // 2) * 2
    half = w[:ny, :nx].reshape(ny // 2, 2, nx // 2, 2).mean(axis=(1, 3)).astype(np.float32)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_savez(folder / f"frame_{index:06d}.npz", {"omega": half, "poses": sim.link_poses(),
                 "t": np.asarray(sim.t), "grid": np.asarray(sim.grid())})  # fmt: skip


def _checkpoint(path: Path, sim: CoupledSim, ctl: AdjustedController, rec: dict[str, list[Any]]) -> None:
    p_cm, th, p_dot, th_dot = sim.state()
    data = {
        "omega": sim.vorticity(), "t": np.asarray(sim.t), "p_cm": p_cm, "theta": th,
        "p_cm_dot": p_dot, "theta_dot": th_dot, "work": np.asarray(sim.total_work()),
        "controller": _controller_state(ctl), "solver_state": sim.export_state(),
    }  # fmt: skip
    for k, v in rec.items():
        data[f"rec_{k}"] = np.asarray(v)
    atomic_savez(path, data)
