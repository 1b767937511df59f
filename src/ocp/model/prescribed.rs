//! The muscle-redundancy problem of `musco solve` with nonlinear muscle dynamics, as a
//! [`ContinuousModel`] for sequential convex programming: the coordinates q(t) are prescribed
//! (an [`crate::ocp::Problem`]'s kinematics: one joint, or an OpenSim model's), the muscles
//! must produce the required generalized forces.
//!
//! * States, per muscle: its activation states (eq. 3.6 Winters–Stark, De Groote et al. 2016,
//!   first order) and, with an elastic tendon, the normalised tendon force f̃_T.
//! * Controls, per muscle: the excitation u and, with an elastic tendon, the tendon-force rate
//!   ḟ_T (weight 0, free at Hermite–Simpson midpoints, as Moco's derivative variables).
//! * Controls of the coordinate actuators (the reserve of a joint, an OpenSim model's
//!   residuals and reserves), weights w_k.
//! * Path equalities at every collocation point: the balance of every coordinate c,
//!   `(Σ_i r_ic(q)·F_i + Σ_k F_opt,k·u_k + τ_passive,c − τ_c)/τ_scale,c = 0` (fig. 3.11) with
//!   `F_i = F_mus(q_i, l_MT, v_MT)` (rigid tendon, eq. 3.5) or `F_max·f̃_T` (elastic), and each
//!   elastic muscle's implicit tendon equilibrium (De Groote et al. 2016,
//!   [`crate::muscle::HillTypeMuscle::tendon_equilibrium`]).
//!
//! The excitation is free at Hermite–Simpson midpoints, as in the convex transcription
//! (`docs/transcription.md`), so a convex problem posed here is the convex program itself.

use std::borrow::Cow;

use crate::error::{Error, Result};
use crate::muscle::{PassiveArrangement, RigidTendonPoint, TendonCompliance};
use crate::ocp::model::muscle_block::{
    lay_out, muscle_switching_methods, Indices, Modes, MuscleBlock, MusclePoint,
    TENDON_FORCE_RATE_BOUND,
};
use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::problem::{Actuator, Boundary, PrescribedPoint, Problem, TrackedControl};

/// The prescribed-motion muscle-redundancy problem as a continuous model.
#[derive(Debug, Clone)]
pub struct PrescribedModel<'a> {
    pub(crate) problem: &'a Problem,
    /// Divisor of each coordinate's balance row \[N·m or N\]: the largest |required force| on
    /// the mesh (≥ 1).
    pub moment_scales: Vec<f64>,
    pub(crate) layout: Vec<MuscleBlock>,
    /// The coordinate actuators, whose controls follow the muscles'.
    pub(crate) actuators: Vec<Actuator>,
    /// The control index of the first actuator.
    pub(crate) first_actuator: usize,
    /// The control index of the first tracking deviation d_k = u_k − s_k·r_k(t), one per
    /// tracked excitation (after the actuators), whose weight carries the tracking goal.
    pub(crate) first_deviation: usize,
    /// The path row of the first tracking row u_k − d_k − s_k·r_k(t) = 0.
    first_tracking_row: usize,
    pub(crate) states: usize,
    controls: usize,
    pattern: Vec<JacobianEntry>,
    /// The prescribed kinematics at the collocation points of the problem's own mesh.
    mesh: MeshKinematics,
}

/// The prescribed kinematics at the collocation points, computed once: they do not depend
/// on the iterate, and an optimiser evaluates the model at the same points hundreds of times
/// (the Hessian, the line search, the finite-difference Hessian of a curvilinear active state
/// many times per iteration). Other times (a forward
/// simulation's Runge–Kutta stages) are computed when asked for.
#[derive(Debug, Clone, Default)]
struct MeshKinematics {
    /// Model times (from 0), exactly as the transcription computes them.
    times: Vec<f64>,
    points: Vec<PrescribedPoint>,
    /// Per point, per muscle: the rigid-tendon unit (`None` for an elastic tendon, or where
    /// the length is out of the fibre's reach, which evaluating reports).
    rigid: Vec<Vec<Option<RigidTendonPoint>>>,
}

