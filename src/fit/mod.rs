//! Identification of Hill's constants a, b, F0 from measured force-velocity points
//! (chapter eq. 3.1, `(v + b)(F + a) = b(F0 + a)`), with standard errors, t-based confidence
//! intervals, correlations and a verdict on whether the data determine the constants at all.
//!
//! Method (see `docs/fitting.md`): a start from the algebraic linearisation
//! `v·F = −a·v − b·F + b·F0` (linear least squares in a, b and b·F0), then Levenberg–Marquardt
//! on the chosen residuals in log-parameters (so a, b, F0 stay positive), then the covariance
//! `s²(JᵀJ)⁻¹` with J the Jacobian in the original constants and `s² = Σr²/(n − p)` — the
//! estimate SciPy's `curve_fit` reports as `pcov`.
//!
//! Velocities here follow the chapter: shortening positive. Lengthening points belong to the
//! eccentric branch ([`eccentric`]) and are rejected by [`fit_hill`].

// `!(x > 0.0)` is meant where it appears: it also rejects NaN. Index loops over 3×3 arrays
// read like the formulas they implement.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

mod bootstrap;
pub mod eccentric;
pub(crate) mod linalg;
mod lm;
mod model;
pub mod report;
pub mod series;
pub mod stats;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::muscle::HillConstants;

pub use bootstrap::{bootstrap, BootstrapIntervals};
pub use lm::Termination;
pub use model::{OrthogonalScales, ResidualKind};

use crate::numerics::dense::{symmetric_eigenvalues, Mat3, Vec3};
use linalg::{inverse_spd, solve_spd};
use lm::{LeastSquaresProblem, NormalEquations};

/// Names of the three constants in the order of every array of this module.
pub const PARAMETER_NAMES: [&str; 3] = ["a", "b", "f0"];

/// Measured force-velocity points (shortening velocity ≥ 0), with optional weights
/// (inverse variances; `curve_fit`'s `sigma = 1/sqrt(w)`).
#[derive(Debug, Clone, Copy)]
pub struct Points<'a> {
    /// Shortening velocities.
    pub velocity: &'a [f64],
    /// Forces.
    pub force: &'a [f64],
    /// Weights, one per point.
    pub weights: Option<&'a [f64]>,
}

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Which variable carries the error.
    pub residuals: ResidualKind,
    /// Hold F0 at this measured isometric force.
    pub fixed_f0: Option<f64>,
    /// Starting constants (default: the linearisation's solution).
    pub start: Option<HillConstants>,
    /// Axis scales for orthogonal residuals (default: the data's ranges).
    pub orthogonal_scales: Option<OrthogonalScales>,
    /// Iteration limit of Levenberg–Marquardt.
    pub max_iterations: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            residuals: ResidualKind::Force,
            fixed_f0: None,
            start: None,
            orthogonal_scales: None,
            max_iterations: 500,
        }
    }
}

/// A derived quantity with its delta-method standard error and t-based 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Standard error (NaN without degrees of freedom).
    pub standard_error: f64,
    /// 95 % confidence interval `value ± t·standard_error`.
    pub ci95: [f64; 2],
}

/// Least-squares straight line `F = intercept + slope·v`: what near-linear data do determine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearTrend {
    /// Force at v = 0.
    pub intercept: f64,
    /// dF/dv.
    pub slope: Estimate,
}

/// The numbers behind the identifiability verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Identifiability {
    /// Residual degrees of freedom n − p.
    pub degrees_of_freedom: usize,
    /// Correlation of the estimates of a and b.
    pub correlation_ab: f64,
    /// Condition number of the correlation matrix of the free constants.
    pub condition_number: f64,
    /// Upper over lower 95 % bound of a and of b (infinite when the interval reaches 0).
    pub ci_ratio: [f64; 2],
    /// Constants driven to a bound (0 or ∞) of the log-parametrisation: there the gradient
    /// does not vanish and the best positive fit is not an interior optimum.
    pub at_bound: [bool; 3],
}

impl Identifiability {
    /// |corr(a, b)| above this: a and b cannot be told apart.
    pub const MAX_CORRELATION: f64 = 0.999;
    /// Condition number of the correlation matrix above this: ill-conditioned.
    pub const MAX_CONDITION: f64 = 1e4;
    /// 95 % intervals whose ends differ by more than this factor: a or b is undetermined.
    pub const MAX_CI_RATIO: f64 = 10.0;
    /// A relative gradient above this at convergence marks a constant at its bound.
    pub const BOUND_GRADIENT: f64 = 1e-6;

