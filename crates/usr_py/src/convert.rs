//! The one place where Python values become Rust values and Rust errors become Python exceptions,
//! shared by every binding file. Inputs are checked here (exact shape, finiteness) before they
//! reach the crates; nothing here can panic on user input.
//!
//! Error mapping: a bad input is `ValueError` naming the parameter and the allowed range (or the
//! expected and the given shape); a run that went wrong (non-finite field, diverged MBS step,
//! overlapping links) is `RuntimeError` naming the step and the time.

use numpy::ndarray::{Array2, ArrayViewD};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBool;

use fsi::FsiError;
use nalgebra::{DVector, Vector2};
use snake_mbs::{MbsError, State};
use vpm_core::VpmError;

/// A real-valued array-like (numpy array of an integer or float dtype, list, tuple), converted to
/// f64. Complex, boolean, object and text arrays are a `TypeError` (numpy would drop an imaginary
/// part with only a warning); pyo3 notes the argument's name.
pub struct ArrayIn<'py>(PyArrayLikeDyn<'py, f64, AllowTypeChange>);

impl<'py> std::ops::Deref for ArrayIn<'py> {
    type Target = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for ArrayIn<'py> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let arr = obj
            .py()
            .import("numpy")?
            .call_method1("asarray", (&*obj,))?;
        let dtype = arr.getattr("dtype")?;
        let kind: String = dtype.getattr("kind")?.extract()?;
        if !matches!(kind.as_str(), "f" | "i" | "u") {
            return Err(PyTypeError::new_err(format!(
                "expected a real-valued array (float or integer), got dtype {}",
                dtype.str()?
            )));
        }
        Ok(ArrayIn(arr.extract()?))
    }
}

pyo3::create_exception!(
    _core,
    PatchEdgeError,
    PyValueError,
    "A body would come closer to the refinement patch's edge than its clearance. Attributes: \
     `body` (index), `bbox` and `allowed` (x0, x1, y0, y1 in m)."
);
pyo3::create_exception!(
    _core,
    LinkOverlapError,
    PyRuntimeError,
    "Two non-adjacent links of the swimmer overlap. Attributes: `links` (i, j), `t` (s)."
);

