//! Optimal control of Hill-type muscles by direct collocation — one front end for every
//! problem, in the shape of OpenSim Moco's study (problem + solver → solution). Data flow one
//! way through the layers:
//!
//! [`problem`] (one TOML schema, prescribed kinematics or a skeleton) → [`model`] (continuous
//! models with exact Jacobians, one muscle block) → [`transcription`] (one file per scheme; the
//! nonlinear program of a model, the convex program of a linear muscle-redundancy problem) →
//! [`backend`] (Clarabel, the only importer of the `clarabel` crate; sequential convex
//! programming) → [`study`] ([`solve`] chooses the backend) → [`solution`] (musco's own checks
//! of defects, moment balance and bounds) → [`report`] (CSV, `.sto`, JSON, SVG). Progress goes
//! to an [`observer`]; the library never prints.

pub mod backend;
pub(crate) mod diagnosis;
pub mod model;
pub mod observer;
pub mod problem;
pub mod report;
pub mod solution;
pub mod status;
pub mod study;
pub mod transcription;

pub use problem::{load, Boundary, Muscle, Objective, PeakQuantity, Problem};
pub use solution::{MuscleSolution, Solution};
pub use status::SolveStatus;
pub use study::{solve, solve_observed};
pub use transcription::Scheme;
