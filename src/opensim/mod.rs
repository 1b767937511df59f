//! OpenSim models and their function-based muscle paths: the `.osim` reader
//! ([`model`]), the De Groote–Fregly conversion of its muscles ([`conversion`]), residual and
//! reserve actuators ([`reserves`]), OpenSim's `MultivariatePolynomialFunction`
//! ([`polynomial`]) and the muscle geometry from a `FunctionBasedPathSet` ([`paths`]).
//! Equations and sources: `docs/opensim.md`.

pub mod conversion;
pub mod model;
pub mod paths;
pub mod polynomial;
pub mod reserves;
mod xml;
