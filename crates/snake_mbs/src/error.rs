//! Errors of the multibody model: one enum, every variant names the offending parameter and the
//! allowed range so the Python layer can forward the text verbatim as a `ValueError`.

use crate::matrices::LinkCountError;

/// Everything that can go wrong when building or stepping the MBS.
#[derive(Debug, Clone, PartialEq)]
pub enum MbsError {
    /// Fewer than two links (D and A need at least one joint) or more than
    /// [`crate::matrices::MAX_LINKS`] (the model is dense in N).
    LinkCount { given: usize },
    /// A parameter that must be finite and strictly positive.
    NotPositive { name: &'static str, value: f64 },
    /// A parameter that must be finite and non-negative.
    Negative { name: &'static str, value: f64 },
    /// A NaN or ±inf in an input array (`index` is the flat element index) or scalar.
    NonFinite {
        name: &'static str,
        index: Option<usize>,
        value: f64,
    },
    /// An input slice of the wrong length.
    Length {
        name: &'static str,
        expected: usize,
        given: usize,
    },
    /// `n_sub` must be in `[1, max]` (`max` = [`crate::MAX_SUBSTEPS`]).
    SubSteps { given: usize, max: usize },
    /// The mass matrix lost positive definiteness (only possible with non-finite state).
    Factorization { index: usize },
    /// The state became non-finite during a step; the state was left at the start of the step.
    Diverged { dt: f64 },
}

impl std::fmt::Display for MbsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::LinkCount { given } => crate::matrices::link_count_message(f, *given),
            Self::NotPositive { name, value } => {
                write!(f, "{name} must be a finite number > 0, got {value}")
            }
            Self::Negative { name, value } => {
                write!(f, "{name} must be a finite number >= 0, got {value}")
            }
            Self::NonFinite { name, index, value } => match index {
                Some(i) => write!(f, "{name}[{i}] must be finite, got {value}"),
                None => write!(f, "{name} must be finite, got {value}"),
            },
            Self::Length {
                name,
                expected,
                given,
            } => write!(f, "{name} must have length {expected}, got {given}"),
            Self::SubSteps { given, max } => {
                write!(f, "n_sub must be an integer in [1, {max}], got {given}")
            }
            Self::Factorization { index } => write!(
                f,
                "mass matrix M_theta is not positive definite (pivot {index}); the state is not finite"
            ),
            Self::Diverged { dt } => write!(
                f,
                "state became non-finite during a step of dt = {dt}; reduce dt or increase n_sub \
                 (state left unchanged)"
            ),
        }
    }
}

impl std::error::Error for MbsError {}

impl From<LinkCountError> for MbsError {
    fn from(e: LinkCountError) -> Self {
        Self::LinkCount { given: e.given }
    }
}

/// `Ok(())` if `value` is finite and > 0.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), MbsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MbsError::NotPositive { name, value })
    }
}

/// `Ok(())` if `value` is finite and >= 0.
pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<(), MbsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(MbsError::Negative { name, value })
    }
}

/// `Ok(())` if `values` has length `expected` and every element is finite.
pub(crate) fn check_slice(
    name: &'static str,
    values: &[f64],
    expected: usize,
) -> Result<(), MbsError> {
    if values.len() != expected {
        return Err(MbsError::Length {
            name,
            expected,
            given: values.len(),
        });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(MbsError::NonFinite {
            name,
            index: Some(i),
            value: values[i],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_parameter_and_range() {
        let e = check_positive("a", -1.0).unwrap_err();
        assert_eq!(e.to_string(), "a must be a finite number > 0, got -1");
        let e = check_slice("joint_torques", &[0.0, f64::NAN], 2).unwrap_err();
        assert!(e.to_string().starts_with("joint_torques[1] must be finite"));
        let e = check_slice("link_torques", &[0.0], 3).unwrap_err();
        assert_eq!(e.to_string(), "link_torques must have length 3, got 1");
        assert!(check_non_negative("c", 0.0).is_ok());
        assert!(check_non_negative("c", f64::INFINITY).is_err());
    }
}
