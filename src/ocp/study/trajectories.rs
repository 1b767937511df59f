//! From an SCP iterate to the muscles' trajectories, re-evaluated with the muscle model itself
//! (exact dynamics, not the program's rows), with musco's own checks: the collocation defects
//! of every activation and tendon state by the scheme's own defects ([`crate::ocp::transcription::Scheme::max_defect`]),
//! the bound violations, and the effort ∫ Σ w u² dt by the scheme's quadrature. Shared by the
//! prescribed and the predictive solves, as is the [`scp_solution`] they build.

use crate::ocp::backend::scp::ScpResult;
use crate::ocp::model::muscle_block::MuscleBlock;
use crate::ocp::problem::{Muscle, PathPoint, Problem};
use crate::ocp::solution::{Coordinate, FinalTime, MuscleSolution, Solution};
use crate::ocp::transcription::collocation::Transcription;

/// The muscles' trajectories and what musco's checks found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MuscleTrajectories {
    /// One per muscle.
    pub muscles: Vec<MuscleSolution>,
    /// Largest collocation defect of the muscles' states (state units).
    pub max_defect: f64,
    /// Largest violation of an excitation or state bound.
    pub max_bound_violation: f64,
    /// ∫ Σ w u² dt by the scheme's quadrature.
    pub effort: f64,
}

/// The trajectories of `muscles` laid out as `blocks` in the iterate `z` of `t`; `path(i, j)`
/// gives muscle i's path at point j (the same spanned coordinates at every point).
pub(crate) fn muscle_trajectories(
    muscles: &[Muscle],
    blocks: &[MuscleBlock],
    t: &Transcription,
    z: &[f64],
    path: impl Fn(usize, usize) -> PathPoint,
) -> MuscleTrajectories {
    let points = t.point_count();
    let h = t.interval();
    let weights = t.quadrature_weights();
    let mut solutions = Vec::with_capacity(muscles.len());
    let mut max_defect: f64 = 0.0;
    let mut max_bound_violation: f64 = 0.0;
    let mut effort = 0.0;
    for (i, (muscle, l)) in muscles.iter().zip(blocks).enumerate() {
        let block = l.activation;
        let excitation: Vec<f64> = (0..points)
            .map(|j| z[t.control_index(j, l.excitation)])
            .collect();
        let states: Vec<Vec<f64>> = (0..block.states)
            .map(|s| {
                (0..points)
                    .map(|j| z[t.state_index(j, block.first_state + s)])
                    .collect()
            })
            .collect();
        let tendon_force: Vec<f64> = l.tendon_state.map_or_else(Vec::new, |s| {
            (0..points).map(|j| z[t.state_index(j, s)]).collect()
        });
        let tendon_rate: Vec<f64> = l.tendon_rate.map_or_else(Vec::new, |c| {
            (0..points).map(|j| z[t.control_index(j, c)]).collect()
        });
        // The exact activation dynamics at each point, on the branch the states are on.
        let mut rates = vec![vec![0.0; points]; block.states];
        let mut derivative = vec![0.0; block.states];
        for j in 0..points {
            let x: Vec<f64> = states.iter().map(|s| s[j]).collect();
            muscle
                .activation
                .derivatives_into(excitation[j], &x, &mut derivative);
            for (s, d) in derivative.iter().enumerate() {
                rates[s][j] = *d;
            }
        }
        for (x, f) in states.iter().zip(&rates) {
            max_defect = max_defect.max(t.scheme.max_defect(h, x, |_, j| f[j]));
        }
        if !tendon_force.is_empty() {
            max_defect =
                max_defect.max(t.scheme.max_defect(h, &tendon_force, |_, j| tendon_rate[j]));
        }
        let mut solution = MuscleSolution {
            name: muscle.name.clone(),
            state_names: muscle.state_names.clone(),
            excitation,
            states,
            fiber_length: Vec::with_capacity(points),
            fiber_velocity: Vec::with_capacity(points),
            force: Vec::with_capacity(points),
            moment_arms: Vec::new(),
            normalized_tendon_force: tendon_force,
            tendon_force_rate: tendon_rate,
        };
        for j in 0..points {
            let k = path(i, j);
            if j == 0 {
                solution.moment_arms = k
                    .moment_arms
                    .iter()
                    .map(|&(c, _)| (c, Vec::with_capacity(points)))
                    .collect();
            }
            for ((_, values), &(_, r)) in solution.moment_arms.iter_mut().zip(&k.moment_arms) {
                values.push(r);
            }
            let x: Vec<f64> = solution.states.iter().map(|s| s[j]).collect();
            let activation = muscle.activation.activation(&x);
            let state = if solution.normalized_tendon_force.is_empty() {
                muscle
                    .model
                    .rigid_tendon_state(activation, k.length, k.velocity)
            } else {
                muscle
                    .model
                    .elastic_tendon_derivative(
                        activation,
                        solution.normalized_tendon_force[j],
                        k.length,
                        k.velocity,
                    )
                    .map(|(_, state)| state)
            };
            let (fiber_length, fiber_velocity, force) = match state {
                Ok(s) => (
                    s.fiber_length,
                    s.fiber_velocity,
                    s.forces.muscle_tendon_force,
                ),
                Err(_) => (f64::NAN, f64::NAN, f64::NAN),
            };
            // The unit's force is the tendon's: F_max·f̃_T where the tendon is elastic.
            let force = match solution.normalized_tendon_force.get(j) {
                Some(f) => muscle.model.max_isometric_force * f,
                None => force,
            };
            solution.fiber_length.push(fiber_length);
            solution.fiber_velocity.push(fiber_velocity);
            solution.force.push(force);
        }
        let [lower, upper] = muscle.excitation_bounds;
        let u = solution
            .excitation
            .iter()
            .map(|&u| (lower - u).max(u - upper));
        let [low, high] = muscle.activation_bounds;
        let bounded = solution
            .states
            .iter()
            .flatten()
            .map(|&v| (low - v).max(v - high));
        max_bound_violation = u.chain(bounded).fold(max_bound_violation, f64::max);
        effort += muscle.weight
            * weights
                .iter()
                .zip(&solution.excitation)
                .map(|(w, u)| w * u * u)
                .sum::<f64>();
        solutions.push(solution);
    }
    MuscleTrajectories {
        muscles: solutions,
        max_defect,
        max_bound_violation,
        effort,
    }
}

