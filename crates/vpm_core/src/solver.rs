//! The VPM time step of Algorithm 1 and the solver that owns all state.
//!
//! One step, in the order of Algorithm 1 (split in two halves so that a coupled multibody
//! solver can run in between, exactly where the paper puts it):
//!
//! [`FluidSolver::begin_step`]
//! 1. Poisson `−∇²ψ = ω` and `u = ∇×ψ + U∞(t)` (eq. 51).
//!    Time step `Δt = min(LCFL/‖∇u‖∞, 0.9 h²/(4ν), Δt_max)`, or the caller's fixed `Δt`
//!    (accepted up to the diffusion limit `h²/(4ν)` and the Lagrangian CFL limit `1/‖∇u‖∞`),
//!    or, towards a target time, the adaptive step cut by [`crate::landing::next_dt_to`] so
//!    that no sliver step is left before the target.
//! 2. Projection momenta and forces per body from `χⁿ` and `uⁿ` (eqs. 52a–b).
//!
//! (3. the caller integrates its multibody model with the forces and calls
//! [`FluidSolver::set_pose`] with `qⁿ⁺¹, q̇ⁿ⁺¹`: eqs. 53–54.)
//!
//! [`FluidSolver::finish_step`]
//! 4. Rasterise `χⁿ⁺¹, u_sⁿ⁺¹` if poses changed (54a); penalize (55a–b) and compute the
//!    penalization forces (55c–d).
//! 5. Advection of `ω_λ` by remeshed particles in `u_λ` (RK2 midpoint, M4′), then diffusion
//!    (explicit 5-point), then tapering at open boundaries (56a–b; Lie splitting).
//!
//! Departure from the paper, documented: the RK2 midpoint velocity is interpolated from the
//! frozen field `u_λ` of this step (one Poisson solve per step); the scheme is second order in
//! space and for steady velocity fields, first order in `∂u/∂t`, which at `LCFL = 0.1` is far
//! below the spatial error.
//!
//! All buffers live in a [`Workspace`] allocated in `new()`; a step allocates nothing (see
//! `tests/alloc.rs`).

use crate::advect::advect_remesh;
use crate::body::{Body, CellBox};
use crate::diffuse::diffuse_tapered;
use crate::error::{check, check_positive, VpmError};
use crate::flow::Flow;
use crate::forces::{penalization_force, projection_momentum};
use crate::grid::{max_abs, Field, Grid};
use crate::memory;
use crate::par;
use crate::params::Params;
use crate::penalize::{compose, penalize, Penalization, Update};
use crate::phases::{Phase, PhaseTimes};
use crate::poisson::{Boundary, PoissonSolver};
use crate::taper::Taper;
use crate::velocity::{velocity_and_gradient, velocity_from_streamfunction};
use std::time::Instant;

mod bodies;
mod checkpoint;
mod time_step;

pub(crate) use time_step::DtRule;

