//! Cell-centred uniform grid and scalar fields.
//!
//! Node `(i, j)` sits at `x = x0 + (i + ½) h`, `y = y0 + (j + ½) h`; fields are `Vec<f64>` in
//! row-major order, index `j * nx + i` (a row is a line of constant `y`).

use crate::error::{check, check_positive, VpmError};

/// A scalar field on the grid (row-major, `j * nx + i`).
pub type Field = Vec<f64>;

/// Smallest and largest accepted number of cells per direction.
pub const MIN_CELLS: usize = 8;
/// Largest accepted number of cells per direction (the padded FFT is `2n`).
pub const MAX_CELLS: usize = 16384;
/// Largest grid (cells) the scenario parameters accept: 2²⁷ cells, ≈ 1 GB per f64 field. The
/// solver itself refuses a grid by its memory estimate ([`crate::memory`]).
pub const MAX_GRID_CELLS: usize = 1 << 27;

/// Uniform, square-celled, cell-centred grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell size (m), the same along x and y.
    pub h: f64,
    /// Lower-left corner of the domain (m).
    pub x0: f64,
    /// Lower-left corner of the domain (m).
    pub y0: f64,
}

impl Grid {
    /// Grid of `nx × ny` square cells covering `[x0, x0 + lx] × [y0, y0 + ly]`.
    ///
    /// `lx / nx` and `ly / ny` must agree to 1e-9 relative (square cells).
    pub fn new(
        nx: usize,
        ny: usize,
        lx: f64,
        ly: f64,
        origin: (f64, f64),
    ) -> Result<Self, VpmError> {
        check(
            (MIN_CELLS..=MAX_CELLS).contains(&nx),
            "nx",
            nx as f64,
            format!("an integer in [{MIN_CELLS}, {MAX_CELLS}]"),
        )?;
        check(
            (MIN_CELLS..=MAX_CELLS).contains(&ny),
            "ny",
            ny as f64,
            format!("an integer in [{MIN_CELLS}, {MAX_CELLS}]"),
        )?;
        check_positive("lx", lx)?;
        check_positive("ly", ly)?;
        check(origin.0.is_finite(), "origin[0]", origin.0, "finite")?;
        check(origin.1.is_finite(), "origin[1]", origin.1, "finite")?;
        let h = lx / nx as f64;
        let hy = ly / ny as f64;
        check(
            ((h - hy) / h).abs() < 1e-9,
            "ly",
            ly,
            "ly/ny == lx/nx (square cells)",
        )?;
        Ok(Grid {
            nx,
            ny,
            h,
            x0: origin.0,
            y0: origin.1,
        })
    }

    /// Number of cells.
    #[inline]
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Always false (a grid has at least 8×8 cells); for clippy's `len_without_is_empty`.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// x of the centre of column `i`.
    #[inline]
    pub fn x(&self, i: usize) -> f64 {
        self.x0 + (i as f64 + 0.5) * self.h
    }

    /// y of the centre of row `j`.
    #[inline]
    pub fn y(&self, j: usize) -> f64 {
        self.y0 + (j as f64 + 0.5) * self.h
    }

    /// Domain extent `[xmin, xmax, ymin, ymax]`.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.x0,
            self.x0 + self.nx as f64 * self.h,
            self.y0,
            self.y0 + self.ny as f64 * self.h,
        ]
    }

    /// A zero field.
    pub fn zeros(&self) -> Field {
        vec![0.0; self.len()]
    }

    /// A field sampled from `f(x, y)` at the cell centres.
    pub fn sample(&self, f: impl Fn(f64, f64) -> f64) -> Field {
        let mut out = self.zeros();
        for j in 0..self.ny {
            for i in 0..self.nx {
                out[j * self.nx + i] = f(self.x(i), self.y(j));
            }
        }
        out
    }

    /// Midpoint quadrature `∑ f h²`.
    pub fn integrate(&self, f: &[f64]) -> f64 {
        f.iter().sum::<f64>() * self.h * self.h
    }

    /// Check that a field has `nx * ny` values.
    pub fn check_field(&self, name: &'static str, f: &[f64]) -> Result<(), VpmError> {
        if f.len() == self.len() {
            Ok(())
        } else {
            Err(VpmError::FieldSize {
                name,
                expected: self.len(),
                given: f.len(),
            })
        }
    }
}

