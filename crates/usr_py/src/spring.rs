//! Bindings for the elastically mounted bodies (`fsi::spring_body`) and their coupled step
//! without a snake (`fsi::SpringSim`) as `usr_rs._core.SpringMount` and `usr_rs._core.SpringSim`:
//! conversion and GIL release only. The same bodies join a snake simulation through
//! `CoupledSim.add_spring_body`, which takes the same arguments ([`shape`], [`body_dict`]).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, fsi as err};
use crate::fluid::PyFluidSolver;
use crate::fluid_view::coupled_class;
use fsi::{Current, Placement, SpringBody, SpringMount, SpringSim};
use vpm_core::Shape;

/// Mass, inertia, a linear spring–damper per degree of freedom (x, y, θ) and the added-mass
/// correction of one elastically mounted rigid body (per unit depth).
#[pyclass(name = "SpringMount", module = "usr_rs._core", frozen, subclass)]
#[derive(Clone, Copy)]
pub struct PySpringMount {
    pub inner: SpringMount,
}

/// `#[pymethods] impl PySpringMount` with the methods `$item` and a read-only attribute per field `$field` of
/// `fsi::SpringMount` (a per-degree-of-freedom array as a tuple).
macro_rules! mount_methods {
    (get { $($field:ident: $ty:ty),* } $($item:tt)*) => {
        #[pymethods]
        impl PySpringMount {
            $($item)*
            $(
                #[getter]
                fn $field(&self) -> $ty {
                    self.inner.$field.into()
                }
            )*
        }
    };
}

mount_methods! {
    get {
        mass: f64,
        inertia: f64,
        stiffness: (f64, f64, f64),
        damping: (f64, f64, f64),
        free: (bool, bool, bool),
        added_mass: (f64, f64, f64)
    }
    /// `mass` (kg/m) and `inertia` about the centre (kg·m²/m), both > 0; per degree of freedom
    /// (x, y, θ): `stiffness` and `damping` (≥ 0), `free` (a fixed one stays at its anchor) and
    /// `added_mass`, the partitioned-coupling correction (≥ 0, 0 = off).
    #[new]
    #[pyo3(signature = (mass, inertia, *, stiffness = (0.0, 0.0, 0.0), damping = (0.0, 0.0, 0.0),
                        free = (true, true, true), added_mass = (0.0, 0.0, 0.0)))]
    fn new(
        mass: convert::Real,
        inertia: convert::Real,
        stiffness: (f64, f64, f64),
        damping: (f64, f64, f64),
        free: (bool, bool, bool),
        added_mass: (f64, f64, f64),
    ) -> PyResult<Self> {
        let mass = mass.0;
        let inertia = inertia.0;
        let inner = SpringMount {
            mass,
            inertia,
            stiffness: stiffness.into(),
            damping: damping.into(),
            free: free.into(),
            added_mass: added_mass.into(),
        };
        inner.validate().map_err(err)?;
        Ok(Self { inner })
    }

    /// Undamped natural frequency in vacuum `√(kᵢ/mᵢ)/2π` (Hz) of degree of freedom `dof`
    /// (0 = x, 1 = y, 2 = θ).
    fn natural_frequency(&self, dof: convert::Count) -> PyResult<f64> {
        let dof = dof.0;
        if dof > 2 {
            return Err(PyValueError::new_err(format!(
                "dof must be 0 (x), 1 (y) or 2 (theta), got {dof}"
            )));
        }
        Ok(self.inner.natural_frequency(dof))
    }
}

/// Potential-flow added mass `(m_a,x, m_a,y, J_a)` of a circle (`r`) or an ellipse (`a`, `b`) in
/// fluid of density `rho_f` (kg/m³): the natural `added_mass` of a `SpringMount`.
#[pyfunction]
#[pyo3(signature = (rho_f, *, r = None, a = None, b = None))]
fn potential_added_mass(
    rho_f: convert::Real,
    r: Option<convert::Real>,
    a: Option<convert::Real>,
    b: Option<convert::Real>,
) -> PyResult<(f64, f64, f64)> {
    let rho_f = rho_f.0;
    if !(rho_f.is_finite() && rho_f > 0.0) {
        return Err(PyValueError::new_err(format!(
            "rho_f must be finite and > 0, got {rho_f}"
        )));
    }
    let m = SpringMount::potential_added_mass(&shape(r, a, b)?, rho_f)
        .ok_or_else(|| PyValueError::new_err("shape must be a circle or an ellipse"))?;
    Ok((m[0], m[1], m[2]))
}

/// The current `U∞(t) = (vx, −vy_amp sin(vy_freq t))` of a coupled simulation's constructor.
pub fn current(vx: convert::Real, vy_amp: convert::Real, vy_freq: convert::Real) -> Current {
    Current {
        vx: vx.0,
        vy_amp: vy_amp.0,
        vy_freq: vy_freq.0,
    }
}

