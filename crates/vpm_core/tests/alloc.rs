//! A time step allocates nothing (after warm-up), counted by a global allocator that is global
//! only in this integration-test binary — the WaterLily.jl habit.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

use vpm_core::{FluidSolver, Grid, Params, Pose, Precision};

#[test]
fn steps_with_moving_bodies_do_not_allocate() {
    // Both precisions of the Poisson transforms (the f32 pipeline has its own buffers).
    for precision in [Precision::F64, Precision::F32] {
        steps_do_not_allocate(precision);
    }
}

fn steps_do_not_allocate(precision: Precision) {
    let g = Grid::new(128, 64, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1e-4);
    p.precision = precision;
    let mut s = FluidSolver::new(g, p).unwrap();
    s.set_free_stream(0.1, 0.0).unwrap();
    s.add_circle(0.5, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap();
    // Eight ellipse links as in the coupled snake, moved every step.
    for k in 0..8 {
        s.add_ellipse(0.8 + 0.12 * k as f64, 0.5, 0.05, 0.01, 0.0, (0.0, 0.0, 0.0))
            .unwrap();
    }
    let mut t = 0.0;
    let mut run = |s: &mut FluidSolver, n: usize| {
        for _ in 0..n {
            t += 1e-3;
            for k in 0..8 {
                let a = 0.3 * (5.0 * t + k as f64).sin();
                s.set_pose(
                    1 + k,
                    Pose::moving(
                        0.8 + 0.12 * k as f64,
                        0.5 + 0.01 * a,
                        a,
                        (0.0, 0.05 * a, 1.5),
                    ),
                )
                .unwrap();
            }
            s.set_free_stream(0.1, 0.02 * (t * 3.0).sin()).unwrap();
            s.begin_step(None).unwrap();
            let _ = s.body_forces(3).unwrap();
            s.finish_step().unwrap();
        }
    };
    run(&mut s, 5); // warm-up: rayon's pool, lazily initialised state
    let before = ALLOCS.load(Ordering::Relaxed);
    run(&mut s, 20);
    let per_step = (ALLOCS.load(Ordering::Relaxed) - before) as f64 / 20.0;
    assert!(
        per_step <= 0.5,
        "{precision:?}: {per_step} allocations per step"
    );
    // `step` runs on a pool worker (`par::on_worker`): that hand-off must not allocate either.
    let before = ALLOCS.load(Ordering::Relaxed);
    for _ in 0..20 {
        s.step(None).unwrap();
    }
    let per_step = (ALLOCS.load(Ordering::Relaxed) - before) as f64 / 20.0;
    assert!(
        per_step <= 0.5,
        "{precision:?}: {per_step} allocations per step()"
    );
}
