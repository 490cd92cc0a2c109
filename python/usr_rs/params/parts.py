"""Parts of the parameter sets: small frozen dataclasses that each declare their fields once.

The scenario parameter classes (:class:`~usr_rs.params.hifi.TableII`,
:class:`~usr_rs.params.wake.WakeParams`, :class:`~usr_rs.scenarios.cylinder.CylinderParams`,
:class:`~usr_rs.params.ideal.TableI`) hold parts (:mod:`usr_rs.params.compose`): ``p.numerics``
is a :class:`FluidNumerics`, ``p.chain`` a :class:`LinkChain`. The flat names stay the interface
(``TableII(ky=0.2)``, ``p.ky``, ``--set ky=0.2``, the JSON files); a class that wants another
default for a part's field says so where it declares the part. Each part checks its own fields
(and its ``validate`` what they imply together); quantities of two parts are functions of both
(:func:`robot_length`, :func:`model_epsilon`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import ClassVar

from usr_rs import _core
from usr_rs.current import SinusoidalCurrent
from usr_rs.params.base import Params, param

#: The solver's numerics defaults and accepted ranges and caps, owned by the Rust crates.
_D = _core.defaults()
_L = _core.limits()
#: Largest number of links (the MBS builds dense N×N matrices).
MAX_LINKS = _L["n_links"][1]
#: Largest number of grid cells along one axis, and in the grid (~1 GB per float64 field).
MAX_CELLS_AXIS = _L["nx"][1]
MAX_CELLS = _L["grid_cells"]
#: Most MBS sub-steps per fluid step.
MAX_SUBSTEPS = _L["n_sub"][1]
#: Accepted refinement ratios h_coarse / h_fine, the coarse cells a patch keeps from the
#: domain's edge, and the patch Poisson methods (the default first).
PATCH_RATIO = _L["patch_ratio"]
PATCH_MARGIN = _L["patch_margin"]
PATCH_POISSON = _L["patch_poisson"]


@dataclass(frozen=True)
class LinkChain(Params):
    """The number of links, shared by the swimmer's geometry and the model's coefficients."""

    n_links: int = param(
        8,
        "",
        f"number of links N (at most {MAX_LINKS}: the MBS builds dense N×N matrices)",
        ge=_L["n_links"][0],
        le=MAX_LINKS,
    )


@dataclass(frozen=True)
class SwimmerGeometry(Params):
    """The multibody swimmer's links: ellipses with joints c beyond each tip (their number is the
    :class:`LinkChain`'s)."""

    a: float = param(0.03125, "m", "ellipse semi-major axis a", gt=0.0)
    b_ratio: float = param(0.2, "", "semi-minor axis as a fraction of a (b = b_ratio·a)", gt=0.0, le=1.0)
    c: float = param(0.01, "m", "distance from the ellipse tip to the joint", ge=0.0)
    rho_s: float = param(997.0, "kg/m²", "solid density (per unit depth)", gt=0.0)

    @property
    def b(self) -> float:
        """Semi-minor axis b = b_ratio·a [m]."""
        return self.b_ratio * self.a

    @property
    def half_length(self) -> float:
        """Half link length l = a + c [m] (joints sit c beyond each tip)."""
        return self.a + self.c


def robot_length(chain: LinkChain, swimmer: SwimmerGeometry) -> float:
    """Robot length L = N·2(a + c) [m] (0.66 m for Table II)."""
    return chain.n_links * 2.0 * swimmer.half_length


@dataclass(frozen=True)
class ModelCoefficients(Params):
    """Coefficients of the control-oriented model (eq. 10) of a :class:`LinkChain`; Table II's
    values (the controllers')."""

    m: float = param(0.61, "kg", "link mass used by the controllers", gt=0.0)
    ct: float = param(4.45, "kg/s", "tangential drag coefficient", gt=0.0)
    cn: float = param(17.3, "kg/s", "normal drag coefficient", gt=0.0)
    cp: float = param(35.7, "kg/s", "propulsion coefficient", gt=0.0)
    lambda1: float = param(6.0, "1/s", "yaw damping coefficient λ1", gt=0.0)
    lambda2: float = param(120.0, "1/(m s)", "yaw propulsion coefficient λ2", gt=0.0)


