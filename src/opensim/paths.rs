//! Function-based muscle paths: OpenSim's `FunctionBasedPathSet` file (one
//! `FunctionBasedPath` per muscle, its length a [`MultivariatePolynomial`] of 1–6
//! coordinates), and the muscle geometry of a model built from it: length, lengthening
//! speed and moment arms about the free coordinates, through the coordinate couplers.
//!
//! With q the values of the path's coordinates, OpenSim's `FunctionBasedPath` (opensim-core
//! 4.6, `FunctionBasedPath.cpp`) gives l = l(q), the moment arm about its coordinate k as
//! rₖ = −∂l/∂qₖ (the principle of virtual work; Sherman, Seth & Delp 2013, "What is a moment
//! arm? Calculating muscle effectiveness in biomechanical models using generalized
//! coordinates", Proc. ASME IDETC, DETC2013-13633) and the lengthening speed
//! v = Σₖ ∂l/∂qₖ q̇ₖ. A path coordinate that is coupled, q_d = c + s·q_j
//! ([`super::model::Coupler`]), moves with the free coordinate j: its value is c + s·q_j, its
//! speed s·q̇_j, and it adds −∂l/∂q_d · s to the moment arm about j (the chain rule; the
//! generalized force on q_d reaches q_j through the coupler). A locked coordinate keeps its
//! default value and moves nothing.

use std::path::{Path, PathBuf};

use super::model::{Dependence, Model};
use super::polynomial::{MultivariatePolynomial, MAX_DIMENSION};
use roxmltree::Node;

use super::xml::{child, describe, elements, set_objects, Source, XmlFile};
use crate::error::{Error, Result};

/// One `FunctionBasedPath` of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct FunctionBasedPath {
    /// The muscle it belongs to (its `name`, `/forceset/<muscle>`, without the prefix).
    pub muscle: String,
    /// `coordinate_paths`: the polynomial's variables, in order.
    pub coordinate_paths: Vec<String>,
    /// The line of `<coordinate_paths>`.
    pub coordinate_paths_line: usize,
    /// `length_function` (m).
    pub length: MultivariatePolynomial,
    /// The line of its element.
    pub line: usize,
}

/// A `FunctionBasedPathSet` file (what `ModOpReplacePathsWithFunctionBasedPaths` reads).
#[derive(Debug, Clone, PartialEq)]
pub struct FunctionBasedPathSet {
    /// The file.
    pub path: PathBuf,
    /// Its paths, in file order.
    pub paths: Vec<FunctionBasedPath>,
}

impl FunctionBasedPathSet {
    /// Reads a `FunctionBasedPathSet` XML file.
    pub fn read(path: &Path) -> Result<Self> {
        let file = XmlFile::read(path)?;
        let source = file.parse()?;
        let root = source.document.root_element();
        let set = elements(root)
            .find(|e| e.tag_name().name() == "Set_FunctionBasedPath_")
            .ok_or_else(|| {
                source.error(
                    root,
                    "no <Set_FunctionBasedPath_> element: this is not a FunctionBasedPathSet \
                     file (OpenSim's PolynomialPathFitter writes one)",
                )
            })?;
        let mut paths: Vec<FunctionBasedPath> = Vec::new();
        for element in set_objects(set) {
            let what = describe(element);
            if element.tag_name().name() != "FunctionBasedPath" {
                return Err(source.error(
                    element,
                    format!("{what} in a FunctionBasedPathSet: only FunctionBasedPath elements belong here"),
                ));
            }
            let name = element.attribute("name").unwrap_or("");
            let muscle = name
                .strip_prefix("/forceset/")
                .or_else(|| name.strip_prefix("forceset/"))
                .unwrap_or(name);
            if muscle.is_empty() || muscle.contains('/') {
                return Err(source.error(
                    element,
                    format!("{what}: the name must be the muscle's path, /forceset/<muscle>"),
                ));
            }
            if let Some(first) = paths.iter().find(|p| p.muscle == muscle) {
                return Err(source.error(
                    element,
                    format!(
                        "a second path for muscle '{muscle}' (the first is on line {}); keep one",
                        first.line
                    ),
                ));
            }
            paths.push(read_path(&source, element, muscle)?);
        }
        Ok(FunctionBasedPathSet {
            path: path.to_path_buf(),
            paths,
        })
    }

