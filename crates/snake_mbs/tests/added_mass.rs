//! The added-mass hook, exercised on an emulated partitioned coupling.
//!
//! A stand-in "fluid" returns, each step, the lagged added-mass reaction of the entrained fluid,
//! `fᵢⁿ = −m_f (vᵢⁿ − vᵢⁿ⁻¹)/Δt` (what projection forces (52) carry, one step late), plus a
//! constant drive. The physical answer is the chain with link mass `m + m_f` under the drive
//! alone. With `m_f = 3m` (Table II's ellipses have a normal added mass ≈ 5m) the explicit
//! coupling amplifies acceleration errors by −m_f/m per step and blows up; the added-mass
//! correction (`AddedMass { mass: m_f, correction: true }`) makes it track the physical answer.
//!
//! The second part holds the stand-in fluid's loads over a fluid step of `n_sub` MBS sub-steps with
//! the joint law closed per sub-step (what `fsi::CoupledSim` does): the correction held between
//! `begin_coupling_step` and `end_coupling_step` with the fluid step's mean accelerations
//! reproduces the physical chain to rounding for n_sub = 1 and 10, refreshing it per sub-step
//! blows up, and at a terminal velocity the correction vanishes (unbiased).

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

// ---------------------------------------------------------------------------------------------
// Sub-stepping: the correction held over the fluid step.

/// Stand-in fluid of a fluid step, evaluated from the link velocities at its start and held over
/// its sub-steps: the lagged added-mass reaction `−m_f āⁿ⁻¹`, `−J_f θ̈̄ⁿ⁻¹` (mean accelerations
/// of the previous fluid step, as (52) delivers them) plus an anisotropic linear drag
/// `−c_t (v·t̂) t̂ − c_n (v·n̂) n̂` that makes a gait swim.
struct Fluid {
    m_f: f64,
    j_f: f64,
    lag: bool,
    v_prev: [Vec<f64>; 3],
}

const CT: f64 = 0.5;
const CN: f64 = 5.0;

impl Fluid {
    fn new(m_f: f64, j_f: f64, lag: bool, mbs: &SnakeMbs) -> Self {
        let mut v_prev = [vec![0.0; N], vec![0.0; N], vec![0.0; N]];
        let [vx, vy, w] = &mut v_prev;
        mbs.link_velocities_into(vx, vy, w);
        Self {
            m_f,
            j_f,
            lag,
            v_prev,
        }
    }

    /// Loads `[fx, fy, torque]` for the fluid step starting now; the first step has no lag term.
    fn loads(&mut self, mbs: &SnakeMbs, first: bool, dt: f64, drive: &[f64]) -> [Vec<f64>; 3] {
        let (mut vx, mut vy, mut w) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
        mbs.link_velocities_into(&mut vx, &mut vy, &mut w);
        let th = mbs.state().theta.as_slice();
        let mut f = [vec![0.0; N], vec![0.0; N], vec![0.0; N]];
        for i in 0..N {
            let (s, c) = th[i].sin_cos();
            let (vt, vn) = (vx[i] * c + vy[i] * s, -vx[i] * s + vy[i] * c);
            f[0][i] = -CT * vt * c + CN * vn * s;
            f[1][i] = -CT * vt * s - CN * vn * c + drive[i];
            if self.lag && !first {
                f[0][i] -= self.m_f * (vx[i] - self.v_prev[0][i]) / dt;
                f[1][i] -= self.m_f * (vy[i] - self.v_prev[1][i]) / dt;
                f[2][i] -= self.j_f * (w[i] - self.v_prev[2][i]) / dt;
            }
        }
        self.v_prev = [vx, vy, w];
        f
    }
}

