//! Active force-length relations f(l) of eq. 3.3, on the normalised fibre length
//! `l̃ = l / l_opt` (so that f(1) = 1 at the optimal length).

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Result};

/// A Gaussian-like curve `f(l̃) = exp(−((l̃ − 1)/w)²)` of configurable width w: the form of
/// Thelen (2003), whose shape parameter γ is `w²` (Thelen's γ = 0.45 is w ≈ 0.671; musco's
/// default w = 0.45 is the narrower curve of the team's elbow peer problem).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianForceLength {
    /// Width w (normalised length); f = e⁻¹ at l̃ = 1 ± w.
    #[serde(default = "GaussianForceLength::default_width")]
    pub width: f64,
}

impl GaussianForceLength {
    fn default_width() -> f64 {
        0.45
    }

    /// f(l̃).
    pub fn value(&self, l: f64) -> f64 {
        let x = (l - 1.0) / self.width;
        (-x * x).exp()
    }

    /// df/dl̃ = −2(l̃ − 1)/w² · f.
    pub fn derivative(&self, l: f64) -> f64 {
        -2.0 * (l - 1.0) / (self.width * self.width) * self.value(l)
    }

    /// d²f/dl̃² = (4x² − 2)/w² · f, x = (l̃ − 1)/w.
    pub fn second_derivative(&self, l: f64) -> f64 {
        let x = (l - 1.0) / self.width;
        (4.0 * x * x - 2.0) / (self.width * self.width) * self.value(l)
    }
}

impl Default for GaussianForceLength {
    fn default() -> Self {
        Self {
            width: Self::default_width(),
        }
    }
}

/// The sarcomere length-tension curve of frog fibres, Gordon, Huxley & Julian (1966), fig. 12
/// (the chapter's fig. 3.10): piecewise linear through O (1.27 µm, 0), A (1.67 µm, 0.84),
/// B (2.00 µm, 1), C (2.25 µm, 1) and D (3.65 µm, 0), zero outside [O, D].
///
/// The lengths are those of the filament-overlap construction of the paper (thick filament
/// 1.6 µm, thin filaments 2 × ~1.0 µm; D is where overlap ends, C where the thin filaments
/// reach the bare zone, B where they meet, A where the thick filaments meet the Z-discs; O is
/// the extrapolated zero of the steep ascending limb). The abstract of the paper reports the
/// measured plateau as 2.05–2.2 µm. The normalised length is `l̃ = s / s_opt` with s_opt the
/// optimal sarcomere length, by default the middle of the plateau (2.125 µm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GordonForceLength {
    /// Sarcomere length (µm) taken as l̃ = 1.
    #[serde(default = "GordonForceLength::default_optimal_sarcomere_length")]
    pub optimal_sarcomere_length_um: f64,
}

impl GordonForceLength {
    /// Sarcomere lengths (µm) of the points O, A, B, C, D of fig. 3.10.
    pub const SARCOMERE_LENGTHS_UM: [f64; 5] = [1.27, 1.67, 2.00, 2.25, 3.65];
    /// Relative tension at O, A, B, C, D.
    pub const TENSIONS: [f64; 5] = [0.0, 0.84, 1.0, 1.0, 0.0];

    fn default_optimal_sarcomere_length() -> f64 {
        2.125
    }

    /// Index of the linear piece that contains sarcomere length `s`, if any.
    fn piece(s: f64) -> Option<usize> {
        let p = &Self::SARCOMERE_LENGTHS_UM;
        (0..4).find(|&i| s >= p[i] && s < p[i + 1])
    }

    /// f(l̃): linear interpolation between the published points.
    pub fn value(&self, l: f64) -> f64 {
        let s = l * self.optimal_sarcomere_length_um;
        let (p, t) = (&Self::SARCOMERE_LENGTHS_UM, &Self::TENSIONS);
        match Self::piece(s) {
            Some(i) => t[i] + (t[i + 1] - t[i]) * (s - p[i]) / (p[i + 1] - p[i]),
            None => 0.0,
        }
    }

    /// df/dl̃ (one-sided from the right at the corner points).
    pub fn derivative(&self, l: f64) -> f64 {
        let s = l * self.optimal_sarcomere_length_um;
        let (p, t) = (&Self::SARCOMERE_LENGTHS_UM, &Self::TENSIONS);
        match Self::piece(s) {
            Some(i) => (t[i + 1] - t[i]) / (p[i + 1] - p[i]) * self.optimal_sarcomere_length_um,
            None => 0.0,
        }
    }

    /// d²f/dl̃²: zero on every linear piece (the corners have none).
    pub fn second_derivative(&self, _l: f64) -> f64 {
        0.0
    }
}

impl Default for GordonForceLength {
    fn default() -> Self {
        Self {
            optimal_sarcomere_length_um: Self::default_optimal_sarcomere_length(),
        }
    }
}

/// De Groote et al. (2016) active force-length curve, a sum of three Gaussian-like terms, exactly
/// as OpenSim 4.6's `DeGrooteFregly2016Muscle` evaluates it (with `active_force_width_scale` s):
/// `x = (l̃ − 1)/s + 1`, `f = Σ_j b1j·exp(−½(x − b2j)²/(b3j + b4j·x)²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeGrooteForceLength {
    /// OpenSim's `active_force_width_scale` (1 by default; > 1 widens the curve).
    #[serde(default = "DeGrooteForceLength::default_width_scale")]
    pub width_scale: f64,
}

