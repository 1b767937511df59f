//! Force-velocity relations: Hill's hyperbola (chapter eqs. 3.1 and 3.2) with an eccentric
//! branch, and the De Groote et al. (2016) curve as OpenSim implements it.
//!
//! Sign convention: **shortening velocity is positive**, as in the chapter. The normalised curves
//! take `ν = v / v_max`, the shortening velocity in units of the maximal contraction velocity.

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};

/// Hill's constants of eq. 3.1, `(v + b)(F + a) = b(F0 + a)`, in the data's own units
/// (`a`, `f0` in force units, `b` in velocity units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HillConstants {
    /// Hill's force constant `a` (force units).
    pub a: f64,
    /// Hill's velocity constant `b` (velocity units).
    pub b: f64,
    /// Isometric force `F0` (force units).
    pub f0: f64,
}

/// The dimensionless parametrisation of eq. 3.2: shape factor `c = F0/a` and maximal shortening
/// velocity `v0 = b·c` (the velocity where the force vanishes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HillShape {
    /// Shape factor `c = F0/a` of eq. 3.2 (the literature's curvature `a/F0` is `1/c`).
    pub c: f64,
    /// Maximal (unloaded) shortening velocity `v0 = b·c` (velocity units).
    pub v0: f64,
}

impl HillConstants {
    /// Validated constructor: all three constants must be finite and positive.
    pub fn new(a: f64, b: f64, f0: f64) -> Result<Self> {
        require_positive("a", a)?;
        require_positive("b", b)?;
        require_positive("f0", f0)?;
        Ok(Self { a, b, f0 })
    }

    /// Force at shortening velocity `v`: eq. 3.1 solved for F, `F = (b·F0 − a·v)/(v + b)`.
    pub fn force(&self, v: f64) -> f64 {
        (self.b * self.f0 - self.a * v) / (v + self.b)
    }

    /// dF/dv of [`HillConstants::force`]: `−b(F0 + a)/(v + b)²`.
    pub fn force_derivative(&self, v: f64) -> f64 {
        -self.b * (self.f0 + self.a) / ((v + self.b) * (v + self.b))
    }

    /// Shortening velocity at force `F`: eq. 3.1 solved for v, `v = b(F0 − F)/(F + a)`.
    pub fn velocity(&self, force: f64) -> f64 {
        self.b * (self.f0 - force) / (force + self.a)
    }

    /// dv/dF of [`HillConstants::velocity`]: `−b(F0 + a)/(F + a)²`.
    pub fn velocity_derivative(&self, force: f64) -> f64 {
        -self.b * (self.f0 + self.a) / ((force + self.a) * (force + self.a))
    }

    /// The left side minus the right side of eq. 3.1 at (v, F); zero on the curve.
    pub fn residual(&self, v: f64, force: f64) -> f64 {
        (v + self.b) * (force + self.a) - self.b * (self.f0 + self.a)
    }

    /// Maximal shortening velocity `v0 = b·F0/a` (eq. 3.2).
    pub fn max_velocity(&self) -> f64 {
        self.b * self.f0 / self.a
    }

    /// The eq. 3.2 parametrisation: `c = F0/a`, `v0 = b·c`.
    pub fn shape(&self) -> HillShape {
        let c = self.f0 / self.a;
        HillShape { c, v0: self.b * c }
    }

    /// Constants from the eq. 3.2 parametrisation and the isometric force:
    /// `a = F0/c`, `b = v0/c`.
    pub fn from_shape(shape: HillShape, f0: f64) -> Result<Self> {
        shape.validate()?;
        Self::new(f0 / shape.c, shape.v0 / shape.c, f0)
    }
}

impl HillShape {
    /// The chapter's fast-fibre preset (section 3.2.1): `c = 0.1`, `v0 = 8 l_r/s`.
    ///
    /// With the chapter's own definition `c = F0/a` this is `a/F0 = 10`, an almost straight
    /// force-velocity line; measured curvatures `a/F0` are 0.1–0.5 (see `docs/model.md`).
    pub const CHAPTER_FAST_FIBER: HillShape = HillShape { c: 0.1, v0: 8.0 };
    /// The chapter's slow-fibre preset (section 3.2.1): `c = 1`, `v0 = 2 l_r/s` (`a/F0 = 1`).
    pub const CHAPTER_SLOW_FIBER: HillShape = HillShape { c: 1.0, v0: 2.0 };

    /// Both numbers must be finite and positive.
    pub fn validate(&self) -> Result<()> {
        require_positive("c", self.c)?;
        require_positive("v0", self.v0)
    }

    /// Eq. 3.2: `g(v) = (1 − v/v0)/(1 + c·v/v0)`, so that `F = F0·g(v)`.
    pub fn g(&self, v: f64) -> f64 {
        let x = v / self.v0;
        (1.0 - x) / (1.0 + self.c * x)
    }

    /// dg/dv of eq. 3.2: `−(1 + c)/(v0 (1 + c·v/v0)²)`.
    pub fn g_derivative(&self, v: f64) -> f64 {
        let d = 1.0 + self.c * v / self.v0;
        -(1.0 + self.c) / (self.v0 * d * d)
    }
}