/// `max_i |a_i − b_i|` over the common length, vectorisable (8 independent accumulators;
/// `f64::max`'s NaN handling and a single dependency chain make the naive fold ~10× slower).
/// A NaN in the data yields NaN. With AVX2 ([`crate::simd::available`]) the same maximum comes
/// from 4-lane vectors (a maximum is exact, so the bits are the same).
#[inline]
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    #[cfg(target_arch = "x86_64")]
    if crate::simd::available() {
        // SAFETY: the CPU has AVX2.
        return unsafe { avx2::max_abs_diff(&a[..n], &b[..n]) };
    }
    max_abs_diff_scalar(&a[..n], &b[..n])
}

/// [`max_abs_diff`] without AVX2.
fn max_abs_diff_scalar(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let mut m = LaneMax::default();
    let (ca, cb) = (a[..n].chunks_exact(8), b[..n].chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        m.add8(|k| (x[k] - y[k]).abs());
    }
    for (x, y) in ra.iter().zip(rb) {
        m.add(0, (x - y).abs());
    }
    m.max()
}

/// `max_i |a_i|` (NaN if any value is NaN), vectorisable; AVX2 as [`max_abs_diff`].
#[inline]
pub fn max_abs(a: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::available() {
        // SAFETY: the CPU has AVX2.
        return unsafe { avx2::max_abs(a) };
    }
    max_abs_scalar(a)
}

/// [`max_abs`] without AVX2.
fn max_abs_scalar(a: &[f64]) -> f64 {
    let mut m = LaneMax::default();
    let c = a.chunks_exact(8);
    let r = c.remainder();
    for x in c {
        m.add8(|k| x[k].abs());
    }
    for x in r {
        m.add(0, x.abs());
    }
    m.max()
}

/// Eight independent running maxima of values `≥ 0` and whether a NaN was seen: the
/// vectorisable form of a maximum (`f64::max`'s NaN handling and a single dependency chain
/// make the naive fold ~10× slower). A maximum is exact, so the lanes' order does not change
/// the result.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LaneMax {
    m: [f64; 8],
    nan: bool,
}

impl LaneMax {
    /// Take `d` into lane `k` (`d > m ? d : m`, the select AVX2's `vmaxpd` makes).
    #[inline(always)]
    pub(crate) fn add(&mut self, k: usize, d: f64) {
        self.nan |= d.is_nan();
        self.m[k] = if d > self.m[k] { d } else { self.m[k] };
    }

    /// Take `d(k)` into lane `k` for each of the eight lanes.
    #[inline(always)]
    pub(crate) fn add8(&mut self, d: impl Fn(usize) -> f64) {
        for k in 0..8 {
            self.add(k, d(k));
        }
    }

    /// The largest value taken (0 for none), NaN if any was NaN.
    #[inline]
    pub(crate) fn max(&self) -> f64 {
        if self.nan {
            f64::NAN
        } else {
            self.m.iter().fold(0.0, |a, &b| if b > a { b } else { a })
        }
    }
}

