//! Hydrodynamic forces on the bodies.
//!
//! * Penalization force and moment, eqs. (55c–d) for the update of `penalize.rs`
//!   (`u_λ = u + βw(u_s − u)`, `β = min(1, λfΔt)`): the momentum the step removes from the fluid
//!   per unit time, `F = ρf (β/Δt) ∫ w_k (u − u_s,k) dx`, `M = ρf (β/Δt) ∫ w_k (x − x_k) ×
//!   (u − u_s,k) dx`, with the velocity `u` *before* penalization (for the implicit update the
//!   same momentum reads `λf ρf ∫ χ_k (u_λ − u_s,k)`, the paper's form). This is the force **on
//!   the body by the fluid**: the penalization adds `ρf βw(u_s − u)/Δt` to the fluid momentum,
//!   the body gets the opposite. (A fixed cylinder in a stream `U > 0` gets `F_x > 0`, i.e.
//!   drag.)
//! * Projection momenta, eqs. (52a–b): `P = ρf ∫ χ_k u dx`, `I = ρf ∫ χ_k x × u dx` (about the
//!   origin) from the unpenalized velocity; `F_proj = ΔP/Δt`, `M_proj = ΔI/Δt`. `Δt` is the time
//!   between the two evaluations. The solver reports `M_proj` about the body centre,
//!   `M_c = M_o − x_c × F`.
//!
//! Moments are per unit depth (N·m/m), forces per unit depth (N/m).

use crate::body::Body;
use crate::grid::Grid;

/// Forces and moments on a body by the fluid in the last step (per unit depth, N/m and N·m/m),
/// moments about the body centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyForces {
    /// Penalization `[Fx, Fy, M]`, eqs. (55c–d).
    pub penalization: [f64; 3],
    /// Projection `[Fx, Fy, M]`, eqs. (52a–b) (zero on the first step).
    pub projection: [f64; 3],
}

/// Eq. (55c–d) for one body: `[Fx, Fy, M about the body centre]`; `u`, `v` are the velocity
/// before penalization, `rate = β/Δt = min(λf, 1/Δt)`.
pub fn penalization_force(
    grid: &Grid,
    body: &Body,
    u: &[f64],
    v: &[f64],
    rate: f64,
    rho_f: f64,
) -> [f64; 3] {
    let (mut fx, mut fy, mut m) = (0.0, 0.0, 0.0);
    body.for_each_penalized_cell(grid, |x, n, xi, y| {
        let (usx, usy) = body.velocity_at(xi, y);
        let (ax, ay) = (x * (u[n] - usx), x * (v[n] - usy));
        fx += ax;
        fy += ay;
        m += (xi - body.pose.x) * ay - (y - body.pose.y) * ax;
    });
    let s = rate * rho_f * grid.h * grid.h;
    [fx * s, fy * s, m * s]
}

/// Eq. (52a–b) momenta for one body: `[Px, Py, I about the origin]` of the fluid inside `χ_k`.
pub fn projection_momentum(grid: &Grid, body: &Body, u: &[f64], v: &[f64], rho_f: f64) -> [f64; 3] {
    let (mut px, mut py, mut l) = (0.0, 0.0, 0.0);
    body.for_each_covered_cell(grid, |x, n, xi, y| {
        px += x * u[n];
        py += x * v[n];
        l += x * (xi * v[n] - y * u[n]);
    });
    let s = rho_f * grid.h * grid.h;
    [px * s, py * s, l * s]
}

/// Drag and lift coefficients `(Cd, Cl) = 2(Fx, Fy)/(ρ U² L)` of a force per unit depth, for a
/// flow of speed `u_ref` along +x and a reference length `length` (the diameter for a cylinder).
pub fn drag_lift(force: [f64; 3], rho_f: f64, u_ref: f64, length: f64) -> (f64, f64) {
    let q = 0.5 * rho_f * u_ref * u_ref * length;
    (force[0] / q, force[1] / q)
}
