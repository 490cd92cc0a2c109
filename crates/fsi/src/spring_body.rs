//! Elastically mounted rigid bodies: a circle or an ellipse with mass, inertia and a linear
//! spring–damper per degree of freedom (x, y, θ), two-way coupled to the fluid by the same
//! projection (52) + penalization (55) as the snake's links.
//!
//! Per free degree of freedom `qᵢ` (the centre `x`, `y` and the angle `θ`, world frame) the body
//! obeys
//!
//! ```text
//! (mᵢ + m_a,ᵢ) q̈ᵢ + cᵢ q̇ᵢ + kᵢ (qᵢ − q₀,ᵢ) = Fᵢ + m_a,ᵢ āᵢⁿ⁻¹
//! ```
//!
//! with `mᵢ` the mass (x, y) or the inertia about the centre (θ), `q₀` the anchor (spring rest
//! position), `Fᵢ` the hydrodynamic load of (53a) — projection force `F_projⁿ⁺¹` plus the previous
//! step's penalization force `F_penⁿ`, and the moment about the body centre — held over the fluid
//! step (53b), and `m_a,ᵢ āᵢⁿ⁻¹` the partitioned-coupling added-mass correction with the mean
//! acceleration of the previous fluid step (the rule and its justification are those of
//! `snake_mbs::AddedMass`: the fluid's lagged reaction answers that mean). With the load held, the
//! equation is linear with constant coefficients over the step and is integrated **exactly**
//! (matrix exponential of the augmented 3×3 system `(q, q̇, 1)`), so the structural part adds no
//! time-step limit and no numerical damping at any stiffness. A fixed degree of freedom stays at
//! its anchor with zero velocity.
//!
//! This is the elastically mounted cylinder that ref. \[2\] of the paper validated its solver on,
//! and the body of the transverse VIV benchmark of docs/bodies.md.

use nalgebra::Matrix3;
use vpm_core::{Flow, Pose, Shape};

use crate::error::FsiError;
use crate::loads::LinkLoad;

/// Mass, inertia, springs, dampers and added-mass correction of one mounted body.
/// Units per unit depth (2D): kg/m, kg·m²/m, N/m², N·s/m², N·m/(rad·m), N·m·s/(rad·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringMount {
    /// Body mass (kg/m), > 0.
    pub mass: f64,
    /// Moment of inertia about the body centre (kg·m²/m), > 0.
    pub inertia: f64,
    /// Spring stiffness per degree of freedom `[k_x, k_y, k_θ]`, ≥ 0 (0: no spring).
    pub stiffness: [f64; 3],
    /// Linear damping per degree of freedom `[c_x, c_y, c_θ]`, ≥ 0.
    pub damping: [f64; 3],
    /// Which degrees of freedom move `[x, y, θ]`; a fixed one stays at its anchor.
    pub free: [bool; 3],
    /// Added-mass correction per degree of freedom `[m_a,x, m_a,y, J_a]`, ≥ 0 (0: off). The
    /// potential-flow values of the shape ([`SpringMount::potential_added_mass`]) are the natural
    /// choice; they change the coupling's stability, not the physics at steady state.
    pub added_mass: [f64; 3],
}

impl SpringMount {
    /// Transverse-only mount (the VIV benchmark): free in y only, spring `k_y`, damper `c_y`,
    /// no added-mass correction.
    pub fn transverse(mass: f64, inertia: f64, k_y: f64, c_y: f64) -> Self {
        Self {
            mass,
            inertia,
            stiffness: [0.0, k_y, 0.0],
            damping: [0.0, c_y, 0.0],
            free: [false, true, false],
            added_mass: [0.0; 3],
        }
    }

    /// Potential-flow added mass of `shape` in fluid of density `rho_f`, as the per-degree-of-
    /// freedom correction `[m_a,x, m_a,y, J_a]`: circle `ρf π r²` (both directions), 0 in
    /// rotation; ellipse the mean of its normal and tangential values `ρf π (a² + b²)/2` (the
    /// world-frame directions turn with the body) and `ρf π (a² − b²)²/8` in rotation. `None`
    /// for other shapes.
    pub fn potential_added_mass(shape: &Shape, rho_f: f64) -> Option<[f64; 3]> {
        let pi = std::f64::consts::PI;
        match *shape {
            Shape::Circle { r } => {
                let m = rho_f * pi * r * r;
                Some([m, m, 0.0])
            }
            Shape::Ellipse { a, b } => {
                let m = 0.5 * rho_f * pi * (a * a + b * b);
                let d = a * a - b * b;
                Some([m, m, rho_f * pi * d * d / 8.0])
            }
            _ => None,
        }
    }

