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
    #[error("non-finite value in {what} at t = {} s", number(*time))]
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

/// The message of `error` and its chain of causes, as the command line prints it after
/// `error: `: the message, then a line `  caused by: …` for each cause the text before it does
/// not already quote (as `path: reason` errors do).
pub fn describe(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut previous = text.clone();
    let mut source = error.source();
    while let Some(cause) = source {
        let message = cause.to_string();
        if !previous.contains(&message) {
            text.push_str("\n  caused by: ");
            text.push_str(&message);
        }
        previous = message;
        source = cause.source();
    }
    text
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must be a finite number > 0, got {}", number(value)),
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
            format!("must be a finite number ≥ 0, got {}", number(value)),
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
            format!(
                "must lie in [{}, {}], got {}",
                number(low),
                number(high),
                number(value)
            ),
        ))
    }
}

/// A number as every user-facing message and summary prints it: the shortest text that reads
/// back as the same f64 (Rust's round-trip formatting), in exponent form (`1e308`, `2.5e-7`)
/// outside 1e-5 ≤ |x| < 1e16, where `{}` would print up to 309 digits. `NaN`, `inf`, `-inf`
/// as they are.
pub fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-5..1e16).contains(&magnitude) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A number with `places` decimals, as tables and summaries print it (`{:.6}`), in exponent
/// form with `places` decimals of mantissa outside 1e-4 ≤ |x| < 1e9, where `{:.6}` would
/// print up to 309 digits or only zeros.
pub fn fixed(x: f64, places: usize) -> String {
    let magnitude = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-4..1e9).contains(&magnitude) {
        format!("{x:.places$e}")
    } else {
        format!("{x:.places$}")
    }
}

/// [`require_in_range`] for a physical magnitude: `value` in [low, high] with its `unit`, and
/// a message saying the range is where musco's models and checks hold.
pub fn require_magnitude(field: &str, value: f64, low: f64, high: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= low && value <= high {
        Ok(())
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(Error::invalid(
            field,
            format!(
                "{}{unit} is outside [{}, {}]{unit}, the range of physically meaningful \
                 values musco accepts",
                number(value),
                number(low),
                number(high)
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::{fixed, number};

    #[test]
    fn fixed_decimals_stay_short() {
        assert_eq!(fixed(0.123456789, 6), "0.123457");
        assert_eq!(fixed(1e200, 6), "1.000000e200");
        assert_eq!(fixed(-3.5e-9, 3), "-3.500e-9");
        assert_eq!(fixed(0.0, 4), "0.0000");
    }

    #[test]
    fn numbers_are_short_and_round_trip() {
        for (x, text) in [
            (1e308, "1e308"),
            (1.4e281, "1.4e281"),
            (624.3, "624.3"),
            (0.04, "0.04"),
            (1e-300, "1e-300"),
            (0.0, "0"),
            (-2.5e-7, "-2.5e-7"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(number(x), text);
        }
        for x in [1.0 / 3.0, 1e16 + 2.0, 9.999e15, 1e-5, 123456.789] {
            let text = number(x);
            assert!(text.len() <= 24, "{text}");
            assert_eq!(text.parse::<f64>().unwrap(), x);
        }
    }
}
