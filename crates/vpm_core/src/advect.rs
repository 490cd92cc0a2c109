//! Advection by remeshed vortex particles (Algorithm 1, step 5, the `−∇·(u_λ ω_λ)` part of
//! eq. 56a).
//!
//! One particle is created on every node where `|ω| > cut` (`cut = threshold · max|ω|`, chosen
//! by the solver), carrying the node's vorticity. Vorticity on the other nodes is left in place
//! (not advected, not discarded), so the threshold costs accuracy only in the far field and
//! never circulation. Each particle is moved by the RK2 midpoint rule
//! in the frozen velocity field of this step,
//! `x* = x + ½Δt u(x)`, `x' = x + Δt u(x*)`, with `u(x*)` interpolated by M4′, and its
//! vorticity is remeshed onto the grid by M4′. The three stages are fused per particle: no
//! particle arrays exist (the AVX2 loop of `simd` keeps a batch of 32 on the stack).
//!
//! Open (free-space) boundaries: the interpolation stencil is clamped to the edge nodes
//! (constant extrapolation of the velocity, which is smooth there), and remeshing weights that
//! fall outside the grid are dropped — vorticity leaving the domain is lost. This is harmless
//! because the solver tapers ω to zero over the last cells ([`crate::taper`]) before it can reach
//! the edge. Periodic boundaries wrap both stencils.
//!
//! Parallel remeshing: rows are cut into strips of `H ≥ 3 + 2D` rows (`D` the largest particle
//! displacement in cells); even strips are processed concurrently, then odd strips. A strip's
//! writes cover its rows extended by `1 + D` below and `2 + D` above, so two strips of the same
//! colour never write the same node. When the bound cannot be met the loop runs serially. The
//! strips carry equal work, not equal rows ([`balanced_strips`]): a wake in a band of rows (a
//! swimmer's, a vortex street's) is split between the threads instead of landing in one strip.

use crate::grid::Grid;
use crate::par::{self, SharedMut};
use crate::poisson::Boundary;
use crate::remesh::stencil;

#[inline(always)]
fn map_index(k: isize, n: usize, periodic: bool) -> Option<usize> {
    if k >= 0 && (k as usize) < n {
        Some(k as usize)
    } else if periodic {
        Some(k.rem_euclid(n as isize) as usize)
    } else {
        None
    }
}

#[inline(always)]
fn clamp_index(k: isize, n: usize, periodic: bool) -> usize {
    if periodic {
        k.rem_euclid(n as isize) as usize
    } else {
        k.clamp(0, n as isize - 1) as usize
    }
}

/// M4′ interpolation of two fields at grid coordinates `(gx, gy)` (node `(i, j)` at `(i, j)`).
///
/// The summation order is the one a 4-lane vector unit does without shuffles (and the AVX2
/// loop of `simd` does it bit for bit): first each stencil column `l` down the rows,
/// `c_l = ((wy₀ f₀ₗ + wy₁ f₁ₗ) + wy₂ f₂ₗ) + wy₃ f₃ₗ`, then across the columns in pairs,
/// `(c₀ wx₀ + c₁ wx₁) + (c₂ wx₂ + c₃ wx₃)`.
#[inline(always)]
pub fn interpolate2(
    nx: usize,
    ny: usize,
    periodic: bool,
    f: &[f64],
    g: &[f64],
    gx: f64,
    gy: f64,
) -> (f64, f64) {
    let (i0, wx) = stencil(gx);
    let (j0, wy) = stencil(gy);
    let (mut cf, mut cg) = ([0.0f64; 4], [0.0f64; 4]);
    if i0 >= 0 && j0 >= 0 && (i0 as usize) + 3 < nx && (j0 as usize) + 3 < ny {
        let base = j0 as usize * nx + i0 as usize;
        for l in 0..4 {
            let at = |m: usize| base + m * nx + l;
            cf[l] = ((wy[0] * f[at(0)] + wy[1] * f[at(1)]) + wy[2] * f[at(2)]) + wy[3] * f[at(3)];
            cg[l] = ((wy[0] * g[at(0)] + wy[1] * g[at(1)]) + wy[2] * g[at(2)]) + wy[3] * g[at(3)];
        }
    } else {
        let js = [0, 1, 2, 3].map(|m| clamp_index(j0 + m as isize, ny, periodic));
        for l in 0..4 {
            let i = clamp_index(i0 + l as isize, nx, periodic);
            let at = |m: usize| js[m] * nx + i;
            cf[l] = ((wy[0] * f[at(0)] + wy[1] * f[at(1)]) + wy[2] * f[at(2)]) + wy[3] * f[at(3)];
            cg[l] = ((wy[0] * g[at(0)] + wy[1] * g[at(1)]) + wy[2] * g[at(2)]) + wy[3] * g[at(3)];
        }
    }
    let across = |c: [f64; 4]| (c[0] * wx[0] + c[1] * wx[1]) + (c[2] * wx[2] + c[3] * wx[3]);
    (across(cf), across(cg))
}

