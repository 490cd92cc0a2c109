//! Real-input FFT of even length `n` through a complex FFT of length `n/2` (the Poisson
//! pipeline's x transforms, [`crate::poisson`]).
//!
//! The forward transform packs the `n` reals as `n/2` complex values, transforms them, and
//! untangles the spectrum with the twiddles `w_k = ½ e^{−2πik/n}`: with `Z_k` the packed
//! spectrum, `S = Z_k + Z̄_{n/2−k}` and `D = Z_k − Z̄_{n/2−k}` give `X_k` and `X_{n/2−k}`
//! (and the inverse runs the same relations backwards before an inverse complex FFT). This is
//! the algorithm of the `realfft` crate, and the scalar loops here do its floating-point
//! operations in its order, so the results are its bits (test
//! `matches_the_realfft_crate_bit_for_bit`).
//!
//! Why not `realfft` itself: its untangling loop is scalar complex arithmetic over a reversed
//! partner index, which the compiler does not vectorise, and it was 9.6 % of a 512 × 256 step
//! with single-precision transforms (`perf record` of `profile_step`). With AVX2
//! ([`crate::simd::available`]) the loops here run on 4 (f32) or 2 (f64) complex values per
//! vector, with the same operations per lane (no FMA), so the bits stay the same.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftNum, FftPlanner};

/// The real types the Poisson pipeline runs in: the conversions from and to the solver's `f64`,
/// and the untangling loops of the real FFT (AVX2 per type where the CPU has it).
pub(crate) trait Real: FftNum {
    fn of(v: f64) -> Self;
    fn to64(self) -> f64;
    /// Forward untangling of `out[1..m/2]` with `out[m−1..m/2]` (`m = out.len() − 1`).
    fn untangle(tw: &[Complex<Self>], out: &mut [Complex<Self>]);
    /// Inverse (pre-FFT) untangling, the same index pairs.
    fn tangle(tw: &[Complex<Self>], inp: &mut [Complex<Self>]);
}

/// The `Real` impl of one type: the conversions, and the untangling loops through the AVX2
/// functions `$avx_u`, `$avx_t` of [`avx2`] when the CPU has AVX2.
macro_rules! real_impl {
    ($t:ty, $avx_u:ident, $avx_t:ident) => {
        impl Real for $t {
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to64(self) -> f64 {
                self as f64
            }
            fn untangle(tw: &[Complex<$t>], out: &mut [Complex<$t>]) {
                #[cfg(target_arch = "x86_64")]
                if crate::simd::available() {
                    // SAFETY: the CPU has AVX2.
                    return unsafe { avx2::$avx_u(tw, out) };
                }
                untangle_pairs(tw, out, 1);
            }
            fn tangle(tw: &[Complex<$t>], inp: &mut [Complex<$t>]) {
                #[cfg(target_arch = "x86_64")]
                if crate::simd::available() {
                    // SAFETY: the CPU has AVX2.
                    return unsafe { avx2::$avx_t(tw, inp) };
                }
                tangle_pairs(tw, inp, 1);
            }
        }
    };
}

real_impl!(f64, untangle_f64, tangle_f64);
real_impl!(f32, untangle_f32, tangle_f32);

/// `−2πk/n` turned into `e^{iθ}` in f64 and rounded to `T` (as `realfft`).
fn twiddle<T: Real>(k: usize, n: usize) -> Complex<T> {
    let a = -2.0 * std::f64::consts::PI / n as f64 * k as f64;
    Complex::new(T::of(a.cos()), T::of(a.sin()))
}

/// Forward real FFT of length `n` (even): `n` reals in, `n/2 + 1` complex out.
pub(crate) struct RealForward<T: Real> {
    n: usize,
    fft: Arc<dyn Fft<T>>,
    /// `½ e^{−2πik/n}`, `k = 1..⌈n/4⌉`.
    tw: Vec<Complex<T>>,
}

/// Inverse real FFT of length `n` (even, unnormalised): `n/2 + 1` complex in, `n` reals out.
pub(crate) struct RealInverse<T: Real> {
    n: usize,
    fft: Arc<dyn Fft<T>>,
    /// `e^{+2πik/n}`, `k = 1..⌈n/4⌉`.
    tw: Vec<Complex<T>>,
}

