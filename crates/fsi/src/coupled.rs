//! One coupled fluid–structure step of Algorithm 1 (eqs. 51–56) for the N-link snake.
//!
//! Order of operations per step (the paper's, unchanged):
//! 1. `FluidSolver::begin_step`: Poisson (51), time step, projection momenta/forces from
//!    `χⁿ, uⁿ` (52a–b).
//! 2. Hydrodynamic link loads `τ_hyd = F(F_projⁿ⁺¹ + F_penⁿ, M_projⁿ⁺¹ + M_penⁿ)` (53a): forces at
//!    each link CM and moments about it, world frame.
//! 3. MBS step (57) with the joint torques held over the step (53b), `n_sub` sub-steps.
//! 4. Link poses and rigid velocities → `χⁿ⁺¹, u_sⁿ⁺¹` (54a) via `FluidSolver::set_pose`.
//! 5. `FluidSolver::finish_step`: penalization (55a–d), advection–diffusion (56).
//!
//! Links are ellipses with semi-axes `a, b` centred at the link CMs (61) and aligned with θᵢ.

use snake_mbs::{LinkLoads, SnakeMbs, StepWork};
use vpm_core::{reached, FluidSolver};

use crate::error::FsiError;

/// Free stream `U∞(t) = (Vx, −A sin(ωt))` of the paper's current (Sec. VII-A, VIII-A).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Current {
    /// Constant current along x (m/s).
    pub vx: f64,
    /// Amplitude A of the transverse current (m/s).
    pub vy_amp: f64,
    /// Angular frequency ω of the transverse current (rad/s).
    pub vy_freq: f64,
}

impl Current {
    /// `U∞(t)`.
    pub fn at(&self, t: f64) -> (f64, f64) {
        (self.vx, -self.vy_amp * (self.vy_freq * t).sin())
    }
}

/// Hydrodynamic load on one link in the last step: `[Fx, Fy, M]` (N/m, N·m/m), world frame,
/// moment about the link CM, split into its projection (52) and penalization (55c–d) parts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkLoad {
    /// Projection part `F_projⁿ⁺¹, M_projⁿ⁺¹`.
    pub projection: [f64; 3],
    /// Penalization part `F_penⁿ, M_penⁿ` (from the previous step's penalization).
    pub penalization: [f64; 3],
}

impl LinkLoad {
    /// Total load applied to the MBS.
    pub fn total(&self) -> [f64; 3] {
        [
            self.projection[0] + self.penalization[0],
            self.projection[1] + self.penalization[1],
            self.projection[2] + self.penalization[2],
        ]
    }
}

/// Joint controller (13) evaluated inside the coupled loop at every fluid step, without the drag
/// cancellation terms (Sec. VI-C (i)): `u = m (DDᵀ)⁻¹ [φ̈d − Kφ1 (φ̇ − φ̇d) − Kφ2 (φ − φd)]`.
///
/// The references are given at `t0` with their first two derivatives and extrapolated to second
/// order inside the control period, so the stiff joint loop is closed at the fluid rate while the
/// outer (Python) loops run once per control period.
#[derive(Debug, Clone)]
pub struct JointPd {
    /// `m (DDᵀ)⁻¹`, row-major (N−1)×(N−1).
    scale: Vec<f64>,
    kp: f64,
    kd: f64,
    t0: f64,
    phi_d: Vec<f64>,
    phi_d_dot: Vec<f64>,
    phi_d_ddot: Vec<f64>,
    u_max: f64,
    // scratch
    phi: Vec<f64>,
    phi_dot: Vec<f64>,
    ubar: Vec<f64>,
}

