//! Parallel scaling of advect+remesh and Poisson: one vs two rayon threads, interleaved.
use std::time::Instant;
use vpm_core::fixtures::{advect_remesh_step, vortex_street};
use vpm_core::{Grid, PoissonSolver};

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (nx, ny) = (
        a.first().copied().unwrap_or(1024),
        a.get(1).copied().unwrap_or(512),
    );
    let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let w = vortex_street(&g);
    let u = g.sample(|_, y| 0.16 + 0.05 * y);
    let v = g.sample(|x, _| 0.02 * x);
    let mut out = g.zeros();
    let cut = 1e-6 * 5.0;
    for th in [1usize, 2, 1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(th)
            .build()
            .unwrap();
        pool.install(|| {
            let mut ps = PoissonSolver::free_space(g);
            let mut ext = vec![0.0; ps.ext_len()];
            let t = Instant::now();
            for _ in 0..20 {
                advect_remesh_step(&g, &w, &u, &v, cut, &mut out);
            }
            let ta = t.elapsed().as_secs_f64() * 50.0;
            let t = Instant::now();
            for _ in 0..20 {
                ps.solve(&w, &mut ext);
            }
            let tp = t.elapsed().as_secs_f64() * 50.0;
            println!("{nx}x{ny} threads {th}: advect {ta:.3} ms, poisson {tp:.3} ms");
        });
    }
}
