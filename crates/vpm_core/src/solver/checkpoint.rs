//! The solver's state besides the fields, for exact checkpoints: the clock and, per body, the
//! projection-momentum history of (52) and the last forces.

use super::FluidSolver;
use crate::diffuse::stable_dt;
use crate::error::VpmError;

impl FluidSolver {
    /// Number of values in [`Self::export_state`]: 4 + 11 per body.
    pub fn state_len(&self) -> usize {
        4 + 11 * self.bodies.len()
    }

    /// Everything besides ω and the body poses that the next step depends on, for exact
    /// checkpoints: `[t, steps, last_dt, 0]`, then per
    /// body `[has_prev, t_prev, P_prev(3), F_proj(3), F_pen(3)]` (the projection momentum history of
    /// (52) and the last forces). Restore with [`Self::import_state`] after [`Self::set_vorticity`].
    pub fn export_state(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&[self.t, self.steps as f64, self.last_dt, 0.0]);
        for b in &self.bodies {
            match b.p_prev {
                Some((tp, p)) => out.extend_from_slice(&[1.0, tp, p[0], p[1], p[2]]),
                None => out.extend_from_slice(&[0.0; 5]),
            }
            out.extend_from_slice(&b.f_proj);
            out.extend_from_slice(&b.f_pen);
        }
    }

    /// Inverse of [`Self::export_state`] (same bodies in the same order).
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), VpmError> {
        if s.len() != self.state_len() {
            return Err(VpmError::FieldSize {
                name: "solver state",
                expected: self.state_len(),
                given: s.len(),
            });
        }
        if let Some(k) = s.iter().position(|v| !v.is_finite()) {
            return Err(VpmError::InvalidParameter {
                name: "solver state",
                value: format!("{} at index {k}", s[k]),
                allowed: "finite values".into(),
            });
        }
        let bad = |what: &'static str, v: f64, allowed: String| VpmError::InvalidParameter {
            name: what,
            value: format!("{v}"),
            allowed,
        };
        let t = s[0];
        self.check_time("solver state t", t)?;
        if !(s[1] >= 0.0 && s[1] <= 2f64.powi(53) && s[1].fract() == 0.0) {
            return Err(bad("solver state steps", s[1], "an integer >= 0".into()));
        }
        let dt_lim = stable_dt(self.grid.h, self.params.nu);
        if !(s[2] >= 0.0 && s[2] <= dt_lim) {
            return Err(bad(
                "solver state last_dt",
                s[2],
                format!("in [0, h²/(4ν) = {dt_lim:.4e}] s"),
            ));
        }
        if s[3] != 0.0 {
            return Err(bad("solver state [3]", s[3], "0 (reserved)".into()));
        }
        let tol = 1e-9 * t.max(1.0);
        for k in 0..self.bodies.len() {
            let r = &s[4 + 11 * k..4 + 11 * (k + 1)];
            if r[0] != 0.0 && r[0] != 1.0 {
                return Err(bad("solver state has_prev", r[0], "0 or 1".into()));
            }
            if r[0] == 1.0 && !(r[1] >= 0.0 && r[1] <= t + tol) {
                return Err(bad(
                    "solver state t_prev",
                    r[1],
                    format!("in [0, t = {t}] s (the time of the last momentum evaluation)"),
                ));
            }
        }
        self.t = t;
        self.steps = s[1] as u64;
        self.last_dt = s[2];
        for (k, b) in self.bodies.iter_mut().enumerate() {
            let r = &s[4 + 11 * k..4 + 11 * (k + 1)];
            b.p_prev = if r[0] != 0.0 {
                Some((r[1], [r[2], r[3], r[4]]))
            } else {
                None
            };
            b.f_proj = [r[5], r[6], r[7]];
            b.f_pen = [r[8], r[9], r[10]];
        }
        self.pending = None;
        Ok(())
    }
}
