"""The opt-in single-precision Poisson transforms (``precision="f32"``) against the default f64, at the
validation's own settings (results in docs/fluid.md, "Single-precision Poisson").

    python benches/validate_precision.py                 # Re=100 D/h=32, Re=550 D/h=64, 10 s swimmer
    python benches/validate_precision.py --cases re100 --re100-dh 16

Each case runs twice, f64 and f32, as two processes side by side with one fluid thread each (so the
two share the machine alike and their wall times compare). Printed per quantity: the f64 value, the
f32 value, their relative difference and whether it is within the issue's tolerance, and the wall
time of each run (their ratio is the speed-up of the whole case, not of the transforms alone).

* ``re100``: cylinder Re = 100 as in ``benches/validate.py`` (20 D × 5 D, t = 60 D/U, window
  t ≥ 30 D/U): St and mean Cd within 0.5 %.
* ``re550``: impulsive start Re = 550 as in ``benches/validate.py`` (8 D × 4 D, Δt ≤ 0.1 h/U):
  Cd at t* = Ut/R = 0.8, 3, 7 within 0.5 %.
* ``swim``: the 8-link Table II swimmer with the fixed 1 Hz gait at the paper's h = 2/512 m for 10 s,
  mean speed over [5, 10] s (``study_swim_grids`` of ``crates/fsi/tests/validation.rs`` with
  ``SWIM_PRECISION``, ``SWIM_T_END``, and ``SWIM_LX=4``: it crosses the paper's 2 m in ≈ 5 s, so the
  domain is 4 m × 1 m, 1024 × 256): within 1 %.

Exit status 1 if any quantity is outside its tolerance.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from usr_rs.machine import describe  # noqa: E402

PRECISIONS = ("f64", "f32")


def re100(dh: float, precision: str) -> tuple[dict[str, float], float]:
    from usr_rs.scenarios.cylinder import CylinderParams, shedding_metrics, simulate_cylinder

    p = CylinderParams(re=100.0, d_over_h=dh, snapshot=False, precision=precision)
    t, cd, cl, _, wall = simulate_cylinder(p)
    m = shedding_metrics(t, cd, cl, p.window_start, p.d, p.u)
    return {"St": m["strouhal"], "mean Cd": m["cd_mean"]}, wall


def re550(dh: float, precision: str) -> tuple[dict[str, float], float]:
    from usr_rs.scenarios.cylinder import CylinderParams, simulate_cylinder

    p = CylinderParams(
        re=550.0, d_over_h=dh, length=8.0, width=4.0, x_cyl=2.0, duration=3.5, window_start=0.0,
        impulsive=True, snapshot=False, dt_max=0.1 * (0.1 / dh) / 0.1, precision=precision,
    )  # fmt: skip
    t, cd, _, _, wall = simulate_cylinder(p)
    ts = t * p.u / (p.d / 2)
    return {f"Cd(t*={tq:g})": float(np.interp(tq, ts, cd)) for tq in (0.8, 3.0, 7.0)}, wall


def swim(t_end: float, precision: str) -> tuple[dict[str, float], float]:
    # The swimmer crosses the paper's 2 m in ≈ 5 s: a 4 m domain at the same h (1024 × 256).
    env = dict(os.environ, SWIM_PRECISION=precision, SWIM_T_END=str(t_end), SWIM_GRIDS="512", SWIM_LX="4")
    cmd = ["cargo", "test", "--release", "-p", "fsi", "--test", "validation", "--", "--ignored",
           "--nocapture", "--exact", "study_swim_grids"]  # fmt: skip
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    rows = [json.loads(ln[4:]) for ln in out.stdout.splitlines() if ln.startswith("ROW ")]
    if out.returncode != 0 or not rows or "u" not in rows[0]:
        sys.stderr.write(out.stdout[-3000:] + out.stderr[-3000:])
        raise SystemExit(f"swimmer study failed ({precision})")
    return {"speed u [m/s]": rows[0]["u"]}, rows[0].get("wall_s", wall)


def _one_thread(fn, arg, precision):
    os.environ["RAYON_NUM_THREADS"] = "1"
    return fn(arg, precision)


def run_case(fn, arg) -> dict[str, tuple[dict[str, float], float]]:
    """``fn(arg, precision)`` for both precisions at once, one process and one thread each."""
    with ProcessPoolExecutor(max_workers=2) as pool:
        futures = {p: pool.submit(_one_thread, fn, arg, p) for p in PRECISIONS}
        return {p: f.result() for p, f in futures.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="re100,re550,swim", help="comma-separated: re100, re550, swim")
    ap.add_argument("--re100-dh", type=float, default=32.0, help="D/h of the Re = 100 case")
    ap.add_argument("--re550-dh", type=float, default=64.0, help="D/h of the Re = 550 start")
    ap.add_argument("--swim-t", type=float, default=10.0, help="swimmer run length [s]")
    a = ap.parse_args(argv)
    # Tolerances: 0.5 % on the cylinders' St and Cd, 1 % on the swimmer's speed.
    cases = {
        "re100": (f"Re=100 D/h={a.re100_dh:g}", re100, a.re100_dh, 0.005),
        "re550": (f"Re=550 impulsive D/h={a.re550_dh:g}", re550, a.re550_dh, 0.005),
        "swim": (f"swimmer h=2/512 m, 4x1 m, {a.swim_t:g} s", swim, a.swim_t, 0.01),
    }
    names = [c.strip() for c in a.cases.split(",") if c.strip()]
    bad = [c for c in names if c not in cases]
    if bad:
        ap.error(f"unknown case(s) {bad}: allowed {sorted(cases)}")
    print(f"machine: {describe()}; each case f64 and f32 side by side, one thread each")
    hdr = ("case", "quantity", "f64", "f32", "difference", "tolerance", "pass", "wall f64 / f32 s")
    print("| " + " | ".join(hdr) + " |")
    print("|" + "---|" * len(hdr), flush=True)
    ok = True
    for name in names:
        label, fn, arg, tol = cases[name]
        res = run_case(fn, arg)
        (v64, w64), (v32, w32) = res["f64"], res["f32"]
        for q, x in v64.items():
            d = abs(v32[q] - x) / abs(x)
            ok &= d <= tol
            print(f"| {label} | {q} | {x:.7g} | {v32[q]:.7g} | {d:.1e} | {100 * tol:g} % "
                  f"| {'PASS' if d <= tol else 'FAIL'} | {w64:.0f} / {w32:.0f} |", flush=True)  # fmt: skip
    print("verdict:", "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
