//! Poisson solvers for the streamfunction, `−∇²ψ = ω` (eq. 51 in streamfunction form).
//!
//! * [`PoissonSolver::free_space`]: unbounded domain by Hockney–Eastwood zero-padded convolution
//!   `ψ = G ∗ ω` on a `2nx × 2ny` periodic grid with `G(r) = −ln(r)/(2π)` and the cell-averaged
//!   `G(0) = (1 − 2 ln(h/√π))/(4π)`. `Ĝ` is computed once in `new()`.
//! * [`PoissonSolver::periodic`]: doubly periodic domain, `ψ̂ = ω̂/|k|²` (mean mode zero), for
//!   the Taylor–Green tests.
//!
//! Both share one pruned 2-D real FFT pipeline:
//! 1. real→complex FFT along x of the `ny` data rows only (the zero-padded upper half of the
//!    padded rows is never transformed);
//! 2. in blocks of 16 columns: gather the block (the padded rows are zeros, never transformed),
//!    complex FFT along y, multiply by `Ĝ` (real: `G` is even), inverse complex FFT along y,
//!    scatter only the `ny + 2` output rows we need (the data rows plus one ghost row on each
//!    side);
//! 3. complex→real inverse FFT along x of those `ny + 2` rows — the other `ny − 2` padded rows
//!    are never inverted.
//!
//! The output is `ψ` on the grid **plus one ghost layer** (`(nx+2) × (ny+2)`, row-major,
//! `ext[(j+1)(nx+2) + (i+1)]` for `i ∈ [−1, nx]`). For the free-space solver the ghost values are
//! the exact free-space convolution at those points (the padded circular convolution is exact for
//! displacements in `[−nx, nx]`), so second-order central differences give the velocity on every
//! node, including the boundary ones ([`crate::velocity`]).
//!
//! Plans, the spectrum buffers and per-chunk FFT scratch are allocated in `new()` and reused.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::grid::Grid;
use crate::par;
use crate::real_fft::{Real, RealForward, RealInverse};

/// Columns per block in the column pass (a block of `TB × py` complex values stays in L2).
const TB: usize = 16;
/// Padding between the columns of a block (complex values; one 64-byte cache line): with a
/// power-of-two stride `py` the gather and scatter of a row of the block would hit the same few
/// cache sets `TB` times (conflict misses); the stride `py + PAD` spreads them.
const PAD: usize = 4;

type C64 = Complex<f64>;

/// Rows ahead that the column gather prefetches.
const PF: usize = 8;

/// Hint the cache to load the lines of `s` (a no-op off x86-64).
#[inline(always)]
fn prefetch<T>(s: &[T]) {
    #[cfg(target_arch = "x86_64")]
    for k in (0..s.len()).step_by((64 / std::mem::size_of::<T>().max(1)).max(1)) {
        // SAFETY: a prefetch has no architectural effect; the pointer is in bounds.
        unsafe {
            std::arch::x86_64::_mm_prefetch(
                s.as_ptr().add(k) as *const i8,
                std::arch::x86_64::_MM_HINT_T0,
            )
        };
    }
}

/// Which Poisson problem is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    /// Unbounded domain (vorticity zero outside the grid); the production case.
    FreeSpace,
    /// Doubly periodic domain (tests: Taylor–Green).
    Periodic,
}

/// Floating-point type of the transforms of the Poisson solve (the spectra, the multiplier and
/// the FFTs). Input `ω` and output `ψ` stay `f64`; the conversion happens in the row copies the
/// pipeline makes anyway. `F32` is opt-in (docs/fluid.md, "Single-precision Poisson"):
/// twice the SIMD lanes in the FFTs and half the memory traffic of the transposes, at a relative
/// error of ~1e-7 in ψ instead of ~1e-16.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// Double precision (the default; bit-identical to the former f64-only solver).
    #[default]
    F64,
    /// Single precision.
    F32,
}

impl Precision {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }

    /// The precision named `"f64"` or `"f32"` (the inverse of [`Self::name`]); `None` otherwise.
    pub fn from_name(name: &str) -> Option<Self> {
        [Precision::F64, Precision::F32]
            .into_iter()
            .find(|p| p.name() == name)
    }
}