/// M4′ remeshing of one particle of strength `q` at grid coordinates `(gx, gy)` into `out`.
///
/// # Safety
/// `out` must point to `nx * ny` values, and no other thread may write the 4 × 4 nodes around
/// `(gx, gy)` concurrently.
#[inline(always)]
unsafe fn scatter(out: *mut f64, nx: usize, ny: usize, periodic: bool, q: f64, gx: f64, gy: f64) {
    let (i0, wx) = stencil(gx);
    let (j0, wy) = stencil(gy);
    if i0 >= 0 && j0 >= 0 && (i0 as usize) + 3 < nx && (j0 as usize) + 3 < ny {
        scatter_inside(out, nx, q, i0 as usize, j0 as usize, &wx, &wy);
    } else {
        for (m, wym) in wy.iter().enumerate() {
            let Some(j) = map_index(j0 + m as isize, ny, periodic) else {
                continue;
            };
            for (l, wxl) in wx.iter().enumerate() {
                let Some(i) = map_index(i0 + l as isize, nx, periodic) else {
                    continue;
                };
                *out.add(j * nx + i) += q * wym * wxl;
            }
        }
    }
}

/// [`scatter`] of a stencil inside the grid, first node `(i0, j0)`, weights `wx`, `wy`.
///
/// # Safety
/// As [`scatter`], and the 4 × 4 nodes from `(i0, j0)` must lie inside the grid.
#[inline(always)]
unsafe fn scatter_inside(
    out: *mut f64,
    nx: usize,
    q: f64,
    i0: usize,
    j0: usize,
    wx: &[f64; 4],
    wy: &[f64; 4],
) {
    for (m, wym) in wy.iter().enumerate() {
        let qm = q * wym;
        let row = out.add((j0 + m) * nx + i0);
        for (l, wxl) in wx.iter().enumerate() {
            *row.add(l) += qm * wxl;
        }
    }
}

/// Remesh arbitrary particles (positions in metres, strengths = vorticity per node) onto `out`
/// (added to it). Serial; used by tests and diagnostics.
pub fn remesh_particles(
    grid: &Grid,
    boundary: Boundary,
    xs: &[f64],
    ys: &[f64],
    q: &[f64],
    out: &mut [f64],
) {
    let periodic = boundary == Boundary::Periodic;
    for ((&x, &y), &qk) in xs.iter().zip(ys).zip(q) {
        let gx = (x - grid.x0) / grid.h - 0.5;
        let gy = (y - grid.y0) / grid.h - 0.5;
        // SAFETY: single-threaded, `out` has nx*ny values (asserted).
        assert_eq!(out.len(), grid.len());
        unsafe { scatter(out.as_mut_ptr(), grid.nx, grid.ny, periodic, qk, gx, gy) };
    }
}

/// M4′ interpolation of `f` at the point `(x, y)` in metres.
pub fn interpolate(grid: &Grid, boundary: Boundary, f: &[f64], x: f64, y: f64) -> f64 {
    let gx = (x - grid.x0) / grid.h - 0.5;
    let gy = (y - grid.y0) / grid.h - 0.5;
    interpolate2(
        grid.nx,
        grid.ny,
        boundary == Boundary::Periodic,
        f,
        f,
        gx,
        gy,
    )
    .0
}

/// Largest number of remeshing strips ([`balanced_strips`]).
pub const MAX_STRIPS: usize = 64;

