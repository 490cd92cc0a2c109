//! The VPM time step of Algorithm 1 and the solver that owns all state.
//!
//! One step, in the order of Algorithm 1 (split in two halves so that a coupled multibody
//! solver can run in between, exactly where the paper puts it):
//!
//! [`FluidSolver::begin_step`]
//! 1. Poisson `−∇²ψ = ω` and `u = ∇×ψ + U∞(t)` (eq. 51).
//!    Time step `Δt = min(LCFL/‖∇u‖∞, 0.9 h²/(4ν), Δt_max)`, or the caller's fixed `Δt`
//!    (accepted up to the diffusion limit `h²/(4ν)` and the Lagrangian CFL limit `1/‖∇u‖∞`),
//!    or, towards a target time, the adaptive step cut by [`next_dt_to`] so that no sliver
//!    step is left before the target.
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
use crate::body::{Body, CellBox, Pose, Shape};
use crate::diffuse::{diffuse_tapered, stable_dt};
use crate::error::{check, VpmError};
use crate::forces::{penalization_force, projection_momentum};
use crate::grid::{max_abs, Field, Grid};
use crate::memory;
use crate::par;
use crate::penalize::{compose, penalize, Update};
use crate::phases::{Phase, PhaseTimes};
use crate::poisson::{Boundary, PoissonSolver, Precision};
use crate::taper::Taper;
use crate::velocity::{velocity_and_gradient, velocity_from_streamfunction};
use std::time::Instant;

/// Most steps a single time-target call ([`FluidSolver::advance`]) may need, and the largest
/// simulation time in units of the largest adaptive step (`t ≤ 1e9 Δt`: there the rounding
/// of `t`, ≈ 2.2e-16 t, is still 2e-7 of a step, so `t + Δt` keeps advancing the clock).
pub const MAX_STEPS: f64 = 1e9;

/// Whether the time `t` has reached `t_end` (to 1e-12 relative: the rounding of `t` that
/// accumulates over ~1e5 steps).
pub fn reached(t: f64, t_end: f64) -> bool {
    t >= t_end - 1e-12 * t_end.abs().max(1.0)
}

/// Window (in adaptive steps) before a target time in which [`next_dt_to`] evens out the steps.
pub const LANDING_STEPS: f64 = 1000.0;

/// The step that lands on a target time without leaving a sliver: `Some(Δt)` to use instead of
/// the adaptive `dt_auto`, `None` to take `dt_auto`, given `remaining = t_end − t > 0`.
///
/// * `dt_auto ≥ remaining`: take the remainder;
/// * `remaining < LANDING_STEPS · dt_auto`: `n = ⌈remaining/dt_auto⌉` equal steps
///   `remaining/n` (within two steps: the remainder split in two halves);
/// * otherwise the adaptive step.
///
/// Why: a plain "shorten the last step" leaves a remainder that can be arbitrarily small (a
/// non-multiple `t_end`, or rounding of `t` over many steps). The projection force `ΔP/Δt`
/// (eq. 52) divides by that sliver, and the penalization force (eqs. 55c–d) of a step is
/// about the momentum that leaked into the body during the previous step divided by this
/// step: with a Brinkman factor `λfΔt ≫ 1` the force scales with `Δt_prev/Δt`. A sliver of
/// 1e-3 Δt ended every force history with Cd ≈ 20× its value; halving the last two steps
/// still gives a +60 % bump (ratio 2), and spreading the cut over ten steps a +7.5 % bump
/// (ratio up to 10/9, measured on `cylinder-re100`), a hundred steps +0.8 %. Spreading it over
/// up to a thousand steps bounds the ratio by 1000/999 (≈ 0.1 %, the size of the adaptive
/// step's own step-to-step change), at the cost of at most one extra step per target; a run
/// shorter than that is stepped evenly from the start. Every returned step is at most `dt_auto` (times 1 + [`LANDING_SLACK`]), so it keeps
/// every stability limit of the adaptive step.
///
/// The step count is taken with a slack of [`LANDING_SLACK`]: a remainder that exceeds a whole
/// number of adaptive steps only by the rounding of `t` (a run of exactly `n Δt_max`) is covered
/// by those `n` steps, each longer than `dt_auto` by at most 1e-9 of it, instead of `n + 1`
/// shorter ones. Without it the last two steps of such a run were halved: the impulsive
/// Re = 550 start at D/h = 128 (4480 steps of Δt_max) ended with Cd 1.66 instead of 1.03, because
/// part of the penalization slip does not scale with Δt (the Δt dependence of docs/fluid.md).
pub fn next_dt_to(dt_auto: f64, remaining: f64) -> Option<f64> {
    if remaining <= dt_auto * (1.0 + LANDING_SLACK) {
        Some(remaining)
    } else if remaining < LANDING_STEPS * dt_auto {
        Some(remaining / (remaining / dt_auto * (1.0 - LANDING_SLACK)).ceil())
    } else {
        None
    }
}

