"""What both typed fluid solvers (:class:`usr_rs.fluid.FluidSolver`, :class:`usr_rs.patched.
PatchedSolver`) share, written once: the checked grid and numerics (defaults and ranges read from
``vpm_core`` through ``_core.defaults()`` / ``_core.limits()``), the bodies, the free stream
evaluated at the start of every step, the steps towards a time, the fields and the forces out. The
Rust side's counterpart is ``vpm_core``'s ``Flow`` trait."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from usr_rs import _core
from usr_rs._forward import core_attr

FreeStream = tuple[float, float] | Callable[[float], tuple[float, float]]
#: A body's rigid velocity ``(vx, vy, Ω)`` (m/s, m/s, rad/s) about its centre.
Velocity = tuple[float, float, float]
#: The velocity of a body at rest.
AT_REST: Velocity = (0.0, 0.0, 0.0)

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
    def add_circle(self, x: float, y: float, r: float, velocity: Velocity = AT_REST) -> int:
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
        velocity: Velocity = AT_REST,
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


def _rigid(velocity: Velocity) -> Velocity:
    if not isinstance(velocity, (tuple, list, np.ndarray)) or len(velocity) != 3:
        raise ValueError(f"invalid velocity = {velocity!r}: allowed three finite numbers (vx, vy, omega)")
    vx, vy, om = (_finite(n, v) for n, v in zip(("vx", "vy", "omega"), velocity, strict=True))
    return vx, vy, om