struct Scratch<T> {
    real: Vec<T>,
    /// `TB` columns of length `py`, `py + PAD` apart.
    block: Vec<Complex<T>>,
    fft: Vec<Complex<T>>,
}

/// Plans and buffers of the pruned 2-D real FFT pipeline (module docs) in precision `T`.
struct Pipeline<T: Real> {
    r2c: RealForward<T>,
    c2r: RealInverse<T>,
    fwd: Arc<dyn Fft<T>>,
    inv: Arc<dyn Fft<T>>,
    /// Spectral multiplier, `[kx][ky]`, normalisation and `h²` folded in.
    mult: Vec<T>,
    /// Row spectra of the data rows, `ny × nkx`.
    rows: Vec<Complex<T>>,
    /// Output row spectra, `(ny + 2) × nkx`.
    out_rows: Vec<Complex<T>>,
    scratch: Vec<Scratch<T>>,
}

/// The pipeline in the precision chosen at construction.
enum Pipe {
    F64(Pipeline<f64>),
    F32(Pipeline<f32>),
}

/// Spectral Poisson solver with reusable plans and buffers. See the module docs.
pub struct PoissonSolver {
    grid: Grid,
    boundary: Boundary,
    /// Padded row length ([`fft_len`]`(2nx)` free space, nx periodic).
    px: usize,
    /// Padded column length ([`fft_len`]`(2ny)` free space, ny periodic).
    py: usize,
    pipe: Pipe,
}

/// The padded FFT length of a free-space axis that needs at least `n` (= 2 × cells) points: the
/// smallest even `m ≥ n` with no prime factor above 7. Any `m ≥ 2·cells` gives the same
/// (Hockney–Eastwood) convolution, the displacements of index `p` being `p` or `p − m`
/// (`padded_displacement`); a 7-smooth length keeps rustfft on its fast mixed-radix butterflies,
/// where a large prime factor (a refinement patch of 97 or 103 cells) falls back to Bluestein's
/// algorithm at several times the cost. Powers of two (the production grids) are unchanged.
pub fn fft_len(n: usize) -> usize {
    let smooth = |mut m: usize| {
        for f in [2, 3, 5, 7] {
            while m % f == 0 {
                m /= f;
            }
        }
        m == 1
    };
    let mut m = n.max(2).next_multiple_of(2);
    while !smooth(m) {
        m += 2;
    }
    m
}

/// Displacement, in cells, of index `p` on a padded periodic axis of `padded` cells over `n`
/// grid cells: `p` for `p ≤ n`, the wrapped-around `p − padded` beyond.
fn padded_displacement(p: usize, n: usize, padded: usize) -> f64 {
    if p <= n {
        p as f64
    } else {
        p as f64 - padded as f64
    }
}

/// Full (unpruned) forward 2-D FFT of a `py × px` real array into `[kx][ky]` layout, in f64
/// whatever the pipeline's precision (the Green's function spectrum, once per solver).
fn forward_full(a: &[f64], px: usize, py: usize) -> Vec<C64> {
    let nkx = px / 2 + 1;
    let mut planner = FftPlanner::<f64>::new();
    let r2c = RealForward::new(px, &mut planner);
    let fwd = planner.plan_fft_forward(py);
    let mut scratch = vec![C64::default(); r2c.scratch_len()];
    let mut rows = vec![C64::default(); py * nkx];
    let mut buf = vec![0.0; px];
    for q in 0..py {
        buf.copy_from_slice(&a[q * px..(q + 1) * px]);
        r2c.process(&mut buf, &mut rows[q * nkx..(q + 1) * nkx], &mut scratch);
    }
    let mut cols = vec![C64::default(); nkx * py];
    for kx in 0..nkx {
        for q in 0..py {
            cols[kx * py + q] = rows[q * nkx + kx];
        }
    }
    fwd.process(&mut cols);
    cols
}

