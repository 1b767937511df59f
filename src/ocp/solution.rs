//! The solution of a transcribed problem, and musco's own check of it: the collocation defects
//! and the moment balance are re-evaluated from the solution's trajectories with the muscle
//! model itself (not from the program's rows), so an assembly error cannot hide.

use serde::Serialize;

use crate::ocp::backend::clarabel::ConicSolution;
use crate::ocp::backend::scp::{IterationKind, ScpIteration};
use crate::ocp::problem::{Objective, PeakQuantity, Problem};
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::convex::{Layout, MeshData};
use crate::ocp::transcription::program::ConicProgram;
use crate::ocp::transcription::Scheme;

/// One muscle's trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleSolution {
    /// Name.
    pub name: String,
    /// Names of the activation states, first stage first.
    pub state_names: Vec<String>,
    /// Excitation u: one value per mesh interval (trapezoidal, held constant over the
    /// interval) or per collocation point (Hermite–Simpson).
    pub excitation: Vec<f64>,
    /// States `[stage][point]`; the last stage is the activation.
    pub states: Vec<Vec<f64>>,
    /// Fibre length \[m\] per point.
    pub fiber_length: Vec<f64>,
    /// Fibre velocity dl_M/dt \[m/s\] per point (positive lengthening).
    pub fiber_velocity: Vec<f64>,
    /// Force at the unit's ends \[N\] per point.
    pub force: Vec<f64>,
    /// (coordinate, moment arm per point \[m or m/m\]) for every coordinate the muscle spans.
    pub moment_arms: Vec<(usize, Vec<f64>)>,
    /// Normalised tendon force f̃_T per point (elastic tendon; empty for a rigid one).
    pub normalized_tendon_force: Vec<f64>,
    /// Its rate df̃_T/dt \[1/s\] per point (elastic tendon; empty for a rigid one).
    pub tendon_force_rate: Vec<f64>,
}

impl MuscleSolution {
    /// The activation q per point.
    pub fn activation(&self) -> &[f64] {
        &self.states[self.states.len() - 1]
    }
}

/// Everything `musco solve` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Problem name.
    pub name: String,
    /// How the solve ended.
    pub status: SolveStatus,
    /// Scheme.
    pub scheme: Scheme,
    /// N.
    pub intervals: usize,
    /// Collocation times \[s\].
    pub times: Vec<f64>,
    /// Times of the excitation values \[s\] (interval midpoints for trapezoidal).
    pub excitation_times: Vec<f64>,
    /// The coordinates per point: prescribed with their balance, or the skeleton's one, solved
    /// for.
    pub coordinates: Vec<Coordinate>,
    /// The coordinate actuators (reserves, residuals): each control is the generalized force
    /// over the optimal force, as a Moco `CoordinateActuator`'s.
    pub actuators: Vec<ActuatorSolution>,
    /// The muscles.
    pub muscles: Vec<MuscleSolution>,
    /// Objective, evaluated by musco from the trajectories.
    pub objective: f64,
    /// Objective as reported by the solver (unscaled).
    pub solver_objective: f64,
    /// Interior-point iterations of every conic program solved.
    pub iterations: u32,
    /// Wall time of the solve \[s\].
    pub solve_time: f64,
    /// Assembly time \[s\].
    pub assembly_time: f64,
    /// Solver's primal residual.
    pub primal_residual: f64,
    /// Solver's dual residual.
    pub dual_residual: f64,
    /// Largest collocation defect of the activation dynamics (state units).
    pub max_defect: f64,
    /// Largest moment-balance error \[N·m\].
    pub max_moment_error: f64,
    /// Largest violation of an excitation or state bound.
    pub max_bound_violation: f64,
    /// Number of variables and of constraint rows of the program.
    pub size: (usize, usize),
    /// Explanation when the problem is infeasible.
    pub diagnosis: Option<String>,
    /// Warnings about the problem (e.g. curve kinks under Hermite–Simpson).
    pub warnings: Vec<String>,
    /// The iterations of sequential convex programming (empty for one conic program).
    pub history: Vec<ScpIteration>,
    /// Scaled KKT stationarity residual of the nonlinear problem (nonlinear problems only).
    pub kkt_residual: Option<f64>,
    /// How the final time was found.
    pub final_time: FinalTime,
}

