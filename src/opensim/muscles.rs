//! Muscles of an `.osim` file: the `OpenSim::Muscle` base and the class properties of
//! `Millard2012EquilibriumMuscle`, `Thelen2003Muscle` and `DeGrooteFregly2016Muscle`, each with
//! its class's default when the file omits it (opensim-core 4.6: `Muscle::constructProperties`,
//! `Millard2012EquilibriumMuscle::constructProperties`, `Thelen2003Muscle::constructProperties`,
//! `DeGrooteFregly2016Muscle::constructProperties`, `FiberForceLengthCurve` and
//! `TendonForceLengthCurve::constructProperties`).

use roxmltree::Node;

use super::xml::{child, describe, elements, Source};
use crate::error::Result;

/// The properties every OpenSim muscle has (`OpenSim::Muscle` and its actuator bases).
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleBase {
    /// `appliesForce`.
    pub applies_force: bool,
    /// `min_control` (the class's default when omitted: see [`MuscleClass`]).
    pub min_control: f64,
    /// `max_control` (default 1).
    pub max_control: f64,
    /// `max_isometric_force` (N, default 1000).
    pub max_isometric_force: f64,
    /// `optimal_fiber_length` (m, default 0.1).
    pub optimal_fiber_length: f64,
    /// `tendon_slack_length` (m, default 0.2).
    pub tendon_slack_length: f64,
    /// `pennation_angle_at_optimal` (rad, default 0).
    pub pennation_angle_at_optimal: f64,
    /// `max_contraction_velocity` [optimal fibre lengths/s] (default 10).
    pub max_contraction_velocity: f64,
    /// `ignore_tendon_compliance` (default false).
    pub ignore_tendon_compliance: bool,
    /// `ignore_activation_dynamics` (default false).
    pub ignore_activation_dynamics: bool,
}

/// The properties of a `DeGrooteFregly2016Muscle` beyond [`MuscleBase`], with the class's
/// defaults (`DeGrooteFregly2016Muscle::constructProperties`).
#[derive(Debug, Clone, PartialEq)]
pub struct DeGrooteFreglyProperties {
    /// `activation_time_constant` (s, default 0.015).
    pub activation_time_constant: f64,
    /// `deactivation_time_constant` (s, default 0.060).
    pub deactivation_time_constant: f64,
    /// `default_activation` (default 0.5).
    pub default_activation: f64,
    /// `active_force_width_scale` (default 1).
    pub active_force_width_scale: f64,
    /// `fiber_damping` (default 0).
    pub fiber_damping: f64,
    /// `ignore_passive_fiber_force` (default false).
    pub ignore_passive_fiber_force: bool,
    /// `passive_fiber_strain_at_one_norm_force` (default 0.6).
    pub passive_fiber_strain_at_one_norm_force: f64,
    /// `tendon_strain_at_one_norm_force` (default 0.049).
    pub tendon_strain_at_one_norm_force: f64,
    /// `activation_dynamics_smoothing` (default 0.1).
    pub activation_dynamics_smoothing: f64,
}

impl Default for DeGrooteFreglyProperties {
    fn default() -> Self {
        DeGrooteFreglyProperties {
            activation_time_constant: 0.015,
            deactivation_time_constant: 0.060,
            default_activation: 0.5,
            active_force_width_scale: 1.0,
            fiber_damping: 0.0,
            ignore_passive_fiber_force: false,
            passive_fiber_strain_at_one_norm_force: 0.6,
            tendon_strain_at_one_norm_force: 0.049,
            activation_dynamics_smoothing: 0.1,
        }
    }
}

/// The muscle classes musco reads, with the properties the De Groote–Fregly conversion takes
/// from each ([`super::conversion`]).
#[derive(Debug, Clone, PartialEq)]
pub enum MuscleClass {
    /// `Millard2012EquilibriumMuscle` (its `min_control` defaults to 0.01, the default
    /// `minimum_activation`).
    Millard2012Equilibrium {
        /// `default_activation` (default 0.05).
        default_activation: f64,
        /// `activation_time_constant` (s, default 0.010).
        activation_time_constant: f64,
        /// `deactivation_time_constant` (s, default 0.040).
        deactivation_time_constant: f64,
        /// `fiber_damping` (default 0.1).
        fiber_damping: f64,
        /// `minimum_activation` (default 0.01).
        minimum_activation: f64,
        /// `FiberForceLengthCurve/strain_at_one_norm_force` (default 0.7).
        fiber_strain_at_one_norm_force: f64,
        /// `TendonForceLengthCurve/strain_at_one_norm_force` (default 0.049).
        tendon_strain_at_one_norm_force: f64,
    },
    /// `Thelen2003Muscle` (its `min_control` defaults to 0.01, the default
    /// `minimum_activation`).
    Thelen2003 {
        /// `default_activation` (default 0.05).
        default_activation: f64,
        /// `activation_time_constant` (s, default 0.015).
        activation_time_constant: f64,
        /// `deactivation_time_constant` (s, default 0.050).
        deactivation_time_constant: f64,
        /// `minimum_activation` (default 0.01).
        minimum_activation: f64,
        /// `FmaxMuscleStrain` (default 0.6).
        fmax_muscle_strain: f64,
        /// `FmaxTendonStrain` (default 0.04).
        fmax_tendon_strain: f64,
    },
    /// `DeGrooteFregly2016Muscle` (its `min_control` defaults to 0, `Muscle`'s).
    DeGrooteFregly2016(DeGrooteFreglyProperties),
}

