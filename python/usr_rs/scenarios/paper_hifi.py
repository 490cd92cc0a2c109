"""Scenario ``paper-hifi``: Table II / Figs. 7–8 — the swimmer in a 2-D Navier–Stokes flow.

The Rust coupled solver (VPM fluid + N-link MBS, Algorithm 1) driven by the implementation-adjusted
controllers (Sec. VI-C, App. D). Defaults: Table II, 512×256 on [0, 2]×[0, 1] m, Re = 100 as the
paper defines it (ν = Vm·2a/Re = 1e-4 m²/s), Vx = -0.5 m/s, Vy = -0.01 sin(0.1 t) m/s, start
(0.50, 0.525), kx = 0.1, ky = 0.2, target (0.3, 0.5) for the position point (44), which sits
|ε| = 0.85 m behind the CM (the paper prints no target; see TableII).

Table II is not self-consistent (DESIGN.md §6): near the target Vd ≥ |ux - Vx| ≈ 0.5 m/s, far above
the ±0.16 m/s the text reports. The result states the measured maximum sustained vt; the variant
``--set Vx=-0.05`` matches the printed velocity range.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usr_rs import energy as en
from usr_rs.hifi.run import run_hifi
from usr_rs.params.hifi import TableII, TableIIWeakCurrent
from usr_rs.plots.hifi import fig8, vorticity_figure
from usr_rs.results import Result
from usr_rs.scenarios import register

#: Radius [m] of the disc ‖e‖ < R that counts as "on station" in the energy metrics.
STATION_RADIUS = 0.1


def synced_joint_signals(a: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques and rates at the recorded times t_k, shape (T, n) each.

    ``run_hifi`` records φ at the start of control period k and u = ``last_torques()`` at its end,
    i.e. at t_{k+1}; here u is shifted by one period (u(t_0) = 0: the run starts at rest) and φ̇ is the
    centred difference of the recorded φ (the gait is ~1 Hz, sampled at 1/control_dt).
    """
    u = np.zeros_like(a["u"])
    u[1:] = a["u"][:-1]
    return u, np.gradient(a["phi"], a["t"], axis=0)


def hifi_energy_metrics(
    a: dict[str, np.ndarray], p: TableII, window: tuple[float, float]
) -> dict[str, float]:
    """``energy_*`` metrics (:func:`usr_rs.energy.energy_metrics`) of a recorded high-fidelity run.

    From :func:`synced_joint_signals`, so P⁺ (per joint), the power on station (‖e‖ < STATION_RADIUS)
    and the cost of transport are estimates at the control rate. The exact joint work is Rust's
    counter (``joint_work``); ``mean_joint_power_exact_W_per_m`` is that work over the run's time.
    """
    t = a["t"]
    u, phi_dot = synced_joint_signals(a)
    em = en.energy_metrics(t=t, u=u, phi_dot=phi_dot, ex=a["ex"], ey=a["ey"], px=a["px"], py=a["py"],
                           total_mass=p.n_links * p.m, radius=STATION_RADIUS, window=window)  # fmt: skip
    out = {f"energy_{k}": v for k, v in em.as_dicts()[0].items()}
    out["energy_station_radius"] = STATION_RADIUS
    # the work counter runs from t = 0 to the end of the last control period
    out["mean_joint_power_exact_W_per_m"] = float(a["joint_work"]) / (float(t[-1]) + p.control_dt)
    return out