/// The AVX2 maxima: `vmaxpd(d, m)` is `d > m ? d : m`, the scalar select, so the result is the
/// same; NaNs are collected in a separate unordered-compare mask (the velocity pass calls these
/// six times per row, 7 % of a step in the SSE2 build).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// Largest lane of two accumulators, or NaN if `nan` has a lane set.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn finish(m0: __m256d, m1: __m256d, nan: __m256d, tail: f64, tail_nan: bool) -> f64 {
        if tail_nan || _mm256_movemask_pd(nan) != 0 {
            return f64::NAN;
        }
        let mut l = [0.0f64; 4];
        _mm256_storeu_pd(l.as_mut_ptr(), _mm256_max_pd(m0, m1));
        l.iter().fold(tail, |a, &b| if b > a { b } else { a })
    }

    #[target_feature(enable = "avx2")]
    pub unsafe fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len();
        debug_assert_eq!(n, b.len());
        let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
        let (mut m0, mut m1, mut nan) = (
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
        );
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        let mut k = 0;
        while k + 8 <= n {
            let d0 = _mm256_and_pd(
                abs,
                _mm256_sub_pd(_mm256_loadu_pd(pa.add(k)), _mm256_loadu_pd(pb.add(k))),
            );
            let d1 = _mm256_and_pd(
                abs,
                _mm256_sub_pd(
                    _mm256_loadu_pd(pa.add(k + 4)),
                    _mm256_loadu_pd(pb.add(k + 4)),
                ),
            );
            m0 = _mm256_max_pd(d0, m0);
            m1 = _mm256_max_pd(d1, m1);
            nan = _mm256_or_pd(nan, _mm256_cmp_pd(d0, d1, _CMP_UNORD_Q));
            k += 8;
        }
        let (mut tail, mut tail_nan) = (0.0f64, false);
        for (x, y) in a[k..].iter().zip(&b[k..]) {
            let d = (x - y).abs();
            tail_nan |= d.is_nan();
            tail = if d > tail { d } else { tail };
        }
        finish(m0, m1, nan, tail, tail_nan)
    }

    #[target_feature(enable = "avx2")]
    pub unsafe fn max_abs(a: &[f64]) -> f64 {
        let n = a.len();
        let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
        let (mut m0, mut m1, mut nan) = (
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
        );
        let p = a.as_ptr();
        let mut k = 0;
        while k + 8 <= n {
            let d0 = _mm256_and_pd(abs, _mm256_loadu_pd(p.add(k)));
            let d1 = _mm256_and_pd(abs, _mm256_loadu_pd(p.add(k + 4)));
            m0 = _mm256_max_pd(d0, m0);
            m1 = _mm256_max_pd(d1, m1);
            nan = _mm256_or_pd(nan, _mm256_cmp_pd(d0, d1, _CMP_UNORD_Q));
            k += 8;
        }
        let (mut tail, mut tail_nan) = (0.0f64, false);
        for x in &a[k..] {
            tail_nan |= x.is_nan();
            tail = if x.abs() > tail { x.abs() } else { tail };
        }
        finish(m0, m1, nan, tail, tail_nan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_sizes_with_named_parameter() {
        let e = Grid::new(4, 16, 1.0, 4.0, (0.0, 0.0)).unwrap_err();
        assert!(
            e.to_string().contains("nx") && e.to_string().contains("[8, 16384]"),
            "{e}"
        );
        let e = Grid::new(16, 16, 1.0, 2.0, (0.0, 0.0)).unwrap_err();
        assert!(e.to_string().contains("ly"), "{e}");
        let e = Grid::new(16, 16, -1.0, 1.0, (0.0, 0.0)).unwrap_err();
        assert!(e.to_string().contains("lx"), "{e}");
    }

    #[test]
    fn max_helpers_match_naive_and_propagate_nan() {
        let a: Vec<f64> = (0..37).map(|k| ((k * 7919) % 23) as f64 - 11.0).collect();
        let b: Vec<f64> = (0..37).map(|k| ((k * 104729) % 17) as f64 * 0.5).collect();
        let naive = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert_eq!(max_abs_diff(&a, &b), naive);
        assert_eq!(max_abs(&a), a.iter().map(|x| x.abs()).fold(0.0, f64::max));
        // A NaN anywhere (vector lanes of either accumulator and the tail) gives NaN.
        for k in 0..a.len() {
            let mut c = a.clone();
            c[k] = f64::NAN;
            assert!(
                max_abs(&c).is_nan() && max_abs_diff(&c, &b).is_nan(),
                "NaN at {k}"
            );
            assert!(max_abs_diff(&b, &c).is_nan(), "NaN at {k}");
        }
        // Every length (the 8-wide body and each tail) against the naive fold, with and
        // without AVX2; and a NaN anywhere without AVX2.
        for n in 0..a.len() {
            let naive = a[..n]
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            let naive_abs = a[..n].iter().map(|x| x.abs()).fold(0.0, f64::max);
            assert_eq!(max_abs_diff(&a[..n], &b[..n]), naive, "n = {n}");
            assert_eq!(max_abs_diff_scalar(&a[..n], &b[..n]), naive, "n = {n}");
            assert_eq!(max_abs(&a[..n]), naive_abs);
            assert_eq!(max_abs_scalar(&a[..n]), naive_abs);
            let mut c = a.clone();
            c[n] = f64::NAN;
            assert!(max_abs_scalar(&c).is_nan() && max_abs_diff_scalar(&b, &c).is_nan());
        }
    }

    #[test]
    fn cell_centres_and_quadrature() {
        let g = Grid::new(16, 8, 2.0, 1.0, (-1.0, 0.0)).unwrap();
        assert!((g.x(0) - (-1.0 + 0.0625)).abs() < 1e-15);
        assert!((g.integrate(&g.sample(|_, _| 1.0)) - 2.0).abs() < 1e-12);
    }
}
