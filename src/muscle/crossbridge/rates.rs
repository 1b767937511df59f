//! Attachment and detachment rate functions f(x) and g(x) of eq. 3.7.
//!
//! * [`HuxleyRates`]: Huxley's (1957) functions, `f = f1·x/h` on 0 < x < h (else 0),
//!   `g = g1·x/h` for x > 0 and `g2` for x < 0, plus an optional extra detachment
//!   `g3·(x − h)/h` beyond h (the eccentric correction of later work, e.g. Zahalak 1981).
//! * [`PiecewiseLinearRates`]: user-defined rates, linear between knots (x, value), constant
//!   beyond the end knots; a repeated x makes a jump.
//!
//! x is the stretch of a cross-bridge, in any length unit (nm in the shipped problem files);
//! rates are in 1/s.

use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, Error, Result};

/// Huxley's (1957) rate functions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HuxleyRates {
    /// h, the largest stretch at which a bridge can attach (length unit of x).
    pub attachment_range: f64,
    /// f1, the attachment rate at x = h [1/s].
    pub attachment_rate: f64,
    /// g1, the detachment rate at x = h [1/s].
    pub detachment_rate: f64,
    /// g2, the (constant) detachment rate of compressed bridges, x < 0 [1/s].
    pub compressed_detachment_rate: f64,
    /// g3, the slope of the extra detachment rate `g3·(x − h)/h` beyond h [1/s]; 0 in Huxley 1957.
    #[serde(default)]
    pub overstretch_detachment_rate: f64,
}

impl HuxleyRates {
    /// Huxley's own choice (1957): g1/(f1 + g1) = 3/16 and g2/(f1 + g1) = 3.919, given h and
    /// the rate sum f1 + g1 (see `datasets/README.md`).
    pub fn huxley_1957(attachment_range: f64, rate_sum: f64) -> Self {
        Self {
            attachment_range,
            attachment_rate: rate_sum * 13.0 / 16.0,
            detachment_rate: rate_sum * 3.0 / 16.0,
            compressed_detachment_rate: rate_sum * 3.919,
            overstretch_detachment_rate: 0.0,
        }
    }

    /// f(x).
    pub fn attachment(&self, x: f64) -> f64 {
        if x > 0.0 && x < self.attachment_range {
            self.attachment_rate * x / self.attachment_range
        } else {
            0.0
        }
    }

    /// g(x).
    pub fn detachment(&self, x: f64) -> f64 {
        let h = self.attachment_range;
        if x < 0.0 {
            self.compressed_detachment_rate
        } else if x <= h {
            self.detachment_rate * x / h
        } else {
            (self.detachment_rate * x + self.overstretch_detachment_rate * (x - h)) / h
        }
    }

    /// f1 + g1, the rate that sets Huxley's velocity scale (f1 + g1)·h/2.
    pub fn rate_sum(&self) -> f64 {
        self.attachment_rate + self.detachment_rate
    }

    /// Checks every constant, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.attachment_range"), self.attachment_range)?;
        require_rate(
            &format!("{prefix}.attachment_rate"),
            self.attachment_rate,
            false,
        )?;
        require_rate(
            &format!("{prefix}.detachment_rate"),
            self.detachment_rate,
            false,
        )?;
        require_rate(
            &format!("{prefix}.compressed_detachment_rate"),
            self.compressed_detachment_rate,
            false,
        )?;
        require_rate(
            &format!("{prefix}.overstretch_detachment_rate"),
            self.overstretch_detachment_rate,
            true,
        )
    }
}

/// The smallest positive rate constant a problem may give [1/s]: below it a cross-bridge
/// cycles less than once in 11 days, nothing a contraction can show, and the distributions fall
/// into subnormal numbers, where the arithmetic is about 100× slower.
pub const MIN_RATE: f64 = 1e-6;