    /// Whether the data determine a, b and F0.
    pub fn identifiable(&self) -> bool {
        self.degrees_of_freedom > 0
            && !self.at_bound.iter().any(|&b| b)
            && self.correlation_ab.abs() <= Self::MAX_CORRELATION
            && self.condition_number <= Self::MAX_CONDITION
            && self.ci_ratio.iter().all(|&r| r <= Self::MAX_CI_RATIO)
    }

    /// Plain-words reasons why not (empty when identifiable).
    pub fn reasons(&self) -> Vec<String> {
        let mut reasons = Vec::new();
        if self.degrees_of_freedom == 0 {
            reasons.push(
                "as many constants as points: the curve interpolates, no uncertainty can be estimated"
                    .to_string(),
            );
            return reasons;
        }
        for (name, at_bound) in PARAMETER_NAMES.iter().zip(self.at_bound) {
            if at_bound {
                reasons.push(format!(
                    "the best fit with positive constants drives {name} to its bound (0 or ∞): \
                     the data are not a Hill hyperbola with positive a and b"
                ));
            }
        }
        if self.correlation_ab.abs() > Self::MAX_CORRELATION {
            reasons.push(format!(
                "a and b are almost perfectly correlated (corr = {:.4}): the data cannot separate them",
                self.correlation_ab
            ));
        }
        if !(self.condition_number <= Self::MAX_CONDITION) {
            reasons.push(format!(
                "the normal equations are ill-conditioned (condition number {:.2e})",
                self.condition_number
            ));
        }
        for (name, ratio) in ["a", "b"].iter().zip(self.ci_ratio) {
            if !(ratio <= Self::MAX_CI_RATIO) {
                if ratio.is_finite() {
                    reasons.push(format!(
                        "the 95 % interval of {name} spans a factor {ratio:.3e}"
                    ));
                } else {
                    reasons.push(format!("the 95 % interval of {name} reaches zero"));
                }
            }
        }
        reasons
    }
}

/// A fitted Hill curve with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HillFit {
    /// The constants at the optimum.
    pub constants: HillConstants,
    /// The residuals minimised.
    pub residuals: ResidualKind,
    /// Whether F0 was held fixed.
    pub fixed_f0: bool,
    /// Number of points.
    pub n: usize,
    /// Covariance `s²(JᵀJ)⁻¹` of (a, b, F0) (zero rows for fixed F0; NaN without dof).
    pub covariance: [[f64; 3]; 3],
    /// Standard errors of (a, b, F0).
    pub standard_errors: [f64; 3],
    /// 95 % intervals of (a, b, F0) from Student's t with n − p degrees of freedom.
    pub ci95: [[f64; 2]; 3],
    /// Correlation matrix of (a, b, F0).
    pub correlation: [[f64; 3]; 3],
    /// Shape factor c = F0/a (eq. 3.2).
    pub c: Estimate,
    /// Maximal shortening velocity v0 = b·F0/a (eq. 3.2).
    pub v0: Estimate,
    /// Curvature a/F0.
    pub curvature: Estimate,
    /// Σ wᵢ rᵢ² of the minimised residuals.
    pub ssr: f64,
    /// sqrt(Σ wᵢ rᵢ² / n).
    pub rmse: f64,
    /// Coefficient of determination of the measured variable (velocity for velocity
    /// residuals, force otherwise).
    pub r2: f64,
    /// Levenberg–Marquardt iterations (trial steps).
    pub iterations: u64,
    /// Why the iteration stopped.
    pub termination: Termination,
    /// Jᵀr at the optimum, in the original constants.
    pub gradient: [f64; 3],
    /// |Jⱼᵀr| / (‖Jⱼ‖‖r‖) for each constant (0 for a fixed one).
    pub relative_gradient: [f64; 3],
    /// The numbers behind the identifiability verdict.
    pub identifiability: Identifiability,
    /// The straight line through the points.
    pub linear_trend: LinearTrend,
    /// Where the iteration started.
    pub start: HillConstants,
}

impl HillFit {
    /// Standard error of the fitted force at velocity `v` (delta method).
    pub fn force_standard_error(&self, v: f64) -> f64 {
        let HillConstants { a, b, f0 } = self.constants;
        let d = v + b;
        let g = [-v / d, v * (f0 + a) / (d * d), b / d];
        quadratic_form(&self.covariance, &g).sqrt()
    }
}

fn quadratic_form(m: &Mat3, g: &Vec3) -> f64 {
    let mut s = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            s += g[i] * m[i][j] * g[j];
        }
    }
    s
}

/// The Hill least-squares problem in log-constants θ = (ln a, ln b, ln F0).
struct HillProblem<'a> {
    points: Points<'a>,
    kind: ResidualKind,
    scales: OrthogonalScales,
    /// sqrt(wᵢ), computed once (`None`: unweighted, no square roots per evaluation).
    sqrt_weights: Option<Vec<f64>>,
}