/// A coordinate q along the collocation points, and its balance (prescribed kinematics).
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// OpenSim's path of the coordinate (`/jointset/hinge/angle`, [`Problem::coordinate`]).
    pub label: String,
    /// An angle θ \[rad\] (true) or a position x \[m\] (false).
    pub rotational: bool,
    /// q per point.
    pub value: Vec<f64>,
    /// q̇ per point.
    pub speed: Vec<f64>,
    /// The required generalized force \[N·m or N\] (prescribed kinematics; empty for a
    /// skeleton, whose dynamics are collocated rather than balanced).
    pub required: Vec<f64>,
    /// The force of the muscles and the passive joint force (prescribed kinematics).
    pub produced: Vec<f64>,
    /// The passive joint force (prescribed kinematics).
    pub passive: Vec<f64>,
    /// The actuators' generalized force (prescribed kinematics; zeros without one).
    pub actuated: Vec<f64>,
}

impl Coordinate {
    /// A coordinate without a balance (a skeleton's).
    pub fn unbalanced(label: String, rotational: bool, value: Vec<f64>, speed: Vec<f64>) -> Self {
        Self {
            label,
            rotational,
            value,
            speed,
            required: Vec::new(),
            produced: Vec::new(),
            passive: Vec::new(),
            actuated: Vec::new(),
        }
    }

    /// The coordinate's name: the last part of its path.
    pub fn name(&self) -> &str {
        self.label.rsplit('/').next().unwrap_or(&self.label)
    }

    /// The largest balance error |produced + actuated − required| over the points.
    pub fn max_balance_error(&self) -> f64 {
        (0..self.required.len())
            .map(|j| (self.produced[j] + self.actuated[j] - self.required[j]).abs())
            .fold(0.0, f64::max)
    }
}

/// A coordinate actuator's trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorSolution {
    /// Its `.sto` label (`/forceset/<name>`).
    pub label: String,
    /// The coordinate it drives (index into [`Solution::coordinates`]).
    pub coordinate: usize,
    /// F_opt.
    pub optimal_force: f64,
    /// Its control u per point.
    pub control: Vec<f64>,
}

impl ActuatorSolution {
    /// Its generalized force F_opt·u per point.
    pub fn force(&self) -> impl Iterator<Item = f64> + '_ {
        self.control.iter().map(|u| self.optimal_force * u)
    }
}

/// Appends the coordinates that follow the balanced ones (an OpenSim model's coupled
/// coordinates), without a balance of their own.
pub(crate) fn append_dependent(problem: &Problem, coordinates: &mut Vec<Coordinate>) {
    let values: Vec<Vec<f64>> = coordinates.iter().map(|c| c.value.clone()).collect();
    let speeds: Vec<Vec<f64>> = coordinates.iter().map(|c| c.speed.clone()).collect();
    for (info, value, speed) in problem.dependent_coordinates(&values, &speeds) {
        coordinates.push(Coordinate::unbalanced(
            info.label,
            info.rotational,
            value,
            speed,
        ));
    }
}

/// The balance of prescribed coordinates from the muscles' forces and the actuators'
/// controls: fills each coordinate's `produced` (muscles and passive force) and `actuated`.
pub(crate) fn balance(
    coordinates: &mut [Coordinate],
    muscles: &[MuscleSolution],
    actuators: &[ActuatorSolution],
) {
    for c in coordinates.iter_mut() {
        c.produced = c.passive.clone();
        c.actuated = vec![0.0; c.passive.len()];
    }
    for muscle in muscles {
        for (c, arms) in &muscle.moment_arms {
            for ((p, r), f) in coordinates[*c]
                .produced
                .iter_mut()
                .zip(arms)
                .zip(&muscle.force)
            {
                *p += r * f;
            }
        }
    }
    for actuator in actuators {
        for (a, f) in coordinates[actuator.coordinate]
            .actuated
            .iter_mut()
            .zip(actuator.force())
        {
            *a += f;
        }
    }
}

/// The final time of a solution, and how it was chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalTime {
    /// T \[s\].
    pub value: f64,
    /// Whether T was free (chosen by the solver).
    pub free: bool,
    /// Problems solved to choose T (1 for a fixed T).
    pub evaluations: usize,
    /// ∫ Σ w e² dt + weight·T, the objective T was chosen by (the objective for a fixed T).
    pub total_objective: f64,
}

