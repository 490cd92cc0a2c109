"""Validation tables of the coupled fluid–structure solver; results in docs/coupling.md.

    python benches/validate_coupled.py [--studies tow,stream,swim,dt] [--swim-grids 256,512,1024]

Runs the heavy `#[ignore]`d studies of `crates/fsi/tests/validation.rs` in release
(`cargo test --release -p fsi --test validation -- --ignored --nocapture study_<name>`), parses their
`ROW {json}` lines and prints one Markdown table per study, with the machine:

- tow: Cd of an ellipse (a = 0.08 m, b = 0.2a) towed at 0.16 m/s along its axis and broadside through
  still fluid (Re = 256) on three grids, the observed order p = log2(|C1 − C2| / |C2 − C3|) and the
  Richardson estimate; and the agreement of the penalization force (55c) with −ρ dI/dt (vortex impulse).
- stream: a two-link neutrally buoyant body released broadside in a 0.1 m/s stream, v/U vs t.
- swim: the 8-link Table II swimmer, fixed 1 Hz gait (α = 40°, δ = 60°), mean speed over t ∈ [2, 4] s.
- dt: the largest fixed Δt for which a coasting snake (and a swimming one, Δt_max with LCFL = 1) stays
  bounded for 0.2 s, with the added-mass correction on, off, and with the added mass but no correction.

CARGO_TARGET_DIR is honoured. Use --json FILE to keep the raw rows.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from usr_rs.machine import describe  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STUDIES = {
    "tow": "study_tow_three_grids",
    "stream": "study_stream",
    "swim": "study_swim_grids",
    "dt": "study_stable_dt",
}


def run_study(name: str, env: dict[str, str]) -> list[dict]:
    cmd = [
        "cargo",
        "test",
        "--release",
        "-p",
        "fsi",
        "--test",
        "validation",
        "--",
        "--ignored",
        "--nocapture",
        "--exact",
        STUDIES[name],
    ]
    print(f"$ {' '.join(cmd)}", file=sys.stderr, flush=True)
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.stderr.write(out.stdout[-4000:] + out.stderr[-4000:])
        raise SystemExit(f"study {name} failed")
    return [json.loads(ln[4:]) for ln in out.stdout.splitlines() if ln.startswith("ROW ")]


def order(c: list[float]) -> tuple[float, float]:
    """Observed order and Richardson extrapolate from three values on grids refined by 2."""
    d1, d2 = c[0] - c[1], c[1] - c[2]
    if d2 == 0 or d1 / d2 <= 0:
        return math.nan, math.nan
    p = math.log2(d1 / d2)
    return p, c[2] - d2 / (2**p - 1)


def table_tow(rows: list[dict]) -> None:
    print(
        "\n### Towed ellipse (a = 0.08 m, b = 0.016 m, U = 0.16 m/s, Re = 256), mean over t ∈ [0.4, 0.8] s\n"
    )
    print(
        "| motion | grid | 2b / h | Cd (pen + proj) | Cd (pen) | mean Δt (ms) | "
        "F_pen vs −ρ dI/dt (window) | max per-step dev. |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for bs in (False, True):
        sel = sorted((r for r in rows if r["broadside"] is bs), key=lambda r: r["nx"])
        for r in sel:
            rel = abs(r["f_pen"] - r["f_impulse"]) / abs(r["f_pen"])
            print(
                f"| {'broadside' if bs else 'along axis'} | {r['nx']}×{r['nx'] // 2} | "
                f"{r['cells_thick']:.1f} | "
                f"{r['cd']:.4f} | {r['cd_pen']:.4f} | {r['mean_dt'] * 1e3:.3f} | {rel:.1e} | "
                f"{r['max_step_dev']:.1e} |"
            )
        if len(sel) >= 3:
            p, ext = order([r["cd"] for r in sel[-3:]])
            diffs = [
                abs(sel[k]["cd"] - sel[k + 1]["cd"]) / abs(sel[k + 1]["cd"]) for k in range(len(sel) - 1)
            ]
            print(
                f"| {'broadside' if bs else 'along axis'} | observed order p = {p:.2f}, Richardson Cd = "
                f"{ext:.4f}, relative changes {', '.join(f'{d:.3f}' for d in diffs)} | | | | | | |"
            )


def table_stream(rows: list[dict]) -> None:
    print("\n### Two-link neutrally buoyant body released broadside in a 0.1 m/s stream\n")
    grids = sorted({r["nx"] for r in rows})
    print("| t (s) | " + " | ".join(f"v/U at {g}×{g // 2}" for g in grids) + " |")
    print("|---" * (len(grids) + 1) + "|")
    ts = sorted({r["t"] for r in rows})
    for t in ts:
        vals = [
            next((f"{r['v_over_U']:.4f}" for r in rows if r["nx"] == g and r["t"] == t), "") for g in grids
        ]
        print(f"| {t:.1f} | " + " | ".join(vals) + " |")


def table_swim(rows: list[dict]) -> None:
    print("\n### Self-propelled swimmer, 8 Table II links, fixed 1 Hz gait, mean over t ∈ [2, 4] s\n")
    print("| grid | 2b / h | u (m/s) | v (m/s) | mean Δt (ms) | steps | joint err (rad) | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    ok = []
    for r in sorted(rows, key=lambda r: r["nx"]):
        cells = 2 * 0.00625 / (2.0 / r["nx"])
        if "error" in r:
            print(f"| {r['nx']}×{r['nx'] // 2} | {cells:.1f} | failed: {r['error']} | | | | | |")
            continue
        ok.append(r["u"])
        print(
            f"| {r['nx']}×{r['nx'] // 2} | {cells:.1f} | {r['u']:.4f} | {r['v']:.4f} | "
            f"{r['mean_dt'] * 1e3:.3f} | "
            f"{r['steps']} | {r['joint_err']:.3f} | {r['wall_s']:.0f} |"
        )
    if len(ok) >= 3:
        p, ext = order(ok[-3:])
        print(f"\nobserved order p = {p:.2f}, Richardson u = {ext:.4f} m/s")
    elif len(ok) == 2:
        print(f"\nrelative change between the two grids: {abs(ok[0] - ok[1]) / abs(ok[1]):.3f}")


def table_dt(rows: list[dict]) -> None:
    print("\n### Largest stable Δt (bounded for 0.2 s)\n")
    print(
        "| grid | added mass | coasting: max |v| (m/s) per fixed Δt | largest bounded coasting Δt | "
        "swimming (Δt_max, LCFL = 1): bounded? | largest bounded swimming Δt_max |"
    )
    print("|---|---|---|---|---|---|")
    for g in sorted({r["nx"] for r in rows}):
        for corr in ("on", "off", "physical_no_correction"):
            co = sorted(
                (r for r in rows if r["study"] == "dt_coast" and r["nx"] == g and r["correction"] == corr),
                key=lambda r: r["dt"],
            )
            sw = sorted(
                (r for r in rows if r["study"] == "dt_swim" and r["nx"] == g and r["correction"] == corr),
                key=lambda r: r["dt_max"],
            )
            bounded = [r["dt"] for r in co if r["vmax"] is not None and r["vmax"] <= 0.1 * 1.05]
            sb = [r["dt_max"] for r in sw if r["bounded"]]
            cs = ", ".join(
                f"{r['dt'] * 1e3:g} ms: {'∞' if r['vmax'] is None else format(r['vmax'], '.3f')}" for r in co
            )
            ss = ", ".join(f"{r['dt_max'] * 1e3:g} ms: {'yes' if r['bounded'] else 'no'}" for r in sw)
            print(
                f"| {g}×{g // 2} | {corr} | {cs} | {max(bounded) * 1e3 if bounded else 0:g} ms | {ss} | "
                f"{max(sb) * 1e3 if sb else 0:g} ms |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--studies", default="tow,stream,swim,dt")
    ap.add_argument("--swim-grids", default="256,512", help="grids (nx) of the swimmer study")
    ap.add_argument("--json", type=Path, default=None, help="write the raw rows here")
    a = ap.parse_args()
    env = dict(os.environ, SWIM_GRIDS=a.swim_grids)
    rows: dict[str, list[dict]] = {}
    for s in a.studies.split(","):
        rows[s] = run_study(s.strip(), env)
    print(f"machine: {describe()}")
    printers = {"tow": table_tow, "stream": table_stream, "swim": table_swim, "dt": table_dt}
    for s, r in rows.items():
        printers[s](r)
    if a.json is not None:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