/// `err` with the attributes `attrs` set on its exception object.
fn with_attrs<'py, const N: usize>(
    py: Python<'py>,
    err: PyErr,
    attrs: [(&str, Bound<'py, PyAny>); N],
) -> PyErr {
    for (k, v) in attrs {
        if let Err(e) = err.value(py).setattr(k, v) {
            return e;
        }
    }
    err
}

/// A [`PatchEdgeError`] for a body `body` with box `bbox` outside `allowed`.
fn patch_edge(msg: String, body: usize, bbox: [f64; 4], allowed: [f64; 4]) -> PyErr {
    Python::attach(|py| {
        let tuple = |v: [f64; 4]| {
            (v[0], v[1], v[2], v[3])
                .into_pyobject(py)
                .map(|t| t.into_any())
        };
        match (body.into_pyobject(py), tuple(bbox), tuple(allowed)) {
            (Ok(k), Ok(b), Ok(a)) => with_attrs(
                py,
                PatchEdgeError::new_err(msg),
                [("body", k.into_any()), ("bbox", b), ("allowed", a)],
            ),
            _ => PatchEdgeError::new_err(msg),
        }
    })
}

/// Fluid errors: `NonFinite` → `RuntimeError`, a body at the refinement patch's edge →
/// [`PatchEdgeError`] (a `ValueError`), everything else (bad parameter, body outside the domain,
/// grid too large for the memory) → `ValueError`.
pub fn vpm(e: VpmError) -> PyErr {
    match e {
        VpmError::NonFinite { .. } => PyRuntimeError::new_err(e.to_string()),
        VpmError::BodyOutsidePatch {
            body,
            bbox,
            allowed,
        } => patch_edge(e.to_string(), body, bbox, allowed),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Register the exception classes in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PatchEdgeError", py.get_type::<PatchEdgeError>())?;
    m.add("LinkOverlapError", py.get_type::<LinkOverlapError>())?;
    Ok(())
}

/// Multibody errors of the stand-alone `SnakeMBS`: all `ValueError` (a diverged step leaves the
/// state unchanged and names the `dt` to reduce).
pub fn mbs(e: MbsError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Coupled errors: a run that went wrong (non-finite fluid, diverged MBS, overlapping links) →
/// `RuntimeError`; bad input → `ValueError`.
pub fn fsi(e: FsiError) -> PyErr {
    match e {
        FsiError::Fluid(VpmError::NonFinite { .. }) | FsiError::Mbs(MbsError::Diverged { .. }) => {
            PyRuntimeError::new_err(e.to_string())
        }
        FsiError::Fluid(VpmError::BodyOutsidePatch {
            body,
            bbox,
            allowed,
        }) => patch_edge(e.to_string(), body, bbox, allowed),
        FsiError::Overlap { i, j, t } => Python::attach(|py| {
            let err = LinkOverlapError::new_err(e.to_string());
            match ((i, j).into_pyobject(py), t.into_pyobject(py)) {
                (Ok(l), Ok(t)) => {
                    with_attrs(py, err, [("links", l.into_any()), ("t", t.into_any())])
                }
                _ => err,
            }
        }),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Whether `obj` is a Python or numpy `bool` (refused where a number is meant).
fn is_bool(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyBool>()
        || obj
            .get_type()
            .name()
            .is_ok_and(|n| n == "bool_" || n == "bool")
}

/// A real-number argument: a Python or numpy float or int, not a `bool` or a complex number
/// (`TypeError`, which pyo3 prefixes with the argument's name). Finiteness and range are the
/// callee's check, which names the parameter.
#[derive(Debug, Clone, Copy)]
pub struct Real(pub f64);

impl<'a, 'py> FromPyObject<'a, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if is_bool(&obj) {
            return Err(PyTypeError::new_err(format!(
                "expected a real number, got the bool {}",
                obj.repr()?
            )));
        }
        Ok(Real(obj.extract::<f64>()?))
    }
}

/// A count or index argument: a Python or numpy integer in `[0, 2⁶⁴)`, not a `bool` or a float
/// (`TypeError` naming the argument, through pyo3). Upper limits are the callee's check.
#[derive(Debug, Clone, Copy)]
pub struct Count(pub usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Count {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let bad = || -> PyResult<PyErr> {
            Ok(PyTypeError::new_err(format!(
                "expected an integer >= 0, got {}",
                obj.repr()?
            )))
        };
        if is_bool(&obj) {
            return Err(bad()?);
        }
        match obj.extract::<u64>() {
            Ok(v) => usize::try_from(v)
                .map(Count)
                .map_err(|_| bad().unwrap_or_else(|e| e)),
            Err(_) => Err(bad()?),
        }
    }
}

/// A pair `(a, b)` of real numbers.
pub fn pair((a, b): (Real, Real)) -> (f64, f64) {
    (a.0, b.0)
}

/// A link count from any Python integer, checked against `[2, MAX_LINKS]` before anything is
/// allocated (an int beyond 64 bits is a `ValueError` too, not an `OverflowError`).
pub fn link_count(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let bad = || -> PyResult<PyErr> {
        Ok(PyValueError::new_err(format!(
            "n_links must be an integer in [2, {}], got {}",
            snake_mbs::MAX_LINKS,
            obj.repr()?
        )))
    };
    if obj.is_instance_of::<PyBool>() {
        return Err(bad()?);
    }
    // Python and numpy integers (anything with __index__); floats and overflow are errors.
    let n = match obj.extract::<i64>() {
        Ok(v) => usize::try_from(v.max(0)).unwrap_or(usize::MAX),
        Err(_) => return Err(bad()?),
    };
    snake_mbs::check_link_count(n).map_err(|e| mbs(e.into()))?;
    Ok(n)
}

/// `(a,)` / `(a, b)` as Python prints a shape.
pub fn shape_str(s: &[usize]) -> String {
    match s {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            s.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A core object a Python class owns until it is moved into a `CoupledSim` (`FluidSolver`,
/// `SnakeMBS`); using it afterwards is a `ValueError` naming the class.
pub struct Owned<T> {
    value: Option<T>,
    class: &'static str,
}

impl<T> Owned<T> {
    /// Own `value`, shown to Python as `class`.
    pub fn new(value: T, class: &'static str) -> Self {
        Self {
            value: Some(value),
            class,
        }
    }
    fn moved(&self) -> PyErr {
        PyValueError::new_err(format!(
            "this {} was given to a CoupledSim or SpringSim (which owns it now); use that \
             simulation",
            self.class
        ))
    }
    /// The object, or the error once it was moved.
    pub fn get(&self) -> PyResult<&T> {
        self.value.as_ref().ok_or_else(|| self.moved())
    }
    /// The object, mutably, or the error once it was moved.
    pub fn get_mut(&mut self) -> PyResult<&mut T> {
        let err = self.moved();
        self.value.as_mut().ok_or(err)
    }
    /// Move the object out; this handle is unusable afterwards.
    pub fn take(&mut self) -> PyResult<T> {
        let err = self.moved();
        self.value.take().ok_or(err)
    }
}

/// `s()`, `s_mut()` (the owned core object, or the "given to a CoupledSim" error) and `take()` (move
/// it out) for a pyclass `$class` whose field `inner` is an [`Owned`]`<$core>`.
macro_rules! owned_accessors {
    ($class:ty, $core:ty) => {
        impl $class {
            fn s(&self) -> PyResult<&$core> {
                self.inner.get()
            }
            fn s_mut(&mut self) -> PyResult<&mut $core> {
                self.inner.get_mut()
            }
            /// Move the core object out (into a `CoupledSim`).
            pub fn take(&mut self) -> PyResult<$core> {
                self.inner.take()
            }
        }
    };
}
pub(crate) use owned_accessors;

/// A 1-D array output.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Whether [`take`] also requires every element to be finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Values {
    /// NaN or ±inf is a `ValueError` naming the first offending index.
    Finite,
    /// Any float (the callee checks what it needs, e.g. NaN-free signed distances).
    Any,
}

/// Copy `view` into a flat C-order `Vec` after checking that its shape is exactly `shape`
/// (a transposed or flattened array is an error, never silently reshaped) and, for
/// [`Values::Finite`], that every element is finite. `what` describes the expected content.
pub fn take(
    name: &str,
    view: ArrayViewD<'_, f64>,
    shape: &[usize],
    what: &str,
    values: Values,
) -> PyResult<Vec<f64>> {
    if view.shape() != shape {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {} ({what}), got {}",
            shape_str(shape),
            shape_str(view.shape())
        )));
    }
    let v: Vec<f64> = view.iter().copied().collect();
    if values == Values::Finite {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            let idx = match shape {
                [_, cols] if *cols > 0 => format!("[{}, {}]", i / cols, i % cols),
                _ => format!("[{i}]"),
            };
            return Err(PyValueError::new_err(format!(
                "{name}{idx} must be finite, got {}",
                v[i]
            )));
        }
    }
    Ok(v)
}

