//! The discrete sine transform (DST-I) and the fast Dirichlet Poisson solver it diagonalises.
//!
//! * [`SineTransform`]: `F_k = Σ_{j=1}^{N−1} f_j sin(πjk/N)`, `k = 1 … N−1`, through one real FFT
//!   of length `N` (not the `2N` of the odd extension): with `f_0 = f_N = 0`,
//!   `y_j = sin(πj/N)(f_j + f_{N−j}) + ½(f_j − f_{N−j})` has the spectrum
//!   `Y_k = (F_{2k+1} − F_{2k−1}) − i F_{2k}` (the symmetric part of `y` gives the real part, the
//!   antisymmetric part the imaginary one), so `F_{2k} = −Im Y_k`, `F_1 = ½ Re Y_0` and
//!   `F_{2k+1} = F_{2k−1} + Re Y_k` (Press et al., *Numerical Recipes*, §12.3, `sinft`). The
//!   DST-I is its own inverse up to `2/N`.
//! * [`DirichletPoisson`]: the 5-point finite-difference Poisson problem
//!   `(4u_{ij} − u_{i±1,j} − u_{i,j±1})/h² = f_{ij}` on `(Nx − 1) × (Ny − 1)` unknowns with the
//!   boundary values folded into `f` (zero Dirichlet data once folded). The 2-D DST-I
//!   diagonalises it: `û_{kl} = f̂_{kl}/λ_{kl}`,
//!   `λ_{kl} = (4 sin²(πk/2Nx) + 4 sin²(πl/2Ny))/h²`.
//!
//! Why the 5-point operator and not the exact eigenvalues `(πk/Lx)² + (πl/Ly)²` (a spectral
//! Dirichlet solve): the boundary data make `ψ` non-zero on the boundary, so after folding the
//! data into the right-hand side the field the spectral solve would invert has a jump at the
//! boundary in its odd extension (Gibbs, first order near the edge). The 5-point inverse is second
//! order everywhere, uniformly up to the boundary, the order of the free-space Hockney–Eastwood
//! kernel (whose `G(r) = −ln r/2π` sampled on the nodes is itself a second-order approximation of
//! the 5-point Green's function, to which it converges away from the origin) and of the
//! central differences that turn `ψ` into the velocity ([`crate::velocity`]).
//!
//! Transforms: rows on rayon's pool, a transpose, the columns (forward transform, division,
//! inverse transform fused per column), a transpose back, the rows. Plans, the two work arrays and
//! per-chunk scratch are allocated in [`DirichletPoisson::new`]; [`DirichletPoisson::solve`]
//! allocates nothing.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use crate::par;
use crate::real_fft::RealForward;

type C64 = Complex<f64>;

/// DST-I of length `N − 1` through a real FFT of length `N` (module docs).
pub struct SineTransform {
    n: usize,
    fft: RealForward<f64>,
    /// `sin(πj/N)`, `j = 0 … N−1`.
    sines: Vec<f64>,
}

/// Buffers one [`SineTransform`] call needs (a real row of `N`, its `N/2 + 1` spectrum, FFT
/// scratch); sized for the longest transform they serve.
pub struct SineScratch {
    real: Vec<f64>,
    spec: Vec<C64>,
    fft: Vec<C64>,
}

impl SineTransform {
    /// The transform of `n − 1` values; `n` even and ≥ 2 (the real FFT's condition).
    pub fn new(n: usize, planner: &mut FftPlanner<f64>) -> Self {
        assert!(
            n >= 2 && n % 2 == 0,
            "DST-I length N must be even and >= 2, got {n}"
        );
        SineTransform {
            n,
            fft: RealForward::new(n, planner),
            sines: (0..n)
                .map(|j| (std::f64::consts::PI * j as f64 / n as f64).sin())
                .collect(),
        }
    }

    /// Number of values transformed, `N − 1`.
    pub fn len(&self) -> usize {
        self.n - 1
    }

    /// Always false (`N ≥ 2`).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Scratch for transforms of length up to `max_n` (the largest `N` of the transforms it will
    /// serve).
    pub fn scratch(&self, max_n: usize) -> SineScratch {
        SineScratch {
            real: vec![0.0; max_n],
            spec: vec![C64::default(); max_n / 2 + 1],
            fft: vec![C64::default(); self.fft.scratch_len().max(max_n)],
        }
    }

