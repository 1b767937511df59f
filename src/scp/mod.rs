//! Nonlinear optimal control by sequential convex programming on Clarabel: nonlinear muscle
//! dynamics (asymmetric activation, elastic tendons) and predictive problems whose skeletal
//! motion is unknown, transcribed as Moco transcribes them and solved to a verified local
//! optimum.

pub mod conic;
pub mod guess;
pub mod hessian;
pub mod model;
mod muscle_terms;
mod newton;
pub mod predictive;
pub mod prescribed;
pub mod problem;
pub mod report;
pub mod solver;
pub mod transcription;

pub use model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
pub use solver::{solve, ScpIteration, ScpResult, ScpSettings, ScpStatus};
pub use transcription::{CollocationScheme, Transcription};
