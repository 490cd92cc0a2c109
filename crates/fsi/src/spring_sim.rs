//! The coupled step of the fluid and elastically mounted bodies alone (no snake): Algorithm 1
//! (51)–(56) with [`crate::spring_body`] in place of the MBS (57).
//!
//! Order of one step (the same as [`crate::CoupledSim`]'s):
//! 1. free stream `U∞(tⁿ)` of the current, `FluidSolver::begin_step`: Poisson (51), time step,
//!    projection momenta and forces (52a–b);
//! 2. each body's load `F_projⁿ⁺¹ + F_penⁿ` (53a), held over the step;
//! 3. each body's mount equation integrated exactly over Δt (53b);
//! 4. poses and rigid velocities → `χⁿ⁺¹, u_sⁿ⁺¹` (54a);
//! 5. `FluidSolver::finish_step`: penalization (55), advection–diffusion (56).

use vpm_core::{reached, FluidSolver, Shape};

use crate::current::Current;
use crate::error::FsiError;
use crate::spring_body::{Placement, SpringBodies, SpringBody, SpringMount};

/// Fluid + mounted rigid bodies (e.g. the VIV cylinder). Owns the fluid; allocation-free per step.
pub struct SpringSim {
    fluid: FluidSolver,
    bodies: SpringBodies,
    current: Current,
}

impl SpringSim {
    /// Couple `fluid` (its numerics and any fixed obstacles already added) with bodies added later
    /// by [`Self::add_body`]; the fluid's free stream follows `current` from the next step.
    pub fn new(mut fluid: FluidSolver, current: Current) -> Result<Self, FsiError> {
        let (ux, uy) = current.at(fluid.t());
        fluid.set_free_stream(ux, uy)?;
        Ok(Self {
            fluid,
            bodies: SpringBodies::default(),
            current,
        })
    }

    /// Add a mounted body (see [`SpringBodies::add`]); returns its index among the bodies.
    pub fn add_body(
        &mut self,
        shape: Shape,
        mount: SpringMount,
        at: Placement,
    ) -> Result<usize, FsiError> {
        self.bodies.add(&mut self.fluid, shape, mount, at)
    }

    /// The fluid.
    pub fn fluid(&self) -> &FluidSolver {
        &self.fluid
    }

    /// The fluid, mutable (e.g. to restore ω).
    pub fn fluid_mut(&mut self) -> &mut FluidSolver {
        &mut self.fluid
    }

    /// Body `k`.
    pub fn body(&self, k: usize) -> Result<&SpringBody, FsiError> {
        self.bodies.get(k)
    }

    /// The bodies.
    pub fn bodies(&self) -> &SpringBodies {
        &self.bodies
    }

    /// Simulation time (s).
    pub fn t(&self) -> f64 {
        self.fluid.t()
    }

    /// The current.
    pub fn current(&self) -> Current {
        self.current
    }

    /// One coupled step; `dt = None` is the fluid's adaptive step. Returns the Δt taken.
    pub fn step(&mut self, dt: Option<f64>) -> Result<f64, FsiError> {
        self.step_inner(|f| f.begin_step(dt))
    }

    fn step_inner(
        &mut self,
        begin: impl FnOnce(&mut FluidSolver) -> Result<f64, vpm_core::VpmError>,
    ) -> Result<f64, FsiError> {
        let (ux, uy) = self.current.at(self.fluid.t());
        self.fluid.set_free_stream(ux, uy)?;
        let dt = begin(&mut self.fluid)?;
        self.bodies.gather(&self.fluid)?;
        self.bodies.advance(dt);
        self.bodies.push(&mut self.fluid)?;
        self.fluid.finish_step()?;
        Ok(dt)
    }

    /// One step towards `t_end`: the adaptive step, cut by `vpm_core::next_dt_to` within two steps
    /// of `t_end` to land on it without a sliver. Returns the Δt taken.
    pub fn step_to(&mut self, t_end: f64) -> Result<f64, FsiError> {
        self.fluid.check_target(t_end)?;
        self.step_inner(|f| f.begin_step_to(t_end))
    }

