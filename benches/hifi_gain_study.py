"""The UPAS signature in high fidelity: the lateral bound of the position error vs the guidance gain ky.

Reads finished ``paper-hifi``/``paper-hifi-weak-current`` result directories (one per gain), prints
a Markdown table of the tail bounds and writes a figure. The runs of docs/hifi.md were made with::

    for ky in 0.05 0.1 0.2; do
      usr-rs run paper-hifi-weak-current --out out/ky$ky --set Vx=-0.1 --set ky=$ky
    done
    python benches/hifi_gain_study.py out/ky0.05 out/ky0.1 out/ky0.2 --tail 40 --png docs/img/hifi_ky.png

(``usr-rs sweep paper-hifi-weak-current --grid ky=0.05,0.1,0.2 --set Vx=-0.1 --out out/ky`` runs
the same points through the sweep tooling.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter


def tail_stats(d: Path, tail: float) -> dict[str, float]:
    """Tail bounds of one result directory (last ``tail`` seconds)."""
    with np.load(d / "result.npz") as z:
        a = {k: z[k] for k in ("t", "ex", "ey", "py", "vt", "Vd", "eta")}
    s = json.loads((d / "summary.json").read_text())
    p = s["params"]
    t = a["t"]
    m = t >= t[-1] - tail
    cm_y = a["py"][m] - p["yd"]
    return {
        "ky": p["ky"], "Vx": p["Vx"], "status": s["metrics"]["status"], "t_end": float(t[-1]),
        "grid": f"{p['nx']}×{p['ny']}" + (f" + ×{p['patch_ratio']} patch" if p.get("patch_ratio") else ""),
        "max_abs_ey": float(np.max(np.abs(a["ey"][m]))), "rms_ey": float(np.sqrt(np.mean(a["ey"][m] ** 2))),
        "max_abs_cm_y": float(np.max(np.abs(cm_y))), "rms_cm_y": float(np.sqrt(np.mean(cm_y**2))),
        "mean_ex": float(np.mean(a["ex"][m])),
        "rms_vt_minus_Vd": float(np.sqrt(np.mean((a["vt"] - a["Vd"])[m] ** 2))),
        # the guidance loop's forced response: ė = −ky e + A sin ωt has the ultimate bound A/√(ky² + ω²)
        "first_order_bound": p["vy_amp"] / float(np.hypot(p["ky"], p["vy_freq"])),
        "geom_gain": p["ky"] * abs(p["epsilon_pp"] or 0.0) / abs(p["Vx"]) if p.get("epsilon_pp") else np.nan,
    }  # fmt: skip


def figure(dirs: list[Path], rows: list[dict[str, float]], tail: float) -> Figure:
    fig = Figure(figsize=(12, 7), layout="constrained")
    ax = fig.subplot_mosaic([["ey", "bound"], ["cm", "bound"]], width_ratios=[2.2, 1])
    for d, r in zip(dirs, rows, strict=True):
        with np.load(d / "result.npz") as z:
            t, ey, py = z["t"], z["ey"], z["py"]
        yd = json.loads((d / "summary.json").read_text())["params"]["yd"]
        ax["ey"].plot(t, ey, lw=0.9, label=f"ky = {r['ky']:g}")
        ax["cm"].plot(t, py - yd, lw=0.9, label=f"ky = {r['ky']:g}")
    for k, name in (("ey", "ey: position point (44) [m]"), ("cm", "CM y − yd [m]")):
        ax[k].axhline(0.0, color="k", lw=0.6)
        ax[k].axvspan(rows[0]["t_end"] - tail, rows[0]["t_end"], color="0.9", zorder=-1)
        ax[k].set(xlabel="t [s]", ylabel=name)
        ax[k].grid(alpha=0.3)
        ax[k].legend(fontsize=8)
    ky = np.array([r["ky"] for r in rows])
    for key, lab, mk in (("max_abs_ey", "max |ey|", "o-"), ("max_abs_cm_y", "max |CM y − yd|", "s-"),
                         ("rms_ey", "RMS ey", "o--"), ("rms_cm_y", "RMS CM y", "s--")):  # fmt: skip
        ax["bound"].plot(ky, [r[key] for r in rows], mk, label=lab)
    ref = [r["first_order_bound"] for r in rows]
    ax["bound"].plot(ky, ref, "k:", lw=1.5, label="A/√(ky² + ω²): first-order guidance loop")
    ax["bound"].set(xscale="log", xlabel="ky [1/s]", ylabel="[m]", title=f"last {tail:g} s (shaded)")
    ax["bound"].set_xticks(ky, [f"{k:g}" for k in ky])
    ax["bound"].xaxis.set_minor_formatter(NullFormatter())
    ax["bound"].grid(alpha=0.3, which="both")
    ax["bound"].legend(fontsize=8)
    fig.suptitle(
        f"High fidelity, {rows[0]['grid']}: the lateral bound shrinks as ky grows (Vx = {rows[0]['Vx']} m/s)"
    )
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--tail", type=float, default=40.0, help="tail window [s]")
    ap.add_argument("--png", type=Path, default=None)
    args = ap.parse_args()
    rows = [tail_stats(d, args.tail) for d in args.dirs]
    order = np.argsort([r["ky"] for r in rows])
    rows, dirs = [rows[i] for i in order], [args.dirs[i] for i in order]
    cols = ("ky", "geometry gain", "status", "max abs ey", "RMS ey", "max abs CM y", "RMS CM y", "mean ex",
            "RMS vt−Vd", "A/√(ky²+ω²)")  # fmt: skip
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        cells = [f"{r['ky']:g}", f"{r['geom_gain']:.2f}", f"{r['status']} ({r['t_end']:.0f} s)"]
        cells += [f"{r[k]:.3f} m" for k in ("max_abs_ey", "rms_ey", "max_abs_cm_y", "rms_cm_y")]
        cells += [f"{r['mean_ex']:+.3f} m", f"{1e3 * r['rms_vt_minus_Vd']:.1f} mm/s"]
        cells += [f"{r['first_order_bound']:.3f} m"]
        print("| " + " | ".join(cells) + " |")
    if args.png:
        figure(dirs, rows, args.tail).savefig(args.png, dpi=110)
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