    /// The `FunctionBasedPath`s that the muscles of an `.osim` file hold themselves (a model
    /// that `ModOpReplacePathsWithFunctionBasedPaths` processed and OpenSim saved); muscles
    /// with other paths are left out.
    pub fn read_from_model(path: &Path) -> Result<Self> {
        let file = XmlFile::read(path)?;
        let source = file.parse()?;
        let forces = child(source.document.root_element(), "Model")
            .and_then(|model| child(model, "ForceSet"));
        let mut paths = Vec::new();
        for force in forces.into_iter().flat_map(set_objects) {
            let inline = elements(force).find(|e| e.tag_name().name() == "FunctionBasedPath");
            if let Some(element) = inline {
                let muscle = force.attribute("name").unwrap_or("");
                paths.push(read_path(&source, element, muscle)?);
            }
        }
        Ok(FunctionBasedPathSet {
            path: path.to_path_buf(),
            paths,
        })
    }
}

/// One `FunctionBasedPath` element, the path of `muscle`.
fn read_path(source: &Source, element: Node, muscle: &str) -> Result<FunctionBasedPath> {
    let what = match element.attribute("name") {
        Some(name) if name.ends_with(muscle) => describe(element),
        _ => format!("{} of muscle '{muscle}'", describe(element)),
    };
    for tag in ["moment_arm_functions", "lengthening_speed_function"] {
        if let Some(node) = child(element, tag).filter(|n| elements(*n).next().is_some()) {
            return Err(source.error(
                node,
                format!(
                    "{what} gives <{tag}>; musco derives moment arms and lengthening \
                         speeds from <length_function> exactly, so remove <{tag}>"
                ),
            ));
        }
    }
    let (coordinate_paths, coordinate_paths_line) = match source.text(element, "coordinate_paths") {
        Some((text, node)) => (
            text.split_whitespace()
                .map(String::from)
                .collect::<Vec<_>>(),
            source.line(node),
        ),
        None => (Vec::new(), source.line(element)),
    };
    if coordinate_paths.is_empty() {
        return Err(source.error(
            element,
            format!(
                "{what} names no <coordinate_paths>; a path depends on at least one coordinate"
            ),
        ));
    }
    if let Some((_, twice)) = coordinate_paths
        .iter()
        .enumerate()
        .find(|(i, c)| coordinate_paths[..*i].contains(c))
    {
        return Err(source.error(
            element,
            format!("<coordinate_paths> of {what} names '{twice}' twice"),
        ));
    }
    let function = child(element, "length_function")
        .and_then(|f| elements(f).next())
        .ok_or_else(|| source.error(element, format!("{what} has no <length_function>")))?;
    if function.tag_name().name() != "MultivariatePolynomialFunction" {
        return Err(source.error(
            function,
            format!(
                "the length function of {what} is a {}; musco reads \
                     MultivariatePolynomialFunction length functions",
                function.tag_name().name()
            ),
        ));
    }
    let dimension = source.integer(function, "dimension", 0)?;
    let order = source.integer(function, "order", 0)?;
    let coefficients = source.numbers(function, "coefficients")?;
    let fault = |tag: &str, message: String| {
        let node = child(function, tag).unwrap_or(function);
        source.error(
            node,
            format!("<{tag}> of the length function of {what}: {message}"),
        )
    };
    if dimension != coordinate_paths.len() as i64 {
        return Err(fault(
            "dimension",
            format!(
                "the polynomial has dimension {dimension} but the path names {} \
                     coordinates ({}); make them agree",
                coordinate_paths.len(),
                coordinate_paths.join(" ")
            ),
        ));
    }
    let (Ok(dimension), Ok(order)) = (usize::try_from(dimension), usize::try_from(order)) else {
        return Err(fault("order", format!("must not be negative, got {order}")));
    };
    let length =
        MultivariatePolynomial::new(dimension, order, &coefficients).map_err(|e| match e {
            Error::InvalidParameter { field, reason } => fault(&field, reason),
            other => other,
        })?;
    Ok(FunctionBasedPath {
        muscle: muscle.to_string(),
        coordinate_paths,
        coordinate_paths_line,
        length,
        line: source.line(element),
    })
}

