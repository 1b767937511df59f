//! Passive force-length relations of the parallel element (chapter section 3.3.2.4), on the
//! normalised fibre length `l̃ = l / l_opt`, in units of F_max.

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Result};

/// The exponential parallel element of Thelen (2003):
/// `f_P(l̃) = (exp(k(l̃ − 1)/ε0) − 1)/(exp(k) − 1)` for l̃ > 1, and 0 below (the element is slack
/// at the optimal length and does not resist compression — chapter section 3.3.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialPassive {
    /// Strain ε0 at which the passive force equals F_max.
    #[serde(default = "ExponentialPassive::default_strain")]
    pub strain_at_one_norm_force: f64,
    /// Exponential shape factor k.
    #[serde(default = "ExponentialPassive::default_shape")]
    pub shape_factor: f64,
}

impl ExponentialPassive {
    fn default_strain() -> f64 {
        0.6
    }
    fn default_shape() -> f64 {
        4.0
    }

    /// f_P(l̃).
    pub fn value(&self, l: f64) -> f64 {
        if l <= 1.0 {
            return 0.0;
        }
        let k = self.shape_factor;
        ((k * (l - 1.0) / self.strain_at_one_norm_force).exp() - 1.0) / (k.exp() - 1.0)
    }

    /// df_P/dl̃ (0 below the slack length; the slope jumps at l̃ = 1).
    pub fn derivative(&self, l: f64) -> f64 {
        if l <= 1.0 {
            return 0.0;
        }
        let k = self.shape_factor;
        let e0 = self.strain_at_one_norm_force;
        (k / e0) * (k * (l - 1.0) / e0).exp() / (k.exp() - 1.0)
    }

    /// d²f_P/dl̃² = (k/ε₀)·df_P/dl̃ (0 below the slack length).
    pub fn second_derivative(&self, l: f64) -> f64 {
        self.shape_factor / self.strain_at_one_norm_force * self.derivative(l)
    }
}

impl Default for ExponentialPassive {
    fn default() -> Self {
        Self {
            strain_at_one_norm_force: Self::default_strain(),
            shape_factor: Self::default_shape(),
        }
    }
}

/// The De Groote et al. (2016) passive fibre curve exactly as OpenSim 4.6 evaluates it, with
/// kPE = 4 and l̃_min = 0.2:
/// `f_P = (exp(kPE(l̃ − 1)/e0) − exp(kPE(0.2 − 1)/e0)) / (exp(kPE) − exp(kPE(0.2 − 1)/e0))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeGrootePassive {
    /// OpenSim's `passive_fiber_strain_at_one_norm_force` e0 (default 0.6).
    #[serde(default = "DeGrootePassive::default_strain")]
    pub strain_at_one_norm_force: f64,
}

impl DeGrootePassive {
    /// kPE of OpenSim's `DeGrooteFregly2016Muscle`.
    pub const K_PE: f64 = 4.0;
    /// Minimal normalised fibre length of OpenSim's `DeGrooteFregly2016Muscle`.
    pub const MIN_NORM_FIBER_LENGTH: f64 = 0.2;

    fn default_strain() -> f64 {
        0.6
    }

    fn offset(&self) -> f64 {
        (Self::K_PE * (Self::MIN_NORM_FIBER_LENGTH - 1.0) / self.strain_at_one_norm_force).exp()
    }

    /// f_P(l̃).
    pub fn value(&self, l: f64) -> f64 {
        let e0 = self.strain_at_one_norm_force;
        let offset = self.offset();
        ((Self::K_PE * (l - 1.0) / e0).exp() - offset) / (Self::K_PE.exp() - offset)
    }

    /// df_P/dl̃.
    pub fn derivative(&self, l: f64) -> f64 {
        let e0 = self.strain_at_one_norm_force;
        (Self::K_PE / e0) * (Self::K_PE * (l - 1.0) / e0).exp() / (Self::K_PE.exp() - self.offset())
    }

    /// d²f_P/dl̃² = (k_PE/ε₀)·df_P/dl̃.
    pub fn second_derivative(&self, l: f64) -> f64 {
        Self::K_PE / self.strain_at_one_norm_force * self.derivative(l)
    }
}

impl Default for DeGrootePassive {
    fn default() -> Self {
        Self {
            strain_at_one_norm_force: Self::default_strain(),
        }
    }
}

/// The passive parallel element of a muscle, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PassiveForceLengthCurve {
    /// No parallel element (OpenSim's `ignore_passive_fiber_force`).
    None,
    /// Thelen (2003) exponential.
    Exponential(ExponentialPassive),
    /// De Groote et al. (2016), as in OpenSim.
    #[serde(rename = "de-groote-2016")]
    DeGroote2016(DeGrootePassive),
}

impl Default for PassiveForceLengthCurve {
    fn default() -> Self {
        Self::Exponential(ExponentialPassive::default())
    }
}

impl PassiveForceLengthCurve {
    /// f_P(l̃) in units of F_max.
    pub fn value(&self, l: f64) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Exponential(c) => c.value(l),
            Self::DeGroote2016(c) => c.value(l),
        }
    }

    /// df_P/dl̃.
    pub fn derivative(&self, l: f64) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Exponential(c) => c.derivative(l),
            Self::DeGroote2016(c) => c.derivative(l),
        }
    }

    /// d²f_P/dl̃².
    pub fn second_derivative(&self, l: f64) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Exponential(c) => c.second_derivative(l),
            Self::DeGroote2016(c) => c.second_derivative(l),
        }
    }

    /// Checks the curve's parameters, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::None => Ok(()),
            Self::Exponential(c) => {
                require_positive(
                    &format!("{prefix}.strain_at_one_norm_force"),
                    c.strain_at_one_norm_force,
                )?;
                require_positive(&format!("{prefix}.shape_factor"), c.shape_factor)
            }
            Self::DeGroote2016(c) => require_positive(
                &format!("{prefix}.strain_at_one_norm_force"),
                c.strain_at_one_norm_force,
            ),
        }
    }
}
