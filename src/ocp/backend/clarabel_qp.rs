//! The convex subproblems of the SCP solver on Clarabel, with the sparsity pattern and the
//! factorisation's symbolic analysis kept across iterations: the solver is built once and
//! later iterations only update the values of A and b (`update_A`, `update_b`; presolve is off
//! and explicit zeros are kept, as Clarabel's data-updating API requires).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::error::{Error, Result};

/// A QP `min ½xᵀPx + qᵀx  s.t.  Ax + s = b`, with s in the zero cone on the first
/// `zero_rows` rows and in the nonnegative cone on the rest.
pub struct QpData {
    /// Upper triangle of P.
    pub p: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix.
    pub a: CscMatrix<f64>,
    /// Right-hand side.
    pub b: Vec<f64>,
    /// Number of equality rows (first).
    pub zero_rows: usize,
}

/// Outcome of one subproblem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to Clarabel's tolerances.
    Solved,
    /// Solved to Clarabel's reduced tolerances.
    AlmostSolved,
    /// Primal or dual infeasible.
    Infeasible,
    /// Iteration or time limit.
    MaxIterations,
    /// Numerical trouble.
    NumericalError,
}

/// The solution of one subproblem.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// Status.
    pub status: QpStatus,
    /// Primal solution.
    pub x: Vec<f64>,
    /// Dual solution (Clarabel's z: Px + q + Aᵀz = 0 at optimality).
    pub z: Vec<f64>,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// A Clarabel solver kept across subproblems with one sparsity pattern.
pub struct ReusableQp {
    solver: DefaultSolver<f64>,
}

fn settings(verbose: bool) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(verbose || std::env::var("CV").is_ok())
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .max_iter(200)
        .direct_solve_method(std::env::var("DSM").unwrap_or("qdldl".into()))
        .static_regularization_constant(
            std::env::var("SR")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1e-8),
        )
        .iterative_refinement_reltol(
            std::env::var("IRR")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1e-13),
        )
        .iterative_refinement_abstol(
            std::env::var("IRA")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1e-12),
        )
        .iterative_refinement_max_iter(
            std::env::var("IRM")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(10),
        )
        .build()
        .map_err(|e| Error::NoSolution(format!("Clarabel settings: {e}")))
}

impl ReusableQp {
    /// Builds the solver for `data`.
    pub fn new(data: &QpData, verbose: bool) -> Result<Self> {
        let cones = [
            SupportedConeT::ZeroConeT(data.zero_rows),
            SupportedConeT::NonnegativeConeT(data.b.len() - data.zero_rows),
        ];
        let solver = DefaultSolver::new(
            &data.p,
            &data.q,
            &data.a,
            &data.b,
            &cones,
            settings(verbose)?,
        )
        .map_err(|e| Error::NoSolution(format!("Clarabel rejected the subproblem: {e}")))?;
        Ok(Self { solver })
    }

    /// Replaces the values of P (upper triangle, same pattern and order of nonzeros), q, A
    /// (same pattern) and b.
    pub fn update(
        &mut self,
        p_values: &[f64],
        q: &[f64],
        a_values: &[f64],
        b: &[f64],
    ) -> Result<()> {
        self.solver
            .update_P(&p_values.to_vec())
            .and_then(|_| self.solver.update_q(&q.to_vec()))
            .and_then(|_| self.solver.update_A(&a_values.to_vec()))
            .and_then(|_| self.solver.update_b(&b.to_vec()))
            .map_err(|e| Error::NoSolution(format!("Clarabel data update: {e}")))
    }

    /// Sets Clarabel's feasibility and gap tolerances for the next solves.
    pub fn set_tolerance(&mut self, tolerance: f64) -> Result<()> {
        let mut settings = self.solver.settings().clone();
        if settings.tol_feas == tolerance {
            return Ok(());
        }
        settings.tol_feas = tolerance;
        settings.tol_gap_abs = tolerance;
        settings.tol_gap_rel = tolerance;
        self.solver
            .update_settings(settings)
            .map_err(|e| Error::NoSolution(format!("Clarabel settings: {e}")))
    }

    /// Solves the current subproblem.
    pub fn solve(&mut self) -> QpSolution {
        self.solver.solve();
        let solution = &self.solver.solution;
        let status = match solution.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => QpStatus::Infeasible,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            _ => QpStatus::NumericalError,
        };
        QpSolution {
            status,
            x: solution.x.clone(),
            z: solution.z.clone(),
            iterations: solution.iterations,
        }
    }
}
