//! The M4′ kernel (docs/fluid.md) and its two uses: interpolation grid → point (velocity at a
//! particle) and remeshing particle → grid (vorticity), each on a 4 × 4 stencil.
//!
//! `W(s) = 1 − 5s²/2 + 3|s|³/2` for `|s| ≤ 1`, `½(2 − |s|)²(1 − |s|)` for `1 < |s| ≤ 2`, else 0.
//! M4′ is a partition of unity that conserves the zeroth, first and second moments, hence
//! remeshing conserves circulation and linear impulse, and interpolation reproduces quadratics.

/// M4′ kernel `W(s)`.
#[inline]
pub fn m4p(s: f64) -> f64 {
    let a = s.abs();
    if a <= 1.0 {
        1.0 - 2.5 * a * a + 1.5 * a * a * a
    } else if a <= 2.0 {
        0.5 * (2.0 - a) * (2.0 - a) * (1.0 - a)
    } else {
        0.0
    }
}

/// Stencil of a point at grid coordinate `g` (in cells, node `k` at `g = k`): the first node
/// `k0 = floor(g) − 1` and the four weights `W(g − k0 − m)`, `m = 0..3`.
#[inline]
pub fn stencil(g: f64) -> (isize, [f64; 4]) {
    // floor without the libm call (baseline x86-64 has no SSE4.1 `roundsd`).
    let c = g as isize;
    let fi = if (c as f64) > g { c - 1 } else { c };
    let f = fi as f64;
    let t = g - f; // in [0, 1)
                   // Closed forms of W(t+1), W(t), W(1−t), W(2−t) (fewer branches than four m4p calls).
    let w0 = 0.5 * (1.0 - t) * (1.0 - t) * (-t); // W(1 + t) = ½(1−t)²(−t)
    let w1 = 1.0 - 2.5 * t * t + 1.5 * t * t * t; // W(t)
    let s = 1.0 - t;
    let w2 = 1.0 - 2.5 * s * s + 1.5 * s * s * s; // W(1 − t)
    let w3 = 0.5 * t * t * (-s); // W(2 − t) = ½ t² (t − 1)
    (fi - 1, [w0, w1, w2, w3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stencil_matches_kernel_and_is_partition_of_unity() {
        for k in 0..200 {
            let g = -3.7 + k as f64 * 0.0371;
            let (k0, w) = stencil(g);
            let mut s0 = 0.0;
            let mut s1 = 0.0;
            let mut s2 = 0.0;
            for (m, wm) in w.iter().enumerate() {
                let node = (k0 + m as isize) as f64;
                assert!((wm - m4p(g - node)).abs() < 1e-14);
                s0 += wm;
                s1 += wm * (node - g);
                s2 += wm * (node - g) * (node - g);
            }
            assert!(
                (s0 - 1.0).abs() < 1e-14 && s1.abs() < 1e-14 && s2.abs() < 1e-13,
                "{g}: {s0} {s1} {s2}"
            );
        }
    }
}