/// A polynomial variable: intercept + slope · q_free (no free coordinate: a constant).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Argument {
    free: Option<usize>,
    intercept: f64,
    slope: f64,
    /// Where its moment arm goes in [`MusclePath::spanned`].
    slot: usize,
}

#[derive(Debug, Clone, PartialEq)]
struct MusclePath {
    length: MultivariatePolynomial,
    arguments: Vec<Argument>,
    /// The free coordinates the path moves with, ascending.
    spanned: Vec<usize>,
}

/// The most free coordinates a muscle's path can span, from either source: a polynomial has
/// at most [`MAX_DIMENSION`] variables, but OpenSim's MuscleAnalysis gives wrapping paths
/// moment arms about more (the walking model's `gaslat_r`: eight, pelvis and hip included;
/// `docs/opensim.md`).
pub const MAX_SPANNED: usize = 16;

/// A muscle's path at one configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathState {
    /// Muscle–tendon length l (m).
    pub length: f64,
    /// Lengthening speed dl/dt [m/s].
    pub lengthening_speed: f64,
    /// Moment arms about the spanned free coordinates ([`MuscleGeometry::spanned`], same
    /// order) [m per rad or m per m]; the rest are zero.
    pub moment_arms: [f64; MAX_SPANNED],
}

/// The paths of every muscle of a model, evaluated from the values and speeds of its free
/// coordinates ([`Model::free_coordinates`] order).
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleGeometry {
    names: Vec<String>,
    paths: Vec<MusclePath>,
    free_count: usize,
}

impl MuscleGeometry {
    /// Each muscle of `model` with its path from `set` (a path set file, as
    /// `ModOpReplacePathsWithFunctionBasedPaths` assigns them, or the model's own paths,
    /// [`FunctionBasedPathSet::read_from_model`]). Every muscle needs a path and
    /// every path a muscle; each path's coordinates must be coordinates of the model that are
    /// free, coupled to a free one, or locked.
    pub fn new(model: &Model, set: &FunctionBasedPathSet) -> Result<Self> {
        let at = |line: usize, message: String| Error::DataFile {
            path: set.path.clone(),
            line: Some(line),
            message,
        };
        if let Some(orphan) = set
            .paths
            .iter()
            .find(|p| !model.muscles.iter().any(|m| m.name == p.muscle))
        {
            let kind = if model
                .coordinate_actuators
                .iter()
                .any(|a| a.name == orphan.muscle)
            {
                "is a coordinate actuator, which has no path"
            } else {
                "is not a muscle of the model"
            };
            return Err(at(
                orphan.line,
                format!(
                    "the path for '{}' belongs to no muscle: '{}' {kind} ({}); remove the path \
                     or use the path set made for this model",
                    orphan.muscle,
                    orphan.muscle,
                    model.path.display()
                ),
            ));
        }
        let dependences = model.dependences();
        let mut paths = Vec::with_capacity(model.muscles.len());
        for muscle in &model.muscles {
            let Some(path) = set.paths.iter().find(|p| p.muscle == muscle.name) else {
                let (element, line) = muscle
                    .path_element
                    .clone()
                    .unwrap_or_else(|| ("no path element".into(), muscle.line));
                if element == "FunctionBasedPath" {
                    return Err(model.error_at(
                        line,
                        format!(
                            "muscle '{}' has its own FunctionBasedPath in the model but none in \
                             {}; use the model's own paths, or add this muscle's to that file",
                            muscle.name,
                            set.path.display()
                        ),
                    ));
                }
                return Err(model.error_at(
                    line,
                    format!(
                        "muscle '{}' ({}) has a {element}, which musco does not evaluate, and no \
                         path in {}; musco reads \
                         muscle paths as functions of the coordinates: export a \
                         FunctionBasedPath for it (OpenSim's PolynomialPathFitter writes a \
                         FunctionBasedPathSet file), or OpenSim's MuscleAnalysis tables \
                         (*_Length.sto and *_MomentArm_<coordinate>.sto)",
                        muscle.name,
                        muscle.class_name,
                        set.path.display(),
                    ),
                ));
            };
            let mut arguments = Vec::with_capacity(path.coordinate_paths.len());
            for coordinate_path in &path.coordinate_paths {
                let index = model.coordinate(coordinate_path).ok_or_else(|| {
                    at(
                        path.coordinate_paths_line,
                        format!(
                            "the path of muscle '{}' depends on coordinate '{coordinate_path}', \
                             which is not in the model {} (or is in a welded joint); use the \
                             path set made for this model",
                            muscle.name,
                            model.path.display()
                        ),
                    )
                })?;
                let (free, intercept, slope) = match dependences[index] {
                    Dependence::Free(j) => (Some(j), 0.0, 1.0),
                    Dependence::Coupled {
                        free,
                        intercept,
                        slope,
                    } => (Some(free), intercept, slope),
                    Dependence::Locked(value) => (None, value, 0.0),
                    Dependence::Unmodelled => {
                        return Err(at(
                            path.coordinate_paths_line,
                            format!(
                                "the path of muscle '{}' depends on coordinate \
                                 '{coordinate_path}', which is prescribed (or free to \
                                 satisfy constraints) in the model; musco needs it free, \
                                 coupled or locked",
                                muscle.name
                            ),
                        ))
                    }
                };
                arguments.push(Argument {
                    free,
                    intercept,
                    slope,
                    slot: 0,
                });
            }
            let mut spanned: Vec<usize> = arguments.iter().filter_map(|a| a.free).collect();
            spanned.sort_unstable();
            spanned.dedup();
            for a in &mut arguments {
                if let Some(j) = a.free {
                    a.slot = spanned.iter().position(|&s| s == j).unwrap_or(0);
                }
            }
            paths.push(MusclePath {
                length: path.length.clone(),
                arguments,
                spanned,
            });
        }
        Ok(MuscleGeometry {
            names: model.muscles.iter().map(|m| m.name.clone()).collect(),
            paths,
            free_count: model.free_coordinates().len(),
        })
    }

