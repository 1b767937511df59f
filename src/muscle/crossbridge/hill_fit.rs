//! Hill's hyperbola fitted to a steady cross-bridge force-velocity curve, to report the Hill
//! constants that the molecular rates imply. Scoped to this module: a small
//! Levenberg–Marquardt least-squares fit of
//! `F(v) = F0·(1 − v/v0)/(1 + v/(c·v0))` (eq. 3.1 with c = a/F0 and b = c·v0).
//!
//! The confidence intervals are the usual linearised ones, t·√diag(σ²(JᵀJ)⁻¹) with
//! σ² = SSR/(m − 3). On a model-generated curve the residuals are the misfit of the hyperbola
//! to Huxley's curve, not noise, so the intervals measure how well a hyperbola describes it.

use serde::Serialize;

use crate::error::{Error, Result};

/// The fitted constants, with 95 % confidence half-widths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HillFit {
    /// F0 (force unit of the data).
    pub f0: f64,
    /// 95 % half-width of F0.
    pub f0_half_width: f64,
    /// Curvature a/F0.
    pub a_over_f0: f64,
    /// 95 % half-width of a/F0.
    pub a_over_f0_half_width: f64,
    /// Unloaded shortening velocity v0 (velocity unit of the data).
    pub v0: f64,
    /// 95 % half-width of v0.
    pub v0_half_width: f64,
    /// b = (a/F0)·v0 (velocity unit of the data).
    pub b: f64,
    /// 95 % half-width of b (delta method).
    pub b_half_width: f64,
    /// Root-mean-square residual (force unit).
    pub rms_residual: f64,
    /// Largest absolute residual (force unit).
    pub max_residual: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
}

/// F and (∂F/∂F0, ∂F/∂c, ∂F/∂v0) of the hyperbola at shortening velocity v.
pub fn hyperbola(parameters: [f64; 3], v: f64) -> (f64, [f64; 3]) {
    let [f0, c, v0] = parameters;
    let numerator = 1.0 - v / v0;
    let denominator = 1.0 + v / (c * v0);
    let force = f0 * numerator / denominator;
    let d2 = denominator * denominator;
    (
        force,
        [
            numerator / denominator,
            f0 * numerator * v / (c * c * v0 * d2),
            f0 * v / (v0 * v0) * (denominator + numerator / c) / d2,
        ],
    )
}

fn cost(parameters: [f64; 3], velocity: &[f64], force: &[f64]) -> f64 {
    velocity
        .iter()
        .zip(force)
        .map(|(&v, &f)| (hyperbola(parameters, v).0 - f).powi(2))
        .sum::<f64>()
}

/// Normal equations JᵀJ and Jᵀr.
fn normal_equations(
    parameters: [f64; 3],
    velocity: &[f64],
    force: &[f64],
) -> ([[f64; 3]; 3], [f64; 3]) {
    let mut jtj = [[0.0; 3]; 3];
    let mut jtr = [0.0; 3];
    for (&v, &f) in velocity.iter().zip(force) {
        let (model, gradient) = hyperbola(parameters, v);
        let residual = model - f;
        for i in 0..3 {
            jtr[i] += gradient[i] * residual;
            for k in 0..3 {
                jtj[i][k] += gradient[i] * gradient[k];
            }
        }
    }
    (jtj, jtr)
}