impl FinalTime {
    /// A fixed final time T with objective J.
    pub fn fixed(value: f64, objective: f64) -> Self {
        Self {
            value,
            free: false,
            evaluations: 1,
            total_objective: objective,
        }
    }
}

/// The summary written as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct Summary<'a> {
    /// Problem name.
    pub name: &'a str,
    /// Status.
    pub status: &'static str,
    /// Objective (musco's evaluation).
    pub objective: f64,
    /// Objective as the solver reported it.
    pub solver_objective: f64,
    /// Interior-point iterations of every conic program solved.
    pub iterations: u32,
    /// Wall time of the solve \[s\].
    pub solve_time_s: f64,
    /// Assembly time \[s\].
    pub assembly_time_s: f64,
    /// Scheme.
    pub scheme: &'static str,
    /// N.
    pub mesh_intervals: usize,
    /// Largest collocation defect.
    pub max_defect: f64,
    /// Largest moment error \[N·m\] (prescribed kinematics).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_moment_error: Option<f64>,
    /// Largest bound violation.
    pub max_bound_violation: f64,
    /// Solver residuals.
    pub primal_residual: f64,
    /// Solver residuals.
    pub dual_residual: f64,
    /// Number of variables.
    pub variables: usize,
    /// Number of constraint rows.
    pub constraints: usize,
    /// Muscle names.
    pub muscles: Vec<&'a str>,
    /// Peak reserve moment \[N·m\] (prescribed kinematics): the largest actuator force on
    /// any coordinate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_reserve_moment: Option<f64>,
    /// Per coordinate, its actuators' largest and RMS force and its largest balance error
    /// (prescribed kinematics).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub coordinates: Vec<ActuatorSummary<'a>>,
    /// Diagnosis of an infeasible problem.
    pub diagnosis: Option<&'a str>,
    /// Warnings.
    pub warnings: &'a [String],
    /// Iterations of the nonlinear solver, every attempt's (nonlinear problems).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scp_iterations: Option<usize>,
    /// The interior-point steps among them; the rest are trust-region SCP iterations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interior_point_iterations: Option<usize>,
    /// Scaled KKT stationarity residual (nonlinear problems).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kkt_residual: Option<f64>,
    /// Clarabel iterations of each SCP subproblem (nonlinear problems).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub qp_iterations: Vec<u32>,
    /// Final time T of the solution \[s\].
    pub final_time_s: f64,
    /// Whether T was free (chosen by the solver).
    pub free_final_time: bool,
    /// Problems solved to choose T (1 for a fixed T).
    pub final_time_evaluations: usize,
    /// ∫ Σ w e² dt + weight·T, the objective T was chosen by (= `objective` for a fixed T).
    pub total_objective: f64,
}

/// One coordinate's actuator forces in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct ActuatorSummary<'a> {
    /// The coordinate's path.
    pub coordinate: &'a str,
    /// The largest |Σ F_opt·u| of its actuators \[N·m or N\].
    pub max: f64,
    /// Its RMS over the collocation points.
    pub rms: f64,
    /// The largest |produced + actuated − required| \[N·m or N\].
    pub max_balance_error: f64,
}

