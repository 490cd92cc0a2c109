//! Bindings for `vpm_core::PatchedSolver` as `usr_rs._core.PatchedSolver` (local refinement,
//! docs/refinement.md): the shared fluid-solver surface
//! ([`crate::solver_surface::fluid_class!`]) plus the patch's own accessors. Errors as
//! `FluidSolver`'s: `ValueError` naming the parameter and its range, `RuntimeError` for a
//! diverged step.

use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, vpm as err, Count, Real};
use crate::solver_surface::{fluid_class, Numerics};
use vpm_core::patch_dirichlet::PatchPoisson;
use vpm_core::{Flow, Grid, Params, PatchedSolver, Pose, Shape};

fluid_class! {
    /// Two-level VPM solver: the coarse grid on the whole domain and a fine patch around the bodies.
    PyPatchedSolver(PatchedSolver, "PatchedSolver");
    new(* cells: (Count, Count), size: (Count, Count), ratio: Count) =>
        |grid, p: Params, cells: (Count, Count), size: (Count, Count), ratio: Count| {
            PatchedSolver::new(grid, (cells.0 .0, cells.1 .0), (size.0 .0, size.1 .0), ratio.0, p)
                .map_err(err)
        };
    get {
        /// `(nx, ny, h)` of the coarse grid.
        coarse_grid: (usize, usize, f64) = |s| {
            let g = s.coarse().grid();
            (g.nx, g.ny, g.h)
        };
        /// `(nx, ny, h, x0, y0)` of the fine grid (the patch).
        fine_grid: (usize, usize, f64, f64, f64) = |s| {
            let g = s.fine().grid();
            (g.nx, g.ny, g.h, g.x0, g.y0)
        };
        /// Refinement ratio.
        ratio: usize = |s| s.patch().ratio();
        /// Fine cells a body keeps from the patch edge.
        body_clearance: usize = |s| s.body_clearance();
        /// Re-placements of the patch so far.
        shifts: u64 = |s| s.shifts();
    }

    /// From now on the patch follows its bodies (docs/moving-patch.md): re-placed by whole
    /// coarse cells when a body comes within `trigger` (m) of the region it must stay in.
    fn follow(&mut self, trigger: f64) -> PyResult<()> {
        self.s_mut()?.follow(trigger).map_err(err)
    }
    /// How the fine level gets its streamfunction: `"superposition"` (the default) or
    /// `"dirichlet"` (docs/refinement.md, "Patch Poisson methods").
    #[getter]
    fn patch_poisson(&self) -> PyResult<&'static str> {
        Ok(self.s()?.patch_poisson().name())
    }
    /// Choose the patch Poisson method by name (`limits()["patch_poisson"]`); `ValueError`
    /// naming `patch_poisson` and the allowed names otherwise.
    fn set_patch_poisson(&mut self, patch_poisson: &str) -> PyResult<()> {
        let m = PatchPoisson::from_name(patch_poisson).ok_or_else(|| {
            let names = PatchPoisson::ALL.map(|m| format!("{:?}", m.name())).join(", ");
            PyValueError::new_err(format!(
                "invalid patch_poisson = {patch_poisson:?}: allowed one of {names}"
            ))
        })?;
        self.s_mut()?.set_patch_poisson(m).map_err(err)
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

    /// The fine level's vorticity (1/s), shape (ny_f, nx_f), a copy.
    fn fine_vorticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.s()?.fine();
        convert::field_out(py, f.grid(), f.vorticity())
    }
}

/// Distance (m) from the patch edge that the centre of a body of bounding radius `r` must keep
/// (`vpm_core::patched::body_inset`: raster box r + ε/2 + h_fine plus the clearance of
/// (2·ratio + 4) fine cells), for a patch refined `ratio` times with fine cell `h_fine` and
/// `eps_factor` (ε = eps_factor·h_fine). `ValueError` naming the argument out of range (checked
/// in `vpm_core`).
#[pyfunction]
fn patch_body_inset(r: Real, ratio: Count, h_fine: Real, eps_factor: Real) -> PyResult<f64> {
    vpm_core::patched::body_inset(r.0, ratio.0, h_fine.0, eps_factor.0).map_err(err)
}

/// Register the class in `usr_rs._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPatchedSolver>()?;
    m.add_function(wrap_pyfunction!(patch_body_inset, m)?)?;
    Ok(())
}
