"""Type stubs for the compiled extension ``usr_rs._core``."""

from typing import Any, TypedDict, Unpack

import numpy as np
import numpy.typing as npt

__version__: str

class PatchEdgeError(ValueError):
    """A body would come closer to the refinement patch's edge than its clearance."""

    body: int
    bbox: tuple[float, float, float, float]
    allowed: tuple[float, float, float, float]

class LinkOverlapError(RuntimeError):
    """Two non-adjacent links of the swimmer overlap."""

    links: tuple[int, int]
    t: float

def snake_matrices(n_links: int) -> list[tuple[str, npt.NDArray[np.float64]]]:
    """Structural matrices D, A, (DDᵀ)⁻¹, D̄, B̄, V, K for ``n_links`` links (eqs. 10, 57)."""

class _Links:
    """What holds the swimmer's links: their state in, their poses and velocities out."""

    def set_state(
        self,
        p_cm: npt.ArrayLike,
        theta: npt.ArrayLike,
        p_cm_dot: npt.ArrayLike,
        theta_dot: npt.ArrayLike,
    ) -> None: ...
    def link_poses(self) -> npt.NDArray[np.float64]: ...
    def link_velocities(self) -> npt.NDArray[np.float64]: ...

class SnakeMBS(_Links):
    """N-link snake multibody model, eqs. (57)-(62); see ``usr_rs.mbs.SnakeMBS``."""

    def __init__(
        self,
        n_links: int,
        a: float,
        b: float,
        c: float,
        rho_s: float,
        *,
        added_mass: float = 0.0,
        added_inertia: float = 0.0,
        added_mass_correction: bool = False,
        integrator: str = "rk4",
    ) -> None: ...
    @property
    def n_links(self) -> int: ...
    @property
    def mass(self) -> float: ...
    @property
    def inertia(self) -> float: ...
    @property
    def half_length(self) -> float: ...
    @property
    def time(self) -> float: ...
    @property
    def state(self) -> dict[str, npt.NDArray[np.float64]]: ...
    def generalized_coordinates(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def step(
        self,
        dt: float,
        joint_torques: npt.ArrayLike,
        link_forces: npt.ArrayLike | None = None,
        link_torques: npt.ArrayLike | None = None,
        n_sub: int = 1,
    ) -> tuple[float, float]: ...
    def kinetic_energy(self) -> float: ...
    def linear_momentum(self) -> npt.NDArray[np.float64]: ...
    def angular_momentum(self) -> float: ...
    def joint_angles(self) -> npt.NDArray[np.float64]: ...
    def joint_velocities(self) -> npt.NDArray[np.float64]: ...
    def joint_power(self, joint_torques: npt.ArrayLike) -> float: ...
    def heading(self) -> float: ...

class Numerics(TypedDict, total=False):
    """The fluid numerics both solvers take, ``defaults()`` their defaults (``vpm_core``)."""

    dt_max: float
    lcfl: float
    lambda_f: float
    rho_f: float
    threshold: float
    taper_cells: int
    eps_factor: float
    surface_offset: float
    precision: str

class _Where(TypedDict, total=False):
    """Where the flow is: the domain's lower-left ``origin`` and its free stream."""

    origin: tuple[float, float]
    free_stream: tuple[float, float]

class _Placed(_Where, Numerics, total=False):
    """The keywords both fluid solvers take after their own."""

def defaults() -> dict[str, float | int | str]:
    """The fluid numerics defaults, ``name -> value`` (``vpm_core::Params::DEFAULT``)."""

def limits() -> dict[str, Any]:
    """Accepted ranges ``name -> (lo, hi)`` and caps ``name -> value`` (owned by the crates)."""

class _Clock:
    """What every solver and coupled simulation has: its clock and the fields out."""

    @property
    def t(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def last_dt(self) -> float: ...
    def vorticity(self) -> npt.NDArray[np.float64]: ...
    def chi(self) -> npt.NDArray[np.float64]: ...

class _Fluid(_Clock):
    """What both fluid solvers share (one binding surface in ``usr_py/src/solver_surface.rs``)."""

    def add_circle(
        self, x: float, y: float, r: float, vx: float = ..., vy: float = ..., omega: float = ...
    ) -> int: ...
    def add_ellipse(
        self,
        x: float,
        y: float,
        a: float,
        b: float,
        angle: float = ...,
        vx: float = ...,
        vy: float = ...,
        omega: float = ...,
    ) -> int: ...
    def set_pose(
        self, k: int, pose: tuple[float, float, float], velocity: tuple[float, float, float]
    ) -> None:
        """Body ``k`` to ``pose = (x, y, angle)`` with rigid ``velocity = (vx, vy, omega)``."""
    def set_free_stream(self, ux: float, uy: float) -> None: ...
    def step(self, dt: float | None = None) -> float:
        """One step; a given ``dt`` must be in ``(0, min(h²/(4ν), 1/‖∇u‖∞)]``."""
    def begin_step(self, dt: float | None = None) -> float: ...
    def begin_step_to(self, t_end: float) -> float:
        """Steps 1–2 with the adaptive Δt cut by ``next_dt_to`` to land on ``t_end`` (> t)."""
    def finish_step(self) -> None: ...
    def step_to(self, t_end: float) -> float | None:
        """One step towards ``t_end`` (no sliver); ``None`` and no step once it is reached."""
    def advance(self, t_end: float) -> int:
        """Adaptive steps up to ``t_end``; Ctrl-C raises ``KeyboardInterrupt`` between chunks."""
    def forces(self, k: int) -> dict[str, float]: ...

class FluidSolver(_Fluid):
    """2-D VPM Navier–Stokes solver with Brinkman penalization (crate ``vpm_core``, Algorithm 1).

    Fields are (ny, nx) float64 arrays at cell centres. Use :class:`usr_rs.fluid.FluidSolver`.
    """

    def __init__(
        self,
        nx: int,
        ny: int,
        lx: float,
        ly: float,
        nu: float,
        *,
        periodic: bool = False,
        **numerics: Unpack[_Placed],
    ) -> None: ...
    def add_body_sampled(
        self,
        d: npt.ArrayLike,
        x: float,
        y: float,
        vx: float = ...,
        vy: float = ...,
        omega: float = ...,
    ) -> int: ...
    def set_t(self, t: float) -> None: ...
    @property
    def h(self) -> float: ...
    @property
    def precision(self) -> str: ...
    @property
    def n_bodies(self) -> int: ...
    @property
    def omega_max(self) -> float: ...
    def set_vorticity(self, omega: npt.ArrayLike) -> None:
        """Shape exactly (ny, nx), finite values."""
    def velocity(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

def patch_body_inset(r: float, ratio: int, h_fine: float, eps_factor: float) -> float:
    """Distance (m) from a refinement patch's edge that the centre of a body of bounding radius
    ``r`` must keep (the rule ``PatchedSolver.add_*`` / ``set_pose`` enforce)."""

class PatchedSolver(_Fluid):
    """Two-level VPM solver (crate ``vpm_core``, docs/refinement.md): the coarse grid ``nx × ny``
    on the whole domain and a patch over coarse cells ``cells`` … ``cells + size`` refined
    ``ratio`` times, coupled by superposition. Use :class:`usr_rs.patched.PatchedSolver`."""

    def __init__(
        self,
        nx: int,
        ny: int,
        lx: float,
        ly: float,
        nu: float,
        *,
        cells: tuple[int, int],
        size: tuple[int, int],
        ratio: int,
        **numerics: Unpack[_Placed],
    ) -> None: ...
    @property
    def coarse_grid(self) -> tuple[int, int, float]: ...
    @property
    def fine_grid(self) -> tuple[int, int, float, float, float]: ...
    @property
    def ratio(self) -> int: ...
    @property
    def body_clearance(self) -> int: ...
    def follow(self, trigger: float) -> None: ...
    def phase_times(self) -> dict[str, float]: ...
    def reset_phase_times(self) -> None: ...
    @property
    def shifts(self) -> int: ...
    @property
    def patch_poisson(self) -> str: ...
    def set_patch_poisson(self, patch_poisson: str) -> None: ...
    def circulation(self) -> float: ...
    def fine_vorticity(self) -> npt.NDArray[np.float64]: ...

class MountedBody(TypedDict, total=False):
    """The shape and start of an elastically mounted body: a circle (``r``) or an ellipse (``a``,
    ``b``) rotated by ``angle`` (0), displaced by ``offset`` (0, 0, 0) from its anchor and moving
    with ``velocity`` (0, 0, 0)."""

    r: float | None
    a: float | None
    b: float | None
    angle: float
    offset: tuple[float, float, float]
    velocity: tuple[float, float, float]

class _Coupled(_Clock):
    """What both coupled solvers share besides the clock: the fields in and the saved state."""

    def set_vorticity(self, omega: npt.ArrayLike, t: float) -> None:
        """Shape exactly (ny, nx), finite; ``t`` finite, >= 0. Nothing changes on error."""
    def grid(self) -> tuple[int, int, float, float, float]: ...
    def export_state(self) -> npt.NDArray[np.float64]: ...
    def import_state(self, s: npt.ArrayLike) -> None:
        """Validated: length, finite, ``t`` equal to the fluid time (and the MBS clock in [0, t])."""

class CoupledSim(_Coupled, _Links):
    """VPM fluid + N-link snake stepped together in Rust (Algorithm 1; crates/fsi).

    Use :class:`usr_rs.coupled.CoupledSim` (``from_params`` builds one from a TableII).
    """

    def __init__(
        self,
        fluid: FluidSolver | PatchedSolver,
        snake: SnakeMBS,
        *,
        vx: float = 0.0,
        vy_amp: float = 0.0,
        vy_freq: float = 0.0,
        n_sub: int = 1,
    ) -> None:
        """Exactly what ``fsi::CoupledSim::new`` takes: the ``fluid`` (its numerics and fixed bodies,
        e.g. obstacles, added first) and the ``snake`` (added mass, initial state), both moved in
        (using them afterwards raises ``ValueError``), and the current
        ``U∞(t) = (vx, -vy_amp sin(vy_freq t))``; ``n_sub`` MBS sub-steps per fluid step."""
    def free_stream(self, t: float) -> tuple[float, float]:
        """The current's ``U∞(t) = (ux, uy)``, the fluid's free stream for a step starting at ``t``."""
    def state(self) -> tuple[npt.NDArray[np.float64], ...]: ...
    def step(self, u: npt.ArrayLike, dt: float | None = None) -> float: ...
    def advance(self, t_end: float, u: npt.ArrayLike) -> int: ...
    def set_joint_pd(self, m: float, k_phi1: float, k_phi2: float, u_max: float) -> None: ...
    def set_joint_reference(
        self,
        phi_d: npt.ArrayLike,
        phi_d_dot: npt.ArrayLike,
        phi_d_ddot: npt.ArrayLike,
    ) -> None: ...
    def advance_pd(self, t_end: float) -> int: ...
    def last_torques(self) -> npt.NDArray[np.float64]: ...
    def loads(self) -> npt.NDArray[np.float64]: ...
    def body_force(self, k: int) -> npt.NDArray[np.float64]: ...
    def add_spring_body(
        self,
        mount: SpringMount,
        x: float,
        y: float,
        **shape: Unpack[MountedBody],
    ) -> int:
        """An elastically mounted body coupled with the links (see ``SpringSim.add_body``)."""
    def spring_body(self, k: int) -> dict[str, object]: ...
    def total_work(self) -> tuple[float, float]: ...
    def restore_state(
        self,
        state: tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike],
        solver_state: npt.ArrayLike,
    ) -> None:
        """``set_state(*state)`` and ``import_state(solver_state)`` of one checkpoint, after
        ``set_vorticity``; a following patch goes back where the checkpoint left it before the links
        are posed in it."""

def potential_added_mass(
    rho_f: float, *, r: float | None = None, a: float | None = None, b: float | None = None
) -> tuple[float, float, float]:
    """Potential-flow added mass (m_a,x, m_a,y, J_a) of a circle (r) or ellipse (a, b)."""

class SpringMount:
    """Mass, inertia, spring-damper per degree of freedom (x, y, θ) and added-mass correction of an
    elastically mounted rigid body (per unit depth); see ``usr_rs.spring``."""

    def __init__(
        self,
        mass: float,
        inertia: float,
        *,
        stiffness: tuple[float, float, float] = (0.0, 0.0, 0.0),
        damping: tuple[float, float, float] = (0.0, 0.0, 0.0),
        free: tuple[bool, bool, bool] = (True, True, True),
        added_mass: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """``mass``, ``inertia`` > 0; stiffness, damping, added_mass >= 0 (ValueError naming the field)."""
    def natural_frequency(self, dof: int) -> float:
        """``sqrt(k/m)/2π`` (Hz) in vacuum of dof 0 (x), 1 (y) or 2 (θ)."""
    @property
    def mass(self) -> float: ...
    @property
    def inertia(self) -> float: ...
    @property
    def stiffness(self) -> tuple[float, float, float]: ...
    @property
    def damping(self) -> tuple[float, float, float]: ...
    @property
    def free(self) -> tuple[bool, bool, bool]: ...
    @property
    def added_mass(self) -> tuple[float, float, float]: ...

class SpringSim(_Coupled):
    """VPM fluid + elastically mounted rigid bodies stepped together in Rust (no snake; crates/fsi).

    Use :class:`usr_rs.spring.SpringSim`.
    """

    def __init__(
        self, fluid: FluidSolver, *, vx: float = 0.0, vy_amp: float = 0.0, vy_freq: float = 0.0
    ) -> None:
        """The ``fluid`` (moved in) and the current ``U∞(t) = (vx, -vy_amp sin(vy_freq t))``."""
    def add_body(
        self,
        mount: SpringMount,
        x: float,
        y: float,
        **shape: Unpack[MountedBody],
    ) -> int:
        """A circle (``r``) or ellipse (``a``, ``b``) on ``mount`` anchored at (x, y, angle)."""
    @property
    def n_bodies(self) -> int: ...
    def body(self, k: int) -> dict[str, object]:
        """Keys x, y, theta, vx, vy, omega, anchor, force (Fx, Fy, M of the last step), energy."""
    def step(self, dt: float | None = None) -> float: ...
    def step_to(self, t_end: float) -> float:
        """One adaptive step towards ``t_end``, the last ones cut to land on it; returns Δt."""
    def advance(self, t_end: float) -> int: ...
