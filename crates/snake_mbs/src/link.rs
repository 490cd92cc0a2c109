//! Link geometry and inertia (Sec. VI-B, Table II).
//!
//! Each link is an ellipse with semi-axes `a` (along the link) and `b` (across). The joints sit a gap
//! `c` beyond each tip, so the joint-to-CM distance used in eqs. (57)–(61) is the half link length
//! `l = a + c`. Per unit depth (2D): `m = ρs π a b`, `J = m (a² + b²) / 4`.
//! Table II: a = 0.03125 m, b = 0.2a, c = 0.01 m, ρs = 997 kg/m² ⇒ m = 0.612 kg (printed 0.61 kg).

use crate::error::{check_non_negative, check_positive, MbsError};

/// Geometry and density of one (identical) link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkGeometry {
    /// Semi-axis along the link (m).
    pub a: f64,
    /// Semi-axis across the link (m).
    pub b: f64,
    /// Gap between an ellipse tip and the joint (m).
    pub c: f64,
    /// Density per unit depth (kg/m²).
    pub rho_s: f64,
}

impl LinkGeometry {
    /// Checked constructor: `a, b, rho_s > 0`, `c >= 0`, all finite.
    pub fn new(a: f64, b: f64, c: f64, rho_s: f64) -> Result<Self, MbsError> {
        check_positive("a", a)?;
        check_positive("b", b)?;
        check_non_negative("c", c)?;
        check_positive("rho_s", rho_s)?;
        Ok(Self { a, b, c, rho_s })
    }

    /// Table II: a = 0.03125 m, b = 0.2a, c = 0.01 m, ρs = 997 kg/m².
    pub fn table_ii() -> Self {
        Self {
            a: 0.031_25,
            b: 0.2 * 0.031_25,
            c: 0.01,
            rho_s: 997.0,
        }
    }

    /// Half link length `l = a + c` (joint to link CM), m.
    pub fn half_length(&self) -> f64 {
        self.a + self.c
    }

    /// Link mass per unit depth `m = ρs π a b`, kg.
    pub fn mass(&self) -> f64 {
        self.rho_s * std::f64::consts::PI * self.a * self.b
    }

    /// Moment of inertia about the link CM per unit depth `J = m (a² + b²) / 4`, kg·m².
    pub fn inertia(&self) -> f64 {
        self.mass() * (self.a * self.a + self.b * self.b) / 4.0
    }
}

/// Optional extra inertia per link, added to `m` and `J` in eqs. (57)–(58) (docs/mbs.md, coupling
/// stability).
///
/// The mechanism: with `mass = m_a` and `inertia = J_a` the model integrates
/// `(m + m_a)` and `(J + J_a)` in place of `m` and `J` (isotropic translational added mass, so the
/// CM/shape split of eq. (57) still holds). Two uses:
/// - `correction = false`: the extra inertia is physical (e.g. an added-mass estimate when the
///   forces come from a model that carries no fluid inertia).
/// - `correction = true` (added-mass correction for partitioned coupling): each step adds
///   `m_a ẍᵢⁿ⁻¹` and `J_a θ̈ᵢⁿ⁻¹` (the link accelerations at the end of the previous step) to the
///   applied loads, so `(m + m_a) aⁿ = F + m_a aⁿ⁻¹`. When the fluid forces contain the lagged
///   reaction `−m_a aⁿ⁻¹` of the entrained fluid, this turns the explicit coupling into
///   `(m + m_a) aⁿ = F_other`, removing the added-mass instability of light/neutrally buoyant
///   links; for smooth motion (aⁿ ≈ aⁿ⁻¹) it changes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AddedMass {
    /// Translational added mass per link, kg per unit depth (isotropic).
    pub mass: f64,
    /// Rotational added inertia per link, kg·m² per unit depth.
    pub inertia: f64,
    /// Compensate with the previous step's accelerations (see type docs).
    pub correction: bool,
}

impl AddedMass {
    /// Checked constructor (`mass, inertia >= 0`, finite).
    pub fn new(mass: f64, inertia: f64, correction: bool) -> Result<Self, MbsError> {
        check_non_negative("added_mass", mass)?;
        check_non_negative("added_inertia", inertia)?;
        Ok(Self {
            mass,
            inertia,
            correction,
        })
    }

    /// Potential-flow added mass of an ellipse per unit depth for fluid density `rho_f`:
    /// normal `ρf π a²`, tangential `ρf π b²`, rotational `ρf π (a² − b²)² / 8`. The model only
    /// takes an isotropic translational term, so this returns the mean of the normal and
    /// tangential values as `mass` (an estimate, not exact for anisotropic motion).
    pub fn ellipse_estimate(geom: &LinkGeometry, rho_f: f64) -> Self {
        let (a, b) = (geom.a, geom.b);
        let pi = std::f64::consts::PI;
        let d = a * a - b * b;
        Self {
            mass: 0.5 * rho_f * pi * (a * a + b * b),
            inertia: rho_f * pi * d * d / 8.0,
            correction: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ii_mass_matches_printed_value() {
        let g = LinkGeometry::table_ii();
        assert!((g.mass() - 0.61).abs() < 0.005, "m = {}", g.mass());
        assert!((g.half_length() - 0.041_25).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_geometry() {
        assert!(LinkGeometry::new(0.0, 0.1, 0.0, 1.0).is_err());
        assert!(LinkGeometry::new(0.1, -0.1, 0.0, 1.0).is_err());
        assert!(LinkGeometry::new(0.1, 0.1, -0.1, 1.0).is_err());
        assert!(LinkGeometry::new(0.1, 0.1, 0.0, f64::NAN).is_err());
        assert!(AddedMass::new(-1.0, 0.0, false).is_err());
    }
}
