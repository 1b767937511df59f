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

mod bootstrap;
pub mod eccentric;
mod linalg;
mod lm;
mod model;
pub mod series;
pub mod stats;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::muscle::HillConstants;

pub use bootstrap::{bootstrap, BootstrapIntervals};
pub use lm::Termination;
pub use model::{OrthogonalScales, ResidualKind};

use linalg::{solve_spd, symmetric_eigenvalues, Mat3, StreamingQr, Vec3};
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
}

impl HillProblem<'_> {
    fn weight(&self, i: usize) -> f64 {
        self.points.weights.map_or(1.0, |w| w[i])
    }
}

impl LeastSquaresProblem for HillProblem<'_> {
    fn normal_equations(&self, theta: &Vec3) -> Option<NormalEquations> {
        let p = theta.map(f64::exp);
        let hill = HillConstants { a: p[0], b: p[1], f0: p[2] };
        let mut eq = NormalEquations {
            half_ssr: 0.0,
            half_ssr_rounding: 0.0,
            gradient: [0.0; 3],
            hessian: [[0.0; 3]; 3],
        };
        for i in 0..self.points.velocity.len() {
            let (v, f) = (self.points.velocity[i], self.points.force[i]);
            let (r, g) = model::point_residual(self.kind, &hill, &self.scales, v, f)?;
            let measured = match self.kind {
                ResidualKind::Force => f.abs(),
                ResidualKind::Velocity => v.abs(),
                ResidualKind::Orthogonal => v.abs() / self.scales.velocity + f.abs() / self.scales.force,
            };
            let w = self.weight(i);
            eq.half_ssr_rounding += w * r.abs() * f64::EPSILON * (measured + r.abs());
            let sw = w.sqrt();
            let r = sw * r;
            // ∂r/∂ln p = p ∂r/∂p.
            let j = [sw * g[0] * p[0], sw * g[1] * p[1], sw * g[2] * p[2]];
            eq.half_ssr += 0.5 * r * r;
            for k in 0..3 {
                eq.gradient[k] += j[k] * r;
                for l in 0..=k {
                    eq.hessian[k][l] += j[k] * j[l];
                }
            }
        }
        for k in 0..3 {
            for l in k + 1..3 {
                eq.hessian[k][l] = eq.hessian[l][k];
            }
        }
        eq.half_ssr.is_finite().then_some(eq)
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
            return Err(Error::invalid("weights", format!("{} weights for {n} points", w.len())));
        }
        if let Some((i, w)) = w.iter().enumerate().find(|(_, w)| !(w.is_finite() && **w > 0.0)) {
            return Err(Error::invalid(
                "weights",
                format!("weight of point {} is {w}; weights must be finite and > 0", i + 1),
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
        return Err(Error::invalid("force", "no force is positive; a muscle pulls (F > 0)"));
    }
    if let Some(f0) = options.fixed_f0 {
        crate::error::require_positive("f0", f0)?;
    }
    Ok(())
}

/// Hill's constants from the linearisation `v·F = −a·v − b·F + b·F0`, solved by weighted
/// linear least squares in (a, b, b·F0) (with F0 fixed: in (a, b)); `None` when the solution
/// is not positive.
pub fn linear_start(points: &Points, fixed_f0: Option<f64>) -> Option<HillConstants> {
    let mut normal = [[0.0; 3]; 3];
    let mut rhs = [0.0; 3];
    for i in 0..points.velocity.len() {
        let (v, f) = (points.velocity[i], points.force[i]);
        let w = points.weights.map_or(1.0, |w| w[i]);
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

/// A start that always exists: F0 from the largest force, curvature a/F0 = 0.3 and v0 a fifth
/// beyond the fastest point.
fn fallback_start(points: &Points, fixed_f0: Option<f64>) -> HillConstants {
    let f_max = points.force.iter().copied().fold(f64::MIN, f64::max);
    let v_max = points.velocity.iter().copied().fold(f64::MIN, f64::max);
    let f0 = fixed_f0.unwrap_or(f_max);
    let a = 0.3 * f0;
    HillConstants { a, b: 1.2 * v_max * a / f0, f0 }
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
    let se = if n > 2 { (ssr / (n - 2) as f64 / sxx).sqrt() } else { f64::NAN };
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
/// velocity or one force, no positive force, bad weights, or an iteration that failed.
pub fn fit_hill(points: &Points, options: &FitOptions) -> Result<HillFit> {
    validate(points, options)?;
    let scales = options
        .orthogonal_scales
        .unwrap_or_else(|| OrthogonalScales::from_ranges(points.velocity, points.force));
    let linear = linear_start(points, options.fixed_f0);
    let fallback = fallback_start(points, options.fixed_f0);
    let first = options.start.or(linear).unwrap_or(fallback);
    let fit = fit_from(points, options, scales, first)?;
    if !suspicious(&fit, points) {
        return Ok(fit);
    }
    // A poor start can end in a degenerate corner (a constant at 0 or ∞): try the other
    // starts and keep the lowest objective.
    let mut best = fit;
    for start in [linear, Some(fallback)].into_iter().flatten() {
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
    let f_max = points.force.iter().copied().fold(f64::MIN, f64::max);
    let v_max = points.velocity.iter().copied().fold(f64::MIN, f64::max);
    let outside = |x: f64, scale: f64, span: f64| !(x / scale > 1.0 / span && x / scale < span);
    !fit.termination.converged()
        || fit.identifiability.at_bound.iter().any(|&b| b)
        || outside(fit.constants.a, f_max, 1e6)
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
    };
    let free = [true, true, options.fixed_f0.is_none()];
    let mut start = start;
    if let Some(f0) = options.fixed_f0 {
        start.f0 = f0;
    }
    let mut theta0 = [start.a.ln(), start.b.ln(), start.f0.ln()];
    if problem.normal_equations(&theta0).is_none() {
        // The start puts a point outside the domain (e.g. F ≤ −a); the fallback never does
        // for forces > −0.3·F0.
        start = fallback_start(points, options.fixed_f0);
        theta0 = [start.a.ln(), start.b.ln(), start.f0.ln()];
    }
    let settings = lm::Settings {
        max_iterations: options.max_iterations,
        gradient_tolerance: 1e-13,
        step_tolerance: 1e-15,
    };
    let outcome = lm::minimise(problem, theta0, free, settings).map_err(|reason| {
        Error::NoSolution(format!("Levenberg–Marquardt failed: {reason}"))
    })?;
    let p = outcome.theta.map(f64::exp);
    let constants = HillConstants { a: p[0], b: p[1], f0: p[2] };
    let problem = HillProblem {
        points: *points,
        kind: options.residuals,
        scales,
    };

    // Final pass in the original constants: QR of J, Jᵀr, SSR, and R² of the measured variable.
    let mut qr = StreamingQr::default();
    let mut gradient = [0.0; 3];
    let mut column_norm_sq = [0.0; 3];
    let (mut ssr, mut measured_ssr) = (0.0, 0.0);
    let (mut sw, mut s_measured) = (0.0, 0.0);
    let measure_velocity = options.residuals == ResidualKind::Velocity;
    for i in 0..n {
        let (v, f) = (points.velocity[i], points.force[i]);
        let (r, g) = model::point_residual(options.residuals, &constants, &scales, v, f)
            .ok_or_else(|| Error::NoSolution("the optimum left the model's domain".into()))?;
        let w = problem.weight(i);
        let sw_i = w.sqrt();
        let mut row = [sw_i * g[0], sw_i * g[1], sw_i * g[2]];
        if !free[2] {
            row[2] = 0.0;
        }
        qr.push(row);
        for k in 0..3 {
            gradient[k] += row[k] * sw_i * r;
            column_norm_sq[k] += row[k] * row[k];
        }
        ssr += w * r * r;
        let measured_residual = if measure_velocity {
            r
        } else if options.residuals == ResidualKind::Force {
            r
        } else {
            constants.force(v) - f
        };
        measured_ssr += w * measured_residual * measured_residual;
        sw += w;
        s_measured += w * if measure_velocity { v } else { f };
    }
    let mean_measured = s_measured / sw;
    let mut measured_sq = 0.0;
    let mut sst = 0.0;
    for i in 0..n {
        let w = problem.weight(i);
        let y = if measure_velocity { points.velocity[i] } else { points.force[i] };
        sst += w * (y - mean_measured) * (y - mean_measured);
        measured_sq += w * y * y;
    }
    let free_count = free.iter().filter(|&&f| f).count();
    let dof = n - free_count;
    let t95 = stats::student_t_quantile(0.975, dof as f64);
    let s2 = if dof > 0 { ssr / dof as f64 } else { f64::NAN };
    let inverse = qr.inverse_normal_matrix(free).unwrap_or([[f64::NAN; 3]; 3]);
    let mut covariance = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            if free[i] && free[j] {
                covariance[i][j] = s2 * inverse[i][j];
            }
        }
    }
    let standard_errors = [0, 1, 2].map(|k| covariance[k][k].sqrt());
    let ci95 = [0, 1, 2].map(|k| [p[k] - t95 * standard_errors[k], p[k] + t95 * standard_errors[k]]);
    let mut correlation = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            correlation[i][j] = if !(free[i] && free[j]) {
                if i == j { 1.0 } else { 0.0 }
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
    let condition_number = if eigen[0] > 0.0 { eigen[2] / eigen[0] } else { f64::INFINITY };
    let ratio = |k: usize| {
        let [lo, hi] = ci95[k];
        if lo > 0.0 { hi / lo } else { f64::INFINITY }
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
        v0: estimate(b * f0 / a, [-b * f0 / (a * a), f0 / a, b / a], &covariance, t95),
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
            at_bound: relative_gradient
                .map(|g| g > Identifiability::BOUND_GRADIENT && ssr > 1e-24 * measured_sq),
        },
        linear_trend: linear_trend(points, stats::student_t_quantile(0.975, n as f64 - 2.0)),
        start,
    })
}
