"""Figures of ``wake-station-keeping``: wake vs free stream side by side, and the wake's vorticity."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from usr_rs.plots.hifi import vorticity_figure


def comparison_figure(a: dict[str, np.ndarray], m: dict[str, Any], p: Any) -> Figure:
    """(a) ‖e‖, (b) CM path, (c) running mean power, (d) bars of error and power, (e) cylinder lift."""
    fig = Figure(figsize=(12, 9), layout="constrained")
    ax = fig.subplot_mosaic([["e", "path"], ["P", "bars"], ["cl", "cl"]])
    runs = (("wake", "", "C3"), ("free stream", "free_", "C0"))
    for label, pre, col in runs:
        t = a[pre + "t"]
        if t.size < 2:
            continue
        ax["e"].plot(t, np.hypot(a[pre + "ex"], a[pre + "ey"]), color=col, lw=1, label=label)
        ax["path"].plot(a[pre + "px"], a[pre + "py"], color=col, lw=1, label=label)
        if pre + "energy" in a:
            # running mean of P⁺ over 2 s: the gait makes P oscillate within a cycle
            win = max(int(round(2.0 / p.control_dt)), 1)
            Pp = a[pre + "power_pos"]
            if Pp.size >= win:
                ax["P"].plot(t[win - 1 :], np.convolve(Pp, np.ones(win) / win, "valid"), color=col, lw=1,
                             label=f"{label}: P⁺ (2-s mean)")  # fmt: skip
    ax["e"].set(xlabel="t [s]", ylabel="‖e‖ [m]", title="(a) position-point error (44)")
    ax["path"].add_patch(Circle((p.x_cyl, p.y_cyl), p.D / 2, fc="0.6", ec="k"))
    ax["path"].plot(p.x_station, p.y_cyl, "x", color="k", ms=8, mew=2, label="station point (CM)")
    ax["path"].set(xlim=(0, p.lx), ylim=(0, p.ly), aspect="equal", xlabel="x [m]", ylabel="y [m]",
                   title="(b) CM path; current toward -x")  # fmt: skip
    ax["P"].set(xlabel="t [s]", ylabel="P⁺ [W/m]", title="(c) positive joint power", yscale="symlog")
    names = ("position_error", "cm_error", "mean_joint_power", "mean_joint_power_exact")
    x = np.arange(len(names))
    for j, (label, suffix, col) in enumerate((("wake", "wake", "C3"), ("free stream", "free", "C0"))):
        vals = [m.get(f"{n}_{suffix}", np.nan) for n in names]
        ax["bars"].bar(x + (j - 0.5) * 0.38, vals, 0.38, color=col, label=label)
    ax["bars"].set_xticks(x, ["RMS ‖e‖ [m]", "RMS CM err [m]", "mean P [W/m]", "mean P exact [W/m]"],
                          fontsize=8)  # fmt: skip
    allv = np.abs([m.get(f"{n}_{sfx}", np.nan) for n in names for sfx in ("wake", "free")])
    allv = allv[np.isfinite(allv) & (allv > 0)]
    wide = allv.size > 0 and allv.max() / allv.min() > 100.0  # failing runs reach kW/m
    title = f"(d) tail {100 * p.tail_fraction:.0f}% of each run"
    ax["bars"].set(yscale="symlog" if wide else "linear", title=title)
    ax["cl"].plot(a["cyl_t"], a["cyl_cl"], lw=0.8, color="k", label="cylinder alone")
    if a.get("wake_cyl_cl") is not None and a["wake_cyl_cl"].size == a["t"].size:
        st = m.get("strouhal_coupled", np.nan)
        start = "from the black run's final field, " if getattr(p, "spinup", False) else ""
        ax["cl"].plot(a["t"], a["wake_cyl_cl"], lw=0.8, color="C3", alpha=0.8,
                      label=f"wake run ({start}its own clock): St = {st:.4f}")  # fmt: skip
    ax["cl"].axvline(p.fluid_duration * (1 - p.fluid_window), color="0.5", ls="--", lw=0.8)
    ax["cl"].set(xlabel="t [s]", ylabel="Cl", title=(
        f"(e) lift; cylinder alone from rest, Re_D = {m['Re_D']:.0f}: St = {m['strouhal_measured']:.4f} "
        f"(f = {m['shedding_frequency_Hz']:.4f} Hz), Williamson St = {m['strouhal_reference']:.4f}"
    ))  # fmt: skip
    for k in ("e", "path", "P", "bars", "cl"):
        ax[k].grid(alpha=0.3)
        if ax[k].get_legend_handles_labels()[0]:
            ax[k].legend(fontsize=8)
    level = f" + ×{p.patch_ratio} patch (D/h_f = {p.D / p.body_h:.0f})" if p.patch_ratio else ""
    fig.suptitle(f"Station keeping in a cylinder wake vs free stream: D = {p.D:g} m, head {p.distance_D:g} D "
                 f"behind, Vx = {p.Vx} m/s, grid {p.nx}×{p.ny} (h = {1e3 * p.h:.2f} mm){level}")  # fmt: skip
    return fig


def wake_snapshot_figure(snapshots: list[dict[str, Any]], p: Any) -> Figure:
    """Vorticity snapshots of the wake run with the links, the cylinder and the station point."""
    fig = vorticity_figure(snapshots, p.swimmer, (p.x_station, p.y_cyl), extent=(0.0, p.lx, 0.0, p.ly))
    for ax in fig.axes[: len(snapshots)]:
        ax.add_patch(Circle((p.x_cyl, p.y_cyl), p.D / 2, fc="0.6", ec="k"))
    return fig
