//! Errors of the coupled step: the fluid's, the multibody model's, and the coupling's own checks.

use snake_mbs::MbsError;
use vpm_core::VpmError;

/// Everything that can go wrong in a coupled step; each message names the quantity at fault.
#[derive(Debug, Clone, PartialEq)]
pub enum FsiError {
    /// From the fluid solver (bad parameter, body out of the domain, non-finite field).
    Fluid(VpmError),
    /// From the multibody model (bad parameter, non-finite torque, divergence).
    Mbs(MbsError),
    /// Two non-adjacent links overlap (their ellipses intersect).
    Overlap { i: usize, j: usize, t: f64 },
    /// A parameter of the coupling itself is out of range.
    Invalid {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
}

impl std::fmt::Display for FsiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FsiError::Fluid(e) => write!(f, "{e}"),
            FsiError::Mbs(e) => write!(f, "{e}"),
            FsiError::Overlap { i, j, t } => write!(
                f,
                "links {i} and {j} overlap at t = {t:.4} s (non-adjacent links must not intersect; \
                 reduce the gait amplitude or the turning offset)"
            ),
            FsiError::Invalid {
                name,
                value,
                allowed,
            } => {
                write!(f, "{name} must be {allowed}, got {value}")
            }
        }
    }
}

impl std::error::Error for FsiError {}

impl From<VpmError> for FsiError {
    fn from(e: VpmError) -> Self {
        FsiError::Fluid(e)
    }
}

impl From<MbsError> for FsiError {
    fn from(e: MbsError) -> Self {
        FsiError::Mbs(e)
    }
}