impl JointPd {
    /// Joint law with model mass `m`, gains `Kφ1 = kd`, `Kφ2 = kp`, torque bound `u_max`.
    pub fn new(n_links: usize, m: f64, kd: f64, kp: f64, u_max: f64) -> Result<Self, FsiError> {
        for (name, v) in [("m", m), ("k_phi1", kd), ("k_phi2", kp), ("u_max", u_max)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FsiError::Invalid {
                    name,
                    value: v,
                    allowed: "finite and > 0",
                });
            }
        }
        let mats = snake_mbs::SnakeMatrices::new(n_links).map_err(|e| FsiError::Mbs(e.into()))?;
        let n = n_links - 1;
        let scale = (0..n * n)
            .map(|k| m * mats.ddt_inv[(k / n, k % n)])
            .collect();
        let z = || vec![0.0; n];
        Ok(Self {
            scale,
            kp,
            kd,
            t0: 0.0,
            phi_d: z(),
            phi_d_dot: z(),
            phi_d_ddot: z(),
            u_max,
            phi: z(),
            phi_dot: z(),
            ubar: z(),
        })
    }

    /// New references `φd, φ̇d, φ̈d` valid from time `t0`.
    pub fn set_reference(
        &mut self,
        t0: f64,
        phi_d: &[f64],
        phi_d_dot: &[f64],
        phi_d_ddot: &[f64],
    ) -> Result<(), FsiError> {
        let n = self.phi_d.len();
        for (name, v) in [
            ("phi_d", phi_d),
            ("phi_d_dot", phi_d_dot),
            ("phi_d_ddot", phi_d_ddot),
        ] {
            if v.len() != n {
                return Err(FsiError::Invalid {
                    name,
                    value: v.len() as f64,
                    allowed: "of length N-1",
                });
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(FsiError::Invalid {
                    name,
                    value: *x,
                    allowed: "finite",
                });
            }
        }
        self.t0 = t0;
        self.phi_d.copy_from_slice(phi_d);
        self.phi_d_dot.copy_from_slice(phi_d_dot);
        self.phi_d_ddot.copy_from_slice(phi_d_ddot);
        Ok(())
    }

    /// Torques for the snake's current state at time `t`, written into `u`; saturated at ±u_max.
    fn torques(&mut self, snake: &SnakeMbs, t: f64, u: &mut [f64]) {
        let th = snake.state().theta.as_slice();
        let thd = snake.state().theta_dot.as_slice();
        snake_mbs::kinematics::joint_angles(th, &mut self.phi);
        snake_mbs::kinematics::joint_angles(thd, &mut self.phi_dot);
        let tau = t - self.t0;
        for i in 0..self.phi.len() {
            let (p, v, a) = (self.phi_d[i], self.phi_d_dot[i], self.phi_d_ddot[i]);
            let pd = p + v * tau + 0.5 * a * tau * tau;
            let vd = v + a * tau;
            self.ubar[i] = a - self.kd * (self.phi_dot[i] - vd) - self.kp * (self.phi[i] - pd);
        }
        let n = self.phi.len();
        for (i, ui) in u.iter_mut().enumerate() {
            let row = &self.scale[i * n..(i + 1) * n];
            let v: f64 = row.iter().zip(&self.ubar).map(|(s, b)| s * b).sum();
            *ui = v.clamp(-self.u_max, self.u_max);
        }
    }
}

/// How a coupled step chooses its `Δt` (see `FluidSolver::begin_step`).
#[derive(Debug, Clone, Copy)]
enum Dt {
    /// `None`: adaptive; `Some(dt)`: the caller's step (checked against the fluid's limits).
    Given(Option<f64>),
    /// Adaptive, cut by `vpm_core::next_dt_to` to land on this time without a sliver.
    To(f64),
}

/// The coupled fluid + multibody simulation. Owns both solvers; allocation-free per step.
pub struct CoupledSim {
    fluid: FluidSolver,
    snake: SnakeMbs,
    links: Vec<usize>,
    current: Current,
    n_sub: usize,
    check_overlap: bool,
    loads: Vec<LinkLoad>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    tau: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    ang: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    om: Vec<f64>,
    work: StepWork,
    joint_work_total: f64,
    external_work_total: f64,
    pd: Option<JointPd>,
    u: Vec<f64>,
}

