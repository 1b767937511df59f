//! The static equilibrium a predictive problem may start from: the skeleton at rest at its
//! initial coordinate, held by one muscle whose fibre is at rest too. `initial_activation =
//! "static-equilibrium"` in a problem file asks for it, so the start is computed from the
//! model rather than typed.
//!
//! At rest (q̇ = 0, q̈ = 0) the skeleton's equation of motion (`ocp::model::predictive`)
//! leaves Q_passive(q₀) − (dl_MT/dq)·F = 0, so the muscle-tendon force must be
//! F = Q_passive(q₀) / (dl_MT/dq). With the fibre at rest (ν = 0, no damping force) the
//! fibre force is affine in the activation q (De Groote et al. 2016, eqs. 1–2:
//! F = F_max·(q·f_L(l̃_M)·f_V(0) + f_P(l̃_M))·cos α), so one activation gives F:
//! - rigid tendon: l_M follows from l_MT − l_ts, and q solves F(q) = F_required;
//! - elastic tendon: the tendon carries f̃_T = F/F_max, its length l_ts·f_T⁻¹(f̃_T) fixes the
//!   fibre's, and q solves the isometric tendon-force balance for that f̃_T.

use crate::error::{Error, Result};
use crate::muscle::TendonCompliance;
use crate::ocp::problem::{Muscle, Skeleton};

/// The initial state of one muscle at static equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticEquilibrium {
    /// Activation q.
    pub activation: f64,
    /// Normalised tendon force f̃_T (what the muscle-tendon unit carries over F_max).
    pub normalized_tendon_force: f64,
}

/// The activation (and tendon force) at which `muscle` alone holds `skeleton` at rest at its
/// initial coordinate. `key` names the file key that asked for it, for errors.
pub fn static_equilibrium(
    skeleton: &Skeleton,
    muscle: &Muscle,
    key: &str,
) -> Result<StaticEquilibrium> {
    let (coordinate, speed) = skeleton.initial_state();
    let (Some(q0), Some(0.0)) = (coordinate, speed) else {
        return Err(Error::invalid(
            key,
            "\"static-equilibrium\" needs the skeleton at rest at a given start: set the \
             coordinate's `initial` and the speed's `initial = 0`",
        ));
    };
    let path = muscle.joint_path()?;
    let length = path.length(q0);
    let slope = -path.moment_arm(q0);
    let (passive, _, _) = skeleton.passive_generalized_force(q0, 0.0);
    let force = passive / slope;
    let model = &muscle.model;
    if !force.is_finite() || force < 0.0 {
        return Err(Error::invalid(
            key,
            format!(
                "no static equilibrium: holding the skeleton at its start needs a muscle force \
                 of {force:e} N (a muscle can only pull); give initial_activation as a number"
            ),
        ));
    }
    let normalized_tendon_force = force / model.max_isometric_force;
    // The force the unit carries at activation q with the fibre at rest, as a residual.
    let residual = |q: f64| -> Result<f64> {
        match model.tendon {
            TendonCompliance::Rigid => Ok(model.rigid_tendon_force(q, length, 0.0)?.force - force),
            TendonCompliance::Elastic => Ok(-model.isometric_equilibrium_residual(
                q,
                normalized_tendon_force,
                length,
            )? * model.max_isometric_force),
        }
    };
    let no_fibre = |error: Error| {
        Error::invalid(
            key,
            format!("no static equilibrium at the skeleton's start: {error}"),
        )
    };
    let (at_zero, at_one) = (
        residual(0.0).map_err(no_fibre)?,
        residual(1.0).map_err(no_fibre)?,
    );
    let activation = at_zero / (at_zero - at_one);
    if !(0.0..=1.0).contains(&activation) {
        return Err(Error::invalid(
            key,
            format!(
                "no static equilibrium: holding the skeleton at its start needs activation \
                 {activation:e}, outside [0, 1] (passive force {:e} N, force at full activation \
                 {:e} N, required {force:e} N)",
                at_zero + force,
                at_one + force
            ),
        ));
    }
    Ok(StaticEquilibrium {
        activation,
        normalized_tendon_force,
    })
}