/// Cost of a node that carries a particle relative to one that does not (the particle's RK2
/// interpolation and 4 × 4 scatter against one addition), for [`balanced_strips`].
pub const PARTICLE_COST: usize = 24;

/// Columns between the samples of [`balanced_strips`]' particle count.
pub const SAMPLE_STRIDE: usize = 8;

/// Most row groups [`balanced_strips`] samples (its work table lives on the stack).
pub const MAX_GROUPS: usize = 4096;

/// Cuts rows `0..ny` into at most `target` (≤ [`MAX_STRIPS`]) strips of at least `h_min` rows
/// with about equal work, `bounds[k]..bounds[k + 1]` for `k < n`; returns `n`. The work of a row
/// is `nx` plus [`PARTICLE_COST`] per particle. The balance needs an estimate, not the count: the
/// particles are counted on every [`SAMPLE_STRIDE`]-th column of the first row of each group of
/// `g ≥ 4` rows (`g` so that at most [`MAX_GROUPS`] groups), and that row stands for its group.
/// Allocation-free; reads about 1/g of the field.
pub fn balanced_strips(
    omega: &[f64],
    nx: usize,
    ny: usize,
    cut: f64,
    h_min: usize,
    target: usize,
    bounds: &mut [usize; MAX_STRIPS + 1],
) -> usize {
    let n_max = target.min(MAX_STRIPS).min(ny / h_min.max(1)).max(1);
    bounds[0] = 0;
    if n_max == 1 {
        bounds[1] = ny;
        return 1;
    }
    let group = ny.div_ceil(MAX_GROUPS).max(4);
    let mut work = [0usize; MAX_GROUPS];
    let mut total = 0;
    for (g, w) in work.iter_mut().enumerate().take(ny.div_ceil(group)) {
        let row = &omega[g * group * nx..(g * group + 1) * nx];
        let active: usize = row
            .chunks(SAMPLE_STRIDE)
            .map(|c| usize::from(c[0].abs() > cut))
            .sum();
        *w = nx + PARTICLE_COST * SAMPLE_STRIDE * active;
        total += *w * group.min(ny - g * group);
    }
    let (mut n, mut acc, mut start) = (0, 0usize, 0);
    for j in 0..ny {
        acc += work[j / group];
        let rows = j + 1 - start;
        // Cut once this strip has its share of the work and its minimum height, leaving at
        // least h_min rows for the strips after it.
        if n + 1 < n_max && rows >= h_min && acc * n_max >= total * (n + 1) && ny - (j + 1) >= h_min
        {
            n += 1;
            bounds[n] = j + 1;
            start = j + 1;
        }
    }
    n += 1;
    bounds[n] = ny;
    n
}

/// One advection step: particles from nodes with `|ω| > cut`, RK2 midpoint in `(u, v)`, M4′
/// remeshing into `out` (overwritten). `umax` bounds `|u|, |v|` on the grid. Returns the number
/// of particles.
#[allow(clippy::too_many_arguments)]
pub fn advect_remesh(
    grid: &Grid,
    boundary: Boundary,
    omega: &[f64],
    u: &[f64],
    v: &[f64],
    umax: f64,
    dt: f64,
    cut: f64,
    out: &mut [f64],
) {
    let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
    assert!(
        omega.len() == nx * ny && u.len() == nx * ny && v.len() == nx * ny && out.len() == nx * ny
    );
    let periodic = boundary == Boundary::Periodic;
    // The target starts as the vorticity too weak to carry a particle, left in place (not
    // advected), so the threshold never changes the circulation; the particles add to it.
    let chunk = nx * ny.div_ceil(8).max(1);
    par::for_chunks(out, chunk, |k, c| {
        for (o, &q) in c.iter_mut().zip(&omega[k * chunk..]) {
            *o = if q.abs() <= cut { q } else { 0.0 };
        }
    });
    let s = dt / h;
    // M4′ weights sum to 1 but may be negative: |u(x*)| ≤ (Σ|W|)² max|u| < 1.3 max|u| (1.5 kept).
    let d = (1.5 * s * umax).ceil() as usize + 1;
    let threads = par::threads();
    let h_min = 3 + 2 * d;
    let mut bounds = [0usize; MAX_STRIPS + 1];
    let nstrips = if threads == 1 {
        bounds[1] = ny;
        1
    } else {
        balanced_strips(omega, nx, ny, cut, h_min, 4 * threads, &mut bounds)
    };
    let outp = SharedMut(out.as_mut_ptr());
    let simd = simd::available();
    let particles = Particles {
        grid,
        periodic,
        omega,
        u,
        v,
        s,
        cut,
    };
    let run_strip = |k: usize| {
        let rows = bounds[k]..bounds[k + 1];
        // SAFETY: see the module docs — same-colour strips write disjoint rows, and `out` has
        // nx*ny values; `simd` only when the CPU has AVX2.
        unsafe { particle_rows(&particles, rows, outp.get(), simd) }
    };
    if nstrips < 4 || threads == 1 {
        (0..nstrips).for_each(run_strip);
    } else {
        // Even strips, then odd strips; with periodic wrap an odd count leaves the last strip
        // adjacent to strip 0, so it runs alone at the end.
        let paired = if periodic && nstrips % 2 == 1 {
            nstrips - 1
        } else {
            nstrips
        };
        par::for_range(paired.div_ceil(2), |k| run_strip(2 * k));
        par::for_range(paired / 2, |k| run_strip(2 * k + 1));
        if paired < nstrips {
            run_strip(nstrips - 1);
        }
    }
}

