//! Solving a muscle-redundancy problem with nonlinear muscle dynamics (elastic tendons,
//! asymmetric Winters–Stark or De Groote activation, curvilinear h(ψ)) by sequential convex
//! programming on its [`PrescribedModel`], from the solution of the nearest convex problem,
//! and building the solution with musco's own checks.

use std::time::Instant;

use crate::error::{Error, Result};
use crate::muscle::{
    ActivationDynamics, ActiveStateRelation, FirstOrderActivation, HillTypeMuscle,
    TendonCompliance, WintersStark,
};
use crate::ocp::backend::scp::{solve_observed as scp_solve, ScpResult, ScpSettings};
use crate::ocp::model::muscle_block::TENDON_FORCE_BOUNDS;
use crate::ocp::model::prescribed::PrescribedModel;
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::{
    linear_stages, Boundary, CoordinatePoint, InitialGuess, PathPoint, PrescribedPoint, Problem,
};
use crate::ocp::solution::{
    actuator_effort, append_dependent, balance, tracking_cost, ActuatorSolution, Coordinate,
    FinalTime, Solution,
};
use crate::ocp::status::SolveStatus;
use crate::ocp::study::trajectories::{muscle_trajectories, scp_solution};
use crate::ocp::transcription::collocation::Transcription;
use crate::ocp::transcription::Scheme;

/// The transcription of a problem's model on its mesh, periodic where the problem is.
pub fn transcription<'m>(
    problem: &Problem,
    model: &'m PrescribedModel,
) -> Result<Transcription<'m>> {
    let transcription = Transcription::new(
        model,
        problem.scheme,
        problem.intervals,
        problem.final_time - problem.initial_time,
    )?;
    match problem.boundary {
        // A periodic movement repeats its activation (and tendon) states: x(T) = x(0).
        Boundary::Periodic => transcription.with_periodic_states((0..model.states).collect()),
        // Every activation state starts at the first excitation.
        Boundary::ExcitationEquilibrium => transcription.with_initial_links(
            model
                .layout
                .iter()
                .flat_map(|l| {
                    (0..l.activation.states)
                        .map(move |s| (l.activation.first_state + s, l.excitation))
                })
                .collect(),
        ),
        Boundary::Free | Boundary::Fixed { .. } => Ok(transcription),
    }
}

/// The initial guess. First choice: the solution of the problem made convex — rigid
/// tendons, Winters–Stark with τ_a = τ_d = √(τ_a·τ_d) and a linear h(ψ), De Groote activation
/// replaced by a first-order one with τ = √(τ_a·τ_d) — solved exactly by the convex path;
/// elastic tendons start at the rigid-tendon force and its finite-difference rate. Otherwise
/// (the convex problem is not solved) the bounds' midpoints (Moco's default), with each elastic
/// tendon's force in static equilibrium with the fibre at that activation.
pub fn initial_guess(model: &PrescribedModel, transcription: &Transcription) -> Result<Vec<f64>> {
    match convex_guess(model, transcription)? {
        Some(guess) => Ok(guess),
        None => midpoint_guess(model, transcription),
    }
}

/// The bounds' midpoints (Moco's default), with each elastic tendon's force in static
/// equilibrium with the fibre at that activation.
pub fn midpoint_guess(model: &PrescribedModel, transcription: &Transcription) -> Result<Vec<f64>> {
    let mut z = transcription.initial_guess(false);
    let times = transcription.times();
    for (i, (muscle, l)) in model.problem.muscles.iter().zip(&model.layout).enumerate() {
        let Some(s) = l.tendon_state else { continue };
        for (j, &t) in times.iter().enumerate() {
            let length = model.kinematics(t)?.muscles[i].length;
            let activation = muscle
                .activation
                .activation(&muscle.activation.steady_state(0.5));
            z[transcription.state_index(j, s)] =
                equilibrium_force(&muscle.model, activation, length).map_err(|e| {
                    Error::invalid(
                        format!("muscles[{i}].path"),
                        format!(
                            "muscle `{}` at t = {} s: {e}",
                            muscle.name,
                            model.absolute_time(t)
                        ),
                    )
                })?;
        }
    }
    Ok(z)
}

/// The problem with every nonlinearity replaced by its nearest convex stand-in.
fn convexified(problem: &Problem) -> Problem {
    let mut convex = problem.clone();
    for muscle in &mut convex.muscles {
        muscle.model.tendon = TendonCompliance::Rigid;
        muscle.activation = match muscle.activation {
            ActivationDynamics::WintersStark(ws) => {
                let tau = (ws.activation_time_constant * ws.deactivation_time_constant).sqrt();
                ActivationDynamics::WintersStark(WintersStark {
                    activation_time_constant: tau,
                    deactivation_time_constant: tau,
                    active_state: ActiveStateRelation::Linear,
                    ..ws
                })
            }
            ActivationDynamics::DeGroote2016(dg) => {
                ActivationDynamics::FirstOrder(FirstOrderActivation {
                    time_constant: (dg.activation_time_constant * dg.deactivation_time_constant)
                        .sqrt(),
                })
            }
            first @ ActivationDynamics::FirstOrder(_) => first,
        };
        muscle.stage_time_constants =
            linear_stages(&muscle.activation, "activation").unwrap_or_default();
    }
    convex
}

