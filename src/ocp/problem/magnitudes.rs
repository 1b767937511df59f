//! The physically meaningful ranges of a problem's magnitudes, refused at load outside them.
//!
//! A value such as `max_isometric_force = 1e308` or `time_constant = 1e-300` is finite and
//! positive, but no muscle has it, and the solution it leads to cannot be checked in f64
//! (a moment of 1e308 N·m leaves no digits for its error; a time constant of 1e-300 s makes
//! the defects 1e281). The ranges are generous beyond biology (human muscles: F_max ≲ 5 kN,
//! l_opt of 1 cm to 0.5 m, activation time constants of 10 to 100 ms, Zajac 1989, "Muscle and
//! tendon", Crit. Rev. Biomed. Eng. 17; Winters & Stark 1985 for the time constants), so any
//! muscle a user can mean passes; the time constants' floor, 1e-4 s, is the one `musco
//! simulate` states as well.

use crate::error::{number, require_magnitude, Error, Result};
use crate::muscle::ActivationDynamics;
use crate::ocp::problem::{Motion, Problem, RequiredMoment, Skeleton};

/// F_max \[N\].
pub const MAX_ISOMETRIC_FORCE: (f64, f64) = (1e-6, 1e5);
/// l_opt and l_ts \[m\].
pub const LENGTH: (f64, f64) = (1e-4, 10.0);
/// v_max \[optimal fibre lengths per second\].
pub const MAX_CONTRACTION_VELOCITY: (f64, f64) = (1e-2, 1e3);
/// β, fibre damping (in F_max per normalised velocity).
pub const FIBER_DAMPING: (f64, f64) = (0.0, 1e2);
/// Every activation time constant \[s\].
pub const TIME_CONSTANT: (f64, f64) = (1e-4, 1e2);
/// The mesh's duration final_time − initial_time \[s\].
pub const DURATION: (f64, f64) = (1e-4, 1e4);
/// |initial_time| \[s\].
pub const MAX_START_TIME: f64 = 1e6;
/// A mass \[kg\] (skeleton, segment, point masses).
pub const MASS: (f64, f64) = (1e-6, 1e4);
/// A moment of inertia \[kg·m²\].
pub const INERTIA: (f64, f64) = (0.0, 1e4);
/// |g| \[m/s²\].
pub const MAX_GRAVITY: f64 = 1e2;
/// |m·g·d| of a hinge, and a joint damping \[N·m, N·m·s/rad\].
pub const MAX_JOINT_MOMENT: f64 = 1e5;

/// Checks every magnitude of `problem` against its range, naming the file's key.
pub fn check(problem: &Problem) -> Result<()> {
    for (i, muscle) in problem.muscles.iter().enumerate() {
        let model = &muscle.model;
        let key = |name: &str| format!("muscles[{i}].model.{name}");
        let (low, high) = MAX_ISOMETRIC_FORCE;
        require_magnitude(
            &key("max_isometric_force"),
            model.max_isometric_force,
            low,
            high,
            "N",
        )?;
        for (name, value) in [
            ("optimal_fiber_length", model.optimal_fiber_length),
            ("tendon_slack_length", model.tendon_slack_length),
        ] {
            require_magnitude(&key(name), value, LENGTH.0, LENGTH.1, "m")?;
        }
        let (low, high) = MAX_CONTRACTION_VELOCITY;
        require_magnitude(
            &key("max_contraction_velocity"),
            model.max_contraction_velocity,
            low,
            high,
            "l_opt/s",
        )?;
        let (low, high) = FIBER_DAMPING;
        require_magnitude(&key("fiber_damping"), model.fiber_damping, low, high, "")?;
        for (name, tau) in time_constants(&muscle.activation) {
            let field = format!("muscles[{i}].activation.{name}");
            require_magnitude(&field, tau, TIME_CONSTANT.0, TIME_CONSTANT.1, "s")?;
        }
    }
    require_magnitude(
        "mesh.initial_time",
        problem.initial_time,
        -MAX_START_TIME,
        MAX_START_TIME,
        "s",
    )?;
    let duration = problem.final_time - problem.initial_time;
    if !(DURATION.0..=DURATION.1).contains(&duration) {
        // Named by final_time, the key a user sets; the range is of the duration.
        return Err(Error::invalid(
            "mesh.final_time",
            format!(
                "the mesh lasts {} s (final_time − initial_time), outside [{}, {}] s, the \
                 range of durations musco accepts",
                number(duration),
                number(DURATION.0),
                number(DURATION.1)
            ),
        ));
    }
    match &problem.motion {
        Motion::Skeleton { skeleton, .. } => check_skeleton(skeleton),
        Motion::Prescribed(motion) => match motion.required_moment {
            RequiredMoment::Segment { inertia, .. } => {
                require_magnitude("moment.inertia", inertia, INERTIA.0, INERTIA.1, "kg·m²")
            }
            RequiredMoment::Table(_) => Ok(()),
        },
        Motion::Model(_) => Ok(()),
    }
}

fn check_skeleton(skeleton: &Skeleton) -> Result<()> {
    match *skeleton {
        Skeleton::Slider { mass, gravity, .. } => {
            require_magnitude("skeleton.mass", mass, MASS.0, MASS.1, "kg")?;
            require_magnitude(
                "skeleton.gravity",
                gravity,
                -MAX_GRAVITY,
                MAX_GRAVITY,
                "m/s²",
            )
        }
        Skeleton::Hinge {
            inertia,
            gravity_moment,
            damping,
            ..
        } => {
            require_magnitude("skeleton.inertia", inertia, INERTIA.0, INERTIA.1, "kg·m²")?;
            let moment = MAX_JOINT_MOMENT;
            require_magnitude(
                "skeleton.gravity_moment",
                gravity_moment,
                -moment,
                moment,
                "N·m",
            )?;
            require_magnitude("skeleton.damping", damping, 0.0, moment, "N·m·s/rad")
        }
    }
}

/// The activation model's time constants with their keys.
fn time_constants(activation: &ActivationDynamics) -> Vec<(&'static str, f64)> {
    match activation {
        ActivationDynamics::FirstOrder(first) => vec![("time_constant", first.time_constant)],
        ActivationDynamics::WintersStark(ws) => vec![
            ("excitation_time_constant", ws.excitation_time_constant),
            ("activation_time_constant", ws.activation_time_constant),
            ("deactivation_time_constant", ws.deactivation_time_constant),
        ],
        ActivationDynamics::DeGroote2016(dg) => vec![
            ("activation_time_constant", dg.activation_time_constant),
            ("deactivation_time_constant", dg.deactivation_time_constant),
        ],
    }
}
