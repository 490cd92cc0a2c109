//! Viscous diffusion `∂ω/∂t = ν∇²ω` (the `ν∇²ω_λ` part of eq. 56a): explicit Euler with the
//! 5-point Laplacian. Stable for `Δt ≤ h²/(4ν)` (the paper's `h²/(2ν)` is the 1-D bound).
//! Open boundaries: ω = 0 outside the grid; periodic: wrap.
//!
//! The step runs it as the last pass of Algorithm 1 ([`diffuse_tapered`]): each row written is
//! tapered ([`crate::taper`]) and its `max|ω|` taken while it is in cache, so the diffusion,
//! the taper and the `max|ω|` of the next step's particle threshold are one pass over the grid.

use crate::grid::{max_abs, Grid};
use crate::par;
use crate::poisson::Boundary;
use crate::taper::Taper;

/// Explicit diffusion stability limit `h²/(4ν)`.
pub fn stable_dt(h: f64, nu: f64) -> f64 {
    h * h / (4.0 * nu)
}

/// `out = ω + νΔt ∇²ω` (5-point stencil).
pub fn diffuse(grid: &Grid, boundary: Boundary, omega: &[f64], nu: f64, dt: f64, out: &mut [f64]) {
    diffuse_tapered(grid, boundary, omega, nu, dt, None, out);
}

/// `out = (ω + νΔt ∇²ω) f(i) g(j)` with the taper `f g` when given ([`diffuse`], then
/// [`crate::taper::apply`], bit for bit); returns `max|out|` (NaN if any value is NaN).
#[allow(clippy::too_many_arguments)]
pub fn diffuse_tapered(
    grid: &Grid,
    boundary: Boundary,
    omega: &[f64],
    nu: f64,
    dt: f64,
    taper: Option<&Taper>,
    out: &mut [f64],
) -> f64 {
    let (nx, ny) = (grid.nx, grid.ny);
    assert!(omega.len() == nx * ny && out.len() == nx * ny);
    let c = nu * dt / (grid.h * grid.h);
    let periodic = boundary == Boundary::Periodic;
    par::max_over_chunks(out, nx, |j, orow| {
        let row = &omega[j * nx..(j + 1) * nx];
        let below = if j > 0 {
            Some(&omega[(j - 1) * nx..j * nx])
        } else if periodic {
            Some(&omega[(ny - 1) * nx..])
        } else {
            None
        };
        let above = if j + 1 < ny {
            Some(&omega[(j + 1) * nx..(j + 2) * nx])
        } else if periodic {
            Some(&omega[..nx])
        } else {
            None
        };
        match (below, above) {
            (Some(b), Some(a)) => interior_row(c, periodic, row, b, a, orow),
            (Some(b), None) => row_update(c, periodic, row, |i| b[i], |_| 0.0, orow),
            (None, Some(a)) => row_update(c, periodic, row, |_| 0.0, |i| a[i], orow),
            (None, None) => row_update(c, periodic, row, |_| 0.0, |_| 0.0, orow),
        }
        if let Some(t) = taper {
            t.apply_row(j, orow);
        }
        max_abs(orow)
    })
}

/// [`row_update`] of a row with both neighbours, compiled for AVX2 where the CPU has it (4 lanes
/// instead of SSE2's 2; the same operations in the same order, so the same bits).
#[inline]
fn interior_row(c: f64, periodic: bool, row: &[f64], b: &[f64], a: &[f64], orow: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::available() {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(c: f64, periodic: bool, row: &[f64], b: &[f64], a: &[f64], o: &mut [f64]) {
            row_update(c, periodic, row, |i| b[i], |i| a[i], o)
        }
        // SAFETY: the CPU has AVX2.
        return unsafe { avx2(c, periodic, row, b, a, orow) };
    }
    row_update(c, periodic, row, |i| b[i], |i| a[i], orow)
}