impl HillProblem<'_> {
    /// The normal equations with the residual of one point given by `residual(v, F)` returning
    /// (r, ∂r/∂p, |measured value|); monomorphised per residual kind so the loop has no branch
    /// on it. With `second_order`, also Σ wᵢrᵢ∇²rᵢ in log-constants:
    /// ∂²r/∂θᵢ∂θⱼ = pᵢpⱼ ∂²r/∂pᵢ∂pⱼ + δᵢⱼ pᵢ ∂r/∂pᵢ.
    #[inline(always)]
    fn accumulate<const SECOND_ORDER: bool>(
        &self,
        p: Vec3,
        hill: &HillConstants,
        sqrt_weight: impl Fn(usize) -> f64,
        residual: impl Fn(f64, f64) -> Option<(f64, Vec3, f64)>,
    ) -> Option<NormalEquations> {
        // Accumulated in locals (registers), lower triangle only.
        let (mut h00, mut h10, mut h11, mut h20, mut h21, mut h22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut g0, mut g1, mut g2) = (0.0, 0.0, 0.0);
        let (mut ssr, mut rounding) = (0.0, 0.0);
        let mut s = [0.0; 6];
        for i in 0..self.points.velocity.len() {
            let (v, f) = (self.points.velocity[i], self.points.force[i]);
            let (r, g, measured) = residual(v, f)?;
            let sw = sqrt_weight(i);
            if SECOND_ORDER {
                let d2 = model::point_second_derivatives(self.kind, hill, v, f);
                let wr = sw * sw * r;
                for k in 0..6 {
                    s[k] += wr * d2[k];
                }
            }
            rounding += sw * sw * r.abs() * (measured + r.abs());
            let r = sw * r;
            // ∂r/∂ln p = p ∂r/∂p.
            let (j0, j1, j2) = (sw * g[0] * p[0], sw * g[1] * p[1], sw * g[2] * p[2]);
            ssr += r * r;
            g0 += j0 * r;
            g1 += j1 * r;
            g2 += j2 * r;
            h00 += j0 * j0;
            h10 += j1 * j0;
            h11 += j1 * j1;
            h20 += j2 * j0;
            h21 += j2 * j1;
            h22 += j2 * j2;
        }
        // s holds Σ wr ∂²r/∂pᵢ∂pⱼ; scale by pᵢpⱼ. The first-derivative part of the chain rule,
        // Σ wr pᵢ ∂r/∂pᵢ on the diagonal, is the gradient Jᵀr itself.
        let diagonal = if SECOND_ORDER { [g0, g1, g2] } else { [0.0; 3] };
        let (s00, s01, s02) = (
            s[0] * p[0] * p[0] + diagonal[0],
            s[1] * p[0] * p[1],
            s[2] * p[0] * p[2],
        );
        let (s11, s12) = (s[3] * p[1] * p[1] + diagonal[1], s[4] * p[1] * p[2]);
        let s22 = s[5] * p[2] * p[2] + diagonal[2];
        let eq = NormalEquations {
            half_ssr: 0.5 * ssr,
            half_ssr_rounding: f64::EPSILON * rounding,
            gradient: [g0, g1, g2],
            hessian: [[h00, h10, h20], [h10, h11, h21], [h20, h21, h22]],
            second_order: [[s00, s01, s02], [s01, s11, s12], [s02, s12, s22]],
        };
        eq.half_ssr.is_finite().then_some(eq)
    }

    /// Dispatches to [`Self::accumulate`] monomorphised on the residual kind and order.
    #[inline(always)]
    fn by_kind(
        &self,
        p: Vec3,
        hill: &HillConstants,
        second_order: bool,
        sqrt_weight: impl Fn(usize) -> f64 + Copy,
    ) -> Option<NormalEquations> {
        let scales = self.scales;
        let force = |v: f64, f: f64| {
            model::point_residual(ResidualKind::Force, hill, &scales, v, f)
                .map(|(r, g)| (r, g, f.abs()))
        };
        let velocity = |v: f64, f: f64| {
            model::point_residual(ResidualKind::Velocity, hill, &scales, v, f)
                .map(|(r, g)| (r, g, v.abs()))
        };
        let w = sqrt_weight;
        match (self.kind, second_order) {
            (ResidualKind::Force, false) => self.accumulate::<false>(p, hill, w, force),
            (ResidualKind::Force, true) => self.accumulate::<true>(p, hill, w, force),
            (ResidualKind::Velocity, false) => self.accumulate::<false>(p, hill, w, velocity),
            (ResidualKind::Velocity, true) => self.accumulate::<true>(p, hill, w, velocity),
            // Orthogonal residuals have no second-order term here.
            (ResidualKind::Orthogonal, _) => self.accumulate::<false>(p, hill, w, |v, f| {
                model::point_residual(ResidualKind::Orthogonal, hill, &scales, v, f)
                    .map(|(r, g)| (r, g, v.abs() / scales.velocity + f.abs() / scales.force))
            }),
        }
    }
}

