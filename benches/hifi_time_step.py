"""The closed loop against its largest fluid step: window means of paper-hifi runs at several Δt_max.

    usr-rs run paper-hifi --duration 50 --set patch_follow=true --set dt_max=0.002 --out out/dt2
    usr-rs run paper-hifi --duration 50 --set patch_follow=true --set dt_max=0.001 --out out/dt1
    python benches/hifi_time_step.py out/dt2 out/dt1 --command "..." [--write SOURCE.json]

For each run directory: the means over the windows 20–30, 30–40 and 40–50 s of the physical ex, the
controller's estimate ex_hat, the CM's y − yd and the gait frequency λ̇ (the windows of docs/hifi.md
"Grid check"), and from summary.json the mean joint power, the tail max |ey|, the fluid steps and
the wall time. Prints a table; ``--write`` stores it as a report source (benches/reports.py).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
from pathlib import Path

import numpy as np
from reports import source_commit

WINDOWS = ((20.0, 30.0), (30.0, 40.0), (40.0, 50.0))
SIGNALS = (("ex", "mean ex (m)"), ("ex_hat", "mean ex_hat (m)"), ("cm_y", "mean CM y − yd (m)"))


def window_means(run: Path) -> list[dict[str, float]]:
    """Means of ex, ex_hat, CM y − yd and λ̇ over each window of :data:`WINDOWS`."""
    yd = json.loads((run / "summary.json").read_text())["params"]["yd"]
    with np.load(run / "result.npz") as z:
        sig = {"ex": z["ex"], "ex_hat": z["ex_hat"], "cm_y": z["py"] - yd, "lambda_dot": z["lambda_dot"]}
        t = z["t"]
    rows = []
    for a, b in WINDOWS:
        w = (t >= a) & (t < b)
        rows.append({k: float(v[w].mean()) for k, v in sig.items()})
    return rows


def source(runs: list[Path], command: str) -> dict:
    """The report source: one row per run, the windows' means as lists (one entry per window)."""
    rows = []
    for run in runs:
        s = json.loads((run / "summary.json").read_text())
        m, means = s["metrics"], window_means(run)
        rows.append(
            {
                "dt_max_ms": 1e3 * s["params"]["dt_max"],
                "patch": "following" if s["params"].get("patch_follow") else "fixed",
                **{k: [r[k] for r in means] for k in ("ex", "ex_hat", "cm_y", "lambda_dot")},
                "mean_joint_power": m["mean_joint_power_W_per_m"],
                "tail_max_abs_ey": m["tail_max_abs_ey"],
                "fluid_steps": m["fluid_steps"],
                "wall_s": round(m["wall_time_s"]),
            }
        )
    commit = source_commit()
    first = json.loads((runs[0] / "summary.json").read_text())
    mach = first["machine"]
    return {
        "command": command,
        "commit": commit,
        "date": dt.date.fromisoformat(first["created"][:10]).isoformat(),
        "machine": f"{mach['cpus']} vCPU {mach['cpu']}, {mach['platform']}, Python {mach['python']}, "
        f"RAYON_NUM_THREADS={mach['rayon_num_threads']}; shared with other jobs (load average 6–15)",
        "source": "summary.json of each run (window means from its result.npz)",
        "data": {"windows_s": [list(w) for w in WINDOWS], "rows": rows},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--command", default="usr-rs run paper-hifi --duration 50 --set dt_max=DT ...")
    ap.add_argument("--write", type=Path)
    a = ap.parse_args()
    doc = source(a.runs, a.command)
    for r in doc["data"]["rows"]:
        cells = " | ".join(
            " / ".join(f"{x:+.4f}" for x in r[k]) for k in ("ex", "ex_hat", "cm_y", "lambda_dot")
        )
        head = f"| {r['dt_max_ms']:g} ms, {r['patch']} | {cells} |"
        print(f"{head} {r['mean_joint_power']:.4f} | {r['fluid_steps']} |")
    if a.write:
        a.write.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    main()
