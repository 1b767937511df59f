//! # musco — MUScle COllocation
//!
//! Hill-type muscle models (the curves of eqs. 3.1–3.4 of the reference chapter, the
//! muscle-tendon unit of eq. 3.5, Winters–Stark activation of eq. 3.6), their forward
//! simulation, and (in later modules) optimal control by direct collocation on Clarabel and
//! parameter identification.
//!
//! Conventions: SI units; normalised quantities carry `normalized_` or are documented as such;
//! **shortening velocity is positive** in the force-velocity curves, as in the chapter.
#![warn(missing_docs)]
#![allow(confusable_idents, mixed_script_confusables)]

pub mod error;
pub mod fit;
pub mod huxley;
pub mod io;
pub mod muscle;
pub mod numerics;
pub mod ocp;
pub mod plot;
pub mod sim;

pub use error::{Error, Result};
