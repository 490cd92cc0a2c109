//! Brinkman penalization (Algorithm 1, step 4) in its λΔt-independent form.
//!
//! Eq. (55a) is the implicit update `u_λ = (u + λfΔt χ u_s)/(1 + λfΔt χ)`. For `λfΔt ≫ 1` (every
//! run: 10 in production, ~100 in the validation) its weight `λfΔtχ/(1 + λfΔtχ)` jumps from 0 to 1
//! within the outer fringe `χ ≈ 1/(λfΔt)` of the band, so the no-slip surface depended on Δt and
//! sat ≈ 0.3–0.44 ε outside the body, with a sub-cell-wide transition (docs/fluid.md, "Body
//! representation"). Here the update is the explicit penalization step with `λ = min(λf, 1/Δt)`
//! (Coquerelle & Cottet 2008: the λΔt → 1 projection `u_λ = (1 − w)u + w u_s`):
//! `u_λ = u + β w (u_s − u)`, `β = min(1, λfΔt)`, with the mask `w = mollify(d + δ, ε)` of the
//! body shrunk by the calibrated effective-surface offset δ (`Params::surface_offset`). The
//! transition then has the full width of the band whatever Δt, and the no-slip surface sits on
//! the true one. Eq. (55b) in increment form, `ω_λ = ω + ∇×(u_λ − u)` (the increment form keeps
//! the vorticity of the flow outside the bodies untouched; the curl is by second-order central
//! differences).
//!
//! Several bodies are composed into one mask `w = min(1, Σw_k)` and the w-weighted mean of their
//! velocities `u_s = Σw_k u_s,k / Σw_k`; the body indicator `χ = min(1, Σχ_k)` is composed too
//! (reported, and the projection momenta (52) use each `χ_k`). All loops run over the union of
//! the body boxes only.

use crate::body::{Body, CellBox};
use crate::grid::Grid;

/// Union of the body boxes (`None` without bodies).
pub fn union_box(bodies: &[Body]) -> Option<CellBox> {
    bodies
        .iter()
        .map(|b| b.cells)
        .filter(|c| !c.is_empty())
        .reduce(|a, b| CellBox {
            i0: a.i0.min(b.i0),
            i1: a.i1.max(b.i1),
            j0: a.j0.min(b.j0),
            j1: a.j1.max(b.j1),
        })
}

/// Compose the bodies' `χ_k`, `w_k`, `u_s,k` into the global `chi`, `pen`, `usx`, `usy`; `old` is
/// the previous union box (cleared first). Returns the new union box.
#[allow(clippy::too_many_arguments)]
pub fn compose(
    grid: &Grid,
    bodies: &[Body],
    old: Option<CellBox>,
    chi: &mut [f64],
    pen: &mut [f64],
    usx: &mut [f64],
    usy: &mut [f64],
) -> Option<CellBox> {
    let nx = grid.nx;
    if let Some(o) = old {
        for j in o.j0..o.j1 {
            let r = j * nx + o.i0..j * nx + o.i1;
            chi[r.clone()].iter_mut().for_each(|v| *v = 0.0);
            pen[r.clone()].iter_mut().for_each(|v| *v = 0.0);
            usx[r.clone()].iter_mut().for_each(|v| *v = 0.0);
            usy[r].iter_mut().for_each(|v| *v = 0.0);
        }
    }
    for b in bodies {
        b.for_each_covered_cell(grid, |x, n, _, _| chi[n] += x);
        b.for_each_penalized_cell(grid, |x, n, xi, y| {
            let (vx, vy) = b.velocity_at(xi, y);
            pen[n] += x;
            usx[n] += x * vx;
            usy[n] += x * vy;
        });
    }
    let new = union_box(bodies);
    if let Some(c) = new {
        for j in c.j0..c.j1 {
            for n in j * nx + c.i0..j * nx + c.i1 {
                chi[n] = chi[n].min(1.0);
                if pen[n] > 0.0 {
                    usx[n] /= pen[n];
                    usy[n] /= pen[n];
                    pen[n] = pen[n].min(1.0);
                }
            }
        }
    }
    new
}

/// The velocity update of eq. (55a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Update {
    /// `u_λ = u + β w (u_s − u)`, `β = min(1, λfΔt)`: the default.
    Explicit(f64),
    /// `u_λ = (u + a w u_s)/(1 + a w)`, `a = λfΔt`: the paper's implicit form (kept only to
    /// reproduce the former rows of the body study).
    Implicit(f64),
}

/// Which velocity update (55a) a solver applies, with its force (55c–d).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Penalization {
    /// [`Update::Explicit`] with `β = min(1, λfΔt)`, the force from the slip it removes (the
    /// default; module docs).
    #[default]
    Projection,
    /// [`Update::Implicit`] with the paper's force `λf ρf ∫ w (u_λ − u_s)` (55c) after the update:
    /// kept only to regenerate the former rows of the body study (`examples/body_study.rs`, with
    /// `surface_offset = 0`, `w = χ`).
    Implicit,
}

impl Penalization {
    /// The update (55a) of a step `dt` with penalization factor `lambda_f`.
    pub fn update(self, lambda_f: f64, dt: f64) -> Update {
        match self {
            Penalization::Projection => Update::Explicit((lambda_f * dt).min(1.0)),
            Penalization::Implicit => Update::Implicit(lambda_f * dt),
        }
    }
}

/// Eq. (55a–b) on the union box `c`: `u, v ← u_λ` and `ω ← ω + ∇×(u_λ − u)`.
/// `du`, `dv` are scratch fields (only the box grown by one cell is touched).
#[allow(clippy::too_many_arguments)]
pub fn penalize(
    grid: &Grid,
    c: CellBox,
    update: Update,
    pen: &[f64],
    usx: &[f64],
    usy: &[f64],
    u: &mut [f64],
    v: &mut [f64],
    du: &mut [f64],
    dv: &mut [f64],
    omega: &mut [f64],
) {
    let (nx, ny) = (grid.nx, grid.ny);
    // Grown box E: the curl of an increment supported in `c` is supported in E.
    let (i0, i1, j0, j1) = (
        c.i0.saturating_sub(1),
        (c.i1 + 1).min(nx),
        c.j0.saturating_sub(1),
        (c.j1 + 1).min(ny),
    );
    for j in j0..j1 {
        for n in j * nx + i0..j * nx + i1 {
            let x = pen[n];
            if x > 0.0 {
                let a = match update {
                    Update::Explicit(beta) => beta * x,
                    Update::Implicit(a) => a * x / (1.0 + a * x),
                };
                let ul = u[n] + a * (usx[n] - u[n]);
                let vl = v[n] + a * (usy[n] - v[n]);
                du[n] = ul - u[n];
                dv[n] = vl - v[n];
                u[n] = ul;
                v[n] = vl;
            } else {
                du[n] = 0.0;
                dv[n] = 0.0;
            }
        }
    }
    let inv2h = 0.5 / grid.h;
    let at = |f: &[f64], i: isize, j: isize| -> f64 {
        if i >= i0 as isize && i < i1 as isize && j >= j0 as isize && j < j1 as isize {
            f[j as usize * nx + i as usize]
        } else {
            0.0
        }
    };
    for j in j0..j1 {
        for i in i0..i1 {
            let (ii, jj) = (i as isize, j as isize);
            let curl = (at(dv, ii + 1, jj) - at(dv, ii - 1, jj) - at(du, ii, jj + 1)
                + at(du, ii, jj - 1))
                * inv2h;
            omega[j * nx + i] += curl;
        }
    }
}