    /// Check every value (finite, in range); the error names the parameter.
    pub fn validate(&self) -> Result<(), FsiError> {
        let pos = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FsiError::Invalid {
                    name,
                    value: v,
                    allowed: "finite and > 0",
                })
            }
        };
        let nonneg = |name, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(FsiError::Invalid {
                    name,
                    value: v,
                    allowed: "finite and >= 0",
                })
            }
        };
        pos("mass", self.mass)?;
        pos("inertia", self.inertia)?;
        const K: [&str; 3] = ["stiffness[x]", "stiffness[y]", "stiffness[theta]"];
        const C: [&str; 3] = ["damping[x]", "damping[y]", "damping[theta]"];
        const A: [&str; 3] = ["added_mass[x]", "added_mass[y]", "added_mass[theta]"];
        for i in 0..3 {
            nonneg(K[i], self.stiffness[i])?;
            nonneg(C[i], self.damping[i])?;
            nonneg(A[i], self.added_mass[i])?;
        }
        Ok(())
    }

    /// Mass of degree of freedom `i` (mass for x and y, inertia for θ).
    fn inertia_of(&self, i: usize) -> f64 {
        if i < 2 {
            self.mass
        } else {
            self.inertia
        }
    }

    /// Undamped natural frequency of degree of freedom `i` in vacuum, `√(kᵢ/mᵢ)/(2π)` (Hz).
    pub fn natural_frequency(&self, i: usize) -> f64 {
        (self.stiffness[i] / self.inertia_of(i)).sqrt() / (2.0 * std::f64::consts::PI)
    }
}

/// One mounted body: its mount, anchor, state `(q, q̇)`, the held added-mass correction and the
/// hydrodynamic load of the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringBody {
    mount: SpringMount,
    anchor: [f64; 3],
    q: [f64; 3],
    v: [f64; 3],
    held: [f64; 3],
    body: usize,
    load: LinkLoad,
}

/// Exact solution over `dt` of `M q̈ + c q̇ + k q = g` (constant `g`) from `(q, v)`.
fn exact_step(m: f64, c: f64, k: f64, g: f64, q: f64, v: f64, dt: f64) -> (f64, f64) {
    // z = (q, v, 1), ż = A z; z(dt) = exp(A dt) z(0).
    #[rustfmt::skip]
    let a = Matrix3::new(
        0.0, 1.0, 0.0,
        -k / m, -c / m, g / m,
        0.0, 0.0, 0.0,
    ) * dt;
    let e = a.exp();
    (
        e[(0, 0)] * q + e[(0, 1)] * v + e[(0, 2)],
        e[(1, 0)] * q + e[(1, 1)] * v + e[(1, 2)],
    )
}

impl SpringBody {
    /// Index of this body in the fluid solver.
    pub fn fluid_body(&self) -> usize {
        self.body
    }

    /// The mount.
    pub fn mount(&self) -> &SpringMount {
        &self.mount
    }

    /// Anchor (spring rest pose) `[x, y, θ]`.
    pub fn anchor(&self) -> [f64; 3] {
        self.anchor
    }

    /// Pose `[x, y, θ]`.
    pub fn position(&self) -> [f64; 3] {
        self.q
    }

    /// Velocity `[ẋ, ẏ, θ̇]`.
    pub fn velocity(&self) -> [f64; 3] {
        self.v
    }

    /// Hydrodynamic load applied in the last step (53a), `[Fx, Fy, M]` split into projection and
    /// penalization parts, moment about the body centre.
    pub fn load(&self) -> LinkLoad {
        self.load
    }

    /// Elastic energy `Σ kᵢ (qᵢ − q₀,ᵢ)²/2` plus kinetic energy `Σ mᵢ q̇ᵢ²/2` (J/m).
    pub fn energy(&self) -> f64 {
        (0..3)
            .map(|i| {
                let d = self.q[i] - self.anchor[i];
                0.5 * self.mount.stiffness[i] * d * d
                    + 0.5 * self.mount.inertia_of(i) * self.v[i] * self.v[i]
            })
            .sum()
    }

