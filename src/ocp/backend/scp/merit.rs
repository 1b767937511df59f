//! An iterate evaluated (constraints, objective, scaled violations) and the exact-penalty
//! merit φ(z) = J(z)/T + λ‖ρ∘c(z)‖₁ that decides whether a step is taken (Han 1977; SCvx, Mao,
//! Szmuk & Açıkmeşe 2018).

use crate::error::{Error, Result};
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::model::PointEvaluation;
use crate::ocp::transcription::collocation::{ConstraintValues, Transcription};

/// max |vᵢ|.
pub(super) fn largest_magnitude(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// The exact-penalty merit φ = J/T + λ‖ρ∘c‖₁ of the evaluated iterate `e`, with
/// `objective_scale` = 1/T.
pub(super) fn merit(e: &Evaluated, objective_scale: f64, penalty: f64) -> f64 {
    objective_scale * e.objective + penalty * e.violation_l1
}

/// The exact penalty λ for multipliers of largest magnitude `largest`: raised to 4·largest
/// when a multiplier exceeds λ/2 (the penalty must dominate the multipliers for the merit to
/// be exact; Han 1977), else kept.
pub(super) fn raised_penalty(penalty: f64, largest: f64) -> f64 {
    if largest > 0.5 * penalty {
        4.0 * largest
    } else {
        penalty
    }
}

/// ‖ρ∘(c(z̄) + J(z̄)(z − z̄))‖₁: the scaled violation the linearisation at z̄ predicts at z.
pub(super) fn linearized_violation(
    t: &Transcription,
    sub: &Subproblem,
    at: &Evaluated,
    z: &[f64],
) -> f64 {
    let mut linear = at.constraints.values.clone();
    for (&(row, col), &v) in t.jacobian_pattern().iter().zip(&at.constraints.jacobian) {
        linear[row] += v * (z[col] - at.z[col]);
    }
    linear
        .iter()
        .zip(&sub.row_scale)
        .map(|(c, s)| (c * s).abs())
        .sum()
}

/// Objective ∫ Σ w u² dt (unscaled).
fn objective(t: &Transcription, z: &[f64]) -> f64 {
    let weights = t.quadrature_weights();
    let control_weights = t.model.control_weights();
    (0..t.point_count())
        .map(|j| {
            weights[j]
                * control_weights
                    .iter()
                    .enumerate()
                    .map(|(c, w)| w * z[t.control_index(j, c)].powi(2))
                    .sum::<f64>()
        })
        .sum()
}

/// Everything evaluated at one iterate.
#[derive(Clone)]
pub(super) struct Evaluated {
    /// The iterate (physical units).
    pub(super) z: Vec<f64>,
    /// The constraints and their Jacobian there.
    pub(super) constraints: ConstraintValues,
    /// ∫ Σ w u² dt there.
    pub(super) objective: f64,
    /// ‖ρ∘c(z)‖₁: the scaled violation.
    pub(super) violation_l1: f64,
    /// ‖ρ∘c(z)‖∞.
    pub(super) violation_max: f64,
}

/// Evaluates the constraints and the objective at `z`, with the branches held at `modes` (or
/// each point on its own branch); an error when the constraints are not finite.
pub(super) fn evaluate(
    t: &Transcription,
    sub: &Subproblem,
    z: Vec<f64>,
    modes: Option<&[Vec<bool>]>,
    points: &mut [PointEvaluation],
) -> Result<Evaluated> {
    t.evaluate_points(&z, modes, points)?;
    let mut constraints = ConstraintValues {
        values: vec![0.0; t.constraint_count()],
        jacobian: vec![0.0; t.jacobian_pattern().len()],
    };
    t.constraints(&z, points, &mut constraints);
    let scaled = constraints
        .values
        .iter()
        .zip(&sub.row_scale)
        .map(|(c, s)| (c * s).abs());
    let (violation_l1, violation_max) = scaled.fold((0.0, 0.0), |(sum, max): (f64, f64), v| {
        (sum + v, max.max(v))
    });
    if !(violation_l1.is_finite()) {
        return Err(Error::NonFinite {
            what: "the collocation constraints".into(),
            time: f64::NAN,
        });
    }
    Ok(Evaluated {
        objective: objective(t, &z),
        z,
        constraints,
        violation_l1,
        violation_max,
    })
}
