//! Series-element (tendon) force-length relations (chapter section 3.3.2.4), on the normalised
//! tendon length `l̃_T = l_T / l_ts` (l_ts the tendon slack length), in units of F_max.
//! Each curve has its exact inverse, which the elastic-tendon formulation needs.

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Result};

/// An exponential series element, the same type of curve as the parallel element (chapter
/// section 3.3.2.4; Thelen 2003's exponential form):
/// `f_T(l̃_T) = (exp(k(l̃_T − 1)/ε0) − 1)/(exp(k) − 1)` for l̃_T > 1, and 0 when slack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialTendon {
    /// Tendon strain ε0 at which the tendon force equals F_max.
    #[serde(default = "ExponentialTendon::default_strain")]
    pub strain_at_one_norm_force: f64,
    /// Exponential shape factor k.
    #[serde(default = "ExponentialTendon::default_shape")]
    pub shape_factor: f64,
}

impl ExponentialTendon {
    fn default_strain() -> f64 {
        0.049
    }
    fn default_shape() -> f64 {
        3.0
    }

    /// f_T(l̃_T).
    pub fn value(&self, l: f64) -> f64 {
        if l <= 1.0 {
            return 0.0;
        }
        let k = self.shape_factor;
        ((k * (l - 1.0) / self.strain_at_one_norm_force).exp() - 1.0) / (k.exp() - 1.0)
    }

    /// df_T/dl̃_T.
    pub fn derivative(&self, l: f64) -> f64 {
        if l <= 1.0 {
            return 0.0;
        }
        let k = self.shape_factor;
        let e0 = self.strain_at_one_norm_force;
        (k / e0) * (k * (l - 1.0) / e0).exp() / (k.exp() - 1.0)
    }

    /// d²f_T/dl̃_T².
    pub fn second_derivative(&self, l: f64) -> f64 {
        if l <= 1.0 {
            return 0.0;
        }
        let k = self.shape_factor;
        let e0 = self.strain_at_one_norm_force;
        (k / e0) * (k / e0) * (k * (l - 1.0) / e0).exp() / (k.exp() - 1.0)
    }

    /// d³f_T/dl̃_T³ = (k/ε0)·d²f_T/dl̃_T².
    pub fn third_derivative(&self, l: f64) -> f64 {
        self.shape_factor / self.strain_at_one_norm_force * self.second_derivative(l)
    }

    /// l̃_T at which f_T = `force`: `1 + (ε0/k)·ln(1 + force·(exp(k) − 1))`; the slack length
    /// for force ≤ 0.
    pub fn inverse(&self, force: f64) -> f64 {
        if force <= 0.0 {
            return 1.0;
        }
        let k = self.shape_factor;
        1.0 + (self.strain_at_one_norm_force / k) * (force * (k.exp() - 1.0)).ln_1p()
    }
}

impl Default for ExponentialTendon {
    fn default() -> Self {
        Self {
            strain_at_one_norm_force: Self::default_strain(),
            shape_factor: Self::default_shape(),
        }
    }
}

/// The De Groote et al. (2016) tendon curve exactly as OpenSim 4.6 evaluates it:
/// `f_T = c1·exp(kT(l̃_T − c2)) − c3`, c1 = 0.2, c2 = 1, c3 = 0.2, `kT = ln((1 + c3)/c1)/ε0`.
/// It is negative below the slack length (OpenSim bounds the force state to [0, 5]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeGrooteTendon {
    /// OpenSim's `tendon_strain_at_one_norm_force` ε0 (default 0.049).
    #[serde(default = "DeGrooteTendon::default_strain")]
    pub strain_at_one_norm_force: f64,
}

impl DeGrooteTendon {
    /// c1 of OpenSim's `DeGrooteFregly2016Muscle`.
    pub const C1: f64 = 0.2;
    /// c2.
    pub const C2: f64 = 1.0;
    /// c3.
    pub const C3: f64 = 0.2;

    fn default_strain() -> f64 {
        0.049
    }

    /// kT = ln((1 + c3)/c1)/(1 + ε0 − c2).
    pub fn stiffness_exponent(&self) -> f64 {
        ((1.0 + Self::C3) / Self::C1).ln() / (1.0 + self.strain_at_one_norm_force - Self::C2)
    }

