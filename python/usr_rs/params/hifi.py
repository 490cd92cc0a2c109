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

from usr_rs.params.base import override, param
from usr_rs.params.parts import (
    MAX_CELLS,
    MAX_CELLS_AXIS,
    MAX_LINKS,
    CouplingNumerics,
    CurrentParams,
    Domain,
    FluidNumerics,
    Gait,
    HifiGains,
    ModelCoefficients,
    SwimmerGeometry,
    Target,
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


# The parts are named last to first: a dataclass lists the fields of its last base first.
@dataclass(frozen=True)
class TableII(
    CouplingNumerics, FluidNumerics, Domain, Target, CurrentParams, HifiGains, Gait, ModelCoefficients,
    SwimmerGeometry,
):  # fmt: skip
    """High-fidelity parameters, defaults from Table II and Sec. VIII-A of the paper.

    Parts, in the order of the fields: :class:`~usr_rs.params.parts.SwimmerGeometry`,
    ``ModelCoefficients``, ``Gait``, ``HifiGains``, ``CurrentParams``, ``Target``, ``Domain``,
    ``FluidNumerics``, ``CouplingNumerics``, then the fields below."""

    # --- fluid numerics with other defaults than vpm_core's ---
    rho_f: float = override(FluidNumerics, "rho_f", 997.0)  # water at 25 °C (as rho_s), not the solver's 1000
    # Particle threshold of every hi-fi run so far (the former CoupledSim default), not vpm_core's
    # 1e-6: keeping it keeps the results bit for bit (docs/fluid.md: circulation is conserved for either).
    threshold: float = override(FluidNumerics, "threshold", 1e-8)
    # --- viscosity and run plan ---
    Re: float = param(100.0, "", "Reynolds number Vm·2a/ν as the paper defines it", gt=0.0)
    Vm: float = param(0.16, "m/s", "velocity scale of Re (maximal tangential velocity reference)", gt=0.0)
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
    # --- local refinement (docs/refinement.md) ---
    # On by default (docs/refinement.md): at the paper's 512×256 the links are 3.2 cells thick, and
    # only the ×2 patch (6.4 fine cells) meets the validation targets (towed link, swimmer speed).
    patch_ratio: int = param(
        2, "", "refinement patch around the swimmer: 0 off, or the ratio 2…16", ge=0, le=16, integer=True
    )
    patch_x0: float = param(0.1, "m", "refinement patch: left edge")
    patch_x1: float = param(1.6, "m", "refinement patch: right edge")
    patch_y0: float = param(0.3, "m", "refinement patch: lower edge")
    patch_y1: float = param(0.75, "m", "refinement patch: upper edge")
    patch_follow: bool = param(
        False,
        "",
        "the patch follows the swimmer (box from the swimmer, patch_x0…y1 unused; docs/moving-patch.md)",
    )

    @property
    def body_h(self) -> float:
        """Cell size of the level the bodies live on [m]: the patch's h/patch_ratio, or h."""
        return self.h / max(1, self.patch_ratio)

    @property
    def link_cells(self) -> float:
        """Cells across a link, 2b/body_h."""
        return 2.0 * self.b / self.body_h

    @property
    def nu(self) -> float:
        """Kinematic viscosity ν = Vm·2a/Re [m²/s]."""
        return self.Vm * 2.0 * self.a / self.Re

    @property
    def epsilon(self) -> float:
        """Position-point offset ε = -2(N-1)cp/(N m λ2), eq. (44), unless ``epsilon_pp`` overrides it.

        The model value decouples the sway of the control-oriented model (v̄n = vn + εr). For Table II
        it is −0.85 m, longer than the robot, and the geometry limit ky|ε| < ux − Vx then caps ky
        (``usr-rs check-gains``, row ``geom``); a shorter lever arm trades the exact decoupling of
        the model for a higher admissible ky.
        """
        return self.epsilon_pp if self.epsilon_pp is not None else self.model_epsilon

    def validate(self) -> None:
        super().validate()  # the parts' checks (Domain: square cells, grid size; ε of the model)
        nu = self.Vm * 2.0 * self.a / self.Re
        if not (math.isfinite(nu) and nu > 0.0):
            raise ValueError(
                f"Vm, a, Re must give a finite viscosity ν = Vm·2a/Re > 0, got Vm = {self.Vm!r}, "
                f"a = {self.a!r}, Re = {self.Re!r} (ν = {nu!r})"
            )
        self.check_taper(self.nx, self.ny)
        self.check_run_plan()
        self.check_patch()

    def check_patch(self) -> None:
        """A refinement patch (``patch_ratio`` ≥ 2) lies inside the domain, 2 cells from its edge."""
        if self.patch_ratio == 1:
            raise ValueError("invalid patch_ratio = 1: allowed 0 (no patch) or an integer in [2, 16]")
        if not self.patch_ratio:
            return
        m = 2.0 * self.lx / self.nx
        for name, lo, hi, v in (
            ("patch_x0", m, self.patch_x1, self.patch_x0),
            ("patch_x1", self.patch_x0, self.lx - m, self.patch_x1),
            ("patch_y0", m, self.patch_y1, self.patch_y0),
            ("patch_y1", self.patch_y0, self.ly - m, self.patch_y1),
        ):
            if not lo <= v <= hi:
                raise ValueError(f"invalid {name} = {v}: allowed [{lo:.6g}, {hi:.6g}] m (inside the domain)")

    def check_run_plan(self) -> None:
        """Refuse run plans that produce nothing or cannot finish (``ValueError`` naming the fields):
        fewer than two control periods in ``duration`` (no metrics, no figures), a control period
        shorter than one fluid step (``dt_max``: the requested fluid step would never be used),
        more than :data:`MAX_FLUID_STEPS` fluid steps, animation frames outside [control_dt, duration]
        (frames are written at most once per control period) and more than :data:`MAX_FRAMES` of them.
        """
        tol = 1.0 + 1e-9
        if 2.0 * self.control_dt > self.duration * tol:
            raise ValueError(
                f"control_dt must be <= duration/2 = {self.duration / 2:g} s (the metrics need at least two "
                f"control periods; duration = {self.duration:g} s), got {self.control_dt!r}"
            )
        why = " (each control period is at least one fluid step)"
        check_at_most("dt_max", self.dt_max, "control_dt", self.control_dt, why)
        check_step_cap("duration", self.duration, "dt_max", self.dt_max)
        if self.animation_every is not None:
            if not self.control_dt / tol <= self.animation_every <= self.duration * tol:
                raise ValueError(
                    f"animation_every must be in [control_dt, duration] = [{self.control_dt:g}, "
                    f"{self.duration:g}] s (frames are written once per control period; none after the "
                    f"end), got {self.animation_every!r}"
                )
            if self.duration / self.animation_every > MAX_FRAMES * tol:
                raise ValueError(
                    f"animation_every must be >= {self.duration / MAX_FRAMES:g} s (at most {MAX_FRAMES} "
                    f"frames over duration = {self.duration:g} s), got {self.animation_every!r}"
                )
        if self.checkpoint_every is not None and self.checkpoint_every < self.control_dt / tol:
            raise ValueError(
                f"checkpoint_every must be >= control_dt = {self.control_dt:g} s (checkpoints are written at "
                f"the end of a control period) or None, got {self.checkpoint_every!r}"
            )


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

    Vx: float = override(CurrentParams, "Vx", -0.05)
    ky: float = override(HifiGains, "ky", 0.1)
    k_R: float = override(HifiGains, "k_R", 5.0)
    K1: float = override(HifiGains, "K1", 5.0, doc="heading-rate gain K1 of (109)")
    epsilon_pp: float | None = override(
        HifiGains,
        "epsilon_pp",
        -0.2,
        doc="position-point offset ε of (44) (None: the model value −2(N−1)cp/(Nmλ2))",
    )
    xd: float = override(
        Target, "xd", 0.95, doc="target x of the position point (44): the CM settles near 1.15 m"
    )
