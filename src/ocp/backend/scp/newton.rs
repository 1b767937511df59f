//! The Newton end game of the SCP solver: near a solution whose active set has settled, a
//! step of local SQP with the *exact* Lagrangian Hessian — Newton's method on the KKT
//! conditions (Nocedal & Wright 2006, "Numerical Optimization", §18.1) — solved as one sparse
//! indefinite KKT system with faer's LU factorisation.
//!
//! The convex subproblems need a positive semidefinite Hessian, and clipping the negative
//! curvature of the Lagrangian makes their convergence linear; with the exact Hessian the
//! convergence is quadratic. A Newton step holds the variables that sit on a bound there and
//! solves
//!
//! ```text
//! [ P + H   J̃ᵀ ] [ d ]   [ −P ζ̄ ]
//! [ J̃       0  ] [ y ] = [ −c̃   ]
//! ```
//!
//! on the others (P the effort objective's diagonal, H the Lagrangian curvature, J̃ and c̃ the
//! scaled constraint Jacobian and values at the iterate ζ̄). It is a proposal only: the caller
//! accepts it by the same merit function as every other step, and rejects it when a held
//! bound's multiplier has the wrong sign (the active set was not settled) or a free variable
//! would leave its bounds.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Col;

use crate::ocp::backend::scp::hessian::HessianBlocks;

/// The regularisation δ of the KKT system (scaled units).
const REGULARIZATION: f64 = 1e-10;

/// A variable closer than this to a bound (in scaled units) is held on it.
const ACTIVE_DISTANCE: f64 = 1e-7;

/// The iterate and its linearisation, all in scaled variables and rows.
pub(crate) struct KktPoint<'a> {
    /// Scaled iterate ζ̄.
    pub zeta: &'a [f64],
    /// Scaled lower bounds (equal to the upper ones for fixed variables).
    pub lower: &'a [f64],
    /// Scaled upper bounds.
    pub upper: &'a [f64],
    /// Diagonal of the scaled effort objective's Hessian P.
    pub objective_diagonal: &'a [f64],
    /// Gradient of the objective at ζ̄ (P ζ̄ for a Newton step; zero for a least-norm
    /// correction).
    pub gradient: &'a [f64],
    /// Refuse the step when a held bound's multiplier has the wrong sign (Newton steps; a
    /// correction's multipliers mean nothing).
    pub require_bound_signs: bool,
    /// Hold a variable the step carries across a bound on it and solve again (Newton steps);
    /// otherwise the step may leave the bounds and the caller projects it back.
    pub hold_crossed: bool,
    /// Exact Lagrangian curvature, one block per point.
    pub hessian: &'a HessianBlocks,
    /// (row, column) of every Jacobian nonzero.
    pub jacobian_pattern: &'a [(usize, usize)],
    /// Its scaled values, in pattern order.
    pub jacobian: &'a [f64],
    /// Scaled constraint values c̃(ζ̄).
    pub residuals: &'a [f64],
    /// Per variable, the multipliers of its lower and upper bound in the last subproblem.
    pub bound_duals: &'a [[f64; 2]],
    /// Largest step allowed in any variable (the trust radius).
    pub largest_step: f64,
}

/// A proposed Newton step.
pub(crate) struct NewtonStep {
    /// The new scaled iterate.
    pub zeta: Vec<f64>,
    /// The constraints' multipliers y (same sign as Clarabel's duals: Pζ + J̃ᵀy + … = 0).
    pub multipliers: Vec<f64>,
    /// Per variable, the multipliers of its lower and upper bound (zero where not held).
    pub bound_multipliers: Vec<[f64; 2]>,
}

/// Where a variable is during the step.
#[derive(Clone, Copy, PartialEq)]
enum Hold {
    Free,
    Lower,
    Upper,
    Fixed,
}

/// The Newton step at `point`, or `None` when the KKT system is singular, a held bound's
/// multiplier has the wrong sign, or the step leaves the trust region.
///
/// The held set starts from the bounds the subproblem's multipliers say are active
/// (multiplier larger than the distance to the bound, since their product is the
/// interior-point barrier parameter); a free variable the step would carry across a bound is
/// held on it and the system solved again.
pub(crate) fn newton_step(point: &KktPoint) -> Option<NewtonStep> {
    let n = point.zeta.len();
    let mut hold: Vec<Hold> = (0..n)
        .map(|i| {
            let (z, lo, hi) = (point.zeta[i], point.lower[i], point.upper[i]);
            let [lower_dual, upper_dual] = point.bound_duals[i];
            if lo == hi {
                Hold::Fixed
            } else if z - lo <= ACTIVE_DISTANCE || lower_dual > z - lo {
                Hold::Lower
            } else if hi - z <= ACTIVE_DISTANCE || upper_dual > hi - z {
                Hold::Upper
            } else {
                Hold::Free
            }
        })
        .collect();
    for _ in 0..MAX_HOLD_PASSES {
        match solve_held(point, &hold)? {
            Ok(step) => return Some(step),
            Err(crossed) => {
                for (i, side) in crossed {
                    hold[i] = side;
                }
            }
        }
    }
    None
}

