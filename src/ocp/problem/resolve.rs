//! Reading a problem file: the one schema of [`super::file`] parsed (with `--set` overrides),
//! older dialects refused with their renames, and the file resolved to a [`Problem`] in SI
//! units and radians (data tables read, splines fitted) and validated, every error located on
//! its key's line.

use std::path::Path;

use crate::error::{number, require_positive, Error, Result};
use crate::io::problem_file;
use crate::limits::Limits;
use crate::muscle::TendonCompliance;
use crate::numerics::spline::CubicSpline;
use crate::ocp::problem::equilibrium::static_equilibrium;
use crate::ocp::problem::file::{
    self, InitialActivation, JointSpec, KinematicsSpec, MeshSpec, MomentSpec, ProblemFile,
};
use crate::ocp::problem::kinematics::{read_table, Trajectory};
use crate::ocp::problem::opensim_file::{resolve_opensim, OpenSimSpec};
use crate::ocp::problem::overrides::{self, parse_with_overrides, Override};
use crate::ocp::problem::tracking::{resolve_tracking, ControlTracking};
use crate::ocp::problem::{
    default_coordinate, linear_stages, AngleUnit, Boundary, Motion, Muscle, PrescribedMotion,
    Problem, RequiredMoment, MAX_INITIAL_TENDON_FORCE,
};

/// Reads, resolves and validates a problem file. Every error names the file, and where the
/// fault is a key of the file, its line and the key.
pub fn load(path: &Path) -> Result<Problem> {
    load_with_overrides(path, &[])
}

/// [`load`] with `--set` overrides applied before the file is interpreted. A file in an older
/// dialect is refused with the renames that bring it to this one.
pub fn load_with_overrides(path: &Path, overrides: &[Override]) -> Result<Problem> {
    load_with_limits(path, overrides, Limits::default())
}

/// [`load_with_overrides`] checked against the work budget `limits` instead of the default
/// one (`--max-work`); the problem keeps it in `solver.limits`.
pub fn load_with_limits(path: &Path, overrides: &[Override], limits: Limits) -> Result<Problem> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_text(&text, path, overrides, limits)
}

/// [`load_with_limits`] for a problem file's `text` that was not read from a file: `path` is
/// what messages name, its directory resolves the relative paths of data files, and its stem
/// names a problem without a `name` key.
pub fn load_text(
    text: &str,
    path: &Path,
    overrides: &[Override],
    limits: Limits,
) -> Result<Problem> {
    let table: toml::Table = problem_file::parse(text, path)?;
    if let Some(hint) = file::old_dialect(&table) {
        let at = overrides::locate_key(text, "format").map_or(1, |(line, _)| line);
        return Err(Error::ProblemFile {
            path: path.to_path_buf(),
            message: format!("line {at}: {hint}"),
        });
    }
    let mut file: ProblemFile = parse_with_overrides(text, path, overrides)?;
    file.solver.limits = limits;
    resolve(file, path).map_err(|error| {
        let overridden = match &error {
            Error::InvalidParameter { field, .. } => overrides
                .iter()
                .any(|o| field.ends_with(o.key.rsplit('.').next().unwrap_or_default())),
            _ => false,
        };
        let located = overrides::locate_error(error, text, path);
        match located {
            Error::ProblemFile { path, message } if overridden => Error::ProblemFile {
                path,
                message: format!("{message} (a value given by --set)"),
            },
            other => other,
        }
    })
}

