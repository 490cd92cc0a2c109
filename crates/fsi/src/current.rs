//! The ocean current `U∞(t)` the fluid sees as its free stream.
//!
//! The paper's current (Sec. VII-A, VIII-A; model (10)) is `V = (Vx, Vy(t))` with a constant `Vx`
//! and `Vy(t) = −A sin(ωt)`. In Algorithm 1 it enters the fluid only through the free stream of
//! the velocity reconstruction `u = ∇×ψ + U∞` (51), set before every step; the MBS (57) sees it
//! only through the hydrodynamic loads (53a).

/// Free stream `U∞(t) = (Vx, −A sin(ωt))` of the paper's current (Sec. VII-A, VIII-A).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Current {
    /// Constant current along x (m/s).
    pub vx: f64,
    /// Amplitude A of the transverse current (m/s).
    pub vy_amp: f64,
    /// Angular frequency ω of the transverse current (rad/s).
    pub vy_freq: f64,
}

impl Current {
    /// `U∞(t) = (Vx, −A sin(ωt))`, the free stream of (51) at time `t`.
    pub fn at(&self, t: f64) -> (f64, f64) {
        (self.vx, -self.vy_amp * (self.vy_freq * t).sin())
    }

    /// `U̇∞(t) = (0, −A ω cos(ωt))` (the `V̇y` of the velocity controller (17)–(19)).
    pub fn derivative(&self, t: f64) -> (f64, f64) {
        (0.0, -self.vy_amp * self.vy_freq * (self.vy_freq * t).cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const C: Current = Current {
        vx: -0.05,
        vy_amp: 0.01,
        vy_freq: 0.1,
    };

    #[test]
    fn value_at_hand_computed_times() {
        // ωt = 0: Vy = 0; ωt = π/2: Vy = −A; ωt = 3π/2: Vy = +A; ωt = π/6: Vy = −A/2.
        assert_eq!(C.at(0.0), (-0.05, 0.0));
        let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        for (t, vy) in [
            (0.5 * PI / 0.1, -0.01),
            (1.5 * PI / 0.1, 0.01),
            (PI / 6.0 / 0.1, -0.005),
        ] {
            let (ux, uy) = C.at(t);
            assert_eq!(ux, -0.05, "Vx is constant");
            close(uy, vy);
        }
        // The formula as written, bit for bit (the fluid sees exactly this number).
        assert_eq!(C.at(2.0).1, -0.01 * (0.1f64 * 2.0).sin());
    }

    #[test]
    fn derivative_at_hand_computed_times() {
        let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-17, "{a} vs {b}");
        // V̇y = −Aω cos(ωt): −1e-3 at 0, 0 at ωt = π/2, +1e-3 at ωt = π, −5e-4 at ωt = π/3.
        for (t, dvy) in [
            (0.0, -1e-3),
            (0.5 * PI / 0.1, 0.0),
            (PI / 0.1, 1e-3),
            (PI / 3.0 / 0.1, -5e-4),
        ] {
            let (dux, duy) = C.derivative(t);
            assert_eq!(dux, 0.0);
            close(duy, dvy);
        }
        // Consistent with the value: central difference of `at`.
        let (t, h) = (3.7, 1e-4);
        let fd = (C.at(t + h).1 - C.at(t - h).1) / (2.0 * h);
        assert!((fd - C.derivative(t).1).abs() < 1e-11);
    }

    #[test]
    fn default_is_still_water() {
        let c = Current::default();
        assert_eq!(c.at(12.3), (0.0, -0.0));
        assert_eq!(c.derivative(12.3), (0.0, -0.0));
    }
}
