"""Scenario ``wake-station-keeping``: Table II's swimmer holding station in the wake of a cylinder.

Three runs (in ``workers`` processes; geometry and defaults: :mod:`usr_rs.params.wake`):

1. **wake** — the coupled solver (Algorithm 1) with a fixed cylinder (a penalized obstacle) upstream,
   the implementation-adjusted controllers (Sec. VI-C) regulating the robot onto the station point
   on the wake centreline;
2. **free** — the same run without the cylinder (same target, same current);
3. **cylinder only** — the fluid solver alone, same grid, ν, current and cylinder, measuring the
   shedding frequency from the lift force (zero crossings, :func:`usr_rs.scenarios.cylinder.
   shedding_metrics`; the cylinder is spun for ``kick`` s to start the shedding). St = f D/|Vx| is
   checked against Williamson's fit St = 0.2175 - 5.1064/Re_D (49 < Re_D < 180; Roshko's
   0.212(1 - 21.2/Re_D) is reported too).

The wake run records the cylinder's force too (``run_hifi``'s ``obstacle_forces``), so the shedding
frequency is also measured *in the coupled run*, with the robot in the wake (``strouhal_coupled``,
over the run's tail window; no kick: the robot's undulation and the off-centre start break the
symmetry), and compared with the same reference.

Metrics (over the last ``tail_fraction`` of each run, whatever its length): ``position_error_*`` the
RMS of ‖e‖, the error of the controlled position point (44); ``cm_error_*`` the RMS distance of the
CM from the station point; ``mean_joint_power_*`` the mean of P = Σ uᵢ φ̇ᵢ (synced samples,
:func:`usr_rs.hifi.metrics.synced_joint_signals`) and ``mean_joint_power_exact_*`` Rust's
joint-work counter over the whole run; ``*_difference`` = wake - free (either sign). A run that
stops (a link leaves the domain, the guidance law loses ux - Vx > 0) is reported with its status
and the time it lasted, and the comparison is then over unequal windows (a warning says so).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs import energy as en
from usr_rs.fluid import FluidSolver
from usr_rs.hifi.metrics import synced_joint_signals
from usr_rs.params.wake import RE_SHEDDING_ONSET, WakeParams
from usr_rs.results import Result, atomic_savez
from usr_rs.scenarios import register
from usr_rs.scenarios.cylinder import shedding_metrics

#: Signals of each coupled run kept in result.npz (the free-stream run's with prefix ``free_``).
KEPT = ("t", "px", "py", "eta", "ex", "ey", "vt", "Vd", "r", "rd", "phi", "u", "power")


def strouhal_williamson(re: float) -> float:
    """St(Re) = 0.2175 - 5.1064/Re, Williamson (1988), parallel shedding, 49 < Re < 180."""
    return 0.2175 - 5.1064 / re


def strouhal_roshko(re: float) -> float:
    """St(Re) = 0.212 (1 - 21.2/Re), Roshko (1954), 50 < Re < 150."""
    return 0.212 * (1.0 - 21.2 / re)


@dataclass
class CoupledOut:
    """What a worker returns from one coupled run (picklable)."""

    arrays: dict[str, np.ndarray]
    status: str
    warnings: list[str]
    wall_time_s: float
    steps: int
    snapshots: list[dict[str, Any]]


#: Sub-folders of ``out_dir/runs/``: each coupled run's checkpoints (``run_hifi``).
RUN_DIRS = {True: "wake", False: "free"}
#: The cylinder-only run's saved result (``out_dir/runs/``), reused on ``--resume``.
CYLINDER_FILE = "cylinder.npz"


def run_coupled(
    p: WakeParams,
    with_cylinder: bool,
    omega0: np.ndarray | None = None,
    *,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: bool = False,
) -> CoupledOut:
    """One coupled run of the pair (top level: runs in a worker process); ``omega0`` is the initial
    vorticity (the cylinder-only run's final field for the wake run when ``p.spinup``). With
    ``out_dir`` it checkpoints every ``p.checkpoint_every`` s into ``out_dir/runs/wake|free/``,
    and ``resume`` continues from the checkpoint there (a run without one starts afresh)."""
    from usr_rs.hifi.run import run_hifi

    obstacles = ((p.x_cyl, p.y_cyl, p.D / 2),) if with_cylinder else ()
    snaps = (p.duration / 2, p.duration) if with_cylinder else (p.duration,)
    name = RUN_DIRS[with_cylinder]
    run_dir = out_dir / "runs" / name if out_dir is not None else None
    again = bool(resume and run_dir is not None and (run_dir / "checkpoint.npz").is_file())
    run = run_hifi(p.hifi(), obstacles=obstacles, snapshot_times=snaps, out_dir=run_dir, resume=again,
                   checkpoint_every=p.checkpoint_every if run_dir is not None else None,
                   initial_vorticity=omega0, desc=name, progress=progress,
                   progress_position=0 if with_cylinder else 1,
                   scenario=f"wake-station-keeping/{name}")  # fmt: skip
    return CoupledOut(run.arrays, run.status, run.warnings, run.wall_time_s, run.steps, run.snapshots)


def cylinder_solver(p: WakeParams) -> FluidSolver:
    """The fluid-only run's solver: the coupled runs' grid, ν, current and fluid numerics (every
    field), with the fluid-only run's step ``fluid_dt_max``."""
    numerics = p.numerics.replace(dt_max=p.analysis.fluid_dt_max).solver_numerics()
    d = p.domain
    return FluidSolver(d.nx, d.ny, d.lx, d.ly, p.nu, free_stream=(p.stream.Vx, 0.0), **numerics)


def run_cylinder_only(p: WakeParams, *, progress: bool = False) -> dict[str, Any]:
    """The fluid solver alone with the cylinder: lift/drag history and the shedding metrics."""
    from usr_rs.progress import sim_progress

    U = abs(p.Vx)
    fs = cylinder_solver(p)
    k = fs.add_circle(p.x_cyl, p.y_cyl, p.D / 2)
    spin = 0.5 * U / p.D
    ts, cds, cls = [], [], []
    w0 = time.perf_counter()
    with sim_progress(p.fluid_duration, enabled=progress, desc="cylinder only") as bar:
        while fs.t < p.fluid_duration - 1e-12:
            fs.set_pose(k, p.x_cyl, p.y_cyl, 0.0, 0.0, 0.0, spin if fs.t < p.kick else 0.0)
            fs.step()
            cd, cl = fs.drag_lift(k, U, p.D)
            ts.append(fs.t)
            cds.append(-cd)  # the current flows toward -x: drag is the force along -x
            cls.append(cl)
            bar.update(fs.t - bar.n)
    t, cd, cl = np.array(ts), np.array(cds), np.array(cls)
    t0 = p.fluid_duration * (1.0 - p.fluid_window)
    m = shedding_metrics(t, cd, cl, max(t0, p.kick), p.D, U)
    return {"t": t, "cd": cd, "cl": cl, "metrics": m, "wall_time_s": time.perf_counter() - w0,
            "steps": fs.steps, "omega": fs.vorticity}  # fmt: skip


def _save_cylinder(path: Path, cyl: dict[str, Any]) -> None:
    arrays = {k: cyl[k] for k in ("t", "cd", "cl", "omega")}
    extra = {"metrics": cyl["metrics"], "wall_time_s": cyl["wall_time_s"], "steps": cyl["steps"]}
    arrays["meta"] = np.asarray(json.dumps(extra))  # as run_hifi's checkpoints store theirs
    atomic_savez(path, arrays)


def _load_cylinder(path: Path) -> dict[str, Any]:
    with np.load(path) as z:
        cyl: dict[str, Any] = {k: z[k] for k in ("t", "cd", "cl", "omega")}
        cyl.update(json.loads(str(z["meta"][()])))
    return cyl


def _tail(t: np.ndarray, frac: float) -> np.ndarray:
    return t >= t[-1] - frac * (t[-1] - t[0])


def run_metrics(a: dict[str, np.ndarray], p: WakeParams) -> dict[str, float]:
    """Position error, CM error and joint power of one coupled run over its tail window."""
    t = a["t"]
    if t.size < 3:
        nan = math.nan
        return {"position_error": nan, "cm_error": nan, "mean_joint_power": nan, "mean_joint_power_pos": nan,
                "mean_joint_power_exact": nan, "duration_s": float(t[-1]) if t.size else 0.0}  # fmt: skip
    tail = _tail(t, p.tail_fraction)
    e = np.hypot(a["ex"], a["ey"])
    cm = np.hypot(a["px"] - p.x_station, a["py"] - p.y_cyl)
    u, phi_dot = synced_joint_signals(a)
    P, Pp = en.joint_power(u, phi_dot), en.positive_power(u, phi_dot)
    window = (float(t[tail][0]), float(t[-1]))
    return {
        "position_error": float(np.sqrt(np.mean(e[tail] ** 2))),
        "cm_error": float(np.sqrt(np.mean(cm[tail] ** 2))),
        "mean_ex": float(np.mean(a["ex"][tail])),
        "mean_ey": float(np.mean(a["ey"][tail])),
        "mean_joint_power": float(en.mean_power(P, t, window=window)),
        "mean_joint_power_pos": float(en.mean_power(Pp, t, window=window)),
        "mean_joint_power_exact": float(a["joint_work"]) / (float(t[-1]) + p.control_dt),
        "mean_vt": float(np.mean(a["vt"][tail])),
        "duration_s": float(t[-1] + p.control_dt),
    }


def coupled_shedding(a: dict[str, np.ndarray], p: WakeParams) -> dict[str, Any]:
    """St, mean Cd and Cl amplitude of the cylinder in the coupled wake run (t ≥ ``kick``).

    Cd = -Fx/(½ρ|Vx|²D) (the current flows toward -x), Cl = Fy/(½ρ|Vx|²D) from the recorded
    ``obstacle_forces`` (projection + penalization); the arrays ``cd``, ``cl`` are returned too. The
    robot's undulation 4 D downstream adds a gait-frequency (≈ 1 Hz) ripple to the cylinder's force
    (its induced velocity reaches the cylinder instantly in incompressible flow), so St comes from
    the zero crossings of Cl smoothed over a quarter of the reference shedding period.
    """
    t = a["t"]
    f = a.get("obstacle_forces")
    nan = math.nan
    none = {"strouhal": nan, "cd_mean": nan, "cl_amplitude": nan, "periods": 0}
    if f is None or f.ndim != 3 or f.shape[1] < 1 or t.size < 3:
        return {**none, "cd": np.zeros(0), "cl": np.zeros(0)}
    U = abs(p.Vx)
    q = 0.5 * p.rho_f * U * U * p.D
    cd, cl = -f[:, 0, 0] / q, f[:, 0, 1] / q
    f_ref = strouhal_williamson(p.Re_D) * U / p.D
    win = max(int(round(0.25 / f_ref / float(np.median(np.diff(t))))), 1)
    if t.size <= win:  # shorter than the smoothing window: no shedding period to measure
        return {**none, "cd": cd, "cl": cl}
    kernel = np.ones(win) / win
    valid = slice(win // 2, t.size - (win - 1 - win // 2))
    cl_s = np.convolve(cl, kernel, mode="valid")
    m = shedding_metrics(t[valid], np.convolve(cd, kernel, mode="valid"), cl_s, p.kick, p.D, U)
    return {**m, "cd": cd, "cl": cl}


def _in_daemon() -> bool:
    return bool(multiprocessing.current_process().daemon)


def run_all(
    p: WakeParams, *, out_dir: Path | None = None, resume: bool = False, progress: bool = False
) -> tuple[CoupledOut, CoupledOut, dict[str, Any]]:
    """The three runs; the two coupled ones in ``p.workers`` processes (serially inside a daemon
    worker, e.g. a sweep). With ``p.spinup`` the cylinder-only run goes first and the wake run starts
    from its final field, an established Kármán street; otherwise all three run at once.

    With ``out_dir``: the cylinder-only result goes to ``out_dir/runs/cylinder.npz`` and
    ``out_dir/checkpoint.npz`` marks the run resumable; the coupled runs checkpoint into
    ``out_dir/runs/wake|free/``. ``resume`` reuses the saved cylinder result and continues each
    coupled run from its checkpoint."""
    cyl_file = out_dir / "runs" / CYLINDER_FILE if out_dir is not None else None
    kw = {"out_dir": out_dir, "resume": resume, "progress": progress}
    cyl = None
    if resume and cyl_file is not None and cyl_file.is_file():
        cyl = _load_cylinder(cyl_file)
    elif p.spinup:
        cyl = run_cylinder_only(p, progress=progress)
    if out_dir is not None and cyl_file is not None:
        if cyl is not None:
            _save_cylinder(cyl_file, cyl)  # atomic_savez creates runs/
        # the marker `usr-rs run --resume` looks for; the state itself is in runs/
        atomic_savez(out_dir / "checkpoint.npz", {"stage": np.asarray("coupled")})
    omega0 = cyl["omega"] if (cyl is not None and p.spinup) else None
    if p.workers <= 1 or _in_daemon():
        wake, free = run_coupled(p, True, omega0, **kw), run_coupled(p, False, **kw)
        return wake, free, cyl if cyl is not None else run_cylinder_only(p)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(p.workers, 2 if cyl is not None else 3), mp_context=ctx) as ex:
        fw, ff = ex.submit(run_coupled, p, True, omega0, **kw), ex.submit(run_coupled, p, False, **kw)
        fc = ex.submit(run_cylinder_only, p) if cyl is None else None
        return fw.result(), ff.result(), cyl if fc is None else fc.result()


@register("wake-station-keeping", WakeParams, "Station keeping behind a fixed cylinder vs the free stream",
          resumable=True)  # fmt: skip
def wake_station_keeping(
    params: WakeParams, *, progress: bool = False, out_dir: Path | None = None, resume: bool = False
) -> Result:
    """Run the wake / free-stream pair and the cylinder-only shedding run (module docstring); with
    ``out_dir`` checkpointed, and ``resume`` continues an interrupted (or extends a finished) run
    (:func:`run_all`)."""
    from usr_rs.plots.wake import comparison_figure, wake_snapshot_figure

    p = params
    w0 = time.perf_counter()
    wake, free, cyl = run_all(p, out_dir=Path(out_dir) if out_dir is not None else None, resume=resume,
                              progress=progress)  # fmt: skip
    metrics, smw = _pair_metrics(p, wake, free, cyl, time.perf_counter() - w0)
    warnings = _pair_warnings(p, wake, free, cyl, metrics)
    arrays: dict[str, np.ndarray] = {}
    for prefix, run in (("", wake), ("free_", free)):
        a = run.arrays
        for k in KEPT:
            arrays[prefix + k] = a[k]
        if a["t"].size > 2:
            e = en.energy_arrays(*synced_joint_signals(a), a["t"])
            arrays[prefix + "power_pos"] = e["power_pos"]
            arrays[prefix + "energy"] = e["energy"]
    arrays.update(cyl_t=cyl["t"], cyl_cd=cyl["cd"], cyl_cl=cyl["cl"], cyl_vorticity=cyl["omega"])
    arrays.update(wake_cyl_cd=smw["cd"], wake_cyl_cl=smw["cl"])
    figs = {"comparison": comparison_figure(arrays, metrics, p)}
    if wake.snapshots:
        figs["wake_vorticity"] = wake_snapshot_figure(wake.snapshots, p)
    return Result(scenario="wake-station-keeping", params=p.to_dict(), arrays=arrays, metrics=metrics,
                  figures=figs, warnings=warnings)  # fmt: skip


def _pair_metrics(
    p: WakeParams, wake: CoupledOut, free: CoupledOut, cyl: dict[str, Any], wall: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The summary metrics of the three runs (module docstring) and the coupled run's shedding."""
    mw, mf = run_metrics(wake.arrays, p), run_metrics(free.arrays, p)
    sm = cyl["metrics"]
    st_ref = strouhal_williamson(p.Re_D)
    f_shed = sm["strouhal"] * abs(p.Vx) / p.D if math.isfinite(sm["strouhal"]) else math.nan
    metrics: dict[str, Any] = {
        "shedding_frequency_Hz": f_shed,
        "strouhal_measured": sm["strouhal"],
        "strouhal_reference": st_ref,
        "strouhal_reference_roshko": strouhal_roshko(p.Re_D),
        "strouhal_relative_error": (sm["strouhal"] - st_ref) / st_ref,
        "shedding_periods": sm["periods"],
        "cylinder_cd_mean": sm["cd_mean"],
        "cylinder_cl_amplitude": sm["cl_amplitude"],
        "Re_D": p.Re_D,
        "nu": p.nu,
        "D": p.D,
        "distance_D": p.distance_D,
        "station_point": [p.x_station, p.y_cyl],
        "controller_target": [p.hifi().xd, p.hifi().yd],
        "grid": [p.nx, p.ny],
        "h": p.h,
        "cells_per_D": p.D / p.body_h,
        "cells_across_link": p.link_cells,
        "patch_ratio": p.patch_ratio,
        "tail_fraction": p.tail_fraction,
        # for the sweep table (usr_rs.sweep reads metrics["status"])
        "status": "ok" if wake.status == free.status == "ok" else f"wake: {wake.status}; free: {free.status}",
        "status_wake": wake.status,
        "status_free": free.status,
        "fluid_steps_wake": wake.steps,
        "fluid_steps_free": free.steps,
        "sim_wall_time_wake_s": wake.wall_time_s,
        "sim_wall_time_free_s": free.wall_time_s,
        "sim_wall_time_cylinder_s": cyl["wall_time_s"],
        "wall_time_runs_s": wall,
    }
    smw = coupled_shedding(wake.arrays, p)
    metrics.update(
        strouhal_coupled=smw["strouhal"],
        strouhal_coupled_relative_error=(smw["strouhal"] - st_ref) / st_ref,
        shedding_frequency_coupled_Hz=smw["strouhal"] * abs(p.Vx) / p.D,
        shedding_periods_coupled=smw["periods"],
        cylinder_cd_mean_coupled=smw["cd_mean"],
        cylinder_cl_amplitude_coupled=smw["cl_amplitude"],
    )
    for name, m in (("wake", mw), ("free", mf)):
        for k, v in m.items():
            metrics[f"{k}_{name}"] = v
    for k in (
        "position_error",
        "cm_error",
        "mean_joint_power",
        "mean_joint_power_pos",
        "mean_joint_power_exact",
    ):
        metrics[f"{k}_difference"] = mw[k] - mf[k]
    return metrics, smw


def _pair_warnings(
    p: WakeParams, wake: CoupledOut, free: CoupledOut, cyl: dict[str, Any], metrics: dict[str, Any]
) -> list[str]:
    """The runs' own warnings, then what the comparison lacks (shedding, St fit, equal windows)."""
    sm = cyl["metrics"]
    warnings = [*dict.fromkeys(wake.warnings + free.warnings)]
    if p.Re_D < RE_SHEDDING_ONSET:
        warnings.append(
            f"Re_D = {p.Re_D:.3g} < {RE_SHEDDING_ONSET:g}: the cylinder does not shed a Kármán street"
        )
    elif not 49.0 < p.Re_D < 180.0:
        warnings.append(
            f"Re_D = {p.Re_D:.3g} is outside Williamson's fit (49, 180): St reference extrapolated"
        )
    if not math.isfinite(sm["strouhal"]):
        warnings.append(
            "fewer than 3 shedding periods in the fluid-only window: no St; increase fluid_duration"
        )
    dw, df = metrics["duration_s_wake"], metrics["duration_s_free"]
    if abs(dw - df) > 2 * p.control_dt or wake.status != "ok" or free.status != "ok":
        warnings.append(
            f"the runs lasted {dw:.2f} s (wake, {wake.status}) and {df:.2f} s "
            f"(free, {free.status}): the comparison is over their own tail windows, not a held station"
        )
    return warnings
