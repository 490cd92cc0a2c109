//! [`SnakeMbs`]: the N-link underwater snake as one object — parameters, state, workspace and the
//! `step` the coupled fluid solver calls once per fluid step (Algorithm 1, step 3), or once per MBS
//! sub-step between [`SnakeMbs::begin_coupling_step`] and [`SnakeMbs::end_coupling_step`].

use nalgebra::{DVector, Isometry2, Point2, Vector2};

/// Most sub-steps of one [`SnakeMbs::step`] (and of one coupled fluid step): the joint loop is
/// closed per sub-step, and beyond a thousand the sub-step is far below any time scale of the
/// model while one call would run for minutes.
pub const MAX_SUBSTEPS: usize = 1000;

use crate::dynamics::{Dynamics, StepLoads, Workspace};
use crate::energy;
use crate::error::{check_positive, check_slice, MbsError};
use crate::integrator::{advance, Integrator, Stages};
use crate::kinematics::{self, link_positions, link_velocities};
use crate::link::{AddedMass, LinkGeometry};
use crate::state::State;

/// Loads on the links, held constant over one [`SnakeMbs::step`]. All in the world frame, per unit
/// depth. An empty slice means "all zero"; otherwise each must have length N.
#[derive(Debug, Clone, Copy, Default)]
pub struct LinkLoads<'a> {
    /// x force on each link, acting at the link CM (N per m).
    pub fx: &'a [f64],
    /// y force on each link, acting at the link CM (N per m).
    pub fy: &'a [f64],
    /// Torque on each link about its CM, counter-clockwise positive (N·m per m).
    pub torque: &'a [f64],
}

impl LinkLoads<'static> {
    /// No external loads (vacuum).
    pub const NONE: LinkLoads<'static> = LinkLoads {
        fx: &[],
        fy: &[],
        torque: &[],
    };
}

/// Exact work done over one step by the (piecewise-constant) loads, J per unit depth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepWork {
    /// Joint torques: `uᵀ(φⁿ⁺¹ − φⁿ)` (= ∫ uᵀφ̇ dt for constant u).
    pub joint: f64,
    /// External link loads: `Σ fᵢ·Δpᵢ + τᵢ Δθᵢ` (without the added-mass correction term).
    pub external: f64,
}

/// The multibody model of eqs. (57)–(62) with a preallocated workspace.
#[derive(Debug)]
pub struct SnakeMbs {
    geom: LinkGeometry,
    added: AddedMass,
    integrator: Integrator,
    dynamics: Dynamics,
    state: State,
    backup: State,
    time: f64,
    ws: Workspace,
    stages: Stages,
    loads: StepLoads,
    // scratch, length N (or N−1 for joints)
    fx: Vec<f64>,
    fy: Vec<f64>,
    tau: Vec<f64>,
    u: Vec<f64>,
    x0: Vec<f64>,
    y0: Vec<f64>,
    x1: Vec<f64>,
    y1: Vec<f64>,
    phi0: Vec<f64>,
    phi1: Vec<f64>,
    // Accelerations of the added-mass correction: the mean link accelerations over the last
    // averaging interval (a fluid step), held over the next one.
    acc_x: Vec<f64>,
    acc_y: Vec<f64>,
    acc_th: Vec<f64>,
    // Link velocities at the start of the current averaging interval, and scratch for its end.
    v0x: Vec<f64>,
    v0y: Vec<f64>,
    w0: Vec<f64>,
    v1x: Vec<f64>,
    v1y: Vec<f64>,
    w1: Vec<f64>,
    // Time stepped since `begin_coupling_step` (the sum of the sub-steps' dt), `None` outside a
    // coupling step.
    coupling_elapsed: Option<f64>,
}

impl SnakeMbs {
    /// A straight snake at rest, CM at the origin. Fails for `n_links` outside
    /// `[2, MAX_LINKS]` (checked before anything is allocated) or bad parameters.
    pub fn new(n_links: usize, geom: LinkGeometry, added: AddedMass) -> Result<Self, MbsError> {
        crate::matrices::check_link_count(n_links)?;
        let geom = LinkGeometry::new(geom.a, geom.b, geom.c, geom.rho_s)?;
        let added = AddedMass::new(added.mass, added.inertia, added.correction)?;
        let dynamics = Dynamics::new(
            n_links,
            geom.half_length(),
            geom.mass() + added.mass,
            geom.inertia() + added.inertia,
        )?;
        let n = n_links;
        let z = || vec![0.0; n];
        Ok(Self {
            geom,
            added,
            integrator: Integrator::default(),
            dynamics,
            state: State::straight(n),
            backup: State::straight(n),
            time: 0.0,
            ws: Workspace::new(n),
            stages: Stages::new(n),
            loads: StepLoads::zeros(n),
            fx: z(),
            fy: z(),
            tau: z(),
            u: vec![0.0; n - 1],
            x0: z(),
            y0: z(),
            x1: z(),
            y1: z(),
            phi0: vec![0.0; n - 1],
            phi1: vec![0.0; n - 1],
            acc_x: z(),
            acc_y: z(),
            acc_th: z(),
            v0x: z(),
            v0y: z(),
            w0: z(),
            v1x: z(),
            v1y: z(),
            w1: z(),
            coupling_elapsed: None,
        })
    }

