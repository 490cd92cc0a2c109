//! A refinement patch that follows its bodies: when to re-place it and where
//! (docs/moving-patch.md).
//!
//! The patch keeps its size and moves by whole coarse cells, so the fine lattice of the moved
//! patch is the old one's: a fine node the moved patch still covers keeps its value
//! ([`crate::patch::Patch::shift_fine`]), the rest moves between the levels by the transfers the
//! patch uses every step. The rule, per axis:
//!
//! * **trigger**: the bodies' union box (each body's raster box, bounding radius + ε/2 + h_f)
//!   comes within `trigger` of the region the bodies must stay in (the patch shrunk by
//!   [`crate::patched::clearance_cells`] fine cells);
//! * **re-placement**: the patch moves so that the centre of the bodies' box sits where it sat
//!   relative to the patch when following started (the *anchor*: the margins around the bodies
//!   for the near wake are kept), rounded to whole coarse cells and clamped to the coarse grid
//!   ([`crate::patch::MARGIN`] cells from its edge).
//!
//! An axis whose box is clear of the trigger band does not move.

use crate::error::{check, VpmError};

/// [`VpmError::InvalidParameter`] naming `trigger` unless it is a finite distance ≥ 0.
pub fn check_trigger(trigger: f64) -> Result<(), VpmError> {
    check(
        trigger.is_finite() && trigger >= 0.0,
        "trigger",
        trigger,
        "a finite distance >= 0 (m)",
    )
}

/// How a patch follows its bodies (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Follow {
    /// Distance (m) inside the bodies' allowed region at which a re-placement is triggered.
    pub trigger: f64,
    /// Centre of the bodies' box relative to the patch's lower-left corner (m), kept at every
    /// re-placement.
    pub anchor: (f64, f64),
}

impl Follow {
    /// Follow bodies whose box is `bodies` (`[x0, x1, y0, y1]`, m) in a patch with extent
    /// `patch` (`[x0, x1, y0, y1]`) and allowed-region inset `clearance` (m), re-placing at
    /// `trigger` (m). [`VpmError::InvalidParameter`] names `trigger` when it is not finite and
    /// ≥ 0, or when the bodies' box with the clearance and the trigger band on both sides does
    /// not fit in the patch (it would be re-placed every step).
    pub fn new(
        trigger: f64,
        bodies: [f64; 4],
        patch: [f64; 4],
        clearance: f64,
    ) -> Result<Self, VpmError> {
        check_trigger(trigger)?;
        let room = ((patch[1] - patch[0]) - (bodies[1] - bodies[0]))
            .min((patch[3] - patch[2]) - (bodies[3] - bodies[2]));
        let most = 0.5 * room - clearance;
        check(
            trigger <= most,
            "trigger",
            trigger,
            format!(
                "at most {most:.6} m (half the room between the bodies' box and the patch, less \
                 the clearance {clearance:.6} m): a larger patch or a smaller trigger"
            ),
        )?;
        Ok(Follow {
            trigger,
            anchor: (
                0.5 * (bodies[0] + bodies[1]) - patch[0],
                0.5 * (bodies[2] + bodies[3]) - patch[2],
            ),
        })
    }

    /// The shift `(di, dj)` in coarse cells of spacing `hc` for bodies with box `bodies` in a
    /// patch with extent `patch`, before clamping to the coarse grid (module docs).
    pub fn shift(
        &self,
        bodies: [f64; 4],
        patch: [f64; 4],
        clearance: f64,
        hc: f64,
    ) -> (isize, isize) {
        let c = clearance + self.trigger;
        let axis = |lo: f64, hi: f64, e_lo: f64, e_hi: f64, anchor: f64| -> isize {
            if lo >= e_lo + c && hi <= e_hi - c {
                0
            } else {
                ((0.5 * (lo + hi) - anchor - e_lo) / hc).round() as isize
            }
        };
        (
            axis(bodies[0], bodies[1], patch[0], patch[1], self.anchor.0),
            axis(bodies[2], bodies[3], patch[2], patch[3], self.anchor.1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_patch_moves_only_when_the_bodies_reach_the_trigger_band_and_then_re_centres_them() {
        let patch = [0.0, 1.0, 0.0, 0.5];
        let bodies = [0.3, 0.5, 0.2, 0.3];
        let f = Follow::new(0.05, bodies, patch, 0.1).unwrap();
        assert_eq!(f.anchor, (0.4, 0.25));
        // Inside the band: no move.
        let moved = |dx: f64| [bodies[0] + dx, bodies[1] + dx, bodies[2], bodies[3]];
        assert_eq!(f.shift(moved(0.34), patch, 0.1, 0.01), (0, 0));
        // Past it: the centre goes back to the anchor, in whole cells (0.36 m → 36 cells).
        assert_eq!(f.shift(moved(0.36), patch, 0.1, 0.01), (36, 0));
        assert_eq!(f.shift(moved(-0.2), patch, 0.1, 0.01), (-20, 0));
        // After the move the bodies sit at the anchor again, clear of the band.
        let p2 = [0.36, 1.36, 0.0, 0.5];
        assert_eq!(f.shift(moved(0.36), p2, 0.1, 0.01), (0, 0));
    }

    #[test]
    fn a_trigger_that_leaves_no_room_names_the_parameter() {
        let patch = [0.0, 1.0, 0.0, 0.5];
        let bodies = [0.3, 0.5, 0.2, 0.3];
        // Room in y: (0.5 − 0.1)/2 − 0.1 = 0.1 m.
        assert!(Follow::new(0.1, bodies, patch, 0.1).is_ok());
        for bad in [0.11, -0.01, f64::NAN] {
            let e = Follow::new(bad, bodies, patch, 0.1)
                .unwrap_err()
                .to_string();
            assert!(e.contains("trigger"), "{e}");
        }
    }
}