/// The prescribed motion of a file with `[kinematics]` and `[moment]`.
fn resolve_prescribed(
    kinematics: &KinematicsSpec,
    moment: &MomentSpec,
    joint: JointSpec,
    path: &Path,
    scale: f64,
    periodic_window: Option<(f64, f64)>,
) -> Result<PrescribedMotion> {
    let trajectory = match kinematics {
        KinematicsSpec::Fourier {
            period,
            mean,
            cosine,
            sine,
        } => {
            require_positive("kinematics.period", *period)?;
            let all_finite = std::iter::once(mean)
                .chain(cosine)
                .chain(sine)
                .all(|v| v.is_finite());
            if !all_finite {
                return Err(Error::invalid(
                    "kinematics",
                    "every coefficient must be finite",
                ));
            }
            Trajectory::Fourier {
                period: *period,
                mean: mean * scale,
                cosine: cosine.iter().map(|c| c * scale).collect(),
                sine: sine.iter().map(|c| c * scale).collect(),
            }
        }
        KinematicsSpec::Polynomial { coefficients } => {
            if coefficients.is_empty() || !coefficients.iter().all(|c| c.is_finite()) {
                return Err(Error::invalid(
                    "kinematics.coefficients",
                    "must be a non-empty list of finite numbers",
                ));
            }
            Trajectory::Polynomial {
                coefficients: coefficients.iter().map(|c| c * scale).collect(),
            }
        }
        KinematicsSpec::Table {
            file: data,
            column,
            time_column,
            smoothing,
        } => {
            crate::error::require_non_negative("kinematics.smoothing", *smoothing)?;
            let data_path = problem_file::resolve_relative(path, data);
            let table = read_table(&data_path, time_column, column)
                .map_err(|e| problem_file::unreadable_data_file("kinematics.file", e))?;
            let unit = match table.in_degrees {
                Some(true) => AngleUnit::Deg.to_radians(),
                Some(false) => 1.0,
                None => scale,
            };
            let values: Vec<f64> = table.values.iter().map(|v| v * unit).collect();
            // A periodic problem whose table spans exactly the mesh with equal end values is
            // one period of the motion: the periodic spline makes θ, θ̇, θ̈ agree at both ends
            // as the boundary requires. Otherwise not-a-knot ends (de Boor 1978).
            let n = values.len();
            let scale_of = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let one_period = periodic_window.is_some_and(|(start, end)| {
                (table.times[0] - start).abs() <= 1e-9 * (1.0 + start.abs())
                    && (table.times[n - 1] - end).abs() <= 1e-9 * (1.0 + end.abs())
                    && (values[n - 1] - values[0]).abs() <= 1e-9 * (1.0 + scale_of)
            });
            Trajectory::Spline(if one_period {
                CubicSpline::smoothing_periodic(&table.times, &values, *smoothing)
            } else {
                CubicSpline::smoothing(&table.times, &values, *smoothing)
            })
        }
    };
    let required_moment = match moment {
        MomentSpec::Segment {
            inertia,
            mass,
            center_of_mass_distance,
            horizontal_angle,
            gravity,
            point_masses,
        } => {
            crate::error::require_non_negative("moment.inertia", *inertia)?;
            crate::error::require_non_negative("moment.mass", *mass)?;
            crate::error::require_non_negative("moment.gravity", *gravity)?;
            if !center_of_mass_distance.is_finite() || !horizontal_angle.is_finite() {
                return Err(Error::invalid(
                    "moment",
                    "distances and angles must be finite",
                ));
            }
            let mut total_inertia = *inertia;
            let mut mass_moment = mass * center_of_mass_distance;
            for (j, point) in point_masses.iter().enumerate() {
                crate::error::require_non_negative(
                    &format!("moment.point_masses[{j}].mass"),
                    point.mass,
                )?;
                if !point.distance.is_finite() {
                    return Err(Error::invalid(
                        format!("moment.point_masses[{j}].distance"),
                        "must be finite",
                    ));
                }
                total_inertia += point.mass * point.distance * point.distance;
                mass_moment += point.mass * point.distance;
            }
            RequiredMoment::Segment {
                inertia: total_inertia,
                gravity_moment: gravity * mass_moment,
                horizontal_angle: horizontal_angle * scale,
            }
        }
        MomentSpec::Table {
            file: data,
            column,
            time_column,
        } => {
            let data_path = problem_file::resolve_relative(path, data);
            let table = read_table(&data_path, time_column, column)
                .map_err(|e| problem_file::unreadable_data_file("moment.file", e))?;
            RequiredMoment::Table(CubicSpline::smoothing(&table.times, &table.values, 0.0))
        }
    };
    Ok(PrescribedMotion {
        trajectory,
        required_moment,
        passive_torque: joint
            .passive_torque
            .map(|p| (p.stiffness, p.rest_angle * scale, p.damping)),
        groups: [joint.positive_group, joint.negative_group],
    })
}

/// The motion a file poses: prescribed kinematics or a skeleton, never both.
fn resolve_motion(file: &ProblemFile, path: &Path, scale: f64) -> Result<Motion> {
    match (&file.skeleton, &file.kinematics, &file.moment) {
        (Some(skeleton), None, None) => {
            for (key, given) in [
                ("joint", file.joint.is_some()),
                ("reserve", file.reserve.is_some()),
            ] {
                if given {
                    return Err(Error::invalid(
                        key,
                        format!(
                            "[{key}] belongs to prescribed kinematics; a [skeleton] has its own"
                        ),
                    ));
                }
            }
            Ok(Motion::Skeleton {
                skeleton: skeleton.with_angle_scale(scale),
                free_final_time: file.free_final_time,
            })
        }
        (Some(_), _, _) => Err(Error::invalid(
            "skeleton",
            "a problem has either a [skeleton] (predictive) or [kinematics] and [moment] \
             (prescribed), not both",
        )),
        (None, Some(kinematics), Some(moment)) => {
            if file.free_final_time.is_some() {
                return Err(Error::invalid(
                    "free_final_time",
                    "a free final time needs a [skeleton]; prescribed kinematics fix the duration",
                ));
            }
            resolve_prescribed(
                kinematics,
                moment,
                file.joint.clone().unwrap_or_default(),
                path,
                scale,
                (file.boundary == Boundary::Periodic)
                    .then_some((file.mesh.initial_time, file.mesh.final_time)),
            )
            .map(Motion::Prescribed)
        }
        (None, None, _) => Err(Error::invalid(
            "kinematics",
            "missing: give [kinematics] and [moment] (prescribed motion) or a [skeleton] \
             (predictive)",
        )),
        (None, Some(_), None) => Err(Error::invalid(
            "moment",
            "missing: prescribed [kinematics] need the [moment] the muscles must produce",
        )),
    }
}

