//! OpenSim models and data: the motion (coordinates) and the generalized forces it requires.

pub mod generalized_forces;
pub mod motion;