/// Twiddles `k = 1..⌈n/4⌉` (the index pairs of the untangling, centre excluded).
fn twiddles<T: Real>(n: usize, f: impl Fn(Complex<T>) -> Complex<T>) -> Vec<Complex<T>> {
    (1..n.div_ceil(4)).map(|k| f(twiddle(k, n))).collect()
}

impl<T: Real> RealForward<T> {
    pub(crate) fn new(n: usize, planner: &mut FftPlanner<T>) -> Self {
        assert!(
            n >= 2 && n % 2 == 0,
            "real FFT length must be even, got {n}"
        );
        let half = T::of(0.5);
        RealForward {
            n,
            fft: planner.plan_fft_forward(n / 2),
            tw: twiddles(n, |w| w * half),
        }
    }

    /// Complex scratch values [`Self::process`] needs.
    pub(crate) fn scratch_len(&self) -> usize {
        self.fft.get_outofplace_scratch_len()
    }

    /// `out = FFT(input)` (`input` is used as scratch). Lengths: `input` `n`, `out` `n/2 + 1`,
    /// `scratch` at least [`Self::scratch_len`].
    pub(crate) fn process(
        &self,
        input: &mut [T],
        out: &mut [Complex<T>],
        scratch: &mut [Complex<T>],
    ) {
        let m = self.n / 2;
        assert!(input.len() == self.n && out.len() == m + 1);
        // SAFETY: Complex<T> is two T's (repr(C)); n even.
        let packed = unsafe { std::slice::from_raw_parts_mut(input.as_mut_ptr().cast(), m) };
        self.fft.process_outofplace_with_scratch(
            packed,
            &mut out[..m],
            &mut scratch[..self.scratch_len()],
        );
        let z0 = out[0];
        out[0] = Complex::new(z0.re + z0.im, T::zero());
        out[m] = Complex::new(z0.re - z0.im, T::zero());
        T::untangle(&self.tw, out);
        if m % 2 == 0 {
            out[m / 2].im = -out[m / 2].im;
        }
    }
}

impl<T: Real> RealInverse<T> {
    pub(crate) fn new(n: usize, planner: &mut FftPlanner<T>) -> Self {
        assert!(
            n >= 2 && n % 2 == 0,
            "real FFT length must be even, got {n}"
        );
        RealInverse {
            n,
            fft: planner.plan_fft_inverse(n / 2),
            tw: twiddles(n, |w| w.conj()),
        }
    }

    /// Complex scratch values [`Self::process`] needs.
    pub(crate) fn scratch_len(&self) -> usize {
        self.fft.get_outofplace_scratch_len()
    }

    /// `out = n · IFFT(input)` (`input` is used as scratch; the imaginary parts of its first and
    /// last values are taken as zero). Lengths as [`RealForward::process`], reversed.
    pub(crate) fn process(
        &self,
        input: &mut [Complex<T>],
        out: &mut [T],
        scratch: &mut [Complex<T>],
    ) {
        let m = self.n / 2;
        assert!(input.len() == m + 1 && out.len() == self.n);
        input[0].im = T::zero();
        input[m].im = T::zero();
        let (first, last) = (input[0], input[m]);
        let (s, d) = (first + last, first - last);
        input[0] = Complex::new(s.re - s.im, d.re - d.im);
        T::tangle(&self.tw, input);
        if m % 2 == 0 {
            let c = input[m / 2];
            input[m / 2] = (c + c).conj();
        }
        // SAFETY: as in RealForward::process.
        let packed = unsafe { std::slice::from_raw_parts_mut(out.as_mut_ptr().cast(), m) };
        self.fft.process_outofplace_with_scratch(
            &mut input[..m],
            packed,
            &mut scratch[..self.scratch_len()],
        );
    }
}

/// The forward untangling of the pairs `(k, m − k)` for `k ∈ [k0, m/2)` (`m = out.len() − 1`,
/// twiddle `tw[k − 1]`), in `realfft`'s operations and order.
#[inline(always)]
fn untangle_pairs<T: Real>(tw: &[Complex<T>], out: &mut [Complex<T>], k0: usize) {
    let m = out.len() - 1;
    let half = T::of(0.5);
    for k in k0..m.div_ceil(2) {
        let (a, b) = (out[k], out[m - k]);
        let (sum, diff) = (a + b, a - b);
        let w = tw[k - 1];
        let otr = sum.im * w.re + diff.re * w.im;
        let oti = sum.im * w.im - diff.re * w.re;
        let (hs, hd) = (half * sum.re, half * diff.im);
        out[k] = Complex::new(hs + otr, hd + oti);
        out[m - k] = Complex::new(hs - otr, oti - hd);
    }
}

