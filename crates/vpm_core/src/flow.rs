//! What a body-coupling layer needs of a fluid solver (the coupled step of Algorithm 1 with the
//! bodies' motion given between its two halves): implemented by the one-level [`FluidSolver`]
//! and the locally refined [`crate::PatchedSolver`] (docs/refinement.md), so that the coupling
//! (`fsi::CoupledSim`) is written once for both.

use crate::body::{Pose, Shape};
use crate::error::VpmError;
use crate::solver::{BodyForces, FluidSolver};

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
    /// Move body `k` and set its rigid velocity.
    #[allow(clippy::too_many_arguments)]
    fn set_pose(
        &mut self,
        k: usize,
        x: f64,
        y: f64,
        angle: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> Result<(), VpmError>;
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
}

impl Flow for FluidSolver {
    fn t(&self) -> f64 {
        FluidSolver::t(self)
    }
    fn set_free_stream(&mut self, ux: f64, uy: f64) -> Result<(), VpmError> {
        FluidSolver::set_free_stream(self, ux, uy)
    }
    fn add_body(&mut self, shape: Shape, pose: Pose) -> Result<usize, VpmError> {
        FluidSolver::add_body(self, shape, pose)
    }
    fn set_pose(
        &mut self,
        k: usize,
        x: f64,
        y: f64,
        angle: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> Result<(), VpmError> {
        FluidSolver::set_pose(self, k, x, y, angle, vx, vy, omega)
    }
    fn body_forces(&self, k: usize) -> Result<BodyForces, VpmError> {
        FluidSolver::body_forces(self, k)
    }
    fn begin_step(&mut self, dt: Option<f64>) -> Result<f64, VpmError> {
        FluidSolver::begin_step(self, dt)
    }
    fn begin_step_to(&mut self, t_end: f64) -> Result<f64, VpmError> {
        FluidSolver::begin_step_to(self, t_end)
    }
    fn finish_step(&mut self) -> Result<(), VpmError> {
        FluidSolver::finish_step(self)
    }
    fn check_target(&self, t_end: f64) -> Result<(), VpmError> {
        FluidSolver::check_target(self, t_end)
    }
}
