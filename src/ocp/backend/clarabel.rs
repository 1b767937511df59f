//! The only module that talks to Clarabel (Goulart & Chen 2024): it maps musco's
//! [`ConicProgram`] and [`SolverOptions`] onto Clarabel's data and settings, and Clarabel's
//! statuses onto [`SolveStatus`]. Two uses: one-shot solves of a conic program ([`solve`],
//! [`solve_carefully`]) and a [`ReusableQp`] kept across the subproblems of sequential convex
//! programming, whose values are updated in place between iterations.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::error::{Error, Result};
use crate::ocp::problem::SolverOptions;
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::parts::Part;
use crate::ocp::transcription::program::{Cone, ConicProgram, SparseColumns};

/// The one mapping of Clarabel's statuses: dual infeasibility (an unbounded program, which
/// musco's programs with bounded variables cannot be) counts as a numerical error.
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
    /// Clarabel's own solve time \[s\] (of a program solved in parts: the wall time of them
    /// all).
    pub solve_time: f64,
    /// Primal residual.
    pub primal_residual: f64,
    /// Dual residual.
    pub dual_residual: f64,
}

/// musco's Clarabel settings, in one place; every setting not named here is Clarabel's
/// default (`DefaultSettings::default()`: e.g. static regularisation 1e-8, iterative refinement
/// with relative and absolute tolerances 1e-13 and 1e-12 and at most 10 steps).
struct Settings {
    /// `tol_feas`, `tol_gap_abs` and `tol_gap_rel`.
    tolerance: f64,
    /// `max_iter`.
    max_iterations: u32,
    /// `verbose`: Clarabel prints its own progress to stdout.
    verbose: bool,
    /// `iterative_refinement_enable` (Clarabel's default: on).
    refinement: bool,
    /// `presolve_enable` (Clarabel's default: on).
    presolve: bool,
    /// `direct_solve_method`, when not Clarabel's `"auto"`.
    direct_solve_method: Option<&'static str>,
}

impl Settings {
    /// A one-shot solve of a conic program: the problem's tolerance, iteration limit and
    /// verbosity; iterative refinement and presolve only when `careful` (see [`solve`]).
    fn one_shot(options: &SolverOptions, careful: bool) -> Self {
        Self {
            tolerance: options.tolerance,
            max_iterations: options.max_iterations,
            verbose: options.verbose,
            refinement: careful,
            presolve: careful,
            direct_solve_method: None,
        }
    }

    /// The subproblems of sequential convex programming: tolerance 1e-10 (until
    /// [`ReusableQp::set_tolerance`] changes it), at most 200 iterations, QDLDL, iterative
    /// refinement off until a solve needs it ([`ReusableQp::solve`]). Presolve is off, as
    /// Clarabel's data-updating API requires.
    fn subproblem(verbose: bool) -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 200,
            verbose,
            refinement: false,
            presolve: false,
            direct_solve_method: Some("qdldl"),
        }
    }

    /// Clarabel's settings. Explicit zeros are kept (`input_sparse_dropzeros` off, Clarabel's
    /// default), so that a pattern stays fixed under data updates.
    fn clarabel(&self) -> DefaultSettings<f64> {
        let defaults = DefaultSettings::default();
        DefaultSettings {
            verbose: self.verbose,
            max_iter: self.max_iterations,
            tol_gap_abs: self.tolerance,
            tol_gap_rel: self.tolerance,
            tol_feas: self.tolerance,
            iterative_refinement_enable: self.refinement,
            presolve_enable: self.presolve,
            input_sparse_dropzeros: false,
            direct_solve_method: match self.direct_solve_method {
                Some(method) => method.to_string(),
                None => defaults.direct_solve_method.clone(),
            },
            ..defaults
        }
    }
}

/// Clarabel's copy of a musco sparse matrix.
fn to_csc(m: &SparseColumns) -> CscMatrix<f64> {
    CscMatrix::new(
        m.nrows,
        m.ncols,
        m.colptr.clone(),
        m.rowval.clone(),
        m.nzval.clone(),
    )
}

/// Solves the program with Clarabel's default direct solver (QDLDL), each of its
/// independent parts ([`ConicProgram::independent_parts`]) as a program of its own, side by
/// side on the available threads.
///
/// Iterative refinement and presolve are off in a first attempt: on the benchmark QPs they
/// took about 40 % of the solve time, and without them every bundled problem and test still
/// ends with residuals below 1e-9 (row equilibration keeps these KKT systems well
/// conditioned). Should that attempt end inaccurate or with a numerical error, the program (the
/// part) is solved again with Clarabel's defaults ([`solve_carefully`], which the convex study
/// also uses when musco's own check of a solution finds it less accurate than the tolerance).
pub fn solve(program: &ConicProgram, options: &SolverOptions) -> Result<ConicSolution> {
    in_parts(program, options.verbose, |part| {
        let fast = attempt(part, options, false)?;
        match fast.status {
            SolveStatus::SolvedInaccurate | SolveStatus::NumericalError => {
                attempt(part, options, true)
            }
            _ => Ok(fast),
        }
    })
}

/// Solves the program with Clarabel's defaults (iterative refinement and presolve on), in
/// its independent parts as [`solve`] does.
pub fn solve_carefully(program: &ConicProgram, options: &SolverOptions) -> Result<ConicSolution> {
    in_parts(program, options.verbose, |part| {
        attempt(part, options, true)
    })
}

