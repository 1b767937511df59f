//! The `[opensim]` table of a problem file (`docs/problem-format.md`, "OpenSim models"): an
//! OpenSim model, its muscle paths, its IK coordinates and ID generalized forces, processed as
//! MocoInverse's `ModelProcessor` does (welded joints, residuals, reserves, the De Groote–Fregly
//! conversion, De Groote et al. 2016), resolved into the problem's muscles and a
//! [`ModelMotion`].

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{require_positive, Error, Result};
use crate::io::problem_file::{resolve_relative, unreadable_data_file};
use crate::muscle::{
    ActivationDynamics, ActiveForceLengthCurve, DeGrooteActivation, DeGrooteForceLength,
    DeGrooteForceVelocity, DeGrootePassive, DeGrooteTendon, FirstOrderActivation,
    ForceVelocityCurve, HillTypeMuscle, PassiveArrangement, PassiveForceLengthCurve,
    TendonCompliance, TendonForceLengthCurve,
};
use crate::ocp::problem::model_motion::DependentCoordinate;
use crate::ocp::problem::prescribed::Actuator;
use crate::ocp::problem::{linear_stages, ModelMotion, Muscle};
use crate::opensim::conversion::{replace_muscles, ConversionOptions, DeGrooteFregly2016Muscle};
use crate::opensim::generalized_forces::{Coupling, GeneralizedForces};
use crate::opensim::model::{Model, MotionType};
use crate::opensim::motion::{Motion as CoordinateMotion, TimeWindow};
use crate::opensim::muscle_paths::MusclePaths;
use crate::opensim::path_tables::{MuscleAnalysisTables, TableGeometry};
use crate::opensim::paths::{FunctionBasedPathSet, MuscleGeometry};
use crate::opensim::reserves::{add_reserves, add_residuals};

/// An OpenSim model moving as its IK table says, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenSimSpec {
    /// The `.osim` model, relative to the problem file.
    pub model: PathBuf,
    /// The muscles' paths as a `FunctionBasedPathSet` file (`ModOpReplacePathsWithFunctionBasedPaths`).
    pub function_based_paths: Option<PathBuf>,
    /// Or MuscleAnalysis's `*_Length.sto`, its `*_MomentArm_<coordinate>.sto` beside it.
    pub muscle_analysis: Option<PathBuf>,
    /// With `muscle_analysis`: free coordinates no muscle crosses, which need no moment-arm
    /// table.
    #[serde(default)]
    pub uncrossed_coordinates: Vec<String>,
    /// The coordinates over time (IK or RRA `.sto`/`.mot`).
    pub coordinates: PathBuf,
    /// The generalized forces the motion requires (ID `.sto`, or a CSV).
    pub generalized_forces: PathBuf,
    /// Where the forces of coupled coordinates (a `CoordinateCouplerConstraint`'s dependent
    /// one, e.g. the patella's knee β) are: `"separate"` columns, as the ID tool writes them,
    /// added to their independent coordinate times the coupling's slope; or already
    /// `"folded"` into it.
    #[serde(default)]
    pub dependent_forces: DependentForces,
    /// Joints welded before anything else (`ModOpReplaceJointsWithWelds`).
    #[serde(default)]
    pub weld_joints: Vec<String>,
    /// `ModOpAddResiduals`: residual actuators on the coordinates of joints to ground.
    pub residuals: Option<ResidualsSpec>,
    /// `ModOpAddReserves`: reserve actuators on every other unactuated free coordinate.
    pub reserves: Option<ReservesSpec>,
    /// How the muscles are converted to De Groote–Fregly muscles.
    #[serde(default)]
    pub muscles: ConversionSpec,
    /// Effort weights by actuator name pattern (`*` matches any run of characters); the last
    /// matching entry wins, the weight is 1 where none matches.
    #[serde(default)]
    pub weights: Vec<WeightSpec>,
}

/// `ModOpAddResiduals(rotational_optimal_force, translational_optimal_force, bound)`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResidualsSpec {
    /// Optimal force of a rotational residual \[N·m\].
    pub rotational_optimal_force: f64,
    /// Optimal force of a translational residual \[N\].
    pub translational_optimal_force: f64,
    /// Control bound (unbounded without).
    pub bound: Option<f64>,
}

