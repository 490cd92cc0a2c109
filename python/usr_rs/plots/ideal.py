"""Fig. 5: the six panels of the ideal-case study, all cases of a batch overlaid.

(a) y, (b) x, (c) path, (d) ‖u‖ with a zoom, (e) vt vs Vd with the first 10 s, (f) r vs rd.
Positions are those of the controlled point, the position point (44) p + ε(cos η, sin η) = target + e
(the CM settles |ε| = 0.343 m ahead of it, upstream); the dashed grey line is the target.
"""

from __future__ import annotations

import numpy as np


def fig5(run, *, labels: list[str] | None = None):
    """The Fig. 5 figure of an :class:`usr_rs.ideal.IdealRun` (one colour per case)."""
    # matplotlib at plot time (the Agg backend must be chosen before its figure machinery loads)
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    B = run.status.shape[0]
    labels = labels or [f"k = {p.k:g}" for p in run.params]
    t = run.t
    fig = Figure(figsize=(13, 10), layout="constrained")
    ax = fig.subplots(3, 2)
    colors = [f"C{i}" for i in range(B)]
    xd, yd = run.params[0].xd, run.params[0].yd
    x, y = xd + run["ex"], yd + run["ey"]  # position point (44)

    for a, s, target, c, panel in ((ax[0, 0], y, yd, "y", "(a)"), (ax[0, 1], x, xd, "x", "(b)")):
        for i in range(B):
            a.plot(t, s[i], color=colors[i], lw=1, label=labels[i])
        a.axhline(target, color="0.5", ls="--", lw=1, label="target")
        a.set(
            xlabel="t [s]", ylabel=f"{c} (position point) [m]", title=f"{panel} position along the {c}-axis"
        )
        a.legend(fontsize=8)

    a = ax[1, 0]
    for i in range(B):
        a.plot(x[i], y[i], color=colors[i], lw=1, label=labels[i])
        a.plot(x[i, 0], y[i, 0], "o", color=colors[i], ms=4)
    a.plot([xd], [yd], "k*", ms=10, label="target")
    a.set(xlabel="x [m]", ylabel="y [m]", title="(c) path of the position point", aspect="equal")
    a.legend(fontsize=8)

    a = ax[1, 1]
    for i in range(B):
        a.plot(t, run["u_norm"][i], color=colors[i], lw=0.6, label=labels[i])
    a.set(xlabel="t [s]", ylabel="‖u‖ [N]", title="(d) norm of the joint input")
    a.legend(fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 0.12))
    _inset(a, t, [run["u_norm"][i] for i in range(B)], colors, (t[-1] * 0.5, t[-1] * 0.5 + 10.0), "10 s zoom")

    a = ax[2, 0]
    for i in range(B):
        a.plot(t, run["vt"][i], color=colors[i], lw=1, label=f"vt, {labels[i]}")
        a.plot(t, run["Vd"][i], color=colors[i], lw=1, ls="--", label=f"Vd, {labels[i]}")
    a.set(xlabel="t [s]", ylabel="velocity [m/s]", title="(e) tangential velocity vt and reference Vd")
    a.legend(fontsize=7, ncol=2, loc="lower right", bbox_to_anchor=(1.0, 0.12))
    ins = [run["vt"][i] for i in range(B)] + [run["Vd"][i] for i in range(B)]
    _inset(a, t, ins, colors + colors, (0.0, 10.0), "first 10 s", styles=["-"] * B + ["--"] * B)

    a = ax[2, 1]
    for i in range(B):
        a.plot(t, run["r"][i], color=colors[i], lw=1, label=f"r, {labels[i]}")
        a.plot(t, run["rd"][i], color=colors[i], lw=1, ls="--", label=f"rd, {labels[i]}")
    a.set(xlabel="t [s]", ylabel="angular velocity [rad/s]", title="(f) yaw rate r and reference rd")
    a.legend(fontsize=7, ncol=2)
    failed = [f"{labels[i]}: {run.reason[i]}" for i in range(B) if run.status[i]]
    if failed:
        fig.suptitle("stopped: " + "; ".join(failed), color="red", fontsize=9)
    return fig


def _inset(ax, t, ys, colors, window, title, styles=None):
    lo, hi = window
    sel = (t >= lo) & (t <= hi)
    if np.count_nonzero(sel) < 3:
        return
    ins = ax.inset_axes([0.55, 0.45, 0.42, 0.38])
    for j, y in enumerate(ys):
        ins.plot(t[sel], y[sel], color=colors[j], lw=0.8, ls=(styles[j] if styles else "-"))
    ins.set_title(title, fontsize=7)
    ins.tick_params(labelsize=6)
