//! The fluid accessors every coupled simulation class shares (`CoupledSim`, `SpringSim`): the
//! clock, the vorticity out and in (with the time, for checkpoints), χ, the grid and the checked
//! import of an exported state. One implementation each, bound once by [`coupled_class!`].

use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{self, vpm as e, ArrayIn, Values};
use vpm_core::Flow;

/// Vorticity `(ny, nx)`.
pub fn vorticity<'py>(py: Python<'py>, f: &dyn Flow) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = *f.domain_grid();
    let mut w = g.zeros();
    f.vorticity_into(&mut w);
    convert::field_out(py, &g, &w)
}

/// Replace the vorticity (shape exactly `(ny, nx)`, finite) and the time `t` (finite, >= 0,
/// within 1e9 adaptive steps); on error nothing changes.
pub fn set_vorticity(f: &mut dyn Flow, omega: &ArrayIn<'_>, t: f64) -> PyResult<()> {
    let g = *f.domain_grid();
    let w = convert::field("vorticity", omega, &g, Values::Finite)?;
    f.set_vorticity_at(&w, t).map_err(e)
}

/// Characteristic function χ `(ny, nx)` of all bodies.
pub fn chi<'py>(py: Python<'py>, f: &mut dyn Flow) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = *f.domain_grid();
    let mut c = g.zeros();
    f.chi_into(&mut c);
    convert::field_out(py, &g, &c)
}

/// Grid `(nx, ny, h, x0, y0)`.
pub fn grid(f: &dyn Flow) -> (usize, usize, f64, f64, f64) {
    let g = f.domain_grid();
    let x = g.extent();
    (g.nx, g.ny, g.h, x[0], x[2])
}

/// An exported solver state given back: exactly `len` finite values.
pub fn state_in(s: &ArrayIn<'_>, len: usize) -> PyResult<Vec<f64>> {
    convert::take_in(
        "solver state",
        s,
        &[len],
        "as returned by export_state for this simulation",
        Values::Finite,
    )
}

/// `#[pymethods]` of a coupled simulation class `$class` whose `inner` has `t()`, `fluid()`,
/// `fluid_mut()` (a `vpm_core::Flow`), `export_state()`, `import_state()` and `$add(shape, mount,
/// placement)` (errors an `FsiError`): the class's own methods `$own`, then the method `$add`
/// adding a spring body, the fluid's clock and fields and the saved state, the same for every
/// coupled class.
macro_rules! coupled_class {
    ($class:ident, $add:ident; $($own:tt)*) => {
        #[pymethods]
        impl $class {
            $($own)*

            /// Add an elastically mounted body on `mount` anchored at `(x, y, angle)`: a circle
            /// (`r`) or an ellipse (`a`, `b`), starting at anchor + `offset` (per free degree of
            /// freedom) with `velocity`, coupled in every following step. Returns its index among
            /// the spring bodies.
            #[pyo3(signature = (mount, x, y, *, r = None, a = None, b = None,
                                angle = $crate::convert::Real(0.0),
                                offset = (0.0, 0.0, 0.0), velocity = (0.0, 0.0, 0.0)))]
            #[allow(clippy::too_many_arguments)]
            fn $add(
                &mut self,
                mount: &$crate::spring::PySpringMount,
                x: $crate::convert::Real,
                y: $crate::convert::Real,
                r: Option<$crate::convert::Real>,
                a: Option<$crate::convert::Real>,
                b: Option<$crate::convert::Real>,
                angle: $crate::convert::Real,
                offset: (f64, f64, f64),
                velocity: (f64, f64, f64),
            ) -> PyResult<usize> {
                let placement = $crate::spring::placement(x.0, y.0, angle.0, offset, velocity);
                self.inner
                    .$add($crate::spring::shape(r, a, b)?, mount.inner, placement)
                    .map_err($crate::convert::fsi)
            }

            /// Simulation time (s).
            #[getter]
            fn t(&self) -> f64 {
                self.inner.t()
            }

            /// Fluid steps taken.
            #[getter]
            fn steps(&self) -> u64 {
                vpm_core::Flow::steps(self.inner.fluid())
            }

            /// Last Δt (s).
            #[getter]
            fn last_dt(&self) -> f64 {
                vpm_core::Flow::last_dt(self.inner.fluid())
            }

            /// Vorticity `(ny, nx)`.
            fn vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
                $crate::fluid_view::vorticity(py, self.inner.fluid())
            }

            /// Replace the vorticity (shape exactly `(ny, nx)`, finite) and the simulation time
            /// `t` (finite, >= 0, within 1e9 adaptive steps) to resume from a checkpoint, then
            /// `import_state`. On error nothing changes.
            fn set_vorticity(
                &mut self,
                omega: $crate::convert::ArrayIn<'_>,
                t: $crate::convert::Real,
            ) -> PyResult<()> {
                $crate::fluid_view::set_vorticity(self.inner.fluid_mut(), &omega, t.0)
            }

            /// Solver state besides ω (and the MBS state): the fluid's projection history and
            /// forces, the bodies' held corrections and loads, the work counters. Save it with the
            /// vorticity for an exact resume.
            fn export_state<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
                numpy::IntoPyArray::into_pyarray(
                    numpy::ndarray::Array1::from(self.inner.export_state()),
                    py,
                )
            }

            /// Restore `export_state` (same bodies added); call after `set_vorticity` (with the
            /// checkpoint's `t`) and, with a snake, `set_state`. Validated: length as exported,
            /// finite, `t` equal to the fluid time, the MBS clock within `[0, t]`, counters and
            /// histories plausible. On error nothing changes.
            fn import_state(&mut self, s: $crate::convert::ArrayIn<'_>) -> PyResult<()> {
                let v = $crate::fluid_view::state_in(&s, self.inner.export_state().len())?;
                self.inner
                    .import_state(&v)
                    .map_err($crate::convert::fsi)
            }

            /// Characteristic function χ `(ny, nx)` of all bodies.
            fn chi<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
                $crate::fluid_view::chi(py, self.inner.fluid_mut())
            }

            /// Grid `(nx, ny, h, x0, y0)`.
            fn grid(&self) -> (usize, usize, f64, f64, f64) {
                $crate::fluid_view::grid(self.inner.fluid())
            }
        }
    };
}
pub(crate) use coupled_class;
