//! The solver's numerics (SI units): every default and every accepted range, written once here.
//! The bindings expose them to Python (`usr_rs._core.defaults()`, `usr_rs._core.limits()`), where
//! the typed wrappers and the parameter classes read them instead of restating them.

use crate::error::{check, check_positive, VpmError};
use crate::grid::Grid;
use crate::poisson::{Boundary, Precision};
use std::ops::RangeInclusive;

/// Default [`Params::surface_offset`] (δ/ε), calibrated in docs/fluid.md ("Body representation").
pub const SURFACE_OFFSET: f64 = 0.35;

/// Accepted Lagrangian CFL numbers [`Params::lcfl`]: `(lo, hi]` (0 excluded: no step at all).
pub const LCFL_RANGE: (f64, f64) = (0.0, 1.0);

/// Accepted particle thresholds [`Params::threshold`]: `[lo, hi)` (1 would create no particle).
pub const THRESHOLD_RANGE: (f64, f64) = (0.0, 1.0);

/// Accepted mollification widths `ε / h` ([`Params::eps_factor`]).
pub const EPS_FACTOR_RANGE: RangeInclusive<f64> = 0.5..=8.0;

/// Accepted effective-surface offsets `δ/ε` ([`Params::surface_offset`]).
pub const SURFACE_OFFSET_RANGE: RangeInclusive<f64> = 0.0..=0.5;

/// Widest vorticity taper as a fraction of the grid: `taper_cells ≤ min(nx, ny) / TAPER_DIVISOR`.
pub const TAPER_DIVISOR: usize = 4;

/// Solver parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Kinematic viscosity ν (m²/s), > 0.
    pub nu: f64,
    /// Lagrangian CFL number: `Δt ‖∇u‖∞ ≤ lcfl`, in (0, 1].
    pub lcfl: f64,
    /// Largest time step (s), > 0.
    pub dt_max: f64,
    /// Penalization factor λf (1/s), > 0 (eq. 55).
    pub lambda_f: f64,
    /// Fluid density ρf (kg/m³), > 0 (forces only).
    pub rho_f: f64,
    /// Particles are created where `|ω| > threshold · max|ω|`, in [0, 1).
    pub threshold: f64,
    /// Taper width at open boundaries (cells), ≤ min(nx, ny)/4.
    pub taper_cells: usize,
    /// Mollification width `ε = eps_factor · h`, in [0.5, 8].
    pub eps_factor: f64,
    /// Free space (production) or periodic (tests).
    pub boundary: Boundary,
    /// Effective-surface offset `δ/ε` of the penalization mask, in [0, 0.5]: eqs. (54a)/(55a)
    /// penalize with `w = mollify(d + δ, ε)`, `δ = surface_offset · ε` (the body shrunk by δ),
    /// while `χ = mollify(d, ε)` stays the body for the projection momenta (52a–b). The update
    /// `u_λ = u + min(1, λfΔt) w (u_s − u)` makes the fringe of the mask no-slip at ≈ δ outside its
    /// mid-surface; the default is calibrated so that the no-slip surface is the true one
    /// (docs/fluid.md, "Body representation").
    pub surface_offset: f64,
    /// Precision of the Poisson transforms (eq. 51): `F64` (default) or the opt-in `F32`
    /// (docs/fluid.md, "Single-precision Poisson"). Every other field and all force and
    /// momentum integrals stay f64.
    pub precision: Precision,
}

impl Params {
    /// The default numerics (docs/fluid.md); `nu` has no default (each scenario derives it), so
    /// it is NaN here and [`Params::validate`] refuses it until set.
    pub const DEFAULT: Params = Params {
        nu: f64::NAN,
        lcfl: 0.1,
        dt_max: 1e-3,
        lambda_f: 1e4,
        rho_f: 1000.0,
        threshold: 1e-6,
        taper_cells: 8,
        eps_factor: 2.0 * std::f64::consts::SQRT_2,
        boundary: Boundary::FreeSpace,
        surface_offset: SURFACE_OFFSET,
        precision: Precision::F64,
    };

    /// The default parameters ([`Params::DEFAULT`]) for viscosity `nu`.
    pub const fn new(nu: f64) -> Self {
        Params {
            nu,
            ..Self::DEFAULT
        }
    }

    /// Range checks; the error names the parameter and the allowed range.
    pub fn validate(&self, grid: &Grid) -> Result<(), VpmError> {
        check_positive("nu", self.nu)?;
        let (lo, hi) = LCFL_RANGE;
        check(
            self.lcfl > lo && self.lcfl <= hi,
            "lcfl",
            self.lcfl,
            format!("in ({lo}, {hi}]"),
        )?;
        check_positive("dt_max", self.dt_max)?;
        check_positive("lambda_f", self.lambda_f)?;
        check_positive("rho_f", self.rho_f)?;
        let (lo, hi) = THRESHOLD_RANGE;
        check(
            (lo..hi).contains(&self.threshold),
            "threshold",
            self.threshold,
            format!("in [{lo}, {hi})"),
        )?;
        check(
            EPS_FACTOR_RANGE.contains(&self.eps_factor),
            "eps_factor",
            self.eps_factor,
            closed(&EPS_FACTOR_RANGE),
        )?;
        check(
            SURFACE_OFFSET_RANGE.contains(&self.surface_offset),
            "surface_offset",
            self.surface_offset,
            closed(&SURFACE_OFFSET_RANGE),
        )?;
        let tmax = grid.nx.min(grid.ny) / TAPER_DIVISOR;
        check(
            self.taper_cells <= tmax,
            "taper_cells",
            self.taper_cells as f64,
            format!("an integer in [0, min(nx, ny)/{TAPER_DIVISOR} = {tmax}]"),
        )
    }
}

/// `"in [lo, hi]"` of a closed range, as the error messages print it.
pub fn closed(r: &RangeInclusive<f64>) -> String {
    format!("in [{}, {}]", r.start(), r.end())
}