/// Checks a rate constant: finite, not negative, and either 0 (where `zero_allowed`) or at
/// least [`MIN_RATE`].
fn require_rate(field: &str, value: f64, zero_allowed: bool) -> Result<()> {
    if zero_allowed {
        require_non_negative(field, value)?;
        if value == 0.0 {
            return Ok(());
        }
    } else {
        require_positive(field, value)?;
    }
    if value < MIN_RATE {
        return Err(Error::invalid(
            field,
            format!(
                "{value:e} /s is below the smallest rate {MIN_RATE:e} /s (less than one cycle in \
                 11 days){}",
                if zero_allowed {
                    ": write 0 to switch it off"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(())
}

/// A rate that is linear between knots `[x, value]` and constant beyond the end knots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiecewiseLinearRate {
    /// Knots `[x, value]`, x non-decreasing; two knots at the same x make a jump.
    pub knots: Vec<[f64; 2]>,
}

impl PiecewiseLinearRate {
    /// The rate at x (right-continuous at a jump).
    pub fn value(&self, x: f64) -> f64 {
        let knots = &self.knots;
        let first = knots[0];
        let last = knots[knots.len() - 1];
        if x < first[0] {
            return first[1];
        }
        if x >= last[0] {
            return last[1];
        }
        // The first knot strictly to the right of x; x lies in [knots[i-1].x, knots[i].x).
        let i = knots.partition_point(|k| k[0] <= x);
        let (left, right) = (knots[i - 1], knots[i]);
        left[1] + (right[1] - left[1]) * (x - left[0]) / (right[0] - left[0])
    }

    fn validate(&self, field: &str) -> Result<()> {
        if self.knots.is_empty() {
            return Err(Error::invalid(field, "needs at least one knot [x, value]"));
        }
        for (i, [x, value]) in self.knots.iter().copied().enumerate() {
            if !x.is_finite() {
                return Err(Error::invalid(
                    format!("{field}[{i}]"),
                    format!("x must be finite, got {x}"),
                ));
            }
            require_rate(&format!("{field}[{i}] (rate)"), value, true)?;
            if i > 0 && x < self.knots[i - 1][0] {
                return Err(Error::invalid(
                    format!("{field}[{i}]"),
                    format!("knots must be sorted by x: {x} < {}", self.knots[i - 1][0]),
                ));
            }
            if i > 1 && x == self.knots[i - 2][0] {
                return Err(Error::invalid(
                    format!("{field}[{i}]"),
                    format!("at most two knots may share x = {x} (a jump)"),
                ));
            }
        }
        Ok(())
    }
}

/// User-defined piecewise-linear attachment and detachment rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiecewiseLinearRates {
    /// f(x) [1/s]; must vanish beyond both end knots (attachment only over a finite range).
    pub attachment: PiecewiseLinearRate,
    /// g(x) [1/s].
    pub detachment: PiecewiseLinearRate,
}

/// The rate functions f and g of eq. 3.7, chosen in the problem file by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum RateFunctions {
    /// Huxley (1957).
    #[serde(rename = "huxley-1957")]
    Huxley1957(HuxleyRates),
    /// Piecewise-linear, user-defined.
    PiecewiseLinear(PiecewiseLinearRates),
}

impl RateFunctions {
    /// Attachment rate f(x) [1/s].
    pub fn attachment(&self, x: f64) -> f64 {
        match self {
            Self::Huxley1957(r) => r.attachment(x),
            Self::PiecewiseLinear(r) => r.attachment.value(x),
        }
    }

    /// Detachment rate g(x) [1/s].
    pub fn detachment(&self, x: f64) -> f64 {
        match self {
            Self::Huxley1957(r) => r.detachment(x),
            Self::PiecewiseLinear(r) => r.detachment.value(x),
        }
    }

    /// The sorted stretches where f or g has a jump or a kink: between two of them both are
    /// linear in x, which the solver's exact path splitting relies on.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            Self::Huxley1957(r) => vec![0.0, r.attachment_range],
            Self::PiecewiseLinear(r) => {
                let mut points: Vec<f64> = r
                    .attachment
                    .knots
                    .iter()
                    .chain(r.detachment.knots.iter())
                    .map(|k| k[0])
                    .collect();
                points.sort_by(f64::total_cmp);
                points.dedup();
                points
            }
        }
    }

    /// Checks the rates (non-negative, h > 0, sorted knots, f = 0 far out), naming fields under
    /// `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::Huxley1957(r) => r.validate(prefix),
            Self::PiecewiseLinear(r) => {
                r.attachment
                    .validate(&format!("{prefix}.attachment.knots"))?;
                r.detachment
                    .validate(&format!("{prefix}.detachment.knots"))?;
                let knots = &r.attachment.knots;
                let (first, last) = (knots[0][1], knots[knots.len() - 1][1]);
                if first != 0.0 || last != 0.0 {
                    return Err(Error::invalid(
                        format!("{prefix}.attachment.knots"),
                        format!(
                            "the attachment rate must be 0 at both end knots (bridges attach \
                             over a finite range of x), got {first} and {last}"
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}
