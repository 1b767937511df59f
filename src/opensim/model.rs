//! The `.osim` reader: an OpenSim 4.x model's coordinates (with their joints and whether they
//! are free, locked, prescribed or coupled), its `CoordinateCouplerConstraint`s, its
//! `CoordinateActuator`s and its muscles, each property read with OpenSim's default for its
//! class when the file omits it (opensim-core 4.6: `Coordinate::constructProperties`,
//! `Muscle::constructProperties`, `Millard2012EquilibriumMuscle::constructProperties`,
//! `Thelen2003Muscle::constructProperties`, `DeGrooteFregly2016Muscle::constructProperties`,
//! `CoordinateActuator::constructProperties`). Bodies, inertias, wrapping and markers are not
//! read: the muscle paths come from a function-based path set ([`super::paths`]).

use std::path::{Path, PathBuf};

use roxmltree::Node;

use super::xml::{child, describe, elements, set_objects, Source, XmlFile};
use crate::error::{Error, Result};

/// How a coordinate moves its joint (OpenSim's `Coordinate::MotionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    /// An angle [rad].
    Rotational,
    /// A distance [m].
    Translational,
    /// Neither: a `CustomJoint` axis that is a nonlinear function of the coordinate.
    Coupled,
}

/// A generalized coordinate of the model.
#[derive(Debug, Clone)]
pub struct Coordinate {
    /// Its name (unique in the model), e.g. `knee_angle_r`.
    pub name: String,
    /// The joint it belongs to, e.g. `walker_knee_r`.
    pub joint: String,
    /// Its absolute component path, `/jointset/<joint>/<name>`.
    pub path: String,
    /// Rotational or translational, from the joint (see [`MotionType`]).
    pub motion: MotionType,
    /// `default_value` [rad or m] (the value it keeps when locked).
    pub default_value: f64,
    /// `range` [rad or m].
    pub range: [f64; 2],
    /// `clamped`: whether the value is limited to the range.
    pub clamped: bool,
    /// `locked`: held at its default value.
    pub locked: bool,
    /// `prescribed` with a `prescribed_function`: a given function of time.
    pub prescribed: bool,
    /// `is_free_to_satisfy_constraints`: OpenSim counts it as dependent.
    pub free_to_satisfy_constraints: bool,
    /// Whether the joint's parent frame is (fixed to) ground: the coordinates that
    /// `ModOpAddResiduals` actuates.
    pub parent_is_ground: bool,
    /// The line of its `<Coordinate>` element.
    pub line: usize,
}

/// A `CoordinateCouplerConstraint`: q_dependent = scale_factor · (slope · q_independent +
/// intercept) (OpenSim's `CoordinateCouplerConstraint` with a `LinearFunction`, whose
/// `coefficients` are slope and intercept).
#[derive(Debug, Clone)]
pub struct Coupler {
    /// The constraint's name.
    pub name: String,
    /// The dependent coordinate's name.
    pub dependent: String,
    /// The independent coordinate's name.
    pub independent: String,
    /// Slope of the coupled-coordinates `LinearFunction`.
    pub slope: f64,
    /// Intercept of the coupled-coordinates `LinearFunction`.
    pub intercept: f64,
    /// `scale_factor`.
    pub scale_factor: f64,
    /// `isEnforced`: a coupler that is not enforced constrains nothing.
    pub enforced: bool,
    /// The line of its element.
    pub line: usize,
}

impl Coupler {
    /// q_dependent as a function of q_independent.
    pub fn value(&self, independent: f64) -> f64 {
        self.scale_factor * (self.slope * independent + self.intercept)
    }

    /// dq_dependent / dq_independent.
    pub fn derivative(&self) -> f64 {
        self.scale_factor * self.slope
    }
}

