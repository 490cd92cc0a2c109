//! Synthetic developed flow shared by the benchmarks (`benches/fluid.rs`) and the profiling
//! examples, so that every throughput figure is measured on the same field.
//!
//! The paper's domain [0, 2] × [0, 1] m (Table II grid spacing at 512 × 256) with a cylinder of
//! D = 0.1 m at (0.5, 0.5) in a 0.16 m/s stream, ν = 1.6e-4 m²/s (Re = 100), and a street of 14
//! alternating Gaussian vortices (σ = 4 cm, peak 5 1/s) from x = 0.6 to 1.9 m, so that ~30 % of
//! the nodes carry particles, as in a developed wake.

use crate::advect::advect_remesh;
use crate::body::Pose;
use crate::flow::Flow;
use crate::forces::drag_lift;
use crate::grid::Grid;
use crate::params::Params;
use crate::patched::PatchedSolver;
use crate::poisson::{Boundary, Precision};
use crate::solver::FluidSolver;

/// Kinematic viscosity of the fixture [m²/s] (Re = 100 for D = 0.1 m at 0.16 m/s).
pub const NU: f64 = 1.6e-4;
/// Free-stream speed of the fixture along +x [m/s].
pub const U_INF: f64 = 0.16;

/// The street of alternating Gaussian vortices sampled on `g`.
pub fn vortex_street(g: &Grid) -> Vec<f64> {
    g.sample(|x, y| {
        (0..14)
            .map(|k| {
                let even = k % 2 == 0;
                let (xk, yk) = (0.6 + 0.1 * k as f64, 0.5 + if even { 0.05 } else { -0.05 });
                let sgn = if even { -1.0 } else { 1.0 };
                sgn * 5.0 * (-((x - xk).powi(2) + (y - yk).powi(2)) / 0.0016).exp()
            })
            .sum()
    })
}

/// A solver on [0, 2] × [0, 1] m at `nx × ny` with the cylinder, the stream and the street,
/// after 20 warm-up steps of 1 ms.
pub fn developed_wake(nx: usize, ny: usize) -> FluidSolver {
    developed_wake_in(nx, ny, Precision::F64)
}

/// [`developed_wake`] with the Poisson transforms in `precision`.
pub fn developed_wake_in(nx: usize, ny: usize, precision: Precision) -> FluidSolver {
    let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).expect("fixture grid");
    let mut p = Params::new(NU);
    p.precision = precision;
    let mut s = FluidSolver::new(g, p).expect("fixture parameters");
    s.set_free_stream(U_INF, 0.0).expect("fixture stream");
    s.add_circle(0.5, 0.5, 0.05, (0.0, 0.0, 0.0))
        .expect("fixture cylinder");
    s.set_vorticity(&vortex_street(&g)).expect("fixture field");
    for _ in 0..20 {
        s.step(Some(1e-3)).expect("fixture warm-up");
    }
    s
}

/// Patch over the cylinder and its near wake, `(x0, x1, y0, y1)` in m.
pub const NEAR_WAKE_BOX: (f64, f64, f64, f64) = (0.3, 1.0, 0.3, 0.7);
/// The default patch of the coupled runs (`TableII.patch_x0 … patch_y1`), `(x0, x1, y0, y1)` in m.
pub const TABLEII_BOX: (f64, f64, f64, f64) = (0.1, 1.6, 0.3, 0.75);

/// [`developed_wake`] on a coarse `nx × ny` grid with a refinement patch of `ratio` over `bx`
/// (`(x0, x1, y0, y1)` in m, widened to whole coarse cells; e.g. [`NEAR_WAKE_BOX`] or
/// [`TABLEII_BOX`], docs/refinement.md); the street sampled on both levels, 20 warm-up steps of 1 ms.
pub fn developed_wake_patched(
    nx: usize,
    ny: usize,
    ratio: usize,
    bx: (f64, f64, f64, f64),
) -> PatchedSolver {
    let g = Grid::new(nx, ny, 2.0, 1.0, (0.0, 0.0)).expect("fixture grid");
    let h = g.h;
    let (i0, j0) = ((bx.0 / h).floor() as usize, (bx.2 / h).floor() as usize);
    let (mx, my) = (
        (bx.1 / h).ceil() as usize - i0,
        (bx.3 / h).ceil() as usize - j0,
    );
    let mut s =
        PatchedSolver::new(g, (i0, j0), (mx, my), ratio, Params::new(NU)).expect("fixture patch");
    s.set_free_stream(U_INF, 0.0).expect("fixture stream");
    s.add_circle(0.5, 0.5, 0.05, (0.0, 0.0, 0.0))
        .expect("fixture cylinder");
    let street = vortex_street(&g);
    let sample = |x: f64, y: f64| {
        let i = (((x - g.x0) / h) as usize).min(g.nx - 1);
        let j = (((y - g.y0) / h) as usize).min(g.ny - 1);
        street[j * g.nx + i]
    };
    s.set_vorticity_from(sample).expect("fixture field");
    for _ in 0..20 {
        s.step(Some(1e-3)).expect("fixture warm-up");
    }
    s
}