/// The lengthening (eccentric) branch: a rectangular hyperbola, continuous with the concentric
/// branch at ν = 0, rising towards a plateau `plateau·F0` as lengthening gets faster
/// (van Soest & Bobbert 1993; Haeufle et al. 2014):
///
/// `g(ν) = P − (P − 1)/(1 − s·ν/(P − 1))` for ν ≤ 0, with `s = slope_factor·(1 + c)`,
///
/// so that `g(0) = 1`, `g → P` as `ν → −∞`, and the slope at ν = 0 is `slope_factor` times the
/// concentric one, `−(1 + c)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EccentricBranch {
    /// Force asymptote `P` in units of F0 (the chapter: 1.2–1.8).
    #[serde(default = "EccentricBranch::default_plateau")]
    pub plateau: f64,
    /// Ratio of the eccentric to the concentric slope at ν = 0 (1 gives a curve with a
    /// continuous slope; van Soest & Bobbert 1993 use 2).
    #[serde(default = "EccentricBranch::default_slope_factor")]
    pub slope_factor: f64,
}

impl EccentricBranch {
    fn default_plateau() -> f64 {
        1.5
    }
    fn default_slope_factor() -> f64 {
        2.0
    }
}

impl Default for EccentricBranch {
    fn default() -> Self {
        Self {
            plateau: Self::default_plateau(),
            slope_factor: Self::default_slope_factor(),
        }
    }
}

/// Hill's normalised force-velocity curve (eq. 3.2) with `v0 = v_max`, extended by an
/// [`EccentricBranch`] for lengthening.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HillForceVelocity {
    /// Shape factor `c = F0/a` of eq. 3.2 (curvature `a/F0 = 1/c`; measured: c ≈ 2–10).
    #[serde(default = "HillForceVelocity::default_shape_factor")]
    pub shape_factor: f64,
    /// The lengthening branch.
    #[serde(default)]
    pub eccentric: EccentricBranch,
}

impl HillForceVelocity {
    fn default_shape_factor() -> f64 {
        4.0
    }

    /// The curve with Hill's curvature `a/F0` (so `c = F0/a`) and the default eccentric branch.
    pub fn from_curvature(a_over_f0: f64) -> Self {
        Self {
            shape_factor: 1.0 / a_over_f0,
            eccentric: EccentricBranch::default(),
        }
    }

    /// g(ν) at normalised shortening velocity ν = v/v_max.
    pub fn value(&self, nu: f64) -> f64 {
        let c = self.shape_factor;
        if nu >= 0.0 {
            (1.0 - nu) / (1.0 + c * nu)
        } else {
            let p1 = self.eccentric.plateau - 1.0;
            let s = self.eccentric.slope_factor * (1.0 + c);
            self.eccentric.plateau - p1 / (1.0 - s * nu / p1)
        }
    }

    /// dg/dν.
    pub fn derivative(&self, nu: f64) -> f64 {
        let c = self.shape_factor;
        if nu >= 0.0 {
            let d = 1.0 + c * nu;
            -(1.0 + c) / (d * d)
        } else {
            let p1 = self.eccentric.plateau - 1.0;
            let s = self.eccentric.slope_factor * (1.0 + c);
            let d = 1.0 - s * nu / p1;
            -s / (d * d)
        }
    }

    /// d²g/dν²: 2c(1 + c)/(1 + cν)³ shortening, −2s²/(p1·(1 − sν/p1)³) lengthening.
    pub fn second_derivative(&self, nu: f64) -> f64 {
        let c = self.shape_factor;
        if nu >= 0.0 {
            let d = 1.0 + c * nu;
            2.0 * c * (1.0 + c) / (d * d * d)
        } else {
            let p1 = self.eccentric.plateau - 1.0;
            let s = self.eccentric.slope_factor * (1.0 + c);
            let d = 1.0 - s * nu / p1;
            -2.0 * s * s / (p1 * d * d * d)
        }
    }

    /// ν at which g(ν) = `force` (the exact inverse of both branches); NaN outside the curve's
    /// range (−1/c, plateau).
    pub fn inverse(&self, force: f64) -> f64 {
        let c = self.shape_factor;
        if !(force > -1.0 / c && force < self.eccentric.plateau) {
            return f64::NAN;
        }
        if force <= 1.0 {
            (1.0 - force) / (1.0 + c * force)
        } else {
            let p1 = self.eccentric.plateau - 1.0;
            let s = self.eccentric.slope_factor * (1.0 + c);
            // P − g = p1/(1 − sν/p1)  ⇒  ν = (p1/s)(1 − p1/(P − g))
            (p1 / s) * (1.0 - p1 / (self.eccentric.plateau - force))
        }
    }

    /// Checks c > 0, plateau > 1 and slope factor > 0, naming the field under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.shape_factor"), self.shape_factor)?;
        require_positive(
            &format!("{prefix}.eccentric.slope_factor"),
            self.eccentric.slope_factor,
        )?;
        if !(self.eccentric.plateau.is_finite() && self.eccentric.plateau > 1.0) {
            return Err(Error::invalid(
                format!("{prefix}.eccentric.plateau"),
                format!(
                    "must be > 1 (in units of F0), got {}",
                    self.eccentric.plateau
                ),
            ));
        }
        Ok(())
    }
}

