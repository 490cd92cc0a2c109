//! Kinematic maps of the chain: joint angles (59)–(60), link CM positions and velocities (61),
//! heading (62).
//!
//! Conventions (checked against the derivation of eq. (57), see `dynamics.rs`):
//! - Links are numbered tail (1) to head (N). The joint between links i and i+1 is the *front* tip
//!   of link i and the *rear* tip of link i+1: `pᵢ + l(cos θᵢ, sin θᵢ) = pᵢ₊₁ − l(cos θᵢ₊₁, sin θᵢ₊₁)`,
//!   i.e. `D x + l A cos θ = 0`, `D y + l A sin θ = 0`.
//! - Joint angle `φᵢ = θᵢ₊₁ − θᵢ = −(Dθ)ᵢ` (eq. 59–60: `θ = H_φ [θ₁; φ]`, `H_φ` lower-triangular ones).
//!   This is the coordinate conjugate to the joint torque `u` that enters eq. (57a) as `−Dᵀu`, so
//!   the joint power is `P = uᵀφ̇`. Note `Dθ = −φ`.

use nalgebra::{DMatrix, Vector2};

/// Eq. (59)–(60) inverse: `φᵢ = θᵢ₊₁ − θᵢ` for i = 1..N−1 (`phi.len() == theta.len() − 1`).
pub fn joint_angles(theta: &[f64], phi: &mut [f64]) {
    debug_assert_eq!(phi.len() + 1, theta.len());
    for (i, p) in phi.iter_mut().enumerate() {
        *p = theta[i + 1] - theta[i];
    }
}

/// Eq. (59)–(60): `θ = H_φ [θ₁; φ₁ … φ_{N−1}]`, i.e. `θᵢ = θ₁ + Σ_{k<i} φ_k` (cumulative sum).
pub fn link_angles(theta1: f64, phi: &[f64], theta: &mut [f64]) {
    debug_assert_eq!(phi.len() + 1, theta.len());
    theta[0] = theta1;
    for (i, p) in phi.iter().enumerate() {
        theta[i + 1] = theta[i] + p;
    }
}

/// Eq. (62): heading = mean link angle θ̄ = (1/N) Σ θᵢ (absolute angles, not wrapped).
pub fn heading(theta: &[f64]) -> f64 {
    theta.iter().sum::<f64>() / theta.len() as f64
}

/// Eq. (61): link CM positions `x = −l Kᵀ cos θ + e p_x`, `y = −l Kᵀ sin θ + e p_y`.
pub fn link_positions(
    k: &DMatrix<f64>,
    l: f64,
    p_cm: Vector2<f64>,
    theta: &[f64],
    x: &mut [f64],
    y: &mut [f64],
) {
    // Loop j outermost so each cos/sin is evaluated once (O(N) trig, O(N²) flops).
    x.fill(p_cm.x);
    y.fill(p_cm.y);
    for (j, th) in theta.iter().enumerate() {
        let (s, c) = th.sin_cos();
        for i in 0..theta.len() {
            // (Kᵀ)_{ij} = K_{ji}
            let kji = k[(j, i)];
            x[i] -= l * kji * c;
            y[i] -= l * kji * s;
        }
    }
}

/// Time derivative of eq. (61): `ẋ = l Kᵀ S_θ θ̇ + e ṗ_x`, `ẏ = −l Kᵀ C_θ θ̇ + e ṗ_y`.
pub fn link_velocities(
    k: &DMatrix<f64>,
    l: f64,
    p_cm_dot: Vector2<f64>,
    theta: &[f64],
    theta_dot: &[f64],
    vx: &mut [f64],
    vy: &mut [f64],
) {
    e_plus_kt(k, p_cm_dot, theta.len(), vx, vy, |j| {
        let (s, c) = theta[j].sin_cos();
        // ẏ's term −l C_θ θ̇ as a negated product: the same bits as subtracting it.
        (l * s * theta_dot[j], -(l * c * theta_dot[j]))
    });
}

/// Second time derivative of eq. (61):
/// `ẍ = l Kᵀ (C_θ θ̇² + S_θ θ̈) + e p̈_x`, `ÿ = l Kᵀ (S_θ θ̇² − C_θ θ̈) + e p̈_y`.
#[allow(clippy::too_many_arguments)]
pub fn link_accelerations(
    k: &DMatrix<f64>,
    l: f64,
    p_cm_ddot: Vector2<f64>,
    theta: &[f64],
    theta_dot: &[f64],
    theta_ddot: &[f64],
    ax: &mut [f64],
    ay: &mut [f64],
) {
    e_plus_kt(k, p_cm_ddot, theta.len(), ax, ay, |j| {
        let (s, c) = theta[j].sin_cos();
        let w2 = theta_dot[j] * theta_dot[j];
        (
            l * (c * w2 + s * theta_ddot[j]),
            l * (s * w2 - c * theta_ddot[j]),
        )
    });
}

