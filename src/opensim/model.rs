//! The `.osim` reader: an OpenSim 4.x model's coordinates (with their joints and whether they
//! are free, locked, prescribed or coupled), its `CoordinateCouplerConstraint`s, its
//! `CoordinateActuator`s and its muscles, each property read with OpenSim's default for its
//! class when the file omits it (opensim-core 4.6: `Coordinate::constructProperties`,
//! `Muscle::constructProperties`, `Millard2012EquilibriumMuscle::constructProperties`,
//! `Thelen2003Muscle::constructProperties`, `DeGrooteFregly2016Muscle::constructProperties`,
//! `CoordinateActuator::constructProperties`; joints in `joints.rs`, muscles in
//! [`super::muscles`]). Bodies, inertias, wrapping and markers are not read: the muscle paths
//! come from function-based paths ([`super::paths`]).

use std::path::{Path, PathBuf};

use roxmltree::Node;

use super::joints::read_joint;
use super::muscles::{is_other_muscle, read_muscle, Muscle};
use super::xml::{child, describe, elements, set_objects, Source, XmlFile};
use crate::error::{Error, Result};

/// How a coordinate moves its joint (OpenSim's `Coordinate::MotionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    /// An angle (rad).
    Rotational,
    /// A distance (m).
    Translational,
    /// Neither: a `CustomJoint` axis that is a nonlinear function of the coordinate.
    Coupled,
}

/// A generalized coordinate of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// Its name (unique in the model), e.g. `knee_angle_r`.
    pub name: String,
    /// The joint it belongs to, e.g. `walker_knee_r`.
    pub joint: String,
    /// Its absolute component path, `/jointset/<joint>/<name>`.
    pub path: String,
    /// Rotational or translational, from the joint (see [`MotionType`]).
    pub motion: MotionType,
    /// `default_value` (rad or m) (the value it keeps when locked).
    pub default_value: f64,
    /// `range` (rad or m).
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
#[derive(Debug, Clone, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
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
            // OpenSim requires the names in a set to be unique; a force given twice would
            // otherwise reach the problem as two muscles or actuators of one name.
            let mut seen: Vec<(&str, usize)> = Vec::new();
            for force in set_objects(set) {
                let name = force.attribute("name").unwrap_or("");
                if let Some(&(_, first)) = seen.iter().find(|(n, _)| !name.is_empty() && *n == name)
                {
                    return Err(source.error(
                        force,
                        format!(
                            "{} is the second force named '{name}' (the first is at line \
                             {first}); names in a ForceSet must be unique: rename or remove one",
                            describe(force)
                        ),
                    ));
                }
                seen.push((name, source.line(force)));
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
