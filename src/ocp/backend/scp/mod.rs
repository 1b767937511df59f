//! Sequential convex programming on Clarabel for nonlinear transcriptions: the trust-region
//! solver, its Newton end game, the Lagrangian Hessian, and initial guesses.

pub mod guess;
pub mod hessian;
mod merit;
mod newton;
mod qp;
pub mod settings;
pub mod solver;
mod stationarity;
mod steps;
mod subproblem;
mod switching;

pub use settings::{ScpIteration, ScpResult, ScpSettings};
pub use solver::{solve, solve_observed};