/// Solves the 3×3 system by Gaussian elimination with partial pivoting.
pub(crate) fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &k| a[i][col].abs().total_cmp(&a[k][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..3 {
            let factor = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (entry, &above) in a[row].iter_mut().zip(&pivot_row).skip(col) {
                *entry -= factor * above;
            }
            b[row] -= factor * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let tail: f64 = (row + 1..3).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    Some(x)
}

/// Two-sided 95 % Student-t quantile for `dof` degrees of freedom (Cornish–Fisher expansion
/// about the normal quantile; within 1e-3 of the exact value for dof ≥ 5).
pub fn t_quantile_95(dof: usize) -> f64 {
    let z: f64 = 1.959_963_984_540_054;
    let n = dof as f64;
    z + (z.powi(3) + z) / (4.0 * n)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
}

/// Fits the hyperbola to (shortening velocity, force) points; needs at least 4 points with
/// v ≥ 0 and forces that fall with velocity.
pub fn fit_hill(velocity: &[f64], force: &[f64]) -> Result<HillFit> {
    if velocity.len() != force.len() || velocity.len() < 4 {
        return Err(Error::invalid(
            "hill_fit",
            format!(
                "needs at least 4 (velocity, force) pairs of equal length, got {} and {}",
                velocity.len(),
                force.len()
            ),
        ));
    }
    if velocity.iter().chain(force).any(|x| !x.is_finite()) || velocity.iter().any(|&v| v < 0.0) {
        return Err(Error::invalid(
            "hill_fit",
            "velocities must be finite shortening velocities ≥ 0 and forces finite",
        ));
    }
    // Start: F0 from the slowest point, v0 from the fastest, Hill's typical a/F0 = 0.25.
    let slowest = (0..velocity.len()).min_by(|&i, &k| velocity[i].total_cmp(&velocity[k]));
    let fastest = (0..velocity.len()).max_by(|&i, &k| velocity[i].total_cmp(&velocity[k]));
    let (Some(slowest), Some(fastest)) = (slowest, fastest) else {
        return Err(Error::invalid("hill_fit", "no data"));
    };
    let f0_start = force[slowest].max(1e-12);
    let v0_start = velocity[fastest] / (1.0 - (force[fastest] / f0_start).clamp(0.0, 0.9));
    let mut parameters = [f0_start, 0.25, v0_start.max(1e-12)];
    let mut current = cost(parameters, velocity, force);
    let mut damping = 1e-3;
    let mut iterations = 0;
    for iteration in 1..=200 {
        iterations = iteration;
        let (jtj, jtr) = normal_equations(parameters, velocity, force);
        let mut accepted = false;
        let mut converged = false;
        for _ in 0..40 {
            let mut damped = jtj;
            for i in 0..3 {
                damped[i][i] += damping * jtj[i][i].max(1e-12);
            }
            let Some(step) = solve3(damped, [-jtr[0], -jtr[1], -jtr[2]]) else {
                damping *= 10.0;
                continue;
            };
            let trial = [
                parameters[0] + step[0],
                parameters[1] + step[1],
                parameters[2] + step[2],
            ];
            if trial.iter().all(|&p| p > 0.0) {
                let trial_cost = cost(trial, velocity, force);
                if trial_cost <= current {
                    let relative_step = (0..3)
                        .map(|i| (step[i] / parameters[i]).abs())
                        .fold(0.0, f64::max);
                    parameters = trial;
                    converged = relative_step < 1e-12 || current - trial_cost <= 1e-15 * current;
                    current = trial_cost;
                    damping = (damping / 3.0).max(1e-12);
                    accepted = true;
                    break;
                }
            }
            damping *= 4.0;
        }
        if !accepted || converged {
            break;
        }
    }
    let (jtj, _) = normal_equations(parameters, velocity, force);
    let covariance_unscaled = inverse3(jtj).ok_or_else(|| {
        Error::NoSolution(
            "the Hill fit is not identifiable from these points (JᵀJ singular)".into(),
        )
    })?;
    let dof = velocity.len() - 3;
    let variance = current / dof as f64;
    let t = t_quantile_95(dof);
    let half = |i: usize| t * (variance * covariance_unscaled[i][i]).max(0.0).sqrt();
    let [f0, c, v0] = parameters;
    // b = c·v0: gradient (0, v0, c).
    let b_variance = variance
        * (v0 * v0 * covariance_unscaled[1][1]
            + 2.0 * v0 * c * covariance_unscaled[1][2]
            + c * c * covariance_unscaled[2][2]);
    let max_residual = velocity
        .iter()
        .zip(force)
        .map(|(&v, &f)| (hyperbola(parameters, v).0 - f).abs())
        .fold(0.0, f64::max);
    Ok(HillFit {
        f0,
        f0_half_width: half(0),
        a_over_f0: c,
        a_over_f0_half_width: half(1),
        v0,
        v0_half_width: half(2),
        b: c * v0,
        b_half_width: t * b_variance.max(0.0).sqrt(),
        rms_residual: (current / velocity.len() as f64).sqrt(),
        max_residual,
        iterations,
    })
}

/// Inverse of a symmetric 3×3 matrix, column by column.
fn inverse3(a: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let mut inverse = [[0.0; 3]; 3];
    for col in 0..3 {
        let mut unit = [0.0; 3];
        unit[col] = 1.0;
        let x = solve3(a, unit)?;
        for row in 0..3 {
            inverse[row][col] = x[row];
        }
    }
    Some(inverse)
}
