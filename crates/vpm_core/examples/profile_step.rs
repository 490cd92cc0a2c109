//! Time the phases of one step at a given size: `profile_step NX NY STEPS`.
//!
//! `PRECISION=f32`: the single-precision Poisson transforms. `STEP_ONLY=1`: full steps only, with the solver's own phase timers ([`vpm_core::phases`]),
//! printed as a markdown table (ms per step and share of the step). Otherwise each kernel is
//! also timed on its own.
use std::time::Instant;
use vpm_core::diffuse::{diffuse, diffuse_tapered};
use vpm_core::fixtures::{advect_remesh_step, developed_wake_in};
use vpm_core::phases::Phase;
use vpm_core::taper::Taper;
use vpm_core::velocity::{grad_norm_inf, velocity_and_gradient, velocity_from_streamfunction};
use vpm_core::{Boundary, PoissonSolver};

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (nx, ny, n) = (
        a.first().copied().unwrap_or(512),
        a.get(1).copied().unwrap_or(256),
        a.get(2).copied().unwrap_or(50),
    );
    // The synthetic developed wake of benches/fluid.rs.
    let precision = std::env::var("PRECISION")
        .ok()
        .and_then(|v| vpm_core::Precision::from_name(&v))
        .unwrap_or_default();
    let mut s = developed_wake_in(nx, ny, precision);
    let g = *s.grid();
    let w = s.vorticity().to_vec();
    let active = w.iter().filter(|x| x.abs() > 1e-8 * s.omega_max()).count();
    let mut ps = PoissonSolver::free_space_in(g, precision);
    let mut ext = vec![0.0; ps.ext_len()];
    let (mut u, mut v, mut out) = (g.zeros(), g.zeros(), g.zeros());
    let time = |name: &str, f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        println!(
            "{name:>14}: {:.3} ms",
            t.elapsed().as_secs_f64() * 1e3 / n as f64
        );
    };
    println!(
        "{nx}x{ny}, threads {}, Poisson {}, active particles {:.1}%",
        vpm_core::par::threads(),
        precision.name(),
        100.0 * active as f64 / g.len() as f64
    );
    if std::env::var("STEP_ONLY").is_ok() {
        let cpu = |f: &mut dyn FnMut()| {
            let t = std::time::Instant::now();
            let c0 = cpu_time();
            f();
            (t.elapsed().as_secs_f64(), cpu_time() - c0)
        };
        s.reset_phase_times();
        let (wall, c) = cpu(&mut || {
            for _ in 0..n {
                s.step(Some(1e-3)).unwrap();
            }
        });
        let step = wall * 1e3 / n as f64;
        println!(
            "step: wall {step:.3} ms, cpu {:.3} ms (process CPU time per step)",
            c * 1e3 / n as f64
        );
        let pt = *s.phase_times();
        println!("| phase | ms/step | share |\n|---|---|---|");
        for ph in Phase::ALL {
            let ms = pt.get(ph).as_secs_f64() * 1e3 / n as f64;
            println!("| {} | {ms:.3} | {:.0} % |", ph.name(), 100.0 * ms / step);
        }
        let rest = step - pt.sum().as_secs_f64() * 1e3 / n as f64;
        println!("| other | {rest:.3} | {:.0} % |", 100.0 * rest / step);
        println!("| step | {step:.3} | 100 % |");
        return;
    }
    time("poisson", &mut || ps.solve(&w, &mut ext));
    time("velocity", &mut || {
        velocity_from_streamfunction(&g, &ext, (0.16, 0.0), &mut u, &mut v)
    });
    time("grad", &mut || {
        std::hint::black_box(grad_norm_inf(&g, &u, &v));
    });
    time("velocity+grad", &mut || {
        std::hint::black_box(velocity_and_gradient(&g, &ext, (0.16, 0.0), &mut u, &mut v));
    });
    time("advect", &mut || {
        advect_remesh_step(&g, &w, &u, &v, 1e-8 * s.omega_max(), &mut out)
    });
    time("diffuse", &mut || {
        diffuse(&g, Boundary::FreeSpace, &w, 1.6e-4, 1e-3, &mut out)
    });
    let taper = Taper::new(nx, ny, 8);
    time("diffuse+taper+max", &mut || {
        std::hint::black_box(diffuse_tapered(
            &g,
            Boundary::FreeSpace,
            &w,
            1.6e-4,
            1e-3,
            Some(&taper),
            &mut out,
        ));
    });
    time("step", &mut || {
        s.step(Some(1e-3)).unwrap();
    });
}

/// Process CPU time (user + system) in seconds, from /proc/self/stat.
fn cpu_time() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let tick = 100.0; // CLK_TCK on Linux
    let ut: f64 = f.get(11).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let st: f64 = f.get(12).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    (ut + st) / tick
}