def hifi_metrics(a: dict[str, np.ndarray], p: TableII, tail_fraction: float = 0.3) -> dict[str, float]:
    """Tail errors, velocity tracking, max sustained vt and energy of a high-fidelity run.

    ``mean_joint_power_W_per_m`` is the trapezoid mean of the recorded P = u·φ̇ (one sample per
    control period); ``energy_*`` and ``mean_joint_power_exact_W_per_m`` see :func:`hifi_energy_metrics`.
    """
    t = a["t"]
    if t.size < 2:
        return {"duration_s": float(t[-1]) if t.size else 0.0}
    tail = t >= t[-1] - tail_fraction * (t[-1] - t[0])
    dt = np.gradient(t)
    # 1-s moving average: the gait makes vt oscillate within a cycle.
    win = max(int(round(1.0 / np.median(dt))), 1)
    vt_avg = np.convolve(a["vt"], np.ones(win) / win, mode="valid") if a["vt"].size >= win else a["vt"]
    out = {
        "duration_s": float(t[-1]),
        "tail_window_s": float(tail_fraction * (t[-1] - t[0])),
        "tail_max_abs_ex": float(np.max(np.abs(a["ex"][tail]))),
        "tail_max_abs_ey": float(np.max(np.abs(a["ey"][tail]))),
        "tail_mean_ex": float(np.mean(a["ex"][tail])),
        "tail_mean_ey": float(np.mean(a["ey"][tail])),
        "tail_rms_vt_minus_Vd": float(np.sqrt(np.mean((a["vt"] - a["Vd"])[tail] ** 2))),
        "tail_mean_vt_minus_Vd": float(np.mean((a["vt"] - a["Vd"])[tail])),
        "max_sustained_vt": float(np.max(vt_avg)),
        "mean_joint_power_W_per_m": float(en.mean_power(a["power"], t)),
        "mean_positive_joint_power_W_per_m": float(en.mean_power(np.maximum(a["power"], 0.0), t)),
        "joint_work_J_per_m": float(a["joint_work"]),
    }
    if "phi" in a and "u" in a:
        out.update(
            hifi_energy_metrics(a, p, window=(float(t[-1] - tail_fraction * (t[-1] - t[0])), float(t[-1])))
        )
    return out


@register("paper-hifi", TableII, "Table II / Figs. 7-8: swimmer in the VPM Navier-Stokes solver")
def paper_hifi(params: TableII, *, progress: bool = False, out_dir: Path | None = None, resume: bool = False):
    snaps = tuple(params.duration * f for f in (0.1, 0.5, 1.0))
    frame_every = params.animation_every if out_dir is not None else None
    run = run_hifi(params, progress=progress, out_dir=out_dir, resume=resume, snapshot_times=snaps,
                   dump_every=params.duration / 10 if out_dir is not None else None,
                   frame_every=frame_every)  # fmt: skip
    a = run.arrays
    if frame_every is not None and out_dir is not None:
        from usr_rs.plots.animation import write_animation

        write_animation(Path(out_dir) / "frames", Path(out_dir) / "animation.gif", a=params.a, b=params.b,
                        target=(params.xd, params.yd))  # fmt: skip
    metrics = hifi_metrics(a, params)
    metrics.update({"status": run.status, "fluid_steps": run.steps, "sim_wall_time_s": run.wall_time_s,
                    "cells_across_link": 2 * params.b / params.h})  # fmt: skip
    warnings = list(run.warnings)
    need = abs(params.Vx)
    if metrics.get("max_sustained_vt", 0.0) < need:
        warnings.append(
            f"the swimmer cannot hold station against Vx = {params.Vx} m/s with this gait: maximum "
            f"sustained vt = {metrics.get('max_sustained_vt', 0.0):.3f} m/s < |Vx|; "
            "see the documented variant --set Vx=-0.05"
        )
    arrays = {k: v for k, v in a.items() if k not in ("loads", "obstacle_forces")}
    arrays["link_forces"] = a["loads"]
    x0, x1 = 0.0, params.lx
    figs = {"fig8": fig8(a, params)} if a["t"].size > 1 else {}
    if a["t"].size > 2:
        e = en.energy_arrays(*synced_joint_signals(a), a["t"])
        # "power" stays the recorded u·φ̇; power_pos and energy are from the synced signals
        arrays.update(power_pos=e["power_pos"], energy=e["energy"])
        figs["power"] = en.power_figure(a["t"], arrays["power"], arrays["power_pos"])
    if run.snapshots:
        figs["fig7"] = vorticity_figure(run.snapshots, params, extent=(x0, x1, 0.0, params.ly))
    name = "paper-hifi-weak-current" if isinstance(params, TableIIWeakCurrent) else "paper-hifi"
    return Result(scenario=name, params=params.to_dict(), arrays=arrays, metrics=metrics,
                  figures=figs, warnings=warnings)  # fmt: skip


register(
    "paper-hifi-weak-current",
    TableIIWeakCurrent,
    "Table II variant: -0.05 m/s current, gains within the loops' limits (DESIGN §6 second case)",
)(paper_hifi)