/// Joint PD on a travelling-wave gait, evaluated before every sub-step (as the coupled solver's
/// in-loop joint law): `u = −kp (φ − φd(t)) − kd φ̇`.
fn gait_torques(mbs: &SnakeMbs, t: f64, u: &mut [f64]) {
    let phi = mbs.joint_angles();
    let phi_dot = mbs.joint_velocities();
    for i in 0..N - 1 {
        let pd = 0.5 * (2.0 * std::f64::consts::PI * t - 1.0 * i as f64).sin();
        u[i] = -0.05 * (phi[i] - pd) - 2e-3 * phi_dot[i];
    }
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Hold {
    /// `begin_coupling_step`, `n_sub` calls of `step(h, …, 1)` with the torques recomputed,
    /// `end_coupling_step` (what `CoupledSim` does).
    Coupling,
    /// One `step(dt, …, n_sub)` per fluid step (torques held).
    Standalone,
    /// `n_sub` calls of `step(h, …, 1)` without begin/end: each sub-step refreshes the correction
    /// (the former coupled loop).
    PerSubStep,
}

/// `steps` fluid steps of `DT` with `n_sub` sub-steps; drive `fy` per link held; returns the
/// states after each fluid step, or None if the run blew up.
fn run(
    mbs: &mut SnakeMbs,
    fluid: &mut Fluid,
    hold: Hold,
    n_sub: usize,
    steps: usize,
    fy: &[f64],
) -> Option<Vec<State>> {
    let h = DT / n_sub as f64;
    let mut u = vec![0.0; N - 1];
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let [fx, fy, tq] = fluid.loads(mbs, k == 0, DT, fy);
        let loads = LinkLoads {
            fx: &fx,
            fy: &fy,
            torque: &tq,
        };
        let t0 = k as f64 * DT;
        let ok = match hold {
            Hold::Standalone => {
                gait_torques(mbs, t0, &mut u);
                mbs.step(DT, loads, &u, n_sub).is_ok()
            }
            Hold::Coupling | Hold::PerSubStep => {
                if hold == Hold::Coupling {
                    mbs.begin_coupling_step();
                }
                let mut ok = true;
                for s in 0..n_sub {
                    gait_torques(mbs, t0 + s as f64 * h, &mut u);
                    ok &= mbs.step(h, loads, &u, 1).is_ok();
                }
                mbs.end_coupling_step();
                ok
            }
        };
        let t = mbs.kinetic_energy();
        if !ok || !t.is_finite() || t > 1e6 {
            return None;
        }
        out.push(mbs.state().clone());
    }
    Some(out)
}

fn heavy(m_f: f64, j_f: f64, correction: bool) -> SnakeMbs {
    let mut s = SnakeMbs::new(
        N,
        LinkGeometry::table_ii(),
        AddedMass::new(m_f, j_f, correction).unwrap(),
    )
    .unwrap();
    s.set_state(start()).unwrap();
    s
}

