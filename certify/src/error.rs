//! The error type of the certificate functions.

use std::fmt;

/// Why a certificate could not be computed. Bad input is always an `Err`, never a panic,
/// a hang or a NaN in a result.
#[derive(Clone, Debug, PartialEq)]
pub enum CertificateError {
    /// A parameter is outside its admissible range (e.g. a non-positive sampling time).
    InvalidParameter {
        /// Name of the parameter, as in the function's documentation.
        name: &'static str,
        /// What was wrong with it.
        reason: String,
    },
    /// A number that must be finite is NaN or infinite.
    NonFinite {
        /// Name of the offending input.
        name: &'static str,
    },
    /// A decimal or fraction string could not be parsed.
    Parse {
        /// The string as given.
        input: String,
        /// What was wrong with it.
        reason: String,
    },
    /// A growth sequence is not a valid bound of Theorem 2.2 (γ_i ≥ 1, non-decreasing).
    InvalidGrowthSequence {
        /// Index i of the first offending γ_i (1-based, as in the thesis).
        index: usize,
        /// What was wrong with it.
        reason: String,
    },
    /// A horizon needs γ_i beyond the stored length of a sequence without a known tail.
    SequenceTooShort {
        /// The largest index that was needed.
        needed: usize,
        /// The number of stored values.
        available: usize,
    },
    /// An integral could not be computed to the requested accuracy.
    Quadrature {
        /// What happened.
        reason: String,
    },
    /// The optimal control problem of an estimate could not be built (bad bounds, a
    /// horizon the problem refuses, invalid solver settings).
    Problem {
        /// What the problem or solver reported.
        reason: String,
    },
}

impl CertificateError {
    /// Shorthand for [`CertificateError::InvalidParameter`].
    pub fn invalid(name: &'static str, reason: impl Into<String>) -> Self {
        CertificateError::InvalidParameter {
            name,
            reason: reason.into(),
        }
    }

    /// `Err(NonFinite)` unless `value` is finite.
    pub fn check_finite(name: &'static str, value: f64) -> Result<f64, Self> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(CertificateError::NonFinite { name })
        }
    }

    /// `Err` unless `value` is finite and strictly positive.
    pub fn check_positive(name: &'static str, value: f64) -> Result<f64, Self> {
        Self::check_finite(name, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(Self::invalid(name, format!("must be > 0, got {value}")))
        }
    }

    /// `Err` unless `value` is finite and non-negative.
    pub fn check_nonnegative(name: &'static str, value: f64) -> Result<f64, Self> {
        Self::check_finite(name, value)?;
        if value >= 0.0 {
            Ok(value)
        } else {
            Err(Self::invalid(name, format!("must be >= 0, got {value}")))
        }
    }
}

impl fmt::Display for CertificateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CertificateError::InvalidParameter { name, reason } => {
                write!(f, "invalid parameter `{name}`: {reason}")
            }
            CertificateError::NonFinite { name } => write!(f, "`{name}` is not finite"),
            CertificateError::Parse { input, reason } => {
                write!(f, "cannot parse `{input}` as an exact number: {reason}")
            }
            CertificateError::InvalidGrowthSequence { index, reason } => {
                write!(f, "invalid growth sequence at γ_{index}: {reason}")
            }
            CertificateError::SequenceTooShort { needed, available } => write!(
                f,
                "growth sequence has {available} values but γ_{needed} is needed \
                 (and its tail is unknown)"
            ),
            CertificateError::Quadrature { reason } => write!(f, "quadrature failed: {reason}"),
            CertificateError::Problem { reason } => {
                write!(f, "cannot set up the optimal control problem: {reason}")
            }
        }
    }
}

impl std::error::Error for CertificateError {}
