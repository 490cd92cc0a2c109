//! Viscous diffusion `∂ω/∂t = ν∇²ω` (the `ν∇²ω_λ` part of eq. 56a): explicit Euler with the
//! 5-point Laplacian. Stable for `Δt ≤ h²/(4ν)` (the paper's `h²/(2ν)` is the 1-D bound).
//! Open boundaries: ω = 0 outside the grid; periodic: wrap.

use crate::grid::Grid;
use crate::par;
use crate::poisson::Boundary;

/// Explicit diffusion stability limit `h²/(4ν)`.
pub fn stable_dt(h: f64, nu: f64) -> f64 {
    h * h / (4.0 * nu)
}

/// `out = ω + νΔt ∇²ω` (5-point stencil).
pub fn diffuse(grid: &Grid, boundary: Boundary, omega: &[f64], nu: f64, dt: f64, out: &mut [f64]) {
    let (nx, ny) = (grid.nx, grid.ny);
    let c = nu * dt / (grid.h * grid.h);
    let periodic = boundary == Boundary::Periodic;
    par::for_chunks(out, nx, |j, orow| {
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
        let edge = |k: isize| -> f64 {
            if k >= 0 && (k as usize) < nx {
                row[k as usize]
            } else if periodic {
                row[k.rem_euclid(nx as isize) as usize]
            } else {
                0.0
            }
        };
        for i in 0..nx {
            let w = row[i];
            let (l, r) = if i > 0 && i + 1 < nx {
                (row[i - 1], row[i + 1])
            } else {
                (edge(i as isize - 1), edge(i as isize + 1))
            };
            let b = below.map_or(0.0, |b| b[i]);
            let a = above.map_or(0.0, |a| a[i]);
            orow[i] = w + c * (l + r + a + b - 4.0 * w);
        }
    });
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
    fn lamb_oseen_second_order() {
        let e = errors_on_refinements(lamb_oseen_err);
        assert!(e[2] < 2e-3, "{e:?}");
        assert_second_order(&e);
    }
}
