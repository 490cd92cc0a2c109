//! Bindings for `vpm_core::FluidSolver` as `usr_rs._core.FluidSolver`: conversion and GIL release
//! only. Errors (see `convert`): `VpmError::NonFinite` → `RuntimeError` (names the step and
//! time), everything else → `ValueError` (names the parameter and the allowed range). No panics
//! cross the boundary.

use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, vpm as err, ArrayIn, Values};
use vpm_core::{Boundary, FluidSolver, Grid, Params, Pose, Precision, Shape};

/// The solver numerics the Python constructors take by keyword (`FluidSolver`, `PatchedSolver`):
/// one conversion to `vpm_core::Params`.
pub(crate) struct Numerics {
    pub dt_max: f64,
    pub lcfl: f64,
    pub lambda_f: f64,
    pub rho_f: f64,
    pub threshold: f64,
    pub taper_cells: usize,
    pub eps_factor: f64,
    pub surface_offset: f64,
}

impl Numerics {
    /// `Params` for viscosity `nu` with these numerics and the Poisson `precision` name.
    pub(crate) fn params(&self, nu: f64, precision: &str) -> PyResult<Params> {
        let mut p = Params::new(nu);
        p.dt_max = self.dt_max;
        p.lcfl = self.lcfl;
        p.lambda_f = self.lambda_f;
        p.rho_f = self.rho_f;
        p.threshold = self.threshold;
        p.taper_cells = self.taper_cells;
        p.eps_factor = self.eps_factor;
        p.surface_offset = self.surface_offset;
        p.precision = Precision::from_name(precision).ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid precision = {precision:?}: allowed \"f64\" or \"f32\""
            ))
        })?;
        Ok(p)
    }
}

/// 2-D VPM Navier–Stokes solver with Brinkman penalization (Algorithm 1 of the paper).
#[pyclass(name = "FluidSolver", module = "usr_rs._core")]
pub struct PyFluidSolver {
    inner: convert::Owned<FluidSolver>,
}

convert::owned_accessors!(PyFluidSolver, FluidSolver);

impl PyFluidSolver {
    fn field<'py>(&self, py: Python<'py>, f: &[f64]) -> PyResult<Bound<'py, PyArray2<f64>>> {
        convert::field_out(py, self.s()?.grid(), f)
    }
}