    /// Choose the integrator (default [`Integrator::Rk4`]).
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// Number of links N.
    pub fn n_links(&self) -> usize {
        self.dynamics.n
    }
    /// Link geometry.
    pub fn geometry(&self) -> &LinkGeometry {
        &self.geom
    }
    /// Added-mass settings.
    pub fn added_mass(&self) -> &AddedMass {
        &self.added
    }
    /// Integrator in use.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }
    /// Equations' constants (effective m, J, l and the structural matrices).
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }
    /// Current state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// Simulated time since construction / the last [`SnakeMbs::set_state`], s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Replace the state (validated: lengths N and finite). Resets time and the held
    /// accelerations of the added-mass correction, and closes an open coupling step (without
    /// refreshing the correction: [`Self::end_coupling_step`] is then a no-op).
    pub fn set_state(&mut self, state: State) -> Result<(), MbsError> {
        state.validate(self.n_links())?;
        self.state = state;
        self.time = 0.0;
        self.acc_x.fill(0.0);
        self.acc_y.fill(0.0);
        self.acc_th.fill(0.0);
        self.coupling_elapsed = None;
        Ok(())
    }

    /// State besides [`State`] that the next step depends on (exact checkpoints): the model time
    /// and the held accelerations of the added-mass correction (the mean link accelerations of
    /// the last fluid step), `[time, acc_x (N), acc_y (N), acc_θ (N)]`. Export between coupling
    /// steps: an open one's start velocities are not part of it.
    pub fn export_aux(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(1 + 3 * self.n_links());
        v.push(self.time);
        v.extend_from_slice(&self.acc_x);
        v.extend_from_slice(&self.acc_y);
        v.extend_from_slice(&self.acc_th);
        v
    }

    /// Inverse of [`Self::export_aux`]; call after [`Self::set_state`].
    pub fn import_aux(&mut self, aux: &[f64]) -> Result<(), MbsError> {
        let n = self.n_links();
        check_slice("mbs_aux_state", aux, 1 + 3 * n)?;
        self.time = aux[0];
        self.acc_x.copy_from_slice(&aux[1..1 + n]);
        self.acc_y.copy_from_slice(&aux[1 + n..1 + 2 * n]);
        self.acc_th.copy_from_slice(&aux[1 + 2 * n..1 + 3 * n]);
        Ok(())
    }

    /// Advance by `dt` in `n_sub` equal sub-steps with `loads` and `joint_torques` (N−1) held
    /// constant (zero-order hold over the fluid step). This is the call of Algorithm 1, step 3.
    ///
    /// Sub-stepping refines only the MBS integration of the held loads (useful when the fluid
    /// Δt is large for the stiff chain, or with [`Integrator::SemiImplicitEuler`]); it does not
    /// make the fluid–structure coupling any more implicit. Allocation-free. On error the state is
    /// left as it was.
    ///
    /// Added-mass correction: on its own, one call is one fluid step: the held correction is
    /// applied and then refreshed with the mean link accelerations over this call. Between
    /// [`Self::begin_coupling_step`] and [`Self::end_coupling_step`] a call is one sub-step of the
    /// open fluid step: the correction is applied, not refreshed (see [`AddedMass`]).
    ///
    /// The phases, in this order: `Self::take_inputs` (checks, copies), `Self::record_start`
    /// (work bookkeeping and, outside a coupling step, the start of the averaging interval),
    /// `Self::add_added_mass_correction`, the load mapping of (57a), `Self::integrate`
    /// (sub-steps, rollback on failure), `Self::refresh_correction` (outside a coupling step)
    /// and `Self::step_work`.
    pub fn step(
        &mut self,
        dt: f64,
        loads: LinkLoads<'_>,
        joint_torques: &[f64],
        n_sub: usize,
    ) -> Result<StepWork, MbsError> {
        let has_ext = self.take_inputs(dt, loads, joint_torques, n_sub)?;
        let own_interval = self.coupling_elapsed.is_none();
        self.record_start(has_ext, own_interval);
        self.add_added_mass_correction();
        self.dynamics
            .prepare_loads(&self.fx, &self.fy, &self.tau, &self.u, &mut self.loads);
        self.integrate(dt, n_sub)?;
        self.time += dt;
        match &mut self.coupling_elapsed {
            Some(elapsed) => *elapsed += dt,
            None => self.refresh_correction(dt),
        }
        Ok(self.step_work(loads, has_ext))
    }

    /// Open a fluid step of a partitioned coupling whose loads are held over several calls of
    /// [`Self::step`] (the MBS sub-steps, e.g. with joint torques recomputed in between): until
    /// [`Self::end_coupling_step`] the added-mass correction keeps the accelerations it holds now
    /// (those of the previous fluid step) and the link velocities now are recorded as the start of
    /// the averaging interval. Calling it again restarts the interval. Allocation-free.
    pub fn begin_coupling_step(&mut self) {
        self.snapshot_start_velocities();
        self.coupling_elapsed = Some(0.0);
    }

    /// Close the fluid step opened by [`Self::begin_coupling_step`]: the correction's held
    /// accelerations become the mean link accelerations over it, `(vᵢ − vᵢ,start)/Δt` and
    /// `(θ̇ᵢ − θ̇ᵢ,start)/Δt` with `Δt` the sum of the steps' `dt` since the begin. Call it also after a failed
    /// sub-step (it then averages over the sub-steps taken; with none taken it keeps the held
    /// accelerations). A no-op outside a coupling step. Allocation-free.
    pub fn end_coupling_step(&mut self) {
        if let Some(elapsed) = self.coupling_elapsed.take() {
            if elapsed > 0.0 {
                self.refresh_correction(elapsed);
            }
        }
    }

    /// Whether a coupling step is open ([`Self::begin_coupling_step`] without its end).
    pub fn in_coupling_step(&self) -> bool {
        self.coupling_elapsed.is_some()
    }

    /// The accelerations the added-mass correction adds next, `(aₓ, a_y, θ̈)` per link (zero
    /// while the correction is off).
    pub fn held_correction(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.acc_x, &self.acc_y, &self.acc_th)
    }

    /// Check the inputs of [`Self::step`] (`dt > 0`, `n_sub ≥ 1`, N−1 finite joint torques, loads
    /// empty or N finite values each) and copy them into the scratch buffers (empty loads as
    /// zeros). Returns whether any external load was given. Nothing is changed on error but the
    /// scratch buffers.
    fn take_inputs(
        &mut self,
        dt: f64,
        loads: LinkLoads<'_>,
        joint_torques: &[f64],
        n_sub: usize,
    ) -> Result<bool, MbsError> {
        let n = self.n_links();
        check_positive("dt", dt)?;
        if !(1..=MAX_SUBSTEPS).contains(&n_sub) {
            return Err(MbsError::SubSteps {
                given: n_sub,
                max: MAX_SUBSTEPS,
            });
        }
        check_slice("joint_torques", joint_torques, n - 1)?;
        copy_or_zero("link_forces_x", loads.fx, &mut self.fx)?;
        copy_or_zero("link_forces_y", loads.fy, &mut self.fy)?;
        copy_or_zero("link_torques", loads.torque, &mut self.tau)?;
        self.u.copy_from_slice(joint_torques);
        Ok(!(loads.fx.is_empty() && loads.fy.is_empty() && loads.torque.is_empty()))
    }

    /// Work bookkeeping at the start of the step: joint angles `φⁿ` and, with external loads,
    /// link CM positions `pᵢⁿ` (61). Uses the applied loads only (before the added-mass
    /// correction). With `interval_start`, also the link velocities that open the averaging
    /// interval of the correction.
    fn record_start(&mut self, has_ext: bool, interval_start: bool) {
        kinematics::joint_angles(self.state.theta.as_slice(), &mut self.phi0);
        if has_ext {
            link_cm_positions(&self.dynamics, &self.state, &mut self.x0, &mut self.y0);
        }
        if interval_start {
            self.snapshot_start_velocities();
        }
    }

    /// With the correction on: record the link velocities (derivative of 61) and θ̇ now as the
    /// start of the averaging interval.
    fn snapshot_start_velocities(&mut self) {
        if self.added.correction {
            velocities_now(
                &self.dynamics,
                &self.state,
                &mut self.v0x,
                &mut self.v0y,
                &mut self.w0,
            );
        }
    }

    /// Partitioned-coupling added-mass correction (if enabled): add `m_a āᵢ` and `J_a θ̈̄ᵢ`, the
    /// held mean link accelerations of the previous fluid step, to the link forces and torques.
    /// The MBS (57) integrates with the effective `m + m_a, J + J_a`; the fluid loads already hold
    /// the fluid's (lagged) added-mass reaction, which this term gives back so it is not counted
    /// twice.
    fn add_added_mass_correction(&mut self) {
        if self.added.correction {
            for i in 0..self.n_links() {
                self.fx[i] += self.added.mass * self.acc_x[i];
                self.fy[i] += self.added.mass * self.acc_y[i];
                self.tau[i] += self.added.inertia * self.acc_th[i];
            }
        }
    }

    /// Integrate (57) over `dt` in `n_sub` sub-steps with the prepared loads held. On a failed
    /// sub-step or a non-finite result the state is rolled back to the step's start.
    fn integrate(&mut self, dt: f64, n_sub: usize) -> Result<(), MbsError> {
        self.backup.copy_from(&self.state);
        let h = dt / n_sub as f64;
        let mut result = Ok(());
        for _ in 0..n_sub {
            result = advance(
                self.integrator,
                &self.dynamics,
                &mut self.ws,
                &mut self.stages,
                &self.loads,
                &mut self.state,
                h,
            );
            if result.is_err() {
                break;
            }
        }
        if result.is_ok() && !self.state.is_finite() {
            result = Err(MbsError::Diverged { dt });
        }
        if let Err(e) = result {
            self.state.copy_from(&self.backup);
            return Err(e);
        }
        Ok(())
    }

    /// With the added-mass correction: the held accelerations become the mean link accelerations
    /// over the averaging interval of length `dt` that ends now, `(vᵢ − vᵢ,start)/dt` (velocities
    /// of 61) and `(θ̇ᵢ − θ̇ᵢ,start)/dt`, for the next fluid step's correction (see [`AddedMass`]
    /// for why the mean and not the acceleration at the end).
    fn refresh_correction(&mut self, dt: f64) {
        if self.added.correction {
            velocities_now(
                &self.dynamics,
                &self.state,
                &mut self.v1x,
                &mut self.v1y,
                &mut self.w1,
            );
            for i in 0..self.n_links() {
                self.acc_x[i] = (self.v1x[i] - self.v0x[i]) / dt;
                self.acc_y[i] = (self.v1y[i] - self.v0y[i]) / dt;
                self.acc_th[i] = (self.w1[i] - self.w0[i]) / dt;
            }
        }
    }

    /// Exact work of the held loads over the step just taken: joint `uᵀ(φⁿ⁺¹ − φⁿ)` and, with
    /// external loads, `Σ fᵢ·(pᵢⁿ⁺¹ − pᵢⁿ) + τᵢ (θᵢⁿ⁺¹ − θᵢⁿ)` with the caller's `loads` (not the
    /// corrected ones).
    fn step_work(&mut self, loads: LinkLoads<'_>, has_ext: bool) -> StepWork {
        let n = self.n_links();
        kinematics::joint_angles(self.state.theta.as_slice(), &mut self.phi1);
        let joint: f64 = (0..n - 1)
            .map(|i| self.u[i] * (self.phi1[i] - self.phi0[i]))
            .sum();
        let mut external = 0.0;
        if has_ext {
            link_cm_positions(&self.dynamics, &self.state, &mut self.x1, &mut self.y1);
            // self.tau holds the corrected torques when correction is on: use the caller's.
            let tau_in = |i: usize| {
                if loads.torque.is_empty() {
                    0.0
                } else {
                    loads.torque[i]
                }
            };
            let f_in = |s: &[f64], i: usize| if s.is_empty() { 0.0 } else { s[i] };
            for i in 0..n {
                external += f_in(loads.fx, i) * (self.x1[i] - self.x0[i])
                    + f_in(loads.fy, i) * (self.y1[i] - self.y0[i])
                    + tau_in(i) * (self.state.theta[i] - self.backup.theta[i]);
            }
        }
        StepWork { joint, external }
    }

    /// Link CM positions (61) and angles: writes `x, y, angle` (each length N).
    pub fn link_poses_into(&self, x: &mut [f64], y: &mut [f64], angle: &mut [f64]) {
        link_cm_positions(&self.dynamics, &self.state, x, y);
        angle.copy_from_slice(self.state.theta.as_slice());
    }

    /// Link poses as rigid transforms (body frame: x along the link, origin at the CM), for
    /// rasterising the ellipses: a body point `ξ` is at `pose * ξ` in the world.
    pub fn link_poses(&self) -> Vec<Isometry2<f64>> {
        let n = self.n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.link_poses_into(&mut x, &mut y, &mut a);
        (0..n)
            .map(|i| Isometry2::new(Vector2::new(x[i], y[i]), a[i]))
            .collect()
    }

    /// Link CM velocities (derivative of 61) and angular velocities: writes `vx, vy, omega`.
    pub fn link_velocities_into(&self, vx: &mut [f64], vy: &mut [f64], omega: &mut [f64]) {
        velocities_now(&self.dynamics, &self.state, vx, vy, omega);
    }

    /// Rigid-body velocity of the world point `p` moving with link `i`: `vᵢ + θ̇ᵢ ẑ × (p − pᵢ)`
    /// (the body velocity u_s for penalisation, eq. 54a).
    pub fn point_velocity(&self, i: usize, p: Point2<f64>) -> Vector2<f64> {
        let n = self.n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.link_poses_into(&mut x, &mut y, &mut a);
        let (mut vx, mut vy, mut w) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.link_velocities_into(&mut vx, &mut vy, &mut w);
        let r = p - Point2::new(x[i], y[i]);
        Vector2::new(vx[i] - w[i] * r.y, vy[i] + w[i] * r.x)
    }

    /// Joint angles `φᵢ = θᵢ₊₁ − θᵢ` (eq. 59–60), N−1.
    pub fn joint_angles(&self) -> DVector<f64> {
        let mut phi = DVector::zeros(self.n_links() - 1);
        kinematics::joint_angles(self.state.theta.as_slice(), phi.as_mut_slice());
        phi
    }

    /// Joint velocities `φ̇ᵢ = θ̇ᵢ₊₁ − θ̇ᵢ`, N−1.
    pub fn joint_velocities(&self) -> DVector<f64> {
        let mut phi = DVector::zeros(self.n_links() - 1);
        kinematics::joint_angles(self.state.theta_dot.as_slice(), phi.as_mut_slice());
        phi
    }

    /// Heading θ̄ = mean link angle (62).
    pub fn heading(&self) -> f64 {
        kinematics::heading(self.state.theta.as_slice())
    }

    fn link_kinematics(&self) -> [Vec<f64>; 5] {
        let n = self.n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.link_poses_into(&mut x, &mut y, &mut a);
        let (mut vx, mut vy, mut w) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.link_velocities_into(&mut vx, &mut vy, &mut w);
        [x, y, vx, vy, w]
    }

    /// Kinetic energy `½ Σ (m|vᵢ|² + J θ̇ᵢ²)` with the integrated inertias (incl. added mass).
    pub fn kinetic_energy(&self) -> f64 {
        let [_, _, vx, vy, w] = self.link_kinematics();
        energy::kinetic_energy(self.dynamics.mass, self.dynamics.inertia, &vx, &vy, &w)
    }

    /// Linear momentum `Σ m vᵢ` (= N m ṗ_cm).
    pub fn linear_momentum(&self) -> Vector2<f64> {
        let [_, _, vx, vy, _] = self.link_kinematics();
        energy::linear_momentum(self.dynamics.mass, &vx, &vy)
    }

    /// Angular momentum about the CM, `Σ m (pᵢ − p_cm) × vᵢ + J θ̇ᵢ`.
    pub fn angular_momentum(&self) -> f64 {
        let [x, y, vx, vy, w] = self.link_kinematics();
        let (m, j) = (self.dynamics.mass, self.dynamics.inertia);
        energy::angular_momentum(m, j, &x, &y, &vx, &vy, &w, self.state.p_cm)
    }

    /// Instantaneous joint power `uᵀφ̇` for joint torques `u` (N−1).
    pub fn joint_power(&self, joint_torques: &[f64]) -> Result<f64, MbsError> {
        check_slice("joint_torques", joint_torques, self.n_links() - 1)?;
        Ok(energy::joint_power(
            joint_torques,
            self.joint_velocities().as_slice(),
        ))
    }
}