/// Relative slack of [`next_dt_to`]'s step count (far above the rounding of `t` over
/// [`MAX_STEPS`] steps' worth of landings, far below any stability margin).
pub const LANDING_SLACK: f64 = 1e-9;

/// How [`FluidSolver::begin_step`] chooses `Δt`.
#[derive(Debug, Clone, Copy)]
enum DtRule {
    Auto,
    Fixed(f64),
    To(f64),
}

/// Default [`Params::surface_offset`] (δ/ε), calibrated in docs/fluid.md ("Body representation").
pub const SURFACE_OFFSET: f64 = 0.35;

/// Accepted mollification widths `ε / h` ([`Params::eps_factor`]).
pub const EPS_FACTOR_RANGE: std::ops::RangeInclusive<f64> = 0.5..=8.0;

/// Solver parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Kinematic viscosity ν (m²/s), > 0.
    pub nu: f64,
    /// Lagrangian CFL number: `Δt ‖∇u‖∞ ≤ lcfl`, in (0, 1].
    pub lcfl: f64,
    /// Largest time step (s), > 0.
    pub dt_max: f64,
    /// Penalization factor λf (1/s), > 0 (eq. 55).
    pub lambda_f: f64,
    /// Fluid density ρf (kg/m³), > 0 (forces only).
    pub rho_f: f64,
    /// Particles are created where `|ω| > threshold · max|ω|`, in [0, 1).
    pub threshold: f64,
    /// Taper width at open boundaries (cells), ≤ min(nx, ny)/4.
    pub taper_cells: usize,
    /// Mollification width `ε = eps_factor · h`, in [0.5, 8].
    pub eps_factor: f64,
    /// Free space (production) or periodic (tests).
    pub boundary: Boundary,
    /// Effective-surface offset `δ/ε` of the penalization mask, in [0, 0.5]: eqs. (54a)/(55a)
    /// penalize with `w = mollify(d + δ, ε)`, `δ = surface_offset · ε` (the body shrunk by δ),
    /// while `χ = mollify(d, ε)` stays the body for the projection momenta (52a–b). The update
    /// `u_λ = u + min(1, λfΔt) w (u_s − u)` makes the fringe of the mask no-slip at ≈ δ outside its
    /// mid-surface; the default is calibrated so that the no-slip surface is the true one
    /// (docs/fluid.md, "Body representation").
    pub surface_offset: f64,
    /// Precision of the Poisson transforms (eq. 51): `F64` (default) or the opt-in `F32`
    /// (docs/fluid.md, "Single-precision Poisson"). Every other field and all force and
    /// momentum integrals stay f64.
    pub precision: Precision,
}

impl Params {
    /// The default parameters (docs/fluid.md) for viscosity `nu`.
    pub fn new(nu: f64) -> Self {
        Params {
            nu,
            lcfl: 0.1,
            dt_max: 1e-3,
            lambda_f: 1e4,
            rho_f: 1000.0,
            threshold: 1e-6,
            taper_cells: 8,
            eps_factor: 2.0 * std::f64::consts::SQRT_2,
            boundary: Boundary::FreeSpace,
            surface_offset: SURFACE_OFFSET,
            precision: Precision::F64,
        }
    }