impl LeastSquaresProblem for HillProblem<'_> {
    fn normal_equations(&self, theta: &Vec3, second_order: bool) -> Option<NormalEquations> {
        let p = theta.map(f64::exp);
        let hill = HillConstants {
            a: p[0],
            b: p[1],
            f0: p[2],
        };
        // Monomorphised on the weighting too: unweighted fits multiply by no weight at all.
        match &self.sqrt_weights {
            Some(weights) => self.by_kind(p, &hill, second_order, |i| weights[i]),
            None => self.by_kind(p, &hill, second_order, |_| 1.0),
        }
    }
}

fn validate(points: &Points, options: &FitOptions) -> Result<()> {
    let n = points.velocity.len();
    if points.force.len() != n {
        return Err(Error::invalid(
            "force",
            format!("{} forces for {n} velocities", points.force.len()),
        ));
    }
    if n < 3 {
        return Err(Error::invalid(
            "points",
            format!("{n} usable shortening points; at least 3 are needed to fit a, b and F0"),
        ));
    }
    for i in 0..n {
        let (v, f) = (points.velocity[i], points.force[i]);
        if !v.is_finite() || !f.is_finite() {
            return Err(Error::invalid(
                "points",
                format!("point {} is not finite (v = {v}, F = {f})", i + 1),
            ));
        }
        if v < 0.0 {
            return Err(Error::invalid(
                "velocity",
                format!(
                    "point {} has v = {v} < 0 (lengthening); fit it with the eccentric branch",
                    i + 1
                ),
            ));
        }
    }
    if let Some(w) = points.weights {
        if w.len() != n {
            return Err(Error::invalid(
                "weights",
                format!("{} weights for {n} points", w.len()),
            ));
        }
        if let Some((i, w)) = w
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w > 0.0))
        {
            return Err(Error::invalid(
                "weights",
                format!(
                    "weight of point {} is {w}; weights must be finite and > 0",
                    i + 1
                ),
            ));
        }
    }
    let v_first = points.velocity[0];
    if points.velocity.iter().all(|&v| v == v_first) {
        return Err(Error::invalid(
            "velocity",
            format!("all {n} points are at one velocity ({v_first}); the curve is undetermined"),
        ));
    }
    let f_first = points.force[0];
    if points.force.iter().all(|&f| f == f_first) {
        return Err(Error::invalid(
            "force",
            format!("all {n} points have one force ({f_first}); the curve is undetermined"),
        ));
    }
    if points.force.iter().all(|&f| f <= 0.0) {
        return Err(Error::invalid(
            "force",
            "no force is positive; a muscle pulls (F > 0)",
        ));
    }
    if let Some(f0) = options.fixed_f0 {
        crate::error::require_positive("f0", f0)?;
    }
    if options.max_iterations == 0 {
        return Err(Error::invalid(
            "max_iterations",
            "must be at least 1 (0 iterations cannot fit)",
        ));
    }
    Ok(())
}

/// Hill's constants from the linearisation `v·F = −a·v − b·F + b·F0`, solved by weighted
/// linear least squares in (a, b, b·F0) (with F0 fixed: in (a, b)); `None` when the solution
/// is not positive.
pub fn linear_start(points: &Points, fixed_f0: Option<f64>) -> Option<HillConstants> {
    algebraic_fit(points, fixed_f0, |_, _| 1.0)
}

/// The linearisation with each point's weight multiplied by `extra(v, F)`.
fn algebraic_fit(
    points: &Points,
    fixed_f0: Option<f64>,
    extra: impl Fn(f64, f64) -> f64,
) -> Option<HillConstants> {
    // Monomorphised on the weighting: unweighted data multiply by no weight.
    match points.weights {
        Some(weights) => {
            algebraic_fit_weighted(points, fixed_f0, |i, v, f| weights[i] * extra(v, f))
        }
        None => algebraic_fit_weighted(points, fixed_f0, |_, v, f| extra(v, f)),
    }
}

