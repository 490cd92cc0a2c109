//! Criterion benchmarks of the fluid core: Poisson solve, advect + remesh, and a full step
//! (fixed cylinder in a stream, developed flow) at four grid sizes.
//!
//! `cargo bench -p vpm_core --bench fluid` (two cores), and
//! `RAYON_NUM_THREADS=1 cargo bench -p vpm_core --bench fluid` (one core).
//! Measurement times are kept short; `benches/bench_fluid.py` prints the table for the README.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;
use vpm_core::advect::advect_remesh;
use vpm_core::{Boundary, FluidSolver, Grid, Params, PoissonSolver};

const SIZES: [(usize, usize); 4] = [(256, 128), (512, 256), (1024, 512), (2048, 1024)];

/// The paper's domain [0, 2] × [0, 1] m (Table II grid spacing at 512 × 256) with a cylinder of
/// D = 0.1 m at (0.5, 0.5) in a 0.16 m/s stream, ν = 1.6e-4 m²/s (Re = 100), and a synthetic
/// developed wake: a street of alternating Gaussian vortices (σ = 4 cm) from x = 0.6 to 2 m, so
/// that ~30 % of the nodes carry particles, as in a developed flow. 20 warm-up steps.
pub fn developed(nx: usize, ny: usize) -> FluidSolver {
    let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let mut s = FluidSolver::new(g, Params::new(1.6e-4)).unwrap();
    s.set_free_stream(0.16, 0.0).unwrap();
    s.add_circle(0.5, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap();
    let w = g.sample(|x, y| {
        (0..14)
            .map(|k| {
                let (xk, yk) = (
                    0.6 + 0.1 * k as f64,
                    0.5 + if k % 2 == 0 { 0.05 } else { -0.05 },
                );
                let sgn = if k % 2 == 0 { -1.0 } else { 1.0 };
                sgn * 5.0 * (-((x - xk).powi(2) + (y - yk).powi(2)) / 0.0016).exp()
            })
            .sum()
    });
    s.set_vorticity(&w).unwrap();
    for _ in 0..20 {
        s.step(Some(1e-3)).unwrap();
    }
    s
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("fluid");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10);
    for &(nx, ny) in &SIZES {
        let id = format!("{nx}x{ny}");
        let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = developed(nx, ny);
        let w = s.vorticity().to_vec();
        let mut ps = PoissonSolver::free_space(g);
        let mut ext = vec![0.0; ps.ext_len()];
        group.bench_function(BenchmarkId::new("poisson", &id), |b| {
            b.iter(|| ps.solve(&w, &mut ext))
        });
        s.update_velocity();
        let (u, v) = (s.velocity().0.to_vec(), s.velocity().1.to_vec());
        let mut out = g.zeros();
        let cut = 1e-8 * w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        group.bench_function(BenchmarkId::new("advect_remesh", &id), |b| {
            b.iter(|| {
                advect_remesh(
                    &g,
                    Boundary::FreeSpace,
                    &w,
                    &u,
                    &v,
                    0.3,
                    1e-3,
                    cut,
                    &mut out,
                )
            })
        });
        group.bench_function(BenchmarkId::new("step", &id), |b| {
            b.iter(|| s.step(Some(1e-3)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
