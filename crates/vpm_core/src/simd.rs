//! Run-time choice of the AVX2 code paths: the particle loop of [`crate::advect`], the maxima of
//! [`crate::grid`] (the velocity pass's ‖∇u‖∞ and max|u|) and the untangling loops of the real
//! FFT in the Poisson solve. The wheel is built for baseline x86-64; these paths are compiled
//! with `#[target_feature(enable = "avx2")]` and taken only when the CPU has AVX2. They do the
//! same floating-point operations in the same order as the baseline code (no FMA), so the
//! results are the same bits (each has a test that compares the two).

/// True when the CPU has AVX2 (x86-64 only) and `USR_RS_SIMD=0` is not set (for A/B runs).
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *ON.get_or_init(|| {
            std::arch::is_x86_feature_detected!("avx2")
                && std::env::var("USR_RS_SIMD").map_or(true, |v| v != "0")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
