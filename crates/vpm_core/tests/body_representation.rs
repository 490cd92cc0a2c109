//! The body representation (docs/fluid.md, "Body representation"): the default mask
//! `w = mollify(d + δ, ε)`, `ε = 2√2 h`, `δ = 0.35 ε`, with the update `u_λ = u + min(1, λfΔt) w
//! (u_s − u)` must make the forces independent of where the body sits relative to the cells.
//!
//! Fast: a Table II link moving across the paper's grid (force ripple at the cell-crossing
//! frequency). Slow (`--ignored`): the Re = 100 cylinder at D/h = 16 shifted by h/4 steps.
use std::f64::consts::PI;
use vpm_core::{FluidSolver, Grid, Params};

/// Table II link: a = 31.25 mm, b = 0.2a; speed 0.16 m/s, ν = 1e-4 m²/s (Re = U·2a/ν = 100).
const A: f64 = 0.03125;
const B: f64 = 0.2 * A;
const U: f64 = 0.16;
const NU: f64 = 1e-4;

/// The link at `angle` moving along +x at U through fluid at rest on `nx × nx/2` cells of the
/// paper's h = 2/512 m (2b/h = 3.2), `set_pose` every step. Returns the mean drag over
/// t ∈ (t_rec, t_rec + 20 crossings] and the amplitude of its component at the cell-crossing
/// frequency U/h (after removing a least-squares line).
fn moving_link(angle: f64, nx: usize, t_rec: f64) -> (f64, f64) {
    let h = 2.0 / 512.0;
    let g = Grid::new(nx, nx / 2, nx as f64 * h, nx as f64 * h / 2.0, (0.0, 0.0)).unwrap();
    let mut s = FluidSolver::new(g, Params::new(NU)).unwrap();
    let (x0, y) = (0.08, nx as f64 * h / 4.0 + 0.3 * h);
    s.add_ellipse(x0, y, A, B, angle, (U, 0.0, 0.0)).unwrap();
    let period = h / U;
    let t_end = t_rec + 20.0 * period;
    let (t, f) = vpm_core::fixtures::towed_drag(&mut s, (x0, y, angle), U, (t_rec, t_end), false);
    let n = t.len() as f64;
    let (tm, fm) = (t.iter().sum::<f64>() / n, f.iter().sum::<f64>() / n);
    let slope = t
        .iter()
        .zip(&f)
        .map(|(a, b)| (a - tm) * (b - fm))
        .sum::<f64>()
        / t.iter().map(|a| (a - tm).powi(2)).sum::<f64>();
    let w = 2.0 * PI / period;
    let (mut c, mut si) = (0.0, 0.0);
    for (&ti, &fi) in t.iter().zip(&f) {
        let r = fi - fm - slope * (ti - tm);
        c += r * (w * ti).cos();
        si += r * (w * ti).sin();
    }
    (fm, 2.0 * c.hypot(si) / n)
}

#[test]
fn moving_table_ii_link_force_has_no_cell_crossing_ripple() {
    // Measured (body_study cross, 256 × 128, 0.5 s window): < 0.3 % of the mean at 0°, 45°,
    // 90° with the default; the former implicit ε = 2√2 h mask: see docs/fluid.md.
    for deg in [0.0f64, 45.0, 90.0] {
        let (mean, amp) = moving_link(deg.to_radians(), 128, 0.3);
        println!("{deg}°: mean drag {mean:.5} N/m, ripple at U/h {amp:.2e} N/m");
        assert!(mean > 0.0, "{deg}°: drag {mean}");
        assert!(amp < 0.02 * mean, "{deg}°: ripple {amp} vs mean {mean}");
    }
}

/// Mean Cd over whole shedding periods in t ≥ 30 of the Re = 100 cylinder (D = 1, U = 1) at
/// D/h = 16 on 20 D × 5 D, 2.5 D behind the inflow, shifted by (sx, sy) cells; Δt_max = 2.8e-3
/// D/U (the production Δt_max = 1 ms at the paper's D = 0.06 m, U = 1/6 m/s).
fn cylinder_cd(sx: f64, sy: f64) -> f64 {
    let h = 1.0 / 16.0;
    let g = Grid::new(320, 80, 20.0, 5.0, (0.0, 0.0)).unwrap();
    let mut s = vpm_core::fixtures::unit_stream(g, 100.0, 2.8e-3);
    let (x, y) = (2.5 + sx * h, 2.5 + sy * h);
    s.add_circle(x, y, 0.5, (0.0, 0.0, 0.0)).unwrap();
    let (t, cd, cl) = vpm_core::fixtures::cylinder_history(&mut s, (x, y), 60.0, true);
    let ups: Vec<usize> = (1..t.len())
        .filter(|&k| t[k] >= 30.0 && cl[k - 1] < 0.0 && cl[k] >= 0.0)
        .collect();
    assert!(ups.len() >= 4, "no shedding: {} periods", ups.len());
    vpm_core::fixtures::trapezoid_mean(&t, &cd, ups[0], ups[ups.len() - 1])
}

#[test]
#[ignore = "≈ 5 min in release: cargo test --release -p vpm_core -- --ignored"]
fn cylinder_re100_mean_drag_is_invariant_to_sub_cell_shifts() {
    // Acceptance: spread ≤ 1 % over h/4 shifts in x and y (the former ε = h rows: 4.4 %).
    let cds: Vec<f64> = vpm_core::fixtures::SUB_CELL_SHIFTS
        .iter()
        .map(|&(sx, sy)| cylinder_cd(sx, sy))
        .collect();
    let (m, spread) = vpm_core::fixtures::mean_and_spread(&cds);
    println!("mean Cd {cds:.4?}: spread {:.2} %", 100.0 * spread);
    assert!(spread <= 0.01, "spread {spread} of {m}");
    assert!((m - 1.34).abs() < 0.06 * 1.34, "mean Cd {m}");
}
