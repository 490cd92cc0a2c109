"""Ultimate bound vs gain: the UPAS signature (the bound shrinks as the gain grows)."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

from usr_rs.results import atomic_write_bytes


def plot_bounds(table, tails: Sequence[float], *, signals: Sequence[str] = ("ey", "ex")) -> Path:
    """``bound_vs_<key>.png`` in the sweep directory: lim sup |e| against the first grid key (log-log),
    one line per tail window and signal (and per value of the other grid keys)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    keys = list(table.grid)
    key = keys[0]
    others = keys[1:]
    if not all(isinstance(v, (int, float)) for v in table.grid[key]):
        raise ValueError(f"cannot plot against non-numeric grid key {key!r}")
    fig, ax = plt.subplots(figsize=(6, 4))
    groups: dict[tuple, list] = {}
    for r in table.rows:
        if r.get("status", "ok") != "ok":
            continue  # a run that stopped at a singular point has no ultimate bound
        groups.setdefault(tuple(r[o] for o in others), []).append(r)
    for gkey, rows in groups.items():
        rows = sorted(rows, key=lambda r: r[key])
        for sig in signals:
            for w in tails:
                col = f"ub_{sig}_{w:g}s"
                ys = [r.get(col, math.nan) for r in rows]
                if not any(isinstance(y, float) and math.isfinite(y) and y > 0 for y in ys):
                    continue
                lab = f"lim sup |{sig}|, last {w:g} s"
                if others:
                    lab += " (" + ", ".join(f"{o}={v}" for o, v in zip(others, gkey, strict=True)) + ")"
                ax.plot([r[key] for r in rows], ys, "o-" if sig == "ey" else "s--", label=lab)
    if not ax.lines:
        plt.close(fig)
        raise ValueError("no finished point with a positive ultimate bound to plot")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel("ultimate bound [m]")
    ax.set_title(f"{getattr(table, 'scenario', '')} ultimate bound vs {key}".strip())
    stopped = [r for r in table.rows if r.get("status", "ok") != "ok"]
    if stopped:
        txt = "not shown (stopped): " + ", ".join(f"{key}={r[key]:g}" for r in stopped)
        ax.text(0.01, 0.01, txt, transform=ax.transAxes, fontsize=7, va="bottom")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    path = Path(table.out_dir) / f"bound_vs_{key}.png"
    atomic_write_bytes(path, buf.getvalue())
    return path
