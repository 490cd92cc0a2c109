"""The work budget of a run plan: how many fluid steps it takes, from every limit that sets the step.

The fluid step of ``vpm_core`` is ``Δt = min(lcfl/‖∇u‖∞, 0.9 h²/(4ν), dt_max)`` (Lagrangian CFL,
explicit-diffusion stability, the cap). Before a run, ‖∇u‖∞ is not known; it is estimated as the
body's velocity scale over its thickness, ``U/d`` (the shear a body of thickness ``d`` moving at
``U`` puts into the flow). A plan is refused before its first step, naming the parameter of the
binding limit, when ``duration/Δt`` exceeds the step cap. A structure with its own period (the VIV
spring) must be resolved by the step the solver takes: at least :data:`MIN_STEPS_PER_PERIOD` steps
of ``min(dt_max, 0.9 h²/(4ν))`` per natural period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Fewest fluid steps per natural period of a mounted structure (the spring's load is held over a
#: step, so a step longer than a tenth of its period no longer follows the oscillation).
MIN_STEPS_PER_PERIOD = 10
#: Coefficient of the explicit-diffusion limit Δt ≤ 0.9 h²/(4ν) (``vpm_core``'s ``stable_dt``).
VISCOUS_SAFETY = 0.9


@dataclass(frozen=True)
class StepLimit:
    """One limit on the fluid step: ``dt`` [s], the parameter that sets it, the formula, and a fix."""

    dt: float
    parameter: str
    formula: str
    remedy: str


def viscous_dt(h: float, nu: float) -> float:
    """Explicit-diffusion limit 0.9 h²/(4ν) [s] on cells of size ``h`` [m]."""
    return VISCOUS_SAFETY * h * h / (4.0 * nu) if nu > 0.0 else math.inf


def fluid_step_limits(
    *, lcfl: float, velocity: float, thickness: float, h: float, nu: float, dt_max: float,
    viscosity_name: str, thickness_name: str,
) -> list[StepLimit]:  # fmt: skip
    """The three limits of the fluid step for a body of ``thickness`` [m] moving at ``velocity``
    [m/s] on cells of size ``h`` with viscosity ``nu``; ``viscosity_name`` is the parameter that
    sets ν (``Re``, ``re``), ``thickness_name`` the body's size as the user gives it."""
    grad = velocity / thickness if thickness > 0.0 else math.inf
    return [
        StepLimit(lcfl / grad if grad > 0.0 else math.inf, "lcfl",
                  f"lcfl·{thickness_name}/U (Lagrangian CFL, U = {velocity:g} m/s over "
                  f"{thickness_name} = {thickness:g} m)", "raise lcfl"),
        StepLimit(viscous_dt(h, nu), viscosity_name,
                  f"0.9 h²/(4ν) (explicit diffusion, h = {h:g} m, ν = {nu:g} m²/s)",
                  f"raise {viscosity_name} (lower ν) or coarsen the grid"),
        StepLimit(dt_max, "dt_max", "dt_max", "raise dt_max"),
    ]  # fmt: skip


def check_work_budget(duration: float, limits: list[StepLimit], max_steps: int, *,
                      duration_name: str = "duration") -> float:  # fmt: skip
    """The fluid step of the plan (the smallest limit); ``ValueError`` naming its parameter when
    ``duration`` needs more than ``max_steps`` steps of it."""
    binding = min(limits, key=lambda lim: lim.dt)
    dt = binding.dt
    steps = duration / dt if dt > 0.0 else math.inf
    if not steps <= max_steps * (1.0 + 1e-9):
        if binding.parameter == "dt_max":
            raise ValueError(
                f"{duration_name} must be <= {max_steps * dt:g} s ({max_steps:.0e} fluid steps of dt_max = "
                f"{dt:g} s, the step cap), got {duration!r} ({steps:.3g} steps)"
            )
        raise ValueError(
            f"{binding.parameter} makes the fluid step {binding.formula} = {dt:.3g} s: {duration_name} = "
            f"{duration:g} s would take {steps:.3g} steps, more than the step cap {max_steps:.0e}; "
            f"{binding.remedy} or shorten {duration_name}"
        )
    return dt


def check_period_resolved(period: float, limits: list[StepLimit], parameter: str, formula: str) -> None:
    """``ValueError`` naming ``parameter`` unless a structure of natural ``period`` [s] spans at least
    :data:`MIN_STEPS_PER_PERIOD` of the largest step the solver takes (all limits but the CFL
    estimate, which the flow may not reach)."""
    dt = min(lim.dt for lim in limits if lim.parameter != "lcfl")
    if not period >= MIN_STEPS_PER_PERIOD * dt:
        raise ValueError(
            f"{parameter} gives a natural period {formula} = {period:.3g} s, shorter than "
            f"{MIN_STEPS_PER_PERIOD} fluid steps of {dt:g} s: the step cannot follow the oscillation; "
            f"raise {parameter} or lower dt_max"
        )


def swimmer_step_limits(p) -> list[StepLimit]:
    """The step limits of a coupled swimmer run of a :class:`~usr_rs.params.hifi.TableII`: the
    velocity scale is the larger of ``Vm`` and the current's speed, the body's thickness the links'
    2b, the cells those of the level the bodies live on (``body_h``)."""
    velocity = max(p.Vm, abs(p.Vx) + p.vy_amp)
    return fluid_step_limits(lcfl=p.lcfl, velocity=velocity, thickness=2.0 * p.b, h=p.body_h, nu=p.nu,
                             dt_max=p.dt_max, viscosity_name="Re", thickness_name="2b")  # fmt: skip
