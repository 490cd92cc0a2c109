//! 2D vortex particle-mesh (VPM) solver with Brinkman penalization and projection
//! (Sec. VI, Algorithm 1 of the paper). One concept per module, named after the maths.

pub mod advect;
pub mod body;
pub mod diffuse;
pub mod error;
pub mod forces;
pub mod grid;
pub mod par;
pub mod penalize;
pub mod poisson;
pub mod remesh;
pub mod solver;
pub mod taper;
pub mod velocity;

pub use body::{Pose, SdfFn, Shape};
pub use error::VpmError;
pub use forces::drag_lift;
pub use grid::{Field, Grid};
pub use poisson::{Boundary, PoissonSolver};
pub use solver::{BodyForces, FluidSolver, Params};

/// Crate version, exposed to Python as `usr_rs._core.__version__`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
