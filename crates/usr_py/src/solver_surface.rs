//! The one binding surface of both fluid solvers (`FluidSolver`, `PatchedSolver`): the
//! constructor's grid and numerics keywords (their defaults read from `vpm_core::Params::DEFAULT`)
//! and every method the two share, written once in [`fluid_class!`]; each class adds only what
//! is its own. Conversion and GIL release only; errors as `convert` maps them.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::Real;
use vpm_core::{Params, Precision};

/// The solver numerics the Python constructors take by keyword: one conversion to
/// `vpm_core::Params`.
pub(crate) struct Numerics {
    pub dt_max: Real,
    pub lcfl: Real,
    pub lambda_f: Real,
    pub rho_f: Real,
    pub threshold: Real,
    pub taper_cells: crate::convert::Count,
    pub eps_factor: Real,
    pub surface_offset: Real,
}

impl Numerics {
    /// `Params` for viscosity `nu` with these numerics and the Poisson `precision` name.
    pub(crate) fn params(&self, nu: f64, precision: &str) -> PyResult<Params> {
        let mut p = Params::new(nu);
        p.dt_max = self.dt_max.0;
        p.lcfl = self.lcfl.0;
        p.lambda_f = self.lambda_f.0;
        p.rho_f = self.rho_f.0;
        p.threshold = self.threshold.0;
        p.taper_cells = self.taper_cells.0;
        p.eps_factor = self.eps_factor.0;
        p.surface_offset = self.surface_offset.0;
        p.precision = Precision::from_name(precision).ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid precision = {precision:?}: allowed \"f64\" or \"f32\""
            ))
        })?;
        Ok(p)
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

