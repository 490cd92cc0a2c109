//! What a body-coupling layer needs of a fluid solver (the coupled step of Algorithm 1 with the
//! bodies' motion given between its two halves): implemented by the one-level [`crate::FluidSolver`]
//! and the locally refined [`crate::PatchedSolver`] (docs/refinement.md), so that the coupling
//! (`fsi::CoupledSim`) is written once for both.

use crate::body::{Pose, Shape};
use crate::error::VpmError;
use crate::forces::BodyForces;
use crate::grid::Grid;

/// The fluid side of a coupled step: `begin_step` (Poisson (51), Δt, projection momenta (52)),
/// the caller moves the bodies with `set_pose`, `finish_step` (penalization (55),
/// advection–diffusion (56)).
pub trait Flow: Send {
    /// Simulation time (s).
    fn t(&self) -> f64;
    /// Uniform free stream `U∞` (m/s).
    fn set_free_stream(&mut self, ux: f64, uy: f64) -> Result<(), VpmError>;
    /// Add a body; returns its index.
    fn add_body(&mut self, shape: Shape, pose: Pose) -> Result<usize, VpmError>;
    /// Move body `k` to `pose` (position, angle and rigid velocity).
    fn set_pose(&mut self, k: usize, pose: Pose) -> Result<(), VpmError>;
    /// Forces on body `k` in the last step.
    fn body_forces(&self, k: usize) -> Result<BodyForces, VpmError>;
    /// First half of a step; `dt = None` is the adaptive step. Returns the step.
    fn begin_step(&mut self, dt: Option<f64>) -> Result<f64, VpmError>;
    /// First half of an adaptive step cut to land on `t_end`.
    fn begin_step_to(&mut self, t_end: f64) -> Result<f64, VpmError>;
    /// Second half of the step.
    fn finish_step(&mut self) -> Result<(), VpmError>;
    /// Whether `t_end` is a valid target (finite, within the step budget).
    fn check_target(&self, t_end: f64) -> Result<(), VpmError>;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// Δt of the last step.
    fn last_dt(&self) -> f64;
    /// The grid of the whole domain (the coarse level of a patched solver).
    fn domain_grid(&self) -> &Grid;
    /// The total vorticity on [`Flow::domain_grid`] into `out`.
    fn vorticity_into(&self, out: &mut [f64]);
    /// Replace the vorticity by a field on [`Flow::domain_grid`] and set the time `t`; on error
    /// nothing changes.
    fn set_vorticity_at(&mut self, omega: &[f64], t: f64) -> Result<(), VpmError>;
    /// The bodies' composite χ on [`Flow::domain_grid`] into `out`.
    fn chi_into(&mut self, out: &mut [f64]);
    /// Length of [`Flow::export_state`].
    fn state_len(&self) -> usize;
    /// Everything besides the vorticity of [`Flow::vorticity_into`] that the next step depends
    /// on (exact checkpoints); starts with `[t, steps, last_dt, 0]`.
    fn export_state(&self, out: &mut Vec<f64>);
    /// Inverse of [`Flow::export_state`], after [`Flow::set_vorticity_at`].
    fn import_state(&mut self, s: &[f64]) -> Result<(), VpmError>;

    /// One whole adaptive step (both halves, no body moved between them); returns Δt.
    fn step_adaptive(&mut self) -> Result<f64, VpmError> {
        let dt = self.begin_step(None)?;
        self.finish_step()?;
        Ok(dt)
    }

    /// One whole adaptive step cut to land on `t_end` (no sliver before it), on the worker pool;
    /// `Ok(None)` and no step once `t_end` is reached.
    fn step_towards(&mut self, t_end: f64) -> Result<Option<f64>, VpmError> {
        self.check_target(t_end)?;
        if crate::landing::reached(self.t(), t_end) {
            return Ok(None);
        }
        crate::par::on_worker(|| {
            let dt = self.begin_step_to(t_end)?;
            self.finish_step()?;
            Ok(Some(dt))
        })
    }

    /// Adaptive steps until `t_end` ([`Flow::step_towards`] until it is reached), all on the
    /// worker pool. Returns the number of steps taken.
    fn advance(&mut self, t_end: f64) -> Result<u64, VpmError> {
        let n0 = self.steps();
        crate::par::on_worker(|| {
            while self.step_towards(t_end)?.is_some() {}
            Ok(self.steps() - n0)
        })
    }
}

/// `impl Flow for $solver`: the methods that every solver has under the same inherent name are
/// forwarded here, once; the solver-specific ones are given as `$item`s.
macro_rules! forward_flow {
    ($solver:ty { $($item:item)* }) => {
        impl $crate::flow::Flow for $solver {
            fn t(&self) -> f64 {
                <$solver>::t(self)
            }
            fn set_free_stream(&mut self, ux: f64, uy: f64) -> Result<(), $crate::error::VpmError> {
                <$solver>::set_free_stream(self, ux, uy)
            }
            fn add_body(
                &mut self,
                shape: $crate::body::Shape,
                pose: $crate::body::Pose,
            ) -> Result<usize, $crate::error::VpmError> {
                <$solver>::add_body(self, shape, pose)
            }
            fn set_pose(&mut self, k: usize, pose: $crate::body::Pose) -> Result<(), $crate::error::VpmError> {
                <$solver>::set_pose(self, k, pose)
            }
            fn body_forces(&self, k: usize) -> Result<$crate::forces::BodyForces, $crate::error::VpmError> {
                <$solver>::body_forces(self, k)
            }
            fn begin_step(&mut self, dt: Option<f64>) -> Result<f64, $crate::error::VpmError> {
                <$solver>::begin_step(self, dt)
            }
            fn begin_step_to(&mut self, t_end: f64) -> Result<f64, $crate::error::VpmError> {
                <$solver>::begin_step_to(self, t_end)
            }
            fn finish_step(&mut self) -> Result<(), $crate::error::VpmError> {
                <$solver>::finish_step(self)
            }
            fn check_target(&self, t_end: f64) -> Result<(), $crate::error::VpmError> {
                <$solver>::check_target(self, t_end)
            }
            fn export_state(&self, out: &mut Vec<f64>) {
                <$solver>::export_state(self, out)
            }
            fn import_state(&mut self, s: &[f64]) -> Result<(), $crate::error::VpmError> {
                <$solver>::import_state(self, s)
            }
            $($item)*
        }
    };
}
pub(crate) use forward_flow;
