//! Predictive models: one skeletal degree of freedom driven by Hill-type muscles, with the
//! skeleton's motion unknown.
//!
//! * [`Skeleton::Slider`]: a point mass m on a line, `m·ẍ = m·g_x + Σ_i d_i·F_i`, where the
//!   muscle i pulls along −d_i (its length is `l_MT = offset_i + d_i·x`).
//! * [`Skeleton::Hinge`]: a segment with inertia I about the joint,
//!   `I·θ̈ = Σ_i r_i·F_i − m·g·d·cos θ − k·θ̇` (fig. 3.11: joint moment from moment arms), with
//!   constant moment arms r_i (`l_MT = l_ref,i − r_i·(θ − θ_ref,i)`).
//!
//! States `[q, q̇, per muscle: activation states…, (normalised tendon force)]`, controls
//! `[per muscle: excitation, (tendon-force rate)]`; an elastic tendon adds the implicit
//! equilibrium residual of De Groote et al. (2016) as a path constraint
//! (`HillTypeMuscle::tendon_equilibrium`). Every Jacobian entry is exact.

use crate::error::{require_positive, Error, Result};
use crate::muscle::MusclePath;
use crate::ocp::model::muscle_block::{
    lay_out, muscle_switching_methods, Indices, Modes, MuscleBlock, MusclePoint, PathPartial,
    TENDON_FORCE_RATE_BOUND,
};
use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::problem::skeleton::{Bounds, Skeleton};
use crate::ocp::problem::Muscle;

/// A one-degree-of-freedom predictive model.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveModel {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// The muscles.
    pub muscles: Vec<Muscle>,
    /// Bounds of the tendon-force rate control (Moco: ±1000 /s).
    pub tendon_force_rate_bound: f64,
    /// Each muscle's path about the skeleton's coordinate.
    pub(crate) joint_paths: Vec<MusclePath>,
    layout: Vec<MuscleBlock>,
    states: usize,
    paths: usize,
    pattern: Vec<JacobianEntry>,
}

/// The columns of `[x; u]` a muscle's length and velocity depend on: q and q̇.
const PATH_COLUMNS: &[usize] = &[0, 1];

impl PredictiveModel {
    /// The muscles' variable blocks, in the order of [`PredictiveModel::muscles`].
    pub(crate) fn blocks(&self) -> &[MuscleBlock] {
        &self.layout
    }

    /// Builds and validates the model.
    pub fn new(skeleton: Skeleton, muscles: Vec<Muscle>) -> Result<Self> {
        skeleton.validate()?;
        if muscles.is_empty() {
            return Err(Error::invalid(
                "muscles",
                "a predictive problem needs at least one muscle",
            ));
        }
        for (i, muscle) in muscles.iter().enumerate() {
            let prefix = format!("muscles[{i}]");
            muscle.model.validate(&format!("{prefix}.model"))?;
            muscle
                .activation
                .validate(&format!("{prefix}.activation"))?;
            require_positive(&format!("{prefix}.weight"), muscle.weight)?;
        }
        // The states q, q̇ come first.
        let first = Indices {
            state: 2,
            control: 0,
            path: 0,
        };
        let (layout, next) = lay_out(&muscles, first, PATH_COLUMNS);
        let joint_paths = muscles
            .iter()
            .map(|m| m.joint_path().cloned())
            .collect::<Result<Vec<_>>>()?;
        let mut model = Self {
            skeleton,
            muscles,
            joint_paths,
            tendon_force_rate_bound: TENDON_FORCE_RATE_BOUND,
            layout,
            states: next.state,
            paths: next.path,
            pattern: Vec::new(),
        };
        model.pattern = model.build_pattern();
        Ok(model)
    }

    fn build_pattern(&self) -> Vec<JacobianEntry> {
        let entry = |row: usize, column: usize| JacobianEntry { row, column };
        let mut pattern = vec![entry(0, 1), entry(1, 0), entry(1, 1)];
        for l in &self.layout {
            // Acceleration depends on the muscle force: activation (rigid) or tendon force.
            pattern.push(entry(1, l.force_column()));
            l.pattern(&mut pattern);
        }
        pattern
    }

    fn coordinate_bounds(&self) -> (Bounds, Bounds) {
        match self.skeleton {
            Skeleton::Slider {
                position, velocity, ..
            } => (position, velocity),
            Skeleton::Hinge {
                angle,
                angular_velocity,
                ..
            } => (angle, angular_velocity),
        }
    }
}

impl ContinuousModel for PredictiveModel {
    fn state_names(&self) -> Vec<String> {
        let (q, v) = match self.skeleton {
            Skeleton::Slider { .. } => (
                "/jointset/slider/position/value",
                "/jointset/slider/position/speed",
            ),
            Skeleton::Hinge { .. } => {
                ("/jointset/hinge/angle/value", "/jointset/hinge/angle/speed")
            }
        };
        let mut names = vec![q.to_string(), v.to_string()];
        for (muscle, l) in self.muscles.iter().zip(&self.layout) {
            l.state_labels(muscle, &mut names);
        }
        names
    }

