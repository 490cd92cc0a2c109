"""The 2-D fluid solver: vortex particle-mesh (VPM) Navier–Stokes with Brinkman penalization.

Thin typed wrapper over the Rust core (``usr_rs._core.FluidSolver``, crate ``vpm_core``), Sec. VI /
Algorithm 1 of the paper. Units are SI throughout; fields are numpy arrays of shape ``(ny, nx)``
indexed ``[j, i]`` at the cell centres ``x_i = origin[0] + (i + 1/2) h``, ``y_j = origin[1] + (j + 1/2) h``.

Example::

    from usr_rs.fluid import FluidSolver
    fs = FluidSolver(256, 128, 2.0, 1.0, nu=1e-4, free_stream=(0.1, 0.0))
    k = fs.add_circle(0.5, 0.5, 0.05)
    fs.advance(1.0)
    fs.forces(k)["fx_pen"]          # drag per unit depth (N/m)

Errors: invalid arguments raise ``ValueError`` naming the parameter and its allowed range (checked
here and again in Rust); a non-finite field raises ``RuntimeError`` naming the step and the time.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from usr_rs import _core
from usr_rs._flow import (
    AT_REST,
    DEFAULTS,
    LIMITS,
    FreeStream,
    Velocity,
    _finite,
    _Flow,
    _rigid,
    drag_lift,
    solver_numerics,
)
from usr_rs._forward import core_attr

if TYPE_CHECKING:
    from typing import Unpack

    from usr_rs._core import Numerics


class FluidSolver(_Flow):
    """VPM fluid solver on a uniform grid of ``nx × ny`` square cells covering ``lx × ly`` (m).

    Args:
        nx, ny: cells along x and y, integers in ``LIMITS["nx"]``; ``lx/nx`` must equal ``ly/ny``. A grid
            whose workspace (≈ 160 B per cell in free space) exceeds the available memory is
            refused with a ``ValueError`` stating both, before anything is allocated.
        lx, ly: domain size (m), > 0.
        nu: kinematic viscosity (m²/s), > 0.
        origin: lower-left corner of the domain (m).
        free_stream: U∞ (m/s), a constant ``(ux, uy)`` or a callable ``t -> (ux, uy)`` evaluated at
            the start of every step.
        periodic: doubly periodic domain instead of free space (tests; bodies allowed but no taper).
        numerics: the fluid numerics (``usr_rs._core.Numerics``), each defaulting to
            ``DEFAULTS[name]`` (``vpm_core`` owns the defaults and ranges):

            - ``dt_max``: largest time step (s), > 0.
            - ``lcfl``: Lagrangian CFL number, Δt·‖∇u‖∞ ≤ lcfl, in (0, 1].
            - ``lambda_f``: penalization factor λf (1/s), > 0 (eq. 55).
            - ``rho_f``: fluid density (kg/m³), > 0; scales the forces only.
            - ``threshold``: particles are created where |ω| > threshold·max|ω|, in [0, 1); weaker
              vorticity stays in place (circulation is conserved for any threshold).
            - ``taper_cells``: width (cells) of the vorticity taper at the open boundaries.
            - ``eps_factor``: mollification width ε = eps_factor·h of the body characteristic
              function χ.
            - ``surface_offset``: δ/ε in [0, 0.5]: the penalization acts on χ shrunk by δ (capped
              by the body's half-thickness), which puts the no-slip surface on the true one
              (docs/fluid.md, "Body representation").
            - ``precision``: ``"f64"`` (default) or ``"f32"``: the precision of the Poisson
              transforms (eq. 51). ``"f32"`` is opt-in: ≈ 1.6× faster transforms on the machines
              measured, at a relative error of ~1e-7 in ψ; ω, u, the particles and every force stay
              f64 (docs/fluid.md, "Single-precision Poisson").
    """

    _core: _core.FluidSolver

    def __init__(
        self,
        nx: int,
        ny: int,
        lx: float,
        ly: float,
        nu: float,
        *,
        origin: tuple[float, float] = (0.0, 0.0),
        free_stream: FreeStream = (0.0, 0.0),
        periodic: bool = False,
        **numerics: Unpack[Numerics],
    ) -> None:
        grid, kw = self._start((nx, ny, lx, ly, nu), origin, free_stream, dict(numerics))
        self._core = _core.FluidSolver(*grid, periodic=bool(periodic), **kw)

    h = core_attr[float]("Cell size (m).")
    precision = core_attr[str]('Precision of the Poisson transforms, ``"f64"`` or ``"f32"``.')
    n_bodies = core_attr[int]("Number of bodies.")

    def add_body_sdf(
        self,
        sdf: Callable[[np.ndarray, np.ndarray], np.ndarray],
        velocity: Velocity = AT_REST,
        center: tuple[float, float] | None = None,
    ) -> int:
        """Static body from a vectorised signed-distance callable ``sdf(X, Y) -> d`` (m, negative
        inside; ``X``, ``Y`` are (ny, nx) arrays of cell centres). ``velocity`` is its rigid
        velocity about ``center`` (default: the centroid of the inside cells)."""
        X, Y = np.meshgrid(self.x, self.y)
        d = np.asarray(sdf(X, Y), dtype=np.float64)
        if d.shape != X.shape:
            raise ValueError(f"sdf must return an array of shape (ny, nx) = {X.shape}, got {d.shape}")
        inside = d < 0
        if not inside.any():
            raise ValueError("sdf is non-negative everywhere: the body does not cover any cell")
        if inside[0, :].any() or inside[-1, :].any() or inside[:, 0].any() or inside[:, -1].any():
            raise ValueError("sdf body touches the domain boundary: allowed only bodies inside the domain")
        if center is None:
            center = (float(X[inside].mean()), float(Y[inside].mean()))
        return self._core.add_body_sampled(
            np.ascontiguousarray(d), _finite("center[0]", center[0]), _finite("center[1]", center[1]),
            *_rigid(velocity),
        )  # fmt: skip

    def _set_vorticity(self, omega: np.ndarray) -> None:
        w = np.ascontiguousarray(omega, dtype=np.float64)
        if w.shape != (self.ny, self.nx):
            raise ValueError(f"vorticity must have shape (ny, nx) = {(self.ny, self.nx)}, got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("vorticity must be finite everywhere")
        self._core.set_vorticity(w)

    vorticity = _Flow.vorticity.setter(_set_vorticity)

    @property
    def velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocity ``(u, v)`` (m/s) of the current vorticity plus the free stream, each (ny, nx)."""
        return self._core.velocity()

    def __repr__(self) -> str:
        return (
            f"FluidSolver({self.nx}x{self.ny}, h={self.h:.4g} m, nu={self.nu:g} m²/s, "
            f"t={self.t:.4g} s, bodies={self.n_bodies})"
        )


__all__ = [
    "AT_REST",
    "DEFAULTS",
    "LIMITS",
    "FluidSolver",
    "FreeStream",
    "Velocity",
    "drag_lift",
    "solver_numerics",
]
