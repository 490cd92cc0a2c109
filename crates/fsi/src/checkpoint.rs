//! Exact checkpoints of the coupled state besides the vorticity ω and the MBS state.
//!
//! A step of Algorithm 1 depends on more than ω and `(p_cm, θ, ṗ_cm, θ̇)`: the fluid's projection
//! history (the body momenta of (52a) whose difference gives `F_projⁿ⁺¹`), the last penalization
//! forces `F_penⁿ` (55c–d) that enter the next link loads (53a), the MBS's own clock and the link
//! accelerations of its added-mass correction (57), and the work counters. [`CoupledSim::
//! export_state`] writes them as one flat vector and [`CoupledSim::import_state`] restores them,
//! refusing a vector that is not this simulation's (length, non-finite entries, a time other than
//! the fluid's, an MBS clock ahead of it) and changing nothing when it refuses.
//!
//! Layout: `[fluid state…, MBS aux (1 + 3N), work (2), loads (6N), spring bodies (15 each)]`,
//! the fluid part from `Flow::export_state` (`FluidSolver`'s, or both levels' with their vorticity
//! for a `PatchedSolver`), the MBS part from `SnakeMbs::export_aux`, the
//! loads per link as `[projection (3), penalization (3)]`, the spring bodies' from
//! `SpringBodies::export_state` (none without spring bodies).

use crate::coupled::CoupledSim;
use crate::error::FsiError;
use crate::loads::LinkLoad;
use vpm_core::Flow;

impl<F: Flow> CoupledSim<F> {
    /// The coupled state besides ω and the MBS [`snake_mbs::State`], for exact checkpoints:
    /// `[fluid state…, MBS aux…, work (2), loads (6 N)]` with the fluid part from
    /// `FluidSolver::export_state` and the MBS part from `SnakeMbs::export_aux`.
    pub fn export_state(&self) -> Vec<f64> {
        let mut v = Vec::new();
        self.fluid.export_state(&mut v);
        v.extend(self.snake.export_aux());
        v.push(self.joint_work_total);
        v.push(self.external_work_total);
        for l in self.loads.split() {
            v.extend_from_slice(&l.projection);
            v.extend_from_slice(&l.penalization);
        }
        self.springs.export_state(&mut v);
        v
    }