/// Link CM positions (61) of `state`, into `x`, `y` (each length N).
fn link_cm_positions(dynamics: &Dynamics, state: &State, x: &mut [f64], y: &mut [f64]) {
    link_positions(
        &dynamics.mats.k,
        dynamics.l,
        state.p_cm,
        state.theta.as_slice(),
        x,
        y,
    );
}

fn copy_or_zero(name: &'static str, src: &[f64], dst: &mut [f64]) -> Result<(), MbsError> {
    if src.is_empty() {
        dst.fill(0.0);
    } else {
        check_slice(name, src, dst.len())?;
        dst.copy_from_slice(src);
    }
    Ok(())
}

/// Link CM velocities (derivative of 61) and link rates θ̇ of `state` into `vx`, `vy`, `w`.
fn velocities_now(d: &Dynamics, state: &State, vx: &mut [f64], vy: &mut [f64], w: &mut [f64]) {
    link_velocities(
        &d.mats.k,
        d.l,
        state.p_cm_dot,
        state.theta.as_slice(),
        state.theta_dot.as_slice(),
        vx,
        vy,
    );
    w.copy_from_slice(state.theta_dot.as_slice());
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn table_ii(n: usize) -> SnakeMbs {
        SnakeMbs::new(n, LinkGeometry::table_ii(), AddedMass::default()).unwrap()
    }

    /// A bent, moving initial state (θ̇ ~ 1 rad/s, ṗ ~ 0.1 m/s).
    pub(crate) fn wiggly_state(n: usize) -> State {
        State {
            p_cm: Vector2::new(0.4, 0.2),
            theta: DVector::from_fn(n, |i, _| 0.5 * (0.8 * i as f64).sin()),
            p_cm_dot: Vector2::new(0.1, -0.05),
            theta_dot: DVector::from_fn(n, |i, _| 1.5 * (1.3 * i as f64 + 0.4).cos()),
        }
    }

    fn tol(a: f64, b: f64, t: f64, what: &str) {
        assert!(
            (a - b).abs() <= t,
            "{what}: {a} vs {b} (|Δ| = {:e} > {t:e})",
            (a - b).abs()
        );
    }

    /// Free floating, no loads: P, L (about the CM) and T conserved; CM moves uniformly.
    /// RK4, dt = 1 ms, 2 s: |ΔL|/L_scale < 1e-9, |ΔT|/T < 1e-9, p_cm exact to 1e-12.
    #[test]
    fn free_floating_conserves_momenta_and_energy() {
        for n in [2, 8, 10] {
            let mut s = table_ii(n);
            let s0 = wiggly_state(n);
            s.set_state(s0.clone()).unwrap();
            let (p0, l0, t0) = (
                s.linear_momentum(),
                s.angular_momentum(),
                s.kinetic_energy(),
            );
            let dt = 1e-3;
            let u = vec![0.0; n - 1];
            for _ in 0..2000 {
                s.step(dt, LinkLoads::NONE, &u, 1).unwrap();
            }
            let t = s.time();
            let (p1, l1, t1) = (
                s.linear_momentum(),
                s.angular_momentum(),
                s.kinetic_energy(),
            );
            let l_scale = s.dynamics().mass * s.dynamics().l.powi(2) * n as f64 * 1.5;
            tol(p1.x, p0.x, 1e-13, "Px");
            tol(p1.y, p0.y, 1e-13, "Py");
            tol(l1, l0, 1e-9 * l_scale, "L about CM");
            tol(t1, t0, 1e-9 * t0, "T");
            let expect = s0.p_cm + s0.p_cm_dot * t;
            tol(s.state().p_cm.x, expect.x, 1e-12, "x_cm");
            tol(s.state().p_cm.y, expect.y, 1e-12, "y_cm");
            // the shape really moved
            assert!((s.state().theta.clone() - &s0.theta).norm() > 0.1);
        }
    }

    /// Internal joint torques only, starting at rest: CM stays put, L stays zero.
    #[test]
    fn internal_torques_keep_cm_and_zero_angular_momentum() {
        let n = 8;
        let mut s = table_ii(n);
        let mut s0 = wiggly_state(n);
        s0.theta_dot.fill(0.0);
        s0.p_cm_dot = Vector2::zeros();
        s.set_state(s0.clone()).unwrap();
        let dt = 1e-3;
        let mut u = vec![0.0; n - 1];
        let mut l_max: f64 = 0.0;
        for k in 0..2000 {
            let t = (k as f64 + 0.5) * dt;
            for (i, ui) in u.iter_mut().enumerate() {
                *ui = 2e-3 * (2.0 * std::f64::consts::PI * t + 0.9 * i as f64).sin();
            }
            s.step(dt, LinkLoads::NONE, &u, 1).unwrap();
            l_max = l_max.max(s.angular_momentum().abs());
        }
        tol(s.state().p_cm.x, s0.p_cm.x, 1e-14, "x_cm");
        tol(s.state().p_cm.y, s0.p_cm.y, 1e-14, "y_cm");
        let l_scale = s.dynamics().mass * s.dynamics().l.powi(2) * s.state().theta_dot.norm();
        assert!(l_max < 1e-10 * l_scale.max(1e-300) + 1e-16, "L = {l_max:e}");
        assert!(
            s.state().theta_dot.norm() > 0.1,
            "torques did move the joints"
        );
        // vacuum: the net body rotation is not zero in general (reorientation by shape change),
        // but the momentum is.
    }

    /// A straight chain rotating uniformly about its CM needs no joint torque: rigid motion, θᵢ =
    /// θ₀ + ωt, φ = 0, CM drifting with ṗ (θ̈ = 0 exactly, so RK4 is exact up to rounding).
    #[test]
    fn straight_chain_rotates_rigidly() {
        let n = 10;
        let mut s = table_ii(n);
        let omega = 2.0;
        let st = State {
            p_cm: Vector2::new(1.0, 0.5),
            theta: DVector::from_element(n, 0.3),
            p_cm_dot: Vector2::new(-0.2, 0.1),
            theta_dot: DVector::from_element(n, omega),
        };
        s.set_state(st.clone()).unwrap();
        for _ in 0..1000 {
            s.step(1e-3, LinkLoads::NONE, &[0.0; 9], 1).unwrap();
        }
        let t = s.time();
        for i in 0..n {
            tol(s.state().theta[i], 0.3 + omega * t, 1e-12, "theta");
            tol(s.state().theta_dot[i], omega, 1e-12, "omega");
        }
        assert!(s.joint_angles().amax() < 1e-12);
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        s.link_poses_into(&mut x, &mut y, &mut a);
        let pc = st.p_cm + st.p_cm_dot * t;
        let l = s.dynamics().l;
        for i in 0..n {
            // straight chain: link i sits (2i − (N−1)) l from the CM along the body axis
            let r = (2.0 * i as f64 - (n as f64 - 1.0)) * l;
            tol(x[i], pc.x + r * (0.3 + omega * t).cos(), 1e-12, "x_i");
            tol(y[i], pc.y + r * (0.3 + omega * t).sin(), 1e-12, "y_i");
        }
    }

    /// Work–energy: ΔT = Σ W_joint + Σ W_ext with piecewise-constant loads in vacuum.
    /// RK4, dt = 1 ms, 1 s: |ΔT − W| < 1e-8 · max(T).
    #[test]
    fn joint_work_equals_kinetic_energy_change() {
        let n = 8;
        for with_ext in [false, true] {
            let mut s = table_ii(n);
            let mut s0 = wiggly_state(n);
            s0.theta_dot *= 0.2;
            s.set_state(s0).unwrap();
            let t0 = s.kinetic_energy();
            let (mut w_joint, mut w_ext, mut t_max) = (0.0, 0.0, t0);
            let dt = 1e-3;
            let mut u = vec![0.0; n - 1];
            let fx: Vec<f64> = (0..n).map(|i| 0.01 * (i as f64).cos()).collect();
            let fy: Vec<f64> = (0..n).map(|i| -0.02 * (0.3 * i as f64).sin()).collect();
            let tq: Vec<f64> = (0..n).map(|i| 1e-4 * (i as f64 - 3.5)).collect();
            for k in 0..1000 {
                let t = (k as f64 + 0.5) * dt;
                for (i, ui) in u.iter_mut().enumerate() {
                    *ui = 3e-3 * (2.0 * std::f64::consts::PI * t - 1.1 * i as f64).sin();
                }
                let loads = if with_ext {
                    LinkLoads {
                        fx: &fx,
                        fy: &fy,
                        torque: &tq,
                    }
                } else {
                    LinkLoads::NONE
                };
                let w = s.step(dt, loads, &u, 1).unwrap();
                w_joint += w.joint;
                w_ext += w.external;
                t_max = t_max.max(s.kinetic_energy());
            }
            let dt_kin = s.kinetic_energy() - t0;
            assert!(w_joint.abs() > 1e-3 * t_max, "torques did work");
            if !with_ext {
                assert_eq!(w_ext, 0.0);
            }
            tol(dt_kin, w_joint + w_ext, 1e-8 * t_max, "ΔT vs work");
        }
    }

    #[test]
    fn step_phases_inputs_and_work() {
        let mut s = table_ii(3);
        s.set_state(wiggly_state(3)).unwrap();
        // Empty loads are zeros and count as "no external load"; any given slice counts.
        assert!(!s
            .take_inputs(1e-3, LinkLoads::NONE, &[0.1, 0.2], 1)
            .unwrap());
        assert_eq!((s.fx.clone(), s.u.clone()), (vec![0.0; 3], vec![0.1, 0.2]));
        let tq = [1.0, 2.0, 3.0];
        let only_torque = LinkLoads {
            fx: &[],
            fy: &[],
            torque: &tq,
        };
        assert!(s.take_inputs(1e-3, only_torque, &[0.0; 2], 1).unwrap());
        assert_eq!(s.tau, tq);
        // Work of the step just taken: joint uᵀΔφ, external τᵀΔθ (no forces given).
        let th0 = s.state().theta.clone();
        let phi0 = s.joint_angles();
        let w = s.step(1e-3, only_torque, &[0.1, 0.2], 1).unwrap();
        let dphi = s.joint_angles() - phi0;
        let dth = s.state().theta.clone() - th0;
        assert!((w.joint - (0.1 * dphi[0] + 0.2 * dphi[1])).abs() < 1e-15);
        assert!(
            (w.external - tq.iter().zip(dth.iter()).map(|(t, d)| t * d).sum::<f64>()).abs() < 1e-15
        );
    }

    /// The correction's accelerations: held inside a coupling step, refreshed at its end with the
    /// mean `(v_end − v_start)/Δt` per link; a standalone `step` is its own interval.
    #[test]
    fn coupling_step_holds_the_correction_and_ends_with_the_mean_acceleration() {
        let n = 4;
        let added = AddedMass::new(1.0, 1e-3, true).unwrap();
        let mut s = SnakeMbs::new(n, LinkGeometry::table_ii(), added).unwrap();
        s.set_state(wiggly_state(n)).unwrap();
        let fy = [0.3, -0.1, 0.2, 0.05];
        let loads = LinkLoads {
            fx: &[],
            fy: &fy,
            torque: &[],
        };
        let vel = |s: &SnakeMbs| {
            let (mut vx, mut vy, mut w) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            s.link_velocities_into(&mut vx, &mut vy, &mut w);
            [vx, vy, w]
        };
        // standalone: mean over the call
        let v0 = vel(&s);
        s.step(2e-3, loads, &[0.0; 3], 2).unwrap();
        let v1 = vel(&s);
        let held = |s: &SnakeMbs| {
            let (a, b, c) = s.held_correction();
            [a.to_vec(), b.to_vec(), c.to_vec()]
        };
        let a = held(&s);
        for c in 0..3 {
            for i in 0..n {
                tol(
                    a[c][i],
                    (v1[c][i] - v0[c][i]) / 2e-3,
                    1e-9,
                    "standalone mean",
                );
            }
        }
        assert!(a[1].iter().any(|x| x.abs() > 1e-3));
        // coupling step: held over the sub-steps, mean over all of them at the end
        s.begin_coupling_step();
        assert!(s.in_coupling_step());
        for k in 0..5 {
            s.step(4e-4, loads, &[1e-3 * k as f64, 0.0, -1e-3], 1)
                .unwrap();
            assert_eq!(held(&s), a, "held over sub-step {k}");
        }
        s.end_coupling_step();
        assert!(!s.in_coupling_step());
        let v2 = vel(&s);
        let b = held(&s);
        for c in 0..3 {
            for i in 0..n {
                tol(b[c][i], (v2[c][i] - v1[c][i]) / 2e-3, 1e-9, "coupling mean");
            }
        }
        // end outside a coupling step, or after set_state: no-op / zero
        s.end_coupling_step();
        assert_eq!(held(&s), b);
        s.begin_coupling_step();
        s.set_state(wiggly_state(n)).unwrap();
        assert!(!s.in_coupling_step());
        s.end_coupling_step();
        assert!(held(&s).iter().flatten().all(|x| *x == 0.0));
    }

    /// A step whose integration fails is rolled back: state and time as before.
    #[test]
    fn a_diverging_step_is_rolled_back() {
        let mut s = table_ii(3);
        s.set_state(wiggly_state(3)).unwrap();
        let before = s.state().clone();
        let huge = [1e300; 2];
        assert!(s.step(1.0, LinkLoads::NONE, &huge, 1).is_err());
        assert_eq!(s.state(), &before);
        assert_eq!(s.time(), 0.0);
    }

    #[test]
    fn errors_name_the_input() {
        let mut s = table_ii(4);
        let e = s
            .step(1e-3, LinkLoads::NONE, &[0.0, f64::NAN, 0.0], 1)
            .unwrap_err();
        assert!(matches!(
            e,
            MbsError::NonFinite {
                name: "joint_torques",
                index: Some(1),
                ..
            }
        ));
        let e = s.step(1e-3, LinkLoads::NONE, &[0.0; 2], 1).unwrap_err();
        assert!(e.to_string().contains("joint_torques must have length 3"));
        let e = s.step(-1.0, LinkLoads::NONE, &[0.0; 3], 1).unwrap_err();
        assert!(e.to_string().starts_with("dt must be"));
        let e = s.step(1e-3, LinkLoads::NONE, &[0.0; 3], 0).unwrap_err();
        assert!(e.to_string().starts_with("n_sub"));
        let bad = [0.0, 0.0, f64::INFINITY, 0.0];
        let e = s
            .step(
                1e-3,
                LinkLoads {
                    fx: &[],
                    fy: &[],
                    torque: &bad,
                },
                &[0.0; 3],
                1,
            )
            .unwrap_err();
        assert!(
            e.to_string().starts_with("link_torques[2] must be finite"),
            "{e}"
        );
        assert!(SnakeMbs::new(1, LinkGeometry::table_ii(), AddedMass::default()).is_err());
        assert_eq!(s.time(), 0.0, "failed steps leave the state alone");
    }
}