/// `ModOpAddReserves(optimal_force, bound, skip_residual_coordinates)`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReservesSpec {
    /// Optimal force \[N·m or N\].
    pub optimal_force: f64,
    /// Control bound (unbounded without).
    pub bound: Option<f64>,
    /// Leave the coordinates of joints to ground alone.
    #[serde(default)]
    pub skip_residual_coordinates: bool,
}

/// The De Groote–Fregly conversion's model operators, and the activation dynamics.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConversionSpec {
    /// `ModOpIgnoreTendonCompliance` (default true: MocoInverse's rigid tendons).
    #[serde(default = "yes")]
    pub ignore_tendon_compliance: bool,
    /// `ModOpIgnorePassiveFiberForcesDGF`.
    #[serde(default)]
    pub ignore_passive_fiber_force: bool,
    /// `ModOpScaleActiveFiberForceCurveWidthDGF(scale)`.
    pub active_force_width_scale: Option<f64>,
    /// `ModOpFiberDampingDGF(damping)`.
    pub fiber_damping: Option<f64>,
    /// `"de-groote-2016"` (OpenSim's, nonlinear) or `"first-order"`: the linear
    /// τ·da/dt = e − a with τ = √(τ_a·τ_d), which makes the problem one convex program.
    #[serde(default)]
    pub activation: ActivationChoice,
}

impl Default for ConversionSpec {
    fn default() -> Self {
        Self {
            ignore_tendon_compliance: true,
            ignore_passive_fiber_force: false,
            active_force_width_scale: None,
            fiber_damping: None,
            activation: ActivationChoice::default(),
        }
    }
}

fn yes() -> bool {
    true
}

/// Where a generalized-force table has the forces of coupled coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DependentForces {
    /// In columns of their own (the ID tool's output).
    #[default]
    Separate,
    /// Already added to their independent coordinates.
    Folded,
}

/// The activation dynamics of a model's muscles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActivationChoice {
    /// De Groote et al. (2016), OpenSim's `DeGrooteFregly2016Muscle`.
    #[default]
    #[serde(rename = "de-groote-2016")]
    DeGroote2016,
    /// τ·da/dt = e − a with τ = √(τ_a·τ_d) (the convex variant).
    FirstOrder,
}

/// An effort weight for the actuators whose names match `pattern`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightSpec {
    /// A name, `*` matching any run of characters (`*_r`, `reserve_*`, `soleus_*`).
    pub pattern: String,
    /// The weight (> 0).
    pub weight: f64,
}

/// Whether `name` matches `pattern`, where `*` matches any run of characters.
pub fn matches_pattern(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    if !name.ends_with(last) {
        return false;
    }
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    true
}

/// The weight of actuator `name`: the last matching entry's, else 1.
fn weight_of(weights: &[WeightSpec], name: &str) -> f64 {
    weights
        .iter()
        .rev()
        .find(|w| matches_pattern(&w.pattern, name))
        .map_or(1.0, |w| w.weight)
}

