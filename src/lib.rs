//! # musco — MUScle COllocation
//!
//! Hill-type muscle models and what is done with them:
//!
//! - [`muscle`]: the curves of the reference chapter (Hill's force-velocity relation, eqs.
//!   3.1–3.2; force-length, eqs. 3.3–3.4), the Hill-type muscle-tendon unit with pennation
//!   (eq. 3.5), Winters–Stark activation (eq. 3.6), moment arms (fig. 3.11), the De Groote et
//!   al. (2016) muscle exactly as OpenSim implements it, and Huxley's (1957) cross-bridges.
//! - [`ocp`]: minimal-effort neural excitation by direct collocation — one problem
//!   description (prescribed kinematics or a skeleton), one [`solve`] that chooses the
//!   backend (one sparse conic program on Clarabel when the problem is convex, sequential
//!   convex programming to a verified local optimum otherwise), one [`ocp::Solution`] with
//!   musco's own checks, one report writer (CSV, OpenSim `.sto`, JSON, SVG).
//! - [`fit`]: Hill's a, b, F0 from force-velocity data by least squares, with uncertainties
//!   and an identifiability verdict; [`sim`]: forward simulation; [`huxley`]: the cross-bridge
//!   study; [`io`]: problem files, data sets and tables; [`numerics`]: the small numerical
//!   tools below the models; [`limits`]: the stated work budgets a problem may ask for;
//!   [`opensim`]: OpenSim models (`.osim`), their function-based muscle paths, motions and
//!   generalized forces.
//!
//! Load a bundled problem, solve it and read the excitations:
//!
//! ```
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_effort.toml");
//! let problem = musco::ocp::problem::load(&path)?;
//! let solution = musco::solve(&problem)?;
//! assert_eq!(solution.status, musco::ocp::SolveStatus::Solved);
//! for muscle in &solution.muscles {
//!     let peak = muscle.excitation.iter().cloned().fold(0.0, f64::max);
//!     println!("{}: peak excitation {peak:.3}", muscle.name);
//! }
//! # Ok::<(), musco::Error>(())
//! ```
//!
//! Conventions: SI units; normalised quantities carry `normalized_` or are documented as such;
//! **shortening velocity is positive** in the force-velocity curves, as in the chapter.
//! Malformed input is an [`Error`]; a solve that ran but did not succeed is a status on its
//! result. The library never prints: progress goes to an [`ocp::observer::Observer`].
#![warn(missing_docs)]
#![allow(confusable_idents, mixed_script_confusables)]

pub mod error;
pub mod fit;
pub mod huxley;
pub mod io;
pub mod limits;
pub mod muscle;
pub mod numerics;
pub mod ocp;
pub mod opensim;
pub mod plot;
pub mod sim;

pub use error::{Error, Result};
pub use ocp::{solve, solve_observed};