impl Solution {
    /// Extracts and checks the solution.
    pub fn new(
        problem: &Problem,
        data: &MeshData,
        layout: &Layout,
        program: &ConicProgram,
        result: &ConicSolution,
        assembly_time: f64,
    ) -> Self {
        let x = &result.x;
        let points = data.times.len();
        let h = data.interval;
        let excitation_times = layout.excitation_times(&data.times);
        let actuators: Vec<ActuatorSolution> = data
            .actuators
            .iter()
            .zip(&layout.actuators)
            .map(|(a, controls)| ActuatorSolution {
                label: a.label.clone(),
                coordinate: a.coordinate,
                optimal_force: a.optimal_force,
                control: controls.iter().map(|&v| x[v]).collect(),
            })
            .collect();
        let mut muscles = Vec::with_capacity(problem.muscles.len());
        for (i, muscle) in problem.muscles.iter().enumerate() {
            let stages = muscle.stage_time_constants.len();
            let states: Vec<Vec<f64>> = (0..stages)
                .map(|s| (0..points).map(|j| layout.state(i, s, j).eval(x)).collect())
                .collect();
            let excitation: Vec<f64> = (0..layout.excitation_count())
                .map(|e| layout.excitation(i, e).eval(x))
                .collect();
            let mesh = &data.muscles[i];
            let mut solution = MuscleSolution {
                name: muscle.name.clone(),
                state_names: muscle.state_names.clone(),
                excitation,
                fiber_length: Vec::with_capacity(points),
                fiber_velocity: Vec::with_capacity(points),
                force: Vec::with_capacity(points),
                moment_arms: mesh.moment_arms.clone(),
                states,
                normalized_tendon_force: Vec::new(),
                tendon_force_rate: Vec::new(),
            };
            for j in 0..points {
                let q = solution.states[stages - 1][j];
                // The model itself, at the solved activation (not the affine coefficients).
                match muscle
                    .model
                    .rigid_tendon_state(q, mesh.length[j], mesh.velocity[j])
                {
                    Ok(state) => {
                        solution.fiber_length.push(state.fiber_length);
                        solution.fiber_velocity.push(state.fiber_velocity);
                        solution.force.push(state.forces.muscle_tendon_force);
                    }
                    Err(_) => {
                        solution.fiber_length.push(f64::NAN);
                        solution.fiber_velocity.push(f64::NAN);
                        solution.force.push(f64::NAN);
                    }
                }
            }
            muscles.push(solution);
        }
        let mut coordinates: Vec<Coordinate> = data
            .coordinates
            .iter()
            .map(|c| Coordinate {
                required: c.required.clone(),
                passive: c.passive.clone(),
                ..Coordinate::unbalanced(
                    c.label.clone(),
                    c.rotational,
                    c.value.clone(),
                    c.speed.clone(),
                )
            })
            .collect();
        balance(&mut coordinates, &muscles, &actuators);
        append_dependent(problem, &mut coordinates);
        let max_moment_error = coordinates
            .iter()
            .map(Coordinate::max_balance_error)
            .fold(0.0, f64::max);
        let max_defect = problem
            .muscles
            .iter()
            .zip(&muscles)
            .map(|(m, s)| max_defect(problem.scheme, h, &m.stage_time_constants, s))
            .fold(0.0, f64::max);
        let max_bound_violation = problem
            .muscles
            .iter()
            .zip(&muscles)
            .map(|(m, s)| {
                let [lower, upper] = m.excitation_bounds;
                let u = s.excitation.iter().map(|&u| (lower - u).max(u - upper));
                let [low, high] = m.activation_bounds;
                let states = s.states.iter().flatten().map(|&v| (low - v).max(v - high));
                u.chain(states).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let objective = evaluate_objective(problem, layout, &muscles, &actuators, data)
            + tracking_cost(
                problem,
                &layout.excitation_weights(),
                &excitation_times,
                &muscles,
            );
        Self {
            name: problem.name.clone(),
            status: result.status,
            scheme: problem.scheme,
            intervals: problem.intervals,
            times: data.times.clone(),
            excitation_times,
            coordinates,
            actuators,
            muscles,
            objective,
            solver_objective: result.objective / program.objective_scale
                + program.objective_constant,
            iterations: result.iterations,
            solve_time: result.solve_time,
            assembly_time,
            primal_residual: result.primal_residual,
            dual_residual: result.dual_residual,
            max_defect,
            max_moment_error,
            max_bound_violation,
            size: (program.a.ncols, program.a.nrows),
            diagnosis: None,
            warnings: problem
                .prescribed()
                .map(|m| m.table_end_warnings(problem.initial_time, problem.final_time))
                .unwrap_or_default(),
            history: Vec::new(),
            kkt_residual: None,
            final_time: FinalTime::fixed(problem.final_time, objective),
        }
    }

    /// Iterations of the nonlinear solver, every attempt's (nonlinear problems only):
    /// interior-point steps and SCP subproblems.
    pub fn scp_iterations(&self) -> Option<usize> {
        self.kkt_residual.map(|_| self.history.len())
    }

    /// The interior-point steps among [`Solution::scp_iterations`] (nonlinear problems only).
    pub fn interior_point_iterations(&self) -> Option<usize> {
        self.kkt_residual.map(|_| {
            self.history
                .iter()
                .filter(|h| h.kind == IterationKind::InteriorPoint)
                .count()
        })
    }

    /// Whether the solution carries a moment balance (prescribed kinematics).
    pub fn has_moment_balance(&self) -> bool {
        self.coordinates.iter().any(|c| !c.required.is_empty())
    }

    /// Each coordinate's largest and RMS actuator force (reserves, residuals), over the
    /// collocation points.
    pub fn actuator_summaries(&self) -> Vec<ActuatorSummary<'_>> {
        if !self.has_moment_balance() {
            return Vec::new();
        }
        self.coordinates
            .iter()
            .filter(|c| !c.required.is_empty())
            .map(|c| {
                let n = c.actuated.len().max(1) as f64;
                ActuatorSummary {
                    coordinate: &c.label,
                    max: c.actuated.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
                    rms: (c.actuated.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
                    max_balance_error: c.max_balance_error(),
                }
            })
            .collect()
    }

    /// The summary for JSON output.
    pub fn summary(&self) -> Summary<'_> {
        Summary {
            name: &self.name,
            status: self.status.name(),
            objective: self.objective,
            solver_objective: self.solver_objective,
            iterations: self.iterations,
            solve_time_s: self.solve_time,
            assembly_time_s: self.assembly_time,
            scheme: self.scheme.name(),
            mesh_intervals: self.intervals,
            max_defect: self.max_defect,
            max_moment_error: self.has_moment_balance().then_some(self.max_moment_error),
            max_bound_violation: self.max_bound_violation,
            primal_residual: self.primal_residual,
            dual_residual: self.dual_residual,
            variables: self.size.0,
            constraints: self.size.1,
            muscles: self.muscles.iter().map(|m| m.name.as_str()).collect(),
            max_reserve_moment: self.has_moment_balance().then(|| {
                self.coordinates
                    .iter()
                    .flat_map(|c| &c.actuated)
                    .fold(0.0_f64, |m, r| m.max(r.abs()))
            }),
            coordinates: self.actuator_summaries(),
            diagnosis: self.diagnosis.as_deref(),
            warnings: &self.warnings,
            scp_iterations: self.scp_iterations(),
            interior_point_iterations: self.interior_point_iterations(),
            kkt_residual: self.kkt_residual,
            qp_iterations: self.history.iter().map(|h| h.qp_iterations).collect(),
            final_time_s: self.final_time.value,
            free_final_time: self.final_time.free,
            final_time_evaluations: self.final_time.evaluations,
            total_objective: self.final_time.total_objective,
        }
    }
}

/// The relative tolerance of musco's own checks of a solution ([`Solution::failed_check`]): a
/// result is `solved` only when its collocation defects are below it times the largest state
/// magnitude (at least 1: activations and normalised tendon forces are of order 1), its
/// moment error below it times the problem's moment scale ([`Solution::moment_scale`]), its
/// bound violations (normalised quantities) and its scaled KKT residual below it. A solver
/// tolerance asked for looser than `CHECK_TOLERANCE / 100` loosens the checks to 100 times
/// that tolerance, so the checks never refuse what the user asked the solver for. The bundled
/// problems pass by at least two orders of magnitude (largest: a KKT residual of 8e-9).
pub const CHECK_TOLERANCE: f64 = 1e-6;

impl Solution {
    /// The moment scale of a muscle-redundancy problem \[N·m\]: the largest required moment
    /// plus the largest moment each muscle can produce at full force, Σ_i F_max,i·max|r_i|
    /// (and the largest reserve moment), so that a moment error is judged against the moments
    /// that cancel in the balance, not against the (possibly small) residual moment.
    pub fn moment_scale(&self, problem: &Problem) -> f64 {
        let largest = |values: &[f64]| values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let muscles: f64 = problem
            .muscles
            .iter()
            .zip(&self.muscles)
            .map(|(m, s)| {
                let arm = s
                    .moment_arms
                    .iter()
                    .fold(0.0_f64, |a, (_, r)| a.max(largest(r)));
                m.model.max_isometric_force * arm
            })
            .sum();
        let over_coordinates = |f: &dyn Fn(&Coordinate) -> &[f64]| -> f64 {
            self.coordinates
                .iter()
                .fold(0.0, |m, c| m.max(largest(f(c))))
        };
        over_coordinates(&|c| &c.required) + muscles + over_coordinates(&|c| &c.actuated)
    }