/// What the particle loop reads: the grid, the boundary, ω and the velocity, `s = Δt/h` and the
/// particle threshold.
struct Particles<'a> {
    grid: &'a Grid,
    periodic: bool,
    omega: &'a [f64],
    u: &'a [f64],
    v: &'a [f64],
    s: f64,
    cut: f64,
}

/// The fused particle loop over grid rows `rows`: a particle from every node with `|ω| > cut`,
/// RK2 midpoint in `(u, v)` (`s = Δt/h`), M4′ remeshing into `out`. With `simd` the loop of
/// [`simd`] runs instead: batched, with an AVX2 interpolation for the stencils inside the grid;
/// the same bits as the scalar [`interpolate2`] and [`scatter`] (same operations in the same
/// order, no FMA).
///
/// # Safety
/// `out` must point to `nx * ny` values that no other thread writes within the rows
/// `rows.start − 1 − D ..= rows.end + 1 + D` (`D` the largest displacement in cells); `simd` only
/// if [`simd::available`].
unsafe fn particle_rows(p: &Particles, rows: std::ops::Range<usize>, out: *mut f64, simd: bool) {
    #[cfg(target_arch = "x86_64")]
    if simd {
        return simd::particle_rows_avx2(p, rows, out);
    }
    let _ = simd;
    let (omega, u, v, s, cut, periodic) = (p.omega, p.u, p.v, p.s, p.cut, p.periodic);
    let (nx, ny) = (p.grid.nx, p.grid.ny);
    for j in rows {
        for i in 0..nx {
            let n = j * nx + i;
            let q = omega[n];
            if q.abs() <= cut {
                continue; // left in place by the initialisation of the target
            }
            let gx = i as f64 + 0.5 * s * u[n];
            let gy = j as f64 + 0.5 * s * v[n];
            let (um, vm) = interpolate2(nx, ny, periodic, u, v, gx, gy);
            scatter(
                out,
                nx,
                ny,
                periodic,
                q,
                i as f64 + s * um,
                j as f64 + s * vm,
            );
        }
    }
}

/// The AVX2 particle loop, chosen at run time ([`available`]) so that the wheel stays baseline
/// x86-64. Bit-identical to the scalar loop: the interpolation keeps the scalar summation order
/// by putting the four stencil rows in the four lanes (a 4 × 4 transpose), so each lane sums its
/// row left to right and the rows are added in order afterwards; the remeshing is the scalar
/// [`scatter`], in the scalar order. What makes it faster is the batching: a particle's chain
/// (stencil → interpolation → new position → stencil) is longer than the CPU's reorder window,
/// so the scalar loop hardly overlaps consecutive particles; interpolating a batch first and
/// remeshing it afterwards lets them overlap. The stencils of `x` and `y` are computed in the two
/// lanes of one vector (`floor` by `roundpd` instead of the truncate-and-compare of the baseline
/// [`stencil`]), and [`interpolate2`]'s order needs no transposes. Measured (`profile_step 512
/// 256 300`, one thread, f32 Poisson, interleaved rounds): advect + remesh 2.12 → 1.61 ms
/// (batching) → 1.03 ms (vector stencils and the shuffle-free interpolation order). A vector
/// remeshing
/// (four nodes per store) gained nothing: consecutive particles' stencils overlap by three nodes,
/// and the misaligned overlapping stores defeat store-to-load forwarding.
mod simd {
    pub use crate::simd::available;

