//! The joint law (13) closed inside the coupled loop, at every MBS sub-step of every fluid step.
//!
//! Eq. (13) without the drag-cancellation terms (Sec. VI-C (i)):
//! `u = m (DDᵀ)⁻¹ [φ̈d − Kφ1 (φ̇ − φ̇d) − Kφ2 (φ − φd)]`, saturated at `±u_max`, with the joint
//! angles `φᵢ = θᵢ₊₁ − θᵢ` of (59)–(60) read from the MBS state (57).

use snake_mbs::SnakeMbs;

use crate::error::FsiError;

/// Joint controller (13) evaluated inside the coupled loop at every fluid step, without the drag
/// cancellation terms (Sec. VI-C (i)): `u = m (DDᵀ)⁻¹ [φ̈d − Kφ1 (φ̇ − φ̇d) − Kφ2 (φ − φd)]`.
///
/// The references are given at `t0` with their first two derivatives and extrapolated to second
/// order inside the control period, so the stiff joint loop is closed at the fluid rate while the
/// outer (Python) loops run once per control period.
#[derive(Debug, Clone)]
pub struct JointPd {
    /// `m (DDᵀ)⁻¹`, row-major (N−1)×(N−1).
    scale: Vec<f64>,
    kp: f64,
    kd: f64,
    t0: f64,
    phi_d: Vec<f64>,
    phi_d_dot: Vec<f64>,
    phi_d_ddot: Vec<f64>,
    u_max: f64,
    // scratch
    phi: Vec<f64>,
    phi_dot: Vec<f64>,
    ubar: Vec<f64>,
}