impl CoupledSim {
    /// Couple `fluid` and `snake`: one ellipse body per link is added to `fluid` at the snake's
    /// current pose (existing fluid bodies, e.g. fixed obstacles, stay as they are).
    pub fn new(
        mut fluid: FluidSolver,
        snake: SnakeMbs,
        current: Current,
    ) -> Result<Self, FsiError> {
        let n = snake.n_links();
        let g = *snake.geometry();
        let (mut x, mut y, mut ang) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut vx, mut vy, mut om) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        snake.link_poses_into(&mut x, &mut y, &mut ang);
        snake.link_velocities_into(&mut vx, &mut vy, &mut om);
        let mut links = Vec::with_capacity(n);
        for i in 0..n {
            links.push(fluid.add_ellipse(x[i], y[i], g.a, g.b, ang[i], (vx[i], vy[i], om[i]))?);
        }
        let (ux, uy) = current.at(fluid.t());
        fluid.set_free_stream(ux, uy)?;
        let z = || vec![0.0; n];
        let sim = Self {
            fluid,
            snake,
            links,
            current,
            n_sub: 1,
            check_overlap: true,
            loads: vec![LinkLoad::default(); n],
            fx: z(),
            fy: z(),
            tau: z(),
            x,
            y,
            ang,
            vx,
            vy,
            om,
            work: StepWork::default(),
            joint_work_total: 0.0,
            external_work_total: 0.0,
            pd: None,
            u: vec![0.0; n - 1],
        };
        sim.overlap()?;
        Ok(sim)
    }

    /// Number of MBS sub-steps per fluid step (≥ 1).
    pub fn set_substeps(&mut self, n_sub: usize) -> Result<(), FsiError> {
        if n_sub == 0 {
            return Err(FsiError::Invalid {
                name: "n_sub",
                value: 0.0,
                allowed: "an integer >= 1",
            });
        }
        self.n_sub = n_sub;
        Ok(())
    }

    /// Enable/disable the non-adjacent link overlap check (on by default).
    pub fn set_overlap_check(&mut self, on: bool) {
        self.check_overlap = on;
    }

    /// The fluid solver (fields, obstacles, forces on obstacles).
    pub fn fluid(&self) -> &FluidSolver {
        &self.fluid
    }

    /// Mutable fluid solver (e.g. to add a fixed obstacle before the run).
    pub fn fluid_mut(&mut self) -> &mut FluidSolver {
        &mut self.fluid
    }

    /// The multibody model.
    pub fn snake(&self) -> &SnakeMbs {
        &self.snake
    }

    /// Mutable multibody model (e.g. `set_state`); the link bodies follow at the next step.
    pub fn snake_mut(&mut self) -> &mut SnakeMbs {
        &mut self.snake
    }

    /// Fluid body index of each link.
    pub fn link_bodies(&self) -> &[usize] {
        &self.links
    }

    /// Simulation time (s).
    pub fn t(&self) -> f64 {
        self.fluid.t()
    }

    /// The current.
    pub fn current(&self) -> Current {
        self.current
    }

    /// Hydrodynamic loads applied in the last step, per link.
    pub fn loads(&self) -> &[LinkLoad] {
        &self.loads
    }

    /// Work of the joint torques and of the hydrodynamic loads in the last step (J/m).
    pub fn last_work(&self) -> StepWork {
        self.work
    }

    /// Accumulated joint work and hydrodynamic work since construction (J/m).
    pub fn total_work(&self) -> (f64, f64) {
        (self.joint_work_total, self.external_work_total)
    }

    /// The coupled state besides ω and the MBS [`snake_mbs::State`], for exact checkpoints:
    /// `[fluid state…, MBS aux…, work (2), loads (6 N)]` with the fluid part from
    /// `FluidSolver::export_state` and the MBS part from `SnakeMbs::export_aux`.
    pub fn export_state(&self) -> Vec<f64> {
        let mut v = Vec::new();
        self.fluid.export_state(&mut v);
        v.extend(self.snake.export_aux());
        v.push(self.joint_work_total);
        v.push(self.external_work_total);
        for l in &self.loads {
            v.extend_from_slice(&l.projection);
            v.extend_from_slice(&l.penalization);
        }
        v
    }

    /// Inverse of [`Self::export_state`]; call after restoring ω and the MBS state.
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), FsiError> {
        let nf = self.fluid.state_len();
        let n = self.snake.n_links();
        let want = nf + (1 + 3 * n) + 2 + 6 * n;
        if s.len() != want {
            return Err(FsiError::Invalid {
                name: "coupled state length",
                value: s.len() as f64,
                allowed: "as exported",
            });
        }
        if let Some(i) = s.iter().position(|v| !v.is_finite()) {
            return Err(FsiError::Invalid {
                name: "coupled state value",
                value: s[i],
                allowed: "finite (every entry)",
            });
        }
        // Consistency: the state's time is the time set with the vorticity (`set_vorticity(ω,
        // t)` comes first), and the MBS clock (reset by `set_state`) cannot run ahead of it.
        let t = s[0];
        let tol = 1e-9 * t.abs().max(1.0);
        if (t - self.fluid.t()).abs() > tol {
            return Err(FsiError::Invalid {
                name: "coupled state time",
                value: t,
                allowed: "equal to the fluid time set with the vorticity of the same checkpoint \
                          (call set_vorticity(omega, t) first)",
            });
        }
        let t_mbs = s[nf];
        if !(0.0..=t + tol).contains(&t_mbs) {
            return Err(FsiError::Invalid {
                name: "coupled state MBS time",
                value: t_mbs,
                allowed: "in [0, t] (the MBS clock starts at set_state and runs with the fluid)",
            });
        }
        self.fluid.import_state(&s[..nf])?;
        self.snake.import_aux(&s[nf..nf + 1 + 3 * n])?;
        let mut k = nf + 1 + 3 * n;
        self.joint_work_total = s[k];
        self.external_work_total = s[k + 1];
        k += 2;
        for l in self.loads.iter_mut() {
            l.projection.copy_from_slice(&s[k..k + 3]);
            l.penalization.copy_from_slice(&s[k + 3..k + 6]);
            k += 6;
        }
        Ok(())
    }

    /// Approximate overlap test of non-adjacent links: centres closer than `a + b`.
    fn overlap(&self) -> Result<(), FsiError> {
        if !self.check_overlap {
            return Ok(());
        }
        let g = self.snake.geometry();
        let lim2 = (g.a + g.b) * (g.a + g.b);
        let n = self.x.len();
        for i in 0..n {
            for j in i + 2..n {
                let (dx, dy) = (self.x[i] - self.x[j], self.y[i] - self.y[j]);
                if dx * dx + dy * dy < lim2 {
                    return Err(FsiError::Overlap {
                        i,
                        j,
                        t: self.fluid.t(),
                    });
                }
            }
        }
        Ok(())
    }

    /// One coupled step with joint torques `u` (N−1) held over it; `dt = None` uses the fluid's
    /// adaptive step (LCFL, diffusion bound, Δt_max). Returns the Δt taken.
    pub fn step(&mut self, u: &[f64], dt: Option<f64>) -> Result<f64, FsiError> {
        self.with_held(u, |sim, held| {
            sim.step_with(Dt::Given(dt), &mut |_, _, _| {}, held)
        })
    }

    /// Run `f` with the torque buffer holding `u` (checked to be N−1 long).
    fn with_held<R>(
        &mut self,
        u: &[f64],
        f: impl FnOnce(&mut Self, &mut [f64]) -> Result<R, FsiError>,
    ) -> Result<R, FsiError> {
        if u.len() != self.u.len() {
            return Err(FsiError::Invalid {
                name: "joint_torques",
                value: u.len() as f64,
                allowed: "of length N-1",
            });
        }
        let mut held = std::mem::take(&mut self.u);
        held.copy_from_slice(u);
        let res = f(self, &mut held);
        self.u = held;
        res
    }

    /// One coupled step; `torques(snake, t, u)` is called before each of the `n_sub` MBS
    /// sub-steps (the hydrodynamic loads are held over the fluid step). Closing a stiff joint
    /// loop per sub-step is what keeps it stable: Table II's joint gains scaled by `m (DDᵀ)⁻¹`
    /// give joint-space rates of order 10⁴ 1/s against link inertias of 10⁻⁴ kg·m²/m.
    fn step_with(
        &mut self,
        dt: Dt,
        torques: &mut dyn FnMut(&SnakeMbs, f64, &mut [f64]),
        u: &mut [f64],
    ) -> Result<f64, FsiError> {
        let (ux, uy) = self.current.at(self.fluid.t());
        self.fluid.set_free_stream(ux, uy)?;
        let dt = match dt {
            Dt::Given(dt) => self.fluid.begin_step(dt)?,
            Dt::To(t_end) => self.fluid.begin_step_to(t_end)?,
        };
        for (k, &b) in self.links.iter().enumerate() {
            let f = self.fluid.body_forces(b)?;
            let load = LinkLoad {
                projection: f.projection,
                penalization: f.penalization,
            };
            let tot = load.total();
            self.loads[k] = load;
            self.fx[k] = tot[0];
            self.fy[k] = tot[1];
            self.tau[k] = tot[2];
        }
        let loads = LinkLoads {
            fx: &self.fx,
            fy: &self.fy,
            torque: &self.tau,
        };
        let h = dt / self.n_sub as f64;
        let t0 = self.fluid.t();
        let mut work = StepWork::default();
        for s in 0..self.n_sub {
            torques(&self.snake, t0 + s as f64 * h, u);
            let w = self.snake.step(h, loads, u, 1)?;
            work.joint += w.joint;
            work.external += w.external;
        }
        self.work = work;
        self.joint_work_total += work.joint;
        self.external_work_total += work.external;
        self.sync_bodies()?;
        self.overlap()?;
        self.fluid.finish_step()?;
        Ok(dt)
    }

    /// Copy the link poses and rigid velocities into the fluid bodies (54a).
    pub fn sync_bodies(&mut self) -> Result<(), FsiError> {
        self.snake
            .link_poses_into(&mut self.x, &mut self.y, &mut self.ang);
        self.snake
            .link_velocities_into(&mut self.vx, &mut self.vy, &mut self.om);
        for (k, &b) in self.links.iter().enumerate() {
            self.fluid.set_pose(
                b,
                self.x[k],
                self.y[k],
                self.ang[k],
                self.vx[k],
                self.vy[k],
                self.om[k],
            )?;
        }
        Ok(())
    }

    /// Install the in-loop joint controller (see [`JointPd`]).
    pub fn set_joint_pd(&mut self, pd: JointPd) -> Result<(), FsiError> {
        if pd.phi.len() + 1 != self.snake.n_links() {
            return Err(FsiError::Invalid {
                name: "joint controller size",
                value: pd.phi.len() as f64,
                allowed: "N-1 joints",
            });
        }
        self.pd = Some(pd);
        Ok(())
    }

    /// The in-loop joint controller, if installed.
    pub fn joint_pd_mut(&mut self) -> Option<&mut JointPd> {
        self.pd.as_mut()
    }

    /// Joint torques applied in the last step.
    pub fn last_torques(&self) -> &[f64] {
        &self.u
    }

    /// Step until `t_end` with the in-loop joint controller computing the torques every step.
    pub fn advance_pd(&mut self, t_end: f64) -> Result<u64, FsiError> {
        let mut pd = self.pd.take().ok_or(FsiError::Invalid {
            name: "joint controller",
            value: 0.0,
            allowed: "installed with set_joint_pd before advance_pd",
        })?;
        let mut u = std::mem::take(&mut self.u);
        let res = self.advance_with(t_end, &mut |snake, t, u| pd.torques(snake, t, u), &mut u);
        self.u = u;
        self.pd = Some(pd);
        res
    }

    /// Step until `t_end` with the joint torques `u` held (one control period). The last steps
    /// are cut by `vpm_core::next_dt_to` to land on `t_end` without a sliver step. Returns the
    /// number of steps.
    pub fn advance(&mut self, t_end: f64, u: &[f64]) -> Result<u64, FsiError> {
        self.with_held(u, |sim, held| {
            sim.advance_with(t_end, &mut |_, _, _| {}, held)
        })
    }

    /// `t_end` must be finite and within `vpm_core::solver::MAX_STEPS` adaptive steps
    /// (`FluidSolver::check_target`). The step rule is the fluid's own (`begin_step_to`): the
    /// adaptive step of the current velocity, cut within two steps of `t_end` so that the
    /// projection force `ΔP/Δt` (52) never divides by a sliver and kicks the links.
    fn advance_with(
        &mut self,
        t_end: f64,
        torques: &mut dyn FnMut(&SnakeMbs, f64, &mut [f64]),
        u: &mut [f64],
    ) -> Result<u64, FsiError> {
        self.fluid.check_target(t_end)?;
        let mut steps = 0;
        while !reached(self.fluid.t(), t_end) {
            self.step_with(Dt::To(t_end), torques, u)?;
            steps += 1;
        }
        Ok(steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_mbs::{AddedMass, LinkGeometry};
    use vpm_core::{Grid, Params};

    fn sim() -> CoupledSim {
        let g = Grid::new(64, 32, 1.0, 0.5, (0.0, 0.0)).unwrap();
        let mut p = Params::new(1e-4);
        p.dt_max = 1e-3;
        let fluid = FluidSolver::new(g, p).unwrap();
        let geom = LinkGeometry::new(0.03125, 0.00625, 0.01, 1000.0).unwrap();
        let mut snake = SnakeMbs::new(3, geom, AddedMass::default()).unwrap();
        let mut st = snake.state().clone();
        st.p_cm = nalgebra::Vector2::new(0.5, 0.25);
        snake.set_state(st).unwrap();
        let cur = Current {
            vx: 0.05,
            ..Default::default()
        };
        CoupledSim::new(fluid, snake, cur).unwrap()
    }

    #[test]
    fn advance_lands_on_a_non_multiple_target_without_a_sliver_and_rejects_bad_targets() {
        let mut c = sim();
        let t_end = 10.0005e-3; // not a multiple of any step
        let n = c.advance(t_end, &[0.0; 2]).unwrap();
        assert!((c.t() - t_end).abs() < 1e-15, "{} {n}", c.t());
        for bad in [f64::NAN, f64::INFINITY, 1e300] {
            assert!(c.advance(bad, &[0.0; 2]).is_err(), "{bad}");
        }
        assert_eq!(c.t(), t_end);
        // The last step is at least half the adaptive step the flow allows now (no sliver).
        let last = c.fluid().last_dt();
        let dt_auto = c.fluid_mut().begin_step(None).unwrap();
        assert!(last > 0.5 * dt_auto, "{last} vs {dt_auto} ({n} steps)");
    }

    #[test]
    fn import_state_checks_values_and_time_consistency() {
        let mut c = sim();
        c.advance(3e-3, &[0.0; 2]).unwrap();
        let s = c.export_state();
        c.import_state(&s).unwrap();
        let mut b = s.clone();
        b[0] = 1e300;
        assert!(c.import_state(&b).is_err());
        b[0] = s[0] + 1.0;
        let e = c.import_state(&b).unwrap_err().to_string();
        assert!(e.contains("time"), "{e}");
        let mut b = s.clone();
        let nf = c.fluid().state_len();
        b[nf] = s[0] + 1.0; // MBS clock ahead of the fluid
        assert!(c.import_state(&b).is_err());
        let mut b = s.clone();
        *b.last_mut().unwrap() = f64::NAN;
        assert!(c.import_state(&b).is_err());
        assert_eq!(c.export_state(), s, "refused imports change nothing");
    }
}
