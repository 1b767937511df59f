//! The prescribed motion of an OpenSim model (MocoInverse's problem): the free coordinates
//! follow an IK/RRA table through splines ([`crate::opensim::motion`]), each muscle's length,
//! lengthening speed and moment arms follow from its path ([`crate::opensim::muscle_paths`]),
//! and inverse dynamics gives the generalized force each coordinate requires
//! ([`crate::opensim::generalized_forces`]). At every collocation point and free coordinate j
//! the actuators must balance it: `Σ_i r_ij(q)·F_i + Σ_k F_opt,k·u_k = τ_j`.

use crate::ocp::problem::prescribed::Actuator;
use crate::opensim::generalized_forces::GeneralizedForces;
use crate::opensim::model::Coupler;
use crate::opensim::motion::Motion as CoordinateMotion;
use crate::opensim::muscle_paths::MusclePaths;

/// An OpenSim model's free coordinates moving as prescribed.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMotion {
    /// The model file, for messages.
    pub model_file: std::path::PathBuf,
    /// The free coordinates' OpenSim paths (`/jointset/<joint>/<coordinate>`), in the order
    /// of [`crate::opensim::model::Model::free_coordinates`].
    pub coordinates: Vec<String>,
    /// Whether each free coordinate is an angle (else a translation in metres).
    pub rotational: Vec<bool>,
    /// q(t) of the free coordinates, in their order.
    pub motion: CoordinateMotion,
    /// The muscles' paths, one per muscle of the problem, in its order.
    pub paths: MusclePaths,
    /// The generalized forces τ_j(t) the motion requires, in the coordinates' order.
    pub forces: GeneralizedForces,
    /// The model's coordinate actuators (its own, residuals and reserves).
    pub actuators: Vec<Actuator>,
    /// The coordinates a `CoordinateCouplerConstraint` couples to a free one (the knees' β),
    /// which no balance row has but a complete trajectory (Moco's) reports.
    pub dependent: Vec<DependentCoordinate>,
}

/// A coordinate that follows a free one linearly: q = c(q_free), q̇ = c'·q̇_free.
#[derive(Debug, Clone, PartialEq)]
pub struct DependentCoordinate {
    /// Its OpenSim path.
    pub label: String,
    /// An angle (true) or a translation.
    pub rotational: bool,
    /// The free coordinate it follows (index into [`ModelMotion::coordinates`]).
    pub independent: usize,
    /// The coupling.
    pub coupler: Coupler,
}
