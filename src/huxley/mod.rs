//! The Huxley study behind `musco huxley` (as [`crate::sim`] is the study behind
//! `musco simulate`): a problem file, the runs of the cross-bridge model of
//! [`crate::muscle::crossbridge`] it asks for (steady curve, snapshots, transient, Zahalak's
//! moment model), the Hill constants the rates imply (fitted by [`crate::fit::fit_hill`]), and
//! the files of its report.
//!
//! * [`problem`]: the problem file, [`run`] and the [`HuxleyReport`] it gives.
//! * [`output`]: the report as CSV tables and the JSON summary.

pub mod output;
pub mod problem;

pub use problem::{locate, locate_text, run, HuxleyProblem, HuxleyReport, SteadySnapshot};
