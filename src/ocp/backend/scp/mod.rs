//! Sequential convex programming on Clarabel for nonlinear transcriptions: the trust-region
//! solver, its Newton end game, the Lagrangian Hessian, and initial guesses.

pub mod guess;
pub mod hessian;
mod newton;
pub mod solver;

pub use solver::{solve, solve_observed, ScpIteration, ScpResult, ScpSettings, ScpStatus};