    /// `x ← DST-I(x)` in place (`x` has `N − 1` values: `f_1 … f_{N−1}`); allocation-free.
    pub fn process(&self, x: &mut [f64], s: &mut SineScratch) {
        let n = self.n;
        assert_eq!(x.len(), n - 1, "DST-I input length");
        let y = &mut s.real[..n];
        y[0] = 0.0;
        for j in 1..n {
            let (a, b) = (x[j - 1], x[n - j - 1]);
            y[j] = self.sines[j] * (a + b) + 0.5 * (a - b);
        }
        let spec = &mut s.spec[..n / 2 + 1];
        self.fft.process(y, spec, &mut s.fft);
        // F_k is x[k − 1].
        let mut odd = 0.5 * spec[0].re;
        x[0] = odd;
        for (k, z) in spec.iter().enumerate().take(n / 2).skip(1) {
            x[2 * k - 1] = -z.im;
            odd += z.re;
            x[2 * k] = odd;
        }
    }
}

/// Per-chunk scratch of the 2-D solve.
struct Chunk {
    dst: SineScratch,
}

/// Fast 5-point Dirichlet Poisson solver on `(Nx − 1) × (Ny − 1)` unknowns of spacing `h`
/// (module docs).
pub struct DirichletPoisson {
    mx: usize,
    my: usize,
    h: f64,
    tx: SineTransform,
    ty: SineTransform,
    /// `1/λ_{kl}` with the inverse transforms' `(2/Nx)(2/Ny)` folded in, `[k][l]`.
    inv_lambda: Vec<f64>,
    /// Row-major `my × mx` work array.
    rows: Vec<f64>,
    /// Transposed `mx × my` work array.
    cols: Vec<f64>,
    chunks: Vec<Chunk>,
}

/// `dst[c][r] = src[r][c]` for a `nr × nc` row-major `src`, rows of `dst` on the pool, in
/// groups of 8 (each source row is read 8 contiguous values at a time, not one per cache line).
fn transpose(src: &[f64], nr: usize, nc: usize, dst: &mut [f64]) {
    const G: usize = 8;
    let per = nc.div_ceil(4 * par::threads().max(1)).next_multiple_of(G);
    par::for_chunks(dst, per * nr, |k, out| {
        let c0 = k * per;
        let ncols = out.len() / nr;
        for g in (0..ncols).step_by(G) {
            let w = G.min(ncols - g);
            for r in 0..nr {
                let row = &src[r * nc + c0 + g..r * nc + c0 + g + w];
                for (cc, &v) in row.iter().enumerate() {
                    out[(g + cc) * nr + r] = v;
                }
            }
        }
    });
}

impl DirichletPoisson {
    /// Solver for `(nx_t − 1) × (ny_t − 1)` unknowns, `nx_t`, `ny_t` even (the transform lengths
    /// `Nx`, `Ny`), spacing `h`.
    pub fn new(nx_t: usize, ny_t: usize, h: f64) -> Self {
        assert!(h.is_finite() && h > 0.0, "spacing must be > 0, got {h}");
        let mut planner = FftPlanner::new();
        let tx = SineTransform::new(nx_t, &mut planner);
        let ty = SineTransform::new(ny_t, &mut planner);
        let (mx, my) = (nx_t - 1, ny_t - 1);
        let s2 = |k: usize, n: usize| {
            let s = (std::f64::consts::PI * k as f64 / (2 * n) as f64).sin();
            4.0 * s * s
        };
        let norm = 4.0 / (nx_t * ny_t) as f64;
        let mut inv_lambda = vec![0.0; mx * my];
        for k in 1..=mx {
            for l in 1..=my {
                inv_lambda[(k - 1) * my + l - 1] = norm * h * h / (s2(k, nx_t) + s2(l, ny_t));
            }
        }
        let max_n = nx_t.max(ny_t);
        let nch = 4 * par::threads().max(1);
        let chunks = (0..nch)
            .map(|_| Chunk {
                dst: tx.scratch(max_n).max_with(ty.scratch(max_n)),
            })
            .collect();
        DirichletPoisson {
            mx,
            my,
            h,
            tx,
            ty,
            inv_lambda,
            rows: vec![0.0; mx * my],
            cols: vec![0.0; mx * my],
            chunks,
        }
    }

    /// Unknowns along x and y, `(Nx − 1, Ny − 1)`.
    pub fn unknowns(&self) -> (usize, usize) {
        (self.mx, self.my)
    }

    /// Spacing.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The right-hand side, row-major `my × mx`: fill it (boundary data folded in as
    /// `u_boundary/h²` on the unknowns next to the boundary), then call [`Self::solve`].
    pub fn rhs_mut(&mut self) -> &mut [f64] {
        &mut self.rows
    }

