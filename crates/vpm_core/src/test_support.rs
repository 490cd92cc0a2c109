//! Helpers shared by the unit tests of several modules.

use std::f64::consts::PI;

/// Errors of `err(n)` on the 32², 64² and 128² refinements, coarse to fine.
pub fn errors_on_refinements(err: impl Fn(usize) -> f64) -> Vec<f64> {
    [32, 64, 128].iter().map(|&n| err(n)).collect()
}

/// Both observed orders `log2(e[k] / e[k+1])` of three errors on halving grids lie in
/// [1.8, 2.2].
#[track_caller]
pub fn assert_second_order(e: &[f64]) {
    let o1 = (e[0] / e[1]).log2();
    let o2 = (e[1] / e[2]).log2();
    assert!(
        (1.8..=2.2).contains(&o1) && (1.8..=2.2).contains(&o2),
        "orders {o1} {o2}, errors {e:?}"
    );
}

/// The next value in [0, 1) of the tests' linear congruential generator (Knuth's MMIX constants),
/// advancing `seed`: reproducible pseudo-random inputs without a dependency.
pub fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// Moments 0 and 1 of the vorticity on several grids together: `[Σ ω h², Σ x ω h², Σ y ω h²]`
/// (circulation and linear impulse of a refinement patch's two levels).
pub fn moments(levels: &[(&crate::grid::Grid, &[f64])]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for (g, w) in levels {
        for j in 0..g.ny {
            for i in 0..g.nx {
                let a = w[j * g.nx + i] * g.h * g.h;
                m[0] += a;
                m[1] += g.x(i) * a;
                m[2] += g.y(j) * a;
            }
        }
    }
    m
}

/// Gaussian vortex of circulation `gam`, core `s`, at `(xc, yc)`: ω and the exact (u, v).
#[derive(Clone, Copy)]
pub struct Blob {
    pub xc: f64,
    pub yc: f64,
    pub s: f64,
    pub gam: f64,
}

impl Blob {
    pub const fn new(xc: f64, yc: f64, s: f64, gam: f64) -> Self {
        Blob { xc, yc, s, gam }
    }
    pub fn omega(&self, x: f64, y: f64) -> f64 {
        let r2 = (x - self.xc).powi(2) + (y - self.yc).powi(2);
        self.gam / (PI * self.s * self.s) * (-r2 / (self.s * self.s)).exp()
    }
    pub fn vel(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.xc, y - self.yc);
        let r2 = dx * dx + dy * dy;
        let k = self.gam / (2.0 * PI * r2) * (1.0 - (-r2 / (self.s * self.s)).exp());
        (-k * dy, k * dx)
    }
}