/// `(x, y) = e b + Kᵀ g` with `g_j = g(j)` for the `n` links: the form of the derivatives of
/// (61), each `g(j)` (its trig) evaluated once.
#[inline]
fn e_plus_kt(
    k: &DMatrix<f64>,
    b: Vector2<f64>,
    n: usize,
    x: &mut [f64],
    y: &mut [f64],
    g: impl Fn(usize) -> (f64, f64),
) {
    x.fill(b.x);
    y.fill(b.y);
    for j in 0..n {
        let (gx, gy) = g(j);
        for i in 0..n {
            let kji = k[(j, i)];
            x[i] += kji * gx;
            y[i] += kji * gy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrices::SnakeMatrices;

    /// Independent forward kinematics: start at link 1's CM and walk joint by joint.
    fn chain_fk(l: f64, x1: f64, y1: f64, theta: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut x = vec![x1];
        let mut y = vec![y1];
        for i in 0..theta.len() - 1 {
            let jx = x[i] + l * theta[i].cos();
            let jy = y[i] + l * theta[i].sin();
            x.push(jx + l * theta[i + 1].cos());
            y.push(jy + l * theta[i + 1].sin());
        }
        (x, y)
    }

    fn test_angles(n: usize) -> Vec<f64> {
        (0..n).map(|i| 0.3 + 0.7 * (1.3 * i as f64).sin()).collect()
    }

    #[test]
    fn eq61_matches_link_by_link_forward_kinematics() {
        for n in [2, 3, 8, 10, 20] {
            let m = SnakeMatrices::new(n).unwrap();
            let l = 0.041_25;
            let th = test_angles(n);
            let (xf, yf) = chain_fk(l, 0.7, -0.2, &th);
            let p = Vector2::new(
                xf.iter().sum::<f64>() / n as f64,
                yf.iter().sum::<f64>() / n as f64,
            );
            let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
            link_positions(&m.k, l, p, &th, &mut x, &mut y);
            for i in 0..n {
                assert!((x[i] - xf[i]).abs() < 1e-14 && (y[i] - yf[i]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn eq61_velocities_match_finite_difference_of_chain() {
        let n = 8;
        let m = SnakeMatrices::new(n).unwrap();
        let l = 0.05;
        let th = test_angles(n);
        let om: Vec<f64> = (0..n).map(|i| 0.5 - 0.2 * i as f64).collect();
        let pd = Vector2::new(0.1, -0.3);
        let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
        link_velocities(&m.k, l, pd, &th, &om, &mut vx, &mut vy);
        let h = 1e-6;
        let pos = |t: f64| {
            let tt: Vec<f64> = th.iter().zip(&om).map(|(a, w)| a + w * t).collect();
            let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
            link_positions(&m.k, l, pd * t, &tt, &mut x, &mut y);
            (x, y)
        };
        let (xp, yp) = pos(h);
        let (xm, ym) = pos(-h);
        for i in 0..n {
            assert!(((xp[i] - xm[i]) / (2.0 * h) - vx[i]).abs() < 1e-8);
            assert!(((yp[i] - ym[i]) / (2.0 * h) - vy[i]).abs() < 1e-8);
        }
    }

    #[test]
    fn joint_angle_maps_are_inverse_and_heading_is_mean() {
        let th = test_angles(6);
        let mut phi = vec![0.0; 5];
        joint_angles(&th, &mut phi);
        assert!((phi[0] - (th[1] - th[0])).abs() < 1e-15);
        let mut back = vec![0.0; 6];
        link_angles(th[0], &phi, &mut back);
        for (a, b) in th.iter().zip(&back) {
            assert!((a - b).abs() < 1e-14);
        }
        // φ = −Dθ
        let m = SnakeMatrices::new(6).unwrap();
        let dth = &m.d * nalgebra::DVector::from_column_slice(&th);
        for i in 0..5 {
            assert!((dth[i] + phi[i]).abs() < 1e-14);
        }
        assert!((heading(&[0.1, 0.2, 0.6]) - 0.3).abs() < 1e-15);
    }
}
