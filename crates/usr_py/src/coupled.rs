//! Bindings for `fsi::CoupledSim` as `usr_rs._core.CoupledSim`: conversion and GIL release only.
//!
//! The constructor takes exactly what `fsi::CoupledSim::new` takes: a `FluidSolver` (its numerics
//! and fixed bodies), a `SnakeMBS` (links, added mass, initial state), both moved in, and the
//! current. What to build — a straight chain at the start moving with the current, which
//! obstacles, which current — is decided in Python (`usr_rs.coupled.CoupledSim.from_params`, from
//! a `TableII`), which validates the parameters first;
//! anything that still goes wrong in Rust comes back as `ValueError` (bad input) or
//! `RuntimeError` (a diverged step).

use numpy::ndarray::{Array1, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{self, fsi as err, mbs as me, vpm as e, ArrayIn};
use crate::fluid::PyFluidSolver;
use crate::fluid_view::coupled_class;
use crate::mbs::PySnakeMbs;
use crate::patched::PyPatchedSolver;
use crate::spring;
use fsi::{CoupledSim, FsiError, JointPd, LinkLoad, Placement, SpringBodies, SpringMount};
use pyo3::types::PyDict;
use snake_mbs::SnakeMbs;
use std::time::Duration;
use vpm_core::{Flow, Shape};

/// What the bindings use of `fsi::CoupledSim<F>`, for either fluid (`FluidSolver` or the locally
/// refined `PatchedSolver`): one forwarding implementation for every `F: Flow`.
trait Coupled: Send {
    fn snake(&self) -> &SnakeMbs;
    fn snake_mut(&mut self) -> &mut SnakeMbs;
    fn fluid(&self) -> &dyn Flow;
    fn fluid_mut(&mut self) -> &mut dyn Flow;
    fn t(&self) -> f64;
    fn free_stream(&self, t: f64) -> (f64, f64);
    fn sync_bodies(&mut self) -> Result<(), FsiError>;
    fn step(&mut self, u: &[f64], dt: Option<f64>) -> Result<f64, FsiError>;
    fn advance_for(
        &mut self,
        t_end: f64,
        u: &[f64],
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError>;
    fn advance_pd_for(
        &mut self,
        t_end: f64,
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError>;
    fn set_joint_pd(&mut self, pd: JointPd) -> Result<(), FsiError>;
    fn joint_pd_mut(&mut self) -> Option<&mut JointPd>;
    fn last_torques(&self) -> &[f64];
    fn loads(&self) -> &[LinkLoad];
    fn add_spring_body(
        &mut self,
        shape: Shape,
        mount: SpringMount,
        at: Placement,
    ) -> Result<usize, FsiError>;
    fn spring_bodies(&self) -> &SpringBodies;
    fn total_work(&self) -> (f64, f64);
    fn export_state(&self) -> Vec<f64>;
    fn import_state(&mut self, s: &[f64]) -> Result<(), FsiError>;
    fn restore(&mut self, state: snake_mbs::State, s: &[f64]) -> Result<(), FsiError>;
    fn set_substeps(&mut self, n_sub: usize) -> Result<(), FsiError>;
}

impl<F: Flow + 'static> Coupled for CoupledSim<F> {
    fn snake(&self) -> &SnakeMbs {
        CoupledSim::snake(self)
    }
    fn snake_mut(&mut self) -> &mut SnakeMbs {
        CoupledSim::snake_mut(self)
    }
    fn fluid(&self) -> &dyn Flow {
        CoupledSim::<F>::fluid(self)
    }
    fn fluid_mut(&mut self) -> &mut dyn Flow {
        CoupledSim::<F>::fluid_mut(self)
    }
    fn t(&self) -> f64 {
        CoupledSim::t(self)
    }
    fn free_stream(&self, t: f64) -> (f64, f64) {
        CoupledSim::free_stream(self, t)
    }
    fn sync_bodies(&mut self) -> Result<(), FsiError> {
        CoupledSim::sync_bodies(self)
    }
    fn step(&mut self, u: &[f64], dt: Option<f64>) -> Result<f64, FsiError> {
        CoupledSim::step(self, u, dt)
    }
    fn advance_for(
        &mut self,
        t_end: f64,
        u: &[f64],
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError> {
        CoupledSim::advance_for(self, t_end, u, budget)
    }
    fn advance_pd_for(
        &mut self,
        t_end: f64,
        budget: Option<Duration>,
    ) -> Result<(u64, bool), FsiError> {
        CoupledSim::advance_pd_for(self, t_end, budget)
    }
    fn set_joint_pd(&mut self, pd: JointPd) -> Result<(), FsiError> {
        CoupledSim::set_joint_pd(self, pd)
    }
    fn joint_pd_mut(&mut self) -> Option<&mut JointPd> {
        CoupledSim::joint_pd_mut(self)
    }
    fn last_torques(&self) -> &[f64] {
        CoupledSim::last_torques(self)
    }
    fn loads(&self) -> &[LinkLoad] {
        CoupledSim::loads(self)
    }
    fn add_spring_body(
        &mut self,
        shape: Shape,
        mount: SpringMount,
        at: Placement,
    ) -> Result<usize, FsiError> {
        CoupledSim::add_spring_body(self, shape, mount, at)
    }
    fn spring_bodies(&self) -> &SpringBodies {
        CoupledSim::spring_bodies(self)
    }
    fn total_work(&self) -> (f64, f64) {
        CoupledSim::total_work(self)
    }
    fn export_state(&self) -> Vec<f64> {
        CoupledSim::export_state(self)
    }
    fn import_state(&mut self, s: &[f64]) -> Result<(), FsiError> {
        CoupledSim::import_state(self, s)
    }
    fn restore(&mut self, state: snake_mbs::State, s: &[f64]) -> Result<(), FsiError> {
        CoupledSim::restore(self, state, s)
    }
    fn set_substeps(&mut self, n_sub: usize) -> Result<(), FsiError> {
        CoupledSim::set_substeps(self, n_sub)
    }
}

/// Fluid (VPM, Algorithm 1) + N-link snake (eqs. 57–62), stepped together in Rust.
#[pyclass(name = "CoupledSim", module = "usr_rs._core", unsendable, subclass)]
pub struct PyCoupledSim {
    inner: Box<dyn Coupled>,
}

coupled_class! {
    PyCoupledSim, add_spring_body;

    /// Exactly what `fsi::CoupledSim::new` takes: the `fluid` (a `FluidSolver` with its numerics
    /// and any fixed bodies, e.g. obstacles, already added: fluid bodies `0..n_bodies`, the links
    /// follow), the `snake` (a `SnakeMBS` with its added mass and initial state) and the current
    /// `U∞(t) = (vx, −vy_amp sin(vy_freq t))`; `n_sub` MBS sub-steps per fluid step. Both objects
    /// are moved in: using them afterwards raises `ValueError`.
    #[new]
    #[pyo3(signature = (fluid, snake, *, vx = convert::Real(0.0), vy_amp = convert::Real(0.0), vy_freq = convert::Real(0.0), n_sub = convert::Count(1)))]
    fn new(
        fluid: &Bound<'_, PyAny>,
        snake: &Bound<'_, PySnakeMbs>,
        vx: convert::Real,
        vy_amp: convert::Real,
        vy_freq: convert::Real,
        n_sub: convert::Count,
    ) -> PyResult<Self> {
        let n_sub = n_sub.0;
        let current = spring::current(vx, vy_amp, vy_freq);
        let mut m = snake.try_borrow_mut()?;
        let mut inner: Box<dyn Coupled> = if let Ok(f) = fluid.cast::<PyFluidSolver>() {
            let f = f.try_borrow_mut()?.take()?;
            Box::new(CoupledSim::new(f, m.take()?, current).map_err(err)?)
        } else if let Ok(f) = fluid.cast::<PyPatchedSolver>() {
            let f = f.try_borrow_mut()?.take()?;
            Box::new(CoupledSim::new(f, m.take()?, current).map_err(err)?)
        } else {
            return Err(PyValueError::new_err(format!(
                "invalid fluid = {}: allowed a FluidSolver or a PatchedSolver",
                fluid.get_type().name()?
            )));
        };
        inner.set_substeps(n_sub).map_err(err)?;
        Ok(Self { inner })
    }

    /// The free stream `(ux, uy) = U∞(t)` of the current at time `t` (s): what the fluid is given
    /// for a step starting at `t`.
    fn free_stream(&self, t: convert::Real) -> PyResult<(f64, f64)> {
        if !t.0.is_finite() {
            return Err(PyValueError::new_err(format!(
                "invalid t = {}: allowed a finite time (s)",
                t.0
            )));
        }
        Ok(self.inner.free_stream(t.0))
    }

    /// Set the MBS state (CM position/velocity, absolute link angles/rates); bodies follow.
    fn set_state(
        &mut self,
        p_cm: ArrayIn<'_>,
        theta: ArrayIn<'_>,
        p_cm_dot: ArrayIn<'_>,
        theta_dot: ArrayIn<'_>,
    ) -> PyResult<()> {
        let n = self.inner.snake().n_links();
        let state =
            convert::snake_state(n, &p_cm, Some(&theta), Some(&p_cm_dot), Some(&theta_dot))?;
        self.inner.snake_mut().set_state(state).map_err(me)?;
        self.inner.sync_bodies().map_err(err)
    }

    /// `(p_cm, theta, p_cm_dot, theta_dot)` as arrays.
    #[allow(clippy::type_complexity)]
    fn state<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    ) {
        let s = self.inner.snake().state();
        (
            Array1::from(s.p_cm.as_slice().to_vec()).into_pyarray(py),
            Array1::from(s.theta.as_slice().to_vec()).into_pyarray(py),
            Array1::from(s.p_cm_dot.as_slice().to_vec()).into_pyarray(py),
            Array1::from(s.theta_dot.as_slice().to_vec()).into_pyarray(py),
        )
    }

    /// One coupled step with joint torques `u` (N−1); returns Δt.
    #[pyo3(signature = (u, dt = None))]
    fn step(&mut self, py: Python<'_>, u: ArrayIn<'_>, dt: Option<convert::Real>) -> PyResult<f64> {
        let u = self.torques(&u)?;
        let inner = &mut self.inner;
        py.detach(|| inner.step(&u, dt.map(|d| d.0))).map_err(err)
    }

    /// Step until `t_end` holding the joint torques `u`; returns the number of steps.
    fn advance(&mut self, py: Python<'_>, t_end: convert::Real, u: ArrayIn<'_>) -> PyResult<u64> {
        let t_end = t_end.0;
        let u = self.torques(&u)?;
        let inner = &mut self.inner;
        crate::signals::chunked(py, |b| inner.advance_for(t_end, &u, Some(b)), err)
    }

    /// Install the in-loop joint controller (13) without drag cancellation (Sec. VI-C):
    /// `u = m (DDᵀ)⁻¹ [φ̈d − Kφ1 (φ̇ − φ̇d) − Kφ2 (φ − φd)]`, clamped at ±`u_max`.
    fn set_joint_pd(
        &mut self,
        m: convert::Real,
        k_phi1: convert::Real,
        k_phi2: convert::Real,
        u_max: convert::Real,
    ) -> PyResult<()> {
        let m = m.0;
        let k_phi1 = k_phi1.0;
        let k_phi2 = k_phi2.0;
        let u_max = u_max.0;
        let n = self.inner.snake().n_links();
        let pd = JointPd::new(n, m, k_phi1, k_phi2, u_max).map_err(err)?;
        self.inner.set_joint_pd(pd).map_err(err)
    }

    /// Joint references valid from now, extrapolated to second order inside the control period.
    fn set_joint_reference(
        &mut self,
        phi_d: ArrayIn<'_>,
        phi_d_dot: ArrayIn<'_>,
        phi_d_ddot: ArrayIn<'_>,
    ) -> PyResult<()> {
        let n = self.inner.snake().n_links() - 1;
        let a = convert::vector("phi_d", &phi_d, n, "rad, one per joint")?;
        let b = convert::vector("phi_d_dot", &phi_d_dot, n, "rad/s, one per joint")?;
        let c = convert::vector("phi_d_ddot", &phi_d_ddot, n, "rad/s², one per joint")?;
        let t = self.inner.t();
        let pd = self
            .inner
            .joint_pd_mut()
            .ok_or_else(|| PyValueError::new_err("call set_joint_pd before set_joint_reference"))?;
        pd.set_reference(t, &a, &b, &c).map_err(err)
    }

    /// Step until `t_end` (finite, within 1e9 adaptive steps) with the in-loop joint controller;
    /// returns the number of steps.
    fn advance_pd(&mut self, py: Python<'_>, t_end: convert::Real) -> PyResult<u64> {
        let t_end = t_end.0;
        let inner = &mut self.inner;
        crate::signals::chunked(py, |b| inner.advance_pd_for(t_end, Some(b)), err)
    }

    /// Joint torques applied in the last step (N−1).
    fn last_torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.inner.last_torques().to_vec()).into_pyarray(py)
    }

    /// Link CM poses `(N, 3)`: x, y, angle.
    fn link_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.snake().n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.inner.snake().link_poses_into(&mut x, &mut y, &mut a);
        convert::columns3(py, &x, &y, &a)
    }

    /// Link CM velocities `(N, 3)`: vx, vy, omega.
    fn link_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.snake().n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.inner
            .snake()
            .link_velocities_into(&mut x, &mut y, &mut a);
        convert::columns3(py, &x, &y, &a)
    }

    /// Hydrodynamic loads of the last step `(N, 2, 3)`: [projection, penalization] × [Fx, Fy, M].
    fn loads<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let l = self.inner.loads();
        Array3::from_shape_fn((l.len(), 2, 3), |(i, s, k)| {
            if s == 0 {
                l[i].projection[k]
            } else {
                l[i].penalization[k]
            }
        })
        .into_pyarray(py)
    }

    /// `[Fx, Fy, M]` (penalization + projection) on fluid body `k` (obstacles first, then links).
    fn body_force<'py>(
        &self,
        py: Python<'py>,
        k: convert::Count,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let k = k.0;
        let f = self.inner.fluid().body_forces(k).map_err(e)?;
        let v: Vec<f64> = (0..3)
            .map(|i| f.penalization[i] + f.projection[i])
            .collect();
        Ok(Array1::from(v).into_pyarray(py))
    }

    /// Spring body `k`'s state and last load (keys as `SpringSim.body`).
    fn spring_body<'py>(&self, py: Python<'py>, k: convert::Count) -> PyResult<Bound<'py, PyDict>> {
        let k = k.0;
        spring::body_dict(py, self.inner.spring_bodies().get(k).map_err(err)?)
    }

    /// Accumulated (joint work, hydrodynamic work) in J per unit depth.
    fn total_work(&self) -> (f64, f64) {
        self.inner.total_work()
    }

    /// `set_state(*state)` and `import_state(solver_state)` of one checkpoint together, after
    /// `set_vorticity`, with `state` as `state()` returns it: the order a refinement patch that
    /// follows the bodies needs (`fsi::CoupledSim::restore`: the patch goes back where the
    /// checkpoint left it before the links are posed in it). Validated as both; on error nothing
    /// changes.
    fn restore_state(
        &mut self,
        state: (ArrayIn<'_>, ArrayIn<'_>, ArrayIn<'_>, ArrayIn<'_>),
        solver_state: ArrayIn<'_>,
    ) -> PyResult<()> {
        let n = self.inner.snake().n_links();
        let (p, th, p_dot, th_dot) = &state;
        let state = convert::snake_state(n, p, Some(th), Some(p_dot), Some(th_dot))?;
        let v = crate::fluid_view::state_in(&solver_state, self.inner.export_state().len())?;
        self.inner.restore(state, &v).map_err(err)
    }
}

impl PyCoupledSim {
    /// Joint torques `u`: finite, one per joint (N−1).
    fn torques(&self, u: &ArrayIn<'_>) -> PyResult<Vec<f64>> {
        let n = self.inner.snake().n_links() - 1;
        convert::vector(
            "joint_torques",
            u,
            n,
            "N·m per m, one per joint, N-1 = n_links-1",
        )
    }
}

/// Register the coupled simulation class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCoupledSim>()?;
    Ok(())
}
