//! Velocity from the streamfunction, `u = ∂ψ/∂y + U∞,x`, `v = −∂ψ/∂x + U∞,y` (eq. 51,
//! Algorithm 1 step 1), by second-order central differences on the ghosted `ψ` of
//! [`crate::poisson`], and the velocity-gradient norm used by the Lagrangian CFL condition.
//!
//! The step uses one fused pass, [`velocity_and_gradient`]: per row it writes `u` and `v` and
//! takes `‖∇u‖∞` and `max(|u|, |v|)` while the row and the rows of `ψ` around it are in cache,
//! instead of writing the velocity and reading it back. The y-differences need the velocity of
//! the rows above and below, which it recomputes from `ψ` with the same expression, so the
//! result is [`grad_norm_inf`] of the written velocity bit for bit.

use crate::grid::{max_abs, max_abs_diff, Grid, LaneMax};
use crate::par::{self, nan_max};

/// Eq. (51) and the CFL estimate in one pass: writes `u = ∂ψ/∂y + u_inf.0`,
/// `v = −∂ψ/∂x + u_inf.1` on every node (as [`velocity_from_streamfunction`]) and returns
/// `(‖∇u‖∞, max(|u|, |v|))` (as [`grad_norm_inf`] of the result, bit for bit). NaN propagates.
pub fn velocity_and_gradient(
    grid: &Grid,
    psi_ext: &[f64],
    u_inf: (f64, f64),
    u: &mut [f64],
    v: &mut [f64],
) -> (f64, f64) {
    let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
    assert!(u.len() == nx * ny && v.len() == nx * ny && psi_ext.len() == (nx + 2) * (ny + 2));
    let inv2h = 0.5 / h;
    // Ghosted row of grid row k ∈ [−1, ny]; grid column i sits at index i + 1.
    let p = |k: usize| &psi_ext[k * (nx + 2)..(k + 1) * (nx + 2)];
    // Blocks of rows, a few per thread (one block on one thread). Inside a block the
    // y-differences of row j − 1 are taken from the stored rows as soon as row j is written; a
    // block's first and last rows recompute their outside neighbour from ψ.
    let rows = ny.div_ceil(4 * par::threads()).max(1);
    par::max_over_chunks2(u, v, rows * nx, |k, ub, vb| {
        let (ja, jb) = (k * rows, k * rows + ub.len() / nx);
        let (mut g, mut sp) = (0.0, 0.0);
        for j in ja..jb {
            let r = (j - ja) * nx..(j - ja + 1) * nx;
            let (urow, vrow) = (&mut ub[r.clone()], &mut vb[r]);
            // Rows j − 1, j, j + 1 of ψ are ghosted rows j, j + 1, j + 2.
            velocity_row(inv2h, u_inf, p(j), p(j + 1), p(j + 2), urow, vrow);
            g = nan_max(g, x_differences(urow, vrow) / h);
            sp = nan_max(sp, nan_max(max_abs(urow), max_abs(vrow)));
            if j > ja {
                g = nan_max(g, y_differences(&p, ja, j + 1, ub, vb, ny, h, u_inf, j - 1));
            }
        }
        let last = y_differences(&p, ja, jb, ub, vb, ny, h, u_inf, jb - 1);
        (nan_max(g, last), sp)
    })
}

/// Largest y-derivative of the velocity at row `j` (central inside, one-sided on the first and
/// last grid row) in a block of rows `ja..` of which `ja..written`
/// are stored in `ub`, `vb`; a neighbour row outside them is recomputed from ψ (`p`: ghosted
/// rows) with the expression of [`velocity_row`], so the result is the same bit for bit.
#[allow(clippy::too_many_arguments)]
#[inline]
fn y_differences<'a>(
    p: &impl Fn(usize) -> &'a [f64],
    ja: usize,
    written: usize,
    ub: &[f64],
    vb: &[f64],
    ny: usize,
    h: f64,
    u_inf: (f64, f64),
    j: usize,
) -> f64 {
    let inv2h = 0.5 / h;
    let nx = p(0).len() - 2;
    let (jl, jr) = (j.saturating_sub(1), (j + 1).min(ny - 1));
    let d = if jl >= ja && jr < written {
        fn row(f: &[f64], k: usize, nx: usize) -> &[f64] {
            &f[k * nx..(k + 1) * nx]
        }
        let (l, r) = (jl - ja, jr - ja);
        nan_max(
            max_abs_diff(row(ub, r, nx), row(ub, l, nx)),
            max_abs_diff(row(vb, r, nx), row(vb, l, nx)),
        )
    } else {
        let (l_dn, l, l_up) = (p(jl), p(jl + 1), p(jl + 2));
        let (r_dn, r, r_up) = (p(jr), p(jr + 1), p(jr + 2));
        let (i, e) = (1..nx + 1, 2..nx + 2);
        let gu = max_abs_diff_affine(
            &r_up[i.clone()],
            &r_dn[i.clone()],
            &l_up[i.clone()],
            &l_dn[i],
            inv2h,
            u_inf.0,
        );
        let gv = max_abs_diff_affine(&r[e.clone()], &r[..nx], &l[e], &l[..nx], -inv2h, u_inf.1);
        nan_max(gu, gv)
    };
    // Over jr − jl cells (the expression of grad_norm_inf).
    d * (1.0 / ((jr - jl) as f64 * h))
}

