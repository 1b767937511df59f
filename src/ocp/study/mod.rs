//! The study: one problem, one solve, one solution. [`solve`] chooses the backend — one conic
//! program on Clarabel when the transcribed problem is convex (`convex.rs`), sequential convex
//! programming otherwise ([`prescribed`] for nonlinear muscle dynamics under prescribed
//! kinematics, [`predictive`] for a skeleton) — and reports progress to an observer.

use crate::error::Result;
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::{Motion, Problem};
use crate::ocp::solution::Solution;

pub(crate) mod convex;
pub mod predictive;
pub mod prescribed;
mod trajectories;

/// Transcribes and solves `problem`, reporting to no observer.
pub fn solve(problem: &Problem) -> Result<Solution> {
    solve_observed(problem, &mut NullObserver)
}

/// Transcribes and solves `problem`, reporting the iterations of a nonlinear problem's
/// sequential convex programming to `observer` (a convex problem is one Clarabel solve); the
/// result is `solved` only if musco's own checks pass at the problem's scale
/// ([`Solution::failed_check`]).
pub fn solve_observed(problem: &Problem, observer: &mut dyn Observer) -> Result<Solution> {
    problem.validate()?;
    let mut solution = match problem.motion {
        Motion::Skeleton { .. } => predictive::solve_skeleton_observed(problem, observer),
        Motion::Prescribed(_) | Motion::Model(_) if problem.is_nonlinear() => {
            prescribed::solve_observed(problem, observer)
        }
        Motion::Prescribed(_) | Motion::Model(_) => convex::solve(problem),
    }?;
    solution.apply_checks(problem);
    Ok(solution)
}