/// [`take`] for an array-like argument.
pub fn take_in(
    name: &str,
    arr: &ArrayIn<'_>,
    shape: &[usize],
    what: &str,
    values: Values,
) -> PyResult<Vec<f64>> {
    take(name, arr.as_array(), shape, what, values)
}

/// A finite vector of length `n` (the message speaks of a length, not a shape).
pub fn vector(name: &str, arr: &ArrayIn<'_>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let view = arr.as_array();
    match view.shape() {
        [m] if *m == n => take(name, view, &[n], what, Values::Finite),
        [m] => Err(PyValueError::new_err(format!(
            "{name} must have length {n} ({what}), got {m}"
        ))),
        s => Err(PyValueError::new_err(format!(
            "{name} must have length {n} ({what}), got an array of shape {}",
            shape_str(s)
        ))),
    }
}

/// The MBS state of `n` links from its four array arguments, each a finite vector of its length:
/// `p_cm` (2, m), `theta` (n, absolute link angles, rad), `p_cm_dot` (2, m/s), `theta_dot`
/// (n, rad/s). A missing (`None`) argument is zeros. One rule, one message for every binding
/// that takes a state (`SnakeMBS.set_state`, `CoupledSim(...)`, `CoupledSim.set_state`).
pub fn snake_state(
    n: usize,
    p_cm: &ArrayIn<'_>,
    theta: Option<&ArrayIn<'_>>,
    p_cm_dot: Option<&ArrayIn<'_>>,
    theta_dot: Option<&ArrayIn<'_>>,
) -> PyResult<State> {
    let opt = |name, arr: Option<&ArrayIn<'_>>, k, what| match arr {
        Some(v) => vector(name, v, k, what),
        None => Ok(vec![0.0; k]),
    };
    let xy = |v: Vec<f64>| Vector2::new(v[0], v[1]);
    Ok(State {
        p_cm: xy(vector("p_cm", p_cm, 2, "x, y in m")?),
        theta: DVector::from_vec(opt(
            "theta",
            theta,
            n,
            "absolute link angles in rad, N = n_links",
        )?),
        p_cm_dot: xy(opt("p_cm_dot", p_cm_dot, 2, "m/s")?),
        theta_dot: DVector::from_vec(opt("theta_dot", theta_dot, n, "rad/s, N = n_links")?),
    })
}

/// A grid field of shape exactly `(ny, nx)`.
pub fn field(
    name: &str,
    arr: &ArrayIn<'_>,
    grid: &vpm_core::Grid,
    values: Values,
) -> PyResult<Vec<f64>> {
    take_in(
        name,
        arr,
        &[grid.ny, grid.nx],
        &format!("(ny, nx) = ({}, {}) of the grid", grid.ny, grid.nx),
        values,
    )
}

/// A `(rows, cols)` array from row-major `data` (an error, not a panic, if the sizes disagree).
pub fn array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = data.len();
    Array2::from_shape_vec((rows, cols), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|_| {
            PyRuntimeError::new_err(format!(
                "internal: {n} values do not fill a ({rows}, {cols}) array"
            ))
        })
}

/// A grid field `(ny, nx)` from row-major `data`.
pub fn field_out<'py>(
    py: Python<'py>,
    grid: &vpm_core::Grid,
    data: &[f64],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    array2(py, grid.ny, grid.nx, data.to_vec())
}

/// `(n, 3)` rows `[a[i], b[i], c[i]]` (link poses, link velocities).
pub fn columns3<'py>(
    py: Python<'py>,
    a: &[f64],
    b: &[f64],
    c: &[f64],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = a.len().min(b.len()).min(c.len());
    let data = (0..n).flat_map(|i| [a[i], b[i], c[i]]).collect();
    array2(py, n, 3, data)
}
