//! Errors of the fluid core. Every variant names the offending parameter and, where it applies,
//! the allowed range, so that the Python layer can forward the message verbatim.

use std::fmt;

/// Error returned by constructors, body management and time stepping.
#[derive(Debug, Clone, PartialEq)]
pub enum VpmError {
    /// A scalar parameter is out of its allowed range.
    InvalidParameter {
        /// Parameter name as the user spells it (`nx`, `nu`, `lambda_f`, ...).
        name: &'static str,
        /// The value that was given, formatted.
        value: String,
        /// Human-readable allowed range, e.g. `"> 0"` or `"in [4, 16384]"`.
        allowed: String,
    },
    /// A field handed in does not have `nx * ny` entries.
    FieldSize {
        /// Field name.
        name: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        given: usize,
    },
    /// A body (or part of its mollified band) lies outside the computational domain.
    BodyOutsideDomain {
        /// Body index (the one it would get, for `add_*`).
        body: usize,
        /// Bounding box of the body `[xmin, xmax, ymin, ymax]` including the mollification band.
        bbox: [f64; 4],
        /// Domain `[xmin, xmax, ymin, ymax]`.
        domain: [f64; 4],
    },
    /// A body of a refinement patch would come closer to the patch's edge than its clearance
    /// (the vorticity it makes must stay on the fine level).
    BodyOutsidePatch {
        /// Body index (the one it would get, for `add_*`).
        body: usize,
        /// Bounding box of the body `[xmin, xmax, ymin, ymax]` including the mollification band.
        bbox: [f64; 4],
        /// The patch less the clearance, `[xmin, xmax, ymin, ymax]`: where the box must stay.
        allowed: [f64; 4],
    },
    /// No body with this index.
    UnknownBody {
        /// Requested index.
        index: usize,
        /// Number of bodies.
        count: usize,
    },
    /// NaN or Inf appeared in the vorticity field.
    NonFinite {
        /// Step counter at which it was detected (0-based, the step being taken).
        step: u64,
        /// Simulation time at the start of that step.
        t: f64,
        /// Which quantity became non-finite.
        what: &'static str,
    },
    /// The solver would need more memory than is available (checked before allocating).
    OutOfMemory {
        /// Cells along x.
        nx: usize,
        /// Cells along y.
        ny: usize,
        /// Estimated peak bytes (see [`crate::memory::solver_bytes`]).
        needed: u64,
        /// Bytes available (see [`crate::memory::available_bytes`]).
        available: u64,
    },
}

impl fmt::Display for VpmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VpmError::InvalidParameter { name, value, allowed } => {
                write!(f, "invalid {name} = {value}: allowed {allowed}")
            }
            VpmError::FieldSize { name, expected, given } => {
                write!(f, "field {name} has {given} values, expected nx*ny = {expected}")
            }
            VpmError::BodyOutsideDomain { body, bbox, domain } => write!(
                f,
                "body {body} (bounding box x in [{:.4}, {:.4}], y in [{:.4}, {:.4}] incl. the \
                 mollification band) is not inside the domain x in [{:.4}, {:.4}], y in [{:.4}, {:.4}]",
                bbox[0], bbox[1], bbox[2], bbox[3], domain[0], domain[1], domain[2], domain[3]
            ),
            VpmError::BodyOutsidePatch { body, bbox, allowed } => write!(
                f,
                "body {body} (bounding box x in [{:.4}, {:.4}], y in [{:.4}, {:.4}] incl. the \
                 mollification band) is not inside the domain x in [{:.4}, {:.4}], y in [{:.4}, {:.4}] \
                 that the refinement patch keeps for its bodies (the patch less the body clearance)",
                bbox[0], bbox[1], bbox[2], bbox[3], allowed[0], allowed[1], allowed[2], allowed[3]
            ),
            VpmError::UnknownBody { index, count } => {
                write!(f, "invalid body index {index}: allowed 0..{count}")
            }
            VpmError::NonFinite { step, t, what } => {
                write!(f, "non-finite {what} detected at step {step}, t = {t:.6e} s")
            }
            VpmError::OutOfMemory {
                nx,
                ny,
                needed,
                available,
            } => write!(
                f,
                "nx×ny = {nx}×{ny} needs ≈ {:.1} GB of memory, {:.1} GB available: use a coarser \
                 grid or a smaller domain",
                *needed as f64 / 1e9,
                *available as f64 / 1e9
            ),
        }
    }
}

impl std::error::Error for VpmError {}

/// `Err(InvalidParameter)` unless `ok`.
pub(crate) fn check(
    ok: bool,
    name: &'static str,
    value: f64,
    allowed: impl Into<String>,
) -> Result<(), VpmError> {
    if ok {
        Ok(())
    } else {
        Err(VpmError::InvalidParameter {
            name,
            value: format!("{value}"),
            allowed: allowed.into(),
        })
    }
}

/// `Err(InvalidParameter)` naming `name` unless `value` is finite and > 0.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), VpmError> {
    check(
        value.is_finite() && value > 0.0,
        name,
        value,
        "finite and > 0",
    )
}