impl<T: Real> Pipeline<T> {
    fn new(ny: usize, px: usize, py: usize, mult: &[f64]) -> Self {
        let nkx = px / 2 + 1;
        let mut cp = FftPlanner::<T>::new();
        let r2c = RealForward::new(px, &mut cp);
        let c2r = RealInverse::new(px, &mut cp);
        let fwd = cp.plan_fft_forward(py);
        let inv = cp.plan_fft_inverse(py);
        let fft_len = r2c
            .scratch_len()
            .max(c2r.scratch_len())
            .max(fwd.get_inplace_scratch_len())
            .max(inv.get_inplace_scratch_len());
        let zero = Complex::new(T::of(0.0), T::of(0.0));
        let nchunks = 4 * par::threads().max(1);
        let scratch = (0..nchunks)
            .map(|_| Scratch {
                real: vec![T::of(0.0); px],
                block: vec![zero; TB * (py + PAD)],
                fft: vec![zero; fft_len],
            })
            .collect();
        Pipeline {
            r2c,
            c2r,
            fwd,
            inv,
            mult: mult.iter().map(|&m| T::of(m)).collect(),
            rows: vec![zero; ny * nkx],
            out_rows: vec![zero; (ny + 2) * nkx],
            scratch,
        }
    }

    /// The solve of [`PoissonSolver::solve`] in precision `T`.
    fn solve(
        &mut self,
        nx: usize,
        ny: usize,
        px: usize,
        py: usize,
        omega: &[f64],
        psi_ext: &mut [f64],
    ) {
        let nkx = px / 2 + 1;
        let nch = self.scratch.len();
        let r2c = &self.r2c;
        let c2r = &self.c2r;
        let fwd = &self.fwd;
        let inv = &self.inv;
        let mult = &self.mult;
        let zero = Complex::new(T::of(0.0), T::of(0.0));

        // 1. Forward real FFT of the ny data rows (zero-padded to px).
        let rpc = ny.div_ceil(nch);
        par::for_chunks_with(
            &mut self.rows[..ny * nkx],
            rpc * nkx,
            &mut self.scratch,
            |k, chunk, s| {
                for (r, out) in chunk.chunks_mut(nkx).enumerate() {
                    let j = k * rpc + r;
                    if j + 1 < ny {
                        // The next row arrives while this one is transformed.
                        prefetch(&omega[(j + 1) * nx..(j + 2) * nx]);
                    }
                    for (d, &w) in s.real[..nx].iter_mut().zip(&omega[j * nx..(j + 1) * nx]) {
                        *d = T::of(w);
                    }
                    s.real[nx..].iter_mut().for_each(|v| *v = T::of(0.0));
                    r2c.process(&mut s.real, out, &mut s.fft);
                }
            },
        );

        // 2.–3. Column pass in blocks of TB columns: gather the block from the row spectra
        // (contiguous runs of TB values per row), zero the padded half, FFT along y, multiply
        // by Ĝ, inverse FFT, and scatter the ny + 2 needed rows into `out_rows`. No full
        // transposed copy of the spectrum is ever made.
        let rows = &self.rows;
        let outp = par::SharedMut(self.out_rows.as_mut_ptr());
        let nblocks = nkx.div_ceil(TB);
        par::for_range_with_worker_scratch(nblocks, &mut self.scratch, |blk, s| {
            let kx0 = blk * TB;
            let nb = TB.min(nkx - kx0);
            let cs = py + PAD;
            let buf = &mut s.block[..nb * cs];
            for q in 0..ny {
                if q + PF < ny {
                    prefetch(&rows[(q + PF) * nkx + kx0..(q + PF) * nkx + kx0 + nb]);
                }
                for (c, v) in rows[q * nkx + kx0..q * nkx + kx0 + nb].iter().enumerate() {
                    buf[c * cs + q] = *v;
                }
            }
            for (c, col) in buf.chunks_mut(cs).enumerate() {
                let col = &mut col[..py];
                let kx = kx0 + c;
                col[ny..].iter_mut().for_each(|v| *v = zero);
                fwd.process_with_scratch(col, &mut s.fft);
                for (v, m) in col.iter_mut().zip(&mult[kx * py..(kx + 1) * py]) {
                    *v = *v * *m;
                }
                inv.process_with_scratch(col, &mut s.fft);
            }
            for r in 0..ny + 2 {
                let jp = (r + py - 1) % py;
                // SAFETY: columns kx0..kx0+nb of out_rows belong to this block only;
                // out_rows has (ny + 2) * nkx values.
                let dst =
                    unsafe { std::slice::from_raw_parts_mut(outp.get().add(r * nkx + kx0), nb) };
                for (c, d) in dst.iter_mut().enumerate() {
                    *d = buf[c * cs + jp];
                }
            }
        });

        // 4. Inverse real FFT along x of the ny + 2 output rows, straight into psi_ext.
        let nxe = nx + 2;
        let rpc = (ny + 2).div_ceil(nch);
        let out = par::SharedMut(psi_ext.as_mut_ptr());
        par::for_chunks_with(
            &mut self.out_rows,
            rpc * nkx,
            &mut self.scratch,
            |k, chunk, s| {
                for (b, spec) in chunk.chunks_mut(nkx).enumerate() {
                    let r = k * rpc + b;
                    // SAFETY: in bounds (asserted by the caller); a prefetch has no effect on
                    // the values.
                    let row = unsafe { std::slice::from_raw_parts(out.get().add(r * nxe), nxe) };
                    prefetch(row);
                    // ψ is real: the kx = 0 and Nyquist imaginary parts are round-off (the
                    // inverse takes them as zero).
                    c2r.process(spec, &mut s.real, &mut s.fft);
                    // SAFETY: row r of psi_ext is written by this chunk only; psi_ext has
                    // (ny + 2) * nxe values (asserted by the caller).
                    let dst =
                        unsafe { std::slice::from_raw_parts_mut(out.get().add(r * nxe), nxe) };
                    // Column i ∈ [−1, nx] is padded column (i + px) mod px: i = −1 the last
                    // one; periodic (px = nx): i = nx wraps to column 0.
                    dst[0] = s.real[px - 1].to64();
                    let n = (nxe - 1).min(px);
                    for (d, v) in dst[1..=n].iter_mut().zip(&s.real[..n]) {
                        *d = v.to64();
                    }
                    for (d, v) in dst[n + 1..].iter_mut().zip(&s.real[..nxe - 1 - n]) {
                        *d = v.to64();
                    }
                }
            },
        );
    }
}