    #[cfg(target_arch = "x86_64")]
    pub use x86::particle_rows_avx2;

    #[cfg(target_arch = "x86_64")]
    mod x86 {
        use super::super::{interpolate2, scatter, scatter_inside, Particles};
        use std::arch::x86_64::*;

        /// The stencils of `gx` and `gy` at once ([`crate::remesh::stencil`]'s operations in
        /// the two lanes of a vector, so the same bits): the first nodes `(i0, j0)` and the
        /// weights `wx`, `wy`. Only for points whose stencil lies inside the grid (`floor`
        /// equals the scalar truncation there); the caller checks that with `i0`, `j0`.
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn stencils(gx: f64, gy: f64) -> (isize, isize, [f64; 4], [f64; 4]) {
            let g = _mm_set_pd(gy, gx);
            let f = _mm_floor_pd(g);
            let t = _mm_sub_pd(g, f);
            let one = _mm_set1_pd(1.0);
            let (c05, c15, c25) = (_mm_set1_pd(0.5), _mm_set1_pd(1.5), _mm_set1_pd(2.5));
            let neg = |x: __m128d| _mm_xor_pd(x, _mm_set1_pd(-0.0));
            let s = _mm_sub_pd(one, t);
            // ½(1−t)²(−t), 1 − 5t²/2 + 3t³/2, the same of 1 − t, ½t²(t − 1): left to right.
            let w0 = _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(c05, s), s), neg(t));
            let w1 = _mm_add_pd(
                _mm_sub_pd(one, _mm_mul_pd(_mm_mul_pd(c25, t), t)),
                _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(c15, t), t), t),
            );
            let w2 = _mm_add_pd(
                _mm_sub_pd(one, _mm_mul_pd(_mm_mul_pd(c25, s), s)),
                _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(c15, s), s), s),
            );
            let w3 = _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(c05, t), t), neg(s));
            let (mut wx, mut wy) = ([0.0f64; 4], [0.0f64; 4]);
            _mm_storeu_pd(wx.as_mut_ptr(), _mm_unpacklo_pd(w0, w1));
            _mm_storeu_pd(wx.as_mut_ptr().add(2), _mm_unpacklo_pd(w2, w3));
            _mm_storeu_pd(wy.as_mut_ptr(), _mm_unpackhi_pd(w0, w1));
            _mm_storeu_pd(wy.as_mut_ptr().add(2), _mm_unpackhi_pd(w2, w3));
            let i0 = _mm_cvtsd_f64(f) as isize - 1;
            let j0 = _mm_cvtsd_f64(_mm_unpackhi_pd(f, f)) as isize - 1;
            (i0, j0, wx, wy)
        }

        /// [`interpolate2`] of two fields over the 4 × 4 block at `base` (row stride `nx`), in
        /// its order: the stencil rows as 4-lane vectors weighted down the rows, then the
        /// columns summed in pairs (one horizontal add gives both fields' pairs).
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn interp_block(
            f: *const f64,
            g: *const f64,
            base: usize,
            nx: usize,
            wx: &[f64; 4],
            wy: &[f64; 4],
        ) -> (f64, f64) {
            let (w0, w1) = (_mm256_set1_pd(wy[0]), _mm256_set1_pd(wy[1]));
            let (w2, w3) = (_mm256_set1_pd(wy[2]), _mm256_set1_pd(wy[3]));
            let wxv = _mm256_loadu_pd(wx.as_ptr());
            let column = |p: *const f64| {
                // c_l = ((wy0·f0l + wy1·f1l) + wy2·f2l) + wy3·f3l, lane l.
                let r = |m: usize| _mm256_loadu_pd(p.add(base + m * nx));
                let mut c = _mm256_add_pd(_mm256_mul_pd(w0, r(0)), _mm256_mul_pd(w1, r(1)));
                c = _mm256_add_pd(c, _mm256_mul_pd(w2, r(2)));
                c = _mm256_add_pd(c, _mm256_mul_pd(w3, r(3)));
                _mm256_mul_pd(c, wxv)
            };
            // [f0+f1, g0+g1, f2+f3, g2+g3], then (f0+f1)+(f2+f3) and (g0+g1)+(g2+g3).
            let pairs = _mm256_hadd_pd(column(f), column(g));
            let sum = _mm_add_pd(
                _mm256_castpd256_pd128(pairs),
                _mm256_extractf128_pd(pairs, 1),
            );
            (_mm_cvtsd_f64(sum), _mm_cvtsd_f64(_mm_unpackhi_pd(sum, sum)))
        }

        /// [`super::super::particle_rows`] with the AVX2 kernels for stencils inside the grid.
        ///
        /// # Safety
        /// As `particle_rows`, and the CPU must have AVX2.
        #[target_feature(enable = "avx2")]
        pub unsafe fn particle_rows_avx2(
            p: &Particles,
            rows: std::ops::Range<usize>,
            out: *mut f64,
        ) {
            let (omega, u, v, s, cut, periodic) = (p.omega, p.u, p.v, p.s, p.cut, p.periodic);
            let (nx, ny) = (p.grid.nx, p.grid.ny);
            assert!(omega.len() == nx * ny && u.len() == nx * ny && v.len() == nx * ny);
            let inside = |i0: isize, j0: isize| {
                i0 >= 0 && j0 >= 0 && (i0 as usize) + 3 < nx && (j0 as usize) + 3 < ny
            };
            // Two stages per batch of particles: the interpolations (independent of each
            // other, so the CPU overlaps their long dependency chains), then the remeshing in
            // the scalar order.
            const B: usize = 32;
            let (mut bq, mut bx, mut by) = ([0.0f64; B], [0.0f64; B], [0.0f64; B]);
            let mut nb = 0;
            let flush = |nb: usize, bq: &[f64; B], bx: &[f64; B], by: &[f64; B]| {
                for k in 0..nb {
                    let (i0, j0, wx, wy) = stencils(bx[k], by[k]);
                    if inside(i0, j0) {
                        scatter_inside(out, nx, bq[k], i0 as usize, j0 as usize, &wx, &wy);
                    } else {
                        scatter(out, nx, ny, periodic, bq[k], bx[k], by[k]);
                    }
                }
            };
            for j in rows {
                for i in 0..nx {
                    let n = j * nx + i;
                    let q = omega[n];
                    if q.abs() <= cut {
                        continue;
                    }
                    let gx = i as f64 + 0.5 * s * u[n];
                    let gy = j as f64 + 0.5 * s * v[n];
                    let (i0, j0, wx, wy) = stencils(gx, gy);
                    let (um, vm) = if inside(i0, j0) {
                        let base = j0 as usize * nx + i0 as usize;
                        interp_block(u.as_ptr(), v.as_ptr(), base, nx, &wx, &wy)
                    } else {
                        interpolate2(nx, ny, periodic, u, v, gx, gy)
                    };
                    bq[nb] = q;
                    bx[nb] = i as f64 + s * um;
                    by[nb] = j as f64 + s * vm;
                    nb += 1;
                    if nb == B {
                        flush(nb, &bq, &bx, &by);
                        nb = 0;
                    }
                }
            }
            flush(nb, &bq, &bx, &by);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;

    /// The AVX2 particle loop gives the scalar loop's bits: rough fields, displacements of up to
    /// ~3 cells (stencils that leave the grid take the scalar path), both boundaries.
    #[test]
    fn simd_particle_loop_is_bit_identical_to_scalar() {
        if !simd::available() {
            eprintln!("no AVX2 here: nothing to compare");
            return;
        }
        for bc in [Boundary::FreeSpace, Boundary::Periodic] {
            let g = Grid::new(96, 80, 1.2, 1.0, (0.0, 0.0)).unwrap();
            let mut seed = 5u64;
            let w: Vec<f64> = (0..g.len()).map(|_| lcg(&mut seed) - 0.5).collect();
            let u: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
            let v: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
            let s = 3.0; // Δt/h: |displacement| up to 3 cells
            let run = |simd: bool| {
                let mut out = g.zeros();
                let p = Particles {
                    grid: &g,
                    periodic: bc == Boundary::Periodic,
                    omega: &w,
                    u: &u,
                    v: &v,
                    s,
                    cut: 0.1,
                };
                // SAFETY: one thread, all rows; `simd` only when available (checked above).
                unsafe { particle_rows(&p, 0..g.ny, out.as_mut_ptr(), simd) };
                out
            };
            let (a, b) = (run(false), run(true));
            assert!(a.iter().any(|x| *x != 0.0));
            let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(
                same,
                "{bc:?}: max diff {}",
                crate::grid::max_abs_diff(&a, &b)
            );
        }
    }

    #[test]
    fn remeshing_conserves_circulation_and_linear_impulse() {
        let g = Grid::new(64, 48, 1.0, 0.75, (0.1, -0.2)).unwrap();
        let mut seed = 7u64;
        let n = 500;
        // Particles well inside the domain (stencils complete).
        let xs: Vec<f64> = (0..n).map(|_| 0.2 + 0.8 * lcg(&mut seed)).collect();
        let ys: Vec<f64> = (0..n).map(|_| -0.1 + 0.55 * lcg(&mut seed)).collect();
        let q: Vec<f64> = (0..n).map(|_| lcg(&mut seed) - 0.3).collect();
        let mut out = g.zeros();
        remesh_particles(&g, Boundary::FreeSpace, &xs, &ys, &q, &mut out);
        let (mut g0, mut gx, mut gy, mut p0, mut px, mut py) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            p0 += q[k];
            px += xs[k] * q[k];
            py += ys[k] * q[k];
        }
        for j in 0..g.ny {
            for i in 0..g.nx {
                let w = out[j * g.nx + i];
                g0 += w;
                gx += g.x(i) * w;
                gy += g.y(j) * w;
            }
        }
        let scale = q.iter().map(|v| v.abs()).sum::<f64>();
        assert!((g0 - p0).abs() < 1e-12 * scale, "circulation {g0} vs {p0}");
        assert!((gx - px).abs() < 1e-12 * scale, "x-impulse {gx} vs {px}");
        assert!((gy - py).abs() < 1e-12 * scale, "y-impulse {gy} vs {py}");
    }

    #[test]
    fn interpolation_reproduces_quadratics() {
        let g = Grid::new(32, 32, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let f = |x: f64, y: f64| 0.3 + 1.7 * x - 0.4 * y + 2.0 * x * x - 3.0 * x * y + 0.9 * y * y;
        let field = g.sample(f);
        let mut seed = 3u64;
        for _ in 0..200 {
            let (x, y) = (0.1 + 0.8 * lcg(&mut seed), 0.1 + 0.8 * lcg(&mut seed));
            let e = (interpolate(&g, Boundary::FreeSpace, &field, x, y) - f(x, y)).abs();
            assert!(e < 1e-13, "({x}, {y}): {e}");
        }
    }

    #[test]
    fn uniform_translation_conserves_moments_and_shifts_impulse() {
        // A blob advected by a uniform velocity for one step: Γ conserved, centroid moves by U Δt.
        let g = Grid::new(64, 64, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let w = g.sample(|x, y| (-((x - 0.5).powi(2) + (y - 0.5).powi(2)) / 0.004).exp());
        let u = g.sample(|_, _| 0.7);
        let v = g.sample(|_, _| -0.2);
        let mut out = g.zeros();
        let dt = 0.01;
        advect_remesh(&g, Boundary::FreeSpace, &w, &u, &v, 0.7, dt, 0.0, &mut out);
        let c0 = g.integrate(&w);
        let c1 = g.integrate(&out);
        let xc = |f: &[f64]| {
            let mut s = 0.0;
            for j in 0..g.ny {
                for i in 0..g.nx {
                    s += g.x(i) * f[j * g.nx + i];
                }
            }
            s * g.h * g.h
        };
        assert!((c1 - c0).abs() < 1e-13 * c0);
        assert!(((xc(&out) - xc(&w)) / c0 - 0.7 * dt).abs() < 1e-12);
    }

    /// `advect_remesh` of `[ω, u, v]` (umax 1) on a pool of `threads` threads.
    #[cfg(feature = "parallel")]
    fn on_threads(
        threads: usize,
        g: &Grid,
        bc: Boundary,
        [w, u, v]: [&[f64]; 3],
        dt: f64,
        cut: f64,
    ) -> Vec<f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut out = g.zeros();
        pool.install(|| advect_remesh(g, bc, w, u, v, 1.0, dt, cut, &mut out));
        out
    }

    #[cfg(feature = "parallel")]
    #[test]
    fn strip_parallel_remeshing_equals_serial_to_round_off() {
        // Large displacements (up to ~3 cells) and a rough field, one and four threads.
        let g = Grid::new(96, 80, 1.2, 1.0, (0.0, 0.0)).unwrap();
        let mut seed = 11u64;
        let w: Vec<f64> = (0..g.len()).map(|_| lcg(&mut seed) - 0.5).collect();
        let u: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
        let v: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
        let dt = 3.0 * g.h;
        let run = |t| on_threads(t, &g, Boundary::FreeSpace, [&w, &u, &v], dt, 0.1);
        let (a, b) = (run(1), run(4));
        let err = crate::grid::max_abs_diff(&a, &b);
        assert!(err < 1e-13, "{err}");
        assert!((g.integrate(&a) - g.integrate(&b)).abs() < 1e-12);
    }

    #[test]
    fn balanced_strips_cover_the_rows_with_minimum_height_and_split_a_band() {
        // Vorticity only in rows 60..90 of 256: the band must be cut between several strips.
        let (nx, ny, h_min) = (128, 256, 7);
        let mut w = vec![0.0; nx * ny];
        for j in 60..90 {
            for i in 0..nx {
                w[j * nx + i] = 1.0;
            }
        }
        let mut b = [0usize; MAX_STRIPS + 1];
        let n = balanced_strips(&w, nx, ny, 0.5, h_min, 8, &mut b);
        assert!((4..=8).contains(&n), "{n} strips");
        assert_eq!((b[0], b[n]), (0, ny));
        for k in 0..n {
            assert!(b[k + 1] - b[k] >= h_min, "strip {k}: {:?}", &b[..=n]);
        }
        let in_band = (0..n).filter(|&k| b[k] < 90 && b[k + 1] > 60).count();
        assert!(
            in_band >= 3,
            "band 60..90 in {in_band} strips: {:?}",
            &b[..=n]
        );
        // Equal-height strips (the former rule) would have put the band in at most 2 strips of 32.
        // No vorticity: equal work per row, so equal heights to within one row of h_min slack.
        let n = balanced_strips(&vec![0.0; nx * ny], nx, ny, 0.5, h_min, 8, &mut b);
        assert_eq!(n, 8);
        for k in 0..n {
            assert!((b[k + 1] - b[k]).abs_diff(32) <= 1, "{:?}", &b[..=n]);
        }
        // Too few rows for two strips of h_min: one strip.
        assert_eq!(
            balanced_strips(&w[..nx * 10], nx, 10, 0.5, h_min, 8, &mut b),
            1
        );
        assert_eq!(b[1], 10);
    }

    #[cfg(feature = "parallel")]
    #[test]
    fn balanced_strip_remeshing_of_a_band_equals_serial_to_round_off() {
        // A wake in a band of rows (the case the balance is for), both boundaries, 2 and 4 threads.
        let g = Grid::new(96, 160, 0.6, 1.0, (0.0, 0.0)).unwrap();
        let mut seed = 5u64;
        let w: Vec<f64> = (0..g.len())
            .map(|n| {
                if (70..95).contains(&(n / g.nx)) {
                    lcg(&mut seed) - 0.5
                } else {
                    0.0
                }
            })
            .collect();
        let u: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
        let v: Vec<f64> = (0..g.len()).map(|_| 2.0 * lcg(&mut seed) - 1.0).collect();
        let dt = 2.0 * g.h;
        for bc in [Boundary::FreeSpace, Boundary::Periodic] {
            let a = on_threads(1, &g, bc, [&w, &u, &v], dt, 1e-3);
            for t in [2, 4] {
                let err =
                    crate::grid::max_abs_diff(&a, &on_threads(t, &g, bc, [&w, &u, &v], dt, 1e-3));
                assert!(err < 1e-13, "{bc:?}, {t} threads: {err}");
            }
        }
    }
}
