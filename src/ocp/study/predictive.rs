//! Solving a problem with a [`Skeleton`](crate::ocp::model::predictive::Skeleton): the motion
//! is unknown and found with the excitations by sequential convex programming, with a free
//! final time by Brent's method over T (each trial a fixed-T solve warm-started from the best
//! solution so far).

use std::time::Instant;

use crate::error::{Error, Result};
use crate::ocp::backend::scp::guess;
use crate::ocp::backend::scp::{solve_observed, ScpIteration};
use crate::ocp::model::predictive::PredictiveModel;
use crate::ocp::model::ContinuousModel;
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::{FreeFinalTime, InitialGuess, Motion, Problem};
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::collocation::Transcription;

/// Trial final times allowed in the search for a free final time.
const MAX_FINAL_TIME_EVALUATIONS: usize = 60;

/// The solution of a predictive problem, on the collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveSolution {
    /// Why the solver stopped.
    pub status: SolveStatus,
    /// ∫ Σ w e² dt.
    pub objective: f64,
    /// Collocation times \[s\].
    pub times: Vec<f64>,
    /// State names (Moco labels).
    pub state_names: Vec<String>,
    /// Control names (Moco labels).
    pub control_names: Vec<String>,
    /// `states[j]\[s\]` at point j.
    pub states: Vec<Vec<f64>>,
    /// `controls[j][c]` at point j.
    pub controls: Vec<Vec<f64>>,
    /// Largest scaled constraint violation.
    pub max_defect: f64,
    /// Scaled KKT stationarity residual.
    pub kkt_residual: f64,
    /// SCP iterations.
    pub history: Vec<ScpIteration>,
    /// Wall time of the solve \[s\].
    pub solve_time: f64,
    /// The final time T of this solution \[s\].
    pub final_time: f64,
    /// Problems solved to find T (1 for a fixed final time).
    pub final_time_evaluations: usize,
    /// The objective the final time was chosen by: ∫ Σ w e² dt + weight·T.
    pub total_objective: f64,
}

/// A problem with a skeleton, ready to solve: its model and free final time.
struct Predictive<'a> {
    problem: &'a Problem,
    free_final_time: Option<FreeFinalTime>,
}

/// Transcribes and solves a problem with a skeleton (with a free final time, one problem per
/// trial T), reporting to no observer.
pub fn solve_skeleton(problem: &Problem) -> Result<PredictiveSolution> {
    solve_skeleton_observed(problem, &mut NullObserver)
}

/// [`solve_skeleton`], reporting the SCP iterations of every solve to `observer`.
pub fn solve_skeleton_observed(
    problem: &Problem,
    observer: &mut dyn Observer,
) -> Result<PredictiveSolution> {
    let model = model(problem)?;
    let free_final_time = match problem.motion {
        Motion::Skeleton {
            free_final_time, ..
        } => free_final_time,
        Motion::Prescribed(_) => None,
    };
    Predictive {
        problem,
        free_final_time,
    }
    .solve(&model, observer)
}

impl Predictive<'_> {
    fn solve(
        &self,
        model: &PredictiveModel,
        observer: &mut dyn Observer,
    ) -> Result<PredictiveSolution> {
        let start = Instant::now();
        let first = self.solve_at(model, self.problem.final_time, None, observer)?;
        let Some(free) = self.free_final_time else {
            let mut solution = first.0;
            solution.solve_time = start.elapsed().as_secs_f64();
            return Ok(solution);
        };
        if first.0.status != SolveStatus::Solved {
            return Err(Error::NoSolution(format!(
                "free final time: the problem at the first T = {} s ended {}",
                self.problem.final_time,
                first.0.status.name()
            )));
        }
        let weight = free.weight;
        let mut best = first;
        best.0.total_objective = best.0.objective + weight * self.problem.final_time;
        let mut evaluations = 1;
        let found = crate::numerics::minimize::minimize_on_interval(
            |final_time| {
                let (solution, z) = self.solve_at(model, final_time, Some(&best.1), observer)?;
                evaluations += 1;
                if solution.status != SolveStatus::Solved {
                    return Err(Error::NoSolution(format!(
                        "free final time: the problem at T = {final_time} s ended {}",
                        solution.status.name()
                    )));
                }
                let total = solution.objective + weight * final_time;
                if total < best.0.total_objective {
                    best = (solution, z);
                    best.0.total_objective = total;
                }
                Ok(total)
            },
            free.lower,
            free.upper,
            free.tolerance,
            MAX_FINAL_TIME_EVALUATIONS,
        )?;
        let mut solution = best.0;
        debug_assert!(solution.total_objective <= found.value);
        solution.final_time_evaluations = evaluations;
        solution.solve_time = start.elapsed().as_secs_f64();
        Ok(solution)
    }

    /// Solves at the final time `final_time`, from `guess` (a solution at another T, reused
    /// point for point on the normalised time) or the configured initial guess; the solution
    /// and its variable vector.
    fn solve_at(
        &self,
        model: &PredictiveModel,
        final_time: f64,
        guess: Option<&[f64]>,
        observer: &mut dyn Observer,
    ) -> Result<(PredictiveSolution, Vec<f64>)> {
        let transcription = Transcription::new(
            model,
            self.problem.scheme,
            self.problem.intervals,
            final_time,
        )?;
        let initial = self
            .problem
            .solver
            .initial_guess
            .unwrap_or(InitialGuess::BoundsMidpoint);
        let guess = match (guess, initial) {
            (Some(z), _) => z.to_vec(),
            (None, InitialGuess::Linear) => transcription.initial_guess(true),
            (None, InitialGuess::ForwardSimulation) => guess::forward_simulation(&transcription)?,
            (None, InitialGuess::BoundsMidpoint | InitialGuess::Convex) => {
                transcription.initial_guess(false)
            }
        };
        let result = solve_observed(&transcription, guess, &self.problem.solver.scp, observer)?;
        let (nx, nu) = (model.state_names().len(), model.control_names().len());
        let width = nx + nu;
        let points = transcription.point_count();
        let solution = PredictiveSolution {
            status: result.status,
            objective: result.objective,
            times: transcription.times(),
            state_names: model.state_names(),
            control_names: model.control_names(),
            states: (0..points)
                .map(|j| result.z[j * width..j * width + nx].to_vec())
                .collect(),
            controls: (0..points)
                .map(|j| result.z[j * width + nx..(j + 1) * width].to_vec())
                .collect(),
            max_defect: result.infeasibility,
            kkt_residual: result.kkt_residual,
            history: result.history,
            solve_time: 0.0,
            final_time,
            final_time_evaluations: 1,
            total_objective: result.objective,
        };
        Ok((solution, result.z))
    }
}

/// The continuous model of a problem with a skeleton.
pub fn model(problem: &Problem) -> Result<PredictiveModel> {
    match &problem.motion {
        Motion::Skeleton { skeleton, .. } => {
            PredictiveModel::new(*skeleton, problem.muscles.clone())
        }
        Motion::Prescribed(_) => Err(Error::invalid(
            "skeleton",
            "missing: this problem has prescribed kinematics",
        )),
    }
}
