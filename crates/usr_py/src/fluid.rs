//! Bindings for `vpm_core::FluidSolver` as `usr_rs._core.FluidSolver`: the shared fluid-solver
//! surface ([`crate::solver_surface::fluid_class!`]) plus what only the one-level solver has.
//! Errors (see `convert`): `VpmError::NonFinite` → `RuntimeError` (names the step and time),
//! everything else → `ValueError` (names the parameter and the allowed range). No panics cross
//! the boundary.

use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, vpm as err, ArrayIn, Count, Real, Values};
use crate::solver_surface::{fluid_class, Numerics};
use vpm_core::{Boundary, Flow, FluidSolver, Grid, Params, Pose, Shape};

fluid_class! {
    /// 2-D VPM Navier–Stokes solver with Brinkman penalization (Algorithm 1 of the paper).
    PyFluidSolver(FluidSolver, "FluidSolver");
    new(* periodic: bool = false) => |grid, mut p: Params, periodic: bool| {
        p.boundary = if periodic {
            Boundary::Periodic
        } else {
            Boundary::FreeSpace
        };
        FluidSolver::new(grid, p).map_err(err)
    };
    get {
        /// Precision of the Poisson transforms, `"f64"` or `"f32"`.
        precision: &'static str = |s| s.params().precision.name();
        /// Cell size (m).
        h: f64 = |s| s.grid().h;
        /// Number of bodies.
        n_bodies: usize = |s| s.bodies().len();
        /// Largest |ω| (1/s).
        omega_max: f64 = |s| s.omega_max();
    }

    /// Static body from signed distances `d` (shape (ny, nx), m, negative inside) sampled at the
    /// cell centres; `(x, y)` is the reference point of its rigid velocity and moments.
    #[pyo3(signature = (d, x, y, vx = Real(0.0), vy = Real(0.0), omega = Real(0.0)))]
    #[allow(clippy::too_many_arguments)]
    fn add_body_sampled(
        &mut self,
        d: ArrayIn<'_>,
        x: Real,
        y: Real,
        vx: Real,
        vy: Real,
        omega: Real,
    ) -> PyResult<usize> {
        let d = convert::field("sdf", &d, self.s_mut()?.grid(), Values::Any)?;
        if let Some(k) = d.iter().position(|v| v.is_nan()) {
            return Err(PyValueError::new_err(format!(
                "sdf must not contain NaN (index {k})"
            )));
        }
        let pose = Pose::moving(x.0, y.0, 0.0, (vx.0, vy.0, omega.0));
        self.s_mut()?
            .add_body(Shape::Sampled { d }, pose)
            .map_err(err)
    }

    /// Set the simulation time (s): finite, >= 0 and at most 1e9 adaptive steps.
    fn set_t(&mut self, t: Real) -> PyResult<()> {
        self.s_mut()?.set_t(t.0).map_err(err)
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
}

/// Register the fluid classes in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFluidSolver>()?;
    Ok(())
}