impl JointPd {
    /// Joint law with model mass `m`, gains `Kφ1 = kd`, `Kφ2 = kp`, torque bound `u_max`.
    pub fn new(n_links: usize, m: f64, kd: f64, kp: f64, u_max: f64) -> Result<Self, FsiError> {
        for (name, v) in [("m", m), ("k_phi1", kd), ("k_phi2", kp), ("u_max", u_max)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FsiError::Invalid {
                    name,
                    value: v,
                    allowed: "finite and > 0",
                });
            }
        }
        let mats = snake_mbs::SnakeMatrices::new(n_links).map_err(|e| FsiError::Mbs(e.into()))?;
        let n = n_links - 1;
        let scale = (0..n * n)
            .map(|k| m * mats.ddt_inv[(k / n, k % n)])
            .collect();
        let z = || vec![0.0; n];
        Ok(Self {
            scale,
            kp,
            kd,
            t0: 0.0,
            phi_d: z(),
            phi_d_dot: z(),
            phi_d_ddot: z(),
            u_max,
            phi: z(),
            phi_dot: z(),
            ubar: z(),
        })
    }

    /// Number of joints N−1 the law drives.
    pub fn n_joints(&self) -> usize {
        self.phi.len()
    }

    /// New references `φd, φ̇d, φ̈d` valid from time `t0`.
    pub fn set_reference(
        &mut self,
        t0: f64,
        phi_d: &[f64],
        phi_d_dot: &[f64],
        phi_d_ddot: &[f64],
    ) -> Result<(), FsiError> {
        let n = self.phi_d.len();
        for (name, v) in [
            ("phi_d", phi_d),
            ("phi_d_dot", phi_d_dot),
            ("phi_d_ddot", phi_d_ddot),
        ] {
            if v.len() != n {
                return Err(FsiError::Invalid {
                    name,
                    value: v.len() as f64,
                    allowed: "of length N-1",
                });
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(FsiError::Invalid {
                    name,
                    value: *x,
                    allowed: "finite",
                });
            }
        }
        self.t0 = t0;
        self.phi_d.copy_from_slice(phi_d);
        self.phi_d_dot.copy_from_slice(phi_d_dot);
        self.phi_d_ddot.copy_from_slice(phi_d_ddot);
        Ok(())
    }

    /// Torques (13) for the snake's current state at time `t`, written into `u`; saturated at
    /// ±u_max. The references are extrapolated from `t0` to second order:
    /// `φd(t) = φd + φ̇d τ + ½ φ̈d τ²`, `φ̇d(t) = φ̇d + φ̈d τ`, `τ = t − t0`.
    pub(crate) fn torques(&mut self, snake: &SnakeMbs, t: f64, u: &mut [f64]) {
        let th = snake.state().theta.as_slice();
        let thd = snake.state().theta_dot.as_slice();
        snake_mbs::kinematics::joint_angles(th, &mut self.phi);
        snake_mbs::kinematics::joint_angles(thd, &mut self.phi_dot);
        let tau = t - self.t0;
        for i in 0..self.phi.len() {
            let (p, v, a) = (self.phi_d[i], self.phi_d_dot[i], self.phi_d_ddot[i]);
            let pd = p + v * tau + 0.5 * a * tau * tau;
            let vd = v + a * tau;
            self.ubar[i] = a - self.kd * (self.phi_dot[i] - vd) - self.kp * (self.phi[i] - pd);
        }
        let n = self.phi.len();
        for (i, ui) in u.iter_mut().enumerate() {
            let row = &self.scale[i * n..(i + 1) * n];
            let v: f64 = row.iter().zip(&self.ubar).map(|(s, b)| s * b).sum();
            *ui = v.clamp(-self.u_max, self.u_max);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DVector, Vector2};
    use snake_mbs::{AddedMass, LinkGeometry, State};

    /// A 3-link chain with θ = (0, 0.1, 0.3), θ̇ = (0, 1, 1): φ = (0.1, 0.2), φ̇ = (1, 0).
    fn chain() -> SnakeMbs {
        let mut s = SnakeMbs::new(3, LinkGeometry::table_ii(), AddedMass::default()).unwrap();
        s.set_state(State {
            p_cm: Vector2::new(0.5, 0.5),
            theta: DVector::from_vec(vec![0.0, 0.1, 0.3]),
            p_cm_dot: Vector2::zeros(),
            theta_dot: DVector::from_vec(vec![0.0, 1.0, 1.0]),
        })
        .unwrap();
        s
    }

    fn close(u: &[f64], want: &[f64]) {
        for (a, b) in u.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{u:?} vs {want:?}");
        }
    }

    // N = 3: DDᵀ = [[2, −1], [−1, 2]], (DDᵀ)⁻¹ = ⅓ [[2, 1], [1, 2]]; m = 2, Kφ1 = 3, Kφ2 = 5.

    #[test]
    fn hand_computed_torque_at_the_reference_time() {
        let snake = chain();
        let mut pd = JointPd::new(3, 2.0, 3.0, 5.0, 100.0).unwrap();
        assert_eq!(pd.n_joints(), 2);
        pd.set_reference(0.0, &[0.0, 0.0], &[0.0, 0.0], &[1.0, 0.0])
            .unwrap();
        // ū = φ̈d − 3 (φ̇ − φ̇d) − 5 (φ − φd) = (1 − 3 − 0.5, −1) = (−2.5, −1)
        // u = 2 · ⅓ [[2, 1], [1, 2]] ū = ⅔ (−6, −4.5) = (−4, −3)
        let mut u = [0.0; 2];
        pd.torques(&snake, 0.0, &mut u);
        close(&u, &[-4.0, -3.0]);
        // Saturation at ±u_max, per joint.
        let mut sat = JointPd::new(3, 2.0, 3.0, 5.0, 3.5).unwrap();
        sat.set_reference(0.0, &[0.0, 0.0], &[0.0, 0.0], &[1.0, 0.0])
            .unwrap();
        sat.torques(&snake, 0.0, &mut u);
        close(&u, &[-3.5, -3.0]);
    }

    #[test]
    fn references_are_extrapolated_to_second_order_within_the_period() {
        let snake = chain();
        let mut pd = JointPd::new(3, 2.0, 3.0, 5.0, 100.0).unwrap();
        // Given at t0 = 1, evaluated at t = 1.5 (τ = 0.5): φd(τ) = (0.1 + 2·0.5, 0.2 + ½·0.8·0.25)
        // = (1.1, 0.3), φ̇d(τ) = (2, 0.4), φ̈d = (0, 0.8).
        pd.set_reference(1.0, &[0.1, 0.2], &[2.0, 0.0], &[0.0, 0.8])
            .unwrap();
        // ū = (0 − 3 (1 − 2) − 5 (0.1 − 1.1), 0.8 − 3 (0 − 0.4) − 5 (0.2 − 0.3)) = (8, 2.5)
        // u = ⅔ (2·8 + 2.5, 8 + 2·2.5) = ⅔ (18.5, 13)
        let mut u = [0.0; 2];
        pd.torques(&snake, 1.5, &mut u);
        close(&u, &[37.0 / 3.0, 26.0 / 3.0]);
    }

    #[test]
    fn bad_gains_and_references_are_refused() {
        for (m, kd, kp, umax) in [
            (0.0, 1.0, 1.0, 1.0),
            (1.0, f64::NAN, 1.0, 1.0),
            (1.0, 1.0, -1.0, 1.0),
            (1.0, 1.0, 1.0, f64::INFINITY),
        ] {
            assert!(JointPd::new(3, m, kd, kp, umax).is_err());
        }
        assert!(JointPd::new(1, 1.0, 1.0, 1.0, 1.0).is_err());
        let mut pd = JointPd::new(3, 1.0, 1.0, 1.0, 1.0).unwrap();
        let e = pd.set_reference(0.0, &[0.0], &[0.0; 2], &[0.0; 2]);
        assert!(e.unwrap_err().to_string().contains("phi_d"));
        let e = pd.set_reference(0.0, &[0.0; 2], &[0.0, f64::NAN], &[0.0; 2]);
        assert!(e.unwrap_err().to_string().contains("phi_d_dot"));
    }
}