def model_epsilon(chain: LinkChain, model: ModelCoefficients) -> float:
    """Position-point offset ε = -2(N-1)cp/(N m λ2) of eq. (44)."""
    n = chain.n_links
    den = n * model.m * model.lambda2
    return -2.0 * (n - 1) * model.cp / den if den > 0.0 else -math.inf


def check_model_epsilon(chain: LinkChain, model: ModelCoefficients) -> None:
    """``ValueError`` unless the model's ε of eq. (44) is finite."""
    if not math.isfinite(model_epsilon(chain, model)):
        raise ValueError(
            f"n_links, cp, m, lambda2 must give a finite ε = -2(N-1)cp/(N m λ2), got cp = {model.cp!r}, "
            f"m = {model.m!r}, lambda2 = {model.lambda2!r}"
        )


@dataclass(frozen=True)
class Gait(Params):
    """Lateral-undulation gait of revolute joints (α and φ0,max are angles)."""

    alpha_deg: float = param(40.0, "deg", "gait amplitude α (revolute joints)", gt=0.0, lt=90.0)
    gamma1: float = param(1.0, "", "joint amplitude scaling γ1(i)", gt=0.0)
    delta_deg: float = param(60.0, "deg", "phase shift δ between joints", gt=0.0, lt=180.0)
    phi0_max_deg: float = param(20.0, "deg", "turning offset bound φ0,max", gt=0.0, lt=90.0)


@dataclass(frozen=True)
class HifiGains(Params):
    """Gains and filters of the high-fidelity controllers (Table II, App. D)."""

    renamed: ClassVar[Mapping[str, str]] = {"K_theta": "K1", "lpf_omega": "filter_omega"}  # until 0.2

    # Table II prints Kφ1 = Kφ2 = 2 with the joint law scaled by m = 0.61 kg. In the multibody model
    # the link inertias are ~1e-3 kg·m²/m, so that law has a 1 rad/s slow joint pole and cannot
    # track a 1 Hz gait (measured joint error > 1 rad). Re-tuned (ω_n = 50 rad/s, ζ = 1) with the
    # law scaled by a joint inertia; set joint_scale=0.61, k_phi1=2, k_phi2=2 for the printed law.
    k_phi1: float = param(100.0, "1/s", "joint gain Kφ,1 (Table II prints 2; see comment)", gt=0.0)
    k_phi2: float = param(2500.0, "1/s²", "joint gain Kφ,2 (Table II prints 2; see comment)", gt=0.0)
    joint_scale: float = param(
        0.005, "kg·m²/m", "scale of the joint law u = s (DDᵀ)⁻¹ ū in place of m (Table II: m)", gt=0.0
    )
    u_max: float = param(100.0, "N·m/m", "joint torque saturation", gt=0.0)
    k_lambda1: float = param(1000.0, "1/s", "velocity gain Kλ,1", gt=0.0)
    k_lambda2: float = param(2000.0, "1/s", "velocity gain Kλ,2", gt=0.0)
    k_i: float = param(200.0, "1/s²", "velocity-loop integral gain (VI-C (ii); not printed)", ge=0.0)
    k_R: float = param(200.0, "1/s²", "attitude gain KR", gt=0.0)
    K1: float = param(
        100.0, "1/s", "heading-rate gain K1 of (109), on r - r̂d (the role of K1 in (30)); App. D's Kθ", gt=0.0
    )
    turn_gain: float = param(
        1.0,
        "",
        "scale of the turning command (109); the MBS turns ~10x slower per radian than λ2 implies",
        gt=0.0,
    )
    kx: float = param(0.1, "1/s", "guidance gain along x: ux = -kx ex", gt=0.0)
    ky: float = param(0.2, "1/s", "guidance gain along y: uy = -ky ey", gt=0.0)
    vd_max: float | None = param(0.16, "m/s", "saturation of Vd for far targets (None: off)", gt=0.0)
    vd_knee: float = param(
        0.5, "", "Vd is left unchanged below vd_knee·vd_max (no position bias; 0: vd_max·tanh(Vd/vd_max))",
        ge=0.0, lt=1.0,
    )  # fmt: skip
    epsilon_pp: float | None = param(
        None,
        "m",
        "position-point offset ε of (44) used by the guidance (None: the model value −2(N−1)cp/(Nmλ2))",
        lt=0.0,
    )
    lam_dot_max: float = param(
        4.0 * math.pi, "rad/s", "upper bound of the gait frequency λ̇ (physical actuator limit)", gt=0.0
    )
    meas_omega: float = param(
        3.0,
        "rad/s",
        "bandwidth of the third-order LPFs on the measured CM velocity and mean link rate",
        gt=0.0,
    )
    filter_omega: float = param(
        10.0, "rad/s", "bandwidth of the third-order LPF giving ĝ2 and derivatives", gt=0.0
    )