/// The inverse untangling of the same pairs, in `realfft`'s operations and order.
#[inline(always)]
fn tangle_pairs<T: Real>(tw: &[Complex<T>], inp: &mut [Complex<T>], k0: usize) {
    let m = inp.len() - 1;
    for k in k0..m.div_ceil(2) {
        let (a, b) = (inp[k], inp[m - k]);
        let (sum, diff) = (a + b, a - b);
        let w = tw[k - 1];
        let otr = sum.im * w.re + diff.re * w.im;
        let oti = sum.im * w.im - diff.re * w.re;
        inp[k] = Complex::new(sum.re - otr, diff.im - oti);
        inp[m - k] = Complex::new(sum.re + otr, -oti - diff.im);
    }
}

/// The AVX2 untangling: lanes hold consecutive `k` (the partner block is loaded and stored
/// reversed), and every lane does the scalar loop's operations. The identities used are exact
/// in IEEE arithmetic: `x − (−y) = x + y` and `x + (−y) = x − y` (for `addsub`), and products
/// and sums are commutative.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{tangle_pairs, untangle_pairs};
    use rustfft::num_complex::Complex;
    use std::arch::x86_64::*;

    /// The pair loop shared by both directions, f32 (4 complex per vector): for each block of
    /// lanes `k..k+4` and partners `m−k..m−k−4` (loaded reversed), `S = a + b`, `D = a − b` and
    /// `O = [otr, oti] = [S.im·w.re + D.re·w.im, S.im·w.im − D.re·w.re]`; `finish(S, D, O)` gives
    /// the new values `(at k, at m − k)`. Returns the first `k` left for the scalar loop.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pairs_f32(
        tw: &[Complex<f32>],
        z: &mut [Complex<f32>],
        finish: impl Fn(__m256, __m256, __m256) -> (__m256, __m256),
    ) -> usize {
        let m = z.len() - 1;
        let end = m.div_ceil(2);
        assert!(tw.len() + 1 >= end);
        let p = z.as_mut_ptr() as *mut f32;
        let t = tw.as_ptr() as *const f32;
        let rev = |x: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(x), 0x1b));
        let sign = _mm256_set1_ps(-0.0);
        let mut k = 1;
        while k + 4 <= end {
            let a = _mm256_loadu_ps(p.add(2 * k));
            let b = rev(_mm256_loadu_ps(p.add(2 * (m - k - 3))));
            let (sum, diff) = (_mm256_add_ps(a, b), _mm256_sub_ps(a, b));
            let w = _mm256_loadu_ps(t.add(2 * (k - 1)));
            let ws = _mm256_permute_ps(w, 0b1011_0001); // [w.im, w.re]
            let pp = _mm256_mul_ps(_mm256_movehdup_ps(sum), w); // [s.im·w.re, s.im·w.im]
            let q = _mm256_mul_ps(_mm256_moveldup_ps(diff), ws); // [d.re·w.im, d.re·w.re]
            let o = _mm256_addsub_ps(pp, _mm256_xor_ps(q, sign)); // [otr, oti]
            let (lo, hi) = finish(sum, diff, o);
            _mm256_storeu_ps(p.add(2 * k), lo);
            _mm256_storeu_ps(p.add(2 * (m - k - 3)), rev(hi));
            k += 4;
        }
        k
    }

    /// [`pairs_f32`] in f64 (2 complex per vector).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pairs_f64(
        tw: &[Complex<f64>],
        z: &mut [Complex<f64>],
        finish: impl Fn(__m256d, __m256d, __m256d) -> (__m256d, __m256d),
    ) -> usize {
        let m = z.len() - 1;
        let end = m.div_ceil(2);
        assert!(tw.len() + 1 >= end);
        let p = z.as_mut_ptr() as *mut f64;
        let t = tw.as_ptr() as *const f64;
        let rev = |x: __m256d| _mm256_permute2f128_pd(x, x, 1);
        let sign = _mm256_set1_pd(-0.0);
        let mut k = 1;
        while k + 2 <= end {
            let a = _mm256_loadu_pd(p.add(2 * k));
            let b = rev(_mm256_loadu_pd(p.add(2 * (m - k - 1))));
            let (sum, diff) = (_mm256_add_pd(a, b), _mm256_sub_pd(a, b));
            let w = _mm256_loadu_pd(t.add(2 * (k - 1)));
            let ws = _mm256_permute_pd(w, 0b0101);
            let pp = _mm256_mul_pd(_mm256_permute_pd(sum, 0b1111), w);
            let q = _mm256_mul_pd(_mm256_movedup_pd(diff), ws);
            let o = _mm256_addsub_pd(pp, _mm256_xor_pd(q, sign));
            let (lo, hi) = finish(sum, diff, o);
            _mm256_storeu_pd(p.add(2 * k), lo);
            _mm256_storeu_pd(p.add(2 * (m - k - 1)), rev(hi));
            k += 2;
        }
        k
    }

    /// Forward, f32: `[hs + otr, hd + oti]` and `[hs − otr, oti − hd]` with `[hs, hd] = ½[S.re, D.im]`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn untangle_f32(tw: &[Complex<f32>], out: &mut [Complex<f32>]) {
        let half = _mm256_set1_ps(0.5);
        let k = pairs_f32(tw, out, |sum, diff, o| {
            let h = _mm256_mul_ps(half, _mm256_blend_ps(sum, diff, 0b1010_1010)); // [hs, hd]
            let hi = _mm256_sub_ps(
                _mm256_blend_ps(h, o, 0b1010_1010),
                _mm256_blend_ps(o, h, 0b1010_1010),
            );
            (_mm256_add_ps(h, o), hi)
        });
        untangle_pairs(tw, out, k);
    }

    /// Inverse, f32: `[S.re − otr, D.im − oti]` and `[S.re + otr, (−oti) − D.im]`, the latter as
    /// `addsub([S.re, −oti], −[otr, D.im])`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn tangle_f32(tw: &[Complex<f32>], inp: &mut [Complex<f32>]) {
        let sign = _mm256_set1_ps(-0.0);
        let k = pairs_f32(tw, inp, |sum, diff, o| {
            let sd = _mm256_blend_ps(sum, diff, 0b1010_1010); // [s.re, d.im]
            let x = _mm256_blend_ps(sd, _mm256_xor_ps(o, sign), 0b1010_1010);
            let y = _mm256_blend_ps(o, sd, 0b1010_1010);
            (
                _mm256_sub_ps(sd, o),
                _mm256_addsub_ps(x, _mm256_xor_ps(y, sign)),
            )
        });
        tangle_pairs(tw, inp, k);
    }

    /// Forward, f64 (as [`untangle_f32`]).
    #[target_feature(enable = "avx2")]
    pub unsafe fn untangle_f64(tw: &[Complex<f64>], out: &mut [Complex<f64>]) {
        let half = _mm256_set1_pd(0.5);
        let k = pairs_f64(tw, out, |sum, diff, o| {
            let h = _mm256_mul_pd(half, _mm256_blend_pd(sum, diff, 0b1010));
            let hi = _mm256_sub_pd(_mm256_blend_pd(h, o, 0b1010), _mm256_blend_pd(o, h, 0b1010));
            (_mm256_add_pd(h, o), hi)
        });
        untangle_pairs(tw, out, k);
    }

    /// Inverse, f64 (as [`tangle_f32`]).
    #[target_feature(enable = "avx2")]
    pub unsafe fn tangle_f64(tw: &[Complex<f64>], inp: &mut [Complex<f64>]) {
        let sign = _mm256_set1_pd(-0.0);
        let k = pairs_f64(tw, inp, |sum, diff, o| {
            let sd = _mm256_blend_pd(sum, diff, 0b1010);
            let x = _mm256_blend_pd(sd, _mm256_xor_pd(o, sign), 0b1010);
            let y = _mm256_blend_pd(o, sd, 0b1010);
            (
                _mm256_sub_pd(sd, o),
                _mm256_addsub_pd(x, _mm256_xor_pd(y, sign)),
            )
        });
        tangle_pairs(tw, inp, k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;
    use realfft::RealFftPlanner;

    /// Forward and inverse against the `realfft` crate, to the bit, for lengths whose half is
    /// even and odd, with and without AVX2 (the scalar loops are the reference).
    fn check<T: Real>(tol_bits: bool) {
        for n in [2usize, 4, 6, 10, 16, 18, 30, 64, 130, 1024] {
            let mut seed = n as u64 + 3;
            let x: Vec<T> = (0..n).map(|_| T::of(lcg(&mut seed) - 0.5)).collect();
            let mut planner = FftPlanner::<T>::new();
            let (fw, iv) = (
                RealForward::new(n, &mut planner),
                RealInverse::new(n, &mut planner),
            );
            let mut rp = RealFftPlanner::<T>::new();
            let (rf, ri) = (rp.plan_fft_forward(n), rp.plan_fft_inverse(n));
            let zero = Complex::new(T::zero(), T::zero());
            let mut scratch = vec![
                zero;
                fw.scratch_len()
                    .max(iv.scratch_len())
                    .max(rf.get_scratch_len())
                    .max(ri.get_scratch_len())
            ];
            let (mut a, mut b) = (vec![zero; n / 2 + 1], vec![zero; n / 2 + 1]);
            fw.process(&mut x.clone(), &mut a, &mut scratch);
            rf.process_with_scratch(&mut x.clone(), &mut b, &mut scratch)
                .unwrap();
            let same = |p: &[Complex<T>], q: &[Complex<T>]| {
                p.iter().zip(q).all(|(u, v)| {
                    u.re.to64().to_bits() == v.re.to64().to_bits()
                        && u.im.to64().to_bits() == v.im.to64().to_bits()
                })
            };
            assert!(!tol_bits || same(&a, &b), "forward n = {n}");
            let (mut ya, mut yb) = (vec![T::zero(); n], vec![T::zero(); n]);
            iv.process(&mut a.clone(), &mut ya, &mut scratch);
            ri.process_with_scratch(&mut b.clone(), &mut yb, &mut scratch)
                .unwrap();
            assert!(
                ya.iter()
                    .zip(&yb)
                    .all(|(u, v)| u.to64().to_bits() == v.to64().to_bits()),
                "inverse n = {n}"
            );
            // And it is the transform: n · x back.
            for (y, x0) in ya.iter().zip(&x) {
                assert!(
                    (y.to64() / n as f64 - x0.to64()).abs() < 1e-5,
                    "round trip n = {n}"
                );
            }
        }
    }

    #[test]
    fn matches_the_realfft_crate_bit_for_bit() {
        check::<f64>(true);
        check::<f32>(true);
    }

    /// The AVX2 loops against the scalar loops directly (rough data, every tail length).
    #[test]
    fn avx2_untangling_is_the_scalar_untangling() {
        if !crate::simd::available() {
            eprintln!("no AVX2 here: nothing to compare");
            return;
        }
        fn one<T: Real>() {
            for m in 1..40usize {
                let n = 2 * m;
                let mut seed = m as u64;
                let z: Vec<Complex<T>> = (0..=m)
                    .map(|_| Complex::new(T::of(lcg(&mut seed) - 0.5), T::of(lcg(&mut seed) - 0.5)))
                    .collect();
                let fw = RealForward::<T>::new(n, &mut FftPlanner::new());
                let iv = RealInverse::<T>::new(n, &mut FftPlanner::new());
                for tw in [&fw.tw, &iv.tw] {
                    for forward in [true, false] {
                        let (mut a, mut b) = (z.clone(), z.clone());
                        if forward {
                            T::untangle(tw, &mut a);
                            untangle_pairs(tw, &mut b, 1);
                        } else {
                            T::tangle(tw, &mut a);
                            tangle_pairs(tw, &mut b, 1);
                        }
                        let same = a.iter().zip(&b).all(|(u, v)| {
                            u.re.to64().to_bits() == v.re.to64().to_bits()
                                && u.im.to64().to_bits() == v.im.to64().to_bits()
                        });
                        assert!(same, "m = {m}, forward = {forward}");
                    }
                }
            }
        }
        one::<f64>();
        one::<f32>();
    }
}
