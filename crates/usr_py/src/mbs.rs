//! Bindings for `snake_mbs::SnakeMbs` as `usr_rs._core.SnakeMBS`: conversion and GIL release only.
//! Every input is shape- and finiteness-checked here or in `snake_mbs`; errors become `ValueError`
//! naming the parameter and the allowed range. No panics cross the boundary.

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, mbs as err, ArrayIn, Values};
use snake_mbs::{AddedMass, Integrator, LinkGeometry, LinkLoads, MbsError, SnakeMbs};

/// Shape- and finiteness-checked copy of an array argument (see `convert::take`).
fn take(name: &str, arr: &ArrayIn<'_>, shape: &[usize], what: &str) -> PyResult<Vec<f64>> {
    convert::take_in(name, arr, shape, what, Values::Finite)
}

/// Two arrays returned together.
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// N-link underwater snake multibody model, eqs. (57)–(62). See `usr_rs.mbs.SnakeMBS`.
#[pyclass(name = "SnakeMBS", module = "usr_rs._core")]
pub struct PySnakeMbs {
    inner: convert::Owned<SnakeMbs>,
}

convert::owned_accessors!(PySnakeMbs, SnakeMbs);

#[pymethods]
impl PySnakeMbs {
    #[new]
    #[pyo3(signature = (n_links, a, b, c, rho_s, *, added_mass = convert::Real(0.0), added_inertia = convert::Real(0.0),
                        added_mass_correction = false, integrator = "rk4"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_links: &Bound<'_, PyAny>,
        a: convert::Real,
        b: convert::Real,
        c: convert::Real,
        rho_s: convert::Real,
        added_mass: convert::Real,
        added_inertia: convert::Real,
        added_mass_correction: bool,
        integrator: &str,
    ) -> PyResult<Self> {
        let a = a.0;
        let b = b.0;
        let c = c.0;
        let rho_s = rho_s.0;
        let added_mass = added_mass.0;
        let added_inertia = added_inertia.0;
        // n_links in [2, MAX_LINKS] before anything is allocated (the model is dense in N).
        let n_links = convert::link_count(n_links)?;
        let method = match integrator {
            "rk4" => Integrator::Rk4,
            "semi_implicit_euler" => Integrator::SemiImplicitEuler,
            other => {
                return Err(PyValueError::new_err(format!(
                    "integrator must be 'rk4' or 'semi_implicit_euler', got {other:?}"
                )))
            }
        };
        let geom = LinkGeometry::new(a, b, c, rho_s).map_err(err)?;
        let added =
            AddedMass::new(added_mass, added_inertia, added_mass_correction).map_err(err)?;
        let inner = SnakeMbs::new(n_links, geom, added)
            .map_err(err)?
            .with_integrator(method);
        Ok(Self {
            inner: convert::Owned::new(inner, "SnakeMBS"),
        })
    }

    /// Number of links N.
    #[getter]
    fn n_links(&self) -> PyResult<usize> {
        Ok(self.s()?.n_links())
    }

    /// Link mass used in the equations (link + added), kg per unit depth.
    #[getter]
    fn mass(&self) -> PyResult<f64> {
        Ok(self.s()?.dynamics().mass)
    }

    /// Link inertia used in the equations (link + added), kg·m² per unit depth.
    #[getter]
    fn inertia(&self) -> PyResult<f64> {
        Ok(self.s()?.dynamics().inertia)
    }

    /// Half link length l = a + c, m.
    #[getter]
    fn half_length(&self) -> PyResult<f64> {
        Ok(self.s()?.dynamics().l)
    }

    /// Simulated time since construction / last set_state, s.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.s()?.time())
    }

    /// Replace the state: p_cm (2,), theta (N,), p_cm_dot (2,), theta_dot (N,).
    fn set_state(
        &mut self,
        p_cm: ArrayIn<'_>,
        theta: ArrayIn<'_>,
        p_cm_dot: ArrayIn<'_>,
        theta_dot: ArrayIn<'_>,
    ) -> PyResult<()> {
        let n = self.s_mut()?.n_links();
        let state =
            convert::snake_state(n, &p_cm, Some(&theta), Some(&p_cm_dot), Some(&theta_dot))?;
        self.s_mut()?.set_state(state).map_err(err)
    }

    /// State as a dict of arrays: p_cm, theta, p_cm_dot, theta_dot.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.s()?.state();
        let d = PyDict::new(py);
        d.set_item("p_cm", PyArray1::from_slice(py, s.p_cm.as_slice()))?;
        d.set_item("theta", PyArray1::from_slice(py, s.theta.as_slice()))?;
        d.set_item("p_cm_dot", PyArray1::from_slice(py, s.p_cm_dot.as_slice()))?;
        d.set_item(
            "theta_dot",
            PyArray1::from_slice(py, s.theta_dot.as_slice()),
        )?;
        Ok(d)
    }

    /// Paper's generalised coordinates q = [p_x, p_y, θ1, φ1..φ_{N-1}] and q̇ (eqs. 59–61).
    fn generalized_coordinates<'py>(&self, py: Python<'py>) -> PyResult<Pair<'py>> {
        let (q, qd) = self.s()?.state().generalized();
        Ok((
            PyArray1::from_slice(py, q.as_slice()),
            PyArray1::from_slice(py, qd.as_slice()),
        ))
    }

    /// (N, 3) array: link CM x, y (eq. 61) and link angle θ.
    fn link_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.s()?.n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.s()?.link_poses_into(&mut x, &mut y, &mut a);
        convert::columns3(py, &x, &y, &a)
    }

    /// (N, 3) array: link CM vx, vy and angular velocity ω.
    fn link_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.s()?.n_links();
        let (mut x, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.s()?.link_velocities_into(&mut x, &mut y, &mut a);
        convert::columns3(py, &x, &y, &a)
    }

    /// Advance by dt with loads held constant, in n_sub sub-steps. Returns the exact work done by
    /// the joint torques and by the external link loads over the step, (W_joint, W_ext).
    #[pyo3(signature = (dt, joint_torques, link_forces = None, link_torques = None,
                        n_sub = convert::Count(1)))]
    fn step(
        &mut self,
        py: Python<'_>,
        dt: convert::Real,
        joint_torques: ArrayIn<'_>,
        link_forces: Option<ArrayIn<'_>>,
        link_torques: Option<ArrayIn<'_>>,
        n_sub: convert::Count,
    ) -> PyResult<(f64, f64)> {
        let dt = dt.0;
        let n_sub = n_sub.0;
        let n = self.s_mut()?.n_links();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(err(MbsError::NotPositive {
                name: "dt",
                value: dt,
            }));
        }
        if !(1..=snake_mbs::MAX_SUBSTEPS).contains(&n_sub) {
            return Err(PyValueError::new_err(format!(
                "n_sub must be an integer in [1, {}], got {n_sub}",
                snake_mbs::MAX_SUBSTEPS
            )));
        }
        let u = take(
            "joint_torques",
            &joint_torques,
            &[n - 1],
            "N·m per m, one per joint, N-1 = n_links-1",
        )?;
        let (fx, fy) = match &link_forces {
            Some(f) => {
                let v = take("link_forces", f, &[n, 2], "fx, fy per link in N per m")?;
                (
                    v.iter().step_by(2).copied().collect::<Vec<_>>(),
                    v.iter().skip(1).step_by(2).copied().collect::<Vec<_>>(),
                )
            }
            None => (Vec::new(), Vec::new()),
        };
        let tq = match &link_torques {
            Some(t) => take("link_torques", t, &[n], "N·m per m per link, CCW positive")?,
            None => Vec::new(),
        };
        let inner = self.s_mut()?;
        let w = py
            .detach(|| {
                inner.step(
                    dt,
                    LinkLoads {
                        fx: &fx,
                        fy: &fy,
                        torque: &tq,
                    },
                    &u,
                    n_sub,
                )
            })
            .map_err(err)?;
        Ok((w.joint, w.external))
    }

    /// Kinetic energy ½Σ(m|v_i|² + Jθ̇_i²), J per unit depth.
    fn kinetic_energy(&self) -> PyResult<f64> {
        Ok(self.s()?.kinetic_energy())
    }

    /// Linear momentum Σ m v_i, (2,).
    fn linear_momentum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vec_out(py, self.s()?.linear_momentum().as_slice()))
    }

    /// Angular momentum about the CM.
    fn angular_momentum(&self) -> PyResult<f64> {
        Ok(self.s()?.angular_momentum())
    }

    /// Joint angles φ_i = θ_{i+1} − θ_i, (N-1,).
    fn joint_angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vec_out(py, self.s()?.joint_angles().as_slice()))
    }

    /// Joint velocities φ̇_i, (N-1,).
    fn joint_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vec_out(
            py,
            self.s()?.joint_velocities().as_slice(),
        ))
    }

    /// Joint power uᵀφ̇ for joint torques u (N-1,).
    fn joint_power(&self, joint_torques: ArrayIn<'_>) -> PyResult<f64> {
        let n = self.s()?.n_links();
        let u = take("joint_torques", &joint_torques, &[n - 1], "N-1 = n_links-1")?;
        self.s()?.joint_power(&u).map_err(err)
    }

    /// Heading θ̄ = mean link angle (62).
    fn heading(&self) -> PyResult<f64> {
        Ok(self.s()?.heading())
    }

    fn __repr__(&self) -> PyResult<String> {
        let s = self.s()?;
        let g = s.geometry();
        Ok(format!(
            "SnakeMBS(n_links={}, a={}, b={}, c={}, rho_s={}, t={})",
            s.n_links(),
            g.a,
            g.b,
            g.c,
            g.rho_s,
            s.time()
        ))
    }
}

/// Add the MBS classes to `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySnakeMbs>()?;
    Ok(())
}
