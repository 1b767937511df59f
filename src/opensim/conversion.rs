//! The De Groote–Fregly conversion: every muscle of a model as the
//! `DeGrooteFregly2016Muscle` that OpenSim's `ModOpReplaceMusclesWithDeGrooteFregly2016`
//! makes of it (opensim-core 4.6, `DeGrooteFregly2016Muscle::replaceMuscles`), followed by the
//! model operators that MocoInverse's examples apply to those muscles
//! (`ModOpIgnoreTendonCompliance`, `ModOpIgnorePassiveFiberForcesDGF`,
//! `ModOpScaleActiveFiberForceCurveWidthDGF`, `ModOpFiberDampingDGF`; `ModelOperators.h`,
//! `ModelOperatorsDGF.h`). The muscle model itself is De Groote et al. (2016), "Evaluation of
//! direct collocation optimal control problem formulations for solving the muscle redundancy
//! problem", Ann. Biomed. Eng. 44:2922–2936.

use super::model::Model;
use super::muscles::{DeGrooteFreglyProperties, MuscleBase, MuscleClass};
use crate::error::{require_positive, Error, Result};

/// A muscle converted to OpenSim's `DeGrooteFregly2016Muscle`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeGrooteFregly2016Muscle {
    /// The muscle's name (kept).
    pub name: String,
    /// The properties copied from the original muscle's `OpenSim::Muscle` base.
    pub base: MuscleBase,
    /// The De Groote–Fregly properties.
    pub properties: DeGrooteFreglyProperties,
}

/// The model operators applied after the replacement, as parameters of the conversion.
/// `Default` applies none of them (the muscles as `replaceMuscles` alone makes them).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ConversionOptions {
    /// `ModOpIgnoreTendonCompliance`: rigid tendons.
    pub ignore_tendon_compliance: bool,
    /// `ModOpIgnorePassiveFiberForcesDGF`: no passive fibre force.
    pub ignore_passive_fiber_force: bool,
    /// `ModOpScaleActiveFiberForceCurveWidthDGF(scale)`: the active force-length curve's
    /// width scale (≥ 1).
    pub active_force_width_scale: Option<f64>,
    /// `ModOpFiberDampingDGF(damping)`: the fibre damping (≥ 0).
    pub fiber_damping: Option<f64>,
}

impl ConversionOptions {
    /// The processing of OpenSim's `exampleMocoInverse`: rigid tendons, no passive fibre
    /// force, active force-length width × 1.5.
    pub fn moco_inverse_example() -> Self {
        ConversionOptions {
            ignore_tendon_compliance: true,
            ignore_passive_fiber_force: true,
            active_force_width_scale: Some(1.5),
            fiber_damping: None,
        }
    }
}