/// One row of the 5-point update, `below(i)`, `above(i)` the neighbour rows (0 outside an open
/// boundary). Monomorphised per case so that the interior loop has no branches.
#[inline(always)]
fn row_update(
    c: f64,
    periodic: bool,
    row: &[f64],
    below: impl Fn(usize) -> f64,
    above: impl Fn(usize) -> f64,
    orow: &mut [f64],
) {
    let nx = row.len();
    let orow = &mut orow[..nx];
    let edge = |k: isize| -> f64 {
        if k >= 0 && (k as usize) < nx {
            row[k as usize]
        } else if periodic {
            row[k.rem_euclid(nx as isize) as usize]
        } else {
            0.0
        }
    };
    let node = |i: usize, l: f64, r: f64| {
        let w = row[i];
        w + c * (l + r + above(i) + below(i) - 4.0 * w)
    };
    orow[0] = node(0, edge(-1), row[1]);
    for i in 1..nx - 1 {
        orow[i] = node(i, row[i - 1], row[i + 1]);
    }
    orow[nx - 1] = node(nx - 1, row[nx - 2], edge(nx as isize));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{assert_second_order, errors_on_refinements};
    use std::f64::consts::PI;

    /// Lamb–Oseen: ω(r, t) = Γ/(4πνt) exp(−r²/(4νt)). Diffuse from t0 to t1 and compare.
    fn lamb_oseen_err(n: usize) -> f64 {
        let g = Grid::new(n, n, 2.0, 2.0, (-1.0, -1.0)).unwrap();
        let nu = 1e-3;
        let (t0, t1) = (5.0, 10.0);
        let lo = |t: f64| {
            move |x: f64, y: f64| (-(x * x + y * y) / (4.0 * nu * t)).exp() / (4.0 * PI * nu * t)
        };
        let mut w = g.sample(lo(t0));
        let mut tmp = g.zeros();
        // Δt ∝ h² (a fixed fraction of the stability limit), so the error is O(h²) overall.
        let steps = (((t1 - t0) / (0.5 * stable_dt(g.h, nu))).ceil()) as usize;
        let dt = (t1 - t0) / steps as f64;
        for _ in 0..steps {
            diffuse(&g, Boundary::FreeSpace, &w, nu, dt, &mut tmp);
            std::mem::swap(&mut w, &mut tmp);
        }
        let exact = g.sample(lo(t1));
        let peak = exact.iter().cloned().fold(0.0, f64::max);
        w.iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / peak
    }

    #[test]
    fn fused_taper_and_max_equal_the_separate_passes() {
        let g = Grid::new(48, 32, 1.5, 1.0, (0.0, 0.0)).unwrap();
        let w = g.sample(|x, y| (7.0 * x).sin() * (5.0 * y).cos() + x * y);
        let t = Taper::new(g.nx, g.ny, 6);
        for b in [Boundary::FreeSpace, Boundary::Periodic] {
            let (mut a, mut f) = (g.zeros(), g.zeros());
            diffuse(&g, b, &w, 1e-3, 0.05, &mut a);
            crate::taper::apply(&mut a, &t);
            let m = diffuse_tapered(&g, b, &w, 1e-3, 0.05, Some(&t), &mut f);
            assert!(a == f, "{b:?}");
            assert_eq!(m, max_abs(&a));
        }
        let mut bad = w.clone();
        bad[100] = f64::NAN;
        let mut f = g.zeros();
        assert!(diffuse_tapered(&g, Boundary::FreeSpace, &bad, 1e-3, 0.05, None, &mut f).is_nan());
    }

    /// The AVX2 build of an interior row gives the baseline build's bits.
    #[test]
    fn interior_row_is_the_baseline_row_update() {
        let mut seed = 11u64;
        let mut r = || crate::test_support::lcg(&mut seed) - 0.5;
        for n in [3usize, 4, 5, 8, 13, 64, 517] {
            let (row, b, a): (Vec<f64>, Vec<f64>, Vec<f64>) = (
                (0..n).map(|_| r()).collect(),
                (0..n).map(|_| r()).collect(),
                (0..n).map(|_| r()).collect(),
            );
            for periodic in [false, true] {
                let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
                interior_row(0.2, periodic, &row, &b, &a, &mut x);
                row_update(0.2, periodic, &row, |i| b[i], |i| a[i], &mut y);
                assert!(
                    x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "n = {n}"
                );
            }
        }
    }

    #[test]
    fn lamb_oseen_second_order() {
        let e = errors_on_refinements(lamb_oseen_err);
        assert!(e[2] < 2e-3, "{e:?}");
        assert_second_order(&e);
    }
}
