//! Prescribed kinematics as the transcriptions see them, whatever they come from: at a time t,
//! each coordinate's value, speed, required generalized force and passive force, and each
//! muscle's length l_MT, lengthening speed v_MT and moment arms r_ij about the coordinates it
//! spans; and the coordinate actuators (reserves, residuals) that may help. A single joint
//! (`[kinematics]`, one coordinate, fig. 3.11) and an OpenSim model
//! ([`super::model_motion::ModelMotion`], many) give the same [`PrescribedPoint`], so one
//! balance `Σ_i r_ij·F_i + τ_passive,j + Σ_k F_opt,k·u_k = τ_j` per coordinate serves both.

use crate::error::{Error, Result};
use crate::ocp::problem::{Motion, Problem};
use crate::opensim::motion::CoordinateSample;

/// A generalized-force actuator on one coordinate (OpenSim's `CoordinateActuator`): it
/// applies `optimal_force · u` with its control u.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Its label in `.sto` files (`/forceset/<name>`).
    pub label: String,
    /// The coordinate it drives (index into the problem's coordinates).
    pub coordinate: usize,
    /// F_opt \[N·m or N per unit control\].
    pub optimal_force: f64,
    /// Bounds of the control, if any.
    pub bounds: Option<[f64; 2]>,
    /// Weight of u² in the effort.
    pub weight: f64,
}

/// A coordinate of the problem, for labels and units.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateInfo {
    /// OpenSim's path, `/jointset/<joint>/<coordinate>`.
    pub label: String,
    /// An angle (true) or a translation (false).
    pub rotational: bool,
}

/// One coordinate at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoordinatePoint {
    /// q \[rad or m\].
    pub value: f64,
    /// q̇.
    pub speed: f64,
    /// The generalized force the motion requires \[N·m or N\].
    pub required: f64,
    /// The passive joint force at (q, q̇) \[N·m or N\].
    pub passive: f64,
}

/// One muscle's path at one time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PathPoint {
    /// l_MT \[m\].
    pub length: f64,
    /// dl_MT/dt \[m/s\].
    pub velocity: f64,
    /// (coordinate, r) for every coordinate the muscle spans, ascending; the same
    /// coordinates at every time (structural nonzeros).
    pub moment_arms: Vec<(usize, f64)>,
}

/// The prescribed kinematics at one time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PrescribedPoint {
    /// Per coordinate.
    pub coordinates: Vec<CoordinatePoint>,
    /// Per muscle.
    pub muscles: Vec<PathPoint>,
}

impl Problem {
    /// The coordinates the balance is written for: the joint's one, or the model's free ones
    /// (none for a skeleton, whose coordinate is a state).
    pub fn coordinate_infos(&self) -> Vec<CoordinateInfo> {
        match &self.motion {
            Motion::Prescribed(_) | Motion::Skeleton { .. } => vec![CoordinateInfo {
                label: self.coordinate.clone(),
                rotational: !matches!(
                    self.motion,
                    Motion::Skeleton {
                        skeleton: crate::ocp::problem::Skeleton::Slider { .. },
                        ..
                    }
                ),
            }],
            Motion::Model(model) => model
                .coordinates
                .iter()
                .zip(&model.rotational)
                .map(|(label, &rotational)| CoordinateInfo {
                    label: label.clone(),
                    rotational,
                })
                .collect(),
        }
    }

    /// The coordinate actuators: the `[reserve]` of a joint (labelled as OpenSim's
    /// `ModOpAddReserves` names it, unbounded) or the model's.
    pub fn actuators(&self) -> Vec<Actuator> {
        match &self.motion {
            Motion::Model(model) => model.actuators.clone(),
            Motion::Prescribed(_) | Motion::Skeleton { .. } => self
                .reserve
                .iter()
                .map(|reserve| Actuator {
                    label: reserve_label(&self.coordinate),
                    coordinate: 0,
                    optimal_force: reserve.optimal_moment,
                    bounds: None,
                    weight: reserve.weight,
                })
                .collect(),
        }
    }

