//! Solving a problem with a [`crate::ocp::problem::Skeleton`]: the motion
//! is unknown and found with the excitations by sequential convex programming, with a free
//! final time by a one-dimensional search over T (each trial a fixed-T solve started from the
//! line through the two latest trials' solutions): the secant method on the slope dV/dT of the
//! optimal effort, which the multipliers give (the envelope theorem), or Brent's method without
//! it.

use std::time::Instant;

use crate::error::{Error, Result};
use crate::numerics::minimize::{minimize_on_interval, minimize_with_slope, Sloped};
use crate::ocp::backend::scp::guess;
use crate::ocp::backend::scp::{solve_in, ScpResult, Workspace};
use crate::ocp::model::predictive::PredictiveModel;
use crate::ocp::model::{ContinuousModel, PointEvaluation};
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::{FreeFinalTime, InitialGuess, Motion, PathPoint, Problem, Skeleton};
use crate::ocp::solution::{Coordinate, Solution};
use crate::ocp::status::SolveStatus;
use crate::ocp::study::trajectories::{muscle_trajectories, scp_solution};
use crate::ocp::transcription::collocation::Transcription;

/// Trial final times allowed in the search for a free final time.
const MAX_FINAL_TIME_EVALUATIONS: usize = 60;

/// A problem with a skeleton, ready to solve: its model and free final time.
struct Predictive<'a> {
    problem: &'a Problem,
    free_final_time: Option<FreeFinalTime>,
}

/// Transcribes and solves a problem with a skeleton (with a free final time, one problem per
/// trial T), reporting to no observer.
pub fn solve_skeleton(problem: &Problem) -> Result<Solution> {
    solve_skeleton_observed(problem, &mut NullObserver)
}

/// [`solve_skeleton`], reporting the SCP iterations of every solve to `observer`.
pub fn solve_skeleton_observed(problem: &Problem, observer: &mut dyn Observer) -> Result<Solution> {
    let model = model(problem)?;
    let free_final_time = match problem.motion {
        Motion::Skeleton {
            free_final_time, ..
        } => free_final_time,
        Motion::Prescribed(_) | Motion::Model(_) => None,
    };
    Predictive {
        problem,
        free_final_time,
    }
    .solve(&model, observer)
}

