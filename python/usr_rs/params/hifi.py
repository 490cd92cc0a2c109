"""Table II: parameters of the high-fidelity study (VPM fluid + N-link multibody model, Sec. VI, VIII).

Decisions on the paper's gaps (docs/hifi.md, Decisions): Table II's "K1 = 100" is the heading-rate
gain of (109) (App. D's Kθ; the parameter is ``K1``, as in TableI, since it plays K1's role of (30));
links are ellipses with semi-axes a, b = 0.2a and joints c beyond each tip (half link length
l = a + c); joints are revolute here, so α and φ0,max are angles; ν = Vm·2a/Re with Vm = 0.16 m/s;
the target position is not printed: (0.3, 0.5) m for the position point (44), i.e. the CM
settles near x = 1.15 m (a target at (1.0, 0.5) would put the head outside the domain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usr_rs.params.base import Params, param
from usr_rs.params.budget import check_work_budget, swimmer_step_limits
from usr_rs.params.compose import Changed, Composite, part
from usr_rs.params.parts import (
    MAX_CELLS,
    MAX_CELLS_AXIS,
    MAX_LINKS,
    PATCH_MARGIN,
    PATCH_POISSON,
    CouplingNumerics,
    CurrentParams,
    Domain,
    FluidNumerics,
    Gait,
    HifiGains,
    LinkChain,
    ModelCoefficients,
    Refinement,
    SwimmerGeometry,
    Target,
    check_model_epsilon,
    model_epsilon,
    robot_length,
)

__all__ = ["MAX_CELLS", "MAX_CELLS_AXIS", "MAX_FLUID_STEPS", "MAX_FRAMES", "MAX_LINKS", "TableII",
           "TableIIWeakCurrent"]  # fmt: skip


def check_at_most(name: str, value: float, limit_name: str, limit: float, why: str = "") -> None:
    """``ValueError`` "<name> must be <= <limit_name> = <limit> s<why>, got <value>" unless
    ``value <= limit`` (to a relative 1e-9, the run plans' tolerance)."""
    if value > limit * (1.0 + 1e-9):
        raise ValueError(f"{name} must be <= {limit_name} = {limit:g} s{why}, got {value!r}")


def check_step_cap(duration_name: str, duration: float, dt_name: str, dt: float) -> None:
    """``ValueError`` unless ``duration`` needs at most :data:`MAX_FLUID_STEPS` fluid steps of ``dt``."""
    steps = duration / dt
    if steps > MAX_FLUID_STEPS * (1.0 + 1e-9):
        raise ValueError(
            f"{duration_name} must be <= {MAX_FLUID_STEPS * dt:g} s ({MAX_FLUID_STEPS:.0e} fluid steps "
            f"of {dt_name} = {dt:g} s, the step cap), got {duration!r} ({steps:.3g} steps)"
        )


#: Largest number of fluid steps of one run (``duration / dt_max``; ~10⁶ steps are ~1.5 h at 512×256).
MAX_FLUID_STEPS = 10**7
#: Largest number of animation frames of one run.
MAX_FRAMES = 100_000


@dataclass(frozen=True)
class Viscosity(Params):
    """ν = Vm·2a/Re as the paper defines Re (:func:`viscosity`)."""

    Re: float = param(100.0, "", "Reynolds number Vm·2a/ν as the paper defines it", gt=0.0)
    Vm: float = param(0.16, "m/s", "velocity scale of Re (maximal tangential velocity reference)", gt=0.0)


def viscosity(visc: Viscosity, swimmer: SwimmerGeometry) -> float:
    """Kinematic viscosity ν = Vm·2a/Re [m²/s]."""
    return visc.Vm * 2.0 * swimmer.a / visc.Re


@dataclass(frozen=True)
class RunPlan(Params):
    """Length of a coupled run and what it writes on the way."""

    duration: float = param(
        100.0, "s", f"simulated time (at most {MAX_FLUID_STEPS:.0e} fluid steps of dt_max)", gt=0.0
    )
    animation_every: float | None = param(
        None,
        "s",
        "interval of animation frames (None: no animation.gif; needs --out; control_dt to duration)",
        gt=0.0,
    )
    checkpoint_every: float | None = param(
        5.0, "s", "interval of checkpoints in simulated seconds (None: only at the end)", gt=0.0
    )


@dataclass(frozen=True)
class PatchBox(Params):
    """The refinement patch's rectangle [m]: :func:`check_patch` keeps it inside the domain."""

    patch_x0: float = param(0.1, "m", "refinement patch: left edge")
    patch_x1: float = param(1.6, "m", "refinement patch: right edge")
    patch_y0: float = param(0.3, "m", "refinement patch: lower edge")
    patch_y1: float = param(0.75, "m", "refinement patch: upper edge")
    patch_follow: bool = param(
        False,
        "",
        "the patch follows the swimmer (box from the swimmer, patch_x0…y1 unused; docs/moving-patch.md)",
    )
    patch_poisson: str = param(
        PATCH_POISSON[0], "", "the patch's streamfunction: superposition or dirichlet (docs/refinement.md)",
        choices=PATCH_POISSON,
    )  # fmt: skip


def check_patch(refinement: Refinement, box: PatchBox, domain: Domain) -> None:
    """A refinement patch (``patch_ratio`` ≥ 2) lies inside the domain, ``PATCH_MARGIN`` cells from
    its edge."""
    if not refinement.patch_ratio:
        return
    m = PATCH_MARGIN * domain.h
    for name, lo, hi, v in (
        ("patch_x0", m, box.patch_x1, box.patch_x0),
        ("patch_x1", box.patch_x0, domain.lx - m, box.patch_x1),
        ("patch_y0", m, box.patch_y1, box.patch_y0),
        ("patch_y1", box.patch_y0, domain.ly - m, box.patch_y1),
    ):
        if not lo <= v <= hi:
            raise ValueError(f"invalid {name} = {v}: allowed [{lo:.6g}, {hi:.6g}] m (inside the domain)")


def check_run_plan(plan: RunPlan, coupling: CouplingNumerics, numerics: FluidNumerics) -> None:
    """Refuse run plans that produce nothing or cannot finish (``ValueError`` naming the fields):
    fewer than two control periods in ``duration`` (no metrics, no figures), a control period
    shorter than one fluid step (``dt_max``: the requested fluid step would never be used),
    more than :data:`MAX_FLUID_STEPS` fluid steps, animation frames outside [control_dt, duration]
    (frames are written at most once per control period) and more than :data:`MAX_FRAMES` of them.
    """
    tol = 1.0 + 1e-9
    control_dt, duration = coupling.control_dt, plan.duration
    if 2.0 * control_dt > duration * tol:
        raise ValueError(
            f"control_dt must be <= duration/2 = {duration / 2:g} s (the metrics need at least two "
            f"control periods; duration = {duration:g} s), got {control_dt!r}"
        )
    why = " (each control period is at least one fluid step)"
    check_at_most("dt_max", numerics.dt_max, "control_dt", control_dt, why)
    check_step_cap("duration", duration, "dt_max", numerics.dt_max)
    every = plan.animation_every
    if every is not None:
        if not control_dt / tol <= every <= duration * tol:
            raise ValueError(
                f"animation_every must be in [control_dt, duration] = [{control_dt:g}, "
                f"{duration:g}] s (frames are written once per control period; none after the "
                f"end), got {every!r}"
            )
        if duration / every > MAX_FRAMES * tol:
            raise ValueError(
                f"animation_every must be >= {duration / MAX_FRAMES:g} s (at most {MAX_FRAMES} "
                f"frames over duration = {duration:g} s), got {every!r}"
            )
    if plan.checkpoint_every is not None and plan.checkpoint_every < control_dt / tol:
        raise ValueError(
            f"checkpoint_every must be >= control_dt = {control_dt:g} s (checkpoints are written at "
            f"the end of a control period) or None, got {plan.checkpoint_every!r}"
        )


@dataclass(frozen=True)
class TableII(Composite):
    """High-fidelity parameters, defaults from Table II and Sec. VIII-A of the paper.

    Parts, in the order of the fields: ``chain`` (:class:`~usr_rs.params.parts.LinkChain`),
    ``swimmer`` (``SwimmerGeometry``), ``model`` (``ModelCoefficients``), ``gait``, ``gains``
    (``HifiGains``), ``stream`` (``CurrentParams``), ``target``, ``domain``, ``numerics`` (``FluidNumerics``),
    ``coupling``, ``viscosity``, ``plan`` (:class:`RunPlan`), ``refinement`` and ``patch``
    (:class:`PatchBox`)."""

    chain: LinkChain = part(LinkChain)
    swimmer: SwimmerGeometry = part(SwimmerGeometry)
    model: ModelCoefficients = part(ModelCoefficients)
    gait: Gait = part(Gait)
    gains: HifiGains = part(HifiGains)
    stream: CurrentParams = part(CurrentParams)
    target: Target = part(Target)
    domain: Domain = part(Domain)
    # Fluid numerics with other defaults than vpm_core's: water at 25 °C (as rho_s), not the
    # solver's 1000; the particle threshold of every hi-fi run so far (the former CoupledSim
    # default), not vpm_core's 1e-6: keeping it keeps the results bit for bit (docs/fluid.md:
    # circulation is conserved for either).
    numerics: FluidNumerics = part(FluidNumerics, rho_f=997.0, threshold=1e-8)
    coupling: CouplingNumerics = part(CouplingNumerics)
    viscosity: Viscosity = part(Viscosity)
    plan: RunPlan = part(RunPlan)
    # On by default (docs/refinement.md): at the paper's 512×256 the links are 3.2 cells thick, and
    # only the ×2 patch (6.4 fine cells) meets the validation targets (towed link, swimmer speed).
    refinement: Refinement = part(Refinement)
    # The patch follows the swimmer and takes its streamfunction from the Dirichlet solve by
    # default: the swimmer's speed, the closed loop's window means, the cylinder and the link are
    # validated on them (docs/moving-patch.md, docs/refinement.md), and the step is the cheapest.
    patch: PatchBox = part(PatchBox, patch_follow=True, patch_poisson="dirichlet")

    @property
    def body_h(self) -> float:
        """Cell size of the level the bodies live on [m]: the patch's h/patch_ratio, or h."""
        return self.domain.h / max(1, self.refinement.patch_ratio)

    @property
    def link_cells(self) -> float:
        """Cells across a link, 2b/body_h."""
        return 2.0 * self.swimmer.b / self.body_h

    @property
    def nu(self) -> float:
        """Kinematic viscosity ν = Vm·2a/Re [m²/s]."""
        return viscosity(self.viscosity, self.swimmer)

    @property
    def robot_length(self) -> float:
        """Robot length L = N·2(a + c) [m] (0.66 m for Table II)."""
        return robot_length(self.chain, self.swimmer)

    @property
    def model_epsilon(self) -> float:
        """The model's position-point offset ε = -2(N-1)cp/(N m λ2) of eq. (44)."""
        return model_epsilon(self.chain, self.model)

    @property
    def epsilon(self) -> float:
        """Position-point offset ε = -2(N-1)cp/(N m λ2), eq. (44), unless ``epsilon_pp`` overrides it.

        The model value decouples the sway of the control-oriented model (v̄n = vn + εr). For Table II
        it is −0.85 m, longer than the robot, and the geometry limit ky|ε| < ux − Vx then caps ky
        (``usr-rs check-gains``, row ``geom``); a shorter lever arm trades the exact decoupling of
        the model for a higher admissible ky.
        """
        pp = self.gains.epsilon_pp
        return pp if pp is not None else self.model_epsilon

    def validate(self) -> None:
        check_model_epsilon(self.chain, self.model)
        nu = self.nu
        if not (math.isfinite(nu) and nu > 0.0):
            raise ValueError(
                f"Vm, a, Re must give a finite viscosity ν = Vm·2a/Re > 0, got Vm = {self.Vm!r}, "
                f"a = {self.a!r}, Re = {self.Re!r} (ν = {nu!r})"
            )
        self.numerics.check_taper(self.domain.nx, self.domain.ny)
        self.check_run_plan()
        check_patch(self.refinement, self.patch, self.domain)

    def check_run_plan(self) -> None:
        """:func:`check_run_plan` of these parameters, then the work budget: no more than
        :data:`MAX_FLUID_STEPS` fluid steps of the step every limit allows (CFL, diffusion, ``dt_max``;
        :mod:`usr_rs.params.budget`)."""
        check_run_plan(self.plan, self.coupling, self.numerics)
        check_work_budget(self.duration, swimmer_step_limits(self), MAX_FLUID_STEPS)


@dataclass(frozen=True)
class TableIIWeakCurrent(TableII):
    """The documented second case: a −0.05 m/s current that matches the paper's ±0.16 m/s
    forward-velocity range, with a controller tuned to the coupled model (docs/hifi.md, The two
    documented cases).

    - Position point ε = −0.2 m (``epsilon_pp``) instead of the model's −0.85 m: the geometry limit
      ky|ε| < ux − Vx (``usr-rs check-gains``, row ``geom``) with |ε| = 0.85 m caps ky at ~0.03 for
      this current (ky = 0.05 went unstable at the target); with 0.2 m, Table II's kx = 0.1 and
      ky = 0.1 give a geometry gain of 0.4. The target moves with it: xd = 0.95 m puts the CM at
      ≈ 1.15 m as before.
    - KR = 5, Kθ = 5: the heading is measured through a third-order LPF at 3 rad/s (about 1 s of
      delay, needed against the gait's oscillation of the mean link angle); Table II's KR = 200,
      Kθ = 100 saturate the turning offset on ~2° errors, and KR = 20, Kθ = 10 start a growing
      heading oscillation at ~2.9 rad/s (measured).
    """

    gains: HifiGains = part(
        HifiGains,
        ky=0.1,
        k_R=5.0,
        K1=Changed(5.0, doc="heading-rate gain K1 of (109)"),
        epsilon_pp=Changed(
            -0.2, doc="position-point offset ε of (44) (None: the model value −2(N−1)cp/(Nmλ2))"
        ),
    )
    stream: CurrentParams = part(CurrentParams, Vx=-0.05)
    target: Target = part(
        Target, xd=Changed(0.95, doc="target x of the position point (44): the CM settles near 1.15 m")
    )
