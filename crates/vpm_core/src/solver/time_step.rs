//! The time step of a step (Sec. VI): the adaptive `Δt = min(LCFL/‖∇u‖∞, 0.9 h²/(4ν), Δt_max)`,
//! a caller's `Δt` checked against the diffusion and Lagrangian CFL limits, or the adaptive step
//! cut by [`next_dt_to`] to land on a target time; and the budget of [`MAX_STEPS`] steps that
//! bounds every time the solver accepts.

use super::FluidSolver;
use crate::diffuse::stable_dt;
use crate::error::{check, VpmError};
use crate::landing::{next_dt_to, MAX_STEPS};

/// How a step chooses `Δt` ([`FluidSolver::begin_step`], [`FluidSolver::begin_step_to`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum DtRule {
    /// The adaptive step.
    Auto,
    /// The caller's step.
    Fixed(f64),
    /// The adaptive step cut by [`next_dt_to`] to land on this time.
    To(f64),
}

impl FluidSolver {
    /// Largest adaptive step `min(Δt_max, 0.9 h²/(4ν))` (s).
    pub fn max_auto_dt(&self) -> f64 {
        self.params
            .dt_max
            .min(0.9 * stable_dt(self.grid.h, self.params.nu))
    }

    /// Largest accepted simulation time, [`MAX_STEPS`] largest adaptive steps (s).
    pub fn max_time(&self) -> f64 {
        MAX_STEPS * self.max_auto_dt()
    }

    pub(super) fn check_time(&self, name: &'static str, t: f64) -> Result<(), VpmError> {
        let tmax = self.max_time();
        check(
            t.is_finite() && (0.0..=tmax).contains(&t),
            name,
            t,
            format!(
                "finite, >= 0 and <= {tmax:.4e} s (1e9 steps of the largest adaptive step \
                 {:.4e} s)",
                self.max_auto_dt()
            ),
        )
    }

    /// Check a target time of [`Self::advance`] (and of the coupled loops): finite, and reachable
    /// in at most [`MAX_STEPS`] adaptive steps from the current time.
    pub fn check_target(&self, t_end: f64) -> Result<(), VpmError> {
        check(t_end.is_finite(), "t_end", t_end, "finite")?;
        let dt = self.max_auto_dt();
        let n = (t_end - self.t) / dt;
        check(
            n <= MAX_STEPS,
            "t_end",
            t_end,
            format!(
                "<= t + 1e9·Δt = {:.4e} s: from t = {:.6e} s it needs at least {n:.3e} steps of \
                 at most Δt = min(dt_max, 0.9h²/(4ν)) = {dt:.4e} s",
                self.t + MAX_STEPS * dt,
                self.t
            ),
        )
    }

    /// The automatic time step for the current velocity field.
    fn auto_dt(&self, grad: f64) -> f64 {
        let p = &self.params;
        let lcfl = if grad > 0.0 {
            p.lcfl / grad
        } else {
            f64::INFINITY
        };
        lcfl.min(0.9 * stable_dt(self.grid.h, p.nu)).min(p.dt_max)
    }

    /// `Δt` of a step by `rule` for a velocity with `‖∇u‖∞ = grad`; a caller's step outside its
    /// limits is refused with the limits in the message.
    pub(super) fn step_dt(&self, rule: DtRule, grad: f64) -> Result<f64, VpmError> {
        Ok(match rule {
            DtRule::Auto => self.auto_dt(grad),
            DtRule::To(t_end) => {
                let dt_auto = self.auto_dt(grad);
                next_dt_to(dt_auto, t_end - self.t).unwrap_or(dt_auto)
            }
            DtRule::Fixed(dt) => {
                let diff = stable_dt(self.grid.h, self.params.nu);
                let cfl = if grad > 0.0 {
                    1.0 / grad
                } else {
                    f64::INFINITY
                };
                check(
                    dt.is_finite() && dt > 0.0 && dt <= diff && dt <= cfl * (1.0 + 1e-12),
                    "dt",
                    dt,
                    format!(
                        "in (0, {:.4e}] s = (0, min(h²/(4ν), 1/‖∇u‖∞)]: diffusion limit \
                         h²/(4ν) = {diff:.4e} s, Lagrangian CFL limit 1/‖∇u‖∞ = {cfl:.4e} s \
                         (‖∇u‖∞ = {grad:.4e} 1/s of the current velocity, CFL number \
                         dt·‖∇u‖∞ = {:.3e} must be <= 1; the adaptive step takes \
                         lcfl/‖∇u‖∞ = {:.4e} s)",
                        diff.min(cfl),
                        dt * grad,
                        self.params.lcfl / grad
                    ),
                )?;
                dt
            }
        })
    }
}
