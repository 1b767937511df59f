//! Solving a convex muscle-redundancy problem (prescribed kinematics, rigid tendons, linear
//! activation dynamics) as one sparse conic program on Clarabel: a QP for ∫Σ w u², an LP for
//! min–max or p = 1, a power-cone program for other p (`docs/transcription.md`).

use std::time::Instant;

use crate::error::Result;
use crate::ocp::backend;
use crate::ocp::diagnosis;
use crate::ocp::problem::Problem;
use crate::ocp::solution::Solution;
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::{convex, Scheme};

/// Whether musco's own check meets the tolerance: defects below it, moment errors below it
/// times the size of the required moment.
fn accurate(solution: &Solution, tolerance: f64) -> bool {
    let moment_scale = solution
        .coordinates
        .iter()
        .flat_map(|c| &c.required)
        .fold(1.0_f64, |m, r| m.max(r.abs()));
    solution.max_defect <= tolerance && solution.max_moment_error <= tolerance * moment_scale
}

/// Transcribes a convex muscle-redundancy problem into one conic program and solves it on
/// Clarabel, checks the solution with musco's own evaluation of defects and moment balance
/// (solving again with Clarabel's careful settings when that check fails), and diagnoses an
/// infeasible problem.
pub fn solve(problem: &Problem) -> Result<Solution> {
    let start = Instant::now();
    let data = convex::MeshData::new(problem)?;
    let (program, layout) = convex::transcribe(problem, &data);
    let assembly_time = start.elapsed().as_secs_f64();
    let result = backend::clarabel::solve(&program, &problem.solver)?;
    let mut solution = Solution::new(problem, &data, &layout, &program, &result, assembly_time);
    if solution.status == SolveStatus::Solved && !accurate(&solution, problem.solver.tolerance) {
        let careful = backend::clarabel::solve_carefully(&program, &problem.solver)?;
        let retry = Solution::new(problem, &data, &layout, &program, &careful, assembly_time);
        if retry.status == SolveStatus::Solved
            && retry.max_moment_error + retry.max_defect
                < solution.max_moment_error + solution.max_defect
        {
            solution = Solution {
                solve_time: solution.solve_time + retry.solve_time,
                ..retry
            };
        }
    }
    if problem.scheme == Scheme::HermiteSimpson {
        solution
            .warnings
            .extend(
                diagnosis::crossed_kinks(problem, &data)
                    .into_iter()
                    .map(|kink| {
                        format!(
                    "{kink}: the optimal excitation jumps there and Hermite–Simpson may make it \
                     oscillate; use smooth curves (e.g. De Groote 2016) or the trapezoidal scheme"
                )
                    }),
            );
    }
    if solution.status == SolveStatus::Infeasible {
        solution.diagnosis = Some(diagnosis::diagnose(problem, &data));
    }
    Ok(solution)
}