/// A `CoordinateActuator`: generalized force = optimal_force · control.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateActuator {
    /// Its name.
    pub name: String,
    /// The name of the coordinate it drives.
    pub coordinate: String,
    /// `optimal_force` [N·m or N per unit control].
    pub optimal_force: f64,
    /// `min_control`.
    pub min_control: f64,
    /// `max_control`.
    pub max_control: f64,
    /// `appliesForce`.
    pub applies_force: bool,
}

/// The properties every OpenSim muscle has (`OpenSim::Muscle` and its actuator bases).
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleBase {
    /// `appliesForce`.
    pub applies_force: bool,
    /// `min_control` (the class's default when omitted: see [`MuscleClass`]).
    pub min_control: f64,
    /// `max_control` (default 1).
    pub max_control: f64,
    /// `max_isometric_force` [N] (default 1000).
    pub max_isometric_force: f64,
    /// `optimal_fiber_length` [m] (default 0.1).
    pub optimal_fiber_length: f64,
    /// `tendon_slack_length` [m] (default 0.2).
    pub tendon_slack_length: f64,
    /// `pennation_angle_at_optimal` [rad] (default 0).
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
    /// `activation_time_constant` [s] (default 0.015).
    pub activation_time_constant: f64,
    /// `deactivation_time_constant` [s] (default 0.060).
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
        /// `activation_time_constant` [s] (default 0.010).
        activation_time_constant: f64,
        /// `deactivation_time_constant` [s] (default 0.040).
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
        /// `activation_time_constant` [s] (default 0.015).
        activation_time_constant: f64,
        /// `deactivation_time_constant` [s] (default 0.050).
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

/// A force element of the model that is neither a muscle nor a coordinate actuator (a
/// spring, a contact, a limit force…): not read, listed so that callers can say so.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherForce {
    /// Its class.
    pub class_name: String,
    /// Its name.
    pub name: String,
    /// The line of its element.
    pub line: usize,
}

/// How a coordinate's value follows from the free coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dependence {
    /// The free coordinate with this index in [`Model::free_coordinates`].
    Free(usize),
    /// Coupled (linearly) to free coordinate `free`: q = intercept + slope · q_free.
    Coupled {
        /// Index in [`Model::free_coordinates`].
        free: usize,
        /// q at q_free = 0.
        intercept: f64,
        /// dq/dq_free.
        slope: f64,
    },
    /// Locked at this value (its default value).
    Locked(f64),
    /// Prescribed by a function of time, or free to satisfy constraints that musco does not
    /// read: no value follows from the free coordinates.
    Unmodelled,
}

/// A joint (its coordinates are in [`Model::coordinates`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Its name.
    pub name: String,
    /// Its class, e.g. `CustomJoint` (`WeldJoint` once welded).
    pub class_name: String,
    /// The line of its element.
    pub line: usize,
}

/// An OpenSim model as musco reads it.
#[derive(Debug, Clone)]
pub struct Model {
    /// The `.osim` file.
    pub path: PathBuf,
    /// The `<Model name>`.
    pub name: String,
    /// The joints, in `JointSet` order.
    pub joints: Vec<Joint>,
    /// Every coordinate, in OpenSim's order (joints in `JointSet` order, each joint's
    /// coordinates in its own order).
    pub coordinates: Vec<Coordinate>,
    /// The coordinate couplers.
    pub couplers: Vec<Coupler>,
    /// The coordinate actuators, in `ForceSet` order (then those added by
    /// [`super::reserves`]).
    pub coordinate_actuators: Vec<CoordinateActuator>,
    /// The muscles, in `ForceSet` order.
    pub muscles: Vec<Muscle>,
    /// The other force elements (not read).
    pub other_forces: Vec<OtherForce>,
}