    /// The coordinates that follow the balanced ones (an OpenSim model's coupled coordinates),
    /// with their values and speeds at `times` from the balanced coordinates' `values` and
    /// `speeds` there (`[coordinate][point]`).
    pub fn dependent_coordinates(
        &self,
        values: &[Vec<f64>],
        speeds: &[Vec<f64>],
    ) -> Vec<(CoordinateInfo, Vec<f64>, Vec<f64>)> {
        let Motion::Model(model) = &self.motion else {
            return Vec::new();
        };
        model
            .dependent
            .iter()
            .map(|d| {
                let (q, q_dot) = (&values[d.independent], &speeds[d.independent]);
                (
                    CoordinateInfo {
                        label: d.label.clone(),
                        rotational: d.rotational,
                    },
                    q.iter().map(|&q| d.coupler.value(q)).collect(),
                    q_dot.iter().map(|&v| d.coupler.derivative() * v).collect(),
                )
            })
            .collect()
    }

    /// The prescribed kinematics at absolute time `t` into `out` (buffers reused).
    pub fn prescribed_point_into(&self, t: f64, out: &mut PrescribedPoint) -> Result<()> {
        out.muscles
            .resize_with(self.muscles.len(), PathPoint::default);
        match &self.motion {
            Motion::Prescribed(motion) => {
                let sample = motion.trajectory.sample(t);
                out.coordinates.clear();
                out.coordinates.push(CoordinatePoint {
                    value: sample.angle,
                    speed: sample.velocity,
                    required: motion.required_moment_at(t, &sample),
                    passive: motion.passive_joint_torque(sample.angle, sample.velocity),
                });
                for (i, (muscle, point)) in self.muscles.iter().zip(&mut out.muscles).enumerate() {
                    let path = muscle.path.as_ref().ok_or_else(|| {
                        Error::invalid(format!("muscles[{i}].path"), "a path is needed")
                    })?;
                    point.length = path.length(sample.angle);
                    point.velocity = path.lengthening_velocity(sample.angle, sample.velocity);
                    point.moment_arms.clear();
                    point.moment_arms.push((0, path.moment_arm(sample.angle)));
                }
                Ok(())
            }
            Motion::Model(model) => {
                let count = model.coordinates.len();
                let mut samples = vec![CoordinateSample::default(); count];
                model.motion.sample_all(t, &mut samples);
                let q: Vec<f64> = samples.iter().map(|s| s.value).collect();
                let speeds: Vec<f64> = samples.iter().map(|s| s.speed).collect();
                out.coordinates.clear();
                out.coordinates
                    .extend(samples.iter().enumerate().map(|(j, s)| CoordinatePoint {
                        value: s.value,
                        speed: s.speed,
                        required: model.forces.value(j, t),
                        passive: 0.0,
                    }));
                for (i, point) in out.muscles.iter_mut().enumerate() {
                    let state = model.paths.evaluate(i, t, &q, &speeds);
                    point.length = state.length;
                    point.velocity = state.lengthening_speed;
                    point.moment_arms.clear();
                    point.moment_arms.extend(
                        model
                            .paths
                            .spanned(i)
                            .iter()
                            .zip(&state.moment_arms)
                            .map(|(&j, &r)| (j, r)),
                    );
                }
                Ok(())
            }
            Motion::Skeleton { .. } => Err(Error::invalid(
                "kinematics",
                "this problem has a [skeleton], not prescribed kinematics",
            )),
        }
    }

    /// The prescribed kinematics at absolute time `t`.
    pub fn prescribed_point(&self, t: f64) -> Result<PrescribedPoint> {
        let mut point = PrescribedPoint::default();
        self.prescribed_point_into(t, &mut point)?;
        Ok(point)
    }
}

/// The label of the reserve actuator on the coordinate at `path` as OpenSim's
/// `ModOpAddReserves` names it: `/jointset/elbow/flexion` → `/forceset/reserve_jointset_elbow_flexion`.
pub fn reserve_label(path: &str) -> String {
    format!(
        "/forceset/reserve_{}",
        path.trim_start_matches('/').replace('/', "_")
    )
}
