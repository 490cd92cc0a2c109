//! N-link planar multibody model of an underwater snake robot (Sec. VI-B, eqs. 57–62).
//!
//! Table of contents (one concept per module):
//! - [`matrices`]    — structural matrices D, A, (DDᵀ)⁻¹, D̄, B̄, V, K
//! - [`link`]        — ellipse link geometry, m = ρs π a b, J = m(a² + b²)/4, l = a + c; added mass
//! - [`kinematics`]  — joint angles (59–60), link CM positions/velocities (61), heading (62)
//! - [`state`]       — state (p_cm, θ, ṗ_cm, θ̇) and the paper's generalised coordinates q
//! - [`dynamics`]    — M_θ, W_θ, load mapping and the SPD solve of (57a) for θ̈ (faer LLᵀ)
//! - [`integrator`]  — RK4 / semi-implicit Euler with loads held over the step
//! - [`energy`]      — kinetic energy, momenta, joint power
//! - [`snake`]       — [`SnakeMbs`]: state + workspace + `step`, the call the fluid coupling makes
//!
//! Sign conventions: links tail (1) → head (N); joint angle `φᵢ = θᵢ₊₁ − θᵢ = −(Dθ)ᵢ`; joint torque
//! `u` enters (57a) as `−Dᵀu` and its power is `uᵀφ̇`; link forces/torques are those acting *on*
//! the links (world frame, at the link CM, CCW torque positive).

// Index loops mirror the subscripts of the equations (Mᵢⱼ, Vᵢⱼ, θᵢ); keep them.
#![allow(clippy::needless_range_loop)]

pub mod dynamics;
pub mod energy;
pub mod error;
pub mod integrator;
pub mod kinematics;
pub mod link;
pub mod matrices;
pub mod snake;
pub mod state;

pub use error::MbsError;
pub use integrator::Integrator;
pub use link::{AddedMass, LinkGeometry};
pub use matrices::{check_link_count, LinkCountError, SnakeMatrices, MAX_LINKS};
pub use snake::{LinkLoads, SnakeMbs, StepWork, MAX_SUBSTEPS};
pub use state::State;

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