/// Row of eq. (51) from the ghosted rows `dn`, `c`, `up` of ψ (rows j − 1, j, j + 1).
#[inline]
fn velocity_row(
    inv2h: f64,
    u_inf: (f64, f64),
    dn: &[f64],
    c: &[f64],
    up: &[f64],
    urow: &mut [f64],
    vrow: &mut [f64],
) {
    let nx = urow.len();
    for ((o, a), b) in urow.iter_mut().zip(&up[1..nx + 1]).zip(&dn[1..nx + 1]) {
        *o = (a - b) * inv2h + u_inf.0;
    }
    for ((o, a), b) in vrow.iter_mut().zip(&c[2..nx + 2]).zip(&c[..nx]) {
        *o = -(a - b) * inv2h + u_inf.1;
    }
}

/// Largest undivided x-difference of a velocity row: central (halved) inside, one-sided at
/// the first and last node. NaN propagates.
#[inline]
fn x_differences(ur: &[f64], vr: &[f64]) -> f64 {
    let nx = ur.len();
    let central = nan_max(
        max_abs_diff(&ur[2..], &ur[..nx - 2]),
        max_abs_diff(&vr[2..], &vr[..nx - 2]),
    );
    let edges = (ur[1] - ur[0])
        .abs()
        .max((vr[1] - vr[0]).abs())
        .max((ur[nx - 1] - ur[nx - 2]).abs())
        .max((vr[nx - 1] - vr[nx - 2]).abs());
    nan_max(0.5 * central, edges)
}

/// `max_i |f(a_i, b_i) − f(c_i, d_i)|` with `f(x, y) = (x − y) s + o`: the largest difference of
/// two velocity rows, each recomputed from ψ as in [`velocity_row`] (8 accumulators, as
/// [`max_abs_diff`]). NaN propagates.
#[inline]
fn max_abs_diff_affine(a: &[f64], b: &[f64], c: &[f64], d: &[f64], s: f64, o: f64) -> f64 {
    let f = |a: f64, b: f64, c: f64, d: f64| (((a - b) * s + o) - ((c - d) * s + o)).abs();
    let mut m = LaneMax::default();
    let (ca, cb, cc, cd) = (
        a.chunks_exact(8),
        b.chunks_exact(8),
        c.chunks_exact(8),
        d.chunks_exact(8),
    );
    let rest = (
        ca.remainder(),
        cb.remainder(),
        cc.remainder(),
        cd.remainder(),
    );
    for (((a, b), c), d) in ca.zip(cb).zip(cc).zip(cd) {
        m.add8(|l| f(a[l], b[l], c[l], d[l]));
    }
    for (((a, b), c), d) in rest.0.iter().zip(rest.1).zip(rest.2).zip(rest.3) {
        m.add(0, f(*a, *b, *c, *d));
    }
    m.max()
}

/// `u = ∂ψ/∂y + u_inf.0`, `v = −∂ψ/∂x + u_inf.1` on every node (central differences).
pub fn velocity_from_streamfunction(
    grid: &Grid,
    psi_ext: &[f64],
    u_inf: (f64, f64),
    u: &mut [f64],
    v: &mut [f64],
) {
    let nx = grid.nx;
    assert!(
        u.len() == grid.len() && v.len() == grid.len() && psi_ext.len() == (nx + 2) * (grid.ny + 2)
    );
    let inv2h = 0.5 / grid.h;
    let p = |k: usize| &psi_ext[k * (nx + 2)..(k + 1) * (nx + 2)];
    par::max_over_chunks2(u, v, nx, |j, urow, vrow| {
        velocity_row(inv2h, u_inf, p(j), p(j + 1), p(j + 2), urow, vrow);
        (0.0, 0.0)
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
        let gx = x_differences(ur, vr);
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
    fn fused_pass_equals_velocity_then_gradient() {
        // Rough ω on a non-square grid, both boundaries: the same velocity bit for bit, the same
        // maxima to rounding; a NaN in ψ reaches the gradient norm.
        let g = Grid::new(40, 24, 1.0, 0.6, (0.2, -0.1)).unwrap();
        let mut seed = 5u64;
        let w: Vec<f64> = (0..g.len())
            .map(|_| crate::test_support::lcg(&mut seed) - 0.5)
            .collect();
        for mut ps in [PoissonSolver::free_space(g), PoissonSolver::periodic(g)] {
            let mut ext = vec![0.0; ps.ext_len()];
            ps.solve(&w, &mut ext);
            let (mut u, mut v, mut uf, mut vf) = (g.zeros(), g.zeros(), g.zeros(), g.zeros());
            velocity_from_streamfunction(&g, &ext, (0.3, -0.1), &mut u, &mut v);
            let (grad, sp) = grad_norm_inf(&g, &u, &v);
            let (gf, sf) = velocity_and_gradient(&g, &ext, (0.3, -0.1), &mut uf, &mut vf);
            assert!(u == uf && v == vf);
            assert_eq!(gf, grad);
            assert_eq!(sf, sp);
            ext[3 * (g.nx + 2) + 7] = f64::NAN;
            assert!(
                velocity_and_gradient(&g, &ext, (0.0, 0.0), &mut uf, &mut vf)
                    .0
                    .is_nan()
            );
        }
    }

    #[test]
    fn gradient_of_linear_shear() {
        let g = Grid::new(16, 16, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let u = g.sample(|_, y| 3.0 * y);
        let v = g.sample(|x, _| -0.5 * x);
        assert!((grad_norm_inf(&g, &u, &v).0 - 3.0).abs() < 1e-12);
    }
}
