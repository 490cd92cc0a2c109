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

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from usr_rs import _core
from usr_rs._forward import core_attr

if TYPE_CHECKING:
    from typing import Unpack

    from usr_rs._core import Numerics

FreeStream = tuple[float, float] | Callable[[float], tuple[float, float]]

#: The solver's numerics defaults and accepted ranges, as ``vpm_core`` owns them.
DEFAULTS = _core.defaults()
LIMITS = _core.limits()
_MIN_CELLS, _MAX_CELLS = LIMITS["nx"]


def _finite(name: str, value: float, *, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0.0):
        rng = "finite and > 0" if positive else "finite"
        raise ValueError(f"invalid {name} = {value!r}: allowed {rng}")
    return v


def _cells(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in [{_MIN_CELLS}, {_MAX_CELLS}], got {value!r}")
    if not _MIN_CELLS <= int(value) <= _MAX_CELLS:
        raise ValueError(f"invalid {name} = {value}: allowed an integer in [{_MIN_CELLS}, {_MAX_CELLS}]")
    return int(value)


def drag_lift(forces: dict[str, float], rho_f: float, u_ref: float, length: float) -> tuple[float, float]:
    """``(Cd, Cl) = 2 (Fx, Fy) / (ρ U² L)`` of the penalization force in ``forces`` (a solver's
    ``forces(body)``) for the fluid density ``rho_f``, speed ``u_ref`` and length ``length``."""
    q = 0.5 * rho_f * _finite("u_ref", u_ref, positive=True) ** 2 * _finite("length", length, positive=True)
    return forces["fx_pen"] / q, forces["fy_pen"] / q


def solver_numerics(nx: int, ny: int, **numerics: Any) -> dict[str, Any]:
    """The fluid numerics ``numerics`` checked for a grid of ``nx × ny`` cells, each missing one at
    its default (:data:`DEFAULTS`): what both solvers are given. ``TypeError`` naming an unknown
    keyword, ``ValueError`` naming the parameter and its allowed range."""
    unknown = sorted(set(numerics) - set(DEFAULTS))
    if unknown:
        raise TypeError(f"unknown fluid numerics {unknown}: allowed {sorted(DEFAULTS)}")
    n = {**DEFAULTS, **numerics}
    for name in ("dt_max", "lcfl", "lambda_f", "rho_f"):
        n[name] = _finite(name, n[name], positive=True)
    if n["lcfl"] > LIMITS["lcfl"][1]:
        raise ValueError(
            f"invalid lcfl = {n['lcfl']}: allowed ({LIMITS['lcfl'][0]:g}, {LIMITS['lcfl'][1]:g}]"
        )
    n["threshold"] = _finite("threshold", n["threshold"])
    lo, hi = LIMITS["threshold"]
    if not lo <= n["threshold"] < hi:
        raise ValueError(f"invalid threshold = {n['threshold']}: allowed [{lo:g}, {hi:g})")
    t_max, taper = min(nx, ny) // LIMITS["taper_divisor"], n["taper_cells"]
    if isinstance(taper, bool) or not isinstance(taper, (int, np.integer)) or not 0 <= taper <= t_max:
        raise ValueError(f"invalid taper_cells = {taper!r}: allowed an integer in [0, {t_max}]")
    if n["precision"] not in LIMITS["precision"]:
        allowed = " or ".join(map(repr, LIMITS["precision"]))
        raise ValueError(f"invalid precision = {n['precision']!r}: allowed {allowed}")
    n["taper_cells"] = int(taper)
    n["eps_factor"], n["surface_offset"] = float(n["eps_factor"]), float(n["surface_offset"])
    return n


class _Flow:
    """What both typed fluid solvers share (the Rust ``Flow`` surface): the checked grid, the free
    stream evaluated at the start of every step, the bodies, the steps towards a time, the fields
    and forces out. Wraps the core solver ``_core`` by composition."""

    _core: _core.FluidSolver | _core.PatchedSolver

    def _start(
        self,
        grid: tuple[Any, ...],
        origin: tuple[float, float],
        free_stream: FreeStream,
        numerics: dict[str, Any],
    ) -> tuple[tuple[int, int, float, float, float], dict[str, Any]]:
        """The checked grid ``(nx, ny, lx, ly, nu)`` and the core's keywords (origin, the free
        stream at t = 0, every numerics keyword)."""
        nx, ny, lx, ly, nu = grid
        nx, ny = _cells("nx", nx), _cells("ny", ny)
        lx, ly = _finite("lx", lx, positive=True), _finite("ly", ly, positive=True)
        if abs(lx / nx - ly / ny) > 1e-9 * lx / nx:
            raise ValueError(f"invalid ly = {ly}: allowed ly/ny == lx/nx = {lx / nx} (square cells)")
        nu = _finite("nu", nu, positive=True)
        num = solver_numerics(nx, ny, **numerics)
        self.origin = (_finite("origin[0]", origin[0]), _finite("origin[1]", origin[1]))
        self._free_stream: FreeStream = free_stream
        self.nx, self.ny, self.lx, self.ly, self.nu = nx, ny, lx, ly, nu
        self.rho_f = num["rho_f"]
        return (nx, ny, lx, ly, nu), {"origin": self.origin, "free_stream": self._stream_at(0.0), **num}

    h: float

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates (m), shape (nx,)."""
        return self.origin[0] + (np.arange(self.nx) + 0.5) * self.h

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates (m), shape (ny,)."""
        return self.origin[1] + (np.arange(self.ny) + 0.5) * self.h

    # --- bodies ---------------------------------------------------------------------------
    def add_circle(
        self, x: float, y: float, r: float, velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> int:
        """Circle of radius ``r`` (m) at ``(x, y)`` (m) with rigid velocity ``(vx, vy, Ω)``
        (m/s, m/s, rad/s). Returns the body index. ``ValueError`` if it leaves the domain (or, with
        a patch, comes closer to its edge than the clearance)."""
        return self._core.add_circle(
            _finite("x", x), _finite("y", y), _finite("r", r, positive=True), *_rigid(velocity)
        )

    def add_ellipse(
        self,
        x: float,
        y: float,
        a: float,
        b: float,
        angle: float = 0.0,
        velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> int:
        """Ellipse with semi-axes ``a`` (along its own x axis) and ``b`` (m), rotated by ``angle``
        (rad), at ``(x, y)``, rigid velocity ``(vx, vy, Ω)``. Returns the body index."""
        return self._core.add_ellipse(
            _finite("x", x), _finite("y", y), _finite("a", a, positive=True),
            _finite("b", b, positive=True), _finite("angle", angle), *_rigid(velocity),
        )  # fmt: skip

    def set_pose(self, k: int, x: float, y: float, angle: float, vx: float, vy: float, omega: float) -> None:
        """Move body ``k`` to ``(x, y, angle)`` with rigid velocity ``(vx, vy, Ω)`` (cheap; the body
        is re-rasterised at the next step). ``ValueError`` if it would leave the domain (or, with a
        patch, come closer to its edge than the clearance)."""
        self._core.set_pose(int(k), (float(x), float(y), float(angle)), (float(vx), float(vy), float(omega)))

    # --- time stepping --------------------------------------------------------------------
    def _stream_at(self, t: float) -> tuple[float, float]:
        fs = self._free_stream
        u = fs(t) if callable(fs) else fs
        try:
            ux, uy = u
        except (TypeError, ValueError):
            raise ValueError(f"free_stream must give (ux, uy), got {u!r}") from None
        return _finite("free_stream[0]", ux), _finite("free_stream[1]", uy)

    def step(self, dt: float | None = None) -> float:
        """One step of Algorithm 1 (GIL released). Returns the Δt used (s).

        ``dt=None``: adaptive Δt = min(lcfl/‖∇u‖∞, 0.9h²/(4ν), dt_max). A given ``dt`` must lie in
        ``(0, min(h²/(4ν), 1/‖∇u‖∞)]``: the explicit diffusion limit and the Lagrangian CFL limit
        Δt·‖∇u‖∞ ≤ 1 (CFL number 1, beyond which remeshed particle paths cross), with ‖∇u‖∞ the
        largest velocity gradient of the current velocity, the estimate the adaptive step uses with
        ``lcfl`` ≤ 1. Otherwise ``ValueError`` naming ``dt``, both limits and ‖∇u‖∞; the step is
        not taken.
        """
        if dt is not None:
            dt = _finite("dt", dt, positive=True)
        self._core.set_free_stream(*self._stream_at(self._core.t))
        return self._core.step(dt)

    def step_until(self, t_end: float) -> float:
        """One adaptive step towards ``t_end`` (s), cut so that the steps landing on ``t_end`` are
        even (no sliver step, whose forces would spike; the rule is ``vpm_core::next_dt_to``).
        Returns Δt, or 0.0 without stepping once ``t`` has reached ``t_end``."""
        t_end = _finite("t_end", t_end)
        self._core.set_free_stream(*self._stream_at(self._core.t))
        dt = self._core.step_to(t_end)
        return 0.0 if dt is None else dt

    def advance(self, t_end: float) -> int:
        """Step adaptively until ``t`` reaches ``t_end`` (s), landing on it without a sliver step
        (see :meth:`step_until`). Returns the number of steps. ``t_end`` must be finite and
        reachable within 1e9 adaptive steps."""
        t_end = _finite("t_end", t_end)
        if not callable(self._free_stream):
            self._core.set_free_stream(*self._stream_at(self._core.t))
            return self._core.advance(t_end)
        n = 0
        while True:  # the free stream is evaluated at the start of every step
            self._core.set_free_stream(*self._stream_at(self._core.t))
            if self._core.step_to(t_end) is None:
                return n
            n += 1

    t = core_attr[float]("Simulation time (s).")
    steps = core_attr[int]("Number of steps taken.")
    last_dt = core_attr[float]("Δt of the last step (s).")

    # --- fields and forces ----------------------------------------------------------------
    @property
    def vorticity(self) -> np.ndarray:
        """Vorticity ω (1/s), shape (ny, nx) (a copy; with a patch: the coarse level plus the
        restricted fine one)."""
        return self._core.vorticity()

    @property
    def chi(self) -> np.ndarray:
        """Composite characteristic function χ ∈ [0, 1] of all bodies, (ny, nx)."""
        return self._core.chi()

    def forces(self, body: int) -> dict[str, float]:
        """Forces on ``body`` by the fluid in the last step, per unit depth: penalization
        (eqs. 55c–d) ``fx_pen, fy_pen`` (N/m), ``m_pen`` (N·m/m, about the body centre) and
        projection (eqs. 52a–b) ``fx_proj, fy_proj, m_proj``."""
        return self._core.forces(int(body))

    def drag_lift(self, body: int, u_ref: float, length: float) -> tuple[float, float]:
        """``(Cd, Cl) = 2 (Fx, Fy) / (ρ U² L)`` from the penalization force of ``body``."""
        return drag_lift(self.forces(body), self.rho_f, u_ref, length)


def _rigid(velocity: tuple[float, float, float]) -> tuple[float, float, float]:
    vx, vy, om = (_finite(n, v) for n, v in zip(("vx", "vy", "omega"), velocity, strict=True))
    return vx, vy, om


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
        velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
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


__all__ = ["FluidSolver"]