    /// The muscles' names, in the model's order.
    pub fn muscle_names(&self) -> &[String] {
        &self.names
    }

    /// The number of free coordinates the geometry is evaluated at.
    pub fn free_coordinate_count(&self) -> usize {
        self.free_count
    }

    /// The free coordinates (indices into [`Model::free_coordinates`]) that muscle `muscle`'s
    /// path moves with, ascending: the only ones about which it has a moment arm.
    pub fn spanned(&self, muscle: usize) -> &[usize] {
        &self.paths[muscle].spanned
    }

    /// Muscle `muscle`'s path at free-coordinate values `q` and speeds `speeds` (both in
    /// [`Model::free_coordinates`] order). No allocation.
    pub fn evaluate(&self, muscle: usize, q: &[f64], speeds: &[f64]) -> PathState {
        let path = &self.paths[muscle];
        let n = path.arguments.len();
        let mut x = [0.0; MAX_DIMENSION];
        let mut x_speed = [0.0; MAX_DIMENSION];
        for (k, a) in path.arguments.iter().enumerate() {
            (x[k], x_speed[k]) = match a.free {
                Some(j) => (a.intercept + a.slope * q[j], a.slope * speeds[j]),
                None => (a.intercept, 0.0),
            };
        }
        let mut gradient = [0.0; MAX_DIMENSION];
        let length = path.length.value_and_gradient(&x[..n], &mut gradient[..n]);
        let mut state = PathState {
            length,
            ..PathState::default()
        };
        for (k, a) in path.arguments.iter().enumerate() {
            state.lengthening_speed += gradient[k] * x_speed[k];
            if a.free.is_some() {
                state.moment_arms[a.slot] -= gradient[k] * a.slope;
            }
        }
        state
    }

    /// The moment arm of muscle `muscle` about free coordinate `free` in `state` (zero for a
    /// coordinate its path does not span).
    pub fn moment_arm(&self, muscle: usize, state: &PathState, free: usize) -> f64 {
        self.paths[muscle]
            .spanned
            .iter()
            .position(|&j| j == free)
            .map_or(0.0, |slot| state.moment_arms[slot])
    }
}