/// The solution of an SCP run: its status, iterate statistics and history, the coordinates
/// and the muscles' trajectories with musco's checks (`found`), at the collocation `times`;
/// the objective is the effort of `found`, and there are no actuators and no balance (callers
/// with prescribed kinematics add them).
pub(crate) fn scp_solution(
    problem: &Problem,
    t: &Transcription,
    result: &ScpResult,
    times: Vec<f64>,
    coordinates: Vec<Coordinate>,
    found: MuscleTrajectories,
) -> Solution {
    Solution {
        name: problem.name.clone(),
        status: result.status,
        scheme: problem.scheme,
        intervals: problem.intervals,
        excitation_times: times.clone(),
        times,
        coordinates,
        actuators: Vec::new(),
        muscles: found.muscles,
        objective: found.effort,
        solver_objective: result.objective,
        iterations: result.history.iter().map(|i| i.qp_iterations).sum(),
        solve_time: 0.0,
        assembly_time: 0.0,
        primal_residual: result.infeasibility,
        dual_residual: result.kkt_residual,
        max_defect: found.max_defect,
        max_moment_error: 0.0,
        max_bound_violation: found.max_bound_violation,
        size: (t.variable_count(), t.constraint_count()),
        diagnosis: None,
        warnings: Vec::new(),
        history: result.history.clone(),
        kkt_residual: Some(result.kkt_residual),
        final_time: FinalTime::fixed(t.duration, found.effort),
    }
}