/// Re-solves after holding the variables a step would carry across a bound, at most this often.
const MAX_HOLD_PASSES: usize = 4;

/// One solve with the held set `hold`: the step, or the variables it carries across a bound.
#[allow(clippy::type_complexity)]
fn solve_held(point: &KktPoint, hold: &[Hold]) -> Option<Result<NewtonStep, Vec<(usize, Hold)>>> {
    let n = point.zeta.len();
    let m = point.residuals.len();
    let width = point.hessian.width();
    // Held variables move exactly onto their bound.
    let held_step: Vec<f64> = (0..n)
        .map(|i| match hold[i] {
            Hold::Free => 0.0,
            Hold::Lower | Hold::Fixed => point.lower[i] - point.zeta[i],
            Hold::Upper => point.upper[i] - point.zeta[i],
        })
        .collect();
    let mut index = vec![usize::MAX; n];
    let mut free_count = 0;
    for i in 0..n {
        if hold[i] == Hold::Free {
            index[i] = free_count;
            free_count += 1;
        }
    }
    let size = free_count + m;
    let mut triplets = Vec::new();
    let mut rhs = vec![0.0; size];
    for i in 0..n {
        if hold[i] == Hold::Free {
            rhs[index[i]] = -point.gradient[i];
        }
    }
    // (P + H) on the free variables; the held ones' known steps go to the right-hand side.
    let mut entry = |row: usize, column: usize, value: f64| {
        if hold[row] != Hold::Free {
            return;
        }
        if hold[column] == Hold::Free {
            triplets.push(Triplet::new(index[row], index[column], value));
        } else {
            rhs[index[row]] -= value * held_step[column];
        }
    };
    for (j, values) in point.hessian.values.iter().enumerate() {
        let offset = j * width;
        for (&(a, b), &value) in point.hessian.pattern().iter().zip(values) {
            let (row, column) = (offset + a, offset + b);
            if a == b {
                entry(row, row, value + point.objective_diagonal[row]);
            } else {
                entry(row, column, value);
                entry(column, row, value);
            }
        }
        for a in 0..width {
            if point.hessian.position(a, a).is_none() {
                let row = offset + a;
                entry(row, row, point.objective_diagonal[row]);
            }
        }
    }
    for (r, c) in point.residuals.iter().enumerate() {
        rhs[free_count + r] = -c;
    }
    for (&(row, column), &value) in point.jacobian_pattern.iter().zip(point.jacobian) {
        if hold[column] == Hold::Free {
            triplets.push(Triplet::new(free_count + row, index[column], value));
            triplets.push(Triplet::new(index[column], free_count + row, value));
        } else {
            rhs[free_count + row] -= value * held_step[column];
        }
    }
    // A variable in no constraint and without curvature does not move; a constraint on held
    // variables only has no multiplier. Both are left out, the rest is renumbered.
    triplets.retain(|t| t.val != 0.0);
    let mut compact = vec![usize::MAX; size];
    for t in &triplets {
        compact[t.row] = 0;
    }
    let mut kept = 0;
    for slot in compact.iter_mut() {
        if *slot == 0 {
            *slot = kept;
            kept += 1;
        }
    }
    let mut renumbered: Vec<Triplet<usize, usize, f64>> = triplets
        .iter()
        .map(|t| Triplet::new(compact[t.row], compact[t.col], t.val))
        .collect();
    // Quasi-definite regularisation (+δ on the variables, −δ on the multipliers), as in
    // interior-point KKT solvers: keeps the system nonsingular where the held bounds and the
    // constraints are dependent, and changes a regular step by O(δ) only.
    for (k, &position) in compact.iter().enumerate() {
        if position != usize::MAX {
            let sign = if k < free_count { 1.0 } else { -1.0 };
            renumbered.push(Triplet::new(position, position, sign * REGULARIZATION));
        }
    }
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(kept, kept, &renumbered).ok()?;
    let lu = matrix.sp_lu().ok()?;
    let mut compact_rhs = vec![0.0; kept];
    for (&position, &value) in compact.iter().zip(&rhs) {
        if position != usize::MAX {
            compact_rhs[position] = value;
        }
    }
    let compact_solution = lu.solve(Col::from_fn(kept, |k| compact_rhs[k]));
    let solution: Vec<f64> = (0..size)
        .map(|k| {
            if compact[k] == usize::MAX {
                0.0
            } else {
                compact_solution[compact[k]]
            }
        })
        .collect();
    if !solution.iter().all(|x| x.is_finite()) {
        return None;
    }
    let step: Vec<f64> = (0..n)
        .map(|i| match hold[i] {
            Hold::Free => solution[index[i]],
            _ => held_step[i],
        })
        .collect();
    let multipliers: Vec<f64> = (0..m).map(|r| solution[free_count + r]).collect();
    let zeta: Vec<f64> = point.zeta.iter().zip(&step).map(|(z, d)| z + d).collect();
    let crossed: Vec<(usize, Hold)> = (0..n)
        .filter_map(|i| {
            if zeta[i] < point.lower[i] {
                Some((i, Hold::Lower))
            } else if zeta[i] > point.upper[i] {
                Some((i, Hold::Upper))
            } else {
                None
            }
        })
        .collect();
    if point.hold_crossed && !crossed.is_empty() {
        return Some(Err(crossed));
    }
    if step.iter().any(|d| d.abs() > point.largest_step) {
        return None;
    }
    // Bound multipliers from the stationarity rows of the held variables:
    // g_i = (∇J(ζ̄) + (P + H) d + J̃ᵀy)_i = λ_lower − λ_upper.
    let mut gradient: Vec<f64> = (0..n)
        .map(|i| point.gradient[i] + point.objective_diagonal[i] * step[i])
        .collect();
    for (g, hd) in gradient.iter_mut().zip(point.hessian.multiply(&step)) {
        *g += hd;
    }
    for (&(row, column), &value) in point.jacobian_pattern.iter().zip(point.jacobian) {
        gradient[column] += value * multipliers[row];
    }
    let scale = 1.0 + gradient.iter().fold(0.0f64, |a, g| a.max(g.abs()));
    let mut bound_multipliers = vec![[0.0; 2]; n];
    for i in 0..n {
        match hold[i] {
            Hold::Lower => bound_multipliers[i][0] = gradient[i],
            Hold::Upper => bound_multipliers[i][1] = -gradient[i],
            Hold::Free | Hold::Fixed => {}
        }
        // A held bound that pulls instead of pushes: the active set has not settled.
        if point.require_bound_signs && bound_multipliers[i].iter().any(|&l| l < -1e-8 * scale) {
            return None;
        }
    }
    Some(Ok(NewtonStep {
        zeta,
        multipliers,
        bound_multipliers,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min x² − ½y² subject to x + y = 1: indefinite Hessian diag(2, −1), positive curvature 1
    /// along the constraint; the minimum is (−1, 2) with multiplier 2. One Newton step from
    /// any point is exact, and the indefinite Hessian is used as it is.
    fn problem<'a>(
        zeta: &'a [f64],
        gradient: &'a [f64],
        upper: &'a [f64],
        hessian: &'a HessianBlocks,
        residuals: &'a [f64],
    ) -> KktPoint<'a> {
        KktPoint {
            zeta,
            lower: &[-10.0, -10.0],
            upper,
            objective_diagonal: &[2.0, 0.0],
            gradient,
            require_bound_signs: true,
            hold_crossed: true,
            hessian,
            jacobian_pattern: &[(0, 0), (0, 1)],
            jacobian: &[1.0, 1.0],
            residuals,
            bound_duals: &[[0.0; 2]; 2],
            largest_step: 10.0,
        }
    }

    fn hessian() -> HessianBlocks {
        let mut h = HessianBlocks::with_pattern(2, &[(0, 0), (0, 1), (1, 1)], 1);
        h.values[0] = vec![0.0, 0.0, -1.0];
        h
    }

    #[test]
    fn one_step_solves_an_indefinite_equality_constrained_quadratic() {
        let h = hessian();
        let step = newton_step(&problem(
            &[0.0, 0.0],
            &[0.0, 0.0],
            &[10.0, 10.0],
            &h,
            &[-1.0],
        ))
        .unwrap();
        assert!((step.zeta[0] + 1.0).abs() < 1e-8, "{:?}", step.zeta);
        assert!((step.zeta[1] - 2.0).abs() < 1e-8, "{:?}", step.zeta);
        assert!((step.multipliers[0] - 2.0).abs() < 1e-8);
    }

    #[test]
    fn a_crossed_bound_is_held_with_a_multiplier_of_the_right_sign() {
        // With y ≤ 1.5 the minimum is (−0.5, 1.5): 2x + λ = 0 gives λ = 1, and
        // −y + λ + λ_upper = 0 gives λ_upper = 0.5.
        let h = hessian();
        let step = newton_step(&problem(
            &[0.0, 0.0],
            &[0.0, 0.0],
            &[10.0, 1.5],
            &h,
            &[-1.0],
        ))
        .unwrap();
        assert!((step.zeta[0] + 0.5).abs() < 1e-8, "{:?}", step.zeta);
        assert_eq!(step.zeta[1], 1.5);
        assert!((step.multipliers[0] - 1.0).abs() < 1e-8);
        assert!((step.bound_multipliers[1][1] - 0.5).abs() < 1e-8);
        assert_eq!(step.bound_multipliers[1][0], 0.0);
    }

    #[test]
    fn a_bound_that_pulls_is_refused() {
        // Starting on y = 3 (upper bound) holds y there, but the minimum (−1, 2) lies inside:
        // the bound's multiplier would be −1, so no step is proposed.
        let h = hessian();
        let at_bound = [0.0, 3.0];
        let residual = [at_bound[0] + at_bound[1] - 1.0];
        // ∇J = P ζ̄ = (0, 0) since P = diag(2, 0) and x = 0.
        let gradient = [0.0, 0.0];
        assert!(newton_step(&problem(&at_bound, &gradient, &[10.0, 3.0], &h, &residual)).is_none());
    }
}
