//! 2D vortex particle-mesh (VPM) solver with Brinkman penalization and projection
//! (Sec. VI, Algorithm 1 of the paper). One concept per module, named after the maths.

/// Crate version, exposed to Python as `usr_rs._core.__version__`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