/// The guess from the convexified problem, if the convex path solves it on the same points.
fn convex_guess(model: &PrescribedModel, t: &Transcription) -> Result<Option<Vec<f64>>> {
    let mut convex = convexified(model.problem);
    convex.solver.verbose = false;
    if convex.scheme != Scheme::HermiteSimpson || convex.is_nonlinear() {
        return Ok(None);
    }
    let solution = match crate::ocp::solve(&convex) {
        Ok(solution) if solution.status == SolveStatus::Solved => solution,
        _ => return Ok(None),
    };
    let mut z = t.initial_guess(false);
    let points = t.point_count();
    let h = t.interval();
    for ((l, muscle), spec) in model
        .layout
        .iter()
        .zip(&solution.muscles)
        .zip(&model.problem.muscles)
    {
        for j in 0..points {
            for (s, stage) in muscle.states.iter().enumerate() {
                z[t.state_index(j, l.activation.first_state + s)] = stage[j];
            }
            z[t.control_index(j, l.excitation)] = muscle.excitation[j];
        }
        if let (Some(s), Some(rate)) = (l.tendon_state, l.tendon_rate) {
            let f_max = spec.model.max_isometric_force;
            for j in 0..points {
                z[t.state_index(j, s)] = muscle.force[j] / f_max;
                // Central differences on the half-interval spacing of the points.
                let (a, b) = (j.saturating_sub(1), (j + 1).min(points - 1));
                z[t.control_index(j, rate)] =
                    (muscle.force[b] - muscle.force[a]) / f_max / ((b - a) as f64 * 0.5 * h);
            }
        }
    }
    for (k, actuator) in solution.actuators.iter().enumerate() {
        for (j, &u) in actuator.control.iter().enumerate() {
            z[t.control_index(j, model.first_actuator + k)] = u;
        }
    }
    // Each tracking deviation d = u − s·r(t) at the convex excitation.
    let times = t.times();
    for (k, control) in model.tracked().iter().enumerate() {
        let excitation = &solution.muscles[control.muscle].excitation;
        for (j, &time) in times.iter().enumerate() {
            z[t.control_index(j, model.first_deviation + k)] =
                excitation[j] - control.target(model.absolute_time(time));
        }
    }
    Ok(Some(z))
}

fn equilibrium_force(model: &HillTypeMuscle, activation: f64, length: f64) -> Result<f64> {
    let force = model.equilibrium_tendon_force(activation, length)?;
    Ok(force.clamp(TENDON_FORCE_BOUNDS[0], TENDON_FORCE_BOUNDS[1]))
}

/// What the SCP run of a prescribed-motion problem produced.
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedRun {
    /// The solution in `musco solve`'s form.
    pub solution: Solution,
    /// The raw SCP result (iterate, history, KKT residual).
    pub result: ScpResult,
}

/// Solves `problem` (convex or not) by sequential convex programming, from the guess of
/// [`initial_guess`], reporting to no observer.
pub fn solve(problem: &Problem) -> Result<Solution> {
    solve_observed(problem, &mut NullObserver)
}

/// [`solve`], reporting the SCP iterations to `observer`; the problem's `solver.verbose` lets
/// Clarabel print its progress of every subproblem.
pub fn solve_observed(problem: &Problem, observer: &mut dyn Observer) -> Result<Solution> {
    let settings = ScpSettings {
        verbose: problem.solver.verbose || problem.solver.scp.verbose,
        ..problem.solver.scp
    };
    let convex_start = problem.solver.initial_guess != Some(InitialGuess::BoundsMidpoint);
    solve_with_observed(problem, &settings, convex_start, observer).map(|run| run.solution)
}

/// [`solve`] with given SCP settings, from the convex problem's solution (`convex_start`) or
/// from the bounds' midpoints; also returns the SCP result.
pub fn solve_with(
    problem: &Problem,
    settings: &ScpSettings,
    convex_start: bool,
) -> Result<PrescribedRun> {
    solve_with_observed(problem, settings, convex_start, &mut NullObserver)
}

