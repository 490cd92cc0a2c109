"""Figures of the high-fidelity study: Fig. 8 (six panels) and Fig. 7 (vorticity snapshots)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse


def draw_links(ax: Any, poses: np.ndarray, a: float, b: float) -> list[Ellipse]:
    """The links as black ellipses (semi-axes a, b) at ``poses`` rows (x, y, angle [rad])."""
    return [
        ax.add_patch(Ellipse((x, y), 2 * a, 2 * b, angle=float(np.degrees(ang)), fc="k", ec="k"))
        for x, y, ang in poses
    ]


def fig8(arrays: dict[str, np.ndarray], p: Any, *, zoom: float = 50.0) -> Figure:
    """y, x, vt vs Vd (full + first ``zoom`` s), r vs rd (full + zoom), as in Fig. 8.

    Solid lines are what the system did (physical signals from the MBS state); dashed lines of the
    same colour are the controller's filtered estimates (``*_hat``), where the record has them."""
    t = arrays["t"]
    fig = Figure(figsize=(12, 9), layout="constrained")
    ax = fig.subplots(3, 2)

    def with_estimate(axx: Any, mask: Any, name: str, offset: float, label: str, **kw: Any) -> None:
        (line,) = axx.plot(t[mask], arrays[name][mask] + offset, label=label, **kw)
        if f"{name}_hat" in arrays:
            axx.plot(t[mask], arrays[f"{name}_hat"][mask] + offset, ls="--", lw=1.0, color=line.get_color(),
                     label=f"{label}, controller's estimate")  # fmt: skip

    for col, (axis, target) in enumerate([("y", p.yd), ("x", p.xd)]):
        axx = ax[0, col]
        axx.plot(t, arrays[f"p{axis}"], label=f"CM {axis}")
        with_estimate(axx, slice(None), f"e{axis}", target, f"position point {axis} (44)", alpha=0.8)
        axx.axhline(target, color="k", ls="--", lw=1, label="target")
        axx.set(xlabel="t [s]", ylabel=f"{axis} [m]", title=f"({'ab'[col]}) position along {axis}")
    z = t <= t[0] + zoom
    rows = [("vt", "Vd", "tangential velocity", "m/s"), ("r", "rd", "angular velocity", "rad/s")]
    for row, (a, b, name, unit) in enumerate(rows, start=1):
        for col, mask in enumerate([slice(None), z]):
            axx = ax[row, col]
            with_estimate(axx, mask, a, 0.0, a, lw=0.8)
            axx.plot(t[mask], arrays[b][mask], lw=1.2, label=b)
            if b == "rd":
                axx.plot(t[mask], arrays["rd_hat"][mask], lw=1.0, ls="--", label="rd (filtered)")
            letter = "cdef"[2 * (row - 1) + col]
            suffix = f", first {zoom:g} s" if col else ""
            axx.set(xlabel="t [s]", ylabel=f"{a} [{unit}]", title=f"({letter}) {name}{suffix}")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    patch = f" + ×{p.patch_ratio} patch" if getattr(p, "patch_ratio", 0) else ""
    fig.suptitle(f"High-fidelity study: {p.n_links} links, {p.nx}×{p.ny} grid{patch}, Vx = {p.Vx} m/s")
    return fig


def vorticity_figure(
    snapshots: list[dict[str, Any]], swimmer: Any, target: tuple[float, float], *, extent: tuple[float, ...]
) -> Figure:
    """Vorticity snapshots with the links of ``swimmer`` (its ``a``, ``b``) and the ``target`` point
    drawn (Fig. 7)."""
    k = max(len(snapshots), 1)
    fig = Figure(figsize=(10, 3.2 * k), layout="constrained")
    axes = np.atleast_1d(fig.subplots(k, 1))
    for ax, s in zip(axes, snapshots, strict=False):
        w = s["omega"]
        lim = max(np.percentile(np.abs(w), 99.5), 1e-9)
        im = ax.imshow(w, origin="lower", extent=extent, cmap="RdBu_r", vmin=-lim, vmax=lim)
        draw_links(ax, s["poses"], swimmer.a, swimmer.b)
        ax.plot(*target, "x", color="lime", ms=8, mew=2, label="target")
        ax.set(xlabel="x [m]", ylabel="y [m]", title=f"vorticity at t = {s['t']:.2f} s")
        fig.colorbar(im, ax=ax, label="ω [1/s]", shrink=0.9)
    return fig