impl DeGrooteForceLength {
    /// (b1j, b2j, b3j, b4j) for j = 1, 2, 3, from OpenSim's `DeGrooteFregly2016Muscle.h`.
    pub const COEFFICIENTS: [[f64; 4]; 3] = [
        [
            0.8150671134243542,
            1.055033428970575,
            0.162384573599574,
            0.063303448465465,
        ],
        [
            0.433004984392647,
            0.716775413397760,
            -0.029947116970696,
            0.200356847296188,
        ],
        [0.1, 1.0, 0.353553390593274, 0.0],
    ];

    fn default_width_scale() -> f64 {
        1.0
    }

    /// f(l̃).
    pub fn value(&self, l: f64) -> f64 {
        let x = (l - 1.0) / self.width_scale + 1.0;
        Self::COEFFICIENTS
            .iter()
            .map(|&[b1, b2, b3, b4]| {
                let d = b3 + b4 * x;
                b1 * (-0.5 * (x - b2) * (x - b2) / (d * d)).exp()
            })
            .sum()
    }

    /// df/dl̃ = (1/s) Σ b1·exp(−(b2 − x)²/(2(b3 + b4x)²))·(b2 − x)(b3 + b2·b4)/(b3 + b4x)³
    /// (OpenSim's formula).
    pub fn derivative(&self, l: f64) -> f64 {
        let x = (l - 1.0) / self.width_scale + 1.0;
        let sum: f64 = Self::COEFFICIENTS
            .iter()
            .map(|&[b1, b2, b3, b4]| {
                let d = b3 + b4 * x;
                b1 * (-(b2 - x) * (b2 - x) / (2.0 * d * d)).exp() * (b2 - x) * (b3 + b2 * b4)
                    / (d * d * d)
            })
            .sum();
        sum / self.width_scale
    }

    /// d²f/dl̃² = (1/s²) Σ b1·e^g·(g′² + g″), with g = −(x − b2)²/(2d²), d = b3 + b4·x,
    /// g′ = −(x − b2)·k/d³ (k = b3 + b2·b4, OpenSim's first derivative) and
    /// g″ = −k·(d − 3b4·(x − b2))/d⁴.
    pub fn second_derivative(&self, l: f64) -> f64 {
        let x = (l - 1.0) / self.width_scale + 1.0;
        let sum: f64 = Self::COEFFICIENTS
            .iter()
            .map(|&[b1, b2, b3, b4]| {
                let d = b3 + b4 * x;
                let k = b3 + b2 * b4;
                let g = -0.5 * (x - b2) * (x - b2) / (d * d);
                let g1 = -(x - b2) * k / (d * d * d);
                let g2 = -k * (d - 3.0 * b4 * (x - b2)) / (d * d * d * d);
                b1 * g.exp() * (g1 * g1 + g2)
            })
            .sum();
        sum / (self.width_scale * self.width_scale)
    }
}

impl Default for DeGrooteForceLength {
    fn default() -> Self {
        Self {
            width_scale: Self::default_width_scale(),
        }
    }
}

/// The active force-length curve of a muscle, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ActiveForceLengthCurve {
    /// Gaussian-like, configurable width.
    Gaussian(GaussianForceLength),
    /// Gordon, Huxley & Julian (1966) sarcomere curve.
    #[serde(rename = "gordon-1966")]
    Gordon1966(GordonForceLength),
    /// De Groote et al. (2016), as in OpenSim.
    #[serde(rename = "de-groote-2016")]
    DeGroote2016(DeGrooteForceLength),
}

impl Default for ActiveForceLengthCurve {
    fn default() -> Self {
        Self::Gaussian(GaussianForceLength::default())
    }
}

impl ActiveForceLengthCurve {
    /// f(l̃) at normalised fibre length l̃ = l/l_opt.
    pub fn value(&self, l: f64) -> f64 {
        match self {
            Self::Gaussian(c) => c.value(l),
            Self::Gordon1966(c) => c.value(l),
            Self::DeGroote2016(c) => c.value(l),
        }
    }

    /// df/dl̃.
    pub fn derivative(&self, l: f64) -> f64 {
        match self {
            Self::Gaussian(c) => c.derivative(l),
            Self::Gordon1966(c) => c.derivative(l),
            Self::DeGroote2016(c) => c.derivative(l),
        }
    }

    /// d²f/dl̃².
    pub fn second_derivative(&self, l: f64) -> f64 {
        match self {
            Self::Gaussian(c) => c.second_derivative(l),
            Self::Gordon1966(c) => c.second_derivative(l),
            Self::DeGroote2016(c) => c.second_derivative(l),
        }
    }

    /// Checks the curve's parameters, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::Gaussian(c) => require_positive(&format!("{prefix}.width"), c.width),
            Self::Gordon1966(c) => require_positive(
                &format!("{prefix}.optimal_sarcomere_length_um"),
                c.optimal_sarcomere_length_um,
            ),
            Self::DeGroote2016(c) => {
                require_positive(&format!("{prefix}.width_scale"), c.width_scale)
            }
        }
    }
}
