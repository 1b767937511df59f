//! The muscle-redundancy problem of `musco solve` with nonlinear muscle dynamics, as a
//! [`ContinuousModel`] for sequential convex programming: the joint angle θ(t) is prescribed
//! (an [`crate::ocp::Problem`]'s kinematics), the muscles must produce the required moment.
//!
//! * States, per muscle: its activation states (eq. 3.6 Winters–Stark, De Groote et al. 2016,
//!   first order) and, with an elastic tendon, the normalised tendon force f̃_T.
//! * Controls, per muscle: the excitation u and, with an elastic tendon, the tendon-force rate
//!   ḟ_T (weight 0, free at Hermite–Simpson midpoints, as Moco's derivative variables); the
//!   reserve control a_r if the problem has one (weight w_r).
//! * Path equalities at every collocation point: the moment balance
//!   `(Σ_i r_i(θ)·F_i + R·a_r + τ_passive − M_required)/M_scale = 0` (fig. 3.11) with
//!   `F_i = F_mus(q_i, l_MT, v_MT)` (rigid tendon, eq. 3.5) or `F_max·f̃_T` (elastic), and each
//!   elastic muscle's implicit tendon equilibrium (De Groote et al. 2016,
//!   [`HillTypeMuscle::tendon_equilibrium`]).
//!
//! The excitation is free at Hermite–Simpson midpoints, as in the convex transcription
//! (`docs/transcription.md`), so a convex problem posed here is the convex program itself.

use std::time::Instant;

use crate::error::{Error, Result};
use crate::muscle::{
    ActivationDynamics, ActiveStateRelation, FirstOrderActivation, HillTypeMuscle,
    PassiveArrangement, TendonCompliance, WintersStark,
};
use crate::ocp::backend::scp::{solve_observed as scp_solve, ScpIteration, ScpResult, ScpSettings};
use crate::ocp::model::muscle_block::{
    lay_out, muscle_switching_methods, Indices, Modes, MuscleBlock, MusclePoint,
    TENDON_FORCE_BOUNDS, TENDON_FORCE_RATE_BOUND,
};
use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::kinematics::AngleSample;
use crate::ocp::problem::{linear_stages, Boundary, InitialGuess, PrescribedMotion, Problem};
use crate::ocp::transcription::collocation::Transcription;
use crate::ocp::transcription::Scheme;
use crate::ocp::{MuscleSolution, Solution, SolveStatus};

/// The prescribed-motion muscle-redundancy problem as a continuous model.
#[derive(Debug, Clone)]
pub struct PrescribedModel<'a> {
    problem: &'a Problem,
    motion: &'a PrescribedMotion,
    /// Divisor of the moment-balance row \[N·m\]: the largest |M_required| on the mesh (≥ 1).
    pub moment_scale: f64,
    layout: Vec<MuscleBlock>,
    reserve: Option<usize>,
    states: usize,
    controls: usize,
    pattern: Vec<JacobianEntry>,
}

/// The kinematics of one muscle at one time.
struct MuscleKinematics {
    length: f64,
    velocity: f64,
    moment_arm: f64,
}

impl<'a> PrescribedModel<'a> {
    /// Builds the model of a validated problem.
    pub fn new(problem: &'a Problem) -> Result<Self> {
        problem.validate()?;
        for (i, muscle) in problem.muscles.iter().enumerate() {
            if muscle.model.tendon == TendonCompliance::Elastic
                && muscle.model.passive_arrangement == PassiveArrangement::AcrossUnit
            {
                return Err(Error::invalid(
                    format!("muscles[{i}].model.passive_arrangement"),
                    "an elastic tendon needs the passive element parallel to the fibre \
                     (parallel-to-fiber), as in the implicit formulation of De Groote et al. \
                     (2016)",
                ));
            }
        }
        // Path row 0 is the moment balance; l_MT and v_MT are known functions of time.
        let first = Indices {
            state: 0,
            control: 0,
            path: 1,
        };
        let (layout, next) = lay_out(&problem.muscles, first, &[]);
        let reserve = problem.reserve.map(|_| next.control);
        let controls = next.control + usize::from(reserve.is_some());
        let motion = problem.prescribed()?;
        let duration = problem.final_time - problem.initial_time;
        let points = 2 * problem.intervals + 1;
        let moment_scale = (0..points)
            .map(|j| {
                let t = problem.initial_time + duration * j as f64 / (points - 1) as f64;
                motion
                    .required_moment_at(t, &motion.trajectory.sample(t))
                    .abs()
            })
            .fold(1.0, f64::max);
        let mut model = Self {
            problem,
            motion,
            moment_scale,
            layout,
            reserve,
            states: next.state,
            controls,
            pattern: Vec::new(),
        };
        model.pattern = model.build_pattern();
        Ok(model)
    }

