//! Criterion benchmarks of the fluid core: Poisson solve, advect + remesh, and a full step
//! (fixed cylinder in a stream, developed flow: `vpm_core::fixtures`) at four grid sizes, and the
//! step of the locally refined solver (`PatchedSolver`, docs/refinement.md) at 512×256 with a
//! patch of ratio 2 and 4 over the cylinder and its near wake.
//!
//! `cargo bench -p vpm_core --bench fluid` (two cores), and
//! `RAYON_NUM_THREADS=1 cargo bench -p vpm_core --bench fluid` (one core).
//! Measurement times are kept short; `benches/bench_fluid.py` prints the table of docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;
use vpm_core::fixtures::{
    advect_remesh_step, developed_wake, developed_wake_patched, NEAR_WAKE_BOX, TABLEII_BOX,
};
use vpm_core::{Grid, PoissonSolver};

const SIZES: [(usize, usize); 4] = [(256, 128), (512, 256), (1024, 512), (2048, 1024)];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("fluid");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10);
    for &(nx, ny) in &SIZES {
        let id = format!("{nx}x{ny}");
        let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = developed_wake(nx, ny); // the shared synthetic developed wake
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
            b.iter(|| advect_remesh_step(&g, &w, &u, &v, cut, &mut out))
        });
        group.bench_function(BenchmarkId::new("step", &id), |b| {
            b.iter(|| s.step(Some(1e-3)).unwrap())
        });
    }
    // the near-wake patch (0.7 × 0.4 m) at ×2 and ×4, and the coupled runs' default patch
    // (TableII's 1.5 × 0.45 m box) at ×2
    for (name, ratio, bx) in [
        ("512x256_x2", 2, NEAR_WAKE_BOX),
        ("512x256_x4", 4, NEAR_WAKE_BOX),
        ("512x256_x2_tableii", 2, TABLEII_BOX),
    ] {
        let mut s = developed_wake_patched(512, 256, ratio, bx);
        group.bench_function(BenchmarkId::new("patched_step", name), |b| {
            b.iter(|| s.step(Some(1e-3)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
