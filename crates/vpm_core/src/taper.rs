//! Tapering of the vorticity at open boundaries (Algorithm 1, after step 5): the
//! field is multiplied by `f(i) f(j)` with `f` rising as `½(1 − cos(π d/n))` from 0 on the edge
//! node to 1 at `d = n` cells from the edge. Applied every step this acts as a sponge: vorticity
//! that reaches the last `n` cells is removed before remeshing can push it off the grid, and the
//! free-space Poisson solve never sees a vortex sheet cut by the domain edge.

/// 1-D taper profile of length `len` with `cells` cells of ramp on each end (`cells = 0`: all 1).
pub fn profile(len: usize, cells: usize) -> Vec<f64> {
    (0..len)
        .map(|k| {
            let d = k.min(len - 1 - k) as f64;
            if cells == 0 || d >= cells as f64 {
                1.0
            } else {
                0.5 * (1.0 - (std::f64::consts::PI * d / cells as f64).cos())
            }
        })
        .collect()
}

/// `ω ← ω f(i) g(j)` on the edge bands only (interior factors are 1).
pub fn apply(omega: &mut [f64], fx: &[f64], fy: &[f64], cells: usize) {
    let (nx, ny) = (fx.len(), fy.len());
    if cells == 0 {
        return;
    }
    crate::par::for_chunks(omega, nx, |j, row| {
        let gy = fy[j];
        if gy < 1.0 {
            row.iter_mut().zip(fx).for_each(|(w, f)| *w *= f * gy);
        } else {
            let c = cells.min(nx);
            for i in (0..c).chain(nx - c..nx) {
                row[i] *= fx[i];
            }
        }
    });
    let _ = ny;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_is_zero_on_edges_one_inside_and_symmetric() {
        let p = profile(20, 4);
        assert_eq!(p[0], 0.0);
        assert_eq!(p[19], 0.0);
        assert!(p[4..16].iter().all(|&v| v == 1.0));
        for k in 0..20 {
            assert!((p[k] - p[19 - k]).abs() < 1e-15);
        }
        let mut w = vec![1.0; 20 * 10];
        let py = profile(10, 4);
        apply(&mut w, &p, &py, 4);
        assert!(
            (w[5 * 20 + 10] - 1.0).abs() < 1e-15
                && w[0] == 0.0
                && (w[2 * 20 + 10] - py[2]).abs() < 1e-15
        );
    }
}
