//! Fluid–structure coupling of [`vpm_core`] (the fluid, bodies as χ/u_s fields) and
//! [`snake_mbs`] (the N-link snake): Algorithm 1 of the paper, eqs. (51)–(56).
//!
//! `vpm_core` knows grids and bodies, `snake_mbs` knows links; this crate rasterises the links as
//! ellipse bodies, maps the per-body projection/penalization forces to link loads and orders the
//! two solvers' half-steps.

pub mod coupled;
pub mod error;

pub use coupled::{CoupledSim, Current, JointPd, LinkLoad};
pub use error::FsiError;
