//! Landing on a target time: the step budget of one call and the rule that evens out the last
//! steps before a target (no sliver step), used by every runner of both fluid solvers and of the
//! coupling.

/// Most steps a single time-target call ([`crate::FluidSolver::advance`]) may need, and the largest
/// simulation time in units of the largest adaptive step (`t ≤ 1e9 Δt`: there the rounding
/// of `t`, ≈ 2.2e-16 t, is still 2e-7 of a step, so `t + Δt` keeps advancing the clock).
pub const MAX_STEPS: f64 = 1e9;

/// Whether the time `t` has reached `t_end` (to 1e-12 relative: the rounding of `t` that
/// accumulates over ~1e5 steps).
pub fn reached(t: f64, t_end: f64) -> bool {
    t >= t_end - 1e-12 * t_end.abs().max(1.0)
}

/// Window (in adaptive steps) before a target time in which [`next_dt_to`] evens out the steps.
pub const LANDING_STEPS: f64 = 1000.0;

/// The step that lands on a target time without leaving a sliver: `Some(Δt)` to use instead of
/// the adaptive `dt_auto`, `None` to take `dt_auto`, given `remaining = t_end − t > 0`.
///
/// * `dt_auto ≥ remaining`: take the remainder;
/// * `remaining < LANDING_STEPS · dt_auto`: `n = ⌈remaining/dt_auto⌉` equal steps
///   `remaining/n` (within two steps: the remainder split in two halves);
/// * otherwise the adaptive step.
///
/// Why: a plain "shorten the last step" leaves a remainder that can be arbitrarily small (a
/// non-multiple `t_end`, or rounding of `t` over many steps). The projection force `ΔP/Δt`
/// (eq. 52) divides by that sliver, and the penalization force (eqs. 55c–d) of a step is
/// about the momentum that leaked into the body during the previous step divided by this
/// step: with a Brinkman factor `λfΔt ≫ 1` the force scales with `Δt_prev/Δt`. A sliver of
/// 1e-3 Δt ended every force history with Cd ≈ 20× its value; halving the last two steps
/// still gives a +60 % bump (ratio 2), and spreading the cut over ten steps a +7.5 % bump
/// (ratio up to 10/9, measured on `cylinder-re100`), a hundred steps +0.8 %. Spreading it over
/// up to a thousand steps bounds the ratio by 1000/999 (≈ 0.1 %, the size of the adaptive
/// step's own step-to-step change), at the cost of at most one extra step per target; a run
/// shorter than that is stepped evenly from the start. Every returned step is at most `dt_auto` (times 1 + [`LANDING_SLACK`]), so it keeps
/// every stability limit of the adaptive step.
///
/// The step count is taken with a slack of [`LANDING_SLACK`]: a remainder that exceeds a whole
/// number of adaptive steps only by the rounding of `t` (a run of exactly `n Δt_max`) is covered
/// by those `n` steps, each longer than `dt_auto` by at most 1e-9 of it, instead of `n + 1`
/// shorter ones. Without it the last two steps of such a run were halved: the impulsive
/// Re = 550 start at D/h = 128 (4480 steps of Δt_max) ended with Cd 1.66 instead of 1.03, because
/// part of the penalization slip does not scale with Δt (the Δt dependence of docs/fluid.md).
pub fn next_dt_to(dt_auto: f64, remaining: f64) -> Option<f64> {
    if remaining <= dt_auto * (1.0 + LANDING_SLACK) {
        Some(remaining)
    } else if remaining < LANDING_STEPS * dt_auto {
        Some(remaining / (remaining / dt_auto * (1.0 - LANDING_SLACK)).ceil())
    } else {
        None
    }
}

/// Relative slack of [`next_dt_to`]'s step count (far above the rounding of `t` over
/// [`MAX_STEPS`] steps' worth of landings, far below any stability margin).
pub const LANDING_SLACK: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_dt_to_takes_the_rest_evens_out_the_last_steps_and_otherwise_is_adaptive() {
        assert_eq!(next_dt_to(1.0, 0.7), Some(0.7));
        assert_eq!(next_dt_to(1.0, 1.0), Some(1.0));
        assert_eq!(next_dt_to(1.0, 1.5), Some(0.75));
        assert_eq!(next_dt_to(1.0, 9.5), Some(0.95));
        assert_eq!(next_dt_to(1.0, 10.0), Some(1.0));
        assert_eq!(next_dt_to(1.0, 999.5), Some(0.9995));
        assert_eq!(next_dt_to(1.0, 1e3), None);
        // A remainder a rounding error above whole steps: those steps, not one more.
        assert_eq!(next_dt_to(1.0, 1.0 + 1e-13), Some(1.0 + 1e-13));
        assert_eq!(next_dt_to(1.0, 2.0 + 2e-13), Some(1.0 + 1e-13));
        assert_eq!(next_dt_to(1.0, 2.0 + 1e-6), Some(0.5 * (2.0 + 1e-6) / 1.5));
        // Landing on t_end from anywhere: each step ≤ dt_auto and ≥ half of it (or of t_end),
        // never below 9/10 of the step before (no sliver), at most one step more than needed.
        for k in 1..3000 {
            let (mut t, t_end, mut prev, mut n) = (0.0, k as f64 * 7.3e-3, f64::NAN, 0);
            while !reached(t, t_end) {
                let dt = next_dt_to(1.0, t_end - t).unwrap_or(1.0);
                assert!(
                    dt <= 1.0 + 1e-9 && dt >= 0.5 * t_end.min(1.0),
                    "{t_end}: {dt}"
                );
                assert!(
                    n == 0 || dt >= 0.9 * prev * (1.0 - 1e-12),
                    "{t_end}: {prev} -> {dt}"
                );
                prev = dt;
                t += dt;
                n += 1;
            }
            assert!(n as f64 <= t_end.ceil() + 1.0, "{t_end}: {n} steps");
        }
    }
}