impl PoissonSolver {
    /// Free-space (Hockney–Eastwood) solver for `grid`, f64 transforms.
    pub fn free_space(grid: Grid) -> Self {
        Self::free_space_in(grid, Precision::F64)
    }

    /// Free-space (Hockney–Eastwood) solver for `grid` with transforms in `precision`.
    pub fn free_space_in(grid: Grid, precision: Precision) -> Self {
        let (px, py, nx, ny, h) = (
            fft_len(2 * grid.nx),
            fft_len(2 * grid.ny),
            grid.nx,
            grid.ny,
            grid.h,
        );
        // Green's function on the padded periodic grid; index p ↔ displacement p (p ≤ nx) or
        // p − px (p > nx). p = nx is used by the ghost layer only and gets G(nx h).
        let g0 =
            (1.0 - 2.0 * (h / std::f64::consts::PI.sqrt()).ln()) / (4.0 * std::f64::consts::PI);
        let mut g = vec![0.0; px * py];
        for q in 0..py {
            let dy = padded_displacement(q, ny, py) * h;
            for p in 0..px {
                let dx = padded_displacement(p, nx, px) * h;
                let r = (dx * dx + dy * dy).sqrt();
                g[q * px + p] = if p == 0 && q == 0 {
                    g0
                } else {
                    -r.ln() / (2.0 * std::f64::consts::PI)
                };
            }
        }
        let spec = forward_full(&g, px, py);
        drop(g);
        let scale = h * h / (px * py) as f64;
        let mult: Vec<f64> = spec.iter().map(|c| c.re * scale).collect();
        drop(spec);
        Self::with_multiplier(grid, Boundary::FreeSpace, px, py, &mult, precision)
    }

    /// Doubly periodic solver for `grid` (`ψ̂ = ω̂/|k|²`, zero mean), f64 transforms.
    pub fn periodic(grid: Grid) -> Self {
        Self::periodic_in(grid, Precision::F64)
    }

