//! The line search of the interior-point method: backtracking on the ℓ1-penalty merit of the
//! barrier problem (Nocedal & Wright 2006, Algorithm 19.2) with second-order corrections of a
//! refused full step (Wächter & Biegler 2006, §2.4), and the fraction-to-the-boundary rule
//! for the bound multipliers' step (eq. 15).

use super::{Barrier, Direction, Iterate, Targets};
use crate::error::Result;
use crate::ocp::backend::scp::merit::Evaluated;

/// η of the Armijo condition.
const ARMIJO: f64 = 1e-8;
/// Second-order corrections tried on a refused full step.
const MAX_CORRECTIONS: usize = 4;

/// What the line search of one iteration compares against.
pub(super) struct Search<'a> {
    /// The scaled Jacobian at the iterate.
    pub(super) jacobian: &'a [f64],
    /// The barrier parameter and the complementarity targets of the direction.
    pub(super) mu: f64,
    pub(super) targets: &'a Targets,
    /// The merit's penalty ν, the fraction to the boundary τ, the merit at the iterate and its
    /// directional derivative along the direction.
    pub(super) penalty: f64,
    pub(super) tau: f64,
    pub(super) merit0: f64,
    pub(super) directional: f64,
}

/// Backtracking from α_max on the merit, with second-order corrections of a refused full
/// step; the accepted iterate and its step, or `None` when the step becomes negligible.
pub(super) fn line_search(
    problem: &mut Barrier,
    it: &Iterate,
    d: &Direction,
    search: &Search,
    alpha_max: f64,
) -> Result<Option<(Iterate, f64)>> {
    let alpha_dual = dual_step_limit(problem, it, d, search.tau);
    let mut alpha = alpha_max;
    let largest = d.zeta.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let size = it.zeta.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    // A step this small changes nothing representable: take it whole.
    let tiny = largest <= 1e-14 * size;
    for trial in 0.. {
        let zeta = problem.moved(&it.zeta, &d.zeta, alpha);
        let evaluated = problem.evaluate(&zeta).ok();
        let merit = evaluated
            .as_ref()
            .and_then(|e| problem.merit(&zeta, e, search.mu, search.penalty));
        let armijo = search.merit0 + ARMIJO * alpha * search.directional;
        if let (Some(at), Some(merit)) = (evaluated.clone(), merit) {
            if merit <= armijo + 1e-14 * search.merit0.abs() || tiny {
                return Ok(Some((step_to(it, d, zeta, at, alpha, alpha_dual), alpha)));
            }
        }
        if trial == 0 {
            if let Some(at) = evaluated {
                if let Some(corrected) = second_order_correction(problem, it, search, alpha, at)? {
                    return Ok(Some((corrected, alpha)));
                }
            }
        }
        alpha *= 0.5;
        if alpha * largest <= 1e-16 * size {
            return Ok(None);
        }
    }
    Ok(None)
}

/// The largest step in (0, 1] that keeps every bound multiplier above (1 − τ) of its value.
pub(super) fn dual_step_limit(problem: &Barrier, it: &Iterate, d: &Direction, tau: f64) -> f64 {
    let mut alpha = 1.0f64;
    for k in 0..problem.free.len() {
        for (z, dz) in [
            (it.lower_duals[k], d.lower_duals[k]),
            (it.upper_duals[k], d.upper_duals[k]),
        ] {
            if z > 0.0 && dz < 0.0 {
                alpha = alpha.min(-tau * z / dz);
            }
        }
    }
    alpha
}

/// The iterate after a primal step α (to `zeta`, evaluated as `at`) and a dual step α_z.
fn step_to(
    it: &Iterate,
    d: &Direction,
    zeta: Vec<f64>,
    at: Evaluated,
    alpha: f64,
    alpha_dual: f64,
) -> Iterate {
    let step = |x: &[f64], dx: &[f64], alpha: f64| -> Vec<f64> {
        x.iter().zip(dx).map(|(x, dx)| x + alpha * dx).collect()
    };
    Iterate {
        zeta,
        at,
        y: step(&it.y, &d.y, alpha),
        lower_duals: step(&it.lower_duals, &d.lower_duals, alpha_dual),
        upper_duals: step(&it.upper_duals, &d.upper_duals, alpha_dual),
    }
}

/// Second-order corrections of a refused trial step α (IPOPT §2.4): the direction for the
/// residual c̃_soc = α·c̃(ζ) + c̃(ζ + αd), repeated while the violation falls; the accepted
/// iterate, or `None`.
fn second_order_correction(
    problem: &mut Barrier,
    it: &Iterate,
    search: &Search,
    alpha: f64,
    trial: Evaluated,
) -> Result<Option<Iterate>> {
    let mut residuals: Vec<f64> = problem
        .sub
        .scaled_residuals(&it.at.constraints.values)
        .iter()
        .map(|c| alpha * c)
        .collect();
    let mut previous_violation = trial.violation_l1;
    let mut trial = trial;
    for _ in 0..MAX_CORRECTIONS {
        if trial.violation_l1 > 0.99 * previous_violation
            && previous_violation != trial.violation_l1
        {
            return Ok(None);
        }
        previous_violation = trial.violation_l1;
        for (r, c) in residuals
            .iter_mut()
            .zip(problem.sub.scaled_residuals(&trial.constraints.values))
        {
            *r += c;
        }
        let correction = problem.direction(it, search.jacobian, &residuals, search.targets)?;
        let alpha_soc = problem.primal_step_limit(&it.zeta, &correction.zeta, search.tau);
        let zeta = problem.moved(&it.zeta, &correction.zeta, alpha_soc);
        let Ok(at) = problem.evaluate(&zeta) else {
            return Ok(None);
        };
        let Some(merit) = problem.merit(&zeta, &at, search.mu, search.penalty) else {
            return Ok(None);
        };
        if merit <= search.merit0 + ARMIJO * alpha * search.directional {
            let alpha_dual = dual_step_limit(problem, it, &correction, search.tau);
            return Ok(Some(step_to(
                it,
                &correction,
                zeta,
                at,
                alpha_soc,
                alpha_dual,
            )));
        }
        trial = at;
    }
    Ok(None)
}
