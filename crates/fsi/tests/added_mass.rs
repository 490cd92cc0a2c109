//! The partitioned-coupling added-mass correction over MBS sub-steps.
//!
//! A straight Table II chain (`TableII` defaults: N = 8, a = 31.25 mm, b = 0.2a, c = 10 mm,
//! ρs = 997 kg/m², correction m_a = 2 kg/m per link and J_a = m_a l²/3 as `build_sim`) coasts
//! through still fluid (ρf = 997 kg/m³, ν = 1e-4 m²/s, LCFL = 0.1, Δt_max = 1 ms) on
//! [0, 2] × [0, 1] m: (a) along its axis, (b) broadside, (c) spinning about its CM; free joints, and
//! held straight by the in-loop joint controller. The fluid loads of a step (53a) carry the
//! entrained fluid's reaction to the previous fluid step's mean acceleration; the correction
//! `m_a āⁿ⁻¹` must be that mean, held over the `n_sub` MBS sub-steps (57) of the fluid step
//! (`SnakeMbs::begin_coupling_step`), or it stops cancelling the reaction. Before the fix (the
//! correction refreshed per sub-step) every n_sub = 10 case below at 256×128 ran away (T up to
//! 34–1650 T0); n_sub = 1 decayed.
//!
//! The physics the thresholds come from: released in fluid at rest, the chain first shares its
//! momentum with the entrained fluid (an abrupt drop of T: the potential-flow added mass of the
//! chain is ≈ 0.2 of its mass along the axis, ≈ 70× broadside, and ≈ 26× its rotational inertia
//! spinning), then viscous drag slows it further. So the kinetic energy T of the chain may never
//! exceed its start value, and after the drop it may not grow again.
//!
//! `cargo test --release -p fsi --test added_mass -- --nocapture` (prints the measured decay;
//! ~15 s for the four tests on two cores).

use fsi::{CoupledSim, Current, JointPd};
use nalgebra::Vector2;
use snake_mbs::{AddedMass, LinkGeometry, SnakeMbs};
use vpm_core::{FluidSolver, Grid, Params};

const N: usize = 8;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Coast {
    /// Along the body axis (links along x) at 0.1 m/s.
    Axial,
    /// Links along x, moving in y at 0.1 m/s.
    Broadside,
    /// Straight chain spinning about its CM, tip speed 0.1 m/s.
    Spin,
}

/// TableII's correction: `added_mass = 2` kg/m, `added_inertia = m_a l²/3`.
fn table_ii_added() -> AddedMass {
    let l = LinkGeometry::table_ii().half_length();
    AddedMass::new(2.0, 2.0 * l * l / 3.0, true).unwrap()
}

/// The coasting chain at (1, 0.5) m, `n_sub` sub-steps, free joints or (`pd`) the in-loop
/// `JointPd` of `TableII` (scale 0.005, Kφ1 = 100, Kφ2 = 2500, u_max = 100) with φd = 0.
fn coasting(nx: usize, n_sub: usize, how: Coast, pd: bool) -> CoupledSim {
    let grid = Grid::new(nx, nx / 2, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1e-4);
    p.rho_f = 997.0;
    p.dt_max = 1e-3;
    p.lcfl = 0.1;
    let fluid = FluidSolver::new(grid, p).unwrap();
    let geom = LinkGeometry::table_ii();
    let mut snake = SnakeMbs::new(N, geom, table_ii_added()).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(1.0, 0.5);
    let half = N as f64 * geom.half_length();
    match how {
        Coast::Axial => s.p_cm_dot = Vector2::new(0.1, 0.0),
        Coast::Broadside => s.p_cm_dot = Vector2::new(0.0, 0.1),
        Coast::Spin => s.theta_dot.fill(0.1 / half),
    }
    snake.set_state(s).unwrap();
    let mut c = CoupledSim::new(fluid, snake, Current::default()).unwrap();
    c.set_substeps(n_sub).unwrap();
    if pd {
        c.set_joint_pd(JointPd::new(N, 0.005, 100.0, 2500.0, 100.0).unwrap())
            .unwrap();
        let z = [0.0; N - 1];
        c.joint_pd_mut()
            .unwrap()
            .set_reference(0.0, &z, &z, &z)
            .unwrap();
    }
    c
}

/// Kinetic energy `(t, T)` of the chain (with the integrated inertias) after every 5 ms until
/// `t_end`, free joints or (`pd`) the in-loop `JointPd` holding it straight. Returns `T(0)` too.
fn coast(nx: usize, n_sub: usize, how: Coast, pd: bool, t_end: f64) -> (f64, Vec<(f64, f64)>) {
    let mut c = coasting(nx, n_sub, how, pd);
    let t0 = c.snake().kinetic_energy();
    let mut out = Vec::new();
    let n = (t_end / 5e-3).round() as usize;
    for k in 1..=n {
        let t_k = k as f64 * 5e-3;
        let ok = if pd {
            c.advance_pd(t_k).is_ok()
        } else {
            c.advance(t_k, &[0.0; N - 1]).is_ok()
        };
        let t = c.snake().kinetic_energy();
        if !ok || !t.is_finite() {
            out.push((t_k, f64::INFINITY));
            break;
        }
        out.push((c.t(), t));
        if t > 1e3 * t0 {
            break;
        }
    }
    (t0, out)
}

/// Time after which the momentum sharing with the entrained fluid is over (s). 0.1 s: with the
/// uniform 1 ms steps of the landing rule since commit 37a431e (before it, a 5 ms sample interval
/// whose end the clock missed by a rounding error took six steps of 0.83 ms) the broadside chain
/// still has a 3.5 % bump at 0.055 s, at 2.7e-4 T0, inside the sharing; from 0.1 s on every case
/// decays monotonically (`--nocapture` prints the measured decay).
const SHARED: f64 = 0.1;

