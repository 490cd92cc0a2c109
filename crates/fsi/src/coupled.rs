//! The coupled simulation: the order of one fluid–structure step of Algorithm 1 (eqs. 51–56)
//! for the N-link snake (57)–(62).
//!
//! Order of operations per step (the paper's, unchanged):
//! 1. Free stream `U∞(tⁿ)` of the current ([`crate::current`]), then `FluidSolver::begin_step`:
//!    Poisson (51), time step, projection momenta/forces from `χⁿ, uⁿ` (52a–b).
//! 2. Hydrodynamic link loads `τ_hyd = F(F_projⁿ⁺¹ + F_penⁿ, M_projⁿ⁺¹ + M_penⁿ)` (53a)
//!    ([`crate::loads`]): forces at each link CM and moments about it, world frame.
//! 3. MBS step (57) with the loads held over the step (53b), `n_sub` sub-steps; the joint torques
//!    are held too, or recomputed by the joint law (13) ([`crate::joint_law`]) before each
//!    sub-step. The added-mass correction (`snake_mbs::AddedMass`) is held with the loads: the
//!    sub-steps run inside `SnakeMbs::begin_coupling_step`/`end_coupling_step`, so all of them
//!    add `m_a āⁿ⁻¹`, the mean link accelerations of the previous fluid step that the fluid's
//!    lagged reaction in (52)–(53a) answers, and the end refreshes it with this step's mean.
//! 4. Link poses (61) and rigid velocities → `χⁿ⁺¹, u_sⁿ⁺¹` (54a) via `FluidSolver::set_pose`.
//! 5. `FluidSolver::finish_step`: penalization (55a–d), advection–diffusion (56).
//!
//! Links are ellipses with semi-axes `a, b` centred at the link CMs (61) and aligned with θᵢ.
//! Elastically mounted bodies ([`crate::spring_body`], e.g. a passive cylinder in the snake's
//! wake) take part in the same step: their loads are gathered with the links' in 2, their mount
//! equations advanced over Δt beside the MBS in 3, their poses given to the fluid in 4.
//! Exact checkpoints of the coupled state are in [`crate::checkpoint`].

use snake_mbs::{MbsError, SnakeMbs, StepWork};
use std::time::{Duration, Instant};
use vpm_core::{reached, Flow, FluidSolver, Pose};

use crate::current::Current;
use crate::error::FsiError;
use crate::joint_law::JointPd;
use crate::loads::{HydroLoads, LinkLoad};
use crate::spring_body::{Placement, SpringBodies, SpringMount};
use vpm_core::Shape;

/// How a coupled step chooses its `Δt` (see `FluidSolver::begin_step`).
#[derive(Debug, Clone, Copy)]
enum Dt {
    /// `None`: adaptive; `Some(dt)`: the caller's step (checked against the fluid's limits).
    Given(Option<f64>),
    /// Adaptive, cut by `vpm_core::next_dt_to` to land on this time without a sliver.
    To(f64),
}

/// The coupled fluid + multibody simulation. Owns both solvers; allocation-free per step.
/// The fluid is any [`Flow`]: the one-level `FluidSolver` (default) or the locally refined
/// `vpm_core::PatchedSolver` (docs/refinement.md).
pub struct CoupledSim<F: Flow = FluidSolver> {
    pub(crate) fluid: F,
    pub(crate) snake: SnakeMbs,
    links: Vec<usize>,
    current: Current,
    n_sub: usize,
    check_overlap: bool,
    pub(crate) loads: HydroLoads,
    x: Vec<f64>,
    y: Vec<f64>,
    ang: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    om: Vec<f64>,
    work: StepWork,
    pub(crate) joint_work_total: f64,
    pub(crate) external_work_total: f64,
    pd: Option<JointPd>,
    u: Vec<f64>,
    pub(crate) springs: SpringBodies,
}