#[pymethods]
impl PyFluidSolver {
    #[new]
    #[pyo3(signature = (nx, ny, lx, ly, nu, *, origin = (0.0, 0.0), free_stream = (0.0, 0.0),
                        dt_max = 1e-3, lcfl = 0.1, lambda_f = 1e4, rho_f = 1000.0,
                        threshold = 1e-6, taper_cells = 8, eps_factor = 2.8284271247461903,
                        surface_offset = 0.35, precision = "f64",
                        periodic = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        nx: usize,
        ny: usize,
        lx: f64,
        ly: f64,
        nu: f64,
        origin: (f64, f64),
        free_stream: (f64, f64),
        dt_max: f64,
        lcfl: f64,
        lambda_f: f64,
        rho_f: f64,
        threshold: f64,
        taper_cells: usize,
        eps_factor: f64,
        surface_offset: f64,
        precision: &str,
        periodic: bool,
    ) -> PyResult<Self> {
        let grid = Grid::new(nx, ny, lx, ly, origin).map_err(err)?;
        let n = Numerics {
            dt_max,
            lcfl,
            lambda_f,
            rho_f,
            threshold,
            taper_cells,
            eps_factor,
            surface_offset,
        };
        let mut p = n.params(nu, precision)?;
        p.boundary = if periodic {
            Boundary::Periodic
        } else {
            Boundary::FreeSpace
        };
        let mut inner = FluidSolver::new(grid, p).map_err(err)?;
        inner
            .set_free_stream(free_stream.0, free_stream.1)
            .map_err(err)?;
        Ok(PyFluidSolver {
            inner: convert::Owned::new(inner, "FluidSolver"),
        })
    }

    /// Circle of radius `r` (m) centred at `(x, y)` with rigid velocity; returns the body index.
    #[pyo3(signature = (x, y, r, vx = 0.0, vy = 0.0, omega = 0.0))]
    fn add_circle(
        &mut self,
        x: f64,
        y: f64,
        r: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> PyResult<usize> {
        self.s_mut()?
            .add_circle(x, y, r, (vx, vy, omega))
            .map_err(err)
    }

    /// Ellipse with semi-axes `a`, `b` (m), rotated by `angle` (rad); returns the body index.
    #[pyo3(signature = (x, y, a, b, angle = 0.0, vx = 0.0, vy = 0.0, omega = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn add_ellipse(
        &mut self,
        x: f64,
        y: f64,
        a: f64,
        b: f64,
        angle: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> PyResult<usize> {
        self.s_mut()?
            .add_ellipse(x, y, a, b, angle, (vx, vy, omega))
            .map_err(err)
    }

    /// Static body from signed distances `d` (shape (ny, nx), m, negative inside) sampled at the
    /// cell centres; `(x, y)` is the reference point of its rigid velocity and moments.
    #[pyo3(signature = (d, x, y, vx = 0.0, vy = 0.0, omega = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn add_body_sampled(
        &mut self,
        d: ArrayIn<'_>,
        x: f64,
        y: f64,
        vx: f64,
        vy: f64,
        omega: f64,
    ) -> PyResult<usize> {
        let d = convert::field("sdf", &d, self.s_mut()?.grid(), Values::Any)?;
        if let Some(k) = d.iter().position(|v| v.is_nan()) {
            return Err(PyValueError::new_err(format!(
                "sdf must not contain NaN (index {k})"
            )));
        }
        self.s_mut()?
            .add_body(
                Shape::Sampled { d },
                Pose {
                    x,
                    y,
                    angle: 0.0,
                    vx,
                    vy,
                    omega,
                },
            )
            .map_err(err)
    }

    /// Move body `k` to `pose = (x, y, angle)` (m, m, rad) and set its rigid `velocity = (vx, vy,
    /// omega)` (m/s, m/s, rad/s).
    fn set_pose(
        &mut self,
        k: usize,
        pose: (f64, f64, f64),
        velocity: (f64, f64, f64),
    ) -> PyResult<()> {
        let ((x, y, angle), (vx, vy, omega)) = (pose, velocity);
        self.s_mut()?
            .set_pose(k, x, y, angle, vx, vy, omega)
            .map_err(err)
    }

    /// Free stream U∞ (m/s) for the next step.
    fn set_free_stream(&mut self, ux: f64, uy: f64) -> PyResult<()> {
        self.s_mut()?.set_free_stream(ux, uy).map_err(err)
    }

    /// One step (GIL released); `dt=None` adaptive. Returns the Δt used (s). A given `dt` must
    /// be in `(0, min(h²/(4ν), 1/‖∇u‖∞)]` (diffusion and Lagrangian CFL limits).
    #[pyo3(signature = (dt = None))]
    fn step(&mut self, py: Python<'_>, dt: Option<f64>) -> PyResult<f64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.step(dt)).map_err(err)
    }

    /// Steps 1–2 of Algorithm 1 (Poisson, Δt, projection forces); returns Δt.
    #[pyo3(signature = (dt = None))]
    fn begin_step(&mut self, py: Python<'_>, dt: Option<f64>) -> PyResult<f64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.begin_step(dt)).map_err(err)
    }

    /// Steps 4–5 of Algorithm 1 (penalization + forces, advection, diffusion, taper).
    fn finish_step(&mut self, py: Python<'_>) -> PyResult<()> {
        let inner = self.s_mut()?;
        py.detach(|| inner.finish_step()).map_err(err)
    }

    /// Steps 1–2 towards `t_end`: the adaptive Δt cut by `vpm_core::next_dt_to` so that no
    /// sliver step is left before `t_end` (> t); returns Δt.
    fn begin_step_to(&mut self, py: Python<'_>, t_end: f64) -> PyResult<f64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.begin_step_to(t_end)).map_err(err)
    }

    /// One full step towards `t_end` (see `begin_step_to`); `None` (and no step) once `t_end`
    /// is reached (to 1e-12 relative). Returns the Δt taken.
    fn step_to(&mut self, py: Python<'_>, t_end: f64) -> PyResult<Option<f64>> {
        let inner = self.s_mut()?;
        py.detach(|| inner.step_to(t_end)).map_err(err)
    }

    /// Adaptive steps up to `t_end` (GIL released; `step_to` until reached); returns the number
    /// of steps. `t_end` must be finite and within 1e9 adaptive steps.
    fn advance(&mut self, py: Python<'_>, t_end: f64) -> PyResult<u64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.advance(t_end)).map_err(err)
    }

    /// Set the simulation time (s): finite, >= 0 and at most 1e9 adaptive steps.
    fn set_t(&mut self, t: f64) -> PyResult<()> {
        self.s_mut()?.set_t(t).map_err(err)
    }

    /// Simulation time (s).
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.s()?.t())
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.s()?.steps())
    }
    /// Δt of the last step (s).
    #[getter]
    fn last_dt(&self) -> PyResult<f64> {
        Ok(self.s()?.last_dt())
    }
    /// Cell size (m).
    /// Precision of the Poisson transforms, `"f64"` or `"f32"`.
    #[getter]
    fn precision(&self) -> PyResult<&'static str> {
        Ok(self.s()?.params().precision.name())
    }

    #[getter]
    fn h(&self) -> PyResult<f64> {
        Ok(self.s()?.grid().h)
    }
    /// Number of bodies.
    #[getter]
    fn n_bodies(&self) -> PyResult<usize> {
        Ok(self.s()?.bodies().len())
    }
    /// Largest |ω| (1/s).
    #[getter]
    fn omega_max(&self) -> PyResult<f64> {
        Ok(self.s()?.omega_max())
    }

    /// Vorticity (1/s), shape (ny, nx), a copy.
    fn vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.field(py, self.s()?.vorticity())
    }

    /// Replace the vorticity: shape exactly (ny, nx), finite values.
    fn set_vorticity(&mut self, omega: ArrayIn<'_>) -> PyResult<()> {
        let w = convert::field("vorticity", &omega, self.s_mut()?.grid(), Values::Finite)?;
        self.s_mut()?.set_vorticity(&w).map_err(err)
    }

    /// Velocity `(u, v)` (m/s) of the current vorticity and free stream, each (ny, nx).
    #[allow(clippy::type_complexity)]
    fn velocity<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let inner = self.s_mut()?;
        py.detach(|| inner.update_velocity());
        let s = self.s()?;
        let (u, v) = s.velocity();
        let g = s.grid();
        Ok((convert::field_out(py, g, u)?, convert::field_out(py, g, v)?))
    }

    /// Composite characteristic function χ of all bodies, (ny, nx).
    fn chi<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = *self.s_mut()?.grid();
        convert::field_out(py, &g, self.s_mut()?.chi())
    }

    /// Forces on body `k` in the last step (per unit depth): penalization (55c–d) and
    /// projection (52a–b) force (N/m) and moment about the body centre (N·m/m).
    fn forces<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyDict>> {
        let f = self.s()?.body_forces(k).map_err(err)?;
        forces_dict(py, &f)
    }
}

/// A body's forces as the dict of `FluidSolver.forces` / `PatchedSolver.forces`.
pub(crate) fn forces_dict<'py>(
    py: Python<'py>,
    f: &vpm_core::BodyForces,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fx_pen", f.penalization[0])?;
    d.set_item("fy_pen", f.penalization[1])?;
    d.set_item("m_pen", f.penalization[2])?;
    d.set_item("fx_proj", f.projection[0])?;
    d.set_item("fy_proj", f.projection[1])?;
    d.set_item("m_proj", f.projection[2])?;
    Ok(d)
}

/// Register the fluid classes in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFluidSolver>()?;
    Ok(())
}