    /// Doubly periodic solver for `grid` with transforms in `precision`.
    pub fn periodic_in(grid: Grid, precision: Precision) -> Self {
        let (px, py) = (grid.nx, grid.ny);
        let nkx = px / 2 + 1;
        let (lx, ly) = (px as f64 * grid.h, py as f64 * grid.h);
        let tau = 2.0 * std::f64::consts::PI;
        let mut mult = vec![0.0; nkx * py];
        for kx in 0..nkx {
            let kxw = tau * kx as f64 / lx;
            for ky in 0..py {
                let m = if ky <= py / 2 {
                    ky as f64
                } else {
                    ky as f64 - py as f64
                };
                let kyw = tau * m / ly;
                let k2 = kxw * kxw + kyw * kyw;
                mult[kx * py + ky] = if k2 == 0.0 {
                    0.0
                } else {
                    1.0 / (k2 * (px * py) as f64)
                };
            }
        }
        Self::with_multiplier(grid, Boundary::Periodic, px, py, &mult, precision)
    }

    fn with_multiplier(
        grid: Grid,
        boundary: Boundary,
        px: usize,
        py: usize,
        mult: &[f64],
        precision: Precision,
    ) -> Self {
        let pipe = match precision {
            Precision::F64 => Pipe::F64(Pipeline::new(grid.ny, px, py, mult)),
            Precision::F32 => Pipe::F32(Pipeline::new(grid.ny, px, py, mult)),
        };
        PoissonSolver {
            grid,
            boundary,
            px,
            py,
            pipe,
        }
    }

    /// The grid this solver was built for.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Boundary condition.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Precision of the transforms.
    pub fn precision(&self) -> Precision {
        match self.pipe {
            Pipe::F64(_) => Precision::F64,
            Pipe::F32(_) => Precision::F32,
        }
    }

    /// Length of the ghosted output, `(nx + 2)(ny + 2)`.
    pub fn ext_len(&self) -> usize {
        (self.grid.nx + 2) * (self.grid.ny + 2)
    }

    /// Solve `−∇²ψ = ω`; `omega` has `nx·ny` values, `psi_ext` gets `(nx+2)(ny+2)` values
    /// (ψ with one ghost layer, see module docs). Allocation-free.
    pub fn solve(&mut self, omega: &[f64], psi_ext: &mut [f64]) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        assert_eq!(
            omega.len(),
            nx * ny,
            "omega must have nx*ny = {} values",
            nx * ny
        );
        assert_eq!(
            psi_ext.len(),
            self.ext_len(),
            "psi_ext must have (nx+2)(ny+2) values"
        );
        let (px, py) = (self.px, self.py);
        match &mut self.pipe {
            Pipe::F64(p) => p.solve(nx, ny, px, py, omega, psi_ext),
            Pipe::F32(p) => p.solve(nx, ny, px, py, omega, psi_ext),
        }
    }
}

