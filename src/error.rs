//! The one error type of the library.
//!
//! Malformed input is an [`Error`]; a numerical solve that ran but did not succeed is a status
//! on its result, not an error (the Clarabel convention).

use std::path::PathBuf;

/// Everything that can go wrong when musco is given input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its valid range; `field` is its dotted name (as in a problem file).
    #[error("invalid value for `{field}`: {reason}")]
    InvalidParameter {
        /// Dotted name of the parameter, e.g. `muscle.optimal_fiber_length`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A problem file could not be read or parsed; the message names the line and key.
    #[error("{path}: {message}")]
    ProblemFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column where known.
        message: String,
    },
    /// A data file (CSV, .sto) is malformed.
    #[error("{path}{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    DataFile {
        /// The file.
        path: PathBuf,
        /// The 1-based line, where the fault has one.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A computation produced a non-finite number.
    #[error("non-finite value in {what} at t = {time} s")]
    NonFinite {
        /// What was being computed.
        what: String,
        /// Simulation or mesh time at which it happened.
        time: f64,
    },
    /// A nonlinear equation of the model has no solution in its domain.
    #[error("{0}")]
    NoSolution(String),
    /// Results could not be serialised (CSV, JSON).
    #[error("could not write {what}: {message}")]
    Serialization {
        /// What was being written.
        what: String,
        /// The serialiser's message.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
}

/// Result with musco's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Whether this is bad input (command-line status 1) rather than a computation that ran and
    /// failed ([`Error::NoSolution`], [`Error::NonFinite`]: status 2).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Error::NoSolution(_) | Error::NonFinite { .. })
    }

    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must be a finite number > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must be a finite number ≥ 0, got {value}"),
        ))
    }
}

/// Checks that `value` lies in the closed interval [low, high].
pub fn require_in_range(field: &str, value: f64, low: f64, high: f64) -> Result<()> {
    if value.is_finite() && value >= low && value <= high {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must lie in [{low}, {high}], got {value}"),
        ))
    }
}