    /// The first of musco's own checks that fails at the problem's scale, described with the
    /// numbers that failed it: every reported number finite, the collocation defects, the
    /// moment balance, the bounds and the KKT residual, each against [`CHECK_TOLERANCE`].
    pub fn failed_check(&self, problem: &Problem) -> Option<String> {
        if let Some(what) = self.non_finite() {
            return Some(format!("{what} is not a finite number"));
        }
        let settings = &problem.solver;
        let loosest = settings
            .tolerance
            .max(settings.scp.feasibility_tolerance)
            .max(settings.scp.optimality_tolerance);
        let tolerance = CHECK_TOLERANCE.max(100.0 * loosest);
        let states = self
            .muscles
            .iter()
            .flat_map(|m| m.states.iter().flatten().chain(&m.normalized_tendon_force))
            // A skeleton's coordinate is a state too; prescribed kinematics are data.
            .chain(
                self.coordinates
                    .iter()
                    .filter(|c| c.required.is_empty())
                    .flat_map(|c| c.value.iter().chain(&c.speed)),
            );
        let state_scale = states.fold(1.0_f64, |m, v| m.max(v.abs()));
        let n = crate::error::number;
        if self.max_defect > tolerance * state_scale {
            return Some(format!(
                "the largest collocation defect, {}, exceeds {} (the tolerance {} times the \
                 largest state magnitude {})",
                n(self.max_defect),
                n(tolerance * state_scale),
                n(tolerance),
                n(state_scale)
            ));
        }
        if self.has_moment_balance() {
            let scale = self.moment_scale(problem);
            if self.max_moment_error > tolerance * scale {
                return Some(format!(
                    "the largest moment-balance error, {} N·m, exceeds {} N·m (the tolerance \
                     {} times the moment scale {} N·m: the largest required moment plus every \
                     muscle's F_max·|r|)",
                    n(self.max_moment_error),
                    n(tolerance * scale),
                    n(tolerance),
                    n(scale)
                ));
            }
        }
        if self.max_bound_violation > tolerance {
            return Some(format!(
                "the largest violation of an excitation or state bound, {}, exceeds {}",
                n(self.max_bound_violation),
                n(tolerance)
            ));
        }
        match self.kkt_residual {
            Some(kkt) if kkt > tolerance => Some(format!(
                "the scaled KKT residual, {}, exceeds {}",
                n(kkt),
                n(tolerance)
            )),
            _ => None,
        }
    }