/// Sets the initial activation (and tendon force) of the muscle whose `initial_activation` is
/// `"static-equilibrium"` to the equilibrium that holds the skeleton at rest at its start.
fn start_at_static_equilibrium(file: &ProblemFile, problem: &mut Problem) -> Result<()> {
    let muscles = &mut problem.muscles;
    for (i, spec) in file.muscles.iter().enumerate() {
        if spec.initial_activation != Some(InitialActivation::StaticEquilibrium) {
            continue;
        }
        let key = format!("muscles[{i}].initial_activation");
        let Motion::Skeleton { skeleton, .. } = &problem.motion else {
            return Err(Error::invalid(
                key,
                "\"static-equilibrium\" is for a skeleton: prescribed kinematics fix the start \
                 through [boundary]",
            ));
        };
        if muscles.len() != 1 {
            return Err(Error::invalid(
                key,
                format!(
                    "\"static-equilibrium\" is unique only when one muscle holds the skeleton, \
                     but there are {}: give each muscle's initial_activation as a number",
                    muscles.len()
                ),
            ));
        }
        if spec.initial_tendon_force.is_some() {
            return Err(Error::invalid(
                format!("muscles[{i}].initial_tendon_force"),
                "conflicts with initial_activation = \"static-equilibrium\", which fixes the \
                 tendon force too: remove one of them",
            ));
        }
        let equilibrium = static_equilibrium(skeleton, &muscles[i], &key)?;
        muscles[i].initial_activation = Some(equilibrium.activation);
        if muscles[i].model.tendon == TendonCompliance::Elastic {
            let force = equilibrium.normalized_tendon_force;
            if force > MAX_INITIAL_TENDON_FORCE {
                return Err(Error::invalid(
                    key,
                    format!(
                        "no static equilibrium: the tendon would carry {force:e} F_max, above the \
                         largest initial tendon force {MAX_INITIAL_TENDON_FORCE}"
                    ),
                ));
            }
            muscles[i].initial_tendon_force = Some(force);
        }
    }
    Ok(())
}

/// Resolves a parsed file (read from `path`, which anchors relative data paths).
pub fn resolve(file: ProblemFile, path: &Path) -> Result<Problem> {
    let scale = file.angle_unit.to_radians();
    let name = match &file.name {
        Some(name) => name.clone(),
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "problem".into()),
    };
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(Error::invalid(
            "name",
            format!("must be a non-empty file-name stem, got `{name}`"),
        ));
    }
    let intervals = mesh_intervals(&file.mesh)?;
    if let Some(spec) = &file.opensim {
        return resolve_model(&file, spec, path, name, intervals);
    }
    if file.muscles.is_empty() {
        return Err(Error::invalid(
            "muscles",
            "missing: give the muscles as [[muscles]] tables, or an OpenSim model as [opensim]",
        ));
    }
    let motion = resolve_motion(&file, path, scale)?;
    // A skeleton's muscles start where [boundary] fixes them unless they say otherwise.
    let fixed_start = match (&motion, file.boundary) {
        (Motion::Skeleton { .. }, Boundary::Fixed { activation }) => Some(activation),
        _ => None,
    };
    let mut muscles = Vec::with_capacity(file.muscles.len());
    for (i, spec) in file.muscles.iter().enumerate() {
        let prefix = format!("muscles[{i}]");
        spec.activation.validate(&format!("{prefix}.activation"))?;
        // Nonlinear dynamics have no linear stages; they go to the SCP path.
        let stages =
            linear_stages(&spec.activation, &format!("{prefix}.activation")).unwrap_or_default();
        spec.path.validate(&format!("{prefix}.path"))?;
        muscles.push(Muscle {
            name: spec.name.clone(),
            weight: spec.weight,
            excitation_bounds: spec.excitation_bounds,
            activation_bounds: [0.0, 1.0],
            model: spec.model.clone(),
            path: Some(spec.path.with_angle_scale(scale)),
            activation: spec.activation,
            stage_time_constants: stages,
            state_names: spec
                .activation
                .state_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            initial_activation: match spec.initial_activation {
                Some(InitialActivation::Value(a)) => Some(a),
                _ => fixed_start,
            },
            initial_tendon_force: spec.initial_tendon_force,
        });
    }
    let coordinate = match &file.coordinate {
        Some(path) => path.clone(),
        None => default_coordinate(&motion).to_string(),
    };
    let mut problem = Problem {
        name,
        description: file.description.clone(),
        muscles,
        motion,
        coordinate,
        initial_time: file.mesh.initial_time,
        final_time: file.mesh.final_time,
        intervals,
        scheme: file.mesh.scheme,
        objective: file.objective,
        boundary: file.boundary,
        reserve: file.reserve,
        tracking: None,
        solver: file.solver,
    };
    problem.tracking = tracking(&file, path, &problem)?;
    problem.validate()?;
    start_at_static_equilibrium(&file, &mut problem)?;
    Ok(problem)
}