    fn fluid_pose(&self) -> Pose {
        Pose {
            x: self.q[0],
            y: self.q[1],
            angle: self.q[2],
            vx: self.v[0],
            vy: self.v[1],
            omega: self.v[2],
        }
    }

    /// Advance over `dt` with the held load (see the module docs); refreshes the held
    /// correction with this step's mean accelerations.
    fn advance(&mut self, dt: f64) {
        let f = self.load.total();
        #[allow(clippy::needless_range_loop)] // five arrays indexed by the degree of freedom
        for i in 0..3 {
            if !self.mount.free[i] {
                self.q[i] = self.anchor[i];
                self.v[i] = 0.0;
                continue;
            }
            let ma = self.mount.added_mass[i];
            let m = self.mount.inertia_of(i) + ma;
            let (k, c) = (self.mount.stiffness[i], self.mount.damping[i]);
            let g = f[i] + ma * self.held[i] + k * self.anchor[i];
            let (q, v) = exact_step(m, c, k, g, self.q[i], self.v[i], dt);
            self.held[i] = if ma > 0.0 { (v - self.v[i]) / dt } else { 0.0 };
            self.q[i] = q;
            self.v[i] = v;
        }
    }
}

/// Where a mounted body starts: its anchor (spring rest pose) `[x, y, θ]`, its initial offset
/// from it and its initial velocity (both applied to the free degrees of freedom only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Placement {
    /// Anchor `[x, y, θ]` (m, m, rad).
    pub anchor: [f64; 3],
    /// Initial offset from the anchor.
    pub offset: [f64; 3],
    /// Initial velocity `[ẋ, ẏ, θ̇]`.
    pub velocity: [f64; 3],
}

impl Placement {
    /// At rest on its anchor `[x, y, θ]`.
    pub fn at(anchor: [f64; 3]) -> Self {
        Self {
            anchor,
            ..Self::default()
        }
    }
}

/// The mounted bodies of a coupled simulation, in the order they were added. Allocation-free per
/// step.
#[derive(Debug, Clone, Default)]
pub struct SpringBodies {
    bodies: Vec<SpringBody>,
}

