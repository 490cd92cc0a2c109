//! `usr_rs._core`: thin pyo3 bindings. Conversion and GIL release only; the physics lives in
//! `vpm_core` and `snake_mbs`.

mod convert;
mod coupled;
mod fluid;
mod fluid_view;
mod limits;
mod mbs;
mod patched;
mod signals;
mod solver_surface;
mod spring;

use numpy::{PyArray2, ToPyArray};
use pyo3::prelude::*;

/// A named 2-D array returned to Python.
type NamedMatrix<'py> = (&'static str, Bound<'py, PyArray2<f64>>);

/// Structural matrices (D, A, D̄, B̄, V, K) of an N-link snake as a dict of 2-D arrays.
#[pyfunction]
fn snake_matrices<'py>(
    py: Python<'py>,
    n_links: &Bound<'py, PyAny>,
) -> PyResult<Vec<NamedMatrix<'py>>> {
    let n_links = convert::link_count(n_links)?;
    let m = snake_mbs::SnakeMatrices::new(n_links).map_err(|e| convert::mbs(e.into()))?;
    let conv = |x: &nalgebra::DMatrix<f64>| {
        let rows = x.nrows();
        let cols = x.ncols();
        let arr = numpy::ndarray::Array2::from_shape_fn((rows, cols), |(i, j)| x[(i, j)]);
        arr.to_pyarray(py)
    };
    Ok(vec![
        ("D", conv(&m.d)),
        ("A", conv(&m.a)),
        ("DDt_inv", conv(&m.ddt_inv)),
        ("D_bar", conv(&m.d_bar)),
        ("B_bar", conv(&m.b_bar)),
        ("V", conv(&m.v)),
        ("K", conv(&m.k)),
    ])
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(snake_matrices, m)?)?;
    mbs::register(m)?;
    coupled::register(m)?;
    fluid::register(m)?;
    patched::register(m)?;
    spring::register(m)?;
    limits::register(m)?;
    convert::register(m)?;
    Ok(())
}