    fn control_names(&self) -> Vec<String> {
        let mut names = Vec::new();
        for (muscle, l) in self.muscles.iter().zip(&self.layout) {
            l.control_labels(muscle, &mut names);
        }
        names
    }

    fn path_count(&self) -> usize {
        self.paths
    }

    fn state_info(&self) -> Vec<VariableInfo> {
        let (q, v) = self.coordinate_bounds();
        let mut info = vec![variable_info(&q), variable_info(&v)];
        for (muscle, l) in self.muscles.iter().zip(&self.layout) {
            l.state_info(
                muscle,
                muscle.initial_activation,
                muscle.initial_tendon_force,
                &mut info,
            );
        }
        info
    }

    fn control_info(&self) -> Vec<VariableInfo> {
        let mut info = Vec::new();
        // ḟ_T is free at t = 0 (the problem may fix f̃_T there instead).
        for (muscle, l) in self.muscles.iter().zip(&self.layout) {
            l.control_info(muscle, self.tendon_force_rate_bound, None, &mut info);
        }
        info
    }

    fn control_weights(&self) -> Vec<f64> {
        let mut weights = Vec::new();
        for (muscle, l) in self.muscles.iter().zip(&self.layout) {
            l.control_weights(muscle, &mut weights);
        }
        weights
    }

    fn interpolated_controls(&self) -> Vec<bool> {
        let mut tied = Vec::new();
        for l in &self.layout {
            tied.push(true);
            if l.tendon_rate.is_some() {
                tied.push(false);
            }
        }
        tied
    }

    fn control_scales(&self) -> Vec<f64> {
        let mut scales = Vec::new();
        for l in &self.layout {
            l.control_scales(&mut scales);
        }
        scales
    }

    fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
        self.pattern.clone()
    }

    /// Each muscle's own variables with q and q̇ (every muscle's force and tendon equilibrium
    /// depend on l_MT(q) and v_MT(q, q̇)), and q with q̇ (the skeleton's passive force): all
    /// pairs among those, none between two muscles' own variables.
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        let mut pairs = vec![(0, 0), (0, 1), (1, 1)];
        for l in &self.layout {
            l.hessian_pattern(&mut pairs);
        }
        pairs.sort_unstable();
        pairs.dedup();
        pairs
    }

    /// Where q is the last activation state itself (`MuscleBlock::has_closed_form_hessian`):
    /// the curvature of the muscles' own rows
    /// (`MuscleBlock::lagrangian_hessian`), of the rigid-tendon forces in the acceleration
    /// ([`crate::muscle::HillTypeMuscle::rigid_tendon_force_hessian`], in (q, l_MT, v_MT) with
    /// l_MT = l(q) and v_MT = (dl/dq)·q̇ affine for constant moment arms) and of the hinge's
    /// gravity moment.
    fn has_closed_form_hessian(&self) -> bool {
        self.muscles
            .iter()
            .all(MuscleBlock::has_closed_form_hessian)
    }

    fn lagrangian_hessian(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        dynamics_weights: &[f64],
        path_weights: &[f64],
        out: &mut Vec<(usize, usize, f64)>,
    ) -> Result<()> {
        let (q, v) = (x[0], x[1]);
        let inertia = match self.skeleton {
            Skeleton::Slider { mass, .. } => mass,
            Skeleton::Hinge { inertia, .. } => inertia,
        };
        // q̈ = Q/I: the rows' weight on Q.
        let acceleration = dynamics_weights[1] / inertia;
        out.push((
            0,
            0,
            acceleration * self.skeleton.passive_generalized_force_curvature(q),
        ));
        for ((muscle, path), l) in self.muscles.iter().zip(&self.joint_paths).zip(&self.layout) {
            let (length, slope) = (path.length(q), -path.moment_arm(q));
            let velocity = slope * v;
            let point = MusclePoint {
                x,
                u,
                activation: l.activation(muscle, x),
                length,
                velocity,
                path_partials: &joint_path_partials(slope),
            };
            l.lagrangian_hessian(muscle, &point, dynamics_weights, path_weights, out)?;
            // Q_i = −(dl/dq)·F_mus(a, l(q), (dl/dq)·q̇) for a rigid tendon (F_max·f̃_T, linear,
            // for an elastic one).
            if l.tendon_state.is_none() && acceleration != 0.0 {
                let h = muscle.model.rigid_tendon_force_hessian(
                    point.activation.0,
                    length,
                    velocity,
                )?;
                let columns = [(l.activation.last_state(), 1.0), (0, slope), (1, slope)];
                for (i, row) in h.iter().enumerate() {
                    for (k, &value) in row.iter().enumerate() {
                        let ((a, da), (b, db)) = (columns[i], columns[k]);
                        if a <= b && value != 0.0 {
                            out.push((a, b, -slope * acceleration * value * da * db));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    muscle_switching_methods!(muscles);
}

impl PredictiveModel {
    /// Evaluates the model on the Winters–Stark branches `modes` gives (held, or the states'
    /// own); [`muscle_switching_methods`] calls it.
    fn evaluate_on_branches(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        mut modes: Modes,
        out: &mut PointEvaluation,
    ) -> Result<()> {
        let (q, v) = (x[0], x[1]);
        // Generalised force Q = Σ_i (dl_i/dq)·(−F_i) and its partials, built up per muscle.
        let inertia = match self.skeleton {
            Skeleton::Slider { mass, .. } => mass,
            Skeleton::Hinge { inertia, .. } => inertia,
        };
        let (mut generalized, mut d_q, mut d_v) = self.skeleton.passive_generalized_force(q, v);
        let mut jacobian = Vec::with_capacity(self.pattern.len());
        jacobian.extend([1.0, 0.0, 0.0]); // placeholders for (0,1), (1,0), (1,1)
        out.dynamics[0] = v;
        for ((muscle, path), l) in self.muscles.iter().zip(&self.joint_paths).zip(&self.layout) {
            // Constant moment arms (validated): l_MT(q) and dl_MT/dq = −r.
            let (length, slope) = (path.length(q), -path.moment_arm(q));
            let velocity = slope * v;
            let (activation, activation_slope) = l.activation(muscle, x);
            // The muscle pulls against its own lengthening: Q_i = −(dl/dq)·F_i.
            match l.tendon_state {
                None => {
                    let f = muscle
                        .model
                        .rigid_tendon_force(activation, length, velocity)?;
                    generalized -= slope * f.force;
                    d_q -= slope * slope * f.d_muscle_tendon_length;
                    d_v -= slope * slope * f.d_muscle_tendon_velocity;
                    jacobian.push(-slope * f.d_activation * activation_slope / inertia);
                }
                Some(s) => {
                    let f_max = muscle.model.max_isometric_force;
                    generalized -= slope * f_max * x[s];
                    jacobian.push(-slope * f_max / inertia);
                }
            }
            // Activation dynamics, d f̃_T/dt = ḟ_T, the tendon equilibrium and their Jacobian
            // through the path's partials (`joint_path_partials`).
            let point = MusclePoint {
                x,
                u,
                activation: (activation, activation_slope),
                length,
                velocity,
                path_partials: &joint_path_partials(slope),
            };
            l.evaluate(muscle, &point, &mut modes, out, &mut jacobian)?;
        }
        out.dynamics[1] = generalized / inertia;
        jacobian[1] = d_q / inertia;
        jacobian[2] = d_v / inertia;
        out.jacobian.copy_from_slice(&jacobian);
        Ok(())
    }
}

/// ∂l_MT/∂q = dl/dq and ∂v_MT/∂q̇ = dl/dq for a constant moment arm (so ∂v_MT/∂q = 0), in
/// the order of [`PATH_COLUMNS`].
fn joint_path_partials(slope: f64) -> [PathPartial; 2] {
    [
        PathPartial {
            length: Some(slope),
            velocity: None,
        },
        PathPartial {
            length: None,
            velocity: Some(slope),
        },
    ]
}

/// The bounds and boundary values of a skeleton variable as the transcription takes them.
fn variable_info(bounds: &Bounds) -> VariableInfo {
    VariableInfo {
        lower: bounds.lower,
        upper: bounds.upper,
        initial: bounds.initial,
        final_value: bounds.final_value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form Lagrangian Hessian equals the central difference of the exact gradient
    /// on every pair of the point's variables, on the slider with a rigid and an elastic tendon
    /// and the hinge with three rigid-tendon muscles (gravity moment, moment arms of both
    /// signs) with De Groote and with Winters–Stark activation, at a point inside the
    /// coordinate's bounds.
    #[test]
    fn the_closed_form_hessian_matches_differences_of_the_exact_gradient() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        for file in [
            "hanging-mass.toml",
            "hanging-mass-compliant.toml",
            "elbow-point-to-point.toml",
            "elbow-point-to-point-winters-stark.toml",
        ] {
            let problem = crate::ocp::problem::load(&dir.join(file)).unwrap();
            let crate::ocp::problem::Motion::Skeleton { skeleton, .. } = problem.motion else {
                panic!("{file} has no skeleton");
            };
            let model = PredictiveModel::new(skeleton, problem.muscles.clone()).unwrap();
            let infos: Vec<VariableInfo> = model
                .state_info()
                .into_iter()
                .chain(model.control_info())
                .collect();
            let w: Vec<f64> = infos
                .iter()
                .enumerate()
                .map(|(k, info)| {
                    let fraction = 0.2 + 0.6 * ((k * 7919) % 13) as f64 / 13.0;
                    if k < 2 {
                        info.lower + fraction * (info.upper - info.lower)
                    } else {
                        fraction
                    }
                })
                .collect();
            crate::ocp::model::assert_hessian_matches_differences(&model, 0.1, &w, file);
        }
    }
}
