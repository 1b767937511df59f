//! The first-order (KKT) test of the nonlinear problem: its scaled stationarity residual,
//! evaluated at the candidate with the subproblem's multipliers.

use crate::ocp::backend::scp::merit::Evaluated;
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::transcription::collocation::Transcription;

/// The scaled stationarity residual of the nonlinear problem at the candidate, with the
/// subproblem's multipliers: for every free variable not held by the trust region,
/// `(Pζ)_i + Σ_r J̃_ri(z)·y_r − y_lower,i + y_upper,i`, with J̃ the scaled Jacobian at the
/// candidate itself.
#[allow(clippy::too_many_arguments)]
pub(super) fn stationarity(
    t: &Transcription,
    sub: &Subproblem,
    candidate: &Evaluated,
    duals: &[f64],
    p_diagonal: &[f64],
    zeta: &[f64],
    radius: f64,
    modes: &[Vec<bool>],
) -> f64 {
    let n = t.variable_count();
    let mut gradient: Vec<f64> = (0..n).map(|i| p_diagonal[i] * zeta[i]).collect();
    for (&(row, col), &v) in t
        .jacobian_pattern()
        .iter()
        .zip(&candidate.constraints.jacobian)
    {
        gradient[col] += sub.row_scale[row] * v * sub.variable_scale[col] * duals[row];
    }
    // Sign constraints of the branches: their multipliers vanish except at points that sit on
    // the switch, where both one-sided problems hold them (a minimum at the kink).
    let width = t.point_width();
    let count = sub.switching.len();
    for (j, point_modes) in modes.iter().enumerate() {
        for (k, (function, &mode)) in sub.switching.iter().zip(point_modes).enumerate() {
            let sign = if mode { 1.0 } else { -1.0 };
            let dual = duals[sub.switch_row_start + j * count + k];
            for &(column, coefficient) in function {
                let i = j * width + column;
                gradient[i] += dual * (-sign * coefficient * sub.variable_scale[i]);
            }
        }
    }
    let base = sub.zero_rows;
    let count = sub.free.len();
    let mut worst = 0.0f64;
    for (k, &i) in sub.free.iter().enumerate() {
        let (lower_dual, upper_dual) = (duals[base + k], duals[base + count + k]);
        // A bound row only counts as the variable's own bound where the trust region is not
        // the tighter limit; a trust-region multiplier is not an NLP multiplier.
        let lower_is_bound = sub.scaled_lower[i] >= zeta[i] - radius - 1e-12;
        let upper_is_bound = sub.scaled_upper[i] <= zeta[i] + radius + 1e-12;
        // Trust-region rows are left out: a binding trust region leaves the residual unbalanced,
        // as it should, and the interior-point duals of inactive rows (≈ μ/slack) are noise.
        let mut residual = gradient[i];
        if lower_is_bound {
            residual -= lower_dual;
        }
        if upper_is_bound {
            residual += upper_dual;
        }
        worst = worst.max(residual.abs());
    }
    worst
        / (1.0
            + p_diagonal
                .iter()
                .zip(zeta)
                .fold(0.0f64, |a, (p, z)| a.max((p * z).abs())))
}
