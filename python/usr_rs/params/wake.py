"""Parameters of the ``wake-station-keeping`` scenario: Table II's swimmer behind a fixed cylinder.

Geometry (the current flows toward -x, so "upstream" is larger x)::

      x = 0 (outflow)                                           x = lx (inflow side)
      |   tail ====== CM ====== head  <----- distance_D · D ----->  ( cylinder )  |
      |         station point  <-L/2->                            x_cyl         |

The robot at station lies on the wake centreline y = y_cyl, heading into the current, its head
``distance_D`` diameters behind the cylinder centre; the *station point* is where its centre of
mass (CM) then sits, x_station = x_cyl - distance_D·D - L/2. The controllers (Sec. VI-C) regulate
the position point (44) p + ε(cos η, sin η), ε = ``epsilon_pp`` = -0.2 m by default (the model's
-0.853 m lies 0.52 m behind the tail and caps ky, see TableIIWeakCurrent); its target is therefore
(x_station + ε, y_cyl), so that the CM sits on
the station point when the robot heads into the current (η = 0). Table II's target part (``xd, yd,
x0, y0, eta0_deg``) is derived here from the :class:`Station` (:func:`station_target`).

Defaults and why (docs/wake.md): D = 0.125 m ≈ L/5.3 (L = 0.66 m) and exactly 16 cells at 256×128
(32 at 512×256); distance_D = 4 (the head 4 D behind the cylinder centre, the body over 4–9.3 D,
where the Kármán street is established); Vx = -0.05 m/s (paper-hifi's, docs/hifi.md, that matches Table II's
±0.16 m/s velocity range); ν = 4e-5 m²/s (``Re`` = Vm·2a/ν = 250) so that Re_D = |Vx| D/ν = 156:
well above the shedding onset (≈ 47), inside Williamson's fit (49–180) and below the 3-D transition
(≈ 190) where a 2-D simulation stops being physical; no cross current (vy_amp = 0: the wake stays on
its centreline); the controller of ``paper-hifi-weak-current`` (kx = ky = 0.1 1/s, KR = Kθ = 5,
ε = -0.2 m: geometry gain ky|ε|/|Vx| = 0.4 near the target). Grid 512×256 (the coupling needs ≥ ~3
cells across a link) with TableII's ×2 refinement patch, here over x ∈ [0.25, 1.9] m so that it
holds the cylinder as well as the robot (bodies live on the fine level; ``validate`` checks the
cylinder against the solver's own rule, :func:`usr_rs.patched.body_inset`), and 60 s per coupled
run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usr_rs.params.base import Params, param
from usr_rs.params.compose import Changed, derived, part
from usr_rs.params.hifi import (
    MAX_FLUID_STEPS,
    PatchBox,
    RunPlan,
    TableII,
    Viscosity,
    check_at_most,
    check_step_cap,
)
from usr_rs.params.parts import CurrentParams, HifiGains, Target
from usr_rs.patched import body_inset

#: Shedding onset of a circular cylinder (Re_D ≈ 47, Provansal et al. 1987).
RE_SHEDDING_ONSET = 47.0


@dataclass(frozen=True)
class Station(Params):
    """The cylinder, the station point behind it and the start of the robot (module docstring)."""

    D: float = param(0.125, "m", "cylinder diameter (default ≈ robot length / 5.3)", gt=0.0)
    distance_D: float = param(4.0, "D", "robot's head at station behind the cylinder centre", gt=0.0)
    x_cyl: float = param(1.75, "m", "cylinder centre x (upstream: larger x)")
    y_cyl: float = param(0.5, "m", "cylinder centre y = wake centreline")
    start_dx: float = param(0.1, "m", "start of the CM this far downstream of the station point")
    start_dy: float = param(0.02, "m", "start of the CM this far beside the centreline (breaks symmetry)")
    clearance_D: float = param(0.5, "D", "least gap between the robot and the cylinder surface", ge=0.0)


@dataclass(frozen=True)
class WakeAnalysis(Params):
    """The metrics' windows, the fluid-only shedding run and how the three runs are spread."""

    tail_fraction: float = param(
        0.5, "", "fraction of each run (its end) used for the metrics", gt=0.0, le=1.0
    )
    fluid_duration: float = param(
        150.0,
        "s",
        f"duration of the fluid-only run measuring the shedding (at most {MAX_FLUID_STEPS:.0e} steps)",
        gt=0.0,
    )
    fluid_window: float = param(
        0.5, "", "fraction of the fluid-only run (its end) used for St", gt=0.0, lt=1.0
    )
    fluid_dt_max: float = param(0.02, "s", "largest time step of the fluid-only run", gt=0.0)
    kick: float = param(5.0, "s", "fluid-only run: spin the cylinder (Ω = 0.5|Vx|/D) this long", ge=0.0)
    spinup: bool = param(
        True, "", "start the wake run from the cylinder-only run's final field (established shedding)"
    )
    workers: int = param(
        2, "", "processes for the three runs (1: one after the other; at most 64)", ge=1, le=64
    )

    def validate(self) -> None:
        # fluid_duration ≥ kick is not required: the fluid-only St is then NaN with a warning (the
        # docs' smoke runs use fluid_duration=2 with the default kick)
        check_at_most("fluid_dt_max", self.fluid_dt_max, "fluid_duration", self.fluid_duration)
        check_step_cap("fluid_duration", self.fluid_duration, "fluid_dt_max", self.fluid_dt_max)


