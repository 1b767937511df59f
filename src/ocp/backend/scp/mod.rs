//! The nonlinear solvers of the transcriptions: a primal-dual interior-point method with the
//! exact Lagrangian Hessian for smooth models (`interior_point`, `kkt`), and sequential convex
//! programming on Clarabel in a trust region — with its Newton end game — for models with
//! switching dynamics and as the fallback; the Lagrangian Hessian, and initial guesses.

pub mod guess;
mod hessian;
mod interior_point;
mod kkt;
mod merit;
mod newton;
mod qp;
mod result;
mod solver;
mod stationarity;
mod steps;
mod subproblem;
mod switching;

pub use crate::ocp::observer::{IterationKind, ScpIteration};
pub use crate::ocp::problem::ScpSettings;
pub use kkt::Workspace;
pub use result::ScpResult;
pub use solver::{solve, solve_in, solve_observed};