    /// f_T(l̃_T).
    pub fn value(&self, l: f64) -> f64 {
        Self::C1 * (self.stiffness_exponent() * (l - Self::C2)).exp() - Self::C3
    }

    /// df_T/dl̃_T = c1·kT·exp(kT(l̃_T − c2)).
    pub fn derivative(&self, l: f64) -> f64 {
        let k = self.stiffness_exponent();
        Self::C1 * k * (k * (l - Self::C2)).exp()
    }

    /// d²f_T/dl̃_T² = c1·kT²·exp(kT(l̃_T − c2)).
    pub fn second_derivative(&self, l: f64) -> f64 {
        let k = self.stiffness_exponent();
        Self::C1 * k * k * (k * (l - Self::C2)).exp()
    }

    /// d³f_T/dl̃_T³ = c1·kT³·exp(kT(l̃_T − c2)).
    pub fn third_derivative(&self, l: f64) -> f64 {
        self.stiffness_exponent() * self.second_derivative(l)
    }

    /// OpenSim's inverse: l̃_T = ln((f_T + c3)/c1)/kT + c2.
    pub fn inverse(&self, force: f64) -> f64 {
        ((force + Self::C3) / Self::C1).ln() / self.stiffness_exponent() + Self::C2
    }
}

impl Default for DeGrooteTendon {
    fn default() -> Self {
        Self {
            strain_at_one_norm_force: Self::default_strain(),
        }
    }
}

/// The tendon (series element) curve of a muscle, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TendonForceLengthCurve {
    /// Exponential (chapter 3.3.2.4).
    Exponential(ExponentialTendon),
    /// De Groote et al. (2016), as in OpenSim.
    #[serde(rename = "de-groote-2016")]
    DeGroote2016(DeGrooteTendon),
}

impl Default for TendonForceLengthCurve {
    fn default() -> Self {
        Self::DeGroote2016(DeGrooteTendon::default())
    }
}

impl TendonForceLengthCurve {
    /// f_T(l̃_T) in units of F_max.
    pub fn value(&self, l: f64) -> f64 {
        match self {
            Self::Exponential(c) => c.value(l),
            Self::DeGroote2016(c) => c.value(l),
        }
    }

    /// df_T/dl̃_T.
    pub fn derivative(&self, l: f64) -> f64 {
        match self {
            Self::Exponential(c) => c.derivative(l),
            Self::DeGroote2016(c) => c.derivative(l),
        }
    }

    /// d²f_T/dl̃_T².
    pub fn second_derivative(&self, l: f64) -> f64 {
        match self {
            Self::Exponential(c) => c.second_derivative(l),
            Self::DeGroote2016(c) => c.second_derivative(l),
        }
    }

    /// d³f_T/dl̃_T³.
    pub fn third_derivative(&self, l: f64) -> f64 {
        match self {
            Self::Exponential(c) => c.third_derivative(l),
            Self::DeGroote2016(c) => c.third_derivative(l),
        }
    }

    /// l̃_T at which f_T = `force`.
    pub fn inverse(&self, force: f64) -> f64 {
        match self {
            Self::Exponential(c) => c.inverse(force),
            Self::DeGroote2016(c) => c.inverse(force),
        }
    }

    /// The smallest normalised force the curve reaches (−c3 for De Groote's, 0 otherwise).
    pub fn min_force(&self) -> f64 {
        match self {
            Self::Exponential(_) => 0.0,
            Self::DeGroote2016(_) => -DeGrooteTendon::C3,
        }
    }

    /// Checks the curve's parameters, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_derivative_matches_finite_difference_of_the_slope() {
        let curves = [
            TendonForceLengthCurve::DeGroote2016(DeGrooteTendon::default()),
            TendonForceLengthCurve::Exponential(ExponentialTendon::default()),
        ];
        for curve in curves {
            for l in [1.005, 1.02, 1.04, 1.06] {
                let h = 1e-7;
                let fd = (curve.derivative(l + h) - curve.derivative(l - h)) / (2.0 * h);
                let exact = curve.second_derivative(l);
                assert!(
                    (fd - exact).abs() < 1e-6 * exact.abs(),
                    "{curve:?} at {l}: {exact} vs {fd}"
                );
            }
        }
    }
}
