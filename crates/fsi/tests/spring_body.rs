//! Elastically mounted bodies in the coupled solver: analytic references.
//!
//! A circle of diameter D = 0.1 m on a transverse spring in still water (ρf = 1000 kg/m³,
//! ν = 1e-5 m²/s), released from y = y₀ + 0.1 D, oscillates at the in-fluid natural frequency
//! `f = √(k / (m + m_a)) / 2π` with the potential-flow added mass `m_a = ρf π D²/4` (the Stokes
//! layer adds ≈ 4/√(π β) ≈ 7 % of m_a at the Stokes number β = D² f/ν = 1000, i.e. ≈ +1 % in
//! the period). Mass ratios m* = m/m_a = 2 and 0.5, with and without the added-mass correction.
//!
//! `cargo test --release -p fsi --test spring_body -- --nocapture`

use fsi::{Current, Placement, SpringMount, SpringSim};
use std::f64::consts::PI;
use vpm_core::{FluidSolver, Grid, Params, Shape};

const D: f64 = 0.1;
const RHO: f64 = 1000.0;

/// Period (s) of the free oscillation from upward zero crossings of y − y₀ over `periods`
/// expected periods, and the ratio of the last to the first amplitude.
fn free_period(m_star: f64, correction: bool, d_over_h: usize, periods: f64) -> (f64, f64) {
    let n = 8 * d_over_h; // 8 D × 8 D
    let l = 8.0 * D;
    let g = Grid::new(n, n, l, l, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1e-5);
    p.rho_f = RHO;
    p.dt_max = 2e-3;
    let fluid = FluidSolver::new(g, p).unwrap();
    let mut sim = SpringSim::new(fluid, Current::default()).unwrap();
    let ma = RHO * PI * D * D / 4.0;
    let m = m_star * ma;
    let k = (m + ma) * (2.0 * PI).powi(2); // in-fluid period 1 s
    let shape = Shape::Circle { r: D / 2.0 };
    let mut mount = SpringMount::transverse(m, m * D * D / 8.0, k, 0.0);
    if correction {
        mount.added_mass = SpringMount::potential_added_mass(&shape, RHO).unwrap();
    }
    let y0 = l / 2.0;
    let b = sim
        .add_body(
            shape,
            mount,
            Placement {
                offset: [0.0, 0.1 * D, 0.0],
                ..Placement::at([l / 2.0, y0, 0.0])
            },
        )
        .unwrap();
    let (mut ts, mut ys) = (vec![0.0], vec![0.1 * D]);
    while sim.t() < periods {
        sim.step(None).unwrap();
        ts.push(sim.t());
        ys.push(sim.body(b).unwrap().position()[1] - y0);
        assert!(ys.last().unwrap().abs() < D, "ran away at t = {}", sim.t());
    }
    let mut up = vec![];
    for i in 1..ys.len() {
        if ys[i - 1] < 0.0 && ys[i] >= 0.0 {
            up.push(ts[i - 1] - ys[i - 1] * (ts[i] - ts[i - 1]) / (ys[i] - ys[i - 1]));
        }
    }
    assert!(up.len() >= 2, "fewer than two upward crossings: {up:?}");
    let period = (up[up.len() - 1] - up[0]) / (up.len() - 1) as f64;
    let last = ys[ys.len() * 2 / 3..]
        .iter()
        .fold(0.0f64, |a, &y| a.max(y.abs()));
    (period, last / (0.1 * D))
}

/// Measured (this test, `--nocapture`): period/expected at D/h = 16 → 32: m* = 2 without the
/// correction 1.0461 → 1.0232, with it 1.0459 → 1.0230, m* = 0.5 with it 1.0932 → 1.0468: first
/// order in h towards the in-fluid period (Richardson 1.000 for both mass ratios), far from the
/// vacuum period (0.816, 0.577) and from a doubly counted added mass (1.155, 1.414: the fluid
/// inside the penalized body is not counted as body mass). The amplitude decays (viscous and
/// numerical damping; 0.71–0.73 of the start after three periods at D/h = 32, m* = 2).
#[test]
fn a_mounted_circle_in_still_water_oscillates_at_the_in_fluid_natural_frequency() {
    for (m_star, corr) in [(2.0, false), (2.0, true), (0.5, true)] {
        let (t16, d16) = free_period(m_star, corr, 16, 3.2);
        let (t32, d32) = free_period(m_star, corr, 32, 3.2);
        let vac = (m_star / (m_star + 1.0)).sqrt();
        println!(
            "m* = {m_star}, correction {corr}: period at D/h = 16, 32: {t16:.4}, {t32:.4} s \
             (in fluid 1, vacuum {vac:.3}); late amplitude / start {d16:.3}, {d32:.3}"
        );
        let rich = 2.0 * t32 - t16;
        assert!(
            (t32 - 1.0).abs() < 0.05,
            "m* = {m_star}, correction {corr}: period {t32}"
        );
        assert!((rich - 1.0).abs() < 0.015, "extrapolated period {rich}");
        assert!(
            (t32 - 1.0).abs() < 0.6 * (t16 - 1.0).abs(),
            "converges: {t16} → {t32}"
        );
        assert!(
            d16 < 1.0 && d32 < 1.0,
            "the amplitude must not grow: {d16}, {d32}"
        );
    }
}