/// [`solve_with`], reporting the SCP iterations to `observer`.
pub fn solve_with_observed(
    problem: &Problem,
    settings: &ScpSettings,
    convex_start: bool,
    observer: &mut dyn Observer,
) -> Result<PrescribedRun> {
    let start = Instant::now();
    let model = PrescribedModel::new(problem)?;
    let t = transcription(problem, &model)?;
    let guess = if convex_start {
        initial_guess(&model, &t)?
    } else {
        midpoint_guess(&model, &t)?
    };
    let assembly_time = start.elapsed().as_secs_f64();
    let result = scp_solve(&t, guess, settings, observer)?;
    let solve_time = start.elapsed().as_secs_f64() - assembly_time;
    let mut solution = extract(problem, &model, &t, &result, assembly_time, solve_time);
    if solution.status != SolveStatus::Solved {
        if let Some(text) = static_shortfall(problem) {
            // With rigid tendons the static capacity bounds the force at every activation, so
            // a shortfall proves the problem infeasible; with elastic ones it is an estimate.
            if problem
                .muscles
                .iter()
                .all(|m| m.model.tendon == TendonCompliance::Rigid)
            {
                solution.status = SolveStatus::Infeasible;
                solution.diagnosis = Some(text);
            } else {
                solution.diagnosis = Some(format!(
                    "{text} (capacities with rigid tendons; the tendons are elastic)"
                ));
            }
        }
    }
    Ok(PrescribedRun { solution, result })
}

/// The convex path's static-capacity diagnosis of the nearest convex problem (rigid tendons,
/// the same excitation bounds and kinematics): the instants no activation within the bounds
/// can serve.
fn static_shortfall(problem: &Problem) -> Option<String> {
    let convex = convexified(problem);
    let data = crate::ocp::transcription::convex::MeshData::new(&convex).ok()?;
    crate::ocp::diagnosis::static_shortfall(&convex, &data)
}

/// Builds `musco solve`'s solution from the SCP iterate, re-evaluating the dynamics (exact,
/// non-smoothed), the forces and the moment balance with the muscle model itself.
fn extract(
    problem: &Problem,
    model: &PrescribedModel,
    t: &Transcription,
    result: &ScpResult,
    assembly_time: f64,
    solve_time: f64,
) -> Solution {
    let z = &result.z;
    let model_times = t.times();
    let times: Vec<f64> = model_times
        .iter()
        .map(|&s| model.absolute_time(s))
        .collect();
    let points = times.len();
    let samples: Vec<PrescribedPoint> = match times
        .iter()
        .map(|&time| problem.prescribed_point(time))
        .collect::<Result<Vec<_>>>()
    {
        Ok(samples) => samples,
        // The model evaluated at these points during the solve, so this is unreachable in
        // practice; a solution without kinematics would fail its checks.
        Err(_) => vec![PrescribedPoint::default(); points],
    };
    let actuators: Vec<ActuatorSolution> = model
        .actuators
        .iter()
        .enumerate()
        .map(|(k, a)| ActuatorSolution {
            label: a.label.clone(),
            coordinate: a.coordinate,
            optimal_force: a.optimal_force,
            control: (0..points)
                .map(|j| z[t.control_index(j, model.first_actuator + k)])
                .collect(),
        })
        .collect();
    let weights = t.quadrature_weights();
    let found = muscle_trajectories(&problem.muscles, &model.layout, t, z, |i, j| {
        samples[j].muscles.get(i).cloned().unwrap_or(PathPoint {
            length: f64::NAN,
            velocity: f64::NAN,
            moment_arms: Vec::new(),
        })
    });
    let mut coordinates: Vec<Coordinate> = problem
        .coordinate_infos()
        .into_iter()
        .enumerate()
        .map(|(c, info)| {
            let at = |f: &dyn Fn(&CoordinatePoint) -> f64| -> Vec<f64> {
                samples
                    .iter()
                    .map(|p| p.coordinates.get(c).map_or(f64::NAN, f))
                    .collect()
            };
            Coordinate {
                required: at(&|p| p.required),
                passive: at(&|p| p.passive),
                ..Coordinate::unbalanced(
                    info.label,
                    info.rotational,
                    at(&|p| p.value),
                    at(&|p| p.speed),
                )
            }
        })
        .collect();
    balance(&mut coordinates, &found.muscles, &actuators);
    append_dependent(problem, &mut coordinates);
    let objective = found.effort
        + actuator_effort(&model.actuators, &actuators, &weights)
        + tracking_cost(problem, &weights, &times, &found.muscles);
    let max_moment_error = coordinates
        .iter()
        .map(Coordinate::max_balance_error)
        .fold(0.0, f64::max);
    let warnings = match problem.prescribed() {
        Ok(motion) => motion.table_end_warnings(problem.initial_time, problem.final_time),
        Err(_) => Vec::new(),
    };
    Solution {
        actuators,
        objective,
        solve_time,
        assembly_time,
        max_moment_error,
        warnings,
        final_time: FinalTime::fixed(problem.final_time, objective),
        ..scp_solution(problem, t, result, times, coordinates, found)
    }
}
