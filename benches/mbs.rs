//! Throughput of one MBS step (eq. 57, RK4, loads held) for N = 8, 10, 20.
//!
//! Run: `cargo bench -p snake_mbs --bench mbs`. Criterion measures `SnakeMbs::step`; afterwards a
//! table compares it with a naive reference step (nalgebra, allocating, matrix products for
//! M_θ and W_θ, nalgebra Cholesky) so the ratio shows what the workspace/faer path buys.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion};
use nalgebra::{DMatrix, DVector};
use snake_mbs::{AddedMass, Integrator, LinkGeometry, LinkLoads, SnakeMatrices, SnakeMbs, State};

const SIZES: [usize; 3] = [8, 10, 20];
const DT: f64 = 1e-3;

fn snake(n: usize, method: Integrator) -> SnakeMbs {
    let mut s = SnakeMbs::new(n, LinkGeometry::table_ii(), AddedMass::default())
        .unwrap()
        .with_integrator(method);
    s.set_state(State {
        p_cm: nalgebra::Vector2::zeros(),
        theta: DVector::from_fn(n, |i, _| 0.4 * (0.8 * i as f64).sin()),
        p_cm_dot: nalgebra::Vector2::zeros(),
        theta_dot: DVector::from_fn(n, |i, _| (1.3 * i as f64).cos()),
    })
    .unwrap();
    s
}

struct Inputs {
    fx: Vec<f64>,
    fy: Vec<f64>,
    tq: Vec<f64>,
    u: Vec<f64>,
}

fn inputs(n: usize) -> Inputs {
    Inputs {
        fx: (0..n).map(|i| 1e-3 * (i as f64).sin()).collect(),
        fy: (0..n).map(|i| 1e-3 * (i as f64).cos()).collect(),
        tq: vec![1e-6; n],
        u: vec![1e-5; n - 1],
    }
}

fn step(s: &mut SnakeMbs, x: &Inputs) {
    let loads = LinkLoads {
        fx: &x.fx,
        fy: &x.fy,
        torque: &x.tq,
    };
    black_box(s.step(DT, loads, &x.u, 1).unwrap());
}

/// Naive reference: the textbook form of (57)–(58) with dense allocating nalgebra algebra.
struct Reference {
    m: SnakeMatrices,
    l: f64,
    mass: f64,
    inertia: f64,
    theta: DVector<f64>,
    omega: DVector<f64>,
}

impl Reference {
    fn accel(&self, th: &DVector<f64>, om: &DVector<f64>, x: &Inputs) -> DVector<f64> {
        let s = DMatrix::from_diagonal(&th.map(f64::sin));
        let c = DMatrix::from_diagonal(&th.map(f64::cos));
        let ml2 = self.mass * self.l * self.l;
        let n = th.len();
        let mt = DMatrix::identity(n, n) * self.inertia
            + (&s * &self.m.v * &s + &c * &self.m.v * &c) * ml2;
        let wt = (&s * &self.m.v * &c - &c * &self.m.v * &s) * ml2;
        let fx = DVector::from_column_slice(&x.fx);
        let fy = DVector::from_column_slice(&x.fy);
        let u = DVector::from_column_slice(&x.u);
        let rhs = -(wt * om.map(|w| w * w))
            + (&s * (&self.m.k * fx) - &c * (&self.m.k * fy)) * self.l
            + DVector::from_column_slice(&x.tq)
            - self.m.d.transpose() * u;
        mt.cholesky().unwrap().solve(&rhs)
    }

    fn step(&mut self, x: &Inputs) {
        let h = DT;
        let (t0, w0) = (self.theta.clone(), self.omega.clone());
        let a1 = self.accel(&t0, &w0, x);
        let (t2, w2) = (&t0 + &w0 * (h / 2.0), &w0 + &a1 * (h / 2.0));
        let a2 = self.accel(&t2, &w2, x);
        let (t3, w3) = (&t0 + &w2 * (h / 2.0), &w0 + &a2 * (h / 2.0));
        let a3 = self.accel(&t3, &w3, x);
        let (t4, w4) = (&t0 + &w3 * h, &w0 + &a3 * h);
        let a4 = self.accel(&t4, &w4, x);
        self.theta = &t0 + (&w0 + &w2 * 2.0 + &w3 * 2.0 + &w4) * (h / 6.0);
        self.omega = &w0 + (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
        black_box(&self.theta);
    }
}

fn reference(n: usize) -> Reference {
    let s = snake(n, Integrator::Rk4);
    Reference {
        m: SnakeMatrices::new(n).unwrap(),
        l: s.dynamics().l,
        mass: s.dynamics().mass,
        inertia: s.dynamics().inertia,
        theta: s.state().theta.clone(),
        omega: s.state().theta_dot.clone(),
    }
}

/// Median time per call over `reps` batches of `batch` calls, in µs.
fn time_us(mut f: impl FnMut(), batch: usize, reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            for _ in 0..batch {
                f();
            }
            s.elapsed().as_secs_f64() * 1e6 / batch as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    let mut c = Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(30)
        .configure_from_args();
    {
        let mut g = c.benchmark_group("mbs_step");
        for n in SIZES {
            let x = inputs(n);
            for (name, method) in [
                ("rk4", Integrator::Rk4),
                ("semi_implicit_euler", Integrator::SemiImplicitEuler),
            ] {
                let mut s = snake(n, method);
                g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                    b.iter(|| step(&mut s, &x))
                });
            }
        }
        g.finish();
    }
    c.final_summary();

    println!();
    println!(
        "machine: {} logical cores ({}), single-threaded, RK4 step, dt = 1 ms",
        std::thread::available_parallelism().map_or(0, |p| p.get()),
        std::env::consts::ARCH
    );
    println!("| case         |  N | step (µs) | naive nalgebra ref (µs) | speed-up |");
    println!("|--------------|----|-----------|-------------------------|----------|");
    for n in SIZES {
        let x = inputs(n);
        let mut s = snake(n, Integrator::Rk4);
        let mut r = reference(n);
        let ours = time_us(|| step(&mut s, &x), 2000, 15);
        let naive = time_us(|| r.step(&x), 500, 15);
        println!(
            "| mbs_step/rk4 | {n:2} | {ours:9.2} | {naive:23.2} | {:7.1}x |",
            naive / ours
        );
    }
}
