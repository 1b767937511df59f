//! The subproblem as a QP on a reusable Clarabel solver: the objective matrix P (effort plus
//! convexified Lagrangian curvature), q, and one solver per form (hard or elastic), built on
//! first use and updated in place afterwards.

use crate::error::Result;
use crate::ocp::backend::clarabel::{QpData, QpSolution, ReusableQp};
use crate::ocp::backend::scp::hessian::HessianBlocks;
use crate::ocp::backend::scp::merit::Evaluated;
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::transcription::collocation::Transcription;
use crate::ocp::transcription::program::SparseColumns;

/// The upper triangle of P: per point, the Hessian's pattern (Lagrangian curvature, sparse,
/// the same at every point) and the diagonal, which also carries the effort objective; no
/// entries for the virtual controls. Built in CSC order directly, so that its size grows with
/// the number of nonzeros only, and fixed, so that Clarabel's solver is updated in place.
struct ObjectiveMatrix {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// Per column of a point: its rows within the point (ascending, the diagonal last) and
    /// each one's position in the Hessian's pattern, if it has one.
    local: Vec<Vec<(usize, Option<usize>)>>,
}

impl ObjectiveMatrix {
    /// The pattern for `n` variables in points shaped like `hessian`, with `total_columns`
    /// columns.
    fn new(n: usize, hessian: &HessianBlocks, total_columns: usize) -> Self {
        let width = hessian.width();
        let mut local: Vec<Vec<(usize, Option<usize>)>> = vec![Vec::new(); width];
        for (e, &(a, b)) in hessian.pattern().iter().enumerate() {
            if a != b {
                local[b].push((a, Some(e)));
            }
        }
        for (b, rows) in local.iter_mut().enumerate() {
            rows.sort_unstable_by_key(|&(a, _)| a);
            rows.push((b, hessian.position(b, b)));
        }
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for column in 0..total_columns {
            if column < n {
                let start = column - column % width;
                rowval.extend(local[column % width].iter().map(|&(a, _)| start + a));
            }
            colptr.push(rowval.len());
        }
        Self {
            colptr,
            rowval,
            local,
        }
    }

    /// Values in CSC order: objective diagonal plus the Hessian blocks.
    fn values(&self, objective_diagonal: &[f64], hessian: &HessianBlocks) -> Vec<f64> {
        let w = self.local.len();
        let mut values = Vec::with_capacity(self.rowval.len());
        for (column, diagonal) in objective_diagonal.iter().enumerate() {
            let (j, b) = (column / w, column % w);
            for &(a, position) in &self.local[b] {
                let mut v = position.map_or(0.0, |e| hessian.values[j][e]);
                if a == b {
                    v += diagonal;
                }
                values.push(v);
            }
        }
        values
    }

    /// The matrix with the nonzeros `values` (CSC order, from [`Self::values`]).
    fn matrix(&self, values: Vec<f64>) -> SparseColumns {
        let columns = self.colptr.len() - 1;
        SparseColumns {
            nrows: columns,
            ncols: columns,
            colptr: self.colptr.clone(),
            rowval: self.rowval.clone(),
            nzval: values,
        }
    }
}

/// One form of the subproblem with its solver, built on first use and updated afterwards.
pub(super) struct SubproblemSolver {
    /// The form's pattern and scaling.
    pub(super) form: Subproblem,
    /// The pattern of P.
    objective_matrix: ObjectiveMatrix,
    /// Clarabel's solver, once built.
    solver: Option<ReusableQp>,
    /// The penalty the solver was built with (the elastic form's q carries it).
    penalty: f64,
    /// Whether Clarabel prints its progress.
    verbose: bool,
}

/// What the subproblem is built from at one iteration.
pub(super) struct SubproblemInputs<'a> {
    /// The diagonal of the effort objective's P in scaled variables.
    pub(super) objective_diagonal: &'a [f64],
    /// The convexified Lagrangian Hessian.
    pub(super) hessian: &'a HessianBlocks,
    /// The current iterate.
    pub(super) current: &'a Evaluated,
    /// It in scaled variables.
    pub(super) zeta_bar: &'a [f64],
    /// Trust radius (scaled variables).
    pub(super) radius: f64,
    /// Penalty weight λ of the virtual controls.
    pub(super) penalty: f64,
    /// Clarabel's tolerance: loose far from the solution, tight near it.
    pub(super) tolerance: f64,
    /// The branch each point's switching functions are held on.
    pub(super) modes: &'a [Vec<bool>],
    /// Whether points must lie on their held branch (no wrong-side allowance).
    pub(super) strict: bool,
}

impl SubproblemSolver {
    /// The form of `t` (elastic: with virtual controls) for Hessians on the pattern of
    /// `hessian`; `verbose` lets Clarabel print.
    pub(super) fn new(
        t: &Transcription,
        hessian: &HessianBlocks,
        objective_scale: f64,
        elastic: bool,
        verbose: bool,
    ) -> Result<Self> {
        let form = Subproblem::new(t, objective_scale, elastic)?;
        let columns = t.variable_count() + form.virtual_count;
        Ok(Self {
            objective_matrix: ObjectiveMatrix::new(t.variable_count(), hessian, columns),
            form,
            solver: None,
            penalty: f64::NAN,
            verbose,
        })
    }

    /// q = −Hζ̄ (the curvature's linear term about ζ̄), then λ for every virtual control.
    fn q(&self, inputs: &SubproblemInputs) -> Vec<f64> {
        let mut q: Vec<f64> = inputs
            .hessian
            .multiply(inputs.zeta_bar)
            .iter()
            .map(|v| -v)
            .collect();
        q.extend(std::iter::repeat_n(inputs.penalty, self.form.virtual_count));
        q
    }

    /// Solves the subproblem at the inputs, reusing the solver's pattern when it exists.
    pub(super) fn solve(
        &mut self,
        t: &Transcription,
        inputs: &SubproblemInputs,
    ) -> Result<QpSolution> {
        let p_values = self
            .objective_matrix
            .values(inputs.objective_diagonal, inputs.hessian);
        let a_values = self
            .form
            .a_values(t, &inputs.current.constraints, inputs.modes)?;
        let b = self.form.b(
            t,
            inputs.zeta_bar,
            &inputs.current.constraints,
            inputs.radius,
            inputs.modes,
            inputs.strict,
        );
        let q = self.q(inputs);
        let reusable = self.penalty == inputs.penalty || self.form.virtual_count == 0;
        let solver = match self.solver.take() {
            Some(mut solver) if reusable => {
                solver.update(&p_values, &q, &a_values, &b)?;
                solver
            }
            _ => {
                // First use, or a raised penalty (which only the elastic form's q carries).
                let data = QpData {
                    p: self.objective_matrix.matrix(p_values),
                    q,
                    a: self.form.a_matrix(a_values),
                    b,
                    zero_rows: self.form.zero_rows,
                };
                self.penalty = inputs.penalty;
                ReusableQp::new(&data, self.verbose)?
            }
        };
        let solver = self.solver.insert(solver);
        solver.set_tolerance(inputs.tolerance)?;
        Ok(solver.solve())
    }
}
