//! `usr_rs._core.defaults()` and `usr_rs._core.limits()`: the numerics defaults and the accepted
//! ranges and caps as the crates own them (`vpm_core::params`, `vpm_core::grid`,
//! `vpm_core::patch`, `vpm_core::landing`, `snake_mbs`), for the typed wrappers and the
//! parameter classes to read instead of restating them.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use vpm_core::grid::{MAX_CELLS, MAX_GRID_CELLS, MIN_CELLS};
use vpm_core::params::{
    EPS_FACTOR_RANGE, LCFL_RANGE, SURFACE_OFFSET_RANGE, TAPER_DIVISOR, THRESHOLD_RANGE,
};
use vpm_core::patch::{MARGIN, MAX_RATIO, MIN_RATIO};
use vpm_core::Params;

/// The default fluid numerics, `name -> value` (`vpm_core::Params::DEFAULT`; ν has none).
#[pyfunction]
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = Params::DEFAULT;
    let d = PyDict::new(py);
    d.set_item("dt_max", p.dt_max)?;
    d.set_item("lcfl", p.lcfl)?;
    d.set_item("lambda_f", p.lambda_f)?;
    d.set_item("rho_f", p.rho_f)?;
    d.set_item("threshold", p.threshold)?;
    d.set_item("taper_cells", p.taper_cells)?;
    d.set_item("eps_factor", p.eps_factor)?;
    d.set_item("surface_offset", p.surface_offset)?;
    d.set_item("precision", p.precision.name())?;
    Ok(d)
}

/// The accepted ranges `name -> (lo, hi)` (which ends are open is in each parameter's doc and
/// error message) and caps `name -> value`.
#[pyfunction]
fn limits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("nx", (MIN_CELLS, MAX_CELLS))?;
    d.set_item("ny", (MIN_CELLS, MAX_CELLS))?;
    d.set_item("grid_cells", MAX_GRID_CELLS)?;
    d.set_item("lcfl", LCFL_RANGE)?;
    d.set_item("threshold", THRESHOLD_RANGE)?;
    let closed = |r: std::ops::RangeInclusive<f64>| (*r.start(), *r.end());
    d.set_item("eps_factor", closed(EPS_FACTOR_RANGE))?;
    d.set_item("surface_offset", closed(SURFACE_OFFSET_RANGE))?;
    d.set_item("taper_cells", (0usize, MAX_CELLS / TAPER_DIVISOR))?;
    d.set_item("taper_divisor", TAPER_DIVISOR)?;
    d.set_item("precision", ("f64", "f32"))?;
    d.set_item("patch_ratio", (MIN_RATIO, MAX_RATIO))?;
    d.set_item("patch_margin", MARGIN)?;
    let [a, b] = vpm_core::patch_dirichlet::PatchPoisson::ALL.map(|m| m.name());
    d.set_item("patch_poisson", (a, b))?;
    d.set_item("n_links", (2usize, snake_mbs::MAX_LINKS))?;
    d.set_item("n_sub", (1usize, snake_mbs::MAX_SUBSTEPS))?;
    d.set_item("max_steps", vpm_core::landing::MAX_STEPS)?;
    Ok(d)
}

/// Register `defaults` and `limits` in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    Ok(())
}