/// A fluid-solver class `$class` (Python name `$name`) owning a `$core: vpm_core::Flow`: the
/// `#[pyclass]` with its accessors, then `#[pymethods]` with
/// `new(nx, ny, lx, ly, nu, *, <$kw>, origin, free_stream, <numerics>, precision)` building the
/// core with `$build(grid, params, $kw...)` and every shared method; `get { name: T = |s| value; }`
/// are the class's read-only attributes (`s` the core), `$own` its other methods.
macro_rules! fluid_class {
    (
        $(#[$attr:meta])*
        $class:ident($core:ty, $name:tt);
        new(* $($kw:ident: $kwty:ty $(= $kwdef:tt)?),*) => $build:expr;
        get { $($(#[$gdoc:meta])* $get:ident: $gty:ty = |$gs:ident| $gval:expr;)* }
        $($own:tt)*
    ) => {
        $(#[$attr])*
        #[pyclass(name = $name, module = "usr_rs._core")]
        pub struct $class {
            inner: $crate::convert::Owned<$core>,
        }

        $crate::convert::owned_accessors!($class, $core);

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (nx, ny, lx, ly, nu, *, $($kw $(= $kwdef)?,)*
                                origin = (Real(0.0), Real(0.0)), free_stream = (Real(0.0), Real(0.0)),
                                dt_max = Real(Params::DEFAULT.dt_max),
                                lcfl = Real(Params::DEFAULT.lcfl),
                                lambda_f = Real(Params::DEFAULT.lambda_f),
                                rho_f = Real(Params::DEFAULT.rho_f),
                                threshold = Real(Params::DEFAULT.threshold),
                                taper_cells = Count(Params::DEFAULT.taper_cells),
                                eps_factor = Real(Params::DEFAULT.eps_factor),
                                surface_offset = Real(Params::DEFAULT.surface_offset),
                                precision = Params::DEFAULT.precision.name()))]
            #[allow(clippy::too_many_arguments)]
            fn new(
                nx: Count,
                ny: Count,
                lx: Real,
                ly: Real,
                nu: Real,
                $($kw: $kwty,)*
                origin: (Real, Real),
                free_stream: (Real, Real),
                dt_max: Real,
                lcfl: Real,
                lambda_f: Real,
                rho_f: Real,
                threshold: Real,
                taper_cells: Count,
                eps_factor: Real,
                surface_offset: Real,
                precision: &str,
            ) -> PyResult<Self> {
                let grid = Grid::new(nx.0, ny.0, lx.0, ly.0, convert::pair(origin)).map_err(err)?;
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
                let p = n.params(nu.0, precision)?;
                p.validate(&grid).map_err(err)?;
                let mut inner: $core = ($build)(grid, p, $($kw),*)?;
                let (ux, uy) = convert::pair(free_stream);
                inner.set_free_stream(ux, uy).map_err(err)?;
                Ok(Self {
                    inner: convert::Owned::new(inner, $name),
                })
            }

            $(
                $(#[$gdoc])*
                #[getter]
                fn $get(&self) -> PyResult<$gty> {
                    let $gs = self.s()?;
                    Ok($gval)
                }
            )*

            /// Circle of radius `r` (m) centred at `(x, y)` with rigid velocity; returns the body
            /// index.
            #[pyo3(signature = (x, y, r, vx = Real(0.0), vy = Real(0.0), omega = Real(0.0)))]
            fn add_circle(
                &mut self,
                x: Real,
                y: Real,
                r: Real,
                vx: Real,
                vy: Real,
                omega: Real,
            ) -> PyResult<usize> {
                let pose = Pose::moving(x.0, y.0, 0.0, (vx.0, vy.0, omega.0));
                Flow::add_body(self.s_mut()?, Shape::Circle { r: r.0 }, pose).map_err(err)
            }

            /// Ellipse with semi-axes `a`, `b` (m), rotated by `angle` (rad); returns the body
            /// index.
            #[pyo3(signature = (x, y, a, b, angle = Real(0.0), vx = Real(0.0), vy = Real(0.0),
                                omega = Real(0.0)))]
            #[allow(clippy::too_many_arguments)]
            fn add_ellipse(
                &mut self,
                x: Real,
                y: Real,
                a: Real,
                b: Real,
                angle: Real,
                vx: Real,
                vy: Real,
                omega: Real,
            ) -> PyResult<usize> {
                let pose = Pose::moving(x.0, y.0, angle.0, (vx.0, vy.0, omega.0));
                let shape = Shape::Ellipse { a: a.0, b: b.0 };
                Flow::add_body(self.s_mut()?, shape, pose).map_err(err)
            }

            /// Move body `k` to `pose = (x, y, angle)` (m, m, rad) and set its rigid `velocity =
            /// (vx, vy, omega)` (m/s, m/s, rad/s).
            fn set_pose(
                &mut self,
                k: Count,
                pose: (Real, Real, Real),
                velocity: (Real, Real, Real),
            ) -> PyResult<()> {
                let ((x, y, angle), (vx, vy, omega)) = (pose, velocity);
                let pose = Pose::moving(x.0, y.0, angle.0, (vx.0, vy.0, omega.0));
                Flow::set_pose(self.s_mut()?, k.0, pose).map_err(err)
            }

            /// Free stream U∞ (m/s) for the next step.
            fn set_free_stream(&mut self, ux: Real, uy: Real) -> PyResult<()> {
                Flow::set_free_stream(self.s_mut()?, ux.0, uy.0).map_err(err)
            }

            /// One step (GIL released); `dt=None` adaptive. Returns the Δt used (s). A given
            /// `dt` must be in `(0, min(h²/(4ν), 1/‖∇u‖∞)]` (diffusion and Lagrangian CFL
            /// limits).
            #[pyo3(signature = (dt = None))]
            fn step(&mut self, py: Python<'_>, dt: Option<Real>) -> PyResult<f64> {
                let inner = self.s_mut()?;
                py.detach(|| inner.step(dt.map(|d| d.0))).map_err(err)
            }

            /// Steps 1–2 of Algorithm 1 (Poisson, Δt, projection forces); returns Δt.
            #[pyo3(signature = (dt = None))]
            fn begin_step(&mut self, py: Python<'_>, dt: Option<Real>) -> PyResult<f64> {
                let inner = self.s_mut()?;
                py.detach(|| Flow::begin_step(inner, dt.map(|d| d.0))).map_err(err)
            }

            /// Steps 4–5 of Algorithm 1 (penalization + forces, advection, diffusion, taper).
            fn finish_step(&mut self, py: Python<'_>) -> PyResult<()> {
                let inner = self.s_mut()?;
                py.detach(|| Flow::finish_step(inner)).map_err(err)
            }

            /// Steps 1–2 towards `t_end`: the adaptive Δt cut by `vpm_core::next_dt_to` so that
            /// no sliver step is left before `t_end` (> t); returns Δt.
            fn begin_step_to(&mut self, py: Python<'_>, t_end: Real) -> PyResult<f64> {
                let inner = self.s_mut()?;
                py.detach(|| Flow::begin_step_to(inner, t_end.0)).map_err(err)
            }

            /// One full step towards `t_end` (see `begin_step_to`); `None` (and no step) once
            /// `t_end` is reached (to 1e-12 relative). Returns the Δt taken.
            fn step_to(&mut self, py: Python<'_>, t_end: Real) -> PyResult<Option<f64>> {
                let inner = self.s_mut()?;
                py.detach(|| Flow::step_towards(inner, t_end.0)).map_err(err)
            }

            /// Adaptive steps up to `t_end` (GIL released per chunk of steps, Ctrl-C checked
            /// between chunks); returns the number of steps. `t_end` must be finite and within
            /// 1e9 adaptive steps.
            fn advance(&mut self, py: Python<'_>, t_end: Real) -> PyResult<u64> {
                let inner = self.s_mut()?;
                crate::signals::advance_in_chunks(py, inner, t_end.0)
            }

            /// Simulation time (s).
            #[getter]
            fn t(&self) -> PyResult<f64> {
                Ok(Flow::t(self.s()?))
            }
            /// Steps taken.
            #[getter]
            fn steps(&self) -> PyResult<u64> {
                Ok(Flow::steps(self.s()?))
            }
            /// Δt of the last step (s).
            #[getter]
            fn last_dt(&self) -> PyResult<f64> {
                Ok(Flow::last_dt(self.s()?))
            }

            /// The vorticity on the domain's grid (1/s), shape (ny, nx), a copy (for a patched
            /// solver the total `ω_c + R ω_f`).
            fn vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                crate::fluid_view::vorticity(py, self.s()?)
            }

            /// Composite characteristic function χ of all bodies on the domain's grid, (ny, nx).
            fn chi<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                crate::fluid_view::chi(py, self.s_mut()?)
            }

            /// Forces on body `k` in the last step (per unit depth): penalization (55c–d) and
            /// projection (52a–b) force (N/m) and moment about the body centre (N·m/m).
            fn forces<'py>(&self, py: Python<'py>, k: Count) -> PyResult<Bound<'py, PyDict>> {
                let f = Flow::body_forces(self.s()?, k.0).map_err(err)?;
                crate::solver_surface::forces_dict(py, &f)
            }

            $($own)*
        }
    };
}
pub(crate) use fluid_class;
