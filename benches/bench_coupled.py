"""Throughput of the coupled step vs the fluid-only step through the Python API; prints a table.

    python benches/bench_coupled.py [--sizes 256x128,512x256] [--steps 200] [--swim 2.0]

For every grid a fresh process (RAYON_NUM_THREADS as in the environment) builds the Table II
swimmer with :func:`usr_rs.hifi.run.build_sim` (8 links, n_sub = 10, in-loop JointPd, added-mass
correction, still fluid), swims a fixed 1 Hz gait (α = 40°, δ = 60°) for ``--swim`` seconds with the
Python control loop of the closed-loop runs (one ``set_joint_reference`` + ``advance_pd`` per 10 ms),
and records the mean adaptive Δt (LCFL = 0.1, Δt_max = 1 ms) and the coupled ms/step of that run. It
then times ``--steps`` fluid-only steps of a :class:`usr_rs.fluid.FluidSolver` with the same grid,
parameters, vorticity and 8 ellipses fixed at the final link poses, at the coupled run's mean Δt, and
``--steps`` more coupled steps. Reported: ms/step of both, their ratio (the coupling's budget:
≤ 1.25 at 512 × 256), and the wall time of the paper's 100 s run estimated from the swimming run's
ms/step and mean Δt.
Phase-free criterion numbers: ``cargo bench -p fsi --bench coupled``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from usr_rs.machine import describe  # noqa: E402

CHILD = r"""
import json, math, sys, time
import numpy as np
sys.path.insert(0, sys.argv[5])
from usr_rs.fluid import FluidSolver
from usr_rs.hifi.run import build_sim
from usr_rs.params.hifi import TableII
nx, ny, steps, swim_t = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
p = TableII(nx=nx, ny=ny, Vx=0.0, vy_amp=0.0, x0=0.6, y0=0.5)
sim = build_sim(p)
al, de, w = math.radians(p.alpha_deg), math.radians(p.delta_deg), 2 * math.pi
i = np.arange(p.n_links - 1)
def control(t):
    r = min(t / 0.5, 1.0)
    ph = w * t + i * de
    sim.set_joint_reference(al * r * np.sin(ph), al * r * w * np.cos(ph), -al * r * w * w * np.sin(ph))
k, t0, n0 = 0, time.perf_counter(), sim.steps
while sim.t < swim_t - 1e-9:
    control(sim.t)
    k += 1
    sim.advance_pd(k * p.control_dt)
swim_wall = time.perf_counter() - t0
swim_steps = sim.steps - n0
mean_dt = swim_t / swim_steps
# fluid-only twin: same grid, parameters, vorticity, 8 fixed ellipses at the link poses
fs = FluidSolver(nx, ny, p.lx, p.ly, p.nu, dt_max=p.dt_max, lcfl=p.lcfl, lambda_f=p.lambda_f,
                 rho_f=p.rho_f, threshold=1e-8)
for (x, y, a) in sim.link_poses():
    fs.add_ellipse(x, y, p.a, p.b, a)
fs.vorticity = sim.vorticity()
for _ in range(5):
    fs.step(mean_dt)
t0 = time.perf_counter()
for _ in range(steps):
    fs.step(mean_dt)
fluid_ms = (time.perf_counter() - t0) * 1e3 / steps
t0, n0, t_sim0 = time.perf_counter(), sim.steps, sim.t
while sim.steps - n0 < steps:
    control(sim.t)
    k += 1
    sim.advance_pd(k * p.control_dt)
coupled_ms = (time.perf_counter() - t0) * 1e3 / (sim.steps - n0)
print(json.dumps({"fluid_ms": fluid_ms, "coupled_ms": coupled_ms, "swim_ms": swim_wall * 1e3 / swim_steps,
                  "mean_dt": mean_dt, "x": float(sim.state()[0][0]), "swim_t": swim_t}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256x128,512x256")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--swim", type=float, default=2.0, help="simulated seconds of the swimming run")
    a = ap.parse_args()
    py_dir = str(Path(__file__).resolve().parents[1] / "python")
    rows = []
    for size in a.sizes.split(","):
        nx, ny = (int(v) for v in size.lower().split("x"))
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(nx), str(ny), str(a.steps), str(a.swim), py_dir],
            capture_output=True,
            text=True,
        )
        if out.returncode != 0:
            sys.stderr.write(out.stderr)
            raise SystemExit(f"{size} failed")
        rows.append((nx, ny, json.loads(out.stdout.strip().splitlines()[-1])))
    print(f"machine: {describe()}\n")
    print(
        "| grid | fluid-only (ms/step) | coupled (ms/step) | ratio | swimming run (ms/step) | "
        "mean Δt (ms) | 100 s run (est., min) |"
    )
    print("|---|---|---|---|---|---|---|")
    for nx, ny, r in rows:
        est_min = 100.0 / r["mean_dt"] * r["swim_ms"] * 1e-3 / 60.0
        print(
            f"| {nx}×{ny} | {r['fluid_ms']:.2f} | {r['coupled_ms']:.2f} | "
            f"{r['coupled_ms'] / r['fluid_ms']:.3f} | "
            f"{r['swim_ms']:.2f} | {r['mean_dt'] * 1e3:.3f} | {est_min:.1f} |"
        )


if __name__ == "__main__":
    main()