#[inline(always)]
fn algebraic_fit_weighted(
    points: &Points,
    fixed_f0: Option<f64>,
    weight: impl Fn(usize, f64, f64) -> f64,
) -> Option<HillConstants> {
    let mut normal = [[0.0; 3]; 3];
    let mut rhs = [0.0; 3];
    for i in 0..points.velocity.len() {
        let (v, f) = (points.velocity[i], points.force[i]);
        let w = weight(i, v, f);
        // Fixed F0: v·F = −a·v + b·(F0 − F), unknowns (a, b).
        let (row, target) = match fixed_f0 {
            None => ([-v, -f, 1.0], v * f),
            Some(f0) => ([-v, f0 - f, 0.0], v * f),
        };
        for k in 0..3 {
            rhs[k] += w * row[k] * target;
            for l in 0..3 {
                normal[k][l] += w * row[k] * row[l];
            }
        }
    }
    let free = [true, true, fixed_f0.is_none()];
    let x = solve_spd(&normal, &rhs, free)?;
    let (a, b) = (x[0], x[1]);
    let f0 = fixed_f0.unwrap_or(x[2] / b);
    HillConstants::new(a, b, f0).ok()
}

/// The linearisation reweighted so that its residual `R = (v + b)(F + a) − b(F0 + a)`
/// approximates the chosen one to first order (Sampson 1982): `R/(v + b)` for force,
/// `R/(F + a)` for velocity, `R/|∇R|` in scaled coordinates for orthogonal residuals, with a
/// and b from `first`. One pass lands close to the least-squares optimum.
fn reweighted_start(
    points: &Points,
    fixed_f0: Option<f64>,
    kind: ResidualKind,
    scales: OrthogonalScales,
    first: HillConstants,
) -> Option<HillConstants> {
    let HillConstants { a, b, .. } = first;
    match kind {
        ResidualKind::Force => algebraic_fit(points, fixed_f0, |v, _| 1.0 / ((v + b) * (v + b))),
        ResidualKind::Velocity => algebraic_fit(points, fixed_f0, |_, f| 1.0 / ((f + a) * (f + a))),
        ResidualKind::Orthogonal => algebraic_fit(points, fixed_f0, |v, f| {
            let (dx, dy) = ((f + a) * scales.velocity, (v + b) * scales.force);
            1.0 / (dx * dx + dy * dy)
        }),
    }
}

/// A start that always exists: F0 from the largest force, curvature a/F0 = 0.3 and v0 a fifth
/// beyond the fastest point.
fn fallback_start(points: &Points, fixed_f0: Option<f64>) -> HillConstants {
    let f_max = points.force.iter().copied().fold(f64::MIN, f64::max);
    let v_max = points.velocity.iter().copied().fold(f64::MIN, f64::max);
    let f0 = fixed_f0.unwrap_or(f_max);
    let a = 0.3 * f0;
    HillConstants {
        a,
        b: 1.2 * v_max * a / f0,
        f0,
    }
}

fn linear_trend(points: &Points, t95: f64) -> LinearTrend {
    let (mut sw, mut sv, mut sf) = (0.0, 0.0, 0.0);
    for i in 0..points.velocity.len() {
        let w = points.weights.map_or(1.0, |w| w[i]);
        sw += w;
        sv += w * points.velocity[i];
        sf += w * points.force[i];
    }
    let (vm, fm) = (sv / sw, sf / sw);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 0..points.velocity.len() {
        let w = points.weights.map_or(1.0, |w| w[i]);
        let dv = points.velocity[i] - vm;
        sxx += w * dv * dv;
        sxy += w * dv * (points.force[i] - fm);
    }
    let slope = sxy / sxx;
    let intercept = fm - slope * vm;
    let mut ssr = 0.0;
    for i in 0..points.velocity.len() {
        let w = points.weights.map_or(1.0, |w| w[i]);
        let r = points.force[i] - intercept - slope * points.velocity[i];
        ssr += w * r * r;
    }
    let n = points.velocity.len();
    let se = if n > 2 {
        (ssr / (n - 2) as f64 / sxx).sqrt()
    } else {
        f64::NAN
    };
    LinearTrend {
        intercept,
        slope: Estimate {
            value: slope,
            standard_error: se,
            ci95: [slope - t95 * se, slope + t95 * se],
        },
    }
}

fn estimate(value: f64, gradient: Vec3, covariance: &Mat3, t95: f64) -> Estimate {
    let se = quadratic_form(covariance, &gradient).sqrt();
    Estimate {
        value,
        standard_error: se,
        ci95: [value - t95 * se, value + t95 * se],
    }
}