    /// Step until `t_end`, the last steps cut to land on it without a sliver (as
    /// `CoupledSim::advance`). Returns the number of steps.
    pub fn advance(&mut self, t_end: f64) -> Result<u64, FsiError> {
        self.fluid.check_target(t_end)?;
        vpm_core::par::on_worker(|| {
            let mut n = 0;
            while !reached(self.fluid.t(), t_end) {
                self.step_inner(|f| f.begin_step_to(t_end))?;
                n += 1;
            }
            Ok(n)
        })
    }

    /// The state besides ω: `[fluid state…, bodies (15 each)]` (exact checkpoints).
    pub fn export_state(&self) -> Vec<f64> {
        let mut v = Vec::new();
        self.fluid.export_state(&mut v);
        self.bodies.export_state(&mut v);
        v
    }

    /// Inverse of [`Self::export_state`]; call after restoring ω and t with the same bodies added.
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), FsiError> {
        let nf = self.fluid.state_len();
        if s.len() != nf + self.bodies.state_len() {
            return Err(FsiError::Invalid {
                name: "spring simulation state length",
                value: s.len() as f64,
                allowed: "as exported (same bodies)",
            });
        }
        if let Some(&x) = s.iter().find(|x| !x.is_finite()) {
            return Err(FsiError::Invalid {
                name: "spring simulation state value",
                value: x,
                allowed: "finite (every entry)",
            });
        }
        self.fluid.import_state(&s[..nf])?;
        self.bodies.import_state(&s[nf..]);
        self.bodies.push(&mut self.fluid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vpm_core::{Grid, Params};

    fn placed(anchor: [f64; 3], dy: f64) -> Placement {
        Placement {
            offset: [0.0, dy, 0.0],
            ..Placement::at(anchor)
        }
    }

    fn sim(u: f64) -> (SpringSim, f64) {
        let g = Grid::new(128, 64, 1.0, 0.5, (0.0, 0.0)).unwrap();
        let mut p = Params::new(1e-3);
        p.dt_max = 2e-3;
        let fluid = FluidSolver::new(g, p).unwrap();
        let cur = Current {
            vx: u,
            ..Default::default()
        };
        (SpringSim::new(fluid, cur).unwrap(), 0.05)
    }

    #[test]
    fn a_fixed_mount_stays_put_and_a_bad_one_is_refused() {
        let (mut s, r) = sim(0.1);
        let m = SpringMount {
            free: [false; 3],
            ..SpringMount::transverse(1.0, 1e-3, 10.0, 0.0)
        };
        let k = s
            .add_body(Shape::Circle { r }, m, placed([0.3, 0.25, 0.0], 0.01))
            .unwrap();
        s.advance(0.02).unwrap();
        assert_eq!(s.body(k).unwrap().position(), [0.3, 0.25, 0.0]);
        assert!(s.body(k).unwrap().load().total()[0] > 0.0, "drag in +x");
        let bad = SpringMount { mass: -1.0, ..m };
        let e = s
            .add_body(Shape::Circle { r }, bad, Placement::at([0.6, 0.25, 0.0]))
            .unwrap_err();
        assert!(e.to_string().contains("mass"), "{e}");
        assert_eq!(s.bodies().len(), 1);
        assert_eq!(s.fluid().bodies().len(), 1, "nothing added on error");
    }

    #[test]
    fn export_import_resumes_bit_for_bit() {
        let mk = || {
            let (mut s, r) = sim(0.1);
            let m = SpringMount::transverse(10.0, 1e-2, 40.0, 0.1);
            s.add_body(Shape::Circle { r }, m, placed([0.3, 0.25, 0.0], 0.01))
                .unwrap();
            s
        };
        let mut a = mk();
        a.advance(0.02).unwrap();
        let st = a.export_state();
        let mut b = mk();
        b.fluid_mut().set_t(a.t()).unwrap();
        b.fluid_mut().set_vorticity(a.fluid().vorticity()).unwrap();
        b.import_state(&st).unwrap();
        a.advance(0.04).unwrap();
        b.advance(0.04).unwrap();
        assert_eq!(a.export_state(), b.export_state());
        assert_eq!(a.fluid().vorticity(), b.fluid().vorticity());
        let e = b.import_state(&st[1..]).unwrap_err().to_string();
        assert!(e.contains("length"), "{e}");
    }
}