    fn build_pattern(&self) -> Vec<JacobianEntry> {
        let nx = self.states;
        let entry = |row: usize, column: usize| JacobianEntry { row, column };
        let mut pattern = Vec::new();
        for l in &self.layout {
            l.pattern(&mut pattern);
        }
        for l in &self.layout {
            pattern.push(entry(nx, l.force_column()));
        }
        if let Some(r) = self.reserve {
            pattern.push(entry(nx, nx + r));
        }
        pattern
    }

    /// Absolute time of model time t (the transcription starts at 0).
    fn absolute_time(&self, t: f64) -> f64 {
        self.problem.initial_time + t
    }

    fn kinematics(&self, t: f64) -> AngleSample {
        self.motion.trajectory.sample(self.absolute_time(t))
    }

    fn muscle_kinematics(&self, i: usize, sample: &AngleSample) -> MuscleKinematics {
        let path = &self.problem.muscles[i].path;
        MuscleKinematics {
            length: path.length(sample.angle),
            velocity: path.lengthening_velocity(sample.angle, sample.velocity),
            moment_arm: path.moment_arm(sample.angle),
        }
    }

    /// Moment the reserve's control bounds allow: a hundred times the moment scale.
    fn reserve_bound(&self) -> f64 {
        self.problem
            .reserve
            .map_or(0.0, |r| 100.0 * self.moment_scale / r.optimal_moment)
    }

    /// Evaluates the model on the Winters–Stark branches `modes` gives (held, or the states'
    /// own); [`muscle_switching_methods`] calls it.
    fn evaluate_on_branches(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        mut modes: Modes,
        out: &mut PointEvaluation,
    ) -> Result<()> {
        let sample = self.kinematics(t);
        let absolute = self.absolute_time(t);
        let mut jacobian = Vec::with_capacity(self.pattern.len());
        let mut moment_partials = Vec::with_capacity(self.layout.len() + 1);
        let mut moment = self
            .motion
            .passive_joint_torque(sample.angle, sample.velocity)
            - self.motion.required_moment_at(absolute, &sample);
        for (i, (muscle, l)) in self.problem.muscles.iter().zip(&self.layout).enumerate() {
            let k = self.muscle_kinematics(i, &sample);
            let (activation, activation_slope) = l.activation(muscle, x);
            let point = MusclePoint {
                x,
                u,
                activation: (activation, activation_slope),
                length: k.length,
                velocity: k.velocity,
                path_partials: &[],
            };
            let locate = |e: Error| match e {
                Error::NoSolution(message) => Error::NoSolution(format!(
                    "muscle `{}` at t = {absolute} s: {message}",
                    muscle.name
                )),
                other => other,
            };
            l.evaluate(muscle, &point, &mut modes, out, &mut jacobian)
                .map_err(locate)?;
            match l.tendon_state {
                Some(s) => {
                    let f_max = muscle.model.max_isometric_force;
                    moment += k.moment_arm * f_max * x[s];
                    moment_partials.push(k.moment_arm * f_max);
                }
                None => {
                    let f = muscle
                        .model
                        .rigid_tendon_force(activation, k.length, k.velocity)
                        .map_err(locate)?;
                    moment += k.moment_arm * f.force;
                    moment_partials.push(k.moment_arm * f.d_activation * activation_slope);
                }
            }
        }
        if let (Some(r), Some(reserve)) = (self.reserve, self.problem.reserve) {
            moment += reserve.optimal_moment * u[r];
            moment_partials.push(reserve.optimal_moment);
        }
        out.path[0] = moment / self.moment_scale;
        jacobian.extend(moment_partials.iter().map(|d| d / self.moment_scale));
        out.jacobian.copy_from_slice(&jacobian);
        Ok(())
    }
}