impl<F: Flow> CoupledSim<F> {
    /// Couple `fluid` and `snake`: one ellipse body per link is added to `fluid` at the snake's
    /// current pose (existing fluid bodies, e.g. fixed obstacles, stay as they are).
    pub fn new(mut fluid: F, snake: SnakeMbs, current: Current) -> Result<Self, FsiError> {
        let n = snake.n_links();
        let g = *snake.geometry();
        let (mut x, mut y, mut ang) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut vx, mut vy, mut om) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        snake.link_poses_into(&mut x, &mut y, &mut ang);
        snake.link_velocities_into(&mut vx, &mut vy, &mut om);
        let mut links = Vec::with_capacity(n);
        for i in 0..n {
            let pose = Pose {
                x: x[i],
                y: y[i],
                angle: ang[i],
                vx: vx[i],
                vy: vy[i],
                omega: om[i],
            };
            links.push(fluid.add_body(Shape::Ellipse { a: g.a, b: g.b }, pose)?);
        }
        let (ux, uy) = current.at(fluid.t());
        fluid.set_free_stream(ux, uy)?;
        let sim = Self {
            fluid,
            snake,
            links,
            current,
            n_sub: 1,
            check_overlap: true,
            loads: HydroLoads::new(n),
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
            springs: SpringBodies::default(),
        };
        sim.overlap()?;
        Ok(sim)
    }

    /// Number of MBS sub-steps per fluid step, in `[1, snake_mbs::MAX_SUBSTEPS]`.
    pub fn set_substeps(&mut self, n_sub: usize) -> Result<(), FsiError> {
        if !(1..=snake_mbs::MAX_SUBSTEPS).contains(&n_sub) {
            return Err(FsiError::Mbs(MbsError::SubSteps {
                given: n_sub,
                max: snake_mbs::MAX_SUBSTEPS,
            }));
        }
        self.n_sub = n_sub;
        Ok(())
    }

    /// Enable/disable the non-adjacent link overlap check (on by default).
    pub fn set_overlap_check(&mut self, on: bool) {
        self.check_overlap = on;
    }

    /// The fluid solver (fields, obstacles, forces on obstacles).
    pub fn fluid(&self) -> &F {
        &self.fluid
    }

    /// Mutable fluid solver (e.g. to add a fixed obstacle before the run).
    pub fn fluid_mut(&mut self) -> &mut F {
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

    /// Add an elastically mounted body (see [`SpringBodies::add`]); it is coupled in every
    /// following step. Returns its index among the spring bodies.
    pub fn add_spring_body(
        &mut self,
        shape: Shape,
        mount: SpringMount,
        at: Placement,
    ) -> Result<usize, FsiError> {
        self.springs.add(&mut self.fluid, shape, mount, at)
    }

    /// The elastically mounted bodies.
    pub fn spring_bodies(&self) -> &SpringBodies {
        &self.springs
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
        self.loads.split()
    }

    /// The free stream `U∞(t)` of the current at time `t` (what the fluid is given at a step
    /// starting at `t`, (51)).
    pub fn free_stream(&self, t: f64) -> (f64, f64) {
        self.current.at(t)
    }

    /// Work of the joint torques and of the hydrodynamic loads in the last step (J/m).
    pub fn last_work(&self) -> StepWork {
        self.work
    }

    /// Accumulated joint work and hydrodynamic work since construction (J/m).
    pub fn total_work(&self) -> (f64, f64) {
        (self.joint_work_total, self.external_work_total)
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
            vpm_core::par::on_worker(|| sim.step_with(Dt::Given(dt), &mut |_, _, _| {}, held))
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
    ///
    /// The added-mass correction is held with the loads (53b) over the sub-steps: the loads
    /// `τ_hyd` of (53a) carry the fluid's reaction to the links' mean acceleration over the
    /// previous fluid step (the projection force ΔP/Δt of (52a–b) and the penalization force of
    /// (55c–d), both from velocities set at the end of that step, (54a)), so the correction
    /// `m_a āⁿ⁻¹` that cancels it in (57) must be that same mean, held, and not refreshed per
    /// sub-step (which for n_sub = 10 turns the correction off in effect: see
    /// `snake_mbs::AddedMass` and `tests/added_mass.rs`).
    fn step_with(
        &mut self,
        dt: Dt,
        torques: &mut (dyn FnMut(&SnakeMbs, f64, &mut [f64]) + Send),
        u: &mut [f64],
    ) -> Result<f64, FsiError> {
        let (ux, uy) = self.current.at(self.fluid.t());
        self.fluid.set_free_stream(ux, uy)?;
        let dt = match dt {
            Dt::Given(dt) => self.fluid.begin_step(dt)?,
            Dt::To(t_end) => self.fluid.begin_step_to(t_end)?,
        };
        self.loads.gather(&self.fluid, &self.links)?;
        self.springs.gather(&self.fluid)?;
        let loads = self.loads.mbs();
        let h = dt / self.n_sub as f64;
        let t0 = self.fluid.t();
        let mut work = StepWork::default();
        let mut result = Ok(());
        self.snake.begin_coupling_step();
        for s in 0..self.n_sub {
            torques(&self.snake, t0 + s as f64 * h, u);
            match self.snake.step(h, loads, u, 1) {
                Ok(w) => {
                    work.joint += w.joint;
                    work.external += w.external;
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.snake.end_coupling_step();
        result?;
        self.springs.advance(dt);
        self.work = work;
        self.joint_work_total += work.joint;
        self.external_work_total += work.external;
        self.sync_bodies()?;
        self.overlap()?;
        self.fluid.finish_step()?;
        Ok(dt)
    }

    /// Copy the link poses and rigid velocities, and those of the spring bodies, into the fluid
    /// bodies (54a).
    pub fn sync_bodies(&mut self) -> Result<(), FsiError> {
        self.snake
            .link_poses_into(&mut self.x, &mut self.y, &mut self.ang);
        self.snake
            .link_velocities_into(&mut self.vx, &mut self.vy, &mut self.om);
        for (k, &b) in self.links.iter().enumerate() {
            self.fluid.set_pose(
                b,
                Pose::moving(
                    self.x[k],
                    self.y[k],
                    self.ang[k],
                    (self.vx[k], self.vy[k], self.om[k]),
                ),
            )?;
        }
        self.springs.push(&mut self.fluid)
    }

    /// Install the in-loop joint controller (see [`JointPd`]).
    pub fn set_joint_pd(&mut self, pd: JointPd) -> Result<(), FsiError> {
        if pd.n_joints() + 1 != self.snake.n_links() {
            return Err(FsiError::Invalid {
                name: "joint controller size",
                value: pd.n_joints() as f64,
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
        self.advance_pd_for(t_end, None).map(|(n, _)| n)
    }

    /// [`Self::advance_pd`] for at most `budget` of wall time (`None`: until `t_end`): returns
    /// the steps taken and whether `t_end` was reached. Calling it again continues with the same
    /// steps as one uninterrupted call (an interruptible run checks for Ctrl-C in between).
    pub fn advance_pd_for(
        &mut self,
        t_end: f64,
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError> {
        let mut pd = self.pd.take().ok_or(FsiError::Invalid {
            name: "joint controller",
            value: 0.0,
            allowed: "installed with set_joint_pd before advance_pd",
        })?;
        let mut u = std::mem::take(&mut self.u);
        let res = self.advance_with(
            t_end,
            &mut |snake, t, u| pd.torques(snake, t, u),
            &mut u,
            budget,
        );
        self.u = u;
        self.pd = Some(pd);
        res
    }

    /// Step until `t_end` with the joint torques `u` held (one control period). The last steps
    /// are cut by `vpm_core::next_dt_to` to land on `t_end` without a sliver step. Returns the
    /// number of steps.
    pub fn advance(&mut self, t_end: f64, u: &[f64]) -> Result<u64, FsiError> {
        self.advance_for(t_end, u, None).map(|(n, _)| n)
    }

    /// [`Self::advance`] for at most `budget` of wall time, as [`Self::advance_pd_for`].
    pub fn advance_for(
        &mut self,
        t_end: f64,
        u: &[f64],
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError> {
        self.with_held(u, |sim, held| {
            sim.advance_with(t_end, &mut |_, _, _| {}, held, budget)
        })
    }

    /// `t_end` must be finite and within `vpm_core::solver::MAX_STEPS` adaptive steps
    /// (`FluidSolver::check_target`). The step rule is the fluid's own (`begin_step_to`): the
    /// adaptive step of the current velocity, cut within two steps of `t_end` so that the
    /// projection force `ΔP/Δt` (52) never divides by a sliver and kicks the links.
    fn advance_with(
        &mut self,
        t_end: f64,
        torques: &mut (dyn FnMut(&SnakeMbs, f64, &mut [f64]) + Send),
        u: &mut [f64],
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError> {
        self.fluid.check_target(t_end)?;
        let start = Instant::now();
        // The whole loop on a pool worker: the fluid's parallel loops then split in place
        // instead of handing off from this thread (`vpm_core::par::on_worker`).
        vpm_core::par::on_worker(|| {
            let mut steps = 0;
            while !reached(self.fluid.t(), t_end) {
                if budget.is_some_and(|b| start.elapsed() >= b) {
                    return Ok((steps, false));
                }
                self.step_with(Dt::To(t_end), torques, u)?;
                steps += 1;
            }
            Ok((steps, true))
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use snake_mbs::{AddedMass, LinkGeometry};
    use vpm_core::{Grid, Params};

    pub(crate) fn sim() -> CoupledSim {
        sim_in(Current {
            vx: 0.05,
            ..Default::default()
        })
    }

    fn sim_in(cur: Current) -> CoupledSim {
        let g = Grid::new(64, 32, 1.0, 0.5, (0.0, 0.0)).unwrap();
        let mut p = Params::new(1e-4);
        p.dt_max = 1e-3;
        let fluid = FluidSolver::new(g, p).unwrap();
        let geom = LinkGeometry::new(0.03125, 0.00625, 0.01, 1000.0).unwrap();
        let mut snake = SnakeMbs::new(3, geom, AddedMass::default()).unwrap();
        let mut st = snake.state().clone();
        st.p_cm = nalgebra::Vector2::new(0.5, 0.25);
        snake.set_state(st).unwrap();
        CoupledSim::new(fluid, snake, cur).unwrap()
    }

    #[test]
    fn each_step_gives_the_fluid_the_current_at_its_start() {
        let cur = Current {
            vx: 0.05,
            vy_amp: 0.01,
            vy_freq: 300.0,
        };
        let mut c = sim_in(cur);
        assert_eq!(c.current(), cur);
        assert_eq!(c.fluid().free_stream(), cur.at(0.0));
        for _ in 0..3 {
            let t0 = c.t();
            c.step(&[0.0; 2], None).unwrap();
            assert_eq!(c.fluid().free_stream(), cur.at(t0));
            assert_eq!(c.free_stream(t0), cur.at(t0));
        }
        assert_ne!(c.fluid().free_stream().1, 0.0);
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

    /// The 3-link snake of `sim_in`, straight and broadside, pushed by the current for 30 ms with
    /// zero torques, on a fluid
    /// built by `fluid`: the CM velocity.
    fn drift<F: Flow>(fluid: F) -> nalgebra::Vector2<f64> {
        let geom = LinkGeometry::new(0.03125, 0.00625, 0.01, 1000.0).unwrap();
        let mut snake = SnakeMbs::new(3, geom, AddedMass::default()).unwrap();
        let mut st = snake.state().clone();
        st.p_cm = nalgebra::Vector2::new(0.5, 0.25);
        st.theta = nalgebra::DVector::from_element(3, std::f64::consts::FRAC_PI_2);
        snake.set_state(st).unwrap();
        let cur = Current {
            vx: 0.05,
            ..Default::default()
        };
        let mut c = CoupledSim::new(fluid, snake, cur).unwrap();
        c.advance(0.03, &[0.0; 2]).unwrap();
        c.snake().state().p_cm_dot
    }

    #[test]
    fn a_patched_fluid_reproduces_the_fine_grid_while_the_vorticity_stays_in_the_patch() {
        // 30 ms: the vorticity the links make stays well inside the fine-owned cells, the coarse
        // level holds none, so the patch's velocity is the fine grid's own free-space solution
        // (same spacing, same discrete kernel) and the coupled run is the one-level fine run to
        // rounding. The coarse grid alone (2b/h = 0.4) is unstable here.
        let mut p = Params::new(1e-4);
        p.dt_max = 1e-3;
        let grid = |n: usize| Grid::new(2 * n, n, 1.0, 0.5, (0.0, 0.0)).unwrap();
        let fine = drift(FluidSolver::new(grid(64), p).unwrap());
        // Patch ×2 over x ∈ [0.25, 0.75], y ∈ [0.03125, 0.46875] of the 64 × 32 grid.
        let patched =
            drift(vpm_core::PatchedSolver::new(grid(32), (16, 2), (32, 28), 2, p).unwrap());
        assert!(fine.norm() > 0.04, "the current moves the snake: {fine:?}");
        assert!(
            (patched - fine).norm() < 1e-12 * fine.norm(),
            "v_cm fine {fine:?}, patched {patched:?}"
        );
    }
}