    /// Solve for the right-hand side in [`Self::rhs_mut`]; the solution replaces it (row-major
    /// `my × mx`, returned). Allocation-free.
    pub fn solve(&mut self) -> &[f64] {
        let (mx, my) = (self.mx, self.my);
        let rows_per = my.div_ceil(self.chunks.len());
        let tx = &self.tx;
        par::for_chunks_with(
            &mut self.rows,
            rows_per * mx,
            &mut self.chunks,
            |_, c, s| c.chunks_mut(mx).for_each(|r| tx.process(r, &mut s.dst)),
        );
        transpose(&self.rows, my, mx, &mut self.cols);
        let (ty, inv) = (&self.ty, &self.inv_lambda);
        let cols_per = mx.div_ceil(self.chunks.len());
        par::for_chunks_with(
            &mut self.cols,
            cols_per * my,
            &mut self.chunks,
            |k, c, s| {
                for (cc, col) in c.chunks_mut(my).enumerate() {
                    let kx = k * cols_per + cc;
                    ty.process(col, &mut s.dst);
                    col.iter_mut()
                        .zip(&inv[kx * my..(kx + 1) * my])
                        .for_each(|(v, m)| *v *= m);
                    ty.process(col, &mut s.dst);
                }
            },
        );
        transpose(&self.cols, mx, my, &mut self.rows);
        par::for_chunks_with(
            &mut self.rows,
            rows_per * mx,
            &mut self.chunks,
            |_, c, s| c.chunks_mut(mx).for_each(|r| tx.process(r, &mut s.dst)),
        );
        &self.rows
    }
}

impl SineScratch {
    /// The larger of two scratches (each buffer the longer one).
    fn max_with(self, o: SineScratch) -> SineScratch {
        let pick = |a: Vec<C64>, b: Vec<C64>| if a.len() >= b.len() { a } else { b };
        SineScratch {
            real: if self.real.len() >= o.real.len() {
                self.real
            } else {
                o.real
            },
            spec: pick(self.spec, o.spec),
            fft: pick(self.fft, o.fft),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;
    use std::f64::consts::PI;

    fn naive_dst(f: &[f64]) -> Vec<f64> {
        let n = f.len() + 1;
        (1..n)
            .map(|k| {
                (1..n)
                    .map(|j| f[j - 1] * (PI * (j * k) as f64 / n as f64).sin())
                    .sum()
            })
            .collect()
    }

    #[test]
    fn sine_transform_matches_the_naive_sum_and_inverts_itself() {
        let mut planner = FftPlanner::new();
        let mut seed = 5;
        for n in [2usize, 4, 6, 8, 12, 30, 64, 98] {
            let t = SineTransform::new(n, &mut planner);
            let mut s = t.scratch(n);
            let f: Vec<f64> = (0..n - 1).map(|_| lcg(&mut seed) - 0.5).collect();
            let mut x = f.clone();
            t.process(&mut x, &mut s);
            let exact = naive_dst(&f);
            let err = x
                .iter()
                .zip(&exact)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err < 1e-13 * n as f64, "N = {n}: |fast − naive| = {err:e}");
            t.process(&mut x, &mut s);
            let back = x
                .iter()
                .zip(&f)
                .fold(0.0f64, |m, (a, b)| m.max((a * 2.0 / n as f64 - b).abs()));
            assert!(back < 1e-14 * n as f64, "N = {n}: inverse error {back:e}");
        }
    }

    /// Applying the 5-point operator to a random field (zero boundary) and solving gives the field
    /// back to round-off, on one and two threads, for square and oblong shapes.
    #[test]
    fn dirichlet_solve_inverts_the_five_point_operator() {
        for &(nx_t, ny_t) in &[(8usize, 8usize), (16, 10), (30, 64), (12, 2)] {
            let h = 0.37;
            let mut p = DirichletPoisson::new(nx_t, ny_t, h);
            let (mx, my) = p.unknowns();
            let mut seed = 11;
            let u: Vec<f64> = (0..mx * my).map(|_| lcg(&mut seed) - 0.5).collect();
            let at = |i: isize, j: isize| {
                if i < 0 || j < 0 || i >= mx as isize || j >= my as isize {
                    0.0
                } else {
                    u[j as usize * mx + i as usize]
                }
            };
            let rhs = p.rhs_mut();
            for j in 0..my as isize {
                for i in 0..mx as isize {
                    rhs[j as usize * mx + i as usize] = (4.0 * at(i, j)
                        - at(i + 1, j)
                        - at(i - 1, j)
                        - at(i, j + 1)
                        - at(i, j - 1))
                        / (h * h);
                }
            }
            let f = rhs.to_vec();
            let err = p
                .solve()
                .iter()
                .zip(&u)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err < 1e-12, "{nx_t}x{ny_t}: {err:e}");
            #[cfg(feature = "parallel")]
            {
                let mut q = DirichletPoisson::new(nx_t, ny_t, h);
                q.rhs_mut().copy_from_slice(&f);
                let two = rayon::ThreadPoolBuilder::new()
                    .num_threads(2)
                    .build()
                    .unwrap()
                    .install(|| q.solve().to_vec());
                p.rhs_mut().copy_from_slice(&f);
                assert_eq!(two, p.solve(), "two threads");
            }
            let _ = f;
        }
    }
}