@dataclass(frozen=True)
class CurrentParams(Params):
    """The current V = (Vx, Vy(t)), Vy(t) = -A sin(ω t) (``usr_rs.current.SinusoidalCurrent``)."""

    Vx: float = param(-0.5, "m/s", "constant current along x")
    vy_amp: float = param(0.01, "m/s", "amplitude A of Vy(t) = -A sin(ω t)", ge=0.0)
    vy_freq: float = param(0.1, "rad/s", "angular frequency ω of Vy(t)", ge=0.0)

    def current(self) -> SinusoidalCurrent:
        """The current U∞(t) = (Vx, −A sin ωt) these parameters describe: the one object the
        controllers and the coupled solver's fluid are given."""
        return SinusoidalCurrent(self.Vx, self.vy_amp, self.vy_freq)


@dataclass(frozen=True)
class Target(Params):
    """Target of the position control and the start of the CM."""

    # The target is for the position point (44), |ε| = 0.85 m behind the CM for Table II: a target
    # xd = 1.0 would put the CM at 1.85 m and the head outside the 2 m domain (docs/hifi.md, item 6).
    xd: float = param(0.3, "m", "target x of the position point (44) (not printed in the paper)")
    yd: float = param(0.5, "m", "target y (not printed in the paper)")
    x0: float = param(0.50, "m", "initial x of the CM")
    y0: float = param(0.525, "m", "initial y of the CM")
    eta0_deg: float = param(0.0, "deg", "initial heading", gt=-180.0, lt=180.0)

    @property
    def eta0(self) -> float:
        """Initial heading in radians."""
        return math.radians(self.eta0_deg)


@dataclass(frozen=True)
class Domain(Params):
    """The fluid's rectangular grid of square cells."""

    nx: int = param(512, "", f"grid cells along x (16 to {MAX_CELLS_AXIS})", ge=16, le=MAX_CELLS_AXIS)
    ny: int = param(256, "", f"grid cells along y (16 to {MAX_CELLS_AXIS})", ge=16, le=MAX_CELLS_AXIS)
    lx: float = param(2.0, "m", "domain length along x", gt=0.0)
    ly: float = param(1.0, "m", "domain length along y", gt=0.0)

    @property
    def h(self) -> float:
        """Grid spacing [m] (square cells are required)."""
        return self.lx / self.nx

    def validate(self) -> None:
        super().validate()
        if not math.isclose(self.lx / self.nx, self.ly / self.ny, rel_tol=1e-9):
            raise ValueError(
                "grid cells must be square: "
                f"lx/nx = {self.lx / self.nx:g} m but ly/ny = {self.ly / self.ny:g} m"
            )
        if self.nx * self.ny > MAX_CELLS:
            raise ValueError(
                f"nx·ny must be <= {MAX_CELLS} cells (~1 GB per field), got nx = {self.nx}, ny = {self.ny}"
            )


