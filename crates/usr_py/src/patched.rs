//! Bindings for `vpm_core::PatchedSolver` as `usr_rs._core.PatchedSolver` (local refinement,
//! docs/refinement.md): conversion and GIL release only. Errors as `FluidSolver`'s: `ValueError`
//! naming the parameter and its range, `RuntimeError` for a diverged step.

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, vpm as err};
use crate::fluid::Numerics;
use vpm_core::{Grid, PatchedSolver, Pose, Shape};

/// Two-level VPM solver: the coarse grid on the whole domain and a fine patch around the bodies.
#[pyclass(name = "PatchedSolver", module = "usr_rs._core")]
pub struct PyPatchedSolver {
    inner: convert::Owned<PatchedSolver>,
}

convert::owned_accessors!(PyPatchedSolver, PatchedSolver);

#[pymethods]
impl PyPatchedSolver {
    /// Coarse grid `nx × ny` over `lx × ly` (m); the patch over coarse cells `cells = (i0, j0)`
    /// … `+ size = (mx, my)`, refined `ratio` times; the numerics as `FluidSolver`'s (each level
    /// with its own h; the fine level has no taper).
    #[new]
    #[pyo3(signature = (nx, ny, lx, ly, nu, *, cells, size, ratio, origin = (0.0, 0.0),
                        free_stream = (0.0, 0.0), dt_max = 1e-3, lcfl = 0.1, lambda_f = 1e4,
                        rho_f = 1000.0, threshold = 1e-6, taper_cells = 8,
                        eps_factor = 2.8284271247461903, surface_offset = 0.35,
                        precision = "f64"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        nx: usize,
        ny: usize,
        lx: f64,
        ly: f64,
        nu: f64,
        cells: (usize, usize),
        size: (usize, usize),
        ratio: usize,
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
        let p = n.params(nu, precision)?;
        p.validate(&grid).map_err(err)?;
        let mut inner = PatchedSolver::new(grid, cells, size, ratio, p).map_err(err)?;
        inner
            .set_free_stream(free_stream.0, free_stream.1)
            .map_err(err)?;
        Ok(Self {
            inner: convert::Owned::new(inner, "PatchedSolver"),
        })
    }

    /// Circle of radius `r` (m) at `(x, y)` with rigid velocity; returns the body index. It must
    /// keep `body_clearance` fine cells from the patch edge.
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
        let pose = Pose {
            x,
            y,
            angle,
            vx,
            vy,
            omega,
        };
        self.s_mut()?
            .add_body(Shape::Ellipse { a, b }, pose)
            .map_err(err)
    }

    /// Move body `k` to `pose = (x, y, angle)` and set its rigid `velocity = (vx, vy, omega)`.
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

    /// Free stream U∞ (m/s) on both levels.
    fn set_free_stream(&mut self, ux: f64, uy: f64) -> PyResult<()> {
        self.s_mut()?.set_free_stream(ux, uy).map_err(err)
    }

    /// One step on both levels (GIL released); `dt=None` adaptive. Returns Δt (s).
    #[pyo3(signature = (dt = None))]
    fn step(&mut self, py: Python<'_>, dt: Option<f64>) -> PyResult<f64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.step(dt)).map_err(err)
    }

    /// One adaptive step towards `t_end` (no sliver before it); `None` once reached.
    fn step_to(&mut self, py: Python<'_>, t_end: f64) -> PyResult<Option<f64>> {
        let inner = self.s_mut()?;
        py.detach(|| inner.step_to(t_end)).map_err(err)
    }

    /// Adaptive steps up to `t_end` (GIL released, one call for all of them); returns the number
    /// of steps. `t_end` must be finite and within 1e9 adaptive steps.
    fn advance(&mut self, py: Python<'_>, t_end: f64) -> PyResult<u64> {
        let inner = self.s_mut()?;
        py.detach(|| inner.advance(t_end)).map_err(err)
    }

    /// Simulation time (s).
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.s()?.t())
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.s()?.fine().steps())
    }
    /// `(nx, ny, h)` of the coarse grid.
    #[getter]
    fn coarse_grid(&self) -> PyResult<(usize, usize, f64)> {
        let g = self.s()?.coarse().grid();
        Ok((g.nx, g.ny, g.h))
    }
    /// `(nx, ny, h, x0, y0)` of the fine grid (the patch).
    #[getter]
    fn fine_grid(&self) -> PyResult<(usize, usize, f64, f64, f64)> {
        let g = self.s()?.fine().grid();
        Ok((g.nx, g.ny, g.h, g.x0, g.y0))
    }
    /// Refinement ratio.
    #[getter]
    fn ratio(&self) -> PyResult<usize> {
        Ok(self.s()?.patch().ratio())
    }
    /// Fine cells a body keeps from the patch edge.
    #[getter]
    fn body_clearance(&self) -> PyResult<usize> {
        Ok(self.s()?.body_clearance())
    }
    /// From now on the patch follows its bodies (docs/moving-patch.md): re-placed by whole
    /// coarse cells when a body comes within `trigger` (m) of the region it must stay in.
    fn follow(&mut self, trigger: f64) -> PyResult<()> {
        self.s_mut()?.follow(trigger).map_err(err)
    }
    /// Re-placements of the patch so far.
    #[getter]
    fn shifts(&self) -> PyResult<u64> {
        Ok(self.s()?.shifts())
    }
    /// Wall-clock seconds per part of the steps since the last `reset_phase_times`: each level's
    /// phases (`coarse/<phase>`, `fine/<phase>`, as `FluidSolver.phase_times`) and the two-level
    /// parts (`coupling`: R ω_f and the box solve; `transfers`; `replace`: re-placements).
    fn phase_times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.s()?;
        let d = PyDict::new(py);
        for (level, f) in [("coarse", s.coarse()), ("fine", s.fine())] {
            for ph in vpm_core::phases::Phase::ALL {
                let t = f.phase_times().get(ph).as_secs_f64();
                d.set_item(format!("{level}/{}", ph.name()), t)?;
            }
        }
        let lt = s.level_times();
        d.set_item("coupling", lt.coupling.as_secs_f64())?;
        d.set_item("transfers", lt.transfers.as_secs_f64())?;
        d.set_item("replace", lt.replace.as_secs_f64())?;
        Ok(d)
    }
    /// Zero `phase_times`.
    fn reset_phase_times(&mut self) -> PyResult<()> {
        self.s_mut()?.reset_times();
        Ok(())
    }
    /// Total circulation of both levels (m²/s).
    fn circulation(&self) -> PyResult<f64> {
        Ok(self.s()?.circulation())
    }

    /// The total vorticity `ω_c + R ω_f` on the coarse grid (1/s), shape (ny, nx), a copy.
    fn vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::fluid_view::vorticity(py, self.s()?)
    }

    /// The fine level's vorticity (1/s), shape (ny_f, nx_f), a copy.
    fn fine_vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.s()?.fine();
        convert::field_out(py, f.grid(), f.vorticity())
    }

    /// Forces on body `k` in the last step, as `FluidSolver.forces`.
    fn forces<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyDict>> {
        let f = self.s()?.body_forces(k).map_err(err)?;
        crate::fluid::forces_dict(py, &f)
    }
}

/// Distance (m) from the patch edge that the centre of a body of bounding radius `r` must keep
/// (`vpm_core::patched::body_inset`: raster box r + ε/2 + h_fine plus the clearance of
/// (2·ratio + 4) fine cells), for a patch refined `ratio` times with fine cell `h_fine` and
/// `eps_factor` (ε = eps_factor·h_fine). `ValueError` naming the argument out of range (checked
/// in `vpm_core`).
#[pyfunction]
fn patch_body_inset(r: f64, ratio: usize, h_fine: f64, eps_factor: f64) -> PyResult<f64> {
    vpm_core::patched::body_inset(r, ratio, h_fine, eps_factor).map_err(err)
}

/// Register the class in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPatchedSolver>()?;
    m.add_function(wrap_pyfunction!(patch_body_inset, m)?)?;
    Ok(())
}
