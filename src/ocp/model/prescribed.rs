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
//!   [`crate::muscle::HillTypeMuscle::tendon_equilibrium`]).
//!
//! The excitation is free at Hermite–Simpson midpoints, as in the convex transcription
//! (`docs/transcription.md`), so a convex problem posed here is the convex program itself.

use crate::error::{Error, Result};
use crate::muscle::{PassiveArrangement, TendonCompliance};
use crate::ocp::model::muscle_block::{
    lay_out, muscle_switching_methods, Indices, Modes, MuscleBlock, MusclePoint,
    TENDON_FORCE_RATE_BOUND,
};
use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::problem::kinematics::AngleSample;
use crate::ocp::problem::{Boundary, PrescribedMotion, Problem};

/// The prescribed-motion muscle-redundancy problem as a continuous model.
#[derive(Debug, Clone)]
pub struct PrescribedModel<'a> {
    pub(crate) problem: &'a Problem,
    pub(crate) motion: &'a PrescribedMotion,
    /// Divisor of the moment-balance row \[N·m\]: the largest |M_required| on the mesh (≥ 1).
    pub moment_scale: f64,
    pub(crate) layout: Vec<MuscleBlock>,
    pub(crate) reserve: Option<usize>,
    pub(crate) states: usize,
    controls: usize,
    pattern: Vec<JacobianEntry>,
}

/// The kinematics of one muscle at one time.
pub(crate) struct MuscleKinematics {
    /// l_MT \[m\].
    pub length: f64,
    /// dl_MT/dt \[m/s\].
    pub velocity: f64,
    /// r \[m\].
    pub moment_arm: f64,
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
    pub(crate) fn absolute_time(&self, t: f64) -> f64 {
        self.problem.initial_time + t
    }

    pub(crate) fn kinematics(&self, t: f64) -> AngleSample {
        self.motion.trajectory.sample(self.absolute_time(t))
    }

    pub(crate) fn muscle_kinematics(&self, i: usize, sample: &AngleSample) -> MuscleKinematics {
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