/// With the correction held over the fluid step and refreshed with the fluid step's mean link
/// accelerations, the corrected loads are the physical ones exactly: `F − m_f ā + m_a ā = F` for
/// `m_a = m_f`. So the partitioned chain (m, lagged reaction of m_f = 3m, J_f = m_f l²/3)
/// reproduces the chain of mass m + m_f without lag to rounding, for n_sub = 1 and 10, with the
/// joint law closed per sub-step and in the standalone `step(dt, …, n_sub)`. Refreshing per
/// sub-step (the former coupled loop) makes n_sub = 10 blow up.
#[test]
fn held_mean_acceleration_correction_reproduces_the_physical_chain_for_any_substeps() {
    let g = LinkGeometry::table_ii();
    let (m_f, steps) = (3.0 * g.mass(), 1000);
    let j_f = m_f * g.half_length().powi(2) / 3.0;
    let fy = vec![0.0; N];
    for n_sub in [1, 10] {
        for hold in [Hold::Coupling, Hold::Standalone] {
            let mut r = heavy(m_f, j_f, false);
            let mut fr = Fluid::new(m_f, j_f, false, &r);
            let reference = run(&mut r, &mut fr, hold, n_sub, steps, &fy).unwrap();
            let mut c = heavy(m_f, j_f, true);
            let mut fc = Fluid::new(m_f, j_f, true, &c);
            let coupled = run(&mut c, &mut fc, hold, n_sub, steps, &fy)
                .expect("the held correction keeps the coupling bounded");
            let (mut dth, mut dp) = (0.0f64, 0.0f64);
            for (a, b) in coupled.iter().zip(&reference) {
                dth = dth.max((&a.theta - &b.theta).amax());
                dp = dp.max((a.p_cm - b.p_cm).amax());
            }
            let moved = (&reference[steps - 1].theta - &start().theta).amax();
            let swum = (reference[steps - 1].p_cm - start().p_cm).norm();
            eprintln!(
                "n_sub = {n_sub}, {hold:?}: max |Δθ| = {dth:.2e} rad (motion {moved:.2}), \
                 max |Δp_cm| = {dp:.2e} m (swum {swum:.3} m)"
            );
            assert!(moved > 0.3 && swum > 1e-3, "the gait moved the chain");
            assert!(
                dth < 1e-9 && dp < 1e-9,
                "n_sub = {n_sub}, {hold:?}: {dth:e} rad, {dp:e} m"
            );
        }
    }
    let mut c = heavy(m_f, j_f, true);
    let mut fc = Fluid::new(m_f, j_f, true, &c);
    assert!(
        run(&mut c, &mut fc, Hold::PerSubStep, 10, steps, &fy).is_none(),
        "refreshing the correction at every sub-step should undo it (n_sub = 10)"
    );
}

/// Unbiased at steady state: towed by a constant force against the linear drag, the partitioned
/// chain (n_sub = 10, joint law per sub-step on a straight reference) reaches the terminal
/// velocity F/c_n of the physical chain, and the held correction goes to zero.
#[test]
fn held_correction_is_unbiased_at_the_terminal_velocity() {
    let g = LinkGeometry::table_ii();
    let m_f = 3.0 * g.mass();
    let j_f = m_f * g.half_length().powi(2) / 3.0;
    let mut c = SnakeMbs::new(N, g, AddedMass::new(m_f, j_f, true).unwrap()).unwrap();
    let mut s = c.state().clone();
    s.p_cm_dot = Vector2::new(0.0, 0.02);
    c.set_state(s).unwrap();
    let mut fc = Fluid::new(m_f, j_f, true, &c);
    let f = 0.05;
    let fy = vec![f; N];
    // Straight chain: no gait (a zero reference), the PD only damps the joints.
    let mut u = vec![0.0; N - 1];
    let h = DT / 10.0;
    for k in 0..10_000 {
        let [fx, fy, tq] = fc.loads(&c, k == 0, DT, &fy);
        let loads = LinkLoads {
            fx: &fx,
            fy: &fy,
            torque: &tq,
        };
        c.begin_coupling_step();
        for _ in 0..10 {
            let phi = c.joint_angles();
            let phi_dot = c.joint_velocities();
            for i in 0..N - 1 {
                u[i] = -0.05 * phi[i] - 2e-3 * phi_dot[i];
            }
            c.step(h, loads, &u, 1).unwrap();
        }
        c.end_coupling_step();
    }
    // Terminal velocity of the physical chain (mass m + m_f per link, drag c_n per link).
    let v_term = f / CN;
    let v = c.state().p_cm_dot;
    let (ax, ay, ath) = c.held_correction();
    let a_max = ax
        .iter()
        .chain(ay)
        .chain(ath)
        .fold(0.0f64, |m, a| m.max(a.abs()));
    eprintln!("v_cm = {v:?} vs F/c_n = {v_term}, held correction max |ā| = {a_max:e}");
    // Relaxation time (m + m_f)/c_n = 0.49 s: after 10 s the transient is e^-20 = 1.4e-9 of 0.01 m/s.
    assert!(
        (v.y - v_term).abs() < 1e-8 * v_term,
        "v_y = {} vs {v_term}",
        v.y
    );
    assert!(v.x.abs() < 1e-12, "v_x = {}", v.x);
    assert!(a_max < 1e-9, "correction at steady state {a_max:e}");
}
