"""Throughput of the fluid solver through the Python API; prints a table.

    python benches/bench_fluid.py [--steps N] [--sizes 256x128,512x256,...] [--threads 1,2]
    python benches/bench_fluid.py --sizes 512x256 --threads 1 --repeat 5 --python A/python --python B/python
    python benches/bench_fluid.py --installed            # the usr_rs installed in this interpreter
    python benches/bench_fluid.py --precision f64        # only the default precision

For every grid size and thread count (RAYON_NUM_THREADS = 1 and 2) a fresh process builds the
paper's domain [0, 2] × [0, 1] m with a cylinder (D = 0.1 m) in a 0.16 m/s stream, a synthetic
developed wake (the same vortex street as `benches/fluid.rs`, ~30 % of the nodes carry
particles), warms up, and times full steps at Δt = 1 ms. Which usr_rs is timed: by default the
source tree's `python/` (its in-tree extension build); `--installed` the one installed in this
interpreter (e.g. a wheel in a venv); `--python EXE` the one installed in another interpreter.

Reported per row: wall and CPU ms/step; the ratio of the step to a yardstick measured in the same
run, numpy's zero-padded 1024 × 512 real-FFT convolution (`np.fft.irfft2(np.fft.rfft2(a) * S)`
with a precomputed spectrum `S`, the unpruned form of the Poisson solve at 512 × 256; median of
repeats, once before and once after the table, in a fresh process of the timed interpreter);
and, at 512 × 256, the ratio to the peer measured side by side on this machine
(2026-12): SophT 0.0.3 (Python + pystencils + pyFFTW, fp64), 5.8 ms/step on one core and
5.9 ms/step on two, on a cylinder at Re = 100, 512 × 256, where SophT's stable step is
Δt·U/D = 0.0036 against our 0.016. The per-simulated-second ratio uses those two steps (our cost
per step hardly depends on Δt; this bench steps at a fixed 1 ms). Other sizes get no peer ratio
(the peer was not measured there). Also: peak resident memory per cell (RSS of the process after
the run minus the RSS before the solver was built, / cells) and the machine. CPU ms/step is the
process CPU time (all threads, incl. rayon's spin-waiting): on a shared, oversubscribed machine the
one-thread CPU time is the best estimate of the unloaded single-core wall time; the load average
is printed before and after.

The phase table (Poisson, velocity + ‖∇u‖, projection, penalization, advect + remesh, diffusion +
taper + max|ω|) comes from the solver's own phase timers through the Rust example
`crates/vpm_core/examples/profile_step.rs` (same synthetic wake, Δt = 1 ms), run with cargo for
`--phases SIZES` (default 512x256, `none` to skip) at every thread count, or from a prebuilt
binary given by `--profile-bin`.

Every row (and phase table) is timed in both precisions of the Poisson transforms by default: the
default f64 and the opt-in f32 (`FluidSolver(precision="f32")`; its validation:
`benches/validate_precision.py`); `--precision f64` keeps one.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _machine():
    """`usr_rs.machine` loaded from its file: stdlib only, so the parent needs no extension build."""
    spec = importlib.util.spec_from_file_location("usr_rs_machine", ROOT / "python" / "usr_rs" / "machine.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


describe = _machine().describe

# The peer, measured side by side on this machine (2026-12): SophT 0.0.3, fp64,
# cylinder Re = 100 at 512 x 256, median of 600 steps of a developed wake.
PEER = "SophT 0.0.3 fp64"
PEER_SIZE = (512, 256)
PEER_MS = {1: 5.8, 2: 5.9}  # ms/step by thread count
PEER_DT = 0.0036  # its stable Δt·U/D on that case
YARD_SHAPE = (512, 1024)  # rows × columns: the padded grid of 512 x 256

YARD = r"""
import json, sys, time
import numpy as np
ny, nx, reps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(0)
a = np.zeros((ny, nx)); a[: ny // 2, : nx // 2] = rng.standard_normal((ny // 2, nx // 2))
spec = np.fft.rfft2(rng.standard_normal((ny, nx)))  # the precomputed kernel spectrum
conv = lambda: np.fft.irfft2(np.fft.rfft2(a) * spec, s=a.shape)
for _ in range(3):
    conv()
ts = []
for _ in range(reps):
    t0 = time.perf_counter(); conv(); ts.append((time.perf_counter() - t0) * 1e3)
ts.sort()
print(json.dumps({"ms": ts[len(ts) // 2], "min": ts[0], "numpy": np.__version__}))
"""

# The cylinder case: cylinder Re = 100 on the paper's domain, D = 0.06 m, U = 0.5 m/s, ν = 3e-4
# m²/s, developed from rest (spun at 2 U/D for t < 2 D/U to break the symmetry) for `t_dev`.
CYL = "0.06,0.5,3e-4"  # D (m), U (m/s), ν (m²/s), passed to the child processes
CYL_DEV = 40.0  # D/U of development before timing

WAKE = r"""
import sys
import numpy as np
if sys.argv[5]:
    sys.path.insert(0, sys.argv[5])
from usr_rs.fluid import FluidSolver
nx, ny, out, t_dev = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
D, U, NU = (float(v) for v in sys.argv[6].split(","))  # CYL of the parent
fs = FluidSolver(nx, ny, 2.0, 1.0, NU, free_stream=(U, 0.0), dt_max=0.02)
fs.add_circle(0.5, 0.5, D / 2, (0.0, 0.0, 2.0 * U / D))
fs.advance(2.0 * D / U)
fs.set_pose(0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0)
fs.advance(t_dev * D / U)
np.save(out, fs.vorticity)
"""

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
nx, ny, steps, wake = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[5]
opt = {} if sys.argv[7] == "f64" else {"precision": sys.argv[7]}  # older builds lack the keyword
base = rss_kb()
if wake:  # the developed cylinder wake of WAKE, adaptive steps
    D, U, NU = (float(v) for v in sys.argv[6].split(","))  # CYL of the parent
    fs = FluidSolver(nx, ny, 2.0, 1.0, NU, free_stream=(U, 0.0), dt_max=0.02, **opt)
    fs.add_circle(0.5, 0.5, D / 2)
    fs.vorticity = np.load(wake)
    dt = None
else:  # the synthetic wake, fixed 1 ms steps
    D, U = 0.1, 0.16
    fs = FluidSolver(nx, ny, 2.0, 1.0, 1.6e-4, free_stream=(U, 0.0), **opt)
    fs.add_circle(0.5, 0.5, D / 2)
    X, Y = np.meshgrid(fs.x, fs.y)
    w = np.zeros_like(X)
    for k in range(14):
        xk, yk = 0.6 + 0.1 * k, 0.5 + (0.05 if k % 2 == 0 else -0.05)
        w += (-1.0 if k % 2 == 0 else 1.0) * 5.0 * np.exp(-((X - xk) ** 2 + (Y - yk) ** 2) / 0.0016)
    fs.vorticity = w
    del X, Y, w
    dt = 1e-3
for _ in range(5):
    fs.step(dt)
t0, c0, s0 = time.perf_counter(), time.process_time(), fs.t
for _ in range(steps):
    fs.step(dt)
ms = (time.perf_counter() - t0) * 1e3 / steps
dt_ud = (fs.t - s0) / steps * U / D
cpu = (time.process_time() - c0) * 1e3 / steps
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
core = usr_rs._core.__file__
where = "source tree" if sys.argv[4] and core.startswith(sys.argv[4]) else os.path.basename(sys.prefix)
print(json.dumps({"ms": ms, "cpu": cpu, "rss_kb": peak - base, "peak_kb": peak, "dt_ud": dt_ud,
                  "build": where + "/" + os.path.basename(core)}))
"""


def run(
    nx: int,
    ny: int,
    threads: int,
    steps: int,
    python: str | None = None,
    wake: str = "",
    precision: str = "f64",
) -> dict:
    """One timing in a fresh process: this interpreter on the source tree (``python`` None), or
    the interpreter ``python`` on whatever usr_rs its environment has installed; ``wake`` the
    .npy of a developed cylinder wake (empty: the synthetic wake); ``precision`` of the Poisson
    transforms."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    py = "" if python else str(ROOT / "python")
    out = subprocess.run(
        [python or sys.executable, "-c", CHILD, str(nx), str(ny), str(steps), py, wake, CYL, precision],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def developed_wake(nx: int, ny: int, out: str, python: str | None) -> float:
    """Develop the cylinder wake of WAKE on nx × ny into ``out`` (.npy); returns the wall time (s).
    Two threads: it is set-up, not a timing."""
    t0 = time.perf_counter()
    subprocess.run(
        [python or sys.executable, "-c", WAKE, str(nx), str(ny), out, str(CYL_DEV),
         "" if python else str(ROOT / "python"), CYL],
        check=True, env=dict(os.environ, RAYON_NUM_THREADS="2"),
    )  # fmt: skip
    return time.perf_counter() - t0


def yardstick(python: str | None, reps: int = 30) -> dict:
    """numpy's padded 1024 x 512 real-FFT convolution, median ms of ``reps``, fresh process."""
    out = subprocess.run(
        [python or sys.executable, "-c", YARD, str(YARD_SHAPE[0]), str(YARD_SHAPE[1]), str(reps)],
        capture_output=True, text=True, check=True,
        env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"),
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def machine_scaling(python: str | None, reps: int = 60) -> dict:
    """Two-process throughput scaling of this machine: the yardstick alone, then in two
    concurrent processes (each single-threaded). ``2 · t_alone / t_pair`` is what two cores give
    two independent FFT-bound jobs right now (2.0 on two idle, unshared cores; less when the
    hypervisor shares them or other load runs), the ceiling for a two-thread step."""
    cmd = [python or sys.executable, "-c", YARD, str(YARD_SHAPE[0]), str(YARD_SHAPE[1]), str(reps)]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    alone = yardstick(python, reps)["ms"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    pair = [json.loads(p.communicate()[0].strip().splitlines()[-1])["ms"] for p in procs]
    t_pair = statistics.mean(pair)
    return {"alone": alone, "pair": t_pair, "scaling": 2.0 * alone / t_pair}


def phase_table(
    nx: int, ny: int, threads: int, steps: int, binary: str | None, precision: str = "f64"
) -> str | None:
    """The solver's phase table from `examples/profile_step.rs` (STEP_ONLY=1), or None without
    cargo or the binary."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads), STEP_ONLY="1", PRECISION=precision)
    args = [str(nx), str(ny), str(steps)]
    if binary:
        cmd = [binary, *args]
    elif shutil.which("cargo"):
        cmd = ["cargo", "run", "--release", "-q", "-p", "vpm_core", "--example", "profile_step", "--", *args]
    else:
        return None
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if out.returncode != 0:
        print(f"(phase table unavailable: {' '.join(cmd[:6])} failed: {out.stderr.strip()[-300:]})")
        return None
    return out.stdout.strip()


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
    ap.add_argument(
        "--installed",
        action="store_true",
        help="time the usr_rs installed in this interpreter (e.g. a wheel) instead of the source tree",
    )
    ap.add_argument(
        "--cylinder-sizes",
        default="512x256,1024x512",
        help="sizes also timed on the developed cylinder wake, or 'none'",
    )
    ap.add_argument("--synthetic", action=argparse.BooleanOptionalAction, default=True,
                    help="time the synthetic wake at --sizes (default on)")  # fmt: skip
    ap.add_argument("--repeat", type=int, default=1, help="timings per row (interleaved; median)")
    ap.add_argument("--phases", default="512x256", help="sizes of the phase table, or 'none'")
    ap.add_argument("--phase-steps", type=int, default=200, help="steps timed per phase table")
    ap.add_argument("--profile-bin", default=None, help="prebuilt profile_step binary (default: cargo run)")
    ap.add_argument(
        "--precision", default="f64,f32", help="Poisson-transform precisions to time: f64, f32 or f64,f32"
    )
    a = ap.parse_args(argv)
    precisions = [v.strip() for v in a.precision.split(",") if v.strip()]
    if not precisions or any(v not in ("f64", "f32") for v in precisions):
        ap.error(f"--precision must list f64 and/or f32, got {a.precision!r}")
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.sizes.split(",")]
    threads = [int(v) for v in a.threads.split(",")]
    pythons = a.python or [sys.executable if a.installed else None]
    print(f"machine: {describe()}")
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    yard = [yardstick(pythons[0])]
    print(
        f"yardstick (before): numpy {yard[0]['numpy']} padded {YARD_SHAPE[1]}x{YARD_SHAPE[0]} rfft2 "
        f"convolution, median {yard[0]['ms']:.2f} ms (min {yard[0]['min']:.2f})"
    )
    scal = machine_scaling(pythons[0]) if 2 in threads else None
    if scal:
        print(
            f"machine two-process scaling (the yardstick alone {scal['alone']:.2f} ms, two at once "
            f"{scal['pair']:.2f} ms each): {scal['scaling']:.2f}x of an ideal 2.00x"
        )
    cyl_sizes = [] if a.cylinder_sizes == "none" else [tuple(int(v) for v in s.split("x"))
                                                       for s in a.cylinder_sizes.split(",")]  # fmt: skip
    tmp = tempfile.TemporaryDirectory(prefix="usr_rs_bench_")
    wakes = {}
    for nx, ny in cyl_sizes:
        wakes[(nx, ny)] = str(Path(tmp.name) / f"wake_{nx}x{ny}.npy")
        wall = developed_wake(nx, ny, wakes[(nx, ny)], pythons[0])
        print(f"developed cylinder wake {nx}x{ny} (t = {CYL_DEV:g} D/U): {wall:.0f} s of set-up")
    cases = [("synthetic", sz, "") for sz in sizes] if a.synthetic else []
    cases += [("cylinder", sz, wakes[sz]) for sz in cyl_sizes]
    rows = []
    for case, (nx, ny), wake in cases:
        steps = max(5, a.steps * 512 * 256 // (nx * ny)) if nx * ny > 512 * 256 else a.steps
        for th in threads:
            runs: dict[tuple[str | None, str], list[dict]] = {
                (py, pr): [] for py in pythons for pr in precisions
            }
            for _ in range(a.repeat):  # interleaved, so a load change hits every build alike
                for py, pr in runs:
                    runs[(py, pr)].append(run(nx, ny, th, steps, py, wake, pr))
            for (_, pr), rs in runs.items():
                rows.append((case, nx, ny, th, pr, sorted(rs, key=lambda x: x["ms"])[len(rs) // 2]))
    tmp.cleanup()
    yard.append(yardstick(pythons[0]))
    y_ms = statistics.median([yard[0]["ms"], yard[1]["ms"]])
    print(f"yardstick (after): median {yard[1]['ms']:.2f} ms (min {yard[1]['min']:.2f}); used: {y_ms:.2f} ms")
    print(
        "| case | build | precision | size | threads | wall ms/step | CPU ms/step | Δt·U/D "
        "| step / numpy FFT conv "
        f"| vs {PEER} per step | vs {PEER} per sim. second | peak RSS/cell (B) | peak RSS (MB) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for case, nx, ny, th, pr, r in rows:
        cyl = case == "cylinder"
        peer = PEER_MS.get(th) if cyl and (nx, ny) == PEER_SIZE else None
        dtud = r["dt_ud"]
        per_step = f"{peer / r['ms']:.2f}x" if peer else "-"
        per_sim = f"{peer / r['ms'] * dtud / PEER_DT:.1f}x" if peer else "-"
        print(
            f"| {case} | {r['build']} | {pr} | {nx}x{ny} | {th} | {r['ms']:.2f} | {r['cpu']:.2f} "
            f"| {dtud:.4f} | "
            f"{r['ms'] / y_ms:.2f} | {per_step} | {per_sim} | "
            f"{1024 * r['rss_kb'] / (nx * ny):.0f} | {r['peak_kb'] / 1024:.0f} |"
        )
    if scal:
        print(
            "\n| case, size | build | precision | 1 -> 2 threads | machine two-process scaling | vs machine |"
        )
        print("|---|---|---|---|---|---|")
        by = {(case, nx, ny, th, r["build"], pr): r["ms"] for case, nx, ny, th, pr, r in rows}
        for (case, nx, ny, th, build, pr), ms in by.items():
            one = by.get((case, nx, ny, 1, build, pr))
            if th == 2 and one:
                sp = one / ms
                eff = sp / scal["scaling"]
                print(
                    f"| {case} {nx}x{ny} | {build} | {pr} | {sp:.2f}x | {scal['scaling']:.2f}x | {eff:.0%} |"
                )
    print(
        f"peer: {PEER} at 512x256, {PEER_MS[1]} ms/step (1 core), {PEER_MS[2]} ms/step (2 cores), "
        f"Δt·U/D {PEER_DT} (ours: the cylinder rows' column); measured side by side on this machine "
        "(2026-12)"
    )
    if a.phases != "none":
        for s in a.phases.split(","):
            nx, ny = (int(v) for v in s.split("x"))
            for th in threads:
                for pr in precisions:
                    t = phase_table(nx, ny, th, a.phase_steps, a.profile_bin, pr)
                    if t:
                        head = f"phases (Rust, profile_step STEP_ONLY=1), {nx}x{ny}, RAYON_NUM_THREADS={th}"
                        print(f"\n{head}, {pr}:")
                        print(t)
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