impl Default for HillForceVelocity {
    fn default() -> Self {
        Self {
            shape_factor: Self::default_shape_factor(),
            eccentric: EccentricBranch::default(),
        }
    }
}

/// The De Groote et al. (2016) force-velocity curve exactly as OpenSim 4.6's
/// `DeGrooteFregly2016Muscle` evaluates it: `f_V(ṽ) = d1·asinh(d2·ṽ + d3) + d4`, where OpenSim's
/// ṽ is the normalised *lengthening* velocity, so ṽ = −ν here.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeGrooteForceVelocity {}

impl DeGrooteForceVelocity {
    /// d1 of De Groote et al. (2016), as in OpenSim.
    pub const D1: f64 = -0.3211346127989808;
    /// d2.
    pub const D2: f64 = -8.149;
    /// d3.
    pub const D3: f64 = -0.374;
    /// d4.
    pub const D4: f64 = 0.8825327733249912;

    /// f_V at OpenSim's normalised lengthening velocity ṽ, written as OpenSim writes it
    /// (`d1·ln(x + sqrt(x² + 1)) + d4`), so results agree with OpenSim to the last bit.
    pub fn value_lengthening(&self, v_tilde: f64) -> f64 {
        let x = Self::D2 * v_tilde + Self::D3;
        Self::D1 * (x + (x * x + 1.0).sqrt()).ln() + Self::D4
    }

    /// d f_V / dṽ = d1·d2/sqrt((d2ṽ + d3)² + 1).
    pub fn derivative_lengthening(&self, v_tilde: f64) -> f64 {
        let x = Self::D2 * v_tilde + Self::D3;
        Self::D1 * Self::D2 / (x * x + 1.0).sqrt()
    }

    /// d² f_V / dṽ² = −d1·d2²·x/(x² + 1)^(3/2), x = d2ṽ + d3.
    pub fn second_derivative_lengthening(&self, v_tilde: f64) -> f64 {
        let x = Self::D2 * v_tilde + Self::D3;
        let r = x * x + 1.0;
        -Self::D1 * Self::D2 * Self::D2 * x / (r * r.sqrt())
    }

    /// OpenSim's inverse: ṽ = (sinh((f_V − d4)/d1) − d3)/d2.
    pub fn inverse_lengthening(&self, force: f64) -> f64 {
        (((force - Self::D4) / Self::D1).sinh() - Self::D3) / Self::D2
    }

    /// f_V at normalised shortening velocity ν (musco's convention).
    pub fn value(&self, nu: f64) -> f64 {
        self.value_lengthening(-nu)
    }

    /// d f_V/dν.
    pub fn derivative(&self, nu: f64) -> f64 {
        -self.derivative_lengthening(-nu)
    }

    /// d² f_V/dν².
    pub fn second_derivative(&self, nu: f64) -> f64 {
        self.second_derivative_lengthening(-nu)
    }

    /// ν at which f_V(ν) = `force`.
    pub fn inverse(&self, force: f64) -> f64 {
        -self.inverse_lengthening(force)
    }
}

/// The force-velocity curve of a muscle, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ForceVelocityCurve {
    /// Hill's hyperbola with an eccentric branch.
    Hill(HillForceVelocity),
    /// De Groote et al. (2016), as in OpenSim.
    #[serde(rename = "de-groote-2016")]
    DeGroote2016(DeGrooteForceVelocity),
}

impl Default for ForceVelocityCurve {
    fn default() -> Self {
        ForceVelocityCurve::Hill(HillForceVelocity::default())
    }
}

impl ForceVelocityCurve {
    /// g(ν) at normalised shortening velocity ν = v/v_max (g(0) = 1).
    pub fn value(&self, nu: f64) -> f64 {
        match self {
            Self::Hill(c) => c.value(nu),
            Self::DeGroote2016(c) => c.value(nu),
        }
    }

    /// dg/dν.
    pub fn derivative(&self, nu: f64) -> f64 {
        match self {
            Self::Hill(c) => c.derivative(nu),
            Self::DeGroote2016(c) => c.derivative(nu),
        }
    }

    /// d²g/dν².
    pub fn second_derivative(&self, nu: f64) -> f64 {
        match self {
            Self::Hill(c) => c.second_derivative(nu),
            Self::DeGroote2016(c) => c.second_derivative(nu),
        }
    }

    /// ν at which g(ν) equals `force` (both curves are strictly decreasing in ν); NaN where
    /// the curve never reaches `force`.
    pub fn inverse(&self, force: f64) -> f64 {
        match self {
            Self::Hill(c) => c.inverse(force),
            Self::DeGroote2016(c) => c.inverse(force),
        }
    }

    /// Checks the curve's parameters, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::Hill(c) => c.validate(prefix),
            Self::DeGroote2016(_) => Ok(()),
        }
    }
}
