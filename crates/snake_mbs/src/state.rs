//! The MBS state `(p_cm, θ, ṗ_cm, θ̇)` of eq. (57) and the paper's generalised coordinates
//! `q = [p_x, p_y, θ₁, φ₁ … φ_{N−1}]` (eqs. 59–61: `q₁, q₂` are the CM position, `θ = H_φ q₃..`).

use nalgebra::{DVector, Vector2};

use crate::error::{check_slice, MbsError};
use crate::kinematics::{joint_angles, link_angles};

/// Absolute link angles θ ∈ Rᴺ and CM position p_cm, with their rates.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Centre of mass of the whole snake, m.
    pub p_cm: Vector2<f64>,
    /// Absolute link angles θᵢ (rad), tail (1) to head (N).
    pub theta: DVector<f64>,
    /// CM velocity, m/s.
    pub p_cm_dot: Vector2<f64>,
    /// Link angular velocities θ̇ᵢ, rad/s.
    pub theta_dot: DVector<f64>,
}

impl State {
    /// Straight snake at rest along the x axis, CM at the origin.
    pub fn straight(n: usize) -> Self {
        Self {
            p_cm: Vector2::zeros(),
            theta: DVector::zeros(n),
            p_cm_dot: Vector2::zeros(),
            theta_dot: DVector::zeros(n),
        }
    }

    /// Number of links.
    pub fn n_links(&self) -> usize {
        self.theta.len()
    }

    /// Check lengths against `n` and that every entry is finite.
    pub fn validate(&self, n: usize) -> Result<(), MbsError> {
        check_slice("p_cm", self.p_cm.as_slice(), 2)?;
        check_slice("theta", self.theta.as_slice(), n)?;
        check_slice("p_cm_dot", self.p_cm_dot.as_slice(), 2)?;
        check_slice("theta_dot", self.theta_dot.as_slice(), n)?;
        Ok(())
    }

    /// `true` if every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.p_cm.iter().all(|v| v.is_finite())
            && self.p_cm_dot.iter().all(|v| v.is_finite())
            && self.theta.iter().all(|v| v.is_finite())
            && self.theta_dot.iter().all(|v| v.is_finite())
    }

    /// Copy `other` into `self` without reallocating (same N).
    pub fn copy_from(&mut self, other: &State) {
        self.p_cm = other.p_cm;
        self.p_cm_dot = other.p_cm_dot;
        self.theta.copy_from(&other.theta);
        self.theta_dot.copy_from(&other.theta_dot);
    }

    /// Paper's generalised coordinates and rates: `q = [p_x, p_y, θ₁, φ]`, `φᵢ = θᵢ₊₁ − θᵢ`.
    pub fn generalized(&self) -> (DVector<f64>, DVector<f64>) {
        let n = self.n_links();
        let mut q = DVector::zeros(n + 2);
        let mut qd = DVector::zeros(n + 2);
        q[0] = self.p_cm.x;
        q[1] = self.p_cm.y;
        q[2] = self.theta[0];
        qd[0] = self.p_cm_dot.x;
        qd[1] = self.p_cm_dot.y;
        qd[2] = self.theta_dot[0];
        joint_angles(self.theta.as_slice(), &mut q.as_mut_slice()[3..]);
        joint_angles(self.theta_dot.as_slice(), &mut qd.as_mut_slice()[3..]);
        (q, qd)
    }

    /// Inverse of [`State::generalized`] (eq. 59–60: `θ = H_φ q₃..`).
    pub fn from_generalized(q: &[f64], q_dot: &[f64]) -> Result<Self, MbsError> {
        if q.len() < 4 {
            return Err(MbsError::LinkCount {
                given: q.len().saturating_sub(2),
            });
        }
        let n = q.len() - 2;
        check_slice("q", q, n + 2)?;
        check_slice("q_dot", q_dot, n + 2)?;
        let mut theta = DVector::zeros(n);
        let mut theta_dot = DVector::zeros(n);
        link_angles(q[2], &q[3..], theta.as_mut_slice());
        link_angles(q_dot[2], &q_dot[3..], theta_dot.as_mut_slice());
        Ok(Self {
            p_cm: Vector2::new(q[0], q[1]),
            theta,
            p_cm_dot: Vector2::new(q_dot[0], q_dot[1]),
            theta_dot,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generalized_round_trip() {
        let s = State {
            p_cm: Vector2::new(0.3, -0.1),
            theta: DVector::from_vec(vec![0.1, 0.4, -0.2, 0.0]),
            p_cm_dot: Vector2::new(1.0, 2.0),
            theta_dot: DVector::from_vec(vec![0.5, -0.5, 0.1, 0.2]),
        };
        let (q, qd) = s.generalized();
        assert!((q[3] - 0.3).abs() < 1e-15 && (q[4] + 0.6).abs() < 1e-15);
        let back = State::from_generalized(q.as_slice(), qd.as_slice()).unwrap();
        assert!((back.theta - &s.theta).norm() < 1e-15);
        assert!((back.theta_dot - &s.theta_dot).norm() < 1e-15);
        assert!(State::from_generalized(&[0.0; 3], &[0.0; 3]).is_err());
    }

    #[test]
    fn validate_names_the_field() {
        let mut s = State::straight(3);
        s.theta_dot[2] = f64::NAN;
        let e = s.validate(3).unwrap_err();
        assert!(e.to_string().starts_with("theta_dot[2]"), "{e}");
        assert!(State::straight(3).validate(4).is_err());
    }
}