/// The placement of a body anchored at `(x, y, angle)` (see `fsi::Placement`).
pub fn placement(
    x: f64,
    y: f64,
    angle: f64,
    offset: (f64, f64, f64),
    velocity: (f64, f64, f64),
) -> Placement {
    Placement {
        anchor: [x, y, angle],
        offset: offset.into(),
        velocity: velocity.into(),
    }
}

/// A circle (`r`) or an ellipse (`a`, `b`), exactly one of the two given.
pub fn shape(
    r: Option<convert::Real>,
    a: Option<convert::Real>,
    b: Option<convert::Real>,
) -> PyResult<Shape> {
    let (r, a, b) = (r.map(|v| v.0), a.map(|v| v.0), b.map(|v| v.0));
    for (name, v) in [("r", r), ("a", a), ("b", b)] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(PyValueError::new_err(format!(
                "invalid {name} = {v}: allowed finite and > 0 (m)"
            )));
        }
    }
    match (r, a, b) {
        (Some(r), None, None) => Ok(Shape::Circle { r }),
        (None, Some(a), Some(b)) => Ok(Shape::Ellipse { a, b }),
        _ => Err(PyValueError::new_err(
            "give either r (a circle) or both a and b (an ellipse), not both",
        )),
    }
}

/// State and last load of a body as a dict: `x, y, theta, vx, vy, omega` (anchor-relative
/// offsets are `x - anchor[0]` …), `anchor`, `force` (Fx, Fy, M: projection + penalization of the
/// last step) and `energy` (elastic + kinetic, J/m).
pub fn body_dict<'py>(py: Python<'py>, b: &SpringBody) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (q, v) = (b.position(), b.velocity());
    for (k, x) in ["x", "y", "theta"].iter().zip(q) {
        d.set_item(*k, x)?;
    }
    for (k, x) in ["vx", "vy", "omega"].iter().zip(v) {
        d.set_item(*k, x)?;
    }
    let a = b.anchor();
    d.set_item("anchor", (a[0], a[1], a[2]))?;
    let f = b.load().total();
    d.set_item("force", (f[0], f[1], f[2]))?;
    d.set_item("energy", b.energy())?;
    Ok(d)
}

/// Fluid (VPM, Algorithm 1) + elastically mounted rigid bodies, stepped together in Rust (no snake).
#[pyclass(name = "SpringSim", module = "usr_rs._core", unsendable, subclass)]
pub struct PySpringSim {
    inner: SpringSim,
}

coupled_class! {
    PySpringSim, add_body;

    /// The `fluid` (a `FluidSolver` with its numerics and any fixed bodies, moved in: using it
    /// afterwards raises `ValueError`) and the current `U∞(t) = (vx, −vy_amp sin(vy_freq t))`, the
    /// fluid's free stream at every step.
    #[new]
    #[pyo3(signature = (fluid, *, vx = convert::Real(0.0), vy_amp = convert::Real(0.0), vy_freq = convert::Real(0.0)))]
    fn new(
        fluid: &Bound<'_, PyFluidSolver>,
        vx: convert::Real,
        vy_amp: convert::Real,
        vy_freq: convert::Real,
    ) -> PyResult<Self> {
        let current = current(vx, vy_amp, vy_freq);
        let f = fluid.try_borrow_mut()?.take()?;
        Ok(Self {
            inner: SpringSim::new(f, current).map_err(err)?,
        })
    }

    /// Number of spring bodies.
    #[getter]
    fn n_bodies(&self) -> usize {
        self.inner.bodies().len()
    }

    /// Body `k`'s state and last load (see the keys in the docs: x, y, theta, vx, vy, omega,
    /// anchor, force, energy).
    fn body<'py>(&self, py: Python<'py>, k: convert::Count) -> PyResult<Bound<'py, PyDict>> {
        let k = k.0;
        body_dict(py, self.inner.body(k).map_err(err)?)
    }

    /// One coupled step (`dt = None`: the adaptive step); returns Δt.
    #[pyo3(signature = (dt = None))]
    fn step(&mut self, py: Python<'_>, dt: Option<convert::Real>) -> PyResult<f64> {
        let inner = &mut self.inner;
        py.detach(|| inner.step(dt.map(|d| d.0))).map_err(err)
    }

    /// One step towards `t_end` (the adaptive step, the last ones cut to land on it); returns Δt.
    fn step_to(&mut self, py: Python<'_>, t_end: convert::Real) -> PyResult<f64> {
        let t_end = t_end.0;
        let inner = &mut self.inner;
        py.detach(|| inner.step_to(t_end)).map_err(err)
    }

    /// Step until `t_end`; returns the number of steps.
    fn advance(&mut self, py: Python<'_>, t_end: convert::Real) -> PyResult<u64> {
        let t_end = t_end.0;
        let inner = &mut self.inner;
        py.detach(|| inner.advance(t_end)).map_err(err)
    }
}

/// Register the spring-body classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySpringMount>()?;
    m.add_class::<PySpringSim>()?;
    m.add_function(wrap_pyfunction!(potential_added_mass, m)?)?;
    Ok(())
}