impl SpringBodies {
    /// Add a body of `shape` on `mount`, placed by `at` (see [`Placement`]). It becomes a body of
    /// `fluid`; returns its index among the spring bodies. Nothing is added on error.
    pub fn add<F: Flow>(
        &mut self,
        fluid: &mut F,
        shape: Shape,
        mount: SpringMount,
        at: Placement,
    ) -> Result<usize, FsiError> {
        mount.validate()?;
        let Placement {
            anchor,
            offset,
            velocity,
        } = at;
        for (name, v) in [
            ("anchor", anchor),
            ("offset", offset),
            ("velocity", velocity),
        ] {
            if let Some(&x) = v.iter().find(|x| !x.is_finite()) {
                return Err(FsiError::Invalid {
                    name,
                    value: x,
                    allowed: "finite (x, y, theta)",
                });
            }
        }
        let mut b = SpringBody {
            mount,
            anchor,
            q: [0.0; 3],
            v: [0.0; 3],
            held: [0.0; 3],
            body: 0,
            load: LinkLoad::default(),
        };
        for i in 0..3 {
            let free = mount.free[i];
            b.q[i] = anchor[i] + if free { offset[i] } else { 0.0 };
            b.v[i] = if free { velocity[i] } else { 0.0 };
        }
        b.body = fluid.add_body(shape, b.fluid_pose())?;
        self.bodies.push(b);
        Ok(self.bodies.len() - 1)
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Body `k`.
    pub fn get(&self, k: usize) -> Result<&SpringBody, FsiError> {
        self.bodies.get(k).ok_or(FsiError::Invalid {
            name: "spring body index",
            value: k as f64,
            allowed: "< the number of spring bodies added",
        })
    }

    /// All bodies.
    pub fn iter(&self) -> impl Iterator<Item = &SpringBody> {
        self.bodies.iter()
    }

    /// Read each body's load from the fluid (after `begin_step`, (53a)).
    pub fn gather<F: Flow>(&mut self, fluid: &F) -> Result<(), FsiError> {
        for b in &mut self.bodies {
            let f = fluid.body_forces(b.body)?;
            b.load = LinkLoad {
                projection: f.projection,
                penalization: f.penalization,
            };
        }
        Ok(())
    }

    /// Advance every body over `dt` with its held load.
    pub fn advance(&mut self, dt: f64) {
        for b in &mut self.bodies {
            b.advance(dt);
        }
    }

    /// Give the fluid each body's pose and rigid velocity (54a).
    pub fn push<F: Flow>(&self, fluid: &mut F) -> Result<(), FsiError> {
        for b in &self.bodies {
            fluid.set_pose(b.body, b.fluid_pose())?;
        }
        Ok(())
    }

    /// Per body: `[q (3), q̇ (3), held correction (3), projection (3), penalization (3)]`.
    pub const STATE_LEN: usize = 15;

    /// Append the state of every body (see [`Self::STATE_LEN`]), for exact checkpoints.
    pub fn export_state(&self, out: &mut Vec<f64>) {
        for b in &self.bodies {
            out.extend_from_slice(&b.q);
            out.extend_from_slice(&b.v);
            out.extend_from_slice(&b.held);
            out.extend_from_slice(&b.load.projection);
            out.extend_from_slice(&b.load.penalization);
        }
    }

    /// Length of [`Self::export_state`].
    pub fn state_len(&self) -> usize {
        Self::STATE_LEN * self.bodies.len()
    }

    /// Inverse of [`Self::export_state`] (length checked by the caller); then [`Self::push`].
    pub fn import_state(&mut self, s: &[f64]) {
        for (b, c) in self.bodies.iter_mut().zip(s.chunks_exact(Self::STATE_LEN)) {
            b.q.copy_from_slice(&c[0..3]);
            b.v.copy_from_slice(&c[3..6]);
            b.held.copy_from_slice(&c[6..9]);
            b.load.projection.copy_from_slice(&c[9..12]);
            b.load.penalization.copy_from_slice(&c[12..15]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact step reproduces the closed-form damped oscillator and the constant-force
    /// parabola.
    #[test]
    fn exact_step_matches_closed_forms() {
        let (m, k, c): (f64, f64, f64) = (2.0, 50.0, 0.4);
        let (wn, z): (f64, f64) = ((k / m).sqrt(), c / (2.0 * (k * m).sqrt()));
        let wd = wn * (1.0 - z * z).sqrt();
        let (mut q, mut v) = (0.1, 0.0);
        let dt = 0.037;
        for n in 1..=200 {
            (q, v) = exact_step(m, c, k, 0.0, q, v, dt);
            let t = n as f64 * dt;
            let ex = 0.1 * (-z * wn * t).exp() * ((wd * t).cos() + z * wn / wd * (wd * t).sin());
            assert!((q - ex).abs() < 1e-12, "t = {t}: {q} vs {ex}");
        }
        let (q, v) = exact_step(3.0, 0.0, 0.0, 6.0, 1.0, 0.5, 2.0);
        assert!(
            (q - (1.0 + 0.5 * 2.0 + 0.5 * 2.0 * 4.0)).abs() < 1e-12,
            "{q}"
        );
        assert!((v - (0.5 + 2.0 * 2.0)).abs() < 1e-12, "{v}");
        // Constant force on a spring: rest at g/k.
        let (q, _) = exact_step(1.0, 5.0, 4.0, 8.0, 2.0, 0.0, 100.0);
        assert!((q - 2.0).abs() < 1e-12, "{q}");
    }

    #[test]
    fn a_mount_out_of_range_is_refused_by_name() {
        let ok = SpringMount::transverse(1.0, 1.0, 10.0, 0.0);
        assert!(ok.validate().is_ok());
        let e = SpringMount { mass: 0.0, ..ok }.validate().unwrap_err();
        assert!(e.to_string().contains("mass"), "{e}");
        let e = SpringMount {
            damping: [0.0, -1.0, 0.0],
            ..ok
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("damping[y]"), "{e}");
        let e = SpringMount {
            stiffness: [f64::NAN, 0.0, 0.0],
            ..ok
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("stiffness[x]"), "{e}");
    }

    #[test]
    fn natural_frequency_is_sqrt_k_over_m() {
        let m = SpringMount::transverse(2.0, 1.0, 8.0 * std::f64::consts::PI.powi(2), 0.0);
        assert!((m.natural_frequency(1) - 1.0).abs() < 1e-12);
    }
}
