"""Pareto fronts of the evaluated designs: mean joint power against the tail |ey|, and against the
smallest certificate margin (the least slack of any condition row above its required margin).

Only feasible designs enter a front. A design is on the front when no other feasible design is at
least as good in both objectives and better in one (both minimised; the margin is maximised, i.e.
its negative minimised).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: The two fronts: (name, x key, y key, y maximised?).
FRONTS = (
    ("power_vs_ey", "tail_ey_mean", "mean_power", False),
    ("power_vs_margin", "min_slack", "mean_power", True),
)


def _num(x: Any) -> float:
    """A record's value as a float (None, as non-finite values are journaled, is nan)."""
    return math.nan if x is None else float(x)


def nondominated(points: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``points`` (k, 2) not dominated by another row (both columns minimised),
    in increasing order of the first column."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"points must have shape (k, 2), got {P.shape}")
    order = np.lexsort((P[:, 1], P[:, 0]))
    keep, best = [], np.inf
    for i in order:
        if P[i, 1] < best:
            keep.append(int(i))
            best = P[i, 1]
    return np.asarray(keep, dtype=int)


def fronts(records: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Each front of :data:`FRONTS` as the list of its designs (feasible records only)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for name, xk, yk, maximise_x in FRONTS:
        feas = [
            r for r in records if r["feasible"] and math.isfinite(_num(r[xk])) and math.isfinite(_num(r[yk]))
        ]
        if not feas:
            out[name] = []
            continue
        pts = np.array([[(-1.0 if maximise_x else 1.0) * r[xk], r[yk]] for r in feas], dtype=float)
        out[name] = [feas[i] for i in nondominated(pts)]
    return out


def plot_fronts(
    records: Sequence[dict[str, Any]], reference: dict[str, Any], path: str | Path, *, label: str = "Table I"
) -> Path:
    """PNG of both fronts: every evaluated design (grey: infeasible), the fronts, and ``reference``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fr = fronts(records)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (name, xk, yk, _) in zip(axes, FRONTS, strict=True):
        shown = [r for r in records if math.isfinite(_num(r[yk])) and math.isfinite(_num(r[xk]))]
        inf = [r for r in shown if not r["feasible"]]
        feas = [r for r in shown if r["feasible"]]
        if inf:
            ax.scatter([r[xk] for r in inf], [r[yk] for r in inf], s=8, c="0.8", label="infeasible")
        if feas:
            ax.scatter([r[xk] for r in feas], [r[yk] for r in feas], s=10, c="tab:blue", label="feasible")
        if fr[name]:
            ax.plot(
                [r[xk] for r in fr[name]],
                [r[yk] for r in fr[name]],
                "-o",
                c="tab:red",
                ms=4,
                label="Pareto front",
            )
        bind = reference.get("binding")
        ok = "feasible" if reference["feasible"] else f"fails {', '.join(reference.get('violations', {}))}"
        ax.scatter(
            [reference[xk]],
            [reference[yk]],
            marker="*",
            s=160,
            c="k",
            zorder=5,
            label=f"{label} ({ok}; binding {bind})",
        )
        # diverged designs reach 1e12 W: the axis shows the feasible ones and the reference
        top = 1.5 * max([_num(reference[yk])] + [_num(r[yk]) for r in feas])
        off = sum(1 for r in shown if _num(r[yk]) > top)
        ax.set_ylim(0.0, top)
        ax.set_ylabel(
            "mean joint power P⁺ [W]" + (f"\n({off} infeasible designs above the axis)" if off else "")
        )
        ax.set_xlabel(
            "tail max |ey| (ensemble mean) [m]"
            if xk == "tail_ey_mean"
            else "smallest certificate slack (row units)"
        )
        if xk == "min_slack":
            ax.set_xscale("symlog", linthresh=1e-3)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=120)
    return path