impl Predictive<'_> {
    fn solve(&self, model: &PredictiveModel, observer: &mut dyn Observer) -> Result<Solution> {
        let start = Instant::now();
        // Every trial T has the same pattern: one KKT ordering and symbolic factorisation.
        let mut workspace = Workspace::default();
        let first = self.solve_at(
            model,
            self.problem.final_time,
            None,
            observer,
            &mut workspace,
        )?;
        let Some(free) = self.free_final_time else {
            let mut solution = first.0;
            solution.solve_time = start.elapsed().as_secs_f64();
            return Ok(solution);
        };
        if first.0.status != SolveStatus::Solved {
            return Err(Error::NoSolution(format!(
                "free final time: the problem at the first T = {} s ended {}",
                crate::error::number(self.problem.final_time),
                first.0.status.name()
            )));
        }
        let weight = free.weight;
        let mut best = first;
        best.0.final_time.total_objective =
            best.0.solver_objective + weight * self.problem.final_time;
        let first_value = Sloped {
            value: best.0.final_time.total_objective,
            slope: best.2.map(|s| s + weight),
        };
        let mut evaluations = 1;
        // The two latest trials (T, z): the next starts from their line through T.
        let mut latest = (self.problem.final_time, best.1.clone());
        let mut before: Option<(f64, Vec<f64>)> = None;
        let mut solve = |final_time: f64| -> Result<Sloped> {
            let guess = match &before {
                Some((earlier, z_earlier)) => {
                    let ratio = (final_time - latest.0) / (latest.0 - earlier);
                    latest
                        .1
                        .iter()
                        .zip(z_earlier)
                        .map(|(z, z_earlier)| z + ratio * (z - z_earlier))
                        .collect()
                }
                None => best.1.clone(),
            };
            let (solution, z, slope) =
                self.solve_at(model, final_time, Some(&guess), observer, &mut workspace)?;
            evaluations += 1;
            before = Some(std::mem::replace(&mut latest, (final_time, z.clone())));
            if solution.status != SolveStatus::Solved {
                return Err(Error::NoSolution(format!(
                    "free final time: the problem at T = {} s ended {}",
                    crate::error::number(final_time),
                    solution.status.name()
                )));
            }
            let total = solution.solver_objective + weight * final_time;
            if total < best.0.final_time.total_objective {
                best = (solution, z, slope);
                best.0.final_time.total_objective = total;
            }
            Ok(Sloped {
                value: total,
                slope: slope.map(|s| s + weight),
            })
        };
        // With the slope dV/dT the secant method finds T in a few solves; without it (a solve
        // that ended in the trust region, which gives no multipliers) Brent's method.
        let sloped = minimize_with_slope(
            &mut solve,
            self.problem.final_time,
            first_value,
            free.lower,
            free.upper,
            free.tolerance,
            MAX_FINAL_TIME_EVALUATIONS,
        )?;
        if sloped.is_none() {
            minimize_on_interval(
                |final_time| solve(final_time).map(|s| s.value),
                free.lower,
                free.upper,
                free.tolerance,
                MAX_FINAL_TIME_EVALUATIONS,
            )?;
        }
        let mut solution = best.0;
        solution.final_time.evaluations = evaluations;
        solution.final_time.free = true;
        solution.solve_time = start.elapsed().as_secs_f64();
        Ok(solution)
    }

    /// Solves at the final time `final_time`, from `guess` (a solution at another T, reused
    /// point for point on the normalised time) or the configured initial guess; the solution,
    /// its variable vector and the slope dV/dT of the optimal effort V(T) when the solver gave
    /// multipliers. By the envelope theorem dV/dT is ∂L/∂T at the optimum with the multipliers
    /// held: with the effort J = Σ_j q_j·Σ w·u² and the quadrature weights q_j ∝ h = T/N,
    /// ∂J/∂T = J/T, and ∂c/∂T is [`Transcription::duration_derivative`] (the skeleton's model
    /// does not depend on t).
    fn solve_at(
        &self,
        model: &PredictiveModel,
        final_time: f64,
        guess: Option<&[f64]>,
        observer: &mut dyn Observer,
        workspace: &mut Workspace,
    ) -> Result<(Solution, Vec<f64>, Option<f64>)> {
        let start = Instant::now();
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
        let assembly_time = start.elapsed().as_secs_f64();
        let result = solve_in(
            &transcription,
            guess,
            &self.problem.solver.scp,
            observer,
            workspace,
        )?;
        let slope = optimal_effort_slope(&transcription, &result)?;
        let mut solution = extract(self.problem, model, &transcription, &result);
        solution.assembly_time = assembly_time;
        solution.solve_time = start.elapsed().as_secs_f64() - assembly_time;
        Ok((solution, result.z, slope))
    }
}

/// dV/dT at the solution `result` of `t` (see [`Predictive::solve_at`]); `None` without
/// multipliers.
fn optimal_effort_slope(t: &Transcription, result: &ScpResult) -> Result<Option<f64>> {
    if result.multipliers.len() != t.constraint_count() {
        return Ok(None);
    }
    let mut points: Vec<PointEvaluation> = (0..t.point_count())
        .map(|_| PointEvaluation::for_model(t.model))
        .collect();
    t.evaluate_points(&result.z, None, &mut points)?;
    let constraints: f64 = t
        .duration_derivative(&points)
        .iter()
        .zip(&result.multipliers)
        .map(|(d, y)| d * y)
        .sum();
    Ok(Some(result.objective / t.duration + constraints))
}