    /// The first reported number that is not finite, named.
    fn non_finite(&self) -> Option<String> {
        let bad = |values: &[f64]| values.iter().position(|v| !v.is_finite());
        for (name, value) in [
            ("the objective", self.objective),
            ("the largest collocation defect", self.max_defect),
            ("the largest moment-balance error", self.max_moment_error),
            ("the largest bound violation", self.max_bound_violation),
            ("the KKT residual", self.kkt_residual.unwrap_or(0.0)),
        ] {
            if !value.is_finite() {
                return Some(name.to_string());
            }
        }
        let at_time = |times: &[f64], j: usize| {
            times
                .get(j)
                .map(|&t| format!(" at t = {} s", crate::error::number(t)))
                .unwrap_or_default()
        };
        let at = |j: usize| at_time(&self.times, j);
        for muscle in &self.muscles {
            if let Some(j) = bad(&muscle.excitation) {
                let when = at_time(&self.excitation_times, j);
                return Some(format!("the excitation of muscle `{}`{when}", muscle.name));
            }
            for (what, values) in [
                ("force", &muscle.force),
                ("normalised tendon force", &muscle.normalized_tendon_force),
            ] {
                if let Some(j) = bad(values) {
                    return Some(format!("the {what} of muscle `{}`{}", muscle.name, at(j)));
                }
            }
            for (name, values) in muscle.state_names.iter().zip(&muscle.states) {
                if let Some(j) = bad(values) {
                    return Some(format!("the {name} of muscle `{}`{}", muscle.name, at(j)));
                }
            }
        }
        for c in &self.coordinates {
            for (what, values) in [
                ("value", &c.value),
                ("speed", &c.speed),
                ("produced force", &c.produced),
            ] {
                if let Some(j) = bad(values) {
                    return Some(format!("the {what} of coordinate `{}`{}", c.label, at(j)));
                }
            }
        }
        for a in &self.actuators {
            if let Some(j) = bad(&a.control) {
                return Some(format!("the control of actuator `{}`{}", a.label, at(j)));
            }
        }
        None
    }

