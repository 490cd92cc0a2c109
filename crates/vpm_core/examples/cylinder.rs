//! Flow past a fixed cylinder (nondimensional: D = 1, U = 1, ν = 1/Re); prints t, Cd, Cl.
//! `cargo run --release -p vpm_core --example cylinder -- RE D_OVER_H T_END [LX LY XC]`
use vpm_core::{drag_lift, FluidSolver, Grid, Params, Pose};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let re: f64 = a.get(1).map_or(100.0, |s| s.parse().unwrap());
    let res: f64 = a.get(2).map_or(32.0, |s| s.parse().unwrap());
    let t_end: f64 = a.get(3).map_or(50.0, |s| s.parse().unwrap());
    let lx: f64 = a.get(4).map_or(12.0, |s| s.parse().unwrap());
    let ly: f64 = a.get(5).map_or(6.0, |s| s.parse().unwrap());
    let xc: f64 = a.get(6).map_or(3.0, |s| s.parse().unwrap());
    let h = 1.0 / res;
    let nx = (lx / h).round() as usize;
    let ny = (ly / h).round() as usize;
    let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1.0 / re);
    p.dt_max = 0.02;
    p.rho_f = 1.0;
    if let Some(e) = a.get(7) {
        p.eps_factor = e.parse().unwrap();
    }
    if let Some(l) = a.get(8) {
        p.lambda_f = l.parse().unwrap();
    }
    let mut s = FluidSolver::new(g, p).unwrap();
    s.set_free_stream(1.0, 0.0).unwrap();
    s.add_circle(xc, ny as f64 * h / 2.0, 0.5, (0.0, 0.0, 0.0))
        .unwrap();
    let t0 = std::time::Instant::now();
    let mut next = 0.0;
    let yc = ny as f64 * h / 2.0;
    while s.t() < t_end {
        // Break the symmetry: the cylinder spins briefly at the start (Re ≥ 47 sheds anyway,
        // but from an exactly symmetric state only round-off would trigger it).
        let om = if s.t() < 2.0 && re > 47.0 { 0.5 } else { 0.0 };
        s.set_pose(0, Pose::moving(xc, yc, 0.0, (0.0, 0.0, om)))
            .unwrap();
        s.step(None).unwrap();
        let f = s.body_forces(0).unwrap().penalization;
        let (cd, cl) = drag_lift(f, 1.0, 1.0, 1.0);
        if s.t() >= next {
            println!("{:.4} {:.5} {:.5} dt={:.2e}", s.t(), cd, cl, s.last_dt());
            next += 0.1;
        }
    }
    eprintln!(
        "{nx}x{ny}, {} steps, {:.1} s, {:.3} ms/step",
        s.steps(),
        t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64() * 1e3 / s.steps() as f64
    );
}
