//! Hydrodynamic link loads: the fluid's per-body forces mapped onto the links (53a).
//!
//! After the projection step (52a–b) of step n the fluid holds, for every body, the projection
//! force and moment `F_projⁿ⁺¹, M_projⁿ⁺¹` and the penalization force and moment `F_penⁿ, M_penⁿ`
//! of the previous step's penalization (55c–d). The load applied to link i over the MBS step (57)
//! is their sum `τ_hyd,i = (F_projⁿ⁺¹ + F_penⁿ, M_projⁿ⁺¹ + M_penⁿ)` (53a): a force at the link CM
//! and a moment about it, world frame, per unit depth.

use snake_mbs::LinkLoads;
use vpm_core::Flow;
#[cfg(test)]
use vpm_core::FluidSolver;

use crate::error::FsiError;

/// Hydrodynamic load on one link in the last step: `[Fx, Fy, M]` (N/m, N·m/m), world frame,
/// moment about the link CM, split into its projection (52) and penalization (55c–d) parts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkLoad {
    /// Projection part `F_projⁿ⁺¹, M_projⁿ⁺¹`.
    pub projection: [f64; 3],
    /// Penalization part `F_penⁿ, M_penⁿ` (from the previous step's penalization).
    pub penalization: [f64; 3],
}

impl LinkLoad {
    /// Total load applied to the MBS (53a): projection + penalization, componentwise.
    pub fn total(&self) -> [f64; 3] {
        [
            self.projection[0] + self.penalization[0],
            self.projection[1] + self.penalization[1],
            self.projection[2] + self.penalization[2],
        ]
    }
}

/// The link loads of one step, kept twice: split per link ([`LinkLoad`], what is reported and
/// checkpointed) and as the total force/torque arrays the MBS step takes ([`LinkLoads`]). Both
/// are written together by [`HydroLoads::set`], so they cannot disagree. Allocation-free.
#[derive(Debug, Clone)]
pub struct HydroLoads {
    split: Vec<LinkLoad>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    torque: Vec<f64>,
}

impl HydroLoads {
    /// Zero loads on `n_links` links.
    pub fn new(n_links: usize) -> Self {
        let z = || vec![0.0; n_links];
        Self {
            split: vec![LinkLoad::default(); n_links],
            fx: z(),
            fy: z(),
            torque: z(),
        }
    }

    /// Set link `k`'s load (its total goes to the MBS arrays).
    pub fn set(&mut self, k: usize, load: LinkLoad) {
        let tot = load.total();
        self.split[k] = load;
        self.fx[k] = tot[0];
        self.fy[k] = tot[1];
        self.torque[k] = tot[2];
    }

    /// Read the loads of the link bodies `links[k]` from the fluid (after `begin_step`, (53a)).
    pub fn gather<F: Flow>(&mut self, fluid: &F, links: &[usize]) -> Result<(), FsiError> {
        for (k, &b) in links.iter().enumerate() {
            let f = fluid.body_forces(b)?;
            self.set(
                k,
                LinkLoad {
                    projection: f.projection,
                    penalization: f.penalization,
                },
            );
        }
        Ok(())
    }

    /// Per-link loads, split into projection and penalization.
    pub fn split(&self) -> &[LinkLoad] {
        &self.split
    }

    /// The total loads as the MBS step takes them.
    pub fn mbs(&self) -> LinkLoads<'_> {
        LinkLoads {
            fx: &self.fx,
            fy: &self.fy,
            torque: &self.torque,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vpm_core::{Grid, Params, Pose};

    #[test]
    fn total_is_projection_plus_penalization() {
        let l = LinkLoad {
            projection: [1.0, -2.0, 0.25],
            penalization: [0.5, 3.0, -0.75],
        };
        assert_eq!(l.total(), [1.5, 1.0, -0.5]);
        assert_eq!(LinkLoad::default().total(), [0.0; 3]);
    }

    #[test]
    fn set_writes_the_split_and_the_mbs_totals_together() {
        let mut h = HydroLoads::new(3);
        h.set(
            1,
            LinkLoad {
                projection: [1.0, 2.0, 3.0],
                penalization: [0.5, -4.0, 1.0],
            },
        );
        let m = h.mbs();
        assert_eq!(m.fx, &[0.0, 1.5, 0.0]);
        assert_eq!(m.fy, &[0.0, -2.0, 0.0]);
        assert_eq!(m.torque, &[0.0, 4.0, 0.0]);
        assert_eq!(h.split()[1].penalization, [0.5, -4.0, 1.0]);
        assert_eq!(h.split()[0], LinkLoad::default());
    }

    #[test]
    fn gather_maps_body_forces_to_links_in_link_order() {
        // Trivial case: still fluid, no step taken: every body force is exactly zero, and a link
        // index that is not a body is an error naming it.
        let g = Grid::new(32, 32, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let mut f = FluidSolver::new(g, Params::new(1e-3)).unwrap();
        let obstacle = f.add_circle(0.2, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap();
        let link = f
            .add_ellipse(0.6, 0.5, 0.1, 0.02, 0.0, (0.0, 0.0, 0.0))
            .unwrap();
        assert_eq!((obstacle, link), (0, 1));
        let mut h = HydroLoads::new(1);
        h.set(
            0,
            LinkLoad {
                projection: [9.0; 3],
                penalization: [9.0; 3],
            },
        );
        h.gather(&f, &[link]).unwrap();
        assert_eq!(h.split()[0], LinkLoad::default());
        assert_eq!(h.mbs().fx, &[0.0]);
        assert!(h.gather(&f, &[7]).is_err());

        // A link moving through the fluid: after a step the forces are not zero, and each link's
        // MBS load is its body's projection + penalization, componentwise.
        f.set_pose(link, Pose::moving(0.6, 0.5, 0.0, (0.1, 0.0, 0.0)))
            .unwrap();
        f.step(Some(1e-3)).unwrap();
        f.begin_step(Some(1e-3)).unwrap();
        h.gather(&f, &[link]).unwrap();
        let b = f.body_forces(link).unwrap();
        assert_ne!(b.penalization[0], 0.0);
        let m = h.mbs();
        assert_eq!(m.fx[0], b.projection[0] + b.penalization[0]);
        assert_eq!(m.fy[0], b.projection[1] + b.penalization[1]);
        assert_eq!(m.torque[0], b.projection[2] + b.penalization[2]);
    }
}
