//! Muscle models of the reference chapter: the curves of the Hill-type model (eqs. 3.1–3.4),
//! passive and series elements, the Hill-type muscle-tendon unit (eq. 3.5) and activation
//! dynamics (eq. 3.6).

pub mod activation;
pub mod crossbridge;
pub mod force_length;
pub mod force_velocity;
pub mod geometry;
pub mod hill_type;
pub mod passive;
pub mod tendon;

pub use activation::{
    ActivationDynamics, ActiveStateRelation, DeGrooteActivation, FirstOrderActivation, WintersStark,
};
pub use force_length::{
    ActiveForceLengthCurve, DeGrooteForceLength, GaussianForceLength, GordonForceLength,
};
pub use force_velocity::{
    DeGrooteForceVelocity, EccentricBranch, ForceVelocityCurve, HillConstants, HillForceVelocity,
    HillShape,
};
pub use geometry::{joint_moment, MusclePath};
pub use hill_type::{
    FiberGeometry, HillTypeMuscle, MuscleForces, MuscleState, PassiveArrangement, RigidTendonPoint,
    TendonCompliance,
};
pub use passive::{DeGrootePassive, ExponentialPassive, PassiveForceLengthCurve};
pub use tendon::{DeGrooteTendon, ExponentialTendon, TendonForceLengthCurve};
