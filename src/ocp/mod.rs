//! Minimal-effort neural excitation of the muscles of one joint by direct collocation, solved
//! as one sparse convex conic program by Clarabel.
//!
//! With prescribed kinematics and rigid tendons every muscle force is affine in its
//! activation, and with linear activation dynamics the muscle-redundancy problem is convex:
//! a QP for ∫Σ w u², an LP for min–max or p = 1, a power-cone program for other p
//! (`docs/transcription.md`). [`solve`] runs the whole pipeline:
//! [`transcription::convex::MeshData`] → [`transcription::convex::transcribe`] → [`backend::clarabel::solve`]
//! → [`solution::Solution`] (with musco's own check of defects and moment balance) →
//! [`diagnosis::diagnose`] when the problem is infeasible. Nonlinear problems (elastic
//! tendons, asymmetric Winters–Stark or De Groote activation, curvilinear h(ψ)) go to
//! sequential convex programming ([`crate::ocp::model::prescribed`]) and come back as the same
//! [`solution::Solution`].

use std::time::Instant;

pub mod backend;
pub mod diagnosis;
pub mod model;
pub mod observer;
pub mod predictive;
pub mod problem;
pub mod report;
pub mod solution;
pub mod status;
pub mod transcription;

pub use problem::{load, Boundary, Muscle, Objective, PeakQuantity, Problem};
pub use solution::{MuscleSolution, Solution};
pub use status::SolveStatus;
pub use transcription::Scheme;

use crate::error::Result;

/// Whether musco's own check meets the tolerance: defects below it, moment errors below it
/// times the size of the required moment.
fn accurate(solution: &Solution, tolerance: f64) -> bool {
    let moment_scale = solution
        .required_moment
        .iter()
        .fold(1.0_f64, |m, r| m.max(r.abs()));
    solution.max_defect <= tolerance && solution.max_moment_error <= tolerance * moment_scale
}

/// Transcribes and solves `problem`, reporting to no observer.
pub fn solve(problem: &Problem) -> Result<Solution> {
    solve_observed(problem, &mut observer::NullObserver)
}

/// Transcribes and solves `problem`, reporting the iterations of a nonlinear problem's
/// sequential convex programming to `observer` (a convex problem is one Clarabel solve).
pub fn solve_observed(
    problem: &Problem,
    observer: &mut dyn observer::Observer,
) -> Result<Solution> {
    problem.validate()?;
    if problem.is_nonlinear() {
        return crate::ocp::model::prescribed::solve_observed(problem, observer);
    }
    let start = Instant::now();
    let data = transcription::convex::MeshData::new(problem)?;
    let (program, layout) = transcription::convex::transcribe(problem, &data);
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
        solution.warnings = diagnosis::crossed_kinks(problem, &data)
            .into_iter()
            .map(|kink| {
                format!(
                    "{kink}: the optimal excitation jumps there and Hermite–Simpson may make it \
                     oscillate; use smooth curves (e.g. De Groote 2016) or the trapezoidal scheme"
                )
            })
            .collect();
    }
    if solution.status == SolveStatus::Infeasible {
        solution.diagnosis = Some(diagnosis::diagnose(problem, &data));
    }
    Ok(solution)
}
