//! The two steps the SCP solver takes on the KKT system instead of a subproblem's: a Newton
//! step near a smooth solution, and the second-order correction of a trial point.

use crate::error::Result;
use crate::ocp::backend::scp::hessian::{lagrangian_hessian, HessianBlocks};
use crate::ocp::backend::scp::merit::{evaluate, Evaluated};
use crate::ocp::backend::scp::newton::{newton_step, KktPoint, NewtonStep};
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::model::PointEvaluation;
use crate::ocp::transcription::collocation::Transcription;

/// Below this scaled violation and stationarity (and with a smooth model) the solver tries
/// Newton steps on the KKT system before each subproblem.
pub(super) const NEWTON_START: f64 = 1e-3;

/// A Newton step from `current` with the exact Lagrangian Hessian at the multipliers of the
/// KKT system itself, evaluated; `None` when no step is proposed (see `newton::newton_step`).
#[allow(clippy::too_many_arguments)]
pub(super) fn try_newton(
    t: &Transcription,
    sub: &Subproblem,
    current: &Evaluated,
    zeta_bar: &[f64],
    objective_diagonal: &[f64],
    radius: f64,
    multipliers: &[f64],
    duals: &[f64],
    points: &mut [PointEvaluation],
) -> Result<Option<(Evaluated, NewtonStep)>> {
    let n = t.variable_count();
    let mut exact = HessianBlocks::new(t);
    lagrangian_hessian(
        t,
        &current.z,
        &sub.variable_scale,
        multipliers,
        false,
        &mut exact,
    )?;
    let jacobian = sub.scaled_jacobian(t, &current.constraints.jacobian);
    let residuals = sub.scaled_residuals(&current.constraints.values);
    let mut bound_duals = vec![[0.0; 2]; n];
    for (k, &i) in sub.free.iter().enumerate() {
        bound_duals[i] = [
            duals[sub.zero_rows + k],
            duals[sub.zero_rows + sub.free.len() + k],
        ];
    }
    let gradient: Vec<f64> = objective_diagonal
        .iter()
        .zip(zeta_bar)
        .map(|(p, z)| p * z)
        .collect();
    let point = KktPoint {
        zeta: zeta_bar,
        lower: &sub.scaled_lower,
        upper: &sub.scaled_upper,
        objective_diagonal,
        gradient: &gradient,
        require_bound_signs: true,
        hold_crossed: true,
        hessian: &exact,
        jacobian_pattern: t.jacobian_pattern(),
        jacobian: &jacobian,
        residuals: &residuals,
        bound_duals: &bound_duals,
        largest_step: radius,
    };
    let Some(step) = newton_step(&point) else {
        return Ok(None);
    };
    let z = sub.physical(&step.zeta);
    Ok(evaluate(t, sub, z, None, points).ok().map(|e| (e, step)))
}

/// The second-order correction of a trial point (Fletcher 1982; Nocedal & Wright 2006,
/// §15.6): the least-norm step d with `J(z̄) d = −c(z_trial)` in scaled variables, the bounds
/// the trial point sits on held, within the trust region; the corrected point in physical
/// units, or `None`.
pub(super) fn second_order_correction(
    t: &Transcription,
    sub: &Subproblem,
    current: &Evaluated,
    trial: &Evaluated,
    radius: f64,
) -> Option<Vec<f64>> {
    let n = t.variable_count();
    let zeta = sub.scaled(&trial.z);
    let jacobian = sub.scaled_jacobian(t, &current.constraints.jacobian);
    let residuals = sub.scaled_residuals(&trial.constraints.values);
    let no_curvature = HessianBlocks::empty(t.point_width(), t.point_count());
    let unit = vec![1.0; n];
    let zero = vec![0.0; n];
    let no_duals = vec![[0.0; 2]; n];
    let point = KktPoint {
        zeta: &zeta,
        lower: &sub.scaled_lower,
        upper: &sub.scaled_upper,
        objective_diagonal: &unit,
        gradient: &zero,
        require_bound_signs: false,
        hold_crossed: false,
        hessian: &no_curvature,
        jacobian_pattern: t.jacobian_pattern(),
        jacobian: &jacobian,
        residuals: &residuals,
        bound_duals: &no_duals,
        largest_step: radius,
    };
    let step = newton_step(&point)?;
    Some(
        (0..n)
            .map(|i| {
                step.zeta[i].clamp(sub.scaled_lower[i], sub.scaled_upper[i]) * sub.variable_scale[i]
            })
            .collect(),
    )
}