    /// Inverse of [`Self::export_state`]; call after restoring ω and the MBS state. With a
    /// refinement patch that follows the bodies use [`Self::restore`] instead: the MBS state
    /// poses the links in the patch where it started, not where the checkpoint left it.
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), FsiError> {
        let nf = self.check_state(s)?;
        self.fluid.import_state(&s[..nf])?;
        self.import_rest(&s[nf..])?;
        self.springs.push(&mut self.fluid)
    }

    /// Restore a checkpoint's MBS state and [`Self::export_state`] together, after
    /// `set_vorticity_at(ω, t)` of the same checkpoint: the fluid part first, which puts a
    /// refinement patch that follows the bodies back where the checkpoint left it
    /// (`PatchedSolver::import_state`); then the MBS state, whose link poses are checked
    /// against that patch; then the MBS clock and added-mass accelerations (which setting the
    /// MBS state resets), the work, the loads and the spring bodies. The patch is placed from
    /// the checkpoint rather than re-placed around the bodies by the follow rule: the rule's
    /// placement depends on the path (it moves only on a trigger), so only the exported
    /// position resumes the run bit for bit. For a fixed patch or one level this is
    /// `snake.set_state` + [`Self::sync_bodies`] + [`Self::import_state`] (the fluid state holds
    /// no pose, so the order does not change the result). On error nothing changes.
    pub fn restore(&mut self, state: snake_mbs::State, s: &[f64]) -> Result<(), FsiError> {
        let nf = self.check_state(s)?;
        state.validate(self.snake.n_links())?;
        let before = (self.snake.state().clone(), self.export_state());
        self.fluid.import_state(&s[..nf])?;
        let posed = self.pose_and_import(state, nf, s);
        if posed.is_err() {
            // The saved state was this simulation's own: putting it back cannot fail.
            let (state, s) = before;
            let _ = self.fluid.import_state(&s[..nf]);
            let _ = self.pose_and_import(state, nf, &s);
        }
        posed
    }

    /// The MBS state, the rest of an exported state after its fluid part (`nf` values) and the
    /// bodies' poses.
    fn pose_and_import(
        &mut self,
        state: snake_mbs::State,
        nf: usize,
        s: &[f64],
    ) -> Result<(), FsiError> {
        self.snake.set_state(state)?;
        self.import_rest(&s[nf..])?;
        self.sync_bodies()
    }

    /// Length, finiteness and time consistency of an exported state; returns the length of
    /// its fluid part.
    fn check_state(&self, s: &[f64]) -> Result<usize, FsiError> {
        let nf = self.fluid.state_len();
        let n = self.snake.n_links();
        let want = nf + (1 + 3 * n) + 2 + 6 * n + self.springs.state_len();
        if s.len() != want {
            return Err(FsiError::Invalid {
                name: "coupled state length",
                value: s.len() as f64,
                allowed: "as exported",
            });
        }
        if let Some(i) = s.iter().position(|v| !v.is_finite()) {
            return Err(FsiError::Invalid {
                name: "coupled state value",
                value: s[i],
                allowed: "finite (every entry)",
            });
        }
        // Consistency: the state's time is the time set with the vorticity (`set_vorticity(ω,
        // t)` comes first), and the MBS clock (reset by `set_state`) cannot run ahead of it.
        let t = s[0];
        let tol = 1e-9 * t.abs().max(1.0);
        if (t - self.fluid.t()).abs() > tol {
            return Err(FsiError::Invalid {
                name: "coupled state time",
                value: t,
                allowed: "equal to the fluid time set with the vorticity of the same checkpoint \
                          (call set_vorticity(omega, t) first)",
            });
        }
        let t_mbs = s[nf];
        if !(0.0..=t + tol).contains(&t_mbs) {
            return Err(FsiError::Invalid {
                name: "coupled state MBS time",
                value: t_mbs,
                allowed: "in [0, t] (the MBS clock starts at set_state and runs with the fluid)",
            });
        }
        Ok(nf)
    }

    /// The MBS aux, work, loads and spring bodies of an exported state (after its fluid part).
    fn import_rest(&mut self, s: &[f64]) -> Result<(), FsiError> {
        let n = self.snake.n_links();
        self.snake.import_aux(&s[..1 + 3 * n])?;
        let mut k = 1 + 3 * n;
        self.joint_work_total = s[k];
        self.external_work_total = s[k + 1];
        k += 2;
        for i in 0..n {
            let mut l = LinkLoad::default();
            l.projection.copy_from_slice(&s[k..k + 3]);
            l.penalization.copy_from_slice(&s[k + 3..k + 6]);
            self.loads.set(i, l);
            k += 6;
        }
        self.springs.import_state(&s[k..]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::coupled::tests::sim;
    use vpm_core::Flow;

    /// Resume: a fresh simulation given ω, t, the MBS state and the exported state continues
    /// exactly as the original does.
    #[test]
    fn export_import_round_trip_resumes_bit_for_bit() {
        let mut a = sim();
        a.advance(3e-3, &[0.01, -0.02]).unwrap();
        let s = a.export_state();
        let n = a.snake().n_links();
        assert_eq!(s.len(), a.fluid().state_len() + (1 + 3 * n) + 2 + 6 * n);

        let mut b = sim();
        let w = a.fluid().vorticity().to_vec();
        b.fluid_mut().set_t(a.t()).unwrap();
        b.fluid_mut().set_vorticity(&w).unwrap();
        b.snake_mut().set_state(a.snake().state().clone()).unwrap();
        b.sync_bodies().unwrap();
        b.import_state(&s).unwrap();
        assert_eq!(b.export_state(), s);
        assert_eq!(b.loads(), a.loads());
        assert_eq!(b.total_work(), a.total_work());

        a.advance(5e-3, &[0.01, -0.02]).unwrap();
        b.advance(5e-3, &[0.01, -0.02]).unwrap();
        assert_eq!(a.export_state(), b.export_state());
        assert_eq!(a.fluid().vorticity(), b.fluid().vorticity());
        assert_eq!(a.snake().state(), b.snake().state());
    }

    /// A 3-link snake carried by a 0.5 m/s current on a ×2 patch that follows it.
    fn following() -> crate::CoupledSim<vpm_core::PatchedSolver> {
        use snake_mbs::{AddedMass, LinkGeometry, SnakeMbs};
        let g = vpm_core::Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut p = vpm_core::Params::new(1e-4);
        p.dt_max = 2e-3;
        let mut fluid = vpm_core::PatchedSolver::new(g, (8, 8), (24, 16), 2, p).unwrap();
        fluid.follow(0.02).unwrap();
        let geom = LinkGeometry::new(0.03125, 0.00625, 0.01, 1000.0).unwrap();
        let mut snake = SnakeMbs::new(3, geom, AddedMass::default()).unwrap();
        let mut st = snake.state().clone();
        st.p_cm = nalgebra::Vector2::new(0.7, 0.5);
        st.p_cm_dot = nalgebra::Vector2::new(0.5, 0.0);
        snake.set_state(st).unwrap();
        let cur = crate::Current {
            vx: 0.5,
            ..Default::default()
        };
        crate::CoupledSim::new(fluid, snake, cur).unwrap()
    }

    /// Resume on a following patch: the swimmer has left the patch's starting place, so the
    /// patch must go back before the links are posed; the resumed run then takes the same
    /// steps, re-placements included, bit for bit.
    #[test]
    fn a_following_patch_restores_where_it_was_and_resumes_bit_for_bit() {
        let u = [0.0; 2];
        let mut a = following();
        while a.fluid().shifts() < 3 {
            a.step(&u, None).unwrap();
        }
        let s = a.export_state();
        let mut b = following();
        let mut w = vec![0.0; a.fluid().coarse().grid().len()];
        a.fluid().vorticity_into(&mut w);
        b.fluid_mut().set_vorticity_at(&w, a.t()).unwrap();
        let state = a.snake().state().clone();
        // The links posed in the patch where it started are refused...
        let mut c = following();
        c.fluid_mut().set_vorticity_at(&w, a.t()).unwrap();
        c.snake_mut().set_state(state.clone()).unwrap();
        assert!(c.sync_bodies().is_err());
        // ...and restored together with the state they are accepted, and nothing is lost.
        let mut bad = s.clone();
        bad[0] += 1.0;
        // (bit patterns: the anchor of a patch not yet anchored is NaN)
        let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        let before = bits(b.export_state());
        let pose0 = b.snake().state().clone();
        assert!(b.restore(state.clone(), &bad).is_err());
        assert!(
            bits(b.export_state()) == before,
            "a refused restore changes nothing"
        );
        // A swimmer outside even the restored patch is refused after the patch moved: undone.
        let mut far = state.clone();
        far.p_cm.x += 0.5;
        assert!(b.restore(far, &s).is_err());
        assert!(
            bits(b.export_state()) == before,
            "a refused restore changes nothing"
        );
        assert_eq!(b.fluid().patch().cells(), c.fluid().patch().cells());
        assert_eq!(b.snake().state(), &pose0);
        b.restore(state, &s).unwrap();
        assert!(b.export_state() == s);
        assert_eq!(b.fluid().patch().cells(), a.fluid().patch().cells());
        let shifts = a.fluid().shifts();
        for _ in 0..80 {
            a.step(&u, None).unwrap();
            b.step(&u, None).unwrap();
        }
        assert!(
            a.fluid().shifts() > shifts,
            "the patch moved again after the checkpoint"
        );
        assert!(a.export_state() == b.export_state());
        assert_eq!(a.snake().state(), b.snake().state());
        assert!(a.fluid().fine().vorticity() == b.fluid().fine().vorticity());
    }

    #[test]
    fn import_state_checks_values_and_time_consistency() {
        let mut c = sim();
        c.advance(3e-3, &[0.0; 2]).unwrap();
        let s = c.export_state();
        c.import_state(&s).unwrap();
        let mut b = s.clone();
        b[0] = 1e300;
        assert!(c.import_state(&b).is_err());
        b[0] = s[0] + 1.0;
        let e = c.import_state(&b).unwrap_err().to_string();
        assert!(e.contains("time"), "{e}");
        let mut b = s.clone();
        let nf = c.fluid().state_len();
        b[nf] = s[0] + 1.0; // MBS clock ahead of the fluid
        assert!(c.import_state(&b).is_err());
        let mut b = s.clone();
        *b.last_mut().unwrap() = f64::NAN;
        assert!(c.import_state(&b).is_err());
        assert_eq!(c.export_state(), s, "refused imports change nothing");
    }

    #[test]
    fn a_state_of_another_length_is_refused() {
        let mut c = sim();
        let s = c.export_state();
        for len in [0, s.len() - 1, s.len() + 6] {
            let mut b = s.clone();
            b.resize(len, 0.0);
            let e = c.import_state(&b).unwrap_err().to_string();
            assert!(e.contains("length"), "{e}");
        }
        assert_eq!(c.export_state(), s);
    }
}
