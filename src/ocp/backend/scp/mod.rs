//! Sequential convex programming on Clarabel for nonlinear transcriptions: the trust-region
//! solver, its Newton end game, the Lagrangian Hessian, and initial guesses.

pub mod guess;
mod hessian;
mod merit;
mod newton;
mod qp;
mod result;
mod solver;
mod stationarity;
mod steps;
mod subproblem;
mod switching;

pub use crate::ocp::observer::ScpIteration;
pub use crate::ocp::problem::ScpSettings;
pub use result::ScpResult;
pub use solver::{solve, solve_observed};
