"""The patched step by phase, on the coupled runs' fixed patch and on a patch that follows the swimmer.

    python benches/bench_patched_step.py [--warmup 200] [--steps 100]

The paper's 512 × 256 grid on [0, 2] × [0, 1] m at ×2, with Table II's straight 8-link swimmer (its
ellipses, a = 0.03125 m, b = 0.2 a, 2 l = 0.0825 m apart) towed at 0.2 m/s through fluid at rest, so
that a wake builds up behind it; after ``--warmup`` steps ``--steps`` steps at Δt = 1 ms are timed. Rows:

- ``fixed``: TableII's default box 0.1–1.6 × 0.3–0.75 m (770 × 232 fine cells);
- ``following``: :func:`usr_rs.patched.follow_box` around the body (1.08 × 0.4 m, 554 × 206 fine
  cells), re-placed as the body moves (:meth:`usr_rs.patched.PatchedSolver.follow`);
- ``following, Dirichlet``: the same patch, its streamfunction by the Dirichlet solve
  (``patch_poisson="dirichlet"``: the fine Poisson phase is the copy of ψ, the solve is in coupling);
- ``one level``: no patch (the coarse grid alone, for the ratio; wall time only).

The table gives ms/step per phase from the solvers' own timers: each level's Poisson solve,
velocity, projection, penalization, advection, diffusion (``PatchedSolver.phase_times``), the
two-level coupling (R ω_f and the box solve, or the Dirichlet solve), the transfers and the
re-placements; then the total wall time per step and its ratio to one level. Run with
``RAYON_NUM_THREADS=1`` for a one-core table.
"""

from __future__ import annotations

import argparse
import time

from usr_rs import machine
from usr_rs.fluid import FluidSolver
from usr_rs.params.hifi import TableII
from usr_rs.patched import PatchedSolver, follow_box

U = 0.2  # tow speed (m/s)
X0, Y0 = 0.6, 0.5  # the swimmer's centre (m)


def _run(kind: str, warmup: int, steps: int) -> tuple[dict[str, float], float]:
    p = TableII()
    num = p.solver_numerics()
    if kind == "one level":
        s = FluidSolver(p.nx, p.ny, p.lx, p.ly, p.nu, **num)
    else:
        box = (p.patch_x0, p.patch_x1, p.patch_y0, p.patch_y1)
        if kind.startswith("following"):
            inside = (2 * p.h, p.lx - 2 * p.h, 2 * p.h, p.ly - 2 * p.h)
            box = follow_box(X0, Y0, 0.0, p.n_links * p.half_length, domain=inside)
        method = "dirichlet" if kind.endswith("Dirichlet") else "superposition"
        s = PatchedSolver(p.nx, p.ny, p.lx, p.ly, p.nu, patch=box, ratio=2, patch_poisson=method, **num)
    n, l = p.n_links, p.half_length
    offsets = [(i - (n - 1) / 2) * 2 * l for i in range(n)]
    links = [s.add_ellipse(X0 + d, Y0, p.a, p.b, 0.0) for d in offsets]
    if kind.startswith("following"):
        s.follow()
    x = X0
    for n in range(warmup + steps):
        if n == warmup:
            if kind != "one level":
                s.reset_phase_times()
            t0 = time.perf_counter()
        s.step(1e-3)
        x += U * 1e-3
        for k, d in zip(links, offsets, strict=True):
            s.set_pose(k, x + d, Y0, 0.0, U, 0.0, 0.0)
    wall = (time.perf_counter() - t0) / steps
    phases = s.phase_times() if kind != "one level" else {}
    return {name: v / steps for name, v in phases.items()}, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--steps", type=int, default=100)
    a = ap.parse_args()
    print(f"machine: {machine.describe()}")
    kinds = ("fixed", "following", "following, Dirichlet", "one level")
    rows = {kind: _run(kind, a.warmup, a.steps) for kind in kinds}
    names = [n for n in rows["fixed"][0] if any(rows[k][0].get(n, 0.0) > 0.0 for k in kinds)]
    print(f"{'phase (ms/step)':<28}" + "".join(f"{k:>22}" for k in kinds))
    for n in names:
        print(f"{n:<28}" + "".join(f"{1e3 * rows[k][0].get(n, 0.0):>22.3f}" for k in kinds))
    print(f"{'wall per step':<28}" + "".join(f"{1e3 * rows[k][1]:>22.3f}" for k in kinds))
    one = rows["one level"][1]
    print(f"{'ratio to one level':<28}" + "".join(f"{rows[k][1] / one:>22.2f}" for k in kinds))


if __name__ == "__main__":
    main()
