//! Velocity from the streamfunction, `u = ∂ψ/∂y + U∞,x`, `v = −∂ψ/∂x + U∞,y` (Algorithm 1,
//! step 1), by second-order central differences on the ghosted `ψ` of [`crate::poisson`], and the
//! velocity-gradient norm used by the Lagrangian CFL condition.

use crate::grid::{max_abs, max_abs_diff, Grid};
use crate::par;
use crate::poisson::ext_index;

/// `u = ∂ψ/∂y + u_inf.0`, `v = −∂ψ/∂x + u_inf.1` on every node (central differences).
pub fn velocity_from_streamfunction(
    grid: &Grid,
    psi_ext: &[f64],
    u_inf: (f64, f64),
    u: &mut [f64],
    v: &mut [f64],
) {
    let (nx, h) = (grid.nx, grid.h);
    let inv2h = 0.5 / h;
    par::for_chunks(u, nx, |j, urow| {
        let j = j as isize;
        for (i, ui) in urow.iter_mut().enumerate() {
            let i = i as isize;
            *ui = (psi_ext[ext_index(nx, i, j + 1)] - psi_ext[ext_index(nx, i, j - 1)]) * inv2h
                + u_inf.0;
        }
    });
    par::for_chunks(v, nx, |j, vrow| {
        let j = j as isize;
        let base = ext_index(nx, -1, j);
        let row = &psi_ext[base..base + nx + 2];
        for (i, vi) in vrow.iter_mut().enumerate() {
            *vi = -(row[i + 2] - row[i]) * inv2h + u_inf.1;
        }
    });
}

/// `(‖∇u‖∞, max(|u|, |v|))` with `‖∇u‖∞ = max over nodes of max(|∂u/∂x|, |∂u/∂y|, |∂v/∂x|,
/// |∂v/∂y|)` (one-sided differences at the domain edge). The Lagrangian CFL condition is
/// `Δt ‖∇u‖∞ ≤ LCFL`; the speed bounds the particle displacement.
pub fn grad_norm_inf(grid: &Grid, u: &[f64], v: &[f64]) -> (f64, f64) {
    let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
    // Per row: max of the undivided differences (central: /2h, one-sided: /h) and of |u|, |v|.
    fn row(f: &[f64], k: usize, nx: usize) -> &[f64] {
        &f[k * nx..(k + 1) * nx]
    }
    let row_max = |j: usize| -> (f64, f64) {
        let (jl, jr) = (j.saturating_sub(1), (j + 1).min(ny - 1));
        let cy = 1.0 / ((jr - jl) as f64 * h);
        let (ur, vr) = (row(u, j, nx), row(v, j, nx));
        let gy = max_abs_diff(row(u, jr, nx), row(u, jl, nx))
            .max(max_abs_diff(row(v, jr, nx), row(v, jl, nx)));
        let sp = max_abs(ur).max(max_abs(vr));
        let gx = (0.5
            * max_abs_diff(&ur[2..], &ur[..nx - 2]).max(max_abs_diff(&vr[2..], &vr[..nx - 2])))
        .max((ur[1] - ur[0]).abs())
        .max((vr[1] - vr[0]).abs())
        .max((ur[nx - 1] - ur[nx - 2]).abs())
        .max((vr[nx - 1] - vr[nx - 2]).abs());
        ((gx / h).max(gy * cy), sp)
    };
    par::max_over2(ny, row_max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poisson::PoissonSolver;
    use crate::test_support::{assert_second_order, errors_on_refinements};
    use std::f64::consts::PI;

    fn vel_err(n: usize) -> f64 {
        // Gaussian vortex: u_θ = Γ/(2πr)(1 − exp(−r²/σ²)), Γ = 1; plus a free stream.
        let g = Grid::new(n, n, 2.0, 2.0, (-1.0, -1.0)).unwrap();
        let s = 0.15;
        let w = g.sample(|x, y| (-(x * x + y * y) / (s * s)).exp() / (PI * s * s));
        let mut ps = PoissonSolver::free_space(g);
        let mut ext = vec![0.0; ps.ext_len()];
        ps.solve(&w, &mut ext);
        let (mut u, mut v) = (g.zeros(), g.zeros());
        velocity_from_streamfunction(&g, &ext, (0.3, -0.1), &mut u, &mut v);
        let mut err: f64 = 0.0;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (g.x(i), g.y(j));
                let r2 = x * x + y * y;
                let f = (1.0 - (-r2 / (s * s)).exp()) / (2.0 * PI * r2);
                err = err.max((u[j * n + i] - (-y * f + 0.3)).abs());
                err = err.max((v[j * n + i] - (x * f - 0.1)).abs());
            }
        }
        err
    }

    #[test]
    fn gaussian_vortex_velocity_second_order() {
        let e = errors_on_refinements(vel_err);
        assert_second_order(&e);
    }

    #[test]
    fn gradient_of_linear_shear() {
        let g = Grid::new(16, 16, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let u = g.sample(|_, y| 3.0 * y);
        let v = g.sample(|x, _| -0.5 * x);
        assert!((grad_norm_inf(&g, &u, &v).0 - 3.0).abs() < 1e-12);
    }
}
