//! N-link planar multibody model of an underwater snake robot (eqs. 57-62).
//! One concept per module: [`matrices`] holds the structural matrices D, A, D̄, B̄, V, K.

pub mod matrices;

pub use matrices::{LinkCountError, SnakeMatrices};

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