/// The continuous model of a problem with a skeleton.
pub fn model(problem: &Problem) -> Result<PredictiveModel> {
    match &problem.motion {
        Motion::Skeleton { skeleton, .. } => {
            PredictiveModel::new(*skeleton, problem.muscles.clone())
        }
        Motion::Prescribed(_) | Motion::Model(_) => Err(Error::invalid(
            "skeleton",
            "missing: this problem has prescribed kinematics",
        )),
    }
}

/// Builds the solution from the SCP iterate: the coordinate, the muscles' trajectories
/// re-evaluated with the muscle model (`study::trajectories`), and musco's own defect check of
/// every state — the muscles' with their exact dynamics, the skeleton's with the model's.
fn extract(
    problem: &Problem,
    model: &PredictiveModel,
    t: &Transcription,
    result: &ScpResult,
) -> Solution {
    let z = &result.z;
    let points = t.point_count();
    let q: Vec<f64> = (0..points).map(|j| z[t.state_index(j, 0)]).collect();
    let speed: Vec<f64> = (0..points).map(|j| z[t.state_index(j, 1)]).collect();
    let found = muscle_trajectories(&model.muscles, model.blocks(), t, z, |i, j| {
        let path = &model.joint_paths[i];
        let moment_arm = path.moment_arm(q[j]);
        PathPoint {
            length: path.length(q[j]),
            velocity: -moment_arm * speed[j],
            moment_arms: vec![(0, moment_arm)],
        }
    });
    // The skeleton's own rows: q̇ and q̈ from the model at each point.
    let times = t.times();
    let mut evaluation = PointEvaluation::for_model(model);
    let mut rates = [vec![f64::NAN; points], vec![f64::NAN; points]];
    let width = t.point_width();
    let states = model.state_names().len();
    for j in 0..points {
        let x = &z[j * width..j * width + states];
        let u = &z[j * width + states..(j + 1) * width];
        if model.evaluate(times[j], x, u, &mut evaluation).is_ok() {
            rates[0][j] = evaluation.dynamics[0];
            rates[1][j] = evaluation.dynamics[1];
        }
    }
    let h = t.interval();
    let skeleton_defect = [&q, &speed]
        .iter()
        .zip(&rates)
        .map(|(x, f)| t.scheme.max_defect(h, x, |_, j| f[j]))
        .fold(0.0, f64::max);
    let rotational = matches!(model.skeleton, Skeleton::Hinge { .. });
    let coordinate = Coordinate::unbalanced(problem.coordinate.clone(), rotational, q, speed);
    let defect = found.max_defect.max(skeleton_defect);
    let mut solution = scp_solution(problem, t, result, times, vec![coordinate], found);
    solution.max_defect = defect;
    solution
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slope dV/dT of the hanging mass's optimal effort that the multipliers give (the
    /// envelope theorem) equals the central difference of V from fixed-T solves: at T = 0.25 s,
    /// away from the optimum, where V′ ≈ 0.017 s⁻¹; they agree to 2e-7, the difference's own
    /// error (h²·V‴/6 with h = 1e-4 s).
    #[test]
    fn the_slope_of_the_optimal_effort_matches_a_central_difference() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        let problem = crate::ocp::problem::load(&dir.join("hanging-mass-free-time.toml")).unwrap();
        let model = model(&problem).unwrap();
        let fixed = Predictive {
            problem: &problem,
            free_final_time: None,
        };
        let solve = |final_time: f64| {
            let (solution, _, slope) = fixed
                .solve_at(
                    &model,
                    final_time,
                    None,
                    &mut NullObserver,
                    &mut Workspace::default(),
                )
                .unwrap();
            assert_eq!(solution.status, SolveStatus::Solved);
            (solution.objective, slope.unwrap())
        };
        let (t, h) = (0.25, 1e-4);
        let slope = solve(t).1;
        let difference = (solve(t + h).0 - solve(t - h).0) / (2.0 * h);
        assert!(slope.abs() > 1e-3, "V′ = {slope:e}");
        assert!(
            (slope - difference).abs() < 1e-6 * slope.abs(),
            "V′ = {slope:e}, central difference {difference:e}"
        );
    }
}
