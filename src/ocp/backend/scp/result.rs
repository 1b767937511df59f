//! What the SCP solver returns: status, iterate, residuals and history. Its settings are the
//! problem file's `[solver.scp]` table ([`crate::ocp::problem::ScpSettings`]); the record of one
//! iteration is what observers are shown ([`crate::ocp::observer::ScpIteration`]).

use crate::ocp::observer::ScpIteration;
use crate::ocp::status::SolveStatus;

/// The result of an SCP solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ScpResult {
    /// Why it stopped.
    pub status: SolveStatus,
    /// The final iterate (physical units).
    pub z: Vec<f64>,
    /// ∫ Σ w u² dt at z.
    pub objective: f64,
    /// Scaled constraint violation at z.
    pub infeasibility: f64,
    /// Scaled stationarity residual at z.
    pub kkt_residual: f64,
    /// The constraint multipliers λ at z, one per row of c, for min J: ∇J + Σ_r λ_r·∇c_r
    /// equals the bound multipliers (the interior point's; empty from the trust region).
    pub multipliers: Vec<f64>,
    /// Every iteration.
    pub history: Vec<ScpIteration>,
}