/// The number of mesh intervals: `mesh.intervals`, or ⌈duration/`mesh.interval`⌉ (Moco's
/// `MocoTool::updateTimeInfo`).
fn mesh_intervals(mesh: &MeshSpec) -> Result<usize> {
    match (mesh.intervals, mesh.interval) {
        (Some(n), None) => Ok(n),
        (None, Some(interval)) => {
            require_positive("mesh.interval", interval)?;
            let count = ((mesh.final_time - mesh.initial_time) / interval).ceil();
            if !(count.is_finite() && count >= 1.0 && count <= usize::MAX as f64) {
                return Err(Error::invalid(
                    "mesh.interval",
                    format!(
                        "{} s gives no mesh between mesh.initial_time = {} s and \
                         mesh.final_time = {} s",
                        number(interval),
                        number(mesh.initial_time),
                        number(mesh.final_time)
                    ),
                ));
            }
            Ok(count as usize)
        }
        (Some(_), Some(_)) => Err(Error::invalid(
            "mesh.interval",
            "give either mesh.intervals (a count) or mesh.interval (a duration), not both",
        )),
        (None, None) => Err(Error::invalid(
            "mesh.intervals",
            "missing: give mesh.intervals (the number of mesh intervals) or mesh.interval \
             (the longest interval in seconds)",
        )),
    }
}

/// The problem's `[tracking]` goal, resolved against its muscles and mesh.
fn tracking(file: &ProblemFile, path: &Path, problem: &Problem) -> Result<Option<ControlTracking>> {
    file.tracking
        .as_ref()
        .map(|spec| {
            resolve_tracking(
                spec,
                path,
                &problem.muscles,
                problem.initial_time,
                problem.final_time,
            )
        })
        .transpose()
}

/// A problem file with `[opensim]`: the model's muscles and motion, nothing of the joint.
fn resolve_model(
    file: &ProblemFile,
    spec: &OpenSimSpec,
    path: &Path,
    name: String,
    intervals: usize,
) -> Result<Problem> {
    for (key, given) in [
        ("kinematics", file.kinematics.is_some()),
        ("moment", file.moment.is_some()),
        ("joint", file.joint.is_some()),
        ("skeleton", file.skeleton.is_some()),
        ("free_final_time", file.free_final_time.is_some()),
        ("reserve", file.reserve.is_some()),
        ("coordinate", file.coordinate.is_some()),
        ("muscles", !file.muscles.is_empty()),
    ] {
        if given {
            return Err(Error::invalid(
                key,
                format!(
                    "`{key}` belongs to one joint's problem; with [opensim] the model gives the \
                     muscles, coordinates and actuators (reserves and residuals are \
                     opensim.reserves and opensim.residuals)"
                ),
            ));
        }
    }
    let (muscles, motion) =
        resolve_opensim(spec, path, file.mesh.initial_time, file.mesh.final_time)?;
    let mut problem = Problem {
        name,
        description: file.description.clone(),
        muscles,
        coordinate: motion
            .coordinates
            .first()
            .cloned()
            .unwrap_or_else(|| "/jointset/joint/angle".into()),
        motion: Motion::Model(motion),
        initial_time: file.mesh.initial_time,
        final_time: file.mesh.final_time,
        intervals,
        scheme: file.mesh.scheme,
        objective: file.objective,
        boundary: file.boundary,
        reserve: None,
        tracking: None,
        solver: file.solver,
    };
    problem.tracking = tracking(file, path, &problem)?;
    problem.validate()?;
    Ok(problem)
}