/// Joint classes whose coordinates all have one motion type, in OpenSim's order
/// (`<Class>.h`'s `constructCoordinate` calls).
const JOINT_MOTIONS: &[(&str, &[MotionType])] = {
    use MotionType::{Rotational as R, Translational as T};
    &[
        ("WeldJoint", &[]),
        ("PinJoint", &[R]),
        ("SliderJoint", &[T]),
        ("UniversalJoint", &[R, R]),
        ("BallJoint", &[R, R, R]),
        ("GimbalJoint", &[R, R, R]),
        ("EllipsoidJoint", &[R, R, R]),
        ("PlanarJoint", &[R, T, T]),
        ("FreeJoint", &[R, R, R, T, T, T]),
        ("ScapulothoracicJoint", &[R, R, R, R]),
    ]
};

/// Element classes of a `ForceSet` that are muscles (or path actuators) musco cannot read.
fn is_other_muscle(class_name: &str) -> bool {
    class_name.ends_with("Muscle")
        || class_name.contains("Muscle_")
        || matches!(class_name, "PathActuator" | "McKibbenActuator")
}

impl Model {
    /// Reads an OpenSim 4.x `.osim` file.
    pub fn read(path: &Path) -> Result<Model> {
        let file = XmlFile::read(path)?;
        let source = file.parse()?;
        let root = source.document.root_element();
        let model = child(root, "Model")
            .ok_or_else(|| source.error(root, "no <Model> element: this is not a model file"))?;
        let mut result = Model {
            path: path.to_path_buf(),
            name: model.attribute("name").unwrap_or("").to_string(),
            joints: Vec::new(),
            coordinates: Vec::new(),
            couplers: Vec::new(),
            coordinate_actuators: Vec::new(),
            muscles: Vec::new(),
            other_forces: Vec::new(),
        };
        if let Some(set) = child(model, "JointSet") {
            for joint in set_objects(set) {
                read_joint(&source, joint, &mut result)?;
            }
        }
        for (i, c) in result.coordinates.iter().enumerate() {
            if let Some(first) = result.coordinates[..i].iter().find(|o| o.name == c.name) {
                return Err(Error::DataFile {
                    path: path.to_path_buf(),
                    line: Some(c.line),
                    message: format!(
                        "coordinate '{}' is defined twice (also in joint '{}', line {}); \
                         coordinate names must be unique",
                        c.name, first.joint, first.line
                    ),
                });
            }
        }
        if let Some(set) = child(model, "ConstraintSet") {
            for constraint in set_objects(set) {
                if constraint.tag_name().name() == "CoordinateCouplerConstraint" {
                    let coupler = read_coupler(&source, constraint, &result)?;
                    result.couplers.push(coupler);
                }
            }
        }
        if let Some(set) = child(model, "ForceSet") {
            for force in set_objects(set) {
                read_force(&source, force, &mut result)?;
            }
        }
        result.check_couplers()?;
        Ok(result)
    }

    /// The index of the coordinate with this name or absolute path.
    pub fn coordinate(&self, name_or_path: &str) -> Option<usize> {
        self.coordinates
            .iter()
            .position(|c| c.name == name_or_path || c.path == name_or_path)
    }

    /// The enforced coupler whose dependent coordinate this is.
    pub fn coupler_of(&self, coordinate: &str) -> Option<&Coupler> {
        self.couplers
            .iter()
            .find(|k| k.enforced && k.dependent == coordinate)
    }

    /// Whether OpenSim counts the coordinate as constrained (`Coordinate::isConstrained`:
    /// locked, prescribed, or dependent through a coupler or `is_free_to_satisfy_constraints`).
    pub fn is_constrained(&self, index: usize) -> bool {
        let c = &self.coordinates[index];
        c.locked
            || c.prescribed
            || c.free_to_satisfy_constraints
            || self.coupler_of(&c.name).is_some()
    }

    /// The free coordinates (indices into [`Model::coordinates`]), in OpenSim's order: the
    /// degrees of freedom of the moment balance.
    pub fn free_coordinates(&self) -> Vec<usize> {
        (0..self.coordinates.len())
            .filter(|&i| !self.is_constrained(i))
            .collect()
    }

