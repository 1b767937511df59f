//! Residual and reserve actuators, added as OpenSim's `ModOpAddResiduals` and
//! `ModOpAddReserves` add them (opensim-core 4.6, `ModelFactory::createResidualActuators`,
//! `ModelFactory::createReserveActuators`): one `CoordinateActuator` per free coordinate that
//! no coordinate actuator drives yet (`skip_coordinates_with_actuators`, OpenSim's default),
//! named after the coordinate's path with `/` replaced by `_`.

use super::model::{Coordinate, CoordinateActuator, Model, MotionType};
use crate::error::{require_non_negative, require_positive, Result};

/// `ModOpAddResiduals(rotational_optimal_force, translational_optimal_force, bound)`:
/// `residual_jointset_<joint>_<coordinate>` on every free coordinate of a joint whose parent
/// frame is ground, with the rotational or translational optimal force; controls in
/// [−bound, bound], or unbounded without one.
pub fn add_residuals(
    model: &mut Model,
    rotational_optimal_force: f64,
    translational_optimal_force: f64,
    bound: Option<f64>,
) -> Result<()> {
    require_positive("rotational_optimal_force", rotational_optimal_force)?;
    require_positive("translational_optimal_force", translational_optimal_force)?;
    add(model, "residual", bound, |c| {
        if !c.parent_is_ground {
            return Ok(None);
        }
        match c.motion {
            MotionType::Rotational => Ok(Some(rotational_optimal_force)),
            MotionType::Translational => Ok(Some(translational_optimal_force)),
            MotionType::Coupled => Err(format!(
                "coordinate '{}' is neither rotational nor translational, so OpenSim's \
                 ModOpAddResiduals cannot choose its optimal force; add its residual as a \
                 CoordinateActuator in the model",
                c.path
            )),
        }
    })
}

/// `ModOpAddReserves(optimal_force, bound)`: `reserve_jointset_<joint>_<coordinate>` on every
/// free coordinate (but those of joints to ground when `skip_residual_coordinates`), controls
/// in [−bound, bound], or unbounded without one.
pub fn add_reserves(
    model: &mut Model,
    optimal_force: f64,
    bound: Option<f64>,
    skip_residual_coordinates: bool,
) -> Result<()> {
    require_positive("reserve optimal_force", optimal_force)?;
    add(model, "reserve", bound, |c| {
        Ok((!(skip_residual_coordinates && c.parent_is_ground)).then_some(optimal_force))
    })
}

/// Adds `<prefix><path with / as _>` on each free coordinate without a coordinate actuator
/// for which `optimal_force` gives a force (or says, at the coordinate's line, why not).
fn add(
    model: &mut Model,
    prefix: &str,
    bound: Option<f64>,
    optimal_force: impl Fn(&Coordinate) -> std::result::Result<Option<f64>, String>,
) -> Result<()> {
    if let Some(bound) = bound {
        require_non_negative(&format!("{prefix} bound"), bound)?;
    }
    let (min_control, max_control) = match bound {
        Some(b) => (-b, b),
        None => (f64::NEG_INFINITY, f64::INFINITY),
    };
    let mut added = Vec::new();
    for index in model.free_coordinates() {
        let coordinate = &model.coordinates[index];
        let actuated = model
            .coordinate_actuators
            .iter()
            .any(|a| a.coordinate == coordinate.name);
        if actuated {
            continue;
        }
        let force = optimal_force(coordinate)
            .map_err(|message| model.error_at(coordinate.line, message))?;
        if let Some(force) = force {
            added.push(CoordinateActuator {
                name: format!("{prefix}{}", coordinate.path.replace('/', "_")),
                coordinate: coordinate.name.clone(),
                optimal_force: force,
                min_control,
                max_control,
                applies_force: true,
            });
        }
    }
    model.coordinate_actuators.extend(added);
    Ok(())
}