/// Fits Hill's constants to `points`.
///
/// Errors: fewer than 3 points, non-finite values, lengthening points, all points at one
/// velocity or one force, no positive force, bad weights, a zero iteration limit (bad input);
/// an iteration that failed, or an answer that is no Hill curve ([`degeneracy`]:
/// [`Error::NoSolution`]).
pub fn fit_hill(points: &Points, options: &FitOptions) -> Result<HillFit> {
    let fit = fit_hill_unchecked(points, options)?;
    match degeneracy(&fit, points) {
        None => Ok(fit),
        Some(reason) => Err(Error::NoSolution(format!(
            "no usable Hill curve: {reason} (a = {:e}, b = {:e}, F0 = {:e})",
            fit.constants.a, fit.constants.b, fit.constants.f0
        ))),
    }
}

/// Ratio of a or b to the data's scale (largest force, fastest velocity) beyond which, either
/// way, a fit is degenerate.
pub const DEGENERATE_SPAN: f64 = 1e6;
/// Ratio of F0 to the largest force beyond which, either way, a fit is degenerate.
pub const DEGENERATE_F0_SPAN: f64 = 1e3;

/// Why a fit is no usable Hill curve, or `None`. The rule (`docs/fitting.md`, "No usable
/// fit"):
///
/// - a constant is not finite;
/// - b lies more than [`DEGENERATE_SPAN`] times above or below the fastest shortening
///   velocity, a more than [`DEGENERATE_SPAN`] times above the largest force, or F0 more than
///   [`DEGENERATE_F0_SPAN`] times away from the largest force: the hyperbola has collapsed
///   into a line or a step and its constants mean nothing;
/// - with degrees of freedom > 0 and no constant at its bound, a standard error is not finite
///   (singular normal equations).
///
/// a driven to its bound 0 with b and F0 on the data's scale is not degenerate: the curve
/// `F = b·F0/(v + b)` is the best positive fit, flagged by the identifiability verdict
/// (its standard errors do not exist and are reported as such).
pub fn degeneracy(fit: &HillFit, points: &Points) -> Option<String> {
    let HillConstants { a, b, f0 } = fit.constants;
    if ![a, b, f0].iter().all(|x| x.is_finite()) {
        return Some("a constant is not finite".into());
    }
    let f_max = points.force.iter().copied().fold(f64::MIN, f64::max);
    let v_max = points.velocity.iter().copied().fold(f64::MIN, f64::max);
    let outside = |x: f64, scale: f64, span: f64| !(x / scale > 1.0 / span && x / scale < span);
    if outside(b, v_max, DEGENERATE_SPAN) {
        return Some(format!(
            "b/vmax = {:e} is beyond {DEGENERATE_SPAN:e} either way",
            b / v_max
        ));
    }
    if !(a / f_max < DEGENERATE_SPAN) {
        return Some(format!(
            "a/Fmax = {:e} is above {DEGENERATE_SPAN:e}",
            a / f_max
        ));
    }
    if outside(f0, f_max, DEGENERATE_F0_SPAN) {
        return Some(format!(
            "F0/Fmax = {:e} is beyond {DEGENERATE_F0_SPAN:e} either way",
            f0 / f_max
        ));
    }
    let at_bound = fit.identifiability.at_bound.iter().any(|&b| b);
    if fit.identifiability.degrees_of_freedom > 0 && !at_bound {
        let free = [true, true, !fit.fixed_f0];
        for (k, name) in PARAMETER_NAMES.iter().enumerate() {
            if free[k] && !fit.standard_errors[k].is_finite() {
                return Some(format!(
                    "the standard error of {name} is not finite (singular normal equations)"
                ));
            }
        }
    }
    None
}

fn fit_hill_unchecked(points: &Points, options: &FitOptions) -> Result<HillFit> {
    validate(points, options)?;
    // Only orthogonal residuals use the scales.
    let scales = match (options.orthogonal_scales, options.residuals) {
        (Some(scales), _) => scales,
        (None, ResidualKind::Orthogonal) => {
            OrthogonalScales::from_ranges(points.velocity, points.force)
        }
        (None, _) => OrthogonalScales {
            velocity: 1.0,
            force: 1.0,
        },
    };
    let linear = linear_start(points, options.fixed_f0);
    let refined = linear
        .and_then(|l| reweighted_start(points, options.fixed_f0, options.residuals, scales, l))
        .or(linear);
    let first = options
        .start
        .or(refined)
        .unwrap_or_else(|| fallback_start(points, options.fixed_f0));
    let fit = fit_from(points, options, scales, first)?;
    if !suspicious(&fit, points) {
        return Ok(fit);
    }
    // A poor start can end in a degenerate corner (a constant at 0 or ∞): try the other
    // starts and keep the lowest objective.
    let mut best = fit;
    let fallback = fallback_start(points, options.fixed_f0);
    for start in [refined, linear, Some(fallback)].into_iter().flatten() {
        if start == first {
            continue;
        }
        if let Ok(other) = fit_from(points, options, scales, start) {
            if other.ssr < best.ssr {
                best = other;
            }
        }
    }
    Ok(best)
}