/// The model's muscles and motion of `spec` (read relative to the problem file at `path`)
/// over [initial_time, final_time].
pub fn resolve_opensim(
    spec: &OpenSimSpec,
    path: &Path,
    initial_time: f64,
    final_time: f64,
) -> Result<(Vec<Muscle>, ModelMotion)> {
    for (k, w) in spec.weights.iter().enumerate() {
        require_positive(&format!("opensim.weights[{k}].weight"), w.weight)?;
    }
    let model_file = resolve_relative(path, &spec.model);
    let mut model =
        Model::read(&model_file).map_err(|e| unreadable_data_file("opensim.model", e))?;
    let welds: Vec<&str> = spec.weld_joints.iter().map(String::as_str).collect();
    model.weld_joints(&welds)?;
    if let Some(r) = spec.residuals {
        add_residuals(
            &mut model,
            r.rotational_optimal_force,
            r.translational_optimal_force,
            r.bound,
        )
        .map_err(|e| rename_key(e, "opensim.residuals"))?;
    }
    if let Some(r) = spec.reserves {
        add_reserves(
            &mut model,
            r.optimal_force,
            r.bound,
            r.skip_residual_coordinates,
        )
        .map_err(|e| rename_key(e, "opensim.reserves"))?;
    }
    let window = TimeWindow {
        start: initial_time,
        end: final_time,
    };
    if spec.muscle_analysis.is_none() && !spec.uncrossed_coordinates.is_empty() {
        return Err(Error::invalid(
            "opensim.uncrossed_coordinates",
            "belongs with muscle_analysis (function-based paths know which coordinates they span)",
        ));
    }
    let paths = match (&spec.function_based_paths, &spec.muscle_analysis) {
        (Some(file), None) => {
            let file = resolve_relative(path, file);
            let set = FunctionBasedPathSet::read(&file)
                .map_err(|e| unreadable_data_file("opensim.function_based_paths", e))?;
            MusclePaths::Functions(MuscleGeometry::new(&model, &set)?)
        }
        (None, Some(file)) => {
            let file = resolve_relative(path, file);
            let tables = MuscleAnalysisTables::read(&file)
                .map_err(|e| unreadable_data_file("opensim.muscle_analysis", e))?;
            let uncrossed: Vec<&str> = spec
                .uncrossed_coordinates
                .iter()
                .map(String::as_str)
                .collect();
            MusclePaths::Tables(
                TableGeometry::new(&model, &tables, window, &uncrossed).map_err(|e| match e {
                    Error::InvalidParameter { reason, .. } => {
                        Error::invalid("opensim.uncrossed_coordinates", reason)
                    }
                    other => other,
                })?,
            )
        }
        _ => {
            return Err(Error::invalid(
                "opensim",
                "give the muscles' paths as one of `function_based_paths` (a \
                 FunctionBasedPathSet file, as OpenSim's PolynomialPathFitter writes) or \
                 `muscle_analysis` (MuscleAnalysis's *_Length.sto, its *_MomentArm_*.sto beside \
                 it)",
            ))
        }
    };
    let options = ConversionOptions {
        ignore_tendon_compliance: spec.muscles.ignore_tendon_compliance,
        ignore_passive_fiber_force: spec.muscles.ignore_passive_fiber_force,
        active_force_width_scale: spec.muscles.active_force_width_scale,
        fiber_damping: spec.muscles.fiber_damping,
    };
    let converted = replace_muscles(&model, &options)?;
    let free = model.free_coordinates();
    let names: Vec<&str> = free
        .iter()
        .map(|&i| model.coordinates[i].name.as_str())
        .collect();
    let rotational: Vec<bool> = free
        .iter()
        .map(|&i| model.coordinates[i].motion != MotionType::Translational)
        .collect();
    let is_rotational = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .is_some_and(|j| rotational[j])
    };
    let coordinates_file = resolve_relative(path, &spec.coordinates);
    let motion = CoordinateMotion::read(&coordinates_file, &names, &is_rotational, window)
        .map_err(|e| unreadable_data_file("opensim.coordinates", e))?;
    let couplings: Vec<Coupling> = model
        .couplers
        .iter()
        .filter(|c| c.enforced && spec.dependent_forces == DependentForces::Separate)
        .map(|c| Coupling {
            dependent: &c.dependent,
            independent: &c.independent,
            slope: c.derivative(),
        })
        .collect();
    let forces_file = resolve_relative(path, &spec.generalized_forces);
    let forces = GeneralizedForces::read(&forces_file, &names, &couplings, window)
        .map_err(|e| unreadable_data_file("opensim.generalized_forces", e))?;
    let actuators = model
        .coordinate_actuators
        .iter()
        .filter(|a| a.applies_force)
        .map(|a| {
            let coordinate = names
                .iter()
                .position(|n| *n == a.coordinate)
                .ok_or_else(|| {
                    Error::invalid(
                        "opensim.model",
                        format!(
                            "CoordinateActuator '{}' of {} drives '{}', which is not a free \
                         coordinate (locked, welded or coupled); remove the actuator",
                            a.name,
                            model.path.display(),
                            a.coordinate
                        ),
                    )
                })?;
            let bounds = (a.min_control.is_finite() || a.max_control.is_finite())
                .then_some([a.min_control, a.max_control]);
            Ok(Actuator {
                label: format!("/forceset/{}", a.name),
                coordinate,
                optimal_force: a.optimal_force,
                bounds,
                weight: weight_of(&spec.weights, &a.name),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let muscles = converted
        .iter()
        .map(|m| muscle(m, spec))
        .collect::<Result<Vec<_>>>()?;
    let dependent = model
        .couplers
        .iter()
        .filter(|c| c.enforced)
        .filter_map(|c| {
            let independent = names.iter().position(|n| *n == c.independent)?;
            let coordinate = model.coordinates.iter().find(|k| k.name == c.dependent)?;
            Some(DependentCoordinate {
                label: coordinate.path.clone(),
                rotational: coordinate.motion != MotionType::Translational,
                independent,
                coupler: c.clone(),
            })
        })
        .collect();
    let motion = ModelMotion {
        model_file,
        coordinates: free
            .iter()
            .map(|&i| model.coordinates[i].path.clone())
            .collect(),
        rotational,
        motion,
        paths,
        forces,
        actuators,
        dependent,
    };
    Ok((muscles, motion))
}

/// A converted muscle as a problem muscle: the De Groote–Fregly curves (De Groote et al.
/// 2016), its activation dynamics, excitation bounds from its control bounds and activation
/// bounds equal to them (Moco's `bound_activation_from_excitation`).
fn muscle(m: &DeGrooteFregly2016Muscle, spec: &OpenSimSpec) -> Result<Muscle> {
    let p = &m.properties;
    let b = &m.base;
    let model = HillTypeMuscle {
        pennation_angle_at_optimal: b.pennation_angle_at_optimal,
        max_contraction_velocity: b.max_contraction_velocity,
        fiber_damping: p.fiber_damping,
        force_length: ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength {
            width_scale: p.active_force_width_scale,
        }),
        force_velocity: ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity {}),
        passive: if p.ignore_passive_fiber_force {
            PassiveForceLengthCurve::None
        } else {
            PassiveForceLengthCurve::DeGroote2016(DeGrootePassive {
                strain_at_one_norm_force: p.passive_fiber_strain_at_one_norm_force,
            })
        },
        passive_arrangement: PassiveArrangement::ParallelToFiber,
        tendon_curve: TendonForceLengthCurve::DeGroote2016(DeGrooteTendon {
            strain_at_one_norm_force: p.tendon_strain_at_one_norm_force,
        }),
        tendon: if b.ignore_tendon_compliance {
            TendonCompliance::Rigid
        } else {
            TendonCompliance::Elastic
        },
        ..HillTypeMuscle::new(
            b.max_isometric_force,
            b.optimal_fiber_length,
            b.tendon_slack_length,
        )
    };
    let activation = match spec.muscles.activation {
        ActivationChoice::DeGroote2016 => ActivationDynamics::DeGroote2016(DeGrooteActivation {
            activation_time_constant: p.activation_time_constant,
            deactivation_time_constant: p.deactivation_time_constant,
            smoothing: p.activation_dynamics_smoothing,
        }),
        ActivationChoice::FirstOrder => ActivationDynamics::FirstOrder(FirstOrderActivation {
            time_constant: (p.activation_time_constant * p.deactivation_time_constant).sqrt(),
        }),
    };
    let bounds = [b.min_control, b.max_control];
    Ok(Muscle {
        name: m.name.clone(),
        weight: weight_of(&spec.weights, &m.name),
        excitation_bounds: bounds,
        activation_bounds: bounds,
        model,
        path: None,
        stage_time_constants: linear_stages(&activation, "opensim.muscles.activation")
            .unwrap_or_default(),
        state_names: activation
            .state_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        activation,
        initial_activation: None,
        initial_tendon_force: None,
    })
}

/// An error of a processing step reported under `key`.
fn rename_key(error: Error, key: &str) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            Error::invalid(format!("{key}.{field}"), reason)
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::matches_pattern;

    #[test]
    fn patterns_match_runs_of_characters() {
        assert!(matches_pattern("soleus_r", "soleus_r"));
        assert!(!matches_pattern("soleus_r", "soleus_l"));
        assert!(matches_pattern("*_r", "soleus_r"));
        assert!(!matches_pattern("*_r", "soleus_l"));
        assert!(matches_pattern(
            "reserve_*",
            "reserve_jointset_hip_r_hip_flexion_r"
        ));
        assert!(matches_pattern(
            "*hip*_r",
            "reserve_jointset_hip_r_hip_flexion_r"
        ));
        assert!(!matches_pattern("a*a", "a"));
        assert!(matches_pattern("*", "anything"));
    }
}
