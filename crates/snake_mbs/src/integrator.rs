//! Time integration of eq. (57) with loads held constant over the step.
//!
//! - `Rk4`: classical explicit Runge–Kutta on (θ, θ̇); 4 evaluations of θ̈ (one SPD solve each).
//!   Global error O(Δt⁴).
//! - `SemiImplicitEuler`: θ̇ⁿ⁺¹ = θ̇ⁿ + Δt θ̈(θⁿ, θ̇ⁿ), θⁿ⁺¹ = θⁿ + Δt θ̇ⁿ⁺¹; 1 evaluation,
//!   O(Δt), good long-time energy behaviour; meant for cheap sub-stepping, not for accuracy.
//!
//! The CM equation (57b) has constant acceleration over a step, so it is integrated exactly.

use crate::dynamics::{Dynamics, StepLoads, Workspace};
use crate::error::MbsError;
use crate::state::State;

/// Which time integrator [`crate::SnakeMbs::step`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Explicit classical RK4 (default).
    #[default]
    Rk4,
    /// Semi-implicit (symplectic-style) Euler.
    SemiImplicitEuler,
}

/// Stage buffers of the integrator, allocated once.
#[derive(Debug, Clone)]
pub struct Stages {
    th: Vec<f64>,
    om: Vec<f64>,
    al: Vec<f64>,
    acc_th: Vec<f64>,
    acc_om: Vec<f64>,
}

impl Stages {
    /// Buffers for `n` links.
    pub fn new(n: usize) -> Self {
        Self {
            th: vec![0.0; n],
            om: vec![0.0; n],
            al: vec![0.0; n],
            acc_th: vec![0.0; n],
            acc_om: vec![0.0; n],
        }
    }
}

/// Advance `state` by `h` under constant `loads`. Allocation-free.
pub fn advance(
    method: Integrator,
    dynamics: &Dynamics,
    ws: &mut Workspace,
    st: &mut Stages,
    loads: &StepLoads,
    state: &mut State,
    h: f64,
) -> Result<(), MbsError> {
    // (57b): constant acceleration, exact.
    let a = loads.p_ddot;
    state.p_cm += state.p_cm_dot * h + a * (0.5 * h * h);
    state.p_cm_dot += a * h;

    let n = dynamics.n;
    let theta = state.theta.as_mut_slice();
    let omega = state.theta_dot.as_mut_slice();
    match method {
        Integrator::SemiImplicitEuler => {
            dynamics.theta_ddot(ws, loads, theta, omega, &mut st.al)?;
            for i in 0..n {
                omega[i] += h * st.al[i];
                theta[i] += h * omega[i];
            }
        }
        Integrator::Rk4 => {
            // k1
            dynamics.theta_ddot(ws, loads, theta, omega, &mut st.al)?;
            for i in 0..n {
                st.acc_th[i] = omega[i];
                st.acc_om[i] = st.al[i];
                st.th[i] = theta[i] + 0.5 * h * omega[i];
                st.om[i] = omega[i] + 0.5 * h * st.al[i];
            }
            // k2, k3 (weights 2), k4 (weight 1)
            for (stage, next) in [(2.0, 0.5), (2.0, 1.0), (1.0, 0.0)] {
                dynamics.theta_ddot(ws, loads, &st.th, &st.om, &mut st.al)?;
                for i in 0..n {
                    st.acc_th[i] += stage * st.om[i];
                    st.acc_om[i] += stage * st.al[i];
                    if next > 0.0 {
                        st.th[i] = theta[i] + next * h * st.om[i];
                        st.om[i] = omega[i] + next * h * st.al[i];
                    }
                }
            }
            for i in 0..n {
                theta[i] += h / 6.0 * st.acc_th[i];
                omega[i] += h / 6.0 * st.acc_om[i];
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AddedMass, LinkGeometry, LinkLoads, SnakeMbs};
    use nalgebra::{DVector, Vector2};

    /// Free-floating motion (no loads) to t = 0.5 s; returns θ(t_end).
    fn run(method: Integrator, steps: usize) -> DVector<f64> {
        let n = 6;
        let mut s = SnakeMbs::new(n, LinkGeometry::table_ii(), AddedMass::default())
            .unwrap()
            .with_integrator(method);
        s.set_state(crate::State {
            p_cm: Vector2::zeros(),
            theta: DVector::from_fn(n, |i, _| 0.6 * (0.9 * i as f64).sin()),
            p_cm_dot: Vector2::zeros(),
            theta_dot: DVector::from_fn(n, |i, _| 4.0 * (1.7 * i as f64 + 0.3).cos()),
        })
        .unwrap();
        let dt = 0.5 / steps as f64;
        for _ in 0..steps {
            s.step(dt, LinkLoads::NONE, &[0.0; 5], 1).unwrap();
        }
        s.state().theta.clone()
    }

    fn observed_orders(method: Integrator, base: usize) -> Vec<f64> {
        let reference = run(Integrator::Rk4, 8192);
        let errs: Vec<f64> = [base, 2 * base, 4 * base]
            .iter()
            .map(|&k| (run(method, k) - &reference).amax())
            .collect();
        errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
    }

    /// RK4 on free-floating motion: observed order in [3.7, 4.3] for dt = 5, 2.5, 1.25 ms.
    #[test]
    fn rk4_converges_with_order_four() {
        let p = observed_orders(Integrator::Rk4, 100);
        eprintln!("RK4 observed orders {p:?}");
        assert!(p.iter().all(|&q| (3.7..4.3).contains(&q)), "{p:?}");
    }

    /// Semi-implicit Euler: first order (observed in [0.8, 1.2]).
    #[test]
    fn semi_implicit_euler_converges_with_order_one() {
        let p = observed_orders(Integrator::SemiImplicitEuler, 400);
        eprintln!("semi-implicit Euler observed orders {p:?}");
        assert!(p.iter().all(|&q| (0.8..1.2).contains(&q)), "{p:?}");
    }

    /// Sub-stepping n_sub × dt/n_sub is the same as n_sub separate steps of dt/n_sub.
    #[test]
    fn substeps_equal_smaller_steps() {
        let n = 4;
        let g = LinkGeometry::table_ii();
        let mut a = SnakeMbs::new(n, g, AddedMass::default()).unwrap();
        let mut b = SnakeMbs::new(n, g, AddedMass::default()).unwrap();
        let u = [1e-3, -2e-3, 5e-4];
        let fx = [0.01, 0.0, -0.01, 0.02];
        let loads = LinkLoads {
            fx: &fx,
            fy: &[],
            torque: &[],
        };
        a.step(4e-3, loads, &u, 4).unwrap();
        for _ in 0..4 {
            b.step(1e-3, loads, &u, 1).unwrap();
        }
        assert!((a.state().theta.clone() - &b.state().theta).amax() < 1e-15);
        assert!((a.state().p_cm - b.state().p_cm).amax() < 1e-15);
    }
}