/// A muscle as the `.osim` file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Its name.
    pub name: String,
    /// The element's class, e.g. `Millard2012EquilibriumMuscle`.
    pub class_name: String,
    /// The line of its element.
    pub line: usize,
    /// The properties of every muscle.
    pub base: MuscleBase,
    /// The class-specific properties.
    pub class: MuscleClass,
    /// The class of its `path` element (`GeometryPath`, `FunctionBasedPath`) and its line, if
    /// it has one.
    pub path_element: Option<(String, usize)>,
}

/// Element classes of a `ForceSet` that are muscles (or path actuators) musco cannot read.
pub(super) fn is_other_muscle(class_name: &str) -> bool {
    class_name.ends_with("Muscle")
        || class_name.contains("Muscle_")
        || matches!(class_name, "PathActuator" | "McKibbenActuator")
}

pub(super) fn read_muscle(source: &Source, element: Node) -> Result<Muscle> {
    let class_name = element.tag_name().name();
    let minimum_activation = source.number(element, "minimum_activation", 0.01)?;
    // Millard and Thelen set min_control to the default minimum_activation on construction.
    let default_min_control = match class_name {
        "DeGrooteFregly2016Muscle" => 0.0,
        _ => 0.01,
    };
    let base = MuscleBase {
        applies_force: source.flag(element, "appliesForce", true)?,
        min_control: source.number(element, "min_control", default_min_control)?,
        max_control: source.number(element, "max_control", 1.0)?,
        max_isometric_force: source.number(element, "max_isometric_force", 1000.0)?,
        optimal_fiber_length: source.number(element, "optimal_fiber_length", 0.1)?,
        tendon_slack_length: source.number(element, "tendon_slack_length", 0.2)?,
        pennation_angle_at_optimal: source.number(element, "pennation_angle_at_optimal", 0.0)?,
        max_contraction_velocity: source.number(element, "max_contraction_velocity", 10.0)?,
        ignore_tendon_compliance: source.flag(element, "ignore_tendon_compliance", false)?,
        ignore_activation_dynamics: source.flag(element, "ignore_activation_dynamics", false)?,
    };
    let curve_strain = |curve: &str, default: f64| -> Result<f64> {
        match child(element, curve) {
            Some(c) => source.number(c, "strain_at_one_norm_force", default),
            None => Ok(default),
        }
    };
    let class = match class_name {
        "Millard2012EquilibriumMuscle" => MuscleClass::Millard2012Equilibrium {
            default_activation: source.number(element, "default_activation", 0.05)?,
            activation_time_constant: source.number(element, "activation_time_constant", 0.010)?,
            deactivation_time_constant: source.number(
                element,
                "deactivation_time_constant",
                0.040,
            )?,
            fiber_damping: source.number(element, "fiber_damping", 0.1)?,
            minimum_activation,
            fiber_strain_at_one_norm_force: curve_strain("FiberForceLengthCurve", 0.7)?,
            tendon_strain_at_one_norm_force: curve_strain("TendonForceLengthCurve", 0.049)?,
        },
        "Thelen2003Muscle" => MuscleClass::Thelen2003 {
            default_activation: source.number(element, "default_activation", 0.05)?,
            activation_time_constant: source.number(element, "activation_time_constant", 0.015)?,
            deactivation_time_constant: source.number(
                element,
                "deactivation_time_constant",
                0.050,
            )?,
            minimum_activation,
            fmax_muscle_strain: source.number(element, "FmaxMuscleStrain", 0.6)?,
            fmax_tendon_strain: source.number(element, "FmaxTendonStrain", 0.04)?,
        },
        _ => {
            let d = DeGrooteFreglyProperties::default();
            MuscleClass::DeGrooteFregly2016(DeGrooteFreglyProperties {
                activation_time_constant: source.number(
                    element,
                    "activation_time_constant",
                    d.activation_time_constant,
                )?,
                deactivation_time_constant: source.number(
                    element,
                    "deactivation_time_constant",
                    d.deactivation_time_constant,
                )?,
                default_activation: source.number(
                    element,
                    "default_activation",
                    d.default_activation,
                )?,
                active_force_width_scale: source.number(
                    element,
                    "active_force_width_scale",
                    d.active_force_width_scale,
                )?,
                fiber_damping: source.number(element, "fiber_damping", d.fiber_damping)?,
                ignore_passive_fiber_force: source.flag(
                    element,
                    "ignore_passive_fiber_force",
                    d.ignore_passive_fiber_force,
                )?,
                passive_fiber_strain_at_one_norm_force: source.number(
                    element,
                    "passive_fiber_strain_at_one_norm_force",
                    d.passive_fiber_strain_at_one_norm_force,
                )?,
                tendon_strain_at_one_norm_force: source.number(
                    element,
                    "tendon_strain_at_one_norm_force",
                    d.tendon_strain_at_one_norm_force,
                )?,
                activation_dynamics_smoothing: source.number(
                    element,
                    "activation_dynamics_smoothing",
                    d.activation_dynamics_smoothing,
                )?,
            })
        }
    };
    // OpenSim refuses these in extendFinalizeFromProperties.
    if !matches!(class, MuscleClass::DeGrooteFregly2016(_)) && base.min_control < minimum_activation
    {
        return Err(source.error(
            element,
            format!(
                "{}: min_control {} is below minimum_activation {minimum_activation}, which \
                 OpenSim refuses; raise min_control",
                describe(element),
                base.min_control
            ),
        ));
    }
    let path_element = elements(element)
        .find(|e| {
            e.attribute("name") == Some("path")
                || matches!(e.tag_name().name(), "GeometryPath" | "FunctionBasedPath")
        })
        .map(|e| (e.tag_name().name().to_string(), source.line(e)));
    Ok(Muscle {
        name: element.attribute("name").unwrap_or("").to_string(),
        class_name: class_name.to_string(),
        line: source.line(element),
        base,
        class,
        path_element,
    })
}