impl ContinuousModel for PrescribedModel<'_> {
    fn state_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.states);
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.state_labels(muscle, &mut names);
        }
        names
    }

    fn control_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.controls);
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.control_labels(muscle, &mut names);
        }
        if self.reserve.is_some() {
            names.push("/forceset/reserve".into());
        }
        names
    }

    fn path_count(&self) -> usize {
        1 + self
            .layout
            .iter()
            .filter(|l| l.tendon_path.is_some())
            .count()
    }

    fn state_info(&self) -> Vec<VariableInfo> {
        let initial = match self.problem.boundary {
            Boundary::Fixed { activation } => Some(activation),
            Boundary::Free | Boundary::Periodic => None,
        };
        let mut info = Vec::with_capacity(self.states);
        for l in &self.layout {
            l.state_info(initial, None, &mut info);
        }
        info
    }

    fn control_info(&self) -> Vec<VariableInfo> {
        let mut info = Vec::with_capacity(self.controls);
        // The tendon starts at rest, ḟ_T(0) = 0: Moco's initial velocity equilibrium where
        // the joint starts at rest. A free initial rate lets the optimum hide an arbitrarily
        // fast tendon transient at t = 0 (the rate runs to its bounds).
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.control_info(muscle, TENDON_FORCE_RATE_BOUND, Some(0.0), &mut info);
        }
        if self.reserve.is_some() {
            let bound = self.reserve_bound();
            info.push(VariableInfo::bounded(-bound, bound));
        }
        info
    }

    fn control_weights(&self) -> Vec<f64> {
        let mut weights = Vec::with_capacity(self.controls);
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.control_weights(muscle, &mut weights);
        }
        if let Some(reserve) = self.problem.reserve {
            weights.push(reserve.weight);
        }
        weights
    }

    fn interpolated_controls(&self) -> Vec<bool> {
        // Free midpoint excitations, as in the convex Hermite–Simpson transcription.
        vec![false; self.controls]
    }

    fn control_scales(&self) -> Vec<f64> {
        let mut scales = Vec::with_capacity(self.controls);
        for l in &self.layout {
            l.control_scales(&mut scales);
        }
        if let Some(reserve) = self.problem.reserve {
            scales.push(self.moment_scale / reserve.optimal_moment);
        }
        scales
    }

    fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
        self.pattern.clone()
    }

    muscle_switching_methods!(problem.muscles);
}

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
    // A periodic movement repeats its activation (and tendon) states: x(T) = x(0).
    if problem.boundary == Boundary::Periodic {
        transcription.with_periodic_states((0..model.states).collect())
    } else {
        Ok(transcription)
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
            let k = model.muscle_kinematics(i, &model.kinematics(t));
            let activation = muscle
                .activation
                .activation(&muscle.activation.steady_state(0.5));
            z[transcription.state_index(j, s)] =
                equilibrium_force(&muscle.model, activation, k.length).map_err(|e| {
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
    if let (Some(r), Some(reserve)) = (model.reserve, model.problem.reserve) {
        for j in 0..points {
            z[t.control_index(j, r)] = solution.reserve_moment[j] / reserve.optimal_moment;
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
    let samples: Vec<AngleSample> = model_times.iter().map(|&s| model.kinematics(s)).collect();
    let required_moment: Vec<f64> = samples
        .iter()
        .zip(&times)
        .map(|(k, &time)| model.motion.required_moment_at(time, k))
        .collect();
    let passive_torque: Vec<f64> = samples
        .iter()
        .map(|k| model.motion.passive_joint_torque(k.angle, k.velocity))
        .collect();
    let reserve_moment: Vec<f64> = match (model.reserve, problem.reserve) {
        (Some(r), Some(reserve)) => (0..points)
            .map(|j| reserve.optimal_moment * z[t.control_index(j, r)])
            .collect(),
        _ => vec![0.0; points],
    };
    let h = t.interval();
    let weights = t.quadrature_weights();
    let mut produced_moment = passive_torque.clone();
    let mut muscles = Vec::with_capacity(problem.muscles.len());
    let mut max_defect: f64 = 0.0;
    let mut max_bound_violation: f64 = 0.0;
    let mut objective = 0.0;
    for (i, (muscle, l)) in problem.muscles.iter().zip(&model.layout).enumerate() {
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
            max_defect = max_defect.max(problem.scheme.max_defect(h, x, |_, j| f[j]));
        }
        if !tendon_force.is_empty() {
            max_defect = max_defect.max(
                problem
                    .scheme
                    .max_defect(h, &tendon_force, |_, j| tendon_rate[j]),
            );
        }
        let mut solution = MuscleSolution {
            name: muscle.name.clone(),
            state_names: muscle.state_names.clone(),
            excitation,
            states,
            fiber_length: Vec::with_capacity(points),
            fiber_velocity: Vec::with_capacity(points),
            force: Vec::with_capacity(points),
            moment_arm: Vec::with_capacity(points),
            normalized_tendon_force: tendon_force,
            tendon_force_rate: tendon_rate,
        };
        for (j, sample) in samples.iter().enumerate() {
            let k = model.muscle_kinematics(i, sample);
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
            solution.moment_arm.push(k.moment_arm);
            produced_moment[j] += k.moment_arm * force;
        }
        let [lower, upper] = muscle.excitation_bounds;
        let u = solution
            .excitation
            .iter()
            .map(|&u| (lower - u).max(u - upper));
        let bounded = solution.states.iter().flatten().map(|&v| (-v).max(v - 1.0));
        max_bound_violation = u.chain(bounded).fold(max_bound_violation, f64::max);
        objective += muscle.weight
            * weights
                .iter()
                .zip(&solution.excitation)
                .map(|(w, u)| w * u * u)
                .sum::<f64>();
        muscles.push(solution);
    }
    if let Some(reserve) = problem.reserve {
        objective += reserve.weight
            * weights
                .iter()
                .zip(&reserve_moment)
                .map(|(w, m)| w * (m / reserve.optimal_moment).powi(2))
                .sum::<f64>();
    }
    let max_moment_error = (0..points)
        .map(|j| (produced_moment[j] + reserve_moment[j] - required_moment[j]).abs())
        .fold(0.0, f64::max);
    let iterations = result
        .history
        .iter()
        .map(|i: &ScpIteration| i.qp_iterations)
        .sum();
    Solution {
        name: problem.name.clone(),
        status: result.status,
        scheme: problem.scheme,
        intervals: problem.intervals,
        excitation_times: times.clone(),
        times,
        angle: samples.iter().map(|k| k.angle).collect(),
        angular_velocity: samples.iter().map(|k| k.velocity).collect(),
        required_moment,
        produced_moment,
        passive_torque,
        reserve_moment,
        muscles,
        objective,
        solver_objective: result.objective,
        iterations,
        solve_time,
        assembly_time,
        primal_residual: result.infeasibility,
        dual_residual: result.kkt_residual,
        max_defect,
        max_moment_error,
        max_bound_violation,
        size: (t.variable_count(), t.constraint_count()),
        diagnosis: None,
        warnings: Vec::new(),
        scp_iterations: Some(result.history.len()),
        kkt_residual: Some(result.kkt_residual),
    }
}