/// The decay checks of one run; returns `T(t_end)/T0` (see the module docs):
/// - T never exceeds its start value;
/// - after [`SHARED`], T never rises more than 2 % above its running minimum (no growing mode);
/// - drag dissipates: `T(t_end) ≤ 0.9 T(SHARED)` (measured 0.50–0.80);
/// - `T(t_end)/T0 < final_max`.
fn check_decay(label: &str, t0: f64, s: &[(f64, f64)], t_end: f64, final_max: f64) -> f64 {
    let last = *s.last().unwrap();
    assert!(
        last.1.is_finite() && (last.0 - t_end).abs() < 1e-9,
        "{label}: the run stopped at t = {:.3} s (T/T0 = {:.3e})",
        last.0,
        last.1 / t0
    );
    let peak = s.iter().map(|x| x.1).fold(0.0, f64::max);
    assert!(peak <= t0, "{label}: T rose to {:.3e} T0", peak / t0);
    let mut t_shared = None;
    let mut running_min = f64::INFINITY;
    for &(t, e) in s.iter().filter(|x| x.0 >= SHARED - 1e-9) {
        t_shared.get_or_insert(e);
        assert!(
            e <= 1.02 * running_min,
            "{label}: T grew to {:.4e} T0 at t = {t:.3} s from a minimum of {:.4e} T0",
            e / t0,
            running_min / t0
        );
        running_min = running_min.min(e);
    }
    let t_shared = t_shared.unwrap();
    let fin = last.1 / t0;
    eprintln!(
        "{label}: T/T0 = {:.3e} at {SHARED} s, {fin:.3e} at {t_end} s (ratio {:.3})",
        t_shared / t0,
        last.1 / t_shared
    );
    assert!(
        last.1 <= 0.9 * t_shared,
        "{label}: T({t_end}) = {:.3} T({SHARED}): no viscous decay",
        last.1 / t_shared
    );
    assert!(fin < final_max, "{label}: T/T0 = {fin:.3e} at the end");
    fin
}

/// Both grids (256×128 for 0.5 s, 512×256 for 0.2 s), n_sub = 1 and 10: decay, and sub-stepping
/// does not change the coupled answer (free joints: the held loads and correction make the
/// sub-steps pure refinement of the MBS integration; T(t_end) agrees to 2 %).
fn check_motion(how: Coast, final_max: f64) {
    for (nx, t_end) in [(256, 0.5), (512, 0.2)] {
        let mut fin = [0.0; 2];
        for (k, n_sub) in [1, 10].into_iter().enumerate() {
            let (t0, s) = coast(nx, n_sub, how, false, t_end);
            let label = format!("{how:?} {nx}x{} n_sub = {n_sub}", nx / 2);
            fin[k] = check_decay(&label, t0, &s, t_end, final_max);
        }
        assert!(
            (fin[1] - fin[0]).abs() <= 0.02 * fin[0],
            "{how:?} {nx}: n_sub = 10 gives T/T0 = {:.4e}, n_sub = 1 {:.4e}",
            fin[1],
            fin[0]
        );
    }
}

/// (a) Along the axis: the chain's own added mass is small, the early drop of T (to 3–9 % at
/// 20 ms) is the impulsively started boundary layer of the thin, mollified links. Measured
/// T/T0 at t_end: 1.80e-2 (256, 0.5 s), 4.82e-2 (512, 0.2 s) for both n_sub; before the fix
/// n_sub = 10 at 256×128 ran away at t ≈ 0.18 s (T = 84 T0 at 0.2 s).
#[test]
fn chain_coasting_along_its_axis_decays_for_one_and_ten_substeps() {
    check_motion(Coast::Axial, 0.1);
}

/// (b) Broadside: the potential-flow added mass of the 0.66 m chain, ρπ(L/2)² ≈ 340 kg/m, is ≈ 70×
/// its mass, so T drops at once to O(1e-4–1e-3) T0. Measured T/T0 at t_end: 1.15e-4 (256),
/// 5.36e-4 (512) for both n_sub; before the fix n_sub = 10 at 256×128 rose to 34 T0.
#[test]
fn chain_coasting_broadside_decays_for_one_and_ten_substeps() {
    check_motion(Coast::Broadside, 5e-3);
}

/// (c) Spinning about the CM (tip speed 0.1 m/s): added inertia ρπ(L/2)⁴/8 ≈ 4.6 kg·m²/m against
/// the chain's 0.18. Measured T/T0 at t_end: 4.80e-4 (256), 1.84e-3 (512) for both n_sub; before
/// the fix n_sub = 10 at 256×128 rose to 570 T0.
#[test]
fn chain_spinning_about_its_cm_decays_for_one_and_ten_substeps() {
    check_motion(Coast::Spin, 1e-2);
}

/// The production set-up: the in-loop joint controller (TableII gains, closed per sub-step, φd = 0)
/// holding the chain straight, n_sub = 10, 256×128, 0.5 s, all three motions. Before the fix all
/// three ran away (T up to 1e2–1.5e3 T0, joint angles up to 2 rad).
#[test]
fn chain_held_straight_by_the_joint_controller_decays_with_ten_substeps() {
    for (how, final_max) in [
        (Coast::Axial, 0.1),
        (Coast::Broadside, 5e-3),
        (Coast::Spin, 1e-2),
    ] {
        let (t0, s) = coast(256, 10, how, true, 0.5);
        check_decay(&format!("{how:?} 256x128 JointPd"), t0, &s, 0.5, final_max);
    }
}