    /// Range checks; the error names the parameter and the allowed range.
    pub fn validate(&self, grid: &Grid) -> Result<(), VpmError> {
        check(
            self.nu.is_finite() && self.nu > 0.0,
            "nu",
            self.nu,
            "finite and > 0",
        )?;
        check(
            self.lcfl > 0.0 && self.lcfl <= 1.0,
            "lcfl",
            self.lcfl,
            "in (0, 1]",
        )?;
        check(
            self.dt_max.is_finite() && self.dt_max > 0.0,
            "dt_max",
            self.dt_max,
            "finite and > 0",
        )?;
        check(
            self.lambda_f.is_finite() && self.lambda_f > 0.0,
            "lambda_f",
            self.lambda_f,
            "finite and > 0",
        )?;
        check(
            self.rho_f.is_finite() && self.rho_f > 0.0,
            "rho_f",
            self.rho_f,
            "finite and > 0",
        )?;
        check(
            (0.0..1.0).contains(&self.threshold),
            "threshold",
            self.threshold,
            "in [0, 1)",
        )?;
        check(
            EPS_FACTOR_RANGE.contains(&self.eps_factor),
            "eps_factor",
            self.eps_factor,
            "in [0.5, 8]",
        )?;
        check(
            (0.0..=0.5).contains(&self.surface_offset),
            "surface_offset",
            self.surface_offset,
            "in [0, 0.5]",
        )?;
        let tmax = grid.nx.min(grid.ny) / 4;
        check(
            self.taper_cells <= tmax,
            "taper_cells",
            self.taper_cells as f64,
            format!("an integer in [0, min(nx, ny)/4 = {tmax}]"),
        )
    }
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

/// Forces and moments on a body by the fluid in the last step (per unit depth, N/m and N·m/m),
/// moments about the body centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyForces {
    /// Penalization `[Fx, Fy, M]`, eqs. (55c–d).
    pub penalization: [f64; 3],
    /// Projection `[Fx, Fy, M]`, eqs. (52a–b) (zero on the first step).
    pub projection: [f64; 3],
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
    implicit: bool,
    phases: PhaseTimes,
    /// Streamfunction added to `G∗ω` before the velocity (ghosted layout): the field of the
    /// vorticity outside a refinement patch (docs/refinement.md); `None` for a one-level solver.
    background_psi: Option<Vec<f64>>,
    /// The background streamfunction is the whole `ψ` (no `G∗ω` solve): a refinement patch whose
    /// fine streamfunction comes from a Dirichlet solve ([`crate::patch_dirichlet`]).
    background_only: bool,
    /// Lower bound of the `max|ω|` that the particle threshold is relative to (the other level's
    /// maximum in a refinement patch); 0 for a one-level solver.
    cut_reference: f64,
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
            implicit: false,
            phases: PhaseTimes::default(),
            background_psi: None,
            background_only: false,
            cut_reference: 0.0,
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

    fn check_time(&self, name: &'static str, t: f64) -> Result<(), VpmError> {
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
    /// Number of values in [`Self::export_state`]: 4 + 11 per body.
    pub fn state_len(&self) -> usize {
        4 + 11 * self.bodies.len()
    }

    /// Everything besides ω and the body poses that the next step depends on, for exact
    /// checkpoints: `[t, steps, last_dt, 0]`, then per
    /// body `[has_prev, t_prev, P_prev(3), F_proj(3), F_pen(3)]` (the projection momentum history of
    /// (52) and the last forces). Restore with [`Self::import_state`] after [`Self::set_vorticity`].
    pub fn export_state(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&[self.t, self.steps as f64, self.last_dt, 0.0]);
        for b in &self.bodies {
            match b.p_prev {
                Some((tp, p)) => out.extend_from_slice(&[1.0, tp, p[0], p[1], p[2]]),
                None => out.extend_from_slice(&[0.0; 5]),
            }
            out.extend_from_slice(&b.f_proj);
            out.extend_from_slice(&b.f_pen);
        }
    }

