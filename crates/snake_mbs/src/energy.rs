//! Mechanical energy, momenta and power of the chain.
//!
//! - Kinetic energy `T = ½ Σ (m |vᵢ|² + J θ̇ᵢ²) = ½ N m |ṗ_cm|² + ½ θ̇ᵀ M_θ θ̇` (the CM/shape split
//!   holds because `K e = 0`).
//! - Joint power `P = uᵀφ̇` with `φ = −Dθ` (power of `−Dᵀu` on θ̇: `θ̇ᵀ(−Dᵀu) = uᵀ(−Dθ̇)`).
//!   With `u` held constant over a step its exact work is `uᵀΔφ`.
//! - External power `Σ fᵢ·vᵢ + τᵢ θ̇ᵢ`; exact work over a step with constant loads `Σ fᵢ·Δpᵢ + τᵢΔθᵢ`.
//!
//! `m`, `J` are the inertias the model integrates (link plus any [`crate::AddedMass`]).

use nalgebra::Vector2;

/// `T = ½ Σ (m |vᵢ|² + J θ̇ᵢ²)` from link velocities.
pub fn kinetic_energy(mass: f64, inertia: f64, vx: &[f64], vy: &[f64], theta_dot: &[f64]) -> f64 {
    let mut t = 0.0;
    for i in 0..vx.len() {
        t += mass * (vx[i] * vx[i] + vy[i] * vy[i]) + inertia * theta_dot[i] * theta_dot[i];
    }
    0.5 * t
}

/// Linear momentum `Σ m vᵢ`.
pub fn linear_momentum(mass: f64, vx: &[f64], vy: &[f64]) -> Vector2<f64> {
    Vector2::new(vx.iter().sum::<f64>(), vy.iter().sum::<f64>()) * mass
}

/// Angular momentum about `origin`: `Σ m (pᵢ − o) × vᵢ + J θ̇ᵢ` (z component).
#[allow(clippy::too_many_arguments)]
pub fn angular_momentum(
    mass: f64,
    inertia: f64,
    x: &[f64],
    y: &[f64],
    vx: &[f64],
    vy: &[f64],
    theta_dot: &[f64],
    origin: Vector2<f64>,
) -> f64 {
    let mut l = 0.0;
    for i in 0..x.len() {
        let (rx, ry) = (x[i] - origin.x, y[i] - origin.y);
        l += mass * (rx * vy[i] - ry * vx[i]) + inertia * theta_dot[i];
    }
    l
}

/// Joint power `P = Σ uᵢ φ̇ᵢ` (W per unit depth).
pub fn joint_power(u: &[f64], phi_dot: &[f64]) -> f64 {
    u.iter().zip(phi_dot).map(|(a, b)| a * b).sum()
}
