//! Coupled-step properties on a coarse grid (fast in release, a few seconds in debug).

use fsi::{CoupledSim, Current, JointPd};
use nalgebra::Vector2;
use snake_mbs::{AddedMass, LinkGeometry, SnakeMbs};
use vpm_core::{FluidSolver, Grid, Params};

fn sim(nx: usize, added: AddedMass, v0: f64) -> CoupledSim {
    let grid = Grid::new(nx, nx / 2, 2.0, 1.0, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1e-4);
    p.rho_f = 997.0;
    let fluid = FluidSolver::new(grid, p).unwrap();
    let mut snake = SnakeMbs::new(8, LinkGeometry::table_ii(), added).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(1.0, 0.5);
    s.p_cm_dot = Vector2::new(v0, 0.0);
    snake.set_state(s).unwrap();
    CoupledSim::new(fluid, snake, Current::default()).unwrap()
}

#[test]
fn snake_at_rest_in_still_fluid_stays_at_rest() {
    let mut c = sim(128, AddedMass::default(), 0.0);
    c.advance(0.05, &[0.0; 7]).unwrap();
    let s = c.snake().state();
    assert!(
        s.p_cm_dot.norm() < 1e-12,
        "spurious motion {:?}",
        s.p_cm_dot
    );
    assert!((s.p_cm - Vector2::new(1.0, 0.5)).norm() < 1e-12);
}

#[test]
fn explicit_coupling_of_neutrally_buoyant_links_is_unstable_and_the_added_mass_correction_fixes_it()
{
    // Without the correction the lagged added-mass reaction of the entrained fluid makes the CM
    // velocity of a snake coasting through still fluid oscillate with growing amplitude; with it,
    // the velocity decays monotonically (the momentum is shared with the entrained fluid).
    let mut plain = sim(256, AddedMass::default(), 0.1);
    let mut max_plain: f64 = 0.0;
    for k in 1..=20 {
        if plain.advance(k as f64 * 1e-3, &[0.0; 7]).is_err() {
            max_plain = f64::INFINITY;
            break;
        }
        max_plain = max_plain.max(plain.snake().state().p_cm_dot.x.abs());
    }
    assert!(
        max_plain > 0.2,
        "expected the uncorrected coupling to blow up, max |v| = {max_plain}"
    );

    let mut fixed = sim(
        256,
        AddedMass::new(2.0, 2.0 * 0.041_25f64.powi(2) / 3.0, true).unwrap(),
        0.1,
    );
    for k in 1..=40 {
        fixed.advance(k as f64 * 2e-3, &[0.0; 7]).unwrap();
        let v = fixed.snake().state().p_cm_dot.x;
        // The coasting velocity drops at once (momentum shared with the entrained fluid) and then
        // stays bounded, positive and below the start value: no growing oscillation.
        assert!(
            v > 0.0 && v < 0.1,
            "corrected coupling must stay bounded: v = {v} at step {k}"
        );
    }
}

#[test]
fn in_loop_joint_controller_holds_the_gait_shape_and_rejects_bad_references() {
    let mut c = sim(
        256,
        AddedMass::new(2.0, 2.0 * 0.041_25f64.powi(2) / 3.0, true).unwrap(),
        0.0,
    );
    c.set_substeps(10).unwrap();
    let pd = JointPd::new(8, 0.005, 100.0, 2500.0, 100.0).unwrap();
    c.set_joint_pd(pd).unwrap();
    let target: Vec<f64> = (0..7).map(|i| 0.3 * (i as f64).sin()).collect();
    c.joint_pd_mut()
        .unwrap()
        .set_reference(0.0, &target, &[0.0; 7], &[0.0; 7])
        .unwrap();
    c.advance_pd(0.3).unwrap();
    let phi = c.snake().joint_angles();
    let err = phi
        .iter()
        .zip(&target)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 0.15, "joint error {err} rad after 0.3 s");
    let bad = c
        .joint_pd_mut()
        .unwrap()
        .set_reference(0.3, &[f64::NAN; 7], &[0.0; 7], &[0.0; 7]);
    assert!(bad.unwrap_err().to_string().contains("phi_d"));
    assert!(JointPd::new(8, -1.0, 1.0, 1.0, 1.0)
        .unwrap_err()
        .to_string()
        .contains("m must be"));
}

#[test]
fn control_periods_never_end_in_a_sliver_step() {
    // Two adaptive steps of Δt_max = 1 ms would leave 5e-11 s before t_end; a step that short
    // divides the projection momentum change (52) by 5e-11 s and kicks the links (this is what
    // stopped the 100 s runs at t ≈ 56 s, where rounding of t reached that size).
    let mut c = sim(128, AddedMass::default(), 0.0);
    let t_end = 2e-3 + 5e-11;
    let n = c.advance(t_end, &[0.0; 7]).unwrap();
    assert!((c.t() - t_end).abs() < 1e-15, "landed at {}", c.t());
    assert!(
        c.fluid().last_dt() > 1e-4,
        "last step {:e} s after {n} steps",
        c.fluid().last_dt()
    );
}