/// A result worth checking from other starts: not converged, at a bound, or with constants
/// many orders of magnitude away from the data's scales.
fn suspicious(fit: &HillFit, points: &Points) -> bool {
    if !fit.termination.converged() || fit.identifiability.at_bound.iter().any(|&b| b) {
        return true;
    }
    let f_max = points.force.iter().copied().fold(f64::MIN, f64::max);
    let v_max = points.velocity.iter().copied().fold(f64::MIN, f64::max);
    let outside = |x: f64, scale: f64, span: f64| !(x / scale > 1.0 / span && x / scale < span);
    outside(fit.constants.a, f_max, 1e6)
        || outside(fit.constants.b, v_max, 1e6)
        || outside(fit.constants.f0, f_max, 1e3)
}

fn fit_from(
    points: &Points,
    options: &FitOptions,
    scales: OrthogonalScales,
    start: HillConstants,
) -> Result<HillFit> {
    let n = points.velocity.len();
    let problem = HillProblem {
        points: *points,
        kind: options.residuals,
        scales,
        sqrt_weights: points.weights.map(|w| w.iter().map(|w| w.sqrt()).collect()),
    };
    let free = [true, true, options.fixed_f0.is_none()];
    let mut start = start;
    if let Some(f0) = options.fixed_f0 {
        start.f0 = f0;
    }
    let mut theta0 = [start.a.ln(), start.b.ln(), start.f0.ln()];
    let mut at_start = problem.normal_equations(&theta0, false);
    if at_start.is_none() {
        // The start puts a point outside the domain (e.g. F ≤ −a); the fallback never does
        // for forces > −0.3·F0.
        start = fallback_start(points, options.fixed_f0);
        theta0 = [start.a.ln(), start.b.ln(), start.f0.ln()];
        at_start = problem.normal_equations(&theta0, false);
    }
    let at_start = at_start
        .ok_or_else(|| Error::NoSolution("no starting point inside the model's domain".into()))?;
    let settings = lm::Settings {
        max_iterations: options.max_iterations,
        gradient_tolerance: 1e-11,
        step_tolerance: 1e-15,
    };
    let outcome = lm::minimise(problem, theta0, at_start, free, settings)
        .map_err(|reason| Error::NoSolution(format!("Levenberg–Marquardt failed: {reason}")))?;
    let p = outcome.theta.map(f64::exp);
    let constants = HillConstants {
        a: p[0],
        b: p[1],
        f0: p[2],
    };
    // The normal equations at the optimum, back from log-constants to the constants:
    // J = J_log·diag(1/p), so JᵀJ = D⁻¹(J_logᵀJ_log)D⁻¹ and Jᵀr = D⁻¹ J_logᵀr.
    let eq = outcome.normal_equations;
    let mut normal = [[0.0; 3]; 3];
    let mut gradient = [0.0; 3];
    for i in 0..3 {
        gradient[i] = if free[i] { eq.gradient[i] / p[i] } else { 0.0 };
        for j in 0..3 {
            normal[i][j] = if free[i] && free[j] {
                eq.hessian[i][j] / (p[i] * p[j])
            } else {
                0.0
            };
        }
    }
    let column_norm_sq = [normal[0][0], normal[1][1], normal[2][2]];
    let ssr = 2.0 * eq.half_ssr;

    // R² of the measured variable: velocity for velocity residuals, force otherwise.
    let measure_velocity = options.residuals == ResidualKind::Velocity;
    let (mut sw, mut sy, mut syy, mut measured_ssr) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let w = points.weights.map_or(1.0, |w| w[i]);
        let y = if measure_velocity {
            points.velocity[i]
        } else {
            points.force[i]
        };
        sw += w;
        sy += w * y;
        syy += w * y * y;
        if options.residuals == ResidualKind::Orthogonal {
            let r = constants.force(points.velocity[i]) - points.force[i];
            measured_ssr += w * r * r;
        }
    }
    if options.residuals != ResidualKind::Orthogonal {
        measured_ssr = ssr;
    }
    let measured_sq = syy;
    let sst = syy - sy * sy / sw;
    let free_count = free.iter().filter(|&&f| f).count();
    let dof = n - free_count;
    let t95 = stats::student_t_975(dof);
    let s2 = if dof > 0 { ssr / dof as f64 } else { f64::NAN };
    let inverse = inverse_spd(&normal, free).unwrap_or([[f64::NAN; 3]; 3]);
    let mut covariance = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            if free[i] && free[j] {
                covariance[i][j] = s2 * inverse[i][j];
            }
        }
    }
    let standard_errors = [0, 1, 2].map(|k| covariance[k][k].sqrt());
    let ci95 = [0, 1, 2].map(|k| {
        [
            p[k] - t95 * standard_errors[k],
            p[k] + t95 * standard_errors[k],
        ]
    });
    let mut correlation = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            correlation[i][j] = if !(free[i] && free[j]) {
                if i == j {
                    1.0
                } else {
                    0.0
                }
            } else {
                covariance[i][j] / (standard_errors[i] * standard_errors[j])
            };
        }
    }
    let residual_norm = ssr.sqrt();
    let relative_gradient = [0, 1, 2].map(|k| {
        let scale = column_norm_sq[k].sqrt() * residual_norm;
        if !free[k] || gradient[k] == 0.0 {
            0.0
        } else {
            gradient[k].abs() / scale
        }
    });
    let eigen = symmetric_eigenvalues(&correlation);
    let condition_number = if eigen[0] > 0.0 {
        eigen[2] / eigen[0]
    } else {
        f64::INFINITY
    };
    let ratio = |k: usize| {
        let [lo, hi] = ci95[k];
        if lo > 0.0 {
            hi / lo
        } else {
            f64::INFINITY
        }
    };
    let HillConstants { a, b, f0 } = constants;
    Ok(HillFit {
        constants,
        residuals: options.residuals,
        fixed_f0: options.fixed_f0.is_some(),
        n,
        covariance,
        standard_errors,
        ci95,
        correlation,
        c: estimate(f0 / a, [-f0 / (a * a), 0.0, 1.0 / a], &covariance, t95),
        v0: estimate(
            b * f0 / a,
            [-b * f0 / (a * a), f0 / a, b / a],
            &covariance,
            t95,
        ),
        curvature: estimate(a / f0, [1.0 / f0, 0.0, -a / (f0 * f0)], &covariance, t95),
        ssr,
        rmse: (ssr / n as f64).sqrt(),
        r2: 1.0 - measured_ssr / sst,
        iterations: outcome.iterations,
        termination: outcome.termination,
        gradient,
        relative_gradient,
        identifiability: Identifiability {
            degrees_of_freedom: dof,
            correlation_ab: correlation[0][1],
            condition_number,
            ci_ratio: [ratio(0), ratio(1)],
            // At an exact fit (‖r‖ at rounding level) the relative gradient is meaningless.
            at_bound: [0, 1, 2].map(|k| {
                free[k]
                    && (!(p[k] > 0.0 && p[k].is_finite())
                        || !(relative_gradient[k] <= Identifiability::BOUND_GRADIENT)
                            && ssr > 1e-24 * measured_sq)
            }),
        },
        linear_trend: linear_trend(points, stats::student_t_975(n.saturating_sub(2))),
        start,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reweighted_start_is_closer_to_the_optimum_than_the_linearisation() {
        let truth = HillConstants {
            a: 0.25,
            b: 2.5,
            f0: 1.0,
        };
        let v: Vec<f64> = (0..15).map(|i| 0.6 * i as f64).collect();
        // Deterministic ±2 % perturbations.
        let f: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(i, &v)| truth.force(v) + 0.02 * ((i * 7 % 5) as f64 - 2.0) / 2.0)
            .collect();
        let points = Points {
            velocity: &v,
            force: &f,
            weights: None,
        };
        let ssr = |h: &HillConstants| -> f64 {
            v.iter()
                .zip(&f)
                .map(|(&v, &f)| (h.force(v) - f).powi(2))
                .sum()
        };
        let linear = linear_start(&points, None).unwrap();
        let scales = OrthogonalScales::from_ranges(&v, &f);
        let refined = reweighted_start(&points, None, ResidualKind::Force, scales, linear).unwrap();
        let optimum = fit_hill(&points, &FitOptions::default()).unwrap();
        assert!(
            ssr(&refined) < ssr(&linear),
            "{} vs {}",
            ssr(&refined),
            ssr(&linear)
        );
        assert!(ssr(&optimum.constants) <= ssr(&refined));
        // Noise-free data: both starts are exact.
        let exact: Vec<f64> = v.iter().map(|&v| truth.force(v)).collect();
        let points = Points {
            velocity: &v,
            force: &exact,
            weights: None,
        };
        let linear = linear_start(&points, None).unwrap();
        let refined = reweighted_start(&points, None, ResidualKind::Force, scales, linear).unwrap();
        for h in [linear, refined] {
            assert!(
                (h.a - 0.25).abs() < 1e-12
                    && (h.b - 2.5).abs() < 1e-11
                    && (h.f0 - 1.0).abs() < 1e-12
            );
        }
    }
}