@dataclass(frozen=True)
class FluidNumerics(Params):
    """Numerics of the VPM solver, field for field ``vpm_core::Params`` but ν (derived by each
    scenario) and the boundary; the defaults are ``vpm_core::Params::new``'s (and
    ``usr_rs.fluid.FluidSolver``'s)."""

    lcfl: float = param(_D["lcfl"], "", "Lagrangian CFL number", gt=_L["lcfl"][0], le=_L["lcfl"][1])
    dt_max: float = param(_D["dt_max"], "s", "maximal time step Δt_max", gt=0.0)
    lambda_f: float = param(_D["lambda_f"], "1/s", "penalization factor λf", gt=0.0)
    rho_f: float = param(_D["rho_f"], "kg/m²", "fluid density (per unit depth)", gt=0.0)
    threshold: float = param(
        _D["threshold"],
        "",
        "particles are created where |ω| > threshold·max|ω| (weaker vorticity stays)",
        ge=_L["threshold"][0],
        lt=_L["threshold"][1],
    )
    taper_cells: int = param(
        _D["taper_cells"], "", "width of the vorticity taper at the open boundaries (at most min(nx, ny)/4)",
        ge=_L["taper_cells"][0], le=_L["taper_cells"][1],
    )  # fmt: skip
    eps_factor: float = param(
        _D["eps_factor"], "", "mollification width ε/h of the bodies' characteristic function",
        ge=_L["eps_factor"][0], le=_L["eps_factor"][1],
    )  # fmt: skip
    surface_offset: float = param(
        _D["surface_offset"], "",
        "offset δ/ε of the penalization mask inside the body surface (docs/fluid.md)",
        ge=_L["surface_offset"][0], le=_L["surface_offset"][1],
    )  # fmt: skip
    precision: str = param(
        _D["precision"], "", "precision of the Poisson transforms (eq. 51); f32 is opt-in (docs/fluid.md)",
        choices=_L["precision"],
    )  # fmt: skip

    def solver_numerics(self) -> dict[str, float | int | str]:
        """The keyword arguments of ``FluidSolver`` these numerics set, by field name (the one
        place where the table becomes solver arguments)."""
        return {f.name: getattr(self, f.name) for f in fields(FluidNumerics)}

    def check_body_flow(self, nx: float, ny: float, duration: float, d: float, u: float) -> None:
        """The checks a body-in-a-stream scenario needs before it allocates: its grid of
        ``nx × ny`` cells (length·d_over_h × width·d_over_h) within the solver's limits, and
        ``duration`` within 1e7 steps of at most min(dt_max, lcfl·d/u). ``ValueError`` naming
        the parameters and the limit otherwise. The taper is checked by :meth:`check_taper`."""
        if not (nx <= MAX_CELLS_AXIS and ny <= MAX_CELLS_AXIS and nx * ny <= MAX_CELLS):
            raise ValueError(
                f"length·d_over_h × width·d_over_h = {nx:.6g}×{ny:.6g} cells exceeds the solver's limit "
                f"({MAX_CELLS_AXIS} per axis, {MAX_CELLS} cells): reduce length, width or d_over_h"
            )
        dt_min = min(self.dt_max, self.lcfl * d / u)
        if not duration <= 1e7 * dt_min:
            raise ValueError(
                f"duration = {duration:g} s needs more than 1e7 steps of at most "
                f"min(dt_max, lcfl·d/u) = {dt_min:g} s: shorten duration, raise dt_max or d"
            )

    def check_taper(self, nx: int, ny: int) -> None:
        """Refuse a taper wider than a quarter of the grid of ``nx × ny`` cells (as vpm_core does)."""
        d = _L["taper_divisor"]
        if self.taper_cells > min(nx, ny) // d:
            raise ValueError(
                f"taper_cells must be <= min(nx, ny)/{d} = {min(nx, ny) // d} for the {nx}×{ny} grid, "
                f"got {self.taper_cells!r}"
            )


@dataclass(frozen=True)
class CouplingNumerics(Params):
    """The partitioned fluid–multibody coupling and the control period."""

    added_mass: float = param(
        2.0, "kg/m", "added-mass estimate per link for the partitioned-coupling correction", ge=0.0
    )
    n_sub: int = param(
        10,
        "",
        f"MBS sub-steps per fluid step (joint loop closed per sub-step; at most {MAX_SUBSTEPS})",
        ge=_L["n_sub"][0],
        le=MAX_SUBSTEPS,
    )
    control_dt: float = param(
        0.01, "s", "control period of the outer (Python) loops (at most duration/2, at least dt_max)", gt=0.0
    )


@dataclass(frozen=True)
class Refinement(Params):
    """Local refinement (docs/refinement.md): a fine patch of ``patch_ratio`` cells per coarse cell."""

    patch_ratio: int = param(
        2,
        "",
        f"refinement patch around the swimmer: 0 off, or the ratio {PATCH_RATIO[0]}…{PATCH_RATIO[1]}",
        ge=0,
        le=PATCH_RATIO[1],
        integer=True,
    )

    def validate(self) -> None:
        if 0 < self.patch_ratio < PATCH_RATIO[0]:
            lo, hi = PATCH_RATIO
            raise ValueError(
                f"invalid patch_ratio = {self.patch_ratio}: allowed 0 (no patch) or an integer in "
                f"[{lo}, {hi}]"
            )