/// Every muscle of `model` as a `DeGrooteFregly2016Muscle`, in the model's order.
///
/// From a `Millard2012EquilibriumMuscle`: default activation, activation and deactivation
/// time constants and fibre damping; the passive fibre strain at one normalised force from
/// its `FiberForceLengthCurve` and the tendon strain from its `TendonForceLengthCurve`. From
/// a `Thelen2003Muscle`: default activation, time constants, `FmaxMuscleStrain` and
/// `FmaxTendonStrain`, and fibre damping 0. From both, the `Muscle` base: name, appliesForce,
/// control bounds, maximum isometric force, optimal fibre length, tendon slack length,
/// pennation at optimal fibre length, maximum contraction velocity, ignore tendon compliance
/// and ignore activation dynamics; every other property keeps the
/// `DeGrooteFregly2016Muscle` default. A muscle that already is a `DeGrooteFregly2016Muscle`
/// is kept as it is (OpenSim's `replaceMuscles` would refuse it; the later operators apply to
/// it as to the converted ones).
pub fn replace_muscles(
    model: &Model,
    options: &ConversionOptions,
) -> Result<Vec<DeGrooteFregly2016Muscle>> {
    if let Some(scale) = options.active_force_width_scale {
        if !(scale.is_finite() && scale >= 1.0) {
            return Err(Error::invalid(
                "active_force_width_scale",
                format!("must be a finite number ≥ 1 (OpenSim's bound), got {scale}"),
            ));
        }
    }
    if let Some(damping) = options.fiber_damping {
        crate::error::require_non_negative("fiber_damping", damping)?;
    }
    model
        .muscles
        .iter()
        .map(|muscle| {
            let defaults = DeGrooteFreglyProperties::default();
            let mut properties = match &muscle.class {
                MuscleClass::Millard2012Equilibrium {
                    default_activation,
                    activation_time_constant,
                    deactivation_time_constant,
                    fiber_damping,
                    fiber_strain_at_one_norm_force,
                    tendon_strain_at_one_norm_force,
                    ..
                } => DeGrooteFreglyProperties {
                    default_activation: *default_activation,
                    activation_time_constant: *activation_time_constant,
                    deactivation_time_constant: *deactivation_time_constant,
                    fiber_damping: *fiber_damping,
                    passive_fiber_strain_at_one_norm_force: *fiber_strain_at_one_norm_force,
                    tendon_strain_at_one_norm_force: *tendon_strain_at_one_norm_force,
                    ..defaults
                },
                MuscleClass::Thelen2003 {
                    default_activation,
                    activation_time_constant,
                    deactivation_time_constant,
                    fmax_muscle_strain,
                    fmax_tendon_strain,
                    ..
                } => DeGrooteFreglyProperties {
                    default_activation: *default_activation,
                    activation_time_constant: *activation_time_constant,
                    deactivation_time_constant: *deactivation_time_constant,
                    fiber_damping: 0.0,
                    passive_fiber_strain_at_one_norm_force: *fmax_muscle_strain,
                    tendon_strain_at_one_norm_force: *fmax_tendon_strain,
                    ..defaults
                },
                MuscleClass::DeGrooteFregly2016(properties) => properties.clone(),
            };
            let mut base = muscle.base.clone();
            if options.ignore_tendon_compliance {
                base.ignore_tendon_compliance = true;
            }
            if options.ignore_passive_fiber_force {
                properties.ignore_passive_fiber_force = true;
            }
            if let Some(scale) = options.active_force_width_scale {
                properties.active_force_width_scale = scale;
            }
            if let Some(damping) = options.fiber_damping {
                properties.fiber_damping = damping;
            }
            check(model, muscle.line, &muscle.name, &base, &properties)?;
            Ok(DeGrooteFregly2016Muscle {
                name: muscle.name.clone(),
                base,
                properties,
            })
        })
        .collect()
}

/// The bounds `DeGrooteFregly2016Muscle::extendFinalizeFromProperties` enforces, and
/// positive sizes.
fn check(
    model: &Model,
    line: usize,
    name: &str,
    base: &MuscleBase,
    properties: &DeGrooteFreglyProperties,
) -> Result<()> {
    let positive = [
        ("max_isometric_force", base.max_isometric_force),
        ("optimal_fiber_length", base.optimal_fiber_length),
        ("tendon_slack_length", base.tendon_slack_length),
        ("max_contraction_velocity", base.max_contraction_velocity),
        (
            "activation_time_constant",
            properties.activation_time_constant,
        ),
        (
            "deactivation_time_constant",
            properties.deactivation_time_constant,
        ),
        ("default_activation", properties.default_activation),
        (
            "activation_dynamics_smoothing",
            properties.activation_dynamics_smoothing,
        ),
        (
            "passive_fiber_strain_at_one_norm_force",
            properties.passive_fiber_strain_at_one_norm_force,
        ),
        (
            "tendon_strain_at_one_norm_force",
            properties.tendon_strain_at_one_norm_force,
        ),
    ];
    for (key, value) in positive {
        require_positive(key, value).map_err(|e| {
            model.error_at(
                line,
                format!("muscle '{name}': {e}; correct it in the model"),
            )
        })?;
    }
    let ranged = [
        (
            "active_force_width_scale",
            properties.active_force_width_scale,
            1.0,
        ),
        ("fiber_damping", properties.fiber_damping, 0.0),
    ];
    for (key, value, low) in ranged {
        if !(value.is_finite() && value >= low) {
            return Err(model.error_at(
                line,
                format!("muscle '{name}': {key} must be a finite number ≥ {low}, got {value}"),
            ));
        }
    }
    let pennation = base.pennation_angle_at_optimal;
    if !(pennation.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&pennation)) {
        return Err(model.error_at(
            line,
            format!(
                "muscle '{name}': pennation_angle_at_optimal must lie in [0, π/2) rad, got \
                 {pennation}; correct it in the model"
            ),
        ));
    }
    Ok(())
}
