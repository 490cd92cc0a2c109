//! Criterion benchmark of the coupled step against the fluid-only step (the coupling's budget: coupled ≤ 1.25×).
//!
//! `cargo bench -p fsi --bench coupled` (two cores); `benches/bench_coupled.py` prints the table.
//!
//! Both cases share one developed flow: the 8-link Table II swimmer (n_sub = 10, in-loop JointPd,
//! added-mass correction) swims a 1 Hz gait for 0.3 s on [0, 2] × [0, 1] m at 512 × 256; the
//! fluid-only solver then gets a copy of that vorticity and the same 8 ellipses, fixed at the
//! links' poses. One iteration is one step at Δt = 0.999 ms (fixed, so both take the same step).
//! The coupled step adds: per-link force reads, 10 MBS sub-steps with the joint law, pose sync
//! and the re-rasterisation of the 8 moving bodies.

use std::f64::consts::PI;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use fsi::{CoupledSim, Current, JointPd};
use nalgebra::Vector2;
use snake_mbs::{AddedMass, LinkGeometry, SnakeMbs};
use vpm_core::{FluidSolver, Grid, Params};

const DT: f64 = 0.999e-3;

fn params() -> Params {
    let mut p = Params::new(1e-4);
    p.rho_f = 997.0;
    p
}

fn gait(c: &mut CoupledSim, t: f64) {
    let (alpha, delta, w) = (40f64.to_radians(), 60f64.to_radians(), 2.0 * PI);
    let r = (t / 0.1).min(1.0);
    let ph = |i: usize| w * t + i as f64 * delta;
    let p: Vec<f64> = (0..7).map(|i| alpha * r * ph(i).sin()).collect();
    let v: Vec<f64> = (0..7).map(|i| alpha * r * w * ph(i).cos()).collect();
    let a: Vec<f64> = (0..7).map(|i| -alpha * r * w * w * ph(i).sin()).collect();
    c.joint_pd_mut()
        .unwrap()
        .set_reference(t, &p, &v, &a)
        .unwrap();
}

/// The swimmer after 0.3 s, and a fluid-only solver with the same vorticity and bodies.
pub fn setup(nx: usize, ny: usize) -> (CoupledSim, FluidSolver) {
    let grid = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let l = LinkGeometry::table_ii().half_length();
    let added = AddedMass::new(2.0, 2.0 * l * l / 3.0, true).unwrap();
    let mut snake = SnakeMbs::new(8, LinkGeometry::table_ii(), added).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(0.8, 0.5);
    snake.set_state(s).unwrap();
    let fluid = FluidSolver::new(grid, params()).unwrap();
    let mut c = CoupledSim::new(fluid, snake, Current::default()).unwrap();
    c.set_substeps(10).unwrap();
    c.set_joint_pd(JointPd::new(8, 0.005, 100.0, 2500.0, 100.0).unwrap())
        .unwrap();
    for k in 0..30 {
        gait(&mut c, k as f64 * 0.01);
        c.advance_pd((k + 1) as f64 * 0.01).unwrap();
    }
    let mut f = FluidSolver::new(grid, params()).unwrap();
    let g = *c.snake().geometry();
    let (mut x, mut y, mut a) = (vec![0.0; 8], vec![0.0; 8], vec![0.0; 8]);
    c.snake().link_poses_into(&mut x, &mut y, &mut a);
    for i in 0..8 {
        f.add_ellipse(x[i], y[i], g.a, g.b, a[i], (0.0, 0.0, 0.0))
            .unwrap();
    }
    f.set_vorticity(c.fluid().vorticity()).unwrap();
    f.step(Some(DT)).unwrap();
    (c, f)
}

/// One coupled step of Δt ≈ DT with the joint law in the loop (gait reference refreshed every
/// step, as a control period would; the target is shaved by 1e-9 so that `advance_pd` takes
/// exactly one fixed step instead of an adaptive one plus a sliver).
pub fn coupled_step(c: &mut CoupledSim) {
    let t = c.t();
    gait(c, t);
    let n = c.advance_pd(t + DT * (1.0 - 1e-9)).unwrap();
    debug_assert_eq!(n, 1);
}

fn bench(cr: &mut Criterion) {
    let mut group = cr.benchmark_group("coupled");
    let (mut c, mut f) = setup(512, 256);
    // last_dt is ≥ DT after setup's 10 ms control periods at Δt_max = 1 ms: one step per call.
    coupled_step(&mut c);
    group.bench_function("fluid_only_512x256_8_bodies", |b| {
        b.iter(|| f.step(Some(DT)).unwrap())
    });
    group.bench_function("coupled_512x256_8_links_jointpd", |b| {
        b.iter(|| coupled_step(&mut c))
    });
    group.finish();
}

/// Measurement settings: 0.5 s warm-up, 4 s of 20 samples per function.
fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4))
        .sample_size(20)
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench
}
criterion_main!(benches);