/// The advect + remesh call the benchmarks and examples time on the fixture: free space, the
/// CFL bound `umax` = 0.3 m/s and Δt = 1 ms, with the particle cut-off `cut` of the caller.
pub fn advect_remesh_step(g: &Grid, w: &[f64], u: &[f64], v: &[f64], cut: f64, out: &mut [f64]) {
    advect_remesh(g, Boundary::FreeSpace, w, u, v, 0.3, 1e-3, cut, out)
}

/// Nondimensional flow past bodies (D = U = ρf = 1): a free-space solver on `g` with ν = 1/`re`,
/// `dt_max` and the free stream (1, 0); the validation tests and studies add their cylinder.
pub fn unit_stream(g: Grid, re: f64, dt_max: f64) -> FluidSolver {
    let mut p = Params::new(1.0 / re);
    p.dt_max = dt_max;
    p.rho_f = 1.0;
    let mut s = FluidSolver::new(g, p).expect("valid unit-stream parameters");
    s.set_free_stream(1.0, 0.0).expect("finite free stream");
    s
}

/// Trapezoidal time average of the samples `y` at times `t` over `a..=b`.
pub fn trapezoid_mean(t: &[f64], y: &[f64], a: usize, b: usize) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for k in a..b {
        let dt = t[k + 1] - t[k];
        s += 0.5 * (y[k] + y[k + 1]) * dt;
        w += dt;
    }
    s / w
}

/// Step a unit-stream solver with its cylinder (body 0, D = 1) at `(x, y)` to `t_end`, spinning it
/// at 0.5 rad for t < 2 when `kick` (breaks the symmetry); returns t, Cd and Cl of every step
/// (penalization force, eqs. 55c–d).
pub fn cylinder_history<S: Flow + ?Sized>(
    s: &mut S,
    (x, y): (f64, f64),
    t_end: f64,
    kick: bool,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut t, mut cd, mut cl) = (Vec::new(), Vec::new(), Vec::new());
    while s.t() < t_end {
        let om = if kick && s.t() < 2.0 { 0.5 } else { 0.0 };
        s.set_pose(0, Pose::moving(x, y, 0.0, (0.0, 0.0, om)))
            .expect("cylinder inside the domain");
        s.step_adaptive().expect("finite step");
        let f = s.body_forces(0).expect("body 0").penalization;
        let (d, l) = drag_lift(f, 1.0, 1.0, 1.0);
        t.push(s.t());
        cd.push(d);
        cl.push(l);
    }
    (t, cd, cl)
}

/// The sub-cell centre shifts (in cells, x then y) of the body-representation study and its test
/// (docs/fluid.md, "Body representation").
pub const SUB_CELL_SHIFTS: [(f64, f64); 6] = [
    (0.0, 0.0),
    (0.25, 0.0),
    (0.5, 0.0),
    (0.75, 0.0),
    (0.0, 0.25),
    (0.0, 0.5),
];

/// Tow body 0 along +x at `u` from `(x0, y)` at `angle` through the fluid (its pose set before
/// every adaptive step towards `t_end`) and return the times and drags (the penalization force
/// (55c–d) against the motion; with `total`, the load the MBS receives, projection (52a) plus
/// penalization, eq. (53a)) of the steps that end after `t_rec`.
pub fn towed_drag<S: Flow + ?Sized>(
    s: &mut S,
    (x0, y, angle): (f64, f64, f64),
    u: f64,
    (t_rec, t_end): (f64, f64),
    total: bool,
) -> (Vec<f64>, Vec<f64>) {
    let (mut t, mut f) = (Vec::new(), Vec::new());
    while s.t() < t_end {
        s.set_pose(0, Pose::moving(x0 + u * s.t(), y, angle, (u, 0.0, 0.0)))
            .expect("towed body inside the domain");
        s.step_towards(t_end).expect("finite step");
        if s.t() > t_rec {
            t.push(s.t());
            let bf = s.body_forces(0).expect("body 0");
            f.push(-(bf.penalization[0] + if total { bf.projection[0] } else { 0.0 }));
        }
    }
    (t, f)
}

/// Mean of `x` and its spread `(max − min)/mean` (the body-representation study's measure of
/// how much a force depends on where the body sits in a cell).
pub fn mean_and_spread(x: &[f64]) -> (f64, f64) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &c| {
            (l.min(c), h.max(c))
        });
    (m, (hi - lo) / m)
}