/// Interior view of a ghosted field: `ext[(j+1)(nx+2) + (i+1)]`.
#[inline]
pub fn ext_index(nx: usize, i: isize, j: isize) -> usize {
    ((j + 1) as usize) * (nx + 2) + (i + 1) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{assert_second_order, errors_on_refinements};
    use std::f64::consts::PI;

    /// Gaussian vortex ω = Γ/(πσ²) exp(−r²/σ²): u_θ = Γ/(2πr)(1 − exp(−r²/σ²)) and
    /// ψ(r) = −Γ/(4π)[ln(r²) + E1(r²/σ²)] (free space, up to a constant).
    fn e1(x: f64) -> f64 {
        // Exponential integral E1 by series (x < 1) / continued fraction (x ≥ 1).
        if x < 1.0 {
            let mut sum = 0.0;
            let mut term = 1.0;
            for k in 1..60 {
                term *= -x / k as f64;
                sum -= term / k as f64;
            }
            -0.577_215_664_901_532_9 - x.ln() + sum
        } else {
            let mut f = 0.0;
            for k in (1..60).rev() {
                f = k as f64 / (1.0 + k as f64 / (x + f));
            }
            (-x).exp() / (x + f)
        }
    }

    fn gaussian_case(n: usize) -> (Grid, Vec<f64>, impl Fn(f64, f64) -> f64) {
        let g = Grid::new(n, n, 2.0, 2.0, (-1.0, -1.0)).unwrap();
        let s = 0.15;
        let w = g.sample(|x, y| (-(x * x + y * y) / (s * s)).exp() / (PI * s * s));
        let psi = move |x: f64, y: f64| {
            let r2: f64 = x * x + y * y;
            -(r2.ln() + e1(r2 / (s * s))) / (4.0 * PI)
        };
        (g, w, psi)
    }

    fn max_err_free(n: usize) -> f64 {
        let (g, w, psi) = gaussian_case(n);
        let mut ps = PoissonSolver::free_space(g);
        let mut ext = vec![0.0; ps.ext_len()];
        ps.solve(&w, &mut ext);
        let mut err: f64 = 0.0;
        for j in 0..n {
            for i in 0..n {
                let e = ext[ext_index(n, i as isize, j as isize)] - psi(g.x(i), g.y(j));
                err = err.max(e.abs());
            }
        }
        err
    }

    #[test]
    fn free_space_gaussian_second_order() {
        // The exact ψ includes no additive constant: the free-space convolution must match it
        // absolutely (this checks G(0) and the normalisation, not just gradients).
        let e = errors_on_refinements(max_err_free);
        assert!(e[2] < 2e-4, "errors {e:?}");
        assert_second_order(&e);
    }

    #[test]
    fn free_space_matches_direct_biot_savart_sum() {
        // Naive O(N²) sum ψ_i = Σ_j G(x_i − x_j) ω_j h², with a pseudo-random ω (fixed seed),
        // on the grid and the ghost layer, for grid shapes whose padded axes are exactly 2n
        // (12×8, 16×20) and longer than 2n (11×13 → 24×28, 29×9 → 60×18, fft_len).
        for &(nx, ny) in &[(12usize, 8usize), (16, 20), (11, 13), (29, 9)] {
            let g = Grid::new(nx, ny, nx as f64 * 0.1, ny as f64 * 0.1, (0.3, -0.2)).unwrap();
            let mut seed = 12345u64;
            let w: Vec<f64> = (0..g.len())
                .map(|_| crate::test_support::lcg(&mut seed) - 0.5)
                .collect();
            let mut ps = PoissonSolver::free_space(g);
            let mut ext = vec![0.0; ps.ext_len()];
            ps.solve(&w, &mut ext);
            let h = g.h;
            let g0 = (1.0 - 2.0 * (h / PI.sqrt()).ln()) / (4.0 * PI);
            let mut maxerr: f64 = 0.0;
            for jt in -1..=ny as isize {
                for it in -1..=nx as isize {
                    let mut sum = 0.0;
                    for js in 0..ny {
                        for is in 0..nx {
                            let dx = (it - is as isize) as f64 * h;
                            let dy = (jt - js as isize) as f64 * h;
                            let r = (dx * dx + dy * dy).sqrt();
                            let gk = if r == 0.0 { g0 } else { -r.ln() / (2.0 * PI) };
                            sum += gk * w[js * nx + is] * h * h;
                        }
                    }
                    maxerr = maxerr.max((sum - ext[ext_index(nx, it, jt)]).abs());
                }
            }
            assert!(maxerr < 1e-13, "{nx}x{ny}: max |fft - direct| = {maxerr}");
        }
    }

    #[test]
    fn fft_len_is_the_next_even_seven_smooth_length() {
        for (n, m) in [
            (2, 2),
            (3, 4),
            (22, 24),
            (26, 28),
            (58, 60),
            (206, 210),
            (208, 210),
        ] {
            assert_eq!(fft_len(n), m, "fft_len({n})");
        }
        for n in [64, 512, 1024, 720, 1536] {
            assert_eq!(fft_len(n), n, "a smooth even length is kept");
        }
        // 776 = 8·97 and 464 = 16·29 (the production patch's box and fine axes) are replaced.
        assert_eq!((fft_len(776), fft_len(464)), (784, 480));
    }

    #[test]
    fn periodic_solves_single_mode_exactly() {
        let n = 32;
        let l = 2.0 * PI;
        let g = Grid::new(n, n, l, l, (0.0, 0.0)).unwrap();
        let w = g.sample(|x, y| 2.0 * x.sin() * (2.0 * y).cos());
        let mut ps = PoissonSolver::periodic(g);
        let mut ext = vec![0.0; ps.ext_len()];
        ps.solve(&w, &mut ext);
        let mut err: f64 = 0.0;
        for j in -1..=n as isize {
            for i in -1..=n as isize {
                let (x, y) = (g.x0 + (i as f64 + 0.5) * g.h, g.y0 + (j as f64 + 0.5) * g.h);
                let exact = 2.0 * x.sin() * (2.0 * y).cos() / 5.0;
                err = err.max((ext[ext_index(n, i, j)] - exact).abs());
            }
        }
        assert!(err < 1e-13, "{err}");
    }

    #[test]
    fn precision_names_round_trip_and_unknown_names_are_refused() {
        for p in [Precision::F64, Precision::F32] {
            assert_eq!(Precision::from_name(p.name()), Some(p));
        }
        assert_eq!(Precision::default(), Precision::F64);
        for bad in ["F32", "f16", "", "double"] {
            assert_eq!(Precision::from_name(bad), None, "{bad:?}");
        }
    }

    /// The f32 transforms: ψ of the f64 pipeline to single-precision round-off (relative to
    /// max|ψ|, on the grid and the ghost layer), free space on the paper's grid and periodic, and
    /// the same on one and two threads (the column blocks land on any worker's scratch).
    #[test]
    fn f32_transforms_match_f64_to_single_precision_round_off() {
        let g = Grid::new(512, 256, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut seed = 99u64;
        // A developed-wake-like field: a street of Gaussian vortices plus small noise.
        let mut w = g.sample(|x, y| {
            (0..10)
                .map(|k| {
                    let (xk, yk) = (
                        0.6 + 0.12 * k as f64,
                        0.5 + if k % 2 == 0 { 0.05 } else { -0.05 },
                    );
                    let sgn = if k % 2 == 0 { -1.0 } else { 1.0 };
                    sgn * 5.0 * (-((x - xk).powi(2) + (y - yk).powi(2)) / 0.0016).exp()
                })
                .sum()
        });
        for v in &mut w {
            *v += 1e-3 * (crate::test_support::lcg(&mut seed) - 0.5);
        }
        let solve = |p: Precision, threads: usize| {
            let run = || {
                let mut ps = PoissonSolver::free_space_in(g, p);
                assert_eq!(ps.precision(), p);
                let mut ext = vec![0.0; ps.ext_len()];
                ps.solve(&w, &mut ext);
                ext
            };
            #[cfg(feature = "parallel")]
            return rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(run);
            #[cfg(not(feature = "parallel"))]
            {
                let _ = threads;
                run()
            }
        };
        let a = solve(Precision::F64, 1);
        let b = solve(Precision::F32, 1);
        let scale = crate::grid::max_abs(&a);
        let rel = crate::grid::max_abs_diff(&a, &b) / scale;
        assert!(
            rel > 0.0 && rel < 2e-6,
            "f32 vs f64: {rel:e} of max|psi| = {scale}"
        );
        assert_eq!(b, solve(Precision::F32, 2), "f32 on two threads");
        assert_eq!(a, solve(Precision::F64, 2), "f64 on two threads");
        // Periodic: the single mode of periodic_solves_single_mode_exactly, to f32 round-off.
        let n = 32;
        let l = 2.0 * PI;
        let gp = Grid::new(n, n, l, l, (0.0, 0.0)).unwrap();
        let wp = gp.sample(|x, y| 2.0 * x.sin() * (2.0 * y).cos());
        let mut ps = PoissonSolver::periodic_in(gp, Precision::F32);
        let mut ext = vec![0.0; ps.ext_len()];
        ps.solve(&wp, &mut ext);
        let mut err: f64 = 0.0;
        for j in 0..n as isize {
            for i in 0..n as isize {
                let (x, y) = (
                    gp.x0 + (i as f64 + 0.5) * gp.h,
                    gp.y0 + (j as f64 + 0.5) * gp.h,
                );
                err = err
                    .max((ext[ext_index(n, i, j)] - 2.0 * x.sin() * (2.0 * y).cos() / 5.0).abs());
            }
        }
        assert!(err > 0.0 && err < 1e-6, "periodic f32: {err:e}");
    }
}
