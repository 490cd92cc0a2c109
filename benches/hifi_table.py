"""The 100 s ``paper-hifi`` table of docs/results.md from two runs: the default patch and one level.

    usr-rs run paper-hifi --out out/hifi
    usr-rs run paper-hifi --set patch_ratio=0 --out out/hifi1
    python benches/hifi_table.py out/hifi out/hifi1 --command "..." --json docs/results/paper-hifi.json

Every quantity is over the run's tail window (``tail_window_s`` of summary.json, the last 30 s of a
100 s run) from the physical signals of result.npz; the controller's estimates are the rows marked
"estimate". The mean joint power is the Rust work counter's, over the whole run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from reports import source_commit


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def quantities(run: Path) -> dict[str, Any]:
    """The table's quantities of one run directory, by row name."""
    s = json.loads((run / "summary.json").read_text())
    m, yd = s["metrics"], s["params"]["yd"]
    with np.load(run / "result.npz") as z:
        t = z["t"]
        w = t >= t[-1] - m["tail_window_s"]
        g = {k: z[k][w] for k in ("ex", "ey", "ex_hat", "ey_hat", "py", "vt", "vt_hat", "Vd", "r", "rd")}
        g.update({k: z[k][w] for k in ("r_hat", "rd_hat", "lambda_dot")})
    return {
        "status": m["status"],
        "fluid steps": m["fluid_steps"],
        "max |ex|": float(np.abs(g["ex"]).max()),
        "mean ex": float(g["ex"].mean()),
        "max |ex|, estimate": float(np.abs(g["ex_hat"]).max()),
        "mean ex, estimate": float(g["ex_hat"].mean()),
        "max |ey|": float(np.abs(g["ey"]).max()),
        "RMS ey": _rms(g["ey"]),
        "max |ey|, estimate": float(np.abs(g["ey_hat"]).max()),
        "RMS ey, estimate": _rms(g["ey_hat"]),
        "max |CM y − yd|": float(np.abs(g["py"] - yd).max()),
        "RMS vt − Vd": 1e3 * _rms(g["vt"] - g["Vd"]),
        "RMS vt − Vd, estimate": 1e3 * _rms(g["vt_hat"] - g["Vd"]),
        "RMS r − rd": _rms(g["r"] - g["rd"]),
        "RMS r − rd, estimate": _rms(g["r_hat"] - g["rd_hat"]),
        "mean gait frequency λ̇": float(g["lambda_dot"].mean()),
        "mean joint power (Rust work counter)": m["mean_joint_power_W_per_m"],
        "wall time": round(m["wall_time_s"]),
    }


#: Row name → (unit, format).
ROWS = {
    "status": ("–", None),
    "fluid steps": ("–", "{}"),
    "max |ex|": ("m", "{:.3f}"),
    "mean ex": ("m", "{:.4f}"),
    "max |ex|, estimate": ("m", "{:.3f}"),
    "mean ex, estimate": ("m", "{:.3f}"),
    "max |ey|": ("m", "{:.3f}"),
    "RMS ey": ("m", "{:.3f}"),
    "max |ey|, estimate": ("m", "{:.3f}"),
    "RMS ey, estimate": ("m", "{:.3f}"),
    "max |CM y − yd|": ("m", "{:.3f}"),
    "RMS vt − Vd": ("mm/s", "{:.1f}"),
    "RMS vt − Vd, estimate": ("mm/s", "{:.1f}"),
    "RMS r − rd": ("rad/s", "{:.2f}"),
    "RMS r − rd, estimate": ("rad/s", "{:.3f}"),
    "mean gait frequency λ̇": ("rad/s", "{:.2f}"),
    "mean joint power (Rust work counter)": ("W/m", "{:.3f}"),
    "wall time": ("s", "{}"),
}


def rows(patch: Path, one_level: Path) -> list[dict[str, Any]]:
    """The report rows: each quantity on the default patch and on one level."""
    a, b = quantities(patch), quantities(one_level)
    out = []
    for name, (unit, fmt) in ROWS.items():
        row = {"quantity": name, "unit": unit, "patch": a[name], "one_level": b[name]}
        if fmt is not None:
            row["fmt"] = fmt
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("patch", type=Path)
    ap.add_argument("one_level", type=Path)
    ap.add_argument("--command", required=True)
    ap.add_argument("--machine", required=True)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    table = rows(a.patch, a.one_level)
    for r in table:
        print(f"| {r['quantity']} | {r['unit']} | {r['patch']} | {r['one_level']} |")
    if a.json:
        s = json.loads((a.patch / "summary.json").read_text())
        commit = source_commit()
        doc = {
            "command": a.command,
            "commit": commit,
            "date": s["created"][:10],
            "machine": a.machine,
            "source": "summary.json of each run (tail quantities from its result.npz)",
            "notes": "Mean joint power from the Rust work counter over the whole run; wall time of "
            "each run from its summary.json, the two runs one after the other on the otherwise idle "
            "machine.",
            "data": {"rows": table},
        }
        a.json.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
