//! The settings of the SCP solver and what it returns: status, iteration history, result.

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::ocp::status::SolveStatus;

/// Settings of the SCP solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScpSettings {
    /// Largest number of subproblems (default 200).
    pub max_iterations: usize,
    /// Largest scaled constraint violation at a solution (default 1e-8).
    pub feasibility_tolerance: f64,
    /// Largest scaled stationarity residual at a solution (default 1e-8).
    pub optimality_tolerance: f64,
    /// Initial trust radius, in units of each variable's range (default 0.5).
    pub initial_trust_radius: f64,
    /// Initial penalty weight λ of the merit function and the virtual controls (default 1; raised
    /// to four times the largest multiplier whenever a multiplier exceeds λ/2).
    pub penalty: f64,
    /// Add the (convexified) curvature of the constraints to the subproblems: an SQP step
    /// instead of a first-order one (default true).
    pub second_order: bool,
    /// Let Clarabel print its own progress of every subproblem to stdout (default false;
    /// musco's progress reports go to an
    /// [`Observer`](crate::ocp::observer::Observer) instead).
    pub verbose: bool,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            feasibility_tolerance: 1e-8,
            optimality_tolerance: 1e-8,
            initial_trust_radius: 0.5,
            penalty: 1.0,
            second_order: true,
            verbose: false,
        }
    }
}

impl ScpSettings {
    /// Checks every setting, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(
            &format!("{prefix}.feasibility_tolerance"),
            self.feasibility_tolerance,
        )?;
        require_positive(
            &format!("{prefix}.optimality_tolerance"),
            self.optimality_tolerance,
        )?;
        require_positive(
            &format!("{prefix}.initial_trust_radius"),
            self.initial_trust_radius,
        )?;
        require_positive(&format!("{prefix}.penalty"), self.penalty)?;
        if self.max_iterations == 0 {
            return Err(Error::invalid(
                format!("{prefix}.max_iterations"),
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// One SCP iteration, for progress reports and tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScpIteration {
    /// Merit φ at the iterate after this iteration.
    pub merit: f64,
    /// Objective at that iterate.
    pub objective: f64,
    /// Scaled constraint violation there.
    pub infeasibility: f64,
    /// Scaled stationarity residual there.
    pub stationarity: f64,
    /// Trust radius used.
    pub trust_radius: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
    /// Clarabel iterations of the subproblem.
    pub qp_iterations: u32,
}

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
    /// Every iteration.
    pub history: Vec<ScpIteration>,
}
