"""Scenario ``paper-ideal``: Table I / Fig. 5 — the ideal case, three guidance gains in one batch.

Model (10) with the full controller stack, Table I parameters (:class:`usr_rs.params.TableI`), the
gains ``k_cases`` = (0.025, 0.05, 0.1) around Table I's k = 0.05 run as one batch (``k`` itself is
not used here; it is the single-case gain of other code paths). The paper gives no initial condition:
the robot starts at rest, straight, heading 0, at (x0, y0) = (-2.34, 1.0) m with the target at the
origin, so it approaches against the current Vx = -0.08 m/s; Vy(t) = -0.02 sin(0.2 t) m/s.
Vd is saturated for far targets (vd_max = 0.3 m/s, identity below 0.15 m/s) so that gains up to
k = 0.2 work from this start (without it, k = 0.2 drives g2 into saturation within seconds).

Metrics (per case, ``metrics["cases"]``): tail maxima over the last ``tail_window`` seconds (at most
half the run), settle times (first time after which the error stays below a threshold, see
:data:`SETTLE`), the fraction of the run with Vd saturated and with |g2| > 0.9 φ0,max, and the status.

Energy (:mod:`usr_rs.energy`, docs/energy.md): ``power`` P = Σ uᵢ v_φ,i, ``power_pos`` P⁺ (per joint)
and ``energy`` (running ∫P⁺ dt) per case in ``result.npz``; per case ``energy_*`` metrics — mean P
and P⁺ over the tail window, ∫P⁺ dt, the power on station (‖e‖ < :data:`STATION_RADIUS`) and in
transit (the rest of the run), the time on station and the cost of transport; figure ``power``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usr_rs import energy as en
from usr_rs.ideal import RECORDED, IdealRun, simulate
from usr_rs.params.ideal import TableI
from usr_rs.plots.ideal import fig5
from usr_rs.results import Result
from usr_rs.scenarios import register

#: Settling thresholds: |ex| [m], |vt - Vd| [m/s], |r - rd| [rad/s].
SETTLE = {"x": 0.05, "vt": 1e-3, "r": 1e-3}

#: Radius [m] of the disc ‖e‖ < R around the target that counts as "on station" (energy metrics).
STATION_RADIUS = 0.2


def settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    """First time after which |err| stays below ``tol`` until the end; nan if it does not settle, i.e.
    if |err| >= tol somewhere in the last 5 % of the run."""
    bad = np.flatnonzero(np.abs(err) >= tol)
    if bad.size == 0:
        return float(t[0])
    if t[bad[-1]] >= t[0] + 0.95 * (t[-1] - t[0]):
        return float("nan")
    return float(t[bad[-1] + 1])


def case_metrics(run: IdealRun, i: int, tail_window: float) -> dict[str, Any]:
    """Metrics of case ``i`` of a run (see the module docstring)."""
    t = run.t
    a = {k: v[i] for k, v in run.arrays.items()}
    window = min(tail_window, 0.5 * t[-1])
    tail = t >= t[-1] - window
    p = run.params[i]
    sat = a["Vd_raw"] > p.vd_knee * p.vd_max if p.vd_max is not None else np.zeros_like(t, dtype=bool)
    g2sat = np.abs(a["g2"]) > 0.9 * p.phi0_max
    dt = t[1] - t[0] if len(t) > 1 else 0.0
    return {
        "k": p.k,
        "tail_window_s": window,
        "tail_max_abs_ex": float(np.max(np.abs(a["ex"][tail]))),
        "tail_max_abs_ey": float(np.max(np.abs(a["ey"][tail]))),
        "tail_amplitude_ey": float(0.5 * np.ptp(a["ey"][tail])),
        "tail_mean_ex": float(np.mean(a["ex"][tail])),
        "tail_mean_ey": float(np.mean(a["ey"][tail])),
        "tail_max_abs_vt_minus_Vd": float(np.max(np.abs(a["vt"] - a["Vd"])[tail])),
        "tail_max_abs_r_minus_rd": float(np.max(np.abs(a["r"] - a["rd"])[tail])),
        "settle_time_x": settle_time(t, a["ex"], SETTLE["x"]),
        "settle_time_vt": settle_time(t, a["vt"] - a["Vd"], SETTLE["vt"]),
        "settle_time_r": settle_time(t, a["r"] - a["rd"], SETTLE["r"]),
        "saturated_fraction": float(np.mean(sat)),
        "saturated_time_s": float(np.sum(sat) * dt),
        "g2_saturated_fraction": float(np.mean(g2sat)),
        "max_u_norm": float(np.max(a["u_norm"])),
        "min_g2_prime": float(np.min(a["g2_prime"])),
        "status": run.reason[i],
        "fail_time": float(run.fail_time[i]),
    }


def energy_case_metrics(run: IdealRun, tail_window: float) -> list[dict[str, float]]:
    """Per case: ``energy_*`` metrics of :func:`usr_rs.energy.energy_metrics` plus the power in transit.

    ``energy_transit_power_pos`` is the mean P⁺ over the sample intervals not on station (nan if the
    robot is on station all the time).
    """
    t, u, vphi = run.t, run["u"], run["vphi"]
    window = min(tail_window, 0.5 * t[-1])
    p = run.params[0]
    em = en.energy_metrics(t=t, u=u, phi_dot=vphi, ex=run["ex"], ey=run["ey"], px=run["px"], py=run["py"],
                           total_mass=p.n_links * p.m, radius=STATION_RADIUS,
                           window=(t[-1] - window, t[-1]))  # fmt: skip
    out = []
    for e in em.as_dicts():
        t_transit = float(t[-1] - t[0]) - e["time_on_station"]
        on = e["station_power_pos"] * e["time_on_station"] if e["time_on_station"] > 0 else 0.0
        transit = (e["energy_pos"] - on) / t_transit if t_transit > 0 else float("nan")
        m = {f"energy_{k}": v for k, v in e.items()}
        m["energy_transit_power_pos"] = transit
        m["energy_station_radius"] = STATION_RADIUS
        out.append(m)
    return out


def run_warnings(run: IdealRun, metrics: list[dict[str, Any]]) -> list[str]:
    out = list(run.warnings)
    for m in metrics:
        if m["saturated_fraction"] > 0:
            out.append(
                f"k = {m['k']:g}: Vd saturated (vd_max) for {m['saturated_time_s']:.1f} s "
                f"({100 * m['saturated_fraction']:.1f}% of the run)"
            )
        if m["g2_saturated_fraction"] > 0:
            out.append(
                f"k = {m['k']:g}: turning offset g2 beyond 0.9 φ0,max for "
                f"{100 * m['g2_saturated_fraction']:.1f}% of the run"
            )
    return out


@register("paper-ideal", TableI, "Table I / Fig. 5: ideal-case position control, three guidance gains")
def paper_ideal(params: TableI, *, progress: bool = False, out_dir=None) -> Result:
    """Run the Table I batch over ``params.k_cases`` for ``params.duration`` seconds."""
    plist = [params.replace(k=k) for k in params.k_cases]
    run = simulate(plist, progress=progress, record=RECORDED + ("u", "vphi"))
    metrics = [case_metrics(run, i, params.tail_window) for i in range(len(plist))]
    for m, e in zip(metrics, energy_case_metrics(run, params.tail_window), strict=True):
        m.update(e)
    arrays = dict(run.arrays)
    arrays["status"] = run.arrays["status"]
    arrays.update(en.energy_arrays(run["u"], run["vphi"], run.t))
    labels = [f"k = {k:g}" for k in params.k_cases]
    return Result(
        scenario="paper-ideal",
        params=params.to_dict(),
        arrays=arrays,
        metrics={"cases": metrics, "settle_thresholds": SETTLE},
        cases={"k": list(params.k_cases)},
        figures={
            "fig5": fig5(run),
            "power": en.power_figure(run.t, arrays["power"], arrays["power_pos"], labels),
        },
        warnings=run_warnings(run, metrics),
    )
