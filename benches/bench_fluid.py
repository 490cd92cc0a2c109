"""Throughput of the fluid solver through the Python API; prints a table.

    python benches/bench_fluid.py [--steps N] [--sizes 256x128,512x256,...] [--threads 1,2]
    python benches/bench_fluid.py --sizes 512x256 --threads 1 --repeat 5 --python A/python --python B/python

For every grid size and thread count (RAYON_NUM_THREADS = 1 and 2) a fresh process builds the
paper's domain [0, 2] × [0, 1] m with a cylinder (D = 0.1 m) in a 0.16 m/s stream, a synthetic
developed wake (the same vortex street as `benches/fluid.rs`, ~30 % of the nodes carry
particles), warms up, and times full steps at Δt = 1 ms. Reported: ms/step, ratio to the
reference Python vorticity solver (12 ms/step at 512 × 256 on one core, ISSUE 3), the reference's
equivalent per simulated second (it needs ~4× smaller steps), peak resident memory per cell
(RSS of the process after the run minus the RSS before the solver was built, / cells), and the
machine. CPU ms/step is the process CPU time (all threads, incl. rayon's spin-waiting): on a
shared, oversubscribed machine the one-thread CPU time is the best estimate of the unloaded
single-core wall time; the load average is printed before and after. Phase timings (Poisson,
advect+remesh) come from `cargo bench -p vpm_core --bench fluid`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from usr_rs.machine import describe  # noqa: E402

REF_MS = 12.0  # reference: 512x256, one core
REF_DT_FACTOR = 4.0  # the reference grid scheme needs ~4x smaller steps

CHILD = r"""
import json, os, resource, sys, time
import numpy as np
if sys.argv[4]:
    sys.path.insert(0, sys.argv[4])
import usr_rs._core
def rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
from usr_rs.fluid import FluidSolver
nx, ny, steps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
base = rss_kb()
fs = FluidSolver(nx, ny, 2.0, 1.0, 1.6e-4, free_stream=(0.16, 0.0))
fs.add_circle(0.5, 0.5, 0.05)
X, Y = np.meshgrid(fs.x, fs.y)
w = np.zeros_like(X)
for k in range(14):
    xk, yk = 0.6 + 0.1 * k, 0.5 + (0.05 if k % 2 == 0 else -0.05)
    w += (-1.0 if k % 2 == 0 else 1.0) * 5.0 * np.exp(-((X - xk) ** 2 + (Y - yk) ** 2) / 0.0016)
fs.vorticity = w
del X, Y, w
for _ in range(5):
    fs.step(1e-3)
t0, c0 = time.perf_counter(), time.process_time()
for _ in range(steps):
    fs.step(1e-3)
ms = (time.perf_counter() - t0) * 1e3 / steps
cpu = (time.process_time() - c0) * 1e3 / steps
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"ms": ms, "cpu": cpu, "rss_kb": peak - base, "peak_kb": peak,
                  "build": os.path.basename(usr_rs._core.__file__)}))
"""


def run(nx: int, ny: int, threads: int, steps: int, python: str | None = None) -> dict:
    """One timing in a fresh process: this interpreter on the source tree, or ``python`` (another
    venv's interpreter) on whatever usr_rs that venv has installed."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    py = "" if python else str(Path(__file__).resolve().parents[1] / "python")
    out = subprocess.run(
        [python or sys.executable, "-c", CHILD, str(nx), str(ny), str(steps), py],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="fluid-solver throughput table")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--sizes", default="256x128,512x256,1024x512,2048x1024")
    ap.add_argument("--threads", default="1,2", help="RAYON_NUM_THREADS values, e.g. 1")
    ap.add_argument(
        "--python",
        action="append",
        default=[],
        metavar="EXE",
        help="compare builds: time the usr_rs installed in each of these interpreters' venvs "
        "(repeatable; default: this interpreter on the source tree)",
    )
    ap.add_argument("--repeat", type=int, default=1, help="timings per row (interleaved; median)")
    a = ap.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.sizes.split(",")]
    print(f"machine: {describe()}")
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print(
        "| case | build | size | threads | wall ms/step | CPU ms/step | vs ref 12 ms (per step) "
        "| vs ref per sim. second | peak RSS/cell (B) | peak RSS (MB) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    pythons = a.python or [None]
    for nx, ny in sizes:
        steps = max(5, a.steps * 512 * 256 // (nx * ny)) if nx * ny > 512 * 256 else a.steps
        for th in (int(v) for v in a.threads.split(",")):
            runs: dict[str | None, list[dict]] = {py: [] for py in pythons}
            for _ in range(a.repeat):  # interleaved, so a load change hits every build alike
                for py in pythons:
                    runs[py].append(run(nx, ny, th, steps, py))
            for rs in runs.values():
                r = sorted(rs, key=lambda x: x["ms"])[len(rs) // 2]
                ref = REF_MS * nx * ny / (512 * 256)  # reference scaled linearly with cells
                print(
                    f"| full step | {r['build']} | {nx}x{ny} | {th} | {r['ms']:.2f} | {r['cpu']:.2f} | "
                    f"{ref / r['ms']:.1f}x | {REF_DT_FACTOR * ref / r['ms']:.0f}x | "
                    f"{1024 * r['rss_kb'] / (nx * ny):.0f} | {r['peak_kb'] / 1024:.0f} |"
                )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
