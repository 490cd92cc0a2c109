"""Env steps per second of usr_rs/PositionHold-v0: the native vector env against single envs; prints a table.

    python benches/bench_vector_env.py [--sizes 1,16,64,256] [--steps 200] [--threads 1]

Each size N runs ``--steps`` vector steps of :class:`usr_rs.envs.vector.PositionHoldVectorEnv` (N
robots in one batched right-hand side per RK4 stage, control_dt = 10 ms, two RK4 sub-steps) with
actions drawn once from a seeded generator, after 10 warm-up steps; the reference is one
:class:`usr_rs.envs.position_hold.PositionHoldEnv` stepped the same way (what a SyncVectorEnv of N
copies does N times per step). Reported: env steps/s (N × vector steps per second of wall time) and
the ratio to the single env. BLAS threads are limited to ``--threads`` (one core: the target of
50 000 env steps/s at N = 256 is for one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))


def _rate(env, steps: int, actions) -> float:
    for k in range(10):
        env.step(actions[k % len(actions)])
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % len(actions)])
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,16,64,256")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--threads", default="1")
    a = ap.parse_args()
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = a.threads
    import numpy as np
    from usr_rs.envs.position_hold import PositionHoldEnv
    from usr_rs.envs.vector import PositionHoldVectorEnv
    from usr_rs.machine import describe

    rng = np.random.default_rng(0)
    single = PositionHoldEnv(duration=1e4)
    single.reset(seed=0)
    ref = _rate(single, a.steps, rng.uniform(-0.3, 0.3, (50, 2)).astype(np.float32))
    print(f"machine: {describe()} (BLAS threads {a.threads})\n")
    print("| case | N | env steps/s | ratio to single env |")
    print("|---|---|---|---|")
    print(f"| single env (PositionHoldEnv) | 1 | {ref:,.0f} | 1.00 |")
    for N in (int(s) for s in a.sizes.split(",")):
        venv = PositionHoldVectorEnv(N, duration=1e4)
        venv.reset(seed=0)
        acts = rng.uniform(-0.3, 0.3, (50, N, 2)).astype(np.float32)
        r = N * _rate(venv, a.steps, acts)
        print(f"| vector env (PositionHoldVectorEnv) | {N} | {r:,.0f} | {r / ref:.2f} |")


if __name__ == "__main__":
    main()