/// Where the streamfunction of a step comes from (eq. 51). A refinement patch's fine level
/// takes the field of the vorticity outside the patch, computed by the patch
/// ([`crate::patched::PatchedSolver`], docs/refinement.md), in the ghosted layout
/// ([`crate::poisson::ext_index`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Streamfunction<'a> {
    /// `ψ = G∗ω`: the level's own Poisson solve.
    Own,
    /// `ψ = G∗ω + ψ_out`.
    Plus(&'a [f64]),
    /// `ψ = ψ_out`, no `G∗ω` solve: the whole `ψ` from a Dirichlet patch solve
    /// ([`crate::patch_dirichlet`]).
    Given(&'a [f64]),
}

/// Every buffer a step touches, allocated once.
pub struct Workspace {
    /// Vorticity ω (1/s).
    pub omega: Field,
    omega_tmp: Field,
    psi_ext: Vec<f64>,
    /// Velocity (m/s): after `begin_step` the Poisson velocity `uⁿ`, after `finish_step` `u_λ`.
    pub u: Field,
    /// See `u`.
    pub v: Field,
    du: Field,
    dv: Field,
    /// Composite characteristic function of all bodies.
    pub chi: Field,
    /// Composite penalization mask `w` of all bodies.
    pub pen: Field,
    usx: Field,
    usy: Field,
    taper: Taper,
}

impl Workspace {
    fn new(grid: &Grid, ext_len: usize, taper_cells: usize) -> Self {
        Workspace {
            omega: grid.zeros(),
            omega_tmp: grid.zeros(),
            psi_ext: vec![0.0; ext_len],
            u: grid.zeros(),
            v: grid.zeros(),
            du: grid.zeros(),
            dv: grid.zeros(),
            chi: grid.zeros(),
            pen: grid.zeros(),
            usx: grid.zeros(),
            usy: grid.zeros(),
            taper: Taper::new(grid.nx, grid.ny, taper_cells),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    dt: f64,
    umax: f64,
}

/// 2-D VPM Navier–Stokes solver with Brinkman penalization (Algorithm 1).
pub struct FluidSolver {
    grid: Grid,
    params: Params,
    poisson: PoissonSolver,
    ws: Workspace,
    bodies: Vec<Body>,
    union: Option<CellBox>,
    dirty: bool,
    t: f64,
    steps: u64,
    u_inf: (f64, f64),
    omega_max: f64,
    pending: Option<Pending>,
    last_dt: f64,
    penalization: Penalization,
    phases: PhaseTimes,
}

impl FluidSolver {
    /// Solver on `grid` with `params`; all buffers and FFT plans are created here.
    ///
    /// Refused with [`VpmError::OutOfMemory`] before any large allocation when the estimate of
    /// [`memory::solver_bytes`] exceeds [`memory::available_bytes`].
    pub fn new(grid: Grid, params: Params) -> Result<Self, VpmError> {
        params.validate(&grid)?;
        memory::check_fits(&grid, params.boundary, memory::available_bytes())?;
        let poisson = match params.boundary {
            Boundary::FreeSpace => PoissonSolver::free_space_in(grid, params.precision),
            Boundary::Periodic => PoissonSolver::periodic_in(grid, params.precision),
        };
        let taper_cells = if params.boundary == Boundary::Periodic {
            0
        } else {
            params.taper_cells
        };
        let ws = Workspace::new(&grid, poisson.ext_len(), taper_cells);
        Ok(FluidSolver {
            grid,
            params,
            poisson,
            ws,
            bodies: Vec::new(),
            union: None,
            dirty: false,
            t: 0.0,
            steps: 0,
            u_inf: (0.0, 0.0),
            omega_max: 0.0,
            pending: None,
            last_dt: 0.0,
            penalization: Penalization::default(),
            phases: PhaseTimes::default(),
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Simulation time (s).
    pub fn t(&self) -> f64 {
        self.t
    }
    /// Set the simulation time (s) (e.g. when restarting): finite, ≥ 0 and at most
    /// [`Self::max_time`].
    pub fn set_t(&mut self, t: f64) -> Result<(), VpmError> {
        self.check_time("t", t)?;
        self.t = t;
        Ok(())
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Time step of the last completed step (s).
    pub fn last_dt(&self) -> f64 {
        self.last_dt
    }
    /// Free stream `U∞` (m/s) used from the next step on; call every step for a time-varying one.
    pub fn set_free_stream(&mut self, ux: f64, uy: f64) -> Result<(), VpmError> {
        check(ux.is_finite(), "free_stream[0]", ux, "finite")?;
        check(uy.is_finite(), "free_stream[1]", uy, "finite")?;
        self.u_inf = (ux, uy);
        Ok(())
    }
    /// Current free stream.
    pub fn free_stream(&self) -> (f64, f64) {
        self.u_inf
    }
    /// Vorticity ω (1/s), row-major `j·nx + i`.
    pub fn vorticity(&self) -> &[f64] {
        &self.ws.omega
    }
    /// Replace the vorticity (e.g. an initial condition).
    pub fn set_vorticity(&mut self, omega: &[f64]) -> Result<(), VpmError> {
        self.grid.check_field("vorticity", omega)?;
        if let Some(k) = omega.iter().position(|v| !v.is_finite()) {
            return Err(VpmError::InvalidParameter {
                name: "vorticity",
                value: format!("{} at index {k}", omega[k]),
                allowed: "finite values".into(),
            });
        }
        self.ws.omega.copy_from_slice(omega);
        self.omega_max = max_abs(omega);
        self.pending = None;
        Ok(())
    }
    /// Velocity `(u, v)` last computed: `u_λ` after a step, `uⁿ` after `begin_step` or
    /// [`Self::update_velocity`].
    pub fn velocity(&self) -> (&[f64], &[f64]) {
        (&self.ws.u, &self.ws.v)
    }
    /// Recompute `u = ∇×ψ + U∞` from the current ω (one Poisson solve).
    pub fn update_velocity(&mut self) {
        self.solve_streamfunction(Streamfunction::Own);
        velocity_from_streamfunction(
            &self.grid,
            &self.ws.psi_ext,
            self.u_inf,
            &mut self.ws.u,
            &mut self.ws.v,
        );
    }
    /// Composite `χ` of all bodies (as of the last rasterisation).
    pub fn chi(&mut self) -> &[f64] {
        if self.dirty {
            // Poses are validated in `set_pose`; rasterisation cannot fail here.
            let _ = self.rasterise();
        }
        &self.ws.chi
    }
    /// Bodies.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// Mollification width ε (m).
    pub fn eps(&self) -> f64 {
        self.params.eps_factor * self.grid.h
    }
    /// The update (55a) and force (55c–d) of the penalization from the next step on: the default
    /// [`Penalization::Projection`], or the paper's implicit update kept for the body study
    /// (`examples/body_study.rs`; not a parameter, not exposed to Python).
    pub fn set_penalization(&mut self, law: Penalization) {
        self.penalization = law;
    }
    /// Effective-surface offset δ = surface_offset · ε of the penalization mask (m).
    pub fn surface_delta(&self) -> f64 {
        self.params.surface_offset * self.eps()
    }

    /// Move the grid's lower-left corner to `(x0, y0)`, keeping its size and spacing (a refinement
    /// patch that follows its bodies, [`crate::patched::PatchedSolver::follow`]). Only the
    /// geometry moves: the caller moves the vorticity ([`Self::edit_vorticity`]); the Poisson
    /// solve depends on the size and spacing only, and the bodies are re-rasterised at the next
    /// use (where a body outside the moved grid is an error: the caller keeps them inside).
    /// Between steps only; with a pending step nothing changes.
    pub fn set_origin(&mut self, x0: f64, y0: f64) -> Result<(), VpmError> {
        if self.pending.is_some() {
            return Err(VpmError::InvalidParameter {
                name: "set_origin",
                value: "a pending step".into(),
                allowed: "a call between finish_step and the next begin_step".into(),
            });
        }
        (self.grid.x0, self.grid.y0) = (x0, y0);
        self.dirty = true;
        Ok(())
    }

    fn rasterise(&mut self) -> Result<(), VpmError> {
        let (eps, delta, grid) = (self.eps(), self.surface_delta(), self.grid);
        // The bodies on the pool (each its own box); the first error by body index is reported.
        let failed = std::sync::Mutex::new(None::<(usize, VpmError)>);
        par::for_chunks(&mut self.bodies, 1, |k, b| {
            if let Err(e) = b[0].rasterise(&grid, eps, delta, k) {
                let mut f = failed.lock().unwrap_or_else(|p| p.into_inner());
                if f.as_ref().is_none_or(|(j, _)| k < *j) {
                    *f = Some((k, e));
                }
            }
        });
        if let Some((_, e)) = failed.into_inner().unwrap_or_else(|p| p.into_inner()) {
            return Err(e);
        }
        let ws = &mut self.ws;
        self.union = compose(
            &self.grid,
            &self.bodies,
            self.union,
            &mut ws.chi,
            &mut ws.pen,
            &mut ws.usx,
            &mut ws.usy,
        );
        self.dirty = false;
        Ok(())
    }

    /// `ψ` of eq. (51) from `source` into the workspace.
    fn solve_streamfunction(&mut self, source: Streamfunction) {
        match source {
            Streamfunction::Own => self.poisson.solve(&self.ws.omega, &mut self.ws.psi_ext),
            Streamfunction::Plus(outer) => {
                self.poisson.solve(&self.ws.omega, &mut self.ws.psi_ext);
                self.ws
                    .psi_ext
                    .iter_mut()
                    .zip(outer)
                    .for_each(|(p, b)| *p += b);
            }
            Streamfunction::Given(psi) => self.ws.psi_ext.copy_from_slice(psi),
        }
    }

    /// The ghosted streamfunction of the last Poisson solve, `(nx + 2)(ny + 2)` values
    /// ([`crate::poisson::ext_index`]), including the outer field of a refinement patch's fine
    /// level.
    pub fn psi_ext(&self) -> &[f64] {
        &self.ws.psi_ext
    }

    /// Edit the vorticity in place (a refinement patch's level transfers); `max|ω|` is updated
    /// and a pending step is kept (its velocity is not recomputed).
    pub fn edit_vorticity(&mut self, f: impl FnOnce(&Grid, &mut [f64])) {
        f(&self.grid, &mut self.ws.omega);
        self.omega_max = max_abs(&self.ws.omega);
    }

    /// Shorten the step prepared by `begin_step` to `min(its Δt, dt)` (two levels of a refinement
    /// patch take one common step); returns the step that `finish_step` will take.
    pub fn shorten_step(&mut self, dt: f64) -> Result<f64, VpmError> {
        let pending = self.pending.as_mut().ok_or(VpmError::InvalidParameter {
            name: "shorten_step",
            value: "no pending step".into(),
            allowed: "a call after begin_step and before finish_step".into(),
        })?;
        check_positive("dt", dt)?;
        pending.dt = pending.dt.min(dt);
        Ok(pending.dt)
    }

    /// Steps 1–2 of Algorithm 1: Poisson, velocity, time step, projection momenta/forces.
    /// Returns the time step that [`Self::finish_step`] will use.
    ///
    /// `dt = None`: the adaptive step `min(lcfl/‖∇u‖∞, 0.9 h²/(4ν), Δt_max)`. A caller's `dt`
    /// must lie in `(0, min(h²/(4ν), 1/‖∇u‖∞)]`: the explicit diffusion limit and the Lagrangian
    /// CFL limit `Δt ‖∇u‖∞ ≤ 1` (CFL number 1, beyond which remeshed particle paths cross;
    /// `‖∇u‖∞` of the velocity `uⁿ` just computed, the same estimate the adaptive step uses
    /// with `lcfl ≤ 1`). Outside it the step is refused with the limits in the message and the
    /// solver is unchanged apart from the recomputed velocity.
    pub fn begin_step(&mut self, dt: Option<f64>) -> Result<f64, VpmError> {
        self.begin(dt.map_or(DtRule::Auto, DtRule::Fixed), Streamfunction::Own)
    }

    /// [`Self::begin_step`] with the adaptive step cut by [`crate::landing::next_dt_to`] to land
    /// on `t_end` (`t_end` must be after the current time and pass [`Self::check_target`]).
    pub fn begin_step_to(&mut self, t_end: f64) -> Result<f64, VpmError> {
        self.begin(DtRule::To(t_end), Streamfunction::Own)
    }

    /// [`Self::begin_step`] with `Δt` by `rule` and `ψ` from `source`: a level of a refinement
    /// patch ([`crate::patched::PatchedSolver`]) takes its outer field here.
    pub(crate) fn begin(&mut self, rule: DtRule, source: Streamfunction) -> Result<f64, VpmError> {
        if let DtRule::To(t_end) = rule {
            self.check_target(t_end)?;
            check(
                t_end > self.t,
                "t_end",
                t_end,
                format!("> t = {:.9e} s", self.t),
            )?;
        }
        if !self.omega_max.is_finite() {
            return Err(VpmError::NonFinite {
                step: self.steps,
                t: self.t,
                what: "vorticity",
            });
        }
        let t0 = Instant::now();
        if self.dirty {
            self.rasterise()?;
        }
        let lap = self.phases.lap(Phase::Rasterise, t0);
        self.solve_streamfunction(source);
        let lap = self.phases.lap(Phase::Poisson, lap);
        let (grad, umax) = velocity_and_gradient(
            &self.grid,
            &self.ws.psi_ext,
            self.u_inf,
            &mut self.ws.u,
            &mut self.ws.v,
        );
        let lap = self.phases.lap(Phase::Velocity, lap);
        if !(grad.is_finite() && umax.is_finite()) {
            return Err(VpmError::NonFinite {
                step: self.steps,
                t: self.t,
                what: "velocity",
            });
        }
        let dt = self.step_dt(rule, grad)?;
        // Eq. (52a–b): momenta from χⁿ, uⁿ; F = ΔP/Δt over the time since the last evaluation.
        let (t, rho) = (self.t, self.params.rho_f);
        for b in &mut self.bodies {
            let p = projection_momentum(&self.grid, b, &self.ws.u, &self.ws.v, rho);
            match b.p_prev {
                // Repeated begin_step at the same time (e.g. a shortened last step): keep F.
                Some((tp, _)) if t <= tp => continue,
                Some((tp, pp)) => {
                    let f = [
                        (p[0] - pp[0]) / (t - tp),
                        (p[1] - pp[1]) / (t - tp),
                        (p[2] - pp[2]) / (t - tp),
                    ];
                    // About the centre: M_c = M_o − x_c × F.
                    b.f_proj = [f[0], f[1], f[2] - (b.pose.x * f[1] - b.pose.y * f[0])];
                }
                None => b.f_proj = [0.0; 3],
            }
            b.p_prev = Some((t, p));
        }
        self.phases.lap(Phase::Projection, lap);
        self.pending = Some(Pending { dt, umax });
        Ok(dt)
    }

    /// Steps 4–5 of Algorithm 1: penalization (+ forces), advection, diffusion, taper.
    /// Calls [`Self::begin_step`] first if it was not called.
    pub fn finish_step(&mut self) -> Result<(), VpmError> {
        self.finish(0.0)
    }

    /// [`Self::finish_step`] with the particle threshold relative to at least `cut_reference`
    /// (`threshold · max(max|ω|, cut_reference)`): the levels of a refinement patch cut relative
    /// to the largest vorticity of both, as one solver would.
    pub(crate) fn finish(&mut self, cut_reference: f64) -> Result<(), VpmError> {
        let cut_reference = if cut_reference.is_finite() {
            cut_reference.max(0.0)
        } else {
            0.0
        };
        let Pending { dt, mut umax } = match self.pending {
            Some(p) => p,
            None => {
                self.begin_step(None)?;
                self.pending.expect("set by begin_step")
            }
        };
        self.pending = None;
        let t0 = Instant::now();
        if self.dirty {
            self.rasterise()?;
        }
        let lap = self.phases.lap(Phase::Rasterise, t0);
        let grid = self.grid;
        let p = self.params;
        let mut wmax = self.omega_max;
        let ws = &mut self.ws;
        if let Some(c) = self.union {
            let update = self.penalization.update(p.lambda_f, dt);
            if let Update::Explicit(beta) = update {
                // Eqs. (55c–d) from the velocity before the update (the momentum it removes). The
                // slip u − u_s it removes built up over the previous step (the last update left
                // none inside w), so the rate is β/Δt_prev — as for F_proj = ΔP/Δt_prev (52);
                // dividing by this step's Δt would scale the force with Δt_prev/Δt.
                let dt_slip = if self.last_dt > 0.0 { self.last_dt } else { dt };
                for b in &mut self.bodies {
                    b.f_pen = penalization_force(&grid, b, &ws.u, &ws.v, beta / dt_slip, p.rho_f);
                }
            }
            penalize(
                &grid,
                c,
                update,
                &ws.pen,
                &ws.usx,
                &ws.usy,
                &mut ws.u,
                &mut ws.v,
                &mut ws.du,
                &mut ws.dv,
                &mut ws.omega,
            );
            if let Update::Implicit(_) = update {
                // The paper's (55c–d): λf ρf ∫ w (u_λ − u_s).
                for b in &mut self.bodies {
                    b.f_pen = penalization_force(&grid, b, &ws.u, &ws.v, p.lambda_f, p.rho_f);
                }
            }
            // Upper bounds of max|u| and max|ω_λ| (only the grown union box changed).
            for j in c.j0.saturating_sub(1)..(c.j1 + 1).min(grid.ny) {
                for i in c.i0.saturating_sub(1)..(c.i1 + 1).min(grid.nx) {
                    let n = j * grid.nx + i;
                    umax = umax.max(ws.u[n].abs()).max(ws.v[n].abs());
                    wmax = wmax.max(ws.omega[n].abs());
                }
            }
        }
        let lap = self.phases.lap(Phase::Penalize, lap);
        let cut = p.threshold * wmax.max(cut_reference);
        advect_remesh(
            &grid,
            p.boundary,
            &ws.omega,
            &ws.u,
            &ws.v,
            umax,
            dt,
            cut,
            &mut ws.omega_tmp,
        );
        let lap = self.phases.lap(Phase::Advect, lap);
        // Diffusion, taper (open boundaries only: the workspace taper is empty when periodic)
        // and max|ω| in one pass.
        self.omega_max = diffuse_tapered(
            &grid,
            p.boundary,
            &ws.omega_tmp,
            p.nu,
            dt,
            Some(&ws.taper),
            &mut ws.omega,
        );
        self.phases.lap(Phase::Diffuse, lap);
        let t0 = self.t;
        self.t += dt;
        self.steps += 1;
        self.last_dt = dt;
        if !self.omega_max.is_finite() {
            return Err(VpmError::NonFinite {
                step: self.steps - 1,
                t: t0,
                what: "vorticity",
            });
        }
        Ok(())
    }

    /// One full step; `dt = None` uses the adaptive time step. Returns the `Δt` used.
    pub fn step(&mut self, dt: Option<f64>) -> Result<f64, VpmError> {
        par::on_worker(|| {
            let dt = self.begin_step(dt)?;
            self.finish_step()?;
            Ok(dt)
        })
    }

    /// One adaptive step towards `t_end`, cut by [`crate::landing::next_dt_to`] so that the last steps before
    /// `t_end` are never slivers. `Ok(None)` (and no step) once `t_end` is [`crate::landing::reached`];
    /// otherwise the `Δt` taken.
    pub fn step_to(&mut self, t_end: f64) -> Result<Option<f64>, VpmError> {
        Flow::step_towards(self, t_end)
    }

    /// Step with adaptive `Δt` until `t_end` ([`Self::step_to`] until it is reached; the
    /// provided [`crate::flow::Flow::advance`]). Returns the number of steps.
    pub fn advance(&mut self, t_end: f64) -> Result<u64, VpmError> {
        Flow::advance(self, t_end)
    }

    /// Largest `|ω|` after the last step.
    pub fn omega_max(&self) -> f64 {
        self.omega_max
    }

    /// Wall-clock time per phase accumulated over the steps since the last
    /// [`Self::reset_phase_times`] (profiling).
    pub fn phase_times(&self) -> &PhaseTimes {
        &self.phases
    }
    /// Zero the phase timers.
    pub fn reset_phase_times(&mut self) {
        self.phases.reset();
    }

    /// Direct access to the workspace (diagnostics, tests).
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }
}

crate::flow::forward_flow!(FluidSolver {
    fn steps(&self) -> u64 {
        FluidSolver::steps(self)
    }
    fn last_dt(&self) -> f64 {
        FluidSolver::last_dt(self)
    }
    fn domain_grid(&self) -> &Grid {
        self.grid()
    }
    fn vorticity_into(&self, out: &mut [f64]) {
        out.copy_from_slice(self.vorticity());
    }
    fn set_vorticity_at(&mut self, omega: &[f64], t: f64) -> Result<(), VpmError> {
        let t_old = self.t();
        self.set_t(t)?;
        self.set_vorticity(omega).inspect_err(|_| {
            let _ = self.set_t(t_old);
        })
    }
    fn chi_into(&mut self, out: &mut [f64]) {
        out.copy_from_slice(self.chi());
    }
    fn state_len(&self) -> usize {
        FluidSolver::state_len(self)
    }
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Pose;
    use crate::params::SURFACE_OFFSET;
    use std::f64::consts::PI;

    #[test]
    fn penalization_drives_velocity_inside_body_to_body_velocity() {
        // Uniform stream (1, 0) over a circle moving with (0.3, −0.2) and spinning at Ω = 2:
        // after one step u_λ − u_s = (1 − β w)(u − u_s), β = min(1, λΔt): exactly u_s where the
        // mask is 1 once λΔt ≥ 1, and (1 − λΔt)(u − u_s) for λΔt < 1 (explicit penalization).
        let g = Grid::new(64, 64, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let dt = 1e-3;
        for &lam in &[1e2, 5e2, 1e3, 1e4, 1e6] {
            let mut p = Params::new(1e-3);
            p.lambda_f = lam;
            let mut s = FluidSolver::new(g, p).unwrap();
            s.set_free_stream(1.0, 0.0).unwrap();
            let k = s.add_circle(0.5, 0.5, 0.2, (0.3, -0.2, 2.0)).unwrap();
            s.step(Some(dt)).unwrap();
            let (u, v) = s.velocity();
            let b = &s.bodies()[k];
            let beta = (lam * dt).min(1.0);
            let (mut err, mut worst, mut cells) = (0.0f64, 0.0f64, 0);
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let n = j * g.nx + i;
                    if s.workspace().pen[n] == 1.0 {
                        let (usx, usy) = b.velocity_at(g.x(i), g.y(j));
                        let e = (u[n] - usx).hypot(v[n] - usy);
                        let expect = (1.0 - beta) * (1.0 - usx).hypot(-usy);
                        err = err.max((e - expect).abs());
                        worst = worst.max(e);
                        cells += 1;
                    }
                }
            }
            assert!(cells > 300, "{cells} cells with w = 1");
            assert!(
                err < 1e-12,
                "λ = {lam}: |u_λ − u_s| off the formula by {err}"
            );
            if beta == 1.0 {
                assert!(worst < 1e-12, "λ = {lam}: {worst}");
            }
        }
    }

    #[test]
    fn penalization_mask_is_the_body_shrunk_by_the_surface_offset() {
        // χ = mollify(d, ε) keeps the body's area (projection momenta, eq. 52);
        // w = mollify(d + δ, ε) has the area of the circle of radius r − δ (both to O(ε²)).
        let g = Grid::new(128, 128, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = FluidSolver::new(g, Params::new(1e-3)).unwrap();
        let r = 0.2;
        let k = s.add_circle(0.5, 0.5, r, (0.0, 0.0, 0.0)).unwrap();
        let d = s.surface_delta();
        assert!((d - SURFACE_OFFSET * 2.0 * 2f64.sqrt() * g.h).abs() < 1e-15);
        let b = &s.bodies()[k];
        let h2 = g.h * g.h;
        let a_chi = b.chi.iter().sum::<f64>() * h2;
        let a_pen = b.pen.iter().sum::<f64>() * h2;
        let tol = 0.5 * (s.eps() / r).powi(2);
        assert!((a_chi / (PI * r * r) - 1.0).abs() < tol, "{a_chi}");
        assert!(
            (a_pen / (PI * (r - d).powi(2)) - 1.0).abs() < tol,
            "{a_pen}"
        );
        assert!(b.pen.iter().zip(&b.chi).all(|(w, c)| w <= c));
        // Range checks name the parameter.
        for bad in [-0.1, 0.6, f64::NAN] {
            let mut p = Params::new(1e-3);
            p.surface_offset = bad;
            let e = FluidSolver::new(g, p).err().unwrap().to_string();
            assert!(
                e.contains("surface_offset") && e.contains("[0, 0.5]"),
                "{e}"
            );
        }
    }

    fn taylor_green(n: usize) -> (f64, f64, f64, u64) {
        // ψ = sin x sin y, ω = 2 sin x sin y (k = 1): ω ∝ exp(−2νk²t).
        let g = Grid::new(n, n, 2.0 * PI, 2.0 * PI, (0.0, 0.0)).unwrap();
        let nu = 0.01;
        let mut p = Params::new(nu);
        p.boundary = Boundary::Periodic;
        p.dt_max = 0.05;
        p.threshold = 0.0;
        let mut s = FluidSolver::new(g, p).unwrap();
        let w0 = g.sample(|x, y| 2.0 * x.sin() * y.sin());
        s.set_vorticity(&w0).unwrap();
        let steps = s.advance(2.0).unwrap();
        let w = s.vorticity();
        let amp = w.iter().zip(&w0).map(|(a, b)| a * b).sum::<f64>()
            / w0.iter().map(|b| b * b).sum::<f64>();
        let exact = (-2.0 * nu * 2.0_f64).exp();
        let resid = w
            .iter()
            .zip(&w0)
            .map(|(a, b)| (a - amp * b).abs())
            .fold(0.0, f64::max);
        (amp, exact, resid, steps)
    }

    #[test]
    fn projection_force_of_accelerating_body_is_displaced_mass_times_acceleration() {
        // Eq. (52): a disc accelerating uniformly (u_s = a t, spin Ω = β t) in fluid at rest, held
        // in place: once the penalization has built the bound vorticity, the fluid inside moves
        // rigidly, so F_proj = ρ ∫χ · a and M_proj = ρ ∫χ r² · β (about the centre).
        let g = Grid::new(128, 128, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let mut p = Params::new(1e-4);
        p.rho_f = 1000.0;
        let mut s = FluidSolver::new(g, p).unwrap();
        let (a, beta, dt) = (0.5, 2.0, 1e-3);
        let k = s.add_circle(0.5, 0.5, 0.15, (0.0, 0.0, 0.0)).unwrap();
        for n in 0..60 {
            let t = n as f64 * dt;
            s.set_pose(k, Pose::moving(0.5, 0.5, 0.0, (a * t, 0.0, beta * t)))
                .unwrap();
            s.step(Some(dt)).unwrap();
        }
        s.begin_step(Some(dt)).unwrap();
        let b = &s.bodies()[k];
        let (mut m0, mut j0) = (0.0, 0.0);
        let w = b.cells.width();
        for jj in b.cells.j0..b.cells.j1 {
            for ii in b.cells.i0..b.cells.i1 {
                let c = b.chi[(jj - b.cells.j0) * w + (ii - b.cells.i0)];
                m0 += c * g.h * g.h * 1000.0;
                j0 += c * g.h * g.h * 1000.0 * ((g.x(ii) - 0.5).powi(2) + (g.y(jj) - 0.5).powi(2));
            }
        }
        let f = s.body_forces(k).unwrap().projection;
        println!("F_proj {f:?}, expected [{}, 0, {}]", m0 * a, j0 * beta);
        // REGRESSION: 1.5 % with the offset mask (the χ band outside the no-slip surface is not
        // rigid any more; docs/fluid.md, "Body representation"); was < 1 %.
        assert!(
            (f[0] - m0 * a).abs() < 0.02 * m0 * a,
            "F = {} vs {}",
            f[0],
            m0 * a
        );
        assert!(f[1].abs() < 0.01 * m0 * a, "Fy = {}", f[1]);
        // REGRESSION: 3.0 % (was < 1 %), same cause as F_x.
        assert!(
            (f[2] - j0 * beta).abs() < 0.04 * j0 * beta,
            "M = {} vs {}",
            f[2],
            j0 * beta
        );
    }

    #[test]
    fn taylor_green_decays_as_exp_minus_2_nu_k2_t_through_the_full_periodic_solver() {
        // Projected amplitude within 3e-4 (relative) of exp(−2νk²t) at n = 64 and converging;
        // the shape residual (everything that is not the initial mode) below 1 % of the initial
        // amplitude and shrinking with the grid.
        let r: Vec<_> = [32, 64, 128].iter().map(|&n| taylor_green(n)).collect();
        for (k, (amp, exact, resid, steps)) in r.iter().enumerate() {
            println!(
                "TG n={}: amp {amp:.6} exact {exact:.6} resid {resid:.3e} steps {steps}",
                32 << k
            );
            assert!(*steps >= 40);
        }
        let rel = |k: usize| ((r[k].0 - r[k].1) / r[k].1).abs();
        assert!(rel(1) < 3e-4 && rel(2) < rel(1) && rel(1) < rel(0), "{r:?}");
        assert!(
            r[1].2 < 0.01 * 2.0 && r[2].2 < r[1].2 && r[1].2 < r[0].2,
            "{r:?}"
        );
    }

    fn lamb_oseen_run(n: usize, threshold: f64) -> (f64, f64) {
        // Full free-space solver (advection + diffusion + taper) on a Lamb–Oseen vortex,
        // ω = Γ/(4πνt) exp(−r²/(4νt)), from t0 = 2 to t1 = 4 (Γ = 1, ν = 2e-3).
        let g = Grid::new(n, n, 2.0, 2.0, (-1.0, -1.0)).unwrap();
        let nu = 2e-3;
        let lo = |t: f64| {
            move |x: f64, y: f64| (-(x * x + y * y) / (4.0 * nu * t)).exp() / (4.0 * PI * nu * t)
        };
        let mut p = Params::new(nu);
        p.dt_max = 0.01;
        p.threshold = threshold;
        let mut s = FluidSolver::new(g, p).unwrap();
        s.set_vorticity(&g.sample(lo(2.0))).unwrap();
        s.set_t(2.0).unwrap();
        s.advance(4.0).unwrap();
        let ex = g.sample(lo(4.0));
        let peak = ex.iter().cloned().fold(0.0, f64::max);
        let err = s
            .vorticity()
            .iter()
            .zip(&ex)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / peak;
        let circ = g.integrate(s.vorticity());
        (err, (circ - 1.0).abs())
    }

    #[test]
    fn lamb_oseen_full_solver_converges_and_threshold_effect_on_circulation() {
        let (e1, _) = lamb_oseen_run(48, 0.0);
        let (e2, c2) = lamb_oseen_run(96, 0.0);
        let order = (e1 / e2).log2();
        assert!(e2 < 5e-3, "{e1} {e2}");
        assert!(order > 1.6, "order {order} ({e1}, {e2})");
        assert!(c2 < 1e-9, "circulation drift {c2}");
        // Threshold effect (printed with --nocapture; recorded in docs/fluid.md).
        for &thr in &[1e-8, 1e-6, 1e-4, 1e-2] {
            let (e, c) = lamb_oseen_run(96, thr);
            println!("threshold {thr:e}: |ΔΓ|/Γ = {c:.3e}, max error/peak = {e:.3e}");
            assert!(c < 1e-9, "threshold {thr}: circulation drift {c}");
            if thr <= 1e-6 {
                assert!(
                    e < 1.05 * e2,
                    "threshold {thr}: error {e} vs {e2} without threshold"
                );
            }
        }
    }
}

#[cfg(test)]
mod target_tests {
    use super::*;
    use crate::velocity::grad_norm_inf;

    /// Cylinder (D = 1, U = 1, Re = 100, D/h = 8) at Δt = Δt_max = 5e-3, run to `t_end`;
    /// returns the drag coefficients (penalization force, eqs. 55c–d) and projection x force
    /// (eq. 52) of every step.
    fn cylinder(t_end: f64, old_rule: bool) -> (Vec<f64>, Vec<f64>) {
        let g = Grid::new(64, 32, 8.0, 4.0, (0.0, 0.0)).unwrap();
        let mut s = crate::fixtures::unit_stream(g, 100.0, 5e-3);
        s.add_circle(2.0, 2.0, 0.5, (0.0, 0.0, 0.0)).unwrap();
        let (mut cd, mut fp) = (Vec::new(), Vec::new());
        loop {
            if old_rule {
                // The former advance(): adaptive steps, the last one shortened to the rest.
                if s.t() >= t_end - 1e-12 {
                    break;
                }
                let dt = s.begin_step(None).unwrap();
                if s.t() + dt > t_end {
                    s.begin_step(Some(t_end - s.t())).unwrap();
                }
                s.finish_step().unwrap();
            } else if s.step_to(t_end).unwrap().is_none() {
                break;
            }
            let f = s.body_forces(0).unwrap();
            cd.push(crate::drag_lift(f.penalization, 1.0, 1.0, 1.0).0);
            fp.push(f.projection[0]);
        }
        assert!((s.t() - t_end).abs() < 1e-12, "{}", s.t());
        (cd, fp)
    }

    #[test]
    fn cylinder_force_history_ending_between_steps_has_no_final_spike() {
        // t_end is 1300.001 steps of 5e-3 s: the former rule ended with a 5e-6 s sliver.
        let t_end = 1300.001 * 5e-3;
        let (cd_old, _) = cylinder(t_end, true);
        let (cd, fp) = cylinder(t_end, false);
        let n = cd.len();
        assert_eq!(n, 1301);
        // Continuity: no step-to-step change of Cd inside the landing window (the last 1000
        // steps) is much larger than the largest one of the 100 regular steps before it.
        let jumps: Vec<f64> = cd.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let m = jumps.len();
        let regular = jumps[m - 1100..m - 1001]
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let landing = jumps[m - 1001..].iter().copied().fold(0.0, f64::max);
        let spike = (cd_old[cd_old.len() - 1] - cd_old[cd_old.len() - 2]).abs();
        let last = jumps[m - 1];
        let fp_max = fp[n - 1001..].iter().map(|f| f.abs()).fold(0.0, f64::max);
        let cd_ref = cd[n - 1002];
        println!("Cd {cd_ref:.4}: old final jump {spike:.3e}, largest jump regular {regular:.3e} / landing {landing:.3e}, last {last:.3e}, max |F_proj| {fp_max:.3e}");
        // The former rule's sliver step (5 µs): β = λfΔt ≈ 0.05 removes 5 % of the slip, so its
        // force drops to ≈ 5 % of the drag (with the force over this step's Δt: ×20).
        assert!(spike > 0.5 * cd_ref, "the former rule spiked: {spike}");
        assert!(last < 1e-3 * spike && last < 0.01 * cd_ref, "{last}");
        // ≈ 0.1 % of Cd: the order of the flow's own step-to-step change (the 10-step rule: 7.5 %).
        // With the explicit update (docs/fluid.md, "Body representation") the slip left in the
        // 0 < w < 1 band relaxes over a few steps after Δt changes, so the evened-out landing steps
        // jump 1.2e-3 (0.07 % of Cd) against 2.8e-4 regular (the implicit update: ≤ 2× regular);
        // the 0.2 % bound holds.
        assert!(
            landing < 2e-3 * cd_ref,
            "landing jump {landing} vs regular {regular}"
        );
        // Projection force (eq. 52, F = ΔP/Δt): stays two orders below the drag (q = 0.5 N/m).
        assert!(fp_max < 0.05 * 0.5 * cd_ref, "{fp_max}");
    }

    #[test]
    fn caller_dt_is_checked_against_the_lagrangian_cfl_limit() {
        let g = Grid::new(64, 32, 8.0, 4.0, (0.0, 0.0)).unwrap();
        let mut p = Params::new(1e-4); // diffusion limit h²/(4ν) = 39 s: only the CFL binds
        p.rho_f = 1.0;
        let mut s = FluidSolver::new(g, p).unwrap();
        s.set_free_stream(1.0, 0.0).unwrap();
        s.add_circle(2.0, 2.0, 0.5, (0.0, 0.0, 0.0)).unwrap();
        for _ in 0..20 {
            s.step(None).unwrap();
        }
        s.update_velocity();
        let (grad, _) = grad_norm_inf(&g, &s.ws.u, &s.ws.v);
        let (t, n) = (s.t(), s.steps());
        let e = s.step(Some(1.5 / grad)).unwrap_err().to_string();
        assert!(
            e.contains("dt") && e.contains("CFL") && e.contains("‖∇u‖∞"),
            "{e}"
        );
        assert_eq!((s.t(), s.steps()), (t, n), "a refused step changes nothing");
        s.step(Some(1.0 / grad)).unwrap();
    }

    #[test]
    fn times_and_imported_state_are_validated() {
        let g = Grid::new(32, 32, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = FluidSolver::new(g, Params::new(1e-3)).unwrap();
        s.add_circle(0.5, 0.5, 0.1, (0.0, 0.0, 0.0)).unwrap();
        for bad in [f64::NAN, f64::INFINITY, -1.0, 1e300] {
            assert!(s.set_t(bad).is_err(), "set_t({bad})");
            assert!(bad.is_finite() || s.advance(bad).is_err(), "advance({bad})");
        }
        let e = s.advance(1e300).unwrap_err().to_string();
        assert!(e.contains("t_end") && e.contains("steps"), "{e}");
        assert_eq!(s.step_to(0.0).unwrap(), None);
        s.advance(2e-3).unwrap();
        let mut st = Vec::new();
        s.export_state(&mut st);
        s.import_state(&st).unwrap();
        for (k, v) in [
            (0, 1e300),
            (0, -1.0),
            (1, 0.5),
            (2, -1.0),
            (4, 0.5),
            (5, 1.0),
        ] {
            let mut b = st.clone();
            b[k] = v;
            assert!(s.import_state(&b).is_err(), "state[{k}] = {v}");
        }
        assert!(s.import_state(&st[1..]).is_err());
        assert_eq!(s.t(), 2e-3);
    }
}