/// How bad a status is, for the status of a program solved in parts (the worst part's).
fn severity(status: SolveStatus) -> u8 {
    match status {
        SolveStatus::Solved => 0,
        SolveStatus::SolvedInaccurate => 1,
        SolveStatus::MaxIterations => 2,
        SolveStatus::Stalled => 3,
        SolveStatus::NumericalError => 4,
        SolveStatus::Infeasible => 5,
    }
}

/// `solve_part` on the whole program when it is one part; otherwise on every part at once
/// (rayon; one after another when Clarabel prints its progress, so that the parts' logs do not
/// interleave), their solutions put together: x in the program's order, the objectives and
/// the iterations summed, the worst status and residuals, the wall time of the whole.
fn in_parts(
    program: &ConicProgram,
    verbose: bool,
    solve_part: impl Fn(&ConicProgram) -> Result<ConicSolution> + Sync,
) -> Result<ConicSolution> {
    use rayon::prelude::*;
    let parts = program.independent_parts();
    if parts.len() == 1 {
        return solve_part(program);
    }
    let start = std::time::Instant::now();
    let solve = |part: &Part| solve_part(&program.part(part));
    let solutions: Vec<ConicSolution> = if verbose {
        parts.iter().map(solve).collect::<Result<_>>()?
    } else {
        parts.par_iter().map(solve).collect::<Result<_>>()?
    };
    let mut whole = ConicSolution {
        status: SolveStatus::Solved,
        x: vec![0.0; program.a.ncols],
        objective: 0.0,
        iterations: 0,
        solve_time: 0.0,
        primal_residual: 0.0,
        dual_residual: 0.0,
    };
    for (part, solution) in parts.iter().zip(&solutions) {
        for (&v, &x) in part.variables.iter().zip(&solution.x) {
            whole.x[v] = x;
        }
        if severity(solution.status) > severity(whole.status) {
            whole.status = solution.status;
        }
        whole.objective += solution.objective;
        whole.iterations += solution.iterations;
        whole.primal_residual = whole.primal_residual.max(solution.primal_residual);
        whole.dual_residual = whole.dual_residual.max(solution.dual_residual);
    }
    whole.solve_time = start.elapsed().as_secs_f64();
    Ok(whole)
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
    let settings = Settings::one_shot(options, careful).clarabel();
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

/// A QP `min ½xᵀPx + qᵀx  s.t.  Ax + s = b`, with s in the zero cone on the first
/// `zero_rows` rows and in the nonnegative cone on the rest.
pub struct QpData {
    /// Upper triangle of P.
    pub p: SparseColumns,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix.
    pub a: SparseColumns,
    /// Right-hand side.
    pub b: Vec<f64>,
    /// Number of equality rows (first).
    pub zero_rows: usize,
}

/// The solution of one QP.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// Status.
    pub status: SolveStatus,
    /// Primal solution.
    pub x: Vec<f64>,
    /// Dual solution (Clarabel's z: Px + q + Aᵀz = 0 at optimality).
    pub z: Vec<f64>,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// A Clarabel solver kept across QPs of one sparsity pattern, with the factorisation's
/// symbolic analysis: it is built once, and later QPs only update the values of P, q, A and b
/// in place (`update_P`, `update_q`, `update_A`, `update_b`).
pub struct ReusableQp {
    solver: DefaultSolver<f64>,
}

impl ReusableQp {
    /// Builds the solver for `data`; `verbose` lets Clarabel print its progress of every
    /// solve to stdout.
    pub fn new(data: &QpData, verbose: bool) -> Result<Self> {
        let cones = [
            SupportedConeT::ZeroConeT(data.zero_rows),
            SupportedConeT::NonnegativeConeT(data.b.len() - data.zero_rows),
        ];
        let solver = DefaultSolver::new(
            &to_csc(&data.p),
            &data.q,
            &to_csc(&data.a),
            &data.b,
            &cones,
            Settings::subproblem(verbose).clarabel(),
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

    /// Turns Clarabel's iterative refinement on or off for the next solves; whether Clarabel
    /// took the change (it refuses only settings fixed at setup, which this is not).
    fn set_refinement(&mut self, on: bool) -> bool {
        let mut settings = self.solver.settings().clone();
        settings.iterative_refinement_enable = on;
        self.solver.update_settings(settings).is_ok()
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

    /// Solves the current QP: first without iterative refinement, which costs about a third of
    /// a solve on the Winters–Stark point-to-point elbow's subproblems; a solve that ends
    /// inaccurate or in a numerical error is repeated with it, as [`solve`] repeats a conic
    /// program carefully. The iterations are those of both solves.
    pub fn solve(&mut self) -> QpSolution {
        self.solver.solve();
        let mut iterations = self.solver.solution.iterations;
        let troubled = matches!(
            SolveStatus::from(self.solver.solution.status),
            SolveStatus::SolvedInaccurate | SolveStatus::NumericalError
        );
        if troubled && self.set_refinement(true) {
            self.solver.solve();
            iterations += self.solver.solution.iterations;
            self.set_refinement(false);
        }
        let solution = &self.solver.solution;
        QpSolution {
            status: solution.status.into(),
            x: solution.x.clone(),
            z: solution.z.clone(),
            iterations,
        }
    }
}
