//! The added-mass hook, exercised on an emulated partitioned coupling.
//!
//! A stand-in "fluid" returns, each step, the lagged added-mass reaction of the entrained fluid,
//! `fᵢⁿ = −m_f (vᵢⁿ − vᵢⁿ⁻¹)/Δt` (what projection forces (52) carry, one step late), plus a
//! constant drive. The physical answer is the chain with link mass `m + m_f` under the drive
//! alone. With `m_f = 3m` (Table II's ellipses have a normal added mass ≈ 5m) the explicit
//! coupling amplifies acceleration errors by −m_f/m per step and blows up; the added-mass
//! correction (`AddedMass { mass: m_f, correction: true }`) makes it track the physical answer.

use nalgebra::{DVector, Vector2};
use snake_mbs::{AddedMass, LinkGeometry, LinkLoads, SnakeMbs, State};

const N: usize = 6;
const DT: f64 = 1e-3;

fn start() -> State {
    State {
        p_cm: Vector2::zeros(),
        theta: DVector::from_fn(N, |i, _| 0.3 * (i as f64).sin()),
        p_cm_dot: Vector2::new(0.05, 0.0),
        theta_dot: DVector::from_fn(N, |i, _| 0.5 * (0.7 * i as f64).cos()),
    }
}

fn drive(k: usize) -> (Vec<f64>, Vec<f64>) {
    let t = (k as f64 + 0.5) * DT;
    let u = (0..N - 1)
        .map(|i| 2e-3 * (2.0 * std::f64::consts::PI * t - 1.0 * i as f64).sin())
        .collect();
    let fy = (0..N).map(|i| 5e-3 * (i as f64 - 2.5)).collect();
    (u, fy)
}

/// Run `steps` coupled steps; returns None if the run blew up.
fn coupled(mbs: &mut SnakeMbs, m_f: f64, steps: usize) -> Option<DVector<f64>> {
    let (mut vx0, mut vy0, mut w) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    let (mut vx1, mut vy1) = (vec![0.0; N], vec![0.0; N]);
    mbs.link_velocities_into(&mut vx0, &mut vy0, &mut w);
    let (mut fx, mut fy_fluid) = (vec![0.0; N], vec![0.0; N]);
    for k in 0..steps {
        let (u, fy_drive) = drive(k);
        let fy: Vec<f64> = (0..N).map(|i| fy_drive[i] + fy_fluid[i]).collect();
        let loads = LinkLoads {
            fx: &fx,
            fy: &fy,
            torque: &[],
        };
        if mbs.step(DT, loads, &u, 1).is_err() {
            return None;
        }
        mbs.link_velocities_into(&mut vx1, &mut vy1, &mut w);
        for i in 0..N {
            fx[i] = -m_f * (vx1[i] - vx0[i]) / DT;
            fy_fluid[i] = -m_f * (vy1[i] - vy0[i]) / DT;
        }
        vx0.copy_from_slice(&vx1);
        vy0.copy_from_slice(&vy1);
        if mbs.kinetic_energy() > 1e6 {
            return None;
        }
    }
    Some(mbs.state().theta.clone())
}

#[test]
fn added_mass_correction_stabilises_explicit_coupling() {
    let g = LinkGeometry::table_ii();
    let m_f = 3.0 * g.mass();
    let steps = 1000;

    // Physical reference: heavier links, drive only.
    let mut reference = SnakeMbs::new(N, g, AddedMass::new(m_f, 0.0, false).unwrap()).unwrap();
    reference.set_state(start()).unwrap();
    for k in 0..steps {
        let (u, fy) = drive(k);
        let loads = LinkLoads {
            fx: &[],
            fy: &fy,
            torque: &[],
        };
        reference.step(DT, loads, &u, 1).unwrap();
    }

    // Plain explicit coupling: unstable.
    let mut plain = SnakeMbs::new(N, g, AddedMass::default()).unwrap();
    plain.set_state(start()).unwrap();
    assert!(
        coupled(&mut plain, m_f, steps).is_none(),
        "explicit coupling should blow up"
    );

    // With the added-mass correction: stable and close to the physical answer.
    let mut corrected = SnakeMbs::new(N, g, AddedMass::new(m_f, 0.0, true).unwrap()).unwrap();
    corrected.set_state(start()).unwrap();
    let theta = coupled(&mut corrected, m_f, steps).expect("corrected coupling must stay bounded");
    let err = (&theta - &reference.state().theta).amax();
    let moved = (&reference.state().theta - &start().theta).amax();
    eprintln!("corrected vs reference: max |Δθ| = {err:e} (motion {moved:e})");
    assert!(err < 2e-3 * moved, "err {err:e} vs motion {moved:e}");
    let dp = (corrected.state().p_cm - reference.state().p_cm).amax();
    assert!(dp < 1e-4, "CM differs by {dp:e} m");
}