impl MeshKinematics {
    /// The index of the collocation point at model time `t`, if `t` is one.
    fn point(&self, t: f64) -> Option<usize> {
        let last = self.times.len().checked_sub(1)?;
        let duration = self.times[last];
        let j = (t / duration * last as f64).round();
        let j = (j >= 0.0 && j <= last as f64).then_some(j as usize)?;
        (self.times[j] == t).then_some(j)
    }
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
        // Path rows 0..C are the coordinates' balances; l_MT and v_MT are known functions of
        // time.
        let coordinates = problem.coordinate_infos().len();
        let first = Indices {
            state: 0,
            control: 0,
            path: coordinates,
        };
        let (layout, next) = lay_out(&problem.muscles, first, &[]);
        let actuators = problem.actuators();
        let tracked = problem.tracking.as_ref().map_or(0, |t| t.controls.len());
        let first_deviation = next.control + actuators.len();
        let controls = first_deviation + tracked;
        let duration = problem.final_time - problem.initial_time;
        let points = 2 * problem.intervals + 1;
        let mut moment_scales = vec![1.0_f64; coordinates];
        let mut point = PrescribedPoint::default();
        for j in 0..points {
            let t = problem.initial_time + duration * j as f64 / (points - 1) as f64;
            problem.prescribed_point_into(t, &mut point)?;
            for (scale, c) in moment_scales.iter_mut().zip(&point.coordinates) {
                *scale = scale.max(c.required.abs());
            }
        }
        let mut model = Self {
            problem,
            moment_scales,
            layout,
            actuators,
            first_actuator: next.control,
            first_deviation,
            first_tracking_row: next.path,
            states: next.state,
            controls,
            pattern: Vec::new(),
            mesh: MeshKinematics::default(),
        };
        model.pattern = model.build_pattern(&point);
        model.mesh = model.mesh_kinematics()?;
        Ok(model)
    }

    /// The kinematics at the points of the problem's mesh ([`MeshKinematics`]).
    fn mesh_kinematics(&self) -> Result<MeshKinematics> {
        let problem = self.problem;
        let times = problem.scheme.times(
            problem.intervals,
            0.0,
            problem.final_time - problem.initial_time,
        );
        let points = times
            .iter()
            .map(|&t| self.kinematics(t))
            .collect::<Result<Vec<_>>>()?;
        let rigid = points
            .iter()
            .map(|point| {
                problem
                    .muscles
                    .iter()
                    .zip(&self.layout)
                    .zip(&point.muscles)
                    .map(|((muscle, l), path)| match l.tendon_state {
                        Some(_) => None,
                        None => muscle
                            .model
                            .rigid_tendon_point(path.length, path.velocity)
                            .ok(),
                    })
                    .collect()
            })
            .collect();
        Ok(MeshKinematics {
            times,
            points,
            rigid,
        })
    }

    /// The pattern: the muscle blocks', then per muscle its force column in the balance of
    /// every coordinate it spans (as `point` lists them), then each actuator's control.
    fn build_pattern(&self, point: &PrescribedPoint) -> Vec<JacobianEntry> {
        let nx = self.states;
        let entry = |row: usize, column: usize| JacobianEntry { row, column };
        let mut pattern = Vec::new();
        for l in &self.layout {
            l.pattern(&mut pattern);
        }
        for (l, path) in self.layout.iter().zip(&point.muscles) {
            for &(c, _) in &path.moment_arms {
                pattern.push(entry(nx + c, l.force_column()));
            }
        }
        for (k, actuator) in self.actuators.iter().enumerate() {
            pattern.push(entry(
                nx + actuator.coordinate,
                nx + self.first_actuator + k,
            ));
        }
        for (k, control) in self.tracked().iter().enumerate() {
            let row = nx + self.first_tracking_row + k;
            pattern.push(entry(row, nx + self.layout[control.muscle].excitation));
            pattern.push(entry(row, nx + self.first_deviation + k));
        }
        pattern
    }

    /// The tracked excitations (`[tracking]`), none without a goal.
    pub(crate) fn tracked(&self) -> &[TrackedControl] {
        self.problem
            .tracking
            .as_ref()
            .map_or(&[], |t| t.controls.as_slice())
    }

    /// Absolute time of model time t (the transcription starts at 0).
    pub(crate) fn absolute_time(&self, t: f64) -> f64 {
        self.problem.initial_time + t
    }

    /// The prescribed kinematics at model time t.
    pub(crate) fn kinematics(&self, t: f64) -> Result<PrescribedPoint> {
        self.problem.prescribed_point(self.absolute_time(t))
    }

    /// The bounds of actuator k's control: its own, or a hundred times its coordinate's
    /// moment scale over its optimal force.
    fn actuator_bounds(&self, k: usize) -> [f64; 2] {
        let actuator = &self.actuators[k];
        actuator.bounds.unwrap_or_else(|| {
            let bound = 100.0 * self.moment_scales[actuator.coordinate] / actuator.optimal_force;
            [-bound, bound]
        })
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
        let mesh_point = self.mesh.point(t);
        let point = match mesh_point {
            Some(j) => Cow::Borrowed(&self.mesh.points[j]),
            None => Cow::Owned(self.kinematics(t)?),
        };
        let absolute = self.absolute_time(t);
        let mut jacobian = Vec::with_capacity(self.pattern.len());
        let mut balance: Vec<f64> = point
            .coordinates
            .iter()
            .map(|c| c.passive - c.required)
            .collect();
        let mut force_partials = Vec::with_capacity(self.pattern.len());
        for (i, ((muscle, l), path)) in self
            .problem
            .muscles
            .iter()
            .zip(&self.layout)
            .zip(&point.muscles)
            .enumerate()
        {
            let (activation, activation_slope) = l.activation(muscle, x);
            let muscle_point = MusclePoint {
                x,
                u,
                activation: (activation, activation_slope),
                length: path.length,
                velocity: path.velocity,
                path_partials: &[],
            };
            let locate = |e: Error| match e {
                Error::NoSolution(message) => Error::NoSolution(format!(
                    "muscle `{}` at t = {absolute} s: {message}",
                    muscle.name
                )),
                other => other,
            };
            l.evaluate(muscle, &muscle_point, &mut modes, out, &mut jacobian)
                .map_err(locate)?;
            // The unit's force F and ∂F/∂(its force column).
            let (force, d_force) = match l.tendon_state {
                Some(s) => {
                    let f_max = muscle.model.max_isometric_force;
                    (f_max * x[s], f_max)
                }
                None => {
                    let cached = mesh_point.and_then(|j| self.mesh.rigid[j][i]);
                    let f = match cached {
                        Some(unit) => unit.force(activation),
                        None => muscle
                            .model
                            .rigid_tendon_force(activation, path.length, path.velocity)
                            .map_err(locate)?,
                    };
                    (f.force, f.d_activation * activation_slope)
                }
            };
            for &(c, r) in &path.moment_arms {
                balance[c] += r * force;
                force_partials.push(r * d_force / self.moment_scales[c]);
            }
        }
        for (actuator, &control) in self.actuators.iter().zip(&u[self.first_actuator..]) {
            balance[actuator.coordinate] += actuator.optimal_force * control;
            force_partials.push(actuator.optimal_force / self.moment_scales[actuator.coordinate]);
        }
        for ((row, b), scale) in out.path.iter_mut().zip(&balance).zip(&self.moment_scales) {
            *row = b / scale;
        }
        jacobian.extend(force_partials);
        // Tracking rows: u_k − d_k − s_k·r_k(t) = 0, linear.
        for (k, control) in self.tracked().iter().enumerate() {
            let excitation = u[self.layout[control.muscle].excitation];
            out.path[self.first_tracking_row + k] =
                excitation - u[self.first_deviation + k] - control.target(absolute);
            jacobian.extend([1.0, -1.0]);
        }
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
        names.extend(self.actuators.iter().map(|a| a.label.clone()));
        for control in self.tracked() {
            let muscle = &self.problem.muscles[control.muscle].name;
            names.push(format!("tracking deviation of {muscle}"));
        }
        names
    }

    fn path_count(&self) -> usize {
        self.moment_scales.len()
            + self
                .layout
                .iter()
                .filter(|l| l.tendon_path.is_some())
                .count()
            + self.tracked().len()
    }

    fn state_info(&self) -> Vec<VariableInfo> {
        let initial = match self.problem.boundary {
            Boundary::Fixed { activation } => Some(activation),
            Boundary::Free | Boundary::Periodic | Boundary::ExcitationEquilibrium => None,
        };
        let mut info = Vec::with_capacity(self.states);
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.state_info(muscle, initial, None, &mut info);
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
        for k in 0..self.actuators.len() {
            let [lower, upper] = self.actuator_bounds(k);
            info.push(VariableInfo::bounded(lower, upper));
        }
        // A deviation is a difference of an excitation and a target.
        for control in self.tracked() {
            let [lower, upper] = self.problem.muscles[control.muscle].excitation_bounds;
            let bound = upper.abs().max(lower.abs()) + control.scale * control.reference_bound();
            info.push(VariableInfo::bounded(-bound, bound));
        }
        info
    }

    fn control_weights(&self) -> Vec<f64> {
        let mut weights = Vec::with_capacity(self.controls);
        for (muscle, l) in self.problem.muscles.iter().zip(&self.layout) {
            l.control_weights(muscle, &mut weights);
        }
        weights.extend(self.actuators.iter().map(|a| a.weight));
        if let Some(tracking) = &self.problem.tracking {
            weights.extend(tracking.controls.iter().map(|_| tracking.weight));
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
        scales.extend(
            self.actuators
                .iter()
                .map(|a| self.moment_scales[a.coordinate] / a.optimal_force),
        );
        scales.extend(self.tracked().iter().map(|_| 1.0));
        scales
    }

    fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
        self.pattern.clone()
    }

    /// Within each muscle only: a muscle's rows and its force (through its own activation or
    /// f̃_T, with l_MT and v_MT known functions of time) depend on its own variables alone,
    /// and the actuators' controls enter the balances linearly.
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for l in &self.layout {
            l.hessian_pattern(&mut pairs);
        }
        pairs.sort_unstable();
        pairs.dedup();
        pairs
    }

    /// Where q is the last activation state itself (`MuscleBlock::has_closed_form_hessian`:
    /// De Groote, first-order, and Winters–Stark activation with h(ψ) = ψ): a rigid
    /// tendon's force is affine in q and an elastic one's is F_max·f̃_T (the kinematics are
    /// known functions of time), so the balances, the actuators' and the tracking rows are
    /// linear in the point's variables, and the only curvature is the muscles' own rows'
    /// (`MuscleBlock::lagrangian_hessian`: De Groote's activation dynamics, each elastic
    /// tendon's equilibrium).
    fn has_closed_form_hessian(&self) -> bool {
        self.problem
            .muscles
            .iter()
            .all(MuscleBlock::has_closed_form_hessian)
    }

    fn lagrangian_hessian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        dynamics_weights: &[f64],
        path_weights: &[f64],
        out: &mut Vec<(usize, usize, f64)>,
    ) -> Result<()> {
        let kinematics = match self.mesh.point(t) {
            Some(j) => Cow::Borrowed(&self.mesh.points[j]),
            None => Cow::Owned(self.kinematics(t)?),
        };
        for ((muscle, l), path) in self
            .problem
            .muscles
            .iter()
            .zip(&self.layout)
            .zip(&kinematics.muscles)
        {
            let point = MusclePoint {
                x,
                u,
                activation: l.activation(muscle, x),
                length: path.length,
                velocity: path.velocity,
                path_partials: &[],
            };
            l.lagrangian_hessian(muscle, &point, dynamics_weights, path_weights, out)?;
        }
        Ok(())
    }

    muscle_switching_methods!(problem.muscles);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form Lagrangian Hessian equals the central difference of the exact gradient
    /// Σ μ_s∇f_s + Σ ν_p∇g_p on every pair of the point's variables — so no curvature is
    /// missing (the balances' is zero) — for De Groote, first-order and Winters–Stark
    /// activation (τ_a ≠ τ_d, away from the switch), rigid and elastic tendons.
    #[test]
    fn the_closed_form_hessian_matches_differences_of_the_exact_gradient() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        for file in [
            "elbow_de_groote_activation.toml",
            "elbow_effort_hermite_simpson.toml",
            "elbow_compliant_tendon.toml",
            "elbow_winters_stark_asymmetric.toml",
        ] {
            let mut problem = crate::ocp::problem::load(&dir.join(file)).unwrap();
            problem.intervals = 4;
            let model = PrescribedModel::new(&problem).unwrap();
            assert!(model.has_closed_form_hessian(), "{file}");
            let width = model.states + model.controls;
            let w: Vec<f64> = (0..width)
                .map(|k| 0.2 + 0.6 * ((k * 7919) % 13) as f64 / 13.0)
                .collect();
            crate::ocp::model::assert_hessian_matches_differences(
                &model,
                model.mesh.times[3],
                &w,
                file,
            );
        }
    }
}