    /// Applies [`Solution::failed_check`]: a `solved` result that fails a check becomes
    /// `solved-inaccurate` (`numerical-error` when a number is not finite), and the failed
    /// check is added to the warnings of any result that claimed to be solved.
    pub fn apply_checks(&mut self, problem: &Problem) {
        if !matches!(
            self.status,
            SolveStatus::Solved | SolveStatus::SolvedInaccurate
        ) {
            return;
        }
        let Some(failed) = self.failed_check(problem) else {
            return;
        };
        self.status = if failed.ends_with("is not a finite number") {
            SolveStatus::NumericalError
        } else {
            SolveStatus::SolvedInaccurate
        };
        self.warnings
            .push(format!("musco's check of the solution failed: {failed}"));
    }
}

/// The largest defect of the activation dynamics `τ_s·dx_s/dt = x_{s−1} − x_s` (x_0 = u),
/// evaluated from the trajectories with the scheme's own defects ([`Scheme::max_defect`]).
/// The trapezoidal excitation is one value per interval, held over it.
fn max_defect(scheme: Scheme, h: f64, taus: &[f64], muscle: &MuscleSolution) -> f64 {
    let mut worst: f64 = 0.0;
    for (s, &tau) in taus.iter().enumerate() {
        let x = &muscle.states[s];
        let input = |k: usize, j: usize| match (s, scheme) {
            (0, Scheme::Trapezoidal) => muscle.excitation[k],
            (0, Scheme::HermiteSimpson) => muscle.excitation[j],
            _ => muscle.states[s - 1][j],
        };
        worst = worst.max(scheme.max_defect(h, x, |k, j| (input(k, j) - x[j]) / tau));
    }
    worst
}

/// The objective by quadrature of the trajectories.
fn evaluate_objective(
    problem: &Problem,
    layout: &Layout,
    muscles: &[MuscleSolution],
    actuators: &[ActuatorSolution],
    data: &MeshData,
) -> f64 {
    let point_weights = layout.point_weights();
    let excitation_weights = layout.excitation_weights();
    let mut total = 0.0;
    for (muscle, solution) in problem.muscles.iter().zip(muscles) {
        total += match problem.objective {
            Objective::Effort { exponent } => {
                muscle.weight
                    * excitation_weights
                        .iter()
                        .zip(&solution.excitation)
                        .map(|(w, u)| w * u.abs().powf(exponent))
                        .sum::<f64>()
            }
            Objective::ActivationSquared => {
                muscle.weight
                    * point_weights
                        .iter()
                        .zip(solution.activation())
                        .map(|(w, q)| w * q * q)
                        .sum::<f64>()
            }
            Objective::MinMax { .. } => 0.0,
        };
    }
    if let Objective::MinMax { quantity } = problem.objective {
        total = problem
            .muscles
            .iter()
            .zip(muscles)
            .map(|(muscle, s)| {
                let values = match quantity {
                    PeakQuantity::Activation => s.activation(),
                    PeakQuantity::Excitation => &s.excitation[..],
                };
                muscle.weight * values.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v))
            })
            .fold(f64::NEG_INFINITY, f64::max);
    }
    total + actuator_effort(&data.actuators, actuators, &point_weights)
}

/// The control-tracking goal w·Σ_i ∫ (u_i − s_i·r_i)² dt by the quadrature `weights` of the
/// excitation values at `times`.
pub(crate) fn tracking_cost(
    problem: &Problem,
    weights: &[f64],
    times: &[f64],
    muscles: &[MuscleSolution],
) -> f64 {
    let Some(tracking) = &problem.tracking else {
        return 0.0;
    };
    tracking.weight
        * tracking
            .controls
            .iter()
            .map(|c| {
                weights
                    .iter()
                    .zip(times)
                    .zip(&muscles[c.muscle].excitation)
                    .map(|((w, &t), u)| w * (u - c.target(t)).powi(2))
                    .sum::<f64>()
            })
            .sum::<f64>()
}

/// The actuators' effort Σ_k w_k ∫ u_k² dt by the quadrature `weights`.
pub(crate) fn actuator_effort(
    actuators: &[crate::ocp::problem::Actuator],
    solutions: &[ActuatorSolution],
    weights: &[f64],
) -> f64 {
    actuators
        .iter()
        .zip(solutions)
        .map(|(a, s)| {
            a.weight
                * weights
                    .iter()
                    .zip(&s.control)
                    .map(|(w, u)| w * u * u)
                    .sum::<f64>()
        })
        .sum()
}