    /// How every coordinate follows from the free coordinates, in [`Model::coordinates`]
    /// order.
    pub fn dependences(&self) -> Vec<Dependence> {
        let free = self.free_coordinates();
        let free_index = |name: &str| free.iter().position(|&i| self.coordinates[i].name == name);
        self.coordinates
            .iter()
            .map(|c| {
                if let Some(j) = free_index(&c.name) {
                    Dependence::Free(j)
                } else if c.locked {
                    Dependence::Locked(c.default_value)
                } else if let Some(k) = self.coupler_of(&c.name) {
                    match free_index(&k.independent) {
                        Some(j) => Dependence::Coupled {
                            free: j,
                            intercept: k.value(0.0),
                            slope: k.derivative(),
                        },
                        None => Dependence::Unmodelled, // refused by check_couplers
                    }
                } else {
                    Dependence::Unmodelled
                }
            })
            .collect()
    }

    /// Replaces these joints with welds, as OpenSim's `ModOpReplaceJointsWithWelds`
    /// (`ModelFactory::replaceJointWithWeldJoint`) does: their coordinates disappear.
    pub fn weld_joints(&mut self, joints: &[&str]) -> Result<()> {
        // Check every joint first, so that a refused weld leaves the model as it was.
        for &name in joints {
            if !self.joints.iter().any(|j| j.name == name) {
                return Err(Error::invalid(
                    "weld_joints",
                    format!(
                        "{} has no joint '{name}' to weld; its joints are {}",
                        self.path.display(),
                        self.joints
                            .iter()
                            .map(|j| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
            for coordinate in self.coordinates.iter().filter(|c| c.joint == name) {
                let coupler = self
                    .couplers
                    .iter()
                    .find(|k| k.dependent == coordinate.name || k.independent == coordinate.name);
                if let Some(k) = coupler {
                    return Err(self.error_at(
                        k.line,
                        format!(
                            "coupler '{}' uses coordinate '{}' of joint '{name}', which is to \
                             be welded; do not weld '{name}'",
                            k.name, coordinate.name
                        ),
                    ));
                }
                if let Some(a) = self
                    .coordinate_actuators
                    .iter()
                    .find(|a| a.coordinate == coordinate.name)
                {
                    return Err(Error::invalid(
                        "weld_joints",
                        format!(
                            "{}: coordinate actuator '{}' drives '{}' of joint '{name}', which \
                             is to be welded; do not weld '{name}'",
                            self.path.display(),
                            a.name,
                            coordinate.name
                        ),
                    ));
                }
            }
        }
        for joint in self
            .joints
            .iter_mut()
            .filter(|j| joints.contains(&j.name.as_str()))
        {
            joint.class_name = "WeldJoint".into();
        }
        self.coordinates
            .retain(|c| !joints.contains(&c.joint.as_str()));
        Ok(())
    }

    /// Bad input at a line of the `.osim` file.
    pub(super) fn error_at(&self, line: usize, message: String) -> Error {
        Error::DataFile {
            path: self.path.clone(),
            line: Some(line),
            message,
        }
    }

    /// Every enforced coupler couples a dependent coordinate to a free one, and no
    /// coordinate depends on two couplers.
    fn check_couplers(&self) -> Result<()> {
        for k in self.couplers.iter().filter(|k| k.enforced) {
            let twice = self
                .couplers
                .iter()
                .filter(|o| o.enforced && o.dependent == k.dependent)
                .count();
            if twice > 1 {
                return Err(self.error_at(
                    k.line,
                    format!(
                        "coordinate '{}' is the dependent coordinate of {twice} couplers; \
                         keep one",
                        k.dependent
                    ),
                ));
            }
            let constrained = self
                .coordinate(&k.independent)
                .is_some_and(|i| self.is_constrained(i));
            if constrained {
                return Err(self.error_at(
                    k.line,
                    format!(
                        "coupler '{}' makes '{}' depend on '{}', which is itself locked, \
                         prescribed or coupled; musco reads couplers whose independent \
                         coordinate is free",
                        k.name, k.dependent, k.independent
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Reads one joint's coordinates into `model`.
fn read_joint(source: &Source, joint: Node, model: &mut Model) -> Result<()> {
    let class_name = joint.tag_name().name();
    let name = joint
        .attribute("name")
        .ok_or_else(|| source.error(joint, format!("<{class_name}> has no name")))?;
    let listed: Vec<Node> = child(joint, "coordinates")
        .into_iter()
        .flat_map(elements)
        .filter(|c| c.tag_name().name() == "Coordinate")
        .collect();
    let motions: Vec<(Node, MotionType)> = if class_name == "CustomJoint" {
        custom_joint_motions(source, joint, &listed)?
    } else if let Some((_, motions)) = JOINT_MOTIONS.iter().find(|(c, _)| *c == class_name) {
        if listed.len() != motions.len() {
            return Err(source.error(
                joint,
                format!(
                    "{} lists {} coordinates; a {class_name} has {}",
                    describe(joint),
                    listed.len(),
                    motions.len()
                ),
            ));
        }
        listed
            .iter()
            .copied()
            .zip(motions.iter().copied())
            .collect()
    } else {
        return Err(source.error(
            joint,
            format!(
                "{}: musco does not read joints of class {class_name}; it reads CustomJoint \
                 and {}",
                describe(joint),
                JOINT_MOTIONS
                    .iter()
                    .map(|(c, _)| *c)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    let parent_is_ground = parent_is_ground(source, joint)?;
    for (element, motion) in motions {
        let coordinate_name = element
            .attribute("name")
            .ok_or_else(|| source.error(element, "<Coordinate> has no name"))?;
        let range = source.numbers(element, "range")?;
        let range = match range.as_slice() {
            [] => [-10.0, 10.0],
            [low, high] => [*low, *high],
            _ => {
                return Err(source.error(
                    element,
                    format!(
                        "<range> of {} must be two numbers, got {}",
                        describe(element),
                        range.len()
                    ),
                ))
            }
        };
        let has_function =
            child(element, "prescribed_function").is_some_and(|f| elements(f).next().is_some());
        model.coordinates.push(Coordinate {
            name: coordinate_name.to_string(),
            joint: name.to_string(),
            path: format!("/jointset/{name}/{coordinate_name}"),
            motion,
            default_value: source.number(element, "default_value", 0.0)?,
            range,
            clamped: source.flag(element, "clamped", false)?,
            locked: source.flag(element, "locked", false)?,
            prescribed: source.flag(element, "prescribed", false)? && has_function,
            free_to_satisfy_constraints: source.flag(
                element,
                "is_free_to_satisfy_constraints",
                false,
            )?,
            parent_is_ground,
            line: source.line(element),
        });
    }
    model.joints.push(Joint {
        name: name.to_string(),
        class_name: class_name.to_string(),
        line: source.line(joint),
    });
    Ok(())
}

/// A `CustomJoint`'s coordinates in the order of its `SpatialTransform` (OpenSim reorders
/// them so), each with the motion type `CustomJoint::constructCoordinates` gives it: the
/// last of its axes on which it acts through a `LinearFunction` of slope ±1 decides
/// (rotation1–3: rotational, translation1–3: translational); acting only through other
/// functions makes it coupled.
fn custom_joint_motions<'n, 'a>(
    source: &Source,
    joint: Node<'n, 'a>,
    listed: &[Node<'n, 'a>],
) -> Result<Vec<(Node<'n, 'a>, MotionType)>> {
    const AXES: [&str; 6] = [
        "rotation1",
        "rotation2",
        "rotation3",
        "translation1",
        "translation2",
        "translation3",
    ];
    let transform = child(joint, "SpatialTransform").ok_or_else(|| {
        source.error(
            joint,
            format!("{} has no <SpatialTransform>", describe(joint)),
        )
    })?;
    let mut axes: Vec<(Vec<String>, Option<Node>)> = vec![(Vec::new(), None); 6];
    for axis in elements(transform).filter(|a| a.tag_name().name() == "TransformAxis") {
        let Some(k) = AXES.iter().position(|n| Some(*n) == axis.attribute("name")) else {
            return Err(source.error(
                axis,
                format!(
                    "{}: a TransformAxis is named rotation1–3 or translation1–3",
                    describe(axis)
                ),
            ));
        };
        let names = source
            .text(axis, "coordinates")
            .map(|(t, _)| t.split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let function =
            elements(axis).find(|e| !matches!(e.tag_name().name(), "coordinates" | "axis"));
        axes[k] = (names, function);
    }
    let mut order: Vec<String> = Vec::new();
    for (names, _) in &axes {
        for n in names {
            if !order.contains(n) {
                order.push(n.clone());
            }
        }
    }
    let mut result = Vec::new();
    for name in &order {
        let element = listed
            .iter()
            .find(|c| c.attribute("name") == Some(name.as_str()))
            .ok_or_else(|| {
                source.error(
                    transform,
                    format!(
                        "the SpatialTransform of {} uses coordinate '{name}', which its \
                         <coordinates> does not list",
                        describe(joint)
                    ),
                )
            })?;
        let mut motion = None;
        for (k, (names, function)) in axes.iter().enumerate() {
            let Some(function) = function.filter(|_| names.contains(name)) else {
                continue;
            };
            let unit_slope = function.tag_name().name() == "LinearFunction"
                && matches!(source.numbers(function, "coefficients")?.first(), Some(s) if s.abs() == 1.0);
            if unit_slope {
                motion = Some(if k < 3 {
                    MotionType::Rotational
                } else {
                    MotionType::Translational
                });
            } else if motion.is_none() {
                motion = Some(MotionType::Coupled);
            }
        }
        let motion = motion.ok_or_else(|| {
            source.error(
                *element,
                format!(
                    "coordinate '{name}' of {} moves no axis of its SpatialTransform through \
                     a function",
                    describe(joint)
                ),
            )
        })?;
        result.push((*element, motion));
    }
    if let Some(extra) = listed.iter().find(|c| {
        !order
            .iter()
            .any(|n| Some(n.as_str()) == c.attribute("name"))
    }) {
        return Err(source.error(
            *extra,
            format!(
                "coordinate {} of {} moves no axis of its SpatialTransform",
                describe(*extra),
                describe(joint)
            ),
        ));
    }
    Ok(result)
}

/// Whether the joint's parent frame resolves to ground (`Frame::findBaseFrame` is
/// `Ground`): the frame named by `socket_parent_frame`, followed through the joint's own
/// offset frames (`<frames>`).
fn parent_is_ground(source: &Source, joint: Node) -> Result<bool> {
    let (mut frame, _) = source.text(joint, "socket_parent_frame").ok_or_else(|| {
        source.error(
            joint,
            format!(
                "{} has no <socket_parent_frame> (an OpenSim 4 joint names its parent frame)",
                describe(joint)
            ),
        )
    })?;
    let offsets: Vec<Node> = child(joint, "frames")
        .into_iter()
        .flat_map(elements)
        .collect();
    for _ in 0..=offsets.len() {
        let local = frame.trim_start_matches("./");
        match offsets.iter().find(|f| f.attribute("name") == Some(local)) {
            Some(offset) => {
                frame = source.text(*offset, "socket_parent").map_or("", |(t, _)| t);
            }
            None => return Ok(frame.rsplit('/').next() == Some("ground")),
        }
    }
    Err(source.error(
        joint,
        format!(
            "the offset frames of {} name each other in a loop",
            describe(joint)
        ),
    ))
}

fn read_coupler(source: &Source, element: Node, model: &Model) -> Result<Coupler> {
    let name = element.attribute("name").unwrap_or("").to_string();
    let what = describe(element);
    let coordinate = |tag: &str| -> Result<String> {
        let (text, node) = source
            .text(element, tag)
            .ok_or_else(|| source.error(element, format!("{what} has no <{tag}>")))?;
        let names: Vec<&str> = text.split_whitespace().collect();
        let [one] = names.as_slice() else {
            return Err(source.error(
                node,
                format!(
                    "<{tag}> of {what} names {} coordinates; musco reads couplers of one \
                     independent and one dependent coordinate",
                    names.len()
                ),
            ));
        };
        if model.coordinate(one).is_none() {
            return Err(source.error(
                node,
                format!("<{tag}> of {what} names '{one}', which is not a coordinate of the model"),
            ));
        }
        Ok(one.to_string())
    };
    let dependent = coordinate("dependent_coordinate_name")?;
    let independent = coordinate("independent_coordinate_names")?;
    let function = child(element, "coupled_coordinates_function")
        .and_then(|f| elements(f).next())
        .ok_or_else(|| {
            source.error(
                element,
                format!("{what} has no <coupled_coordinates_function>"),
            )
        })?;
    if function.tag_name().name() != "LinearFunction" {
        return Err(source.error(
            function,
            format!(
                "the coupled-coordinates function of {what} is a {}; musco reads couplers \
                 with a LinearFunction",
                function.tag_name().name()
            ),
        ));
    }
    let coefficients = source.numbers(function, "coefficients")?;
    let [slope, intercept] = coefficients[..] else {
        return Err(source.error(
            function,
            format!(
                "the LinearFunction of {what} must have two coefficients (slope, intercept), \
                 got {}",
                coefficients.len()
            ),
        ));
    };
    Ok(Coupler {
        name,
        dependent,
        independent,
        slope,
        intercept,
        scale_factor: source.number(element, "scale_factor", 1.0)?,
        enforced: source.flag(element, "isEnforced", true)?,
        line: source.line(element),
    })
}

fn read_force(source: &Source, element: Node, model: &mut Model) -> Result<()> {
    let class_name = element.tag_name().name();
    let name = element.attribute("name").unwrap_or("").to_string();
    let line = source.line(element);
    match class_name {
        "CoordinateActuator" => {
            let (coordinate, node) = source.text(element, "coordinate").ok_or_else(|| {
                source.error(
                    element,
                    format!("{} names no <coordinate>", describe(element)),
                )
            })?;
            if model.coordinate(coordinate).is_none() {
                return Err(source.error(
                    node,
                    format!(
                        "{} drives '{coordinate}', which is not a coordinate of the model",
                        describe(element)
                    ),
                ));
            }
            model.coordinate_actuators.push(CoordinateActuator {
                name,
                coordinate: coordinate.to_string(),
                optimal_force: source.number(element, "optimal_force", 1.0)?,
                min_control: source.number(element, "min_control", f64::NEG_INFINITY)?,
                max_control: source.number(element, "max_control", f64::INFINITY)?,
                applies_force: source.flag(element, "appliesForce", true)?,
            });
        }
        "Millard2012EquilibriumMuscle" | "Thelen2003Muscle" | "DeGrooteFregly2016Muscle" => {
            model.muscles.push(read_muscle(source, element)?);
        }
        _ if is_other_muscle(class_name) => {
            return Err(source.error(
                element,
                format!(
                    "muscle '{name}' is a {class_name}; musco reads \
                     Millard2012EquilibriumMuscle, Thelen2003Muscle and \
                     DeGrooteFregly2016Muscle (as De Groote–Fregly muscles); change its class \
                     to one of them or remove it"
                ),
            ))
        }
        _ => model.other_forces.push(OtherForce {
            class_name: class_name.to_string(),
            name,
            line,
        }),
    }
    Ok(())
}

fn read_muscle(source: &Source, element: Node) -> Result<Muscle> {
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
