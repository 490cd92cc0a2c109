//! The fluid accessors every coupled simulation class shares (`CoupledSim`, `SpringSim`): the
//! vorticity out and in (with the time, for checkpoints), χ, the grid and the checked import of
//! an exported state. One implementation each; the pyclasses forward to them.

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
