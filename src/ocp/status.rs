//! How a solve ended: the one status of every optimal-control solution, whichever backend
//! (one conic program on Clarabel, or sequential convex programming) produced it.

use serde::Serialize;

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveStatus {
    /// Converged to the requested tolerances, and musco's own checks pass.
    Solved,
    /// Converged only to Clarabel's reduced tolerances.
    SolvedInaccurate,
    /// The constraints cannot all hold: Clarabel found a certificate, or sequential convex
    /// programming a stationary point of its merit with the constraints violated at the
    /// largest penalty (locally infeasible).
    Infeasible,
    /// The iteration or time limit was reached.
    MaxIterations,
    /// A conic program could not be solved for numerical reasons.
    NumericalError,
    /// Sequential convex programming: the trust region collapsed before the KKT test passed.
    Stalled,
}

impl SolveStatus {
    /// The name written to summaries.
    pub fn name(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::SolvedInaccurate => "solved-inaccurate",
            Self::Infeasible => "infeasible",
            Self::MaxIterations => "max-iterations",
            Self::NumericalError => "numerical-error",
            Self::Stalled => "stalled",
        }
    }
}
