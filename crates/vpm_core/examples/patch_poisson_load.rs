//! The load on an impulsively started cylinder at Re = 100 on the paper's grid (512 × 256 on
//! 2 × 1 m, D = 0.06 m, U = 0.16 m/s, ×2 patch over the near wake `NEAR_WAKE_BOX`) with the two
//! patch Poisson methods (`PatchPoisson`, docs/refinement.md "Patch Poisson methods"), run one
//! after the other; prints Cd of the total load (penalization + projection, eq. 53a) at whole
//! t* = U t / R and the largest difference over the run, and the wall time of each run.
//! `cargo run --release -p vpm_core --example patch_poisson_load -- [T_STAR_END]`
use vpm_core::fixtures::NEAR_WAKE_BOX;
use vpm_core::patch_dirichlet::PatchPoisson;
use vpm_core::{drag_lift, Grid, Params, PatchedSolver};

fn main() {
    let t_star_end: f64 = std::env::args()
        .nth(1)
        .map_or(6.0, |s| s.parse().expect("T_STAR_END: a number"));
    let (d, u) = (0.06, 0.16);
    let g = Grid::new(512, 256, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let h = g.h;
    let bx = NEAR_WAKE_BOX;
    let (i0, j0) = ((bx.0 / h).floor() as usize, (bx.2 / h).floor() as usize);
    let size = (
        (bx.1 / h).ceil() as usize - i0,
        (bx.3 / h).ceil() as usize - j0,
    );
    let t_end = t_star_end * 0.5 * d / u;
    let run = |m: PatchPoisson| {
        let mut p = Params::new(u * d / 100.0);
        p.dt_max = 0.0028 * d / u;
        let rho = p.rho_f;
        let mut s = PatchedSolver::new(g, (i0, j0), size, 2, p).unwrap();
        s.set_patch_poisson(m).unwrap();
        s.set_free_stream(u, 0.0).unwrap();
        let k = s.add_circle(0.5, 0.5, 0.5 * d, (0.0, 0.0, 0.0)).unwrap();
        let t0 = std::time::Instant::now();
        let mut cd = Vec::new();
        while s.t() < t_end - 1e-12 {
            s.step(None).unwrap();
            let f = s.body_forces(k).unwrap();
            let total = [
                f.penalization[0] + f.projection[0],
                f.penalization[1] + f.projection[1],
                0.0,
            ];
            cd.push((s.t() * u / (0.5 * d), drag_lift(total, rho, u, d).0));
        }
        (cd, t0.elapsed().as_secs_f64())
    };
    let (a, ta) = run(PatchPoisson::Superposition);
    let (b, tb) = run(PatchPoisson::Dirichlet);
    println!("t*    Cd superposition   Cd dirichlet");
    let mut next = 1.0;
    for (x, y) in a.iter().zip(&b) {
        if x.0 >= next - 1e-9 {
            println!("{:4.2}  {:.5}            {:.5}", x.0, x.1, y.1);
            next += 1.0;
        }
    }
    // The first steps carry the impulsive start's singular load; compare from t* = 0.5.
    let worst = a
        .iter()
        .zip(&b)
        .filter(|(x, _)| x.0 >= 0.5)
        .map(|(x, y)| (x.1 - y.1).abs())
        .fold(0.0f64, f64::max);
    println!(
        "steps {} / {}, max |ΔCd| for t* >= 0.5: {worst:.2e}; wall {ta:.1} s / {tb:.1} s",
        a.len(),
        b.len()
    );
}