def station_target(p: WakeParams) -> Target:
    """The controller's target and the start: the position point (44) on the station point
    (x_station + ε, y_cyl), the CM ``start_dx`` downstream and ``start_dy`` beside it, heading 0."""
    s = p.station
    return Target(xd=p.x_station + p.epsilon, yd=s.y_cyl, x0=p.x_station - s.start_dx,
                  y0=s.y_cyl + s.start_dy, eta0_deg=0.0)  # fmt: skip


@dataclass(frozen=True)
class WakeParams(TableII):
    """Table II swimmer holding station in a cylinder wake (and the free-stream companion run):
    Table II's parts with other defaults (module docstring), the target derived from the
    :class:`Station`, and the :class:`WakeAnalysis`.

    (nx×ny stays Table II's 512×256: the coupling needs ≥ ~3 cells across a link, docs/coupling.md;
    256×128 is unstable. kx stays Table II's 0.1 1/s.)"""

    gains: HifiGains = part(
        HifiGains,
        ky=0.1,
        k_R=Changed(5.0, doc="attitude gain KR (Table II's 200 saturates the turning offset)"),
        K1=Changed(5.0, doc="heading-rate gain K1 of (109) (Table II: 100)"),
        epsilon_pp=Changed(-0.2, doc="position-point offset ε of (44) (None: the model value −0.853 m)"),
    )
    stream: CurrentParams = part(
        CurrentParams,
        Vx=Changed(-0.05, doc="constant current along x (< 0: flows toward -x)", lt=0.0),
        vy_amp=Changed(0.0, doc="amplitude A of Vy(t) = -A sin(ω t) (0: no cross current)"),
    )
    target: Target = derived(
        Target,
        station_target,
        xd="derived: x_station + ε (do not set; use distance_D)",
        yd="derived: y_cyl (do not set; use y_cyl)",
        x0="derived: x_station - start_dx (do not set; use start_dx)",
        y0="derived: y_cyl + start_dy (do not set; use start_dy)",
        eta0_deg="derived: 0, heading into the current",
    )
    viscosity: Viscosity = part(
        Viscosity, Re=Changed(250.0, doc="Table II's Re = Vm·2a/ν (250: ν = 4e-5 m²/s)")
    )
    plan: RunPlan = part(
        RunPlan,
        duration=Changed(
            60.0, doc="simulated time of each coupled run (at least 3 control periods: metrics)"
        ),
    )
    # The bodies of a patched run live on its fine level, the cylinder too: the patch holds both.
    patch: PatchBox = part(
        PatchBox,
        patch_x0=Changed(0.25, doc="refinement patch: left edge (robot side)"),
        patch_x1=Changed(1.9, doc="refinement patch: right edge (holds the cylinder)"),
    )
    station: Station = part(Station)
    analysis: WakeAnalysis = part(WakeAnalysis)

    # ---- derived geometry --------------------------------------------------------------------
    @property
    def x_station(self) -> float:
        """x of the station point (the CM when the head is distance_D·D behind the cylinder) [m]."""
        s = self.station
        return s.x_cyl - s.distance_D * s.D - self.robot_length / 2

    @property
    def Re_D(self) -> float:
        """Cylinder Reynolds number |Vx| D / ν."""
        return abs(self.stream.Vx) * self.station.D / self.nu

    def hifi(self) -> TableII:
        """The Table II parameters of the coupled runs (target and start from the geometry)."""
        return TableII(**{k: v for k, v in self.parts().items() if k in TableII.part_names()})

    def validate(self) -> None:
        super().validate()
        self.check_cylinder()
        self.check_station()
        if not math.isfinite(self.Re_D):
            raise ValueError(f"Re_D = |Vx| D / ν is not finite (Vx = {self.Vx}, D = {self.D}, ν = {self.nu})")
        self.check_wake_plan()

    @property
    def _margin(self) -> float:
        """The vorticity taper at the open boundaries plus a link [m]."""
        return self.taper_cells * self.h + 2 * self.b

    def check_cylinder(self) -> None:
        """The cylinder inside the domain and, with a patch, inside the patch by the solver's own
        rule (:func:`usr_rs.patched.body_inset`), before any run starts."""
        R, margin = self.D / 2, self._margin
        if not (margin + R <= self.x_cyl <= self.lx - margin - R):
            raise ValueError(
                f"x_cyl must keep the cylinder (D = {self.D:g} m) inside the domain [0, {self.lx:g}] m "
                f"({margin:.3g} m margin): allowed [{margin + R:.4g}, {self.lx - margin - R:.4g}], "
                f"got {self.x_cyl!r}"
            )
        if not (margin + R <= self.y_cyl <= self.ly - margin - R):
            raise ValueError(
                f"y_cyl must keep the cylinder inside the domain [0, {self.ly:g}] m: allowed "
                f"[{margin + R:.4g}, {self.ly - margin - R:.4g}], got {self.y_cyl!r}"
            )
        if not self.patch_ratio:
            return
        m = body_inset(R, ratio=self.patch_ratio, h_fine=self.body_h, eps_factor=self.eps_factor)
        for name, ok, need in (
            ("patch_x0", self.patch_x0 <= self.x_cyl - m, f"<= {self.x_cyl - m:.4g}"),
            ("patch_x1", self.patch_x1 >= self.x_cyl + m, f">= {self.x_cyl + m:.4g}"),
            ("patch_y0", self.patch_y0 <= self.y_cyl - m, f"<= {self.y_cyl - m:.4g}"),
            ("patch_y1", self.patch_y1 >= self.y_cyl + m, f">= {self.y_cyl + m:.4g}"),
        ):
            if not ok:
                raise ValueError(
                    f"{name} must be {need} m: the refinement patch must hold the cylinder (x_cyl = "
                    f"{self.x_cyl:g}, y_cyl = {self.y_cyl:g}, D = {self.D:g} m) with its centre "
                    f"{m:.4g} m inside its edge, got {getattr(self, name)!r} (or set patch_ratio=0)"
                )

    def check_station(self) -> None:
        """The robot at station and at its start clear of the cylinder and inside the domain."""
        R, L, c, margin = self.D / 2, self.robot_length, self.clearance_D * self.D, self._margin
        # at station the robot lies along x, head upstream: [x_station - L/2, x_station + L/2]
        head = self.x_station + L / 2
        if head > self.x_cyl - R - c:
            raise ValueError(
                f"distance_D must be >= {(R + c) / self.D:.3g} (clearance_D = {self.clearance_D:g} from the "
                f"cylinder surface; the head at station would be at {head:.3g} m), got {self.distance_D!r}"
            )
        if self.x_station - L / 2 < margin:
            dmax = (self.x_cyl - L - margin) / self.D
            raise ValueError(
                f"distance_D must be <= {dmax:.3g}: the robot's tail at station would leave the domain "
                f"(x < {margin:.3g} m), got {self.distance_D!r}"
            )
        x0, y0 = self.x_station - self.start_dx, self.y_cyl + self.start_dy
        if x0 + L / 2 > self.x_cyl - R - c:
            raise ValueError(
                f"start_dx = {self.start_dx!r} puts the robot's head at {x0 + L / 2:.3g} m, overlapping the "
                f"cylinder (surface at {self.x_cyl - R:.3g} m, clearance {c:.3g} m); increase start_dx"
            )
        if x0 - L / 2 < margin:
            raise ValueError(
                f"start_dx = {self.start_dx!r} puts the robot's tail at {x0 - L / 2:.3g} m, outside the "
                f"domain (allowed >= {margin:.3g} m)"
            )
        if not (margin <= y0 <= self.ly - margin):
            raise ValueError(
                f"start_dy = {self.start_dy!r} puts the robot outside the domain (y0 = {y0:.3g} m)"
            )

    def check_wake_plan(self) -> None:
        """Refuse run plans of the coupled runs that produce no metrics: they need at least 3 control
        periods (the fluid-only run's plan is :class:`WakeAnalysis`'s)."""
        tol = 1.0 + 1e-9
        if 3.0 * self.control_dt > self.duration * tol:
            raise ValueError(
                f"duration must be >= 3 control periods = {3 * self.control_dt:g} s (control_dt = "
                f"{self.control_dt:g} s; the run metrics need 3 samples), got {self.duration!r}"
            )
