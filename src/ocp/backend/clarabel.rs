//! The only module that talks to Clarabel (Goulart & Chen 2024): it maps musco's
//! [`ConicProgram`] and [`SolverOptions`] onto Clarabel's data and settings, and Clarabel's
//! statuses onto [`SolveStatus`].

use serde::Serialize;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::error::{Error, Result};
use crate::ocp::problem::SolverOptions;
use crate::ocp::transcription::program::{Cone, ConicProgram, SparseColumns};

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveStatus {
    /// Converged to the requested tolerances.
    Solved,
    /// Converged only to Clarabel's reduced tolerances.
    SolvedInaccurate,
    /// The constraints cannot all hold (Clarabel found a certificate).
    Infeasible,
    /// The iteration or time limit was reached.
    MaxIterations,
    /// Clarabel stopped for numerical reasons.
    NumericalError,
    /// Sequential convex programming (nonlinear problems): the trust region collapsed before
    /// the KKT test passed.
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

impl From<SolverStatus> for SolveStatus {
    fn from(status: SolverStatus) -> Self {
        match status {
            SolverStatus::Solved => Self::Solved,
            SolverStatus::AlmostSolved => Self::SolvedInaccurate,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Self::Infeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => Self::MaxIterations,
            _ => Self::NumericalError,
        }
    }
}

/// What the solver returned.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicSolution {
    /// Status.
    pub status: SolveStatus,
    /// Primal solution x.
    pub x: Vec<f64>,
    /// Objective of the program as Clarabel states it (scaled, without constant).
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's own solve time \[s\].
    pub solve_time: f64,
    /// Primal residual.
    pub primal_residual: f64,
    /// Dual residual.
    pub dual_residual: f64,
}

fn to_csc(m: &SparseColumns) -> CscMatrix<f64> {
    CscMatrix::new(
        m.nrows,
        m.ncols,
        m.colptr.clone(),
        m.rowval.clone(),
        m.nzval.clone(),
    )
}

/// Solves the program with Clarabel's default direct solver (QDLDL).
///
/// Iterative refinement and presolve are off in a first attempt: on the benchmark QPs they
/// took about 40 % of the solve time, and without them every bundled problem and test still
/// ends with residuals below 1e-9 (row equilibration keeps these KKT systems well
/// conditioned). Should that attempt end inaccurate or with a numerical error, the program is
/// solved again with Clarabel's defaults ([`solve_carefully`], which [`crate::ocp::solve`]
/// also uses when musco's own check of a solution finds it less accurate than the tolerance).
pub fn solve(program: &ConicProgram, options: &SolverOptions) -> Result<ConicSolution> {
    let fast = attempt(program, options, false)?;
    match fast.status {
        SolveStatus::SolvedInaccurate | SolveStatus::NumericalError => {
            attempt(program, options, true)
        }
        _ => Ok(fast),
    }
}

/// Solves the program with Clarabel's defaults (iterative refinement and presolve on).
pub fn solve_carefully(program: &ConicProgram, options: &SolverOptions) -> Result<ConicSolution> {
    attempt(program, options, true)
}

fn attempt(
    program: &ConicProgram,
    options: &SolverOptions,
    careful: bool,
) -> Result<ConicSolution> {
    let p = to_csc(&program.p);
    let a = to_csc(&program.a);
    let cones: Vec<SupportedConeT<f64>> = program
        .cones
        .iter()
        .map(|cone| match *cone {
            Cone::Zero(n) => SupportedConeT::ZeroConeT(n),
            Cone::Nonnegative(n) => SupportedConeT::NonnegativeConeT(n),
            Cone::Power(alpha) => SupportedConeT::PowerConeT(alpha),
        })
        .collect();
    let settings = DefaultSettings {
        verbose: options.verbose,
        max_iter: options.max_iterations,
        tol_gap_abs: options.tolerance,
        tol_gap_rel: options.tolerance,
        tol_feas: options.tolerance,
        iterative_refinement_enable: careful,
        presolve_enable: careful,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &program.q, &a, &program.b, &cones, settings)
        .map_err(|e| Error::NoSolution(format!("the conic program was rejected: {e}")))?;
    solver.solve();
    let solution = &solver.solution;
    Ok(ConicSolution {
        status: solution.status.into(),
        x: solution.x.clone(),
        objective: solution.obj_val,
        iterations: solution.iterations,
        solve_time: solution.solve_time,
        primal_residual: solution.r_prim,
        dual_residual: solution.r_dual,
    })
}