    /// Inverse of [`Self::export_state`] (same bodies in the same order).
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), VpmError> {
        if s.len() != self.state_len() {
            return Err(VpmError::FieldSize {
                name: "solver state",
                expected: self.state_len(),
                given: s.len(),
            });
        }
        if let Some(k) = s.iter().position(|v| !v.is_finite()) {
            return Err(VpmError::InvalidParameter {
                name: "solver state",
                value: format!("{} at index {k}", s[k]),
                allowed: "finite values".into(),
            });
        }
        let bad = |what: &'static str, v: f64, allowed: String| VpmError::InvalidParameter {
            name: what,
            value: format!("{v}"),
            allowed,
        };
        let t = s[0];
        self.check_time("solver state t", t)?;
        if !(s[1] >= 0.0 && s[1] <= 2f64.powi(53) && s[1].fract() == 0.0) {
            return Err(bad("solver state steps", s[1], "an integer >= 0".into()));
        }
        let dt_lim = stable_dt(self.grid.h, self.params.nu);
        if !(s[2] >= 0.0 && s[2] <= dt_lim) {
            return Err(bad(
                "solver state last_dt",
                s[2],
                format!("in [0, h²/(4ν) = {dt_lim:.4e}] s"),
            ));
        }
        if s[3] != 0.0 {
            return Err(bad("solver state [3]", s[3], "0 (reserved)".into()));
        }
        let tol = 1e-9 * t.max(1.0);
        for k in 0..self.bodies.len() {
            let r = &s[4 + 11 * k..4 + 11 * (k + 1)];
            if r[0] != 0.0 && r[0] != 1.0 {
                return Err(bad("solver state has_prev", r[0], "0 or 1".into()));
            }
            if r[0] == 1.0 && !(r[1] >= 0.0 && r[1] <= t + tol) {
                return Err(bad(
                    "solver state t_prev",
                    r[1],
                    format!("in [0, t = {t}] s (the time of the last momentum evaluation)"),
                ));
            }
        }
        self.t = t;
        self.steps = s[1] as u64;
        self.last_dt = s[2];
        for (k, b) in self.bodies.iter_mut().enumerate() {
            let r = &s[4 + 11 * k..4 + 11 * (k + 1)];
            b.p_prev = if r[0] != 0.0 {
                Some((r[1], [r[2], r[3], r[4]]))
            } else {
                None
            };
            b.f_proj = [r[5], r[6], r[7]];
            b.f_pen = [r[8], r[9], r[10]];
        }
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
        self.solve_streamfunction();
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
    /// Study only (`examples/body_study.rs`): `true` switches eq. (55a) back to the former implicit
    /// update `u_λ = (u + λfΔt w u_s)/(1 + λfΔt w)` with the paper's force (55c), so that the
    /// former rows of the study can be regenerated (with `surface_offset = 0`, `w = χ`). Not a
    /// parameter: production and validation use the one default representation.
    #[doc(hidden)]
    pub fn set_implicit_penalization(&mut self, on: bool) {
        self.implicit = on;
    }
    /// Effective-surface offset δ = surface_offset · ε of the penalization mask (m).
    pub fn surface_delta(&self) -> f64 {
        self.params.surface_offset * self.eps()
    }

    /// Add a body with a rigid motion; returns its index.
    pub fn add_body(&mut self, shape: Shape, pose: Pose) -> Result<usize, VpmError> {
        let k = self.bodies.len();
        check_pose(&pose)?;
        match &shape {
            Shape::Circle { r } => {
                check(r.is_finite() && *r > 0.0, "radius", *r, "finite and > 0")?
            }
            Shape::Ellipse { a, b } => {
                check(a.is_finite() && *a > 0.0, "a", *a, "finite and > 0")?;
                check(b.is_finite() && *b > 0.0, "b", *b, "finite and > 0")?;
            }
            Shape::Sdf {
                radius: Some(r), ..
            } => check(r.is_finite() && *r > 0.0, "radius", *r, "finite and > 0")?,
            _ => {}
        }
        let mut b = Body::new(shape, pose, &self.grid, self.eps(), k)?;
        b.rasterise(&self.grid, self.eps(), self.surface_delta(), k)?;
        if b.chi.iter().all(|&c| c == 0.0) {
            return Err(VpmError::InvalidParameter {
                name: "body",
                value: format!("{k}"),
                allowed: "a shape covering at least one cell (χ > 0 somewhere on the grid)".into(),
            });
        }
        self.bodies.push(b);
        self.dirty = true;
        Ok(k)
    }

    /// Circle of radius `r` at `(x, y)` with rigid velocity `(vx, vy, omega)`.
    pub fn add_circle(
        &mut self,
        x: f64,
        y: f64,
        r: f64,
        vel: (f64, f64, f64),
    ) -> Result<usize, VpmError> {
        self.add_body(Shape::Circle { r }, moving_pose(x, y, 0.0, vel))
    }

    /// Ellipse with semi-axes `a`, `b` at `(x, y)`, angle `angle` (rad), rigid velocity.
    #[allow(clippy::too_many_arguments)]
    pub fn add_ellipse(
        &mut self,
        x: f64,
        y: f64,
        a: f64,
        b: f64,
        angle: f64,
        vel: (f64, f64, f64),
    ) -> Result<usize, VpmError> {
        self.add_body(Shape::Ellipse { a, b }, moving_pose(x, y, angle, vel))
    }

    /// Move body `k` and set its rigid velocity (cheap: marks the bodies for re-rasterisation at
    /// the next use). Errors if the body would leave the domain.
    #[allow(clippy::too_many_arguments)]
    pub fn set_pose(
        &mut self,
        k: usize,
        x: f64,
        y: f64,
        angle: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> Result<(), VpmError> {
        let count = self.bodies.len();
        let eps = self.eps();
        let b = self
            .bodies
            .get_mut(k)
            .ok_or(VpmError::UnknownBody { index: k, count })?;
        let pose = Pose {
            x,
            y,
            angle,
            vx,
            vy,
            omega,
        };
        check_pose(&pose)?;
        let old = b.pose;
        b.pose = pose;
        if let Err(e) = b.cell_box(&self.grid, eps, k) {
            b.pose = old;
            return Err(e);
        }
        self.dirty = true;
        Ok(())
    }

    /// Forces on body `k` in the last step.
    pub fn body_forces(&self, k: usize) -> Result<BodyForces, VpmError> {
        let b = self.bodies.get(k).ok_or(VpmError::UnknownBody {
            index: k,
            count: self.bodies.len(),
        })?;
        Ok(BodyForces {
            penalization: b.f_pen,
            projection: b.f_proj,
        })
    }

    fn rasterise(&mut self) -> Result<(), VpmError> {
        let (eps, delta) = (self.eps(), self.surface_delta());
        for (k, b) in self.bodies.iter_mut().enumerate() {
            b.rasterise(&self.grid, eps, delta, k)?;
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

    /// `ψ = G∗ω` (+ the background streamfunction, if set) into the workspace (eq. 51).
    fn solve_streamfunction(&mut self) {
        if self.background_only {
            if let Some(bg) = &self.background_psi {
                self.ws.psi_ext.copy_from_slice(bg);
            }
            return;
        }
        self.poisson.solve(&self.ws.omega, &mut self.ws.psi_ext);
        if let Some(bg) = &self.background_psi {
            self.ws
                .psi_ext
                .iter_mut()
                .zip(bg)
                .for_each(|(p, b)| *p += b);
        }
    }

    /// The ghosted streamfunction of the last Poisson solve, `(nx + 2)(ny + 2)` values
    /// ([`crate::poisson::ext_index`]), background included.
    pub fn psi_ext(&self) -> &[f64] {
        &self.ws.psi_ext
    }

    /// The background streamfunction added to every Poisson solve from now on (ghosted layout,
    /// zero when first asked for; allocated on the first call only). A refinement patch's fine
    /// level gets the field of the vorticity outside the patch here (docs/refinement.md).
    pub fn background_psi_mut(&mut self) -> &mut [f64] {
        let n = self.poisson.ext_len();
        self.background_psi.get_or_insert_with(|| vec![0.0; n])
    }

    /// Take the background streamfunction ([`Self::background_psi_mut`]) as the whole `ψ` and skip
    /// the level's own `G∗ω` solve (`true`), or add it to that solve (`false`, the default).
    pub fn set_background_only(&mut self, on: bool) {
        self.background_only = on;
        self.background_psi_mut();
    }

    /// Edit the vorticity in place (a refinement patch's level transfers); `max|ω|` is updated
    /// and a pending step is kept (its velocity is not recomputed).
    pub fn edit_vorticity(&mut self, f: impl FnOnce(&Grid, &mut [f64])) {
        f(&self.grid, &mut self.ws.omega);
        self.omega_max = max_abs(&self.ws.omega);
    }

    /// Make the particle threshold relative to at least `w_max` (`threshold · max(max|ω|,
    /// w_max)`): the levels of a refinement patch cut relative to the largest vorticity of both,
    /// as one solver would.
    pub fn set_cut_reference(&mut self, w_max: f64) {
        self.cut_reference = if w_max.is_finite() {
            w_max.max(0.0)
        } else {
            0.0
        };
    }

    /// Shorten the step prepared by `begin_step` to `min(its Δt, dt)` (two levels of a refinement
    /// patch take one common step); returns the step that `finish_step` will take.
    pub fn shorten_step(&mut self, dt: f64) -> Result<f64, VpmError> {
        let pending = self.pending.as_mut().ok_or(VpmError::InvalidParameter {
            name: "shorten_step",
            value: "no pending step".into(),
            allowed: "a call after begin_step and before finish_step".into(),
        })?;
        check(dt.is_finite() && dt > 0.0, "dt", dt, "finite and > 0")?;
        pending.dt = pending.dt.min(dt);
        Ok(pending.dt)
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
        self.begin(dt.map_or(DtRule::Auto, DtRule::Fixed))
    }

    /// [`Self::begin_step`] with the adaptive step cut by [`next_dt_to`] to land on `t_end`
    /// (`t_end` must be after the current time and pass [`Self::check_target`]).
    pub fn begin_step_to(&mut self, t_end: f64) -> Result<f64, VpmError> {
        self.check_target(t_end)?;
        check(
            t_end > self.t,
            "t_end",
            t_end,
            format!("> t = {:.9e} s", self.t),
        )?;
        self.begin(DtRule::To(t_end))
    }

    fn begin(&mut self, rule: DtRule) -> Result<f64, VpmError> {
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
        self.solve_streamfunction();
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
        let dt = match rule {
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
        };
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
            let beta = (p.lambda_f * dt).min(1.0);
            let update = if self.implicit {
                Update::Implicit(p.lambda_f * dt)
            } else {
                // Eqs. (55c–d) from the velocity before the update (the momentum it removes). The
                // slip u − u_s it removes built up over the previous step (the last update left
                // none inside w), so the rate is β/Δt_prev — as for F_proj = ΔP/Δt_prev (52);
                // dividing by this step's Δt would scale the force with Δt_prev/Δt.
                let dt_slip = if self.last_dt > 0.0 { self.last_dt } else { dt };
                for b in &mut self.bodies {
                    b.f_pen = penalization_force(&grid, b, &ws.u, &ws.v, beta / dt_slip, p.rho_f);
                }
                Update::Explicit(beta)
            };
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
            if self.implicit {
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
        let cut = p.threshold * wmax.max(self.cut_reference);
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

    /// One adaptive step towards `t_end`, cut by [`next_dt_to`] so that the last steps before
    /// `t_end` are never slivers. `Ok(None)` (and no step) once `t_end` is [`reached`];
    /// otherwise the `Δt` taken.
    pub fn step_to(&mut self, t_end: f64) -> Result<Option<f64>, VpmError> {
        crate::flow::Flow::step_towards(self, t_end)
    }

    /// Step with adaptive `Δt` until `t_end` ([`Self::step_to`] until it is reached; the
    /// provided [`crate::flow::Flow::advance`]). Returns the number of steps.
    pub fn advance(&mut self, t_end: f64) -> Result<u64, VpmError> {
        crate::flow::Flow::advance(self, t_end)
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

/// The pose at `(x, y)`, angle `angle` (rad), with rigid velocity `vel = (vx, vy, omega)`.
fn moving_pose(x: f64, y: f64, angle: f64, vel: (f64, f64, f64)) -> Pose {
    Pose {
        x,
        y,
        angle,
        vx: vel.0,
        vy: vel.1,
        omega: vel.2,
    }
}

fn check_pose(p: &Pose) -> Result<(), VpmError> {
    check(p.x.is_finite(), "x", p.x, "finite")?;
    check(p.y.is_finite(), "y", p.y, "finite")?;
    check(p.angle.is_finite(), "angle", p.angle, "finite")?;
    check(p.vx.is_finite(), "vx", p.vx, "finite")?;
    check(p.vy.is_finite(), "vy", p.vy, "finite")?;
    check(p.omega.is_finite(), "omega", p.omega, "finite")
}

#[cfg(test)]
mod tests {
    use super::*;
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
            s.set_pose(k, 0.5, 0.5, 0.0, a * t, 0.0, beta * t).unwrap();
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

    #[test]
    fn next_dt_to_takes_the_rest_evens_out_the_last_steps_and_otherwise_is_adaptive() {
        assert_eq!(next_dt_to(1.0, 0.7), Some(0.7));
        assert_eq!(next_dt_to(1.0, 1.0), Some(1.0));
        assert_eq!(next_dt_to(1.0, 1.5), Some(0.75));
        assert_eq!(next_dt_to(1.0, 9.5), Some(0.95));
        assert_eq!(next_dt_to(1.0, 10.0), Some(1.0));
        assert_eq!(next_dt_to(1.0, 999.5), Some(0.9995));
        assert_eq!(next_dt_to(1.0, 1e3), None);
        // A remainder a rounding error above whole steps: those steps, not one more.
        assert_eq!(next_dt_to(1.0, 1.0 + 1e-13), Some(1.0 + 1e-13));
        assert_eq!(next_dt_to(1.0, 2.0 + 2e-13), Some(1.0 + 1e-13));
        assert_eq!(next_dt_to(1.0, 2.0 + 1e-6), Some(0.5 * (2.0 + 1e-6) / 1.5));
        // Landing on t_end from anywhere: each step ≤ dt_auto and ≥ half of it (or of t_end),
        // never below 9/10 of the step before (no sliver), at most one step more than needed.
        for k in 1..3000 {
            let (mut t, t_end, mut prev, mut n) = (0.0, k as f64 * 7.3e-3, f64::NAN, 0);
            while !reached(t, t_end) {
                let dt = next_dt_to(1.0, t_end - t).unwrap_or(1.0);
                assert!(
                    dt <= 1.0 + 1e-9 && dt >= 0.5 * t_end.min(1.0),
                    "{t_end}: {dt}"
                );
                assert!(
                    n == 0 || dt >= 0.9 * prev * (1.0 - 1e-12),
                    "{t_end}: {prev} -> {dt}"
                );
                prev = dt;
                t += dt;
                n += 1;
            }
            assert!(n as f64 <= t_end.ceil() + 1.0, "{t_end}: {n} steps");
        }
    }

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
