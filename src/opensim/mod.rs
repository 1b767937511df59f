//! OpenSim models and data: the `.osim` reader ([`model`], its muscles in [`muscles`]), the
//! De Groote–Fregly conversion of the muscles ([`conversion`]), residual and reserve actuators
//! ([`reserves`]), OpenSim's `MultivariatePolynomialFunction` ([`polynomial`]) and the muscle
//! geometry from function-based paths ([`paths`]) or from MuscleAnalysis tables
//! ([`path_tables`]), either through one interface ([`muscle_paths`]); the motion from IK/RRA files as MocoInverse
//! prescribes it ([`motion`]) and the generalized forces it requires ([`generalized_forces`]).
//! Equations and sources: `docs/opensim.md`, `docs/opensim-motion.md`.

pub mod conversion;
pub mod generalized_forces;
mod joints;
pub mod model;
pub mod motion;
pub mod muscle_paths;
pub mod muscles;
pub mod path_tables;
pub mod paths;
pub mod polynomial;
pub mod reserves;
mod xml;
