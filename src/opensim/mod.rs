//! OpenSim models and their function-based muscle paths: the `.osim` reader ([`model`],
//! its muscles in [`muscles`]), the De Groote–Fregly conversion of the muscles
//! ([`conversion`]), residual and reserve actuators ([`reserves`]), OpenSim's
//! `MultivariatePolynomialFunction` ([`polynomial`]) and the muscle geometry from
//! function-based paths ([`paths`]).
//! Equations and sources: `docs/opensim.md`.

pub mod conversion;
mod joints;
pub mod model;
pub mod muscles;
pub mod paths;
pub mod polynomial;
pub mod reserves;
mod xml;
