//! Sequential convex programming for the transcribed nonlinear problem: an exact-penalty
//! trust-region method in the manner of SCvx (Mao, Szmuk & Açıkmeşe 2018).
//!
//! At the iterate z̄ the equality constraints c(z) = 0 are linearised with their exact
//! Jacobian, `c(z̄) + J(z̄)(z − z̄) = v`, and the virtual control v is penalised by λ‖v‖₁, which
//! keeps every subproblem feasible. The subproblem — the exact quadratic effort objective, the
//! linearised constraints, the variable bounds, and a box trust region |z − z̄| ≤ r (in scaled
//! variables) — is a QP solved by Clarabel. The step is accepted when the true merit
//! `φ(z) = J(z) + λ‖c(z)‖₁` falls by at least a tenth of the predicted fall; the trust region
//! shrinks on poor agreement and grows on good agreement at its boundary.
//!
//! It stops on a first-order (KKT) test of the nonlinear problem, evaluated independently of
//! the subproblem: the constraint violation ‖c(z)‖∞ (scaled) and the stationarity residual
//! ‖∇J(z) + J(z)ᵀy + bound multipliers‖∞, with the subproblem's multipliers y but the
//! Jacobian re-evaluated at the new point. A problem with linear constraints passes the test
//! after its first subproblem.

use faer::sparse::{Pair, SparseColMat, SymbolicSparseColMat};
use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::ocp::backend::clarabel::{QpData, QpSolution, ReusableQp, SolveStatus};
use crate::ocp::backend::scp::hessian::{lagrangian_hessian, HessianBlocks};
use crate::ocp::backend::scp::newton::{newton_step, KktPoint, NewtonStep};
use crate::ocp::model::PointEvaluation;
use crate::ocp::observer::{Event, NullObserver, Observer, Trial};
use crate::ocp::transcription::collocation::{
    ConstraintValues, RowKind, Transcription, SWITCH_TOLERANCE,
};
use crate::ocp::transcription::program::SparseColumns;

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
    /// musco's progress reports go to an [`Observer`] instead).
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

/// Why the SCP solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScpStatus {
    /// The KKT test passed.
    Solved,
    /// A stationary point of the merit function with the constraints violated, at the largest
    /// penalty: the problem is (locally) infeasible.
    Infeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// The trust region collapsed without passing the KKT test.
    Stalled,
    /// A subproblem could not be solved.
    NumericalError,
}

impl ScpStatus {
    /// The name used in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::Infeasible => "infeasible",
            Self::MaxIterations => "max-iterations",
            Self::Stalled => "stalled",
            Self::NumericalError => "numerical-error",
        }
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
    pub status: ScpStatus,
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

/// The fixed-pattern subproblem: scaling, pattern and the Clarabel solver.
struct Subproblem {
    variable_scale: Vec<f64>,
    row_scale: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The bounds in scaled variables ζ = z/σ.
    scaled_lower: Vec<f64>,
    scaled_upper: Vec<f64>,
    free: Vec<usize>,
    fixed: Vec<usize>,
    objective_diagonal: Vec<f64>,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: faer::sparse::Argsort<usize>,
    constant_values: Vec<f64>,
    zero_rows: usize,
    rows: usize,
    /// Number of virtual-control columns (2m for the elastic subproblem, 0 for the hard one).
    virtual_count: usize,
    /// The switching functions of the model, and the first row of their sign constraints.
    switching: Vec<Vec<(usize, f64)>>,
    switch_row_start: usize,
}

impl Subproblem {
    fn new(t: &Transcription, objective_scale: f64, elastic: bool) -> Result<Self> {
        let n = t.variable_count();
        let m = t.constraint_count();
        let width = t.point_width();
        let point_scales: Vec<f64> = t
            .model
            .state_scales()
            .into_iter()
            .chain(t.model.control_scales())
            .collect();
        let variable_scale: Vec<f64> = (0..n).map(|i| point_scales[i % width]).collect();
        let states = t.model.state_names().len();
        let row_scale: Vec<f64> = (0..m)
            .map(|r| match t.row_kind(r) {
                RowKind::Defect(s) | RowKind::Periodic(s) => 1.0 / point_scales[s],
                RowKind::ControlInterpolation(c) => 1.0 / point_scales[states + c],
                RowKind::Path(_) => 1.0,
            })
            .collect();
        let (lower, upper) = t.variable_bounds();
        let (fixed, free): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| lower[i] == upper[i]);
        let weights = t.quadrature_weights();
        let control_weights = t.model.control_weights();
        let mut objective_diagonal = vec![0.0; n];
        for (j, quadrature) in weights.iter().enumerate() {
            for (c, w) in control_weights.iter().enumerate() {
                objective_diagonal[t.control_index(j, c)] = 2.0 * objective_scale * quadrature * w;
            }
        }
        // Rows: [linearised constraints (m), fixed values] zero cone; [lower bounds, upper
        // bounds of free variables, (v⁺ ≥ 0, v⁻ ≥ 0)] nonnegative cone. Columns: [ζ (n),
        // (v⁺, v⁻)]; the virtual controls v exist only in the elastic subproblem.
        let virtual_count = if elastic { 2 * m } else { 0 };
        let mut pairs: Vec<Pair<usize, usize>> = t
            .jacobian_pattern()
            .iter()
            .map(|&(row, col)| Pair { row, col })
            .collect();
        let switching = t.model.switching_functions();
        let switch_row_start = m + fixed.len() + 2 * free.len();
        for j in 0..t.point_count() {
            for (k, function) in switching.iter().enumerate() {
                for &(column, _) in function {
                    pairs.push(Pair {
                        row: switch_row_start + j * switching.len() + k,
                        col: j * width + column,
                    });
                }
            }
        }
        let mut constant_values = Vec::new();
        let mut push = |row: usize, col: usize, value: f64, pairs: &mut Vec<Pair<usize, usize>>| {
            pairs.push(Pair { row, col });
            constant_values.push(value);
        };
        if elastic {
            for r in 0..m {
                push(r, n + r, -1.0, &mut pairs);
                push(r, n + m + r, 1.0, &mut pairs);
            }
        }
        let mut row = m;
        for &i in &fixed {
            push(row, i, 1.0, &mut pairs);
            row += 1;
        }
        let zero_rows = row;
        for &i in &free {
            push(row, i, -1.0, &mut pairs);
            push(row + free.len(), i, 1.0, &mut pairs);
            row += 1;
        }
        row += free.len() + t.point_count() * switching.len();
        for r in 0..virtual_count {
            push(row + r, n + r, -1.0, &mut pairs);
        }
        let rows = row + virtual_count;
        let (symbolic, argsort) =
            SymbolicSparseColMat::try_new_from_indices(rows, n + virtual_count, &pairs)
                .map_err(|e| Error::NoSolution(format!("subproblem pattern: {e:?}")))?;
        let scaled_lower = lower
            .iter()
            .zip(&variable_scale)
            .map(|(l, s)| l / s)
            .collect();
        let scaled_upper = upper
            .iter()
            .zip(&variable_scale)
            .map(|(u, s)| u / s)
            .collect();
        Ok(Self {
            variable_scale,
            row_scale,
            lower,
            upper,
            scaled_lower,
            scaled_upper,
            free,
            fixed,
            objective_diagonal,
            symbolic,
            argsort,
            constant_values,
            zero_rows,
            rows,
            virtual_count,
            switching,
            switch_row_start,
        })
    }

    /// ζ = z/σ.
    fn scaled(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(&self.variable_scale)
            .map(|(v, s)| v / s)
            .collect()
    }

    /// z = σ·ζ.
    fn physical(&self, zeta: &[f64]) -> Vec<f64> {
        zeta.iter()
            .zip(&self.variable_scale)
            .map(|(v, s)| v * s)
            .collect()
    }

    /// The constraint Jacobian values (pattern order) in scaled rows and variables.
    fn scaled_jacobian(&self, t: &Transcription, jacobian: &[f64]) -> Vec<f64> {
        t.jacobian_pattern()
            .iter()
            .zip(jacobian)
            .map(|(&(row, col), v)| self.row_scale[row] * v * self.variable_scale[col])
            .collect()
    }

    /// Constraint values in scaled rows.
    fn scaled_residuals(&self, values: &[f64]) -> Vec<f64> {
        values
            .iter()
            .zip(&self.row_scale)
            .map(|(c, s)| c * s)
            .collect()
    }

    /// Multipliers of the scaled rows as multipliers of the physical constraints.
    fn physical_multipliers(&self, duals: &[f64]) -> Vec<f64> {
        duals
            .iter()
            .zip(&self.row_scale)
            .map(|(y, r)| y * r)
            .collect()
    }

    /// Nonzeros of A (CSC order) with the Jacobian values of `c` and the sign constraints that
    /// keep every point on its branch, `−σ·s(w) ≤ 0` with σ = ±1 from `modes[j][k]`.
    fn a_values(
        &self,
        t: &Transcription,
        c: &ConstraintValues,
        modes: &[Vec<bool>],
    ) -> Result<Vec<f64>> {
        let mut values = self.scaled_jacobian(t, &c.jacobian);
        values.reserve(self.constant_values.len());
        let width = t.point_width();
        for (j, point_modes) in modes.iter().enumerate() {
            for (function, &mode) in self.switching.iter().zip(point_modes) {
                let sign = if mode { 1.0 } else { -1.0 };
                for &(column, coefficient) in function {
                    values.push(-sign * coefficient * self.variable_scale[j * width + column]);
                }
            }
        }
        values.extend_from_slice(&self.constant_values);
        let matrix = SparseColMat::<usize, f64>::new_from_argsort(
            self.symbolic.clone(),
            &self.argsort,
            &values,
        )
        .map_err(|e| Error::NoSolution(format!("subproblem assembly: {e:?}")))?;
        Ok(matrix.val().to_vec())
    }

    /// Right-hand side at the scaled iterate ζ̄ with trust radius r. The sign constraints of
    /// the branches allow at most the violation ζ̄ already has, so ζ̄ itself satisfies them;
    /// `strict` (the final phase) allows none, so that every point ends on its own branch.
    fn b(
        &self,
        t: &Transcription,
        zeta: &[f64],
        c: &ConstraintValues,
        radius: f64,
        modes: &[Vec<bool>],
        strict: bool,
    ) -> Vec<f64> {
        let m = t.constraint_count();
        let mut b = vec![0.0; self.rows];
        // J z̄ − c(z̄), scaled.
        for (&(row, col), &v) in t.jacobian_pattern().iter().zip(&c.jacobian) {
            b[row] += v * zeta[col] * self.variable_scale[col];
        }
        for ((value, scale), residual) in b[..m].iter_mut().zip(&self.row_scale).zip(&c.values) {
            *value = scale * (*value - residual);
        }
        for (k, &i) in self.fixed.iter().enumerate() {
            b[m + k] = self.scaled_lower[i];
        }
        let base = self.zero_rows;
        for (k, &i) in self.free.iter().enumerate() {
            b[base + k] = -self.scaled_lower[i].max(zeta[i] - radius);
            b[base + self.free.len() + k] = self.scaled_upper[i].min(zeta[i] + radius);
        }
        let width = t.point_width();
        for (j, point_modes) in modes.iter().enumerate() {
            for (k, (function, &mode)) in self.switching.iter().zip(point_modes).enumerate() {
                let sign = if mode { 1.0 } else { -1.0 };
                let value: f64 = function
                    .iter()
                    .map(|&(column, coefficient)| {
                        coefficient
                            * zeta[j * width + column]
                            * self.variable_scale[j * width + column]
                    })
                    .sum();
                // Strict in the final phase: a point left a hair on the wrong side of a switch
                // it was flipped at would carry the other branch's dynamics.
                b[self.switch_row_start + j * self.switching.len() + k] = if strict {
                    0.0
                } else {
                    (-sign * value).max(0.0)
                };
            }
        }
        b
    }

    /// A Newton step's multipliers laid out as this subproblem's duals.
    fn duals_from(&self, step: &NewtonStep, m: usize) -> Vec<f64> {
        let mut duals = vec![0.0; self.rows];
        duals[..m].copy_from_slice(&step.multipliers);
        let base = self.zero_rows;
        for (k, &i) in self.free.iter().enumerate() {
            duals[base + k] = step.bound_multipliers[i][0];
            duals[base + self.free.len() + k] = step.bound_multipliers[i][1];
        }
        duals
    }

    /// A with the nonzeros `values` (CSC order, from [`Self::a_values`]).
    fn a_matrix(&self, values: Vec<f64>) -> SparseColumns {
        SparseColumns {
            nrows: self.rows,
            ncols: self.symbolic.ncols(),
            colptr: self.symbolic.col_ptr().to_vec(),
            rowval: self.symbolic.row_idx().to_vec(),
            nzval: values,
        }
    }
}

/// max |vᵢ|.
fn largest_magnitude(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// The exact penalty λ for multipliers of largest magnitude `largest`: raised to 4·largest
/// when a multiplier exceeds λ/2 (the penalty must dominate the multipliers for the merit to
/// be exact; Han 1977), else kept.
fn raised_penalty(penalty: f64, largest: f64) -> f64 {
    if largest > 0.5 * penalty {
        4.0 * largest
    } else {
        penalty
    }
}

/// A switching function (linear in the point's variables) at the point whose variables start
/// `point`.
fn switching_value(function: &[(usize, f64)], point: &[f64]) -> f64 {
    function.iter().map(|&(column, c)| c * point[column]).sum()
}

/// Flips the branch of every point whose sign constraint is active (switching function within
/// 1e-6 of zero) with a multiplier above `threshold`; returns how many were flipped.
///
/// A point that has already crossed once and is pressed back against the switch from the other
/// side is at a minimum on the kink (both one-sided problems want to cross): it stays, and its
/// sign constraint's multiplier counts in the stationarity test.
fn flip_modes(
    sub: &Subproblem,
    duals: &[f64],
    at: &Evaluated,
    t: &Transcription,
    modes: &mut [Vec<bool>],
    crossed: &mut [Vec<bool>],
    threshold: f64,
) -> usize {
    let width = t.point_width();
    let count = sub.switching.len();
    let mut flips = 0;
    for (j, (point_modes, point_crossed)) in modes.iter_mut().zip(crossed.iter_mut()).enumerate() {
        for (k, function) in sub.switching.iter().enumerate() {
            let value = switching_value(function, &at.z[j * width..]);
            let dual = duals[sub.switch_row_start + j * count + k];
            if value.abs() > SWITCH_TOLERANCE {
                // Away from the switch: no longer held at a kink.
                point_crossed[k] = false;
            } else if dual > threshold && !point_crossed[k] {
                point_modes[k] = !point_modes[k];
                point_crossed[k] = true;
                flips += 1;
            }
        }
    }
    flips
}

/// Sets the branch of every point that lies beyond the switch tolerance on the wrong side of
/// its held branch to the branch it is on; returns how many.
fn adopt_own_branches(
    sub: &Subproblem,
    t: &Transcription,
    at: &Evaluated,
    modes: &mut [Vec<bool>],
    crossed: &mut [Vec<bool>],
) -> usize {
    let width = t.point_width();
    let mut adopted = 0;
    for (j, (point_modes, point_crossed)) in modes.iter_mut().zip(crossed.iter_mut()).enumerate() {
        for (k, function) in sub.switching.iter().enumerate() {
            let value = switching_value(function, &at.z[j * width..]);
            if value.abs() > SWITCH_TOLERANCE && (value > 0.0) != point_modes[k] {
                point_modes[k] = value > 0.0;
                point_crossed[k] = false;
                adopted += 1;
            }
        }
    }
    adopted
}

/// Subproblems the strict final phase may take before the iterate that passed the KKT test
/// with the wrong-side allowance is returned instead.
const STRICT_PHASE_ITERATIONS: usize = 3;

/// Whether some point lies on the wrong side of the switch its branch is held at (within the
/// switch tolerance, where it is linearised on the held branch).
fn off_branch(sub: &Subproblem, t: &Transcription, at: &Evaluated, modes: &[Vec<bool>]) -> bool {
    let width = t.point_width();
    modes.iter().enumerate().any(|(j, point_modes)| {
        sub.switching
            .iter()
            .zip(point_modes)
            .any(|(function, &mode)| {
                let value = switching_value(function, &at.z[j * width..]);
                if mode {
                    value < 0.0
                } else {
                    value > 0.0
                }
            })
    })
}

/// ‖ρ∘(c(z̄) + J(z̄)(z − z̄))‖₁: the scaled violation the linearisation at z̄ predicts at z.
fn linearized_violation(t: &Transcription, sub: &Subproblem, at: &Evaluated, z: &[f64]) -> f64 {
    let mut linear = at.constraints.values.clone();
    for (&(row, col), &v) in t.jacobian_pattern().iter().zip(&at.constraints.jacobian) {
        linear[row] += v * (z[col] - at.z[col]);
    }
    linear
        .iter()
        .zip(&sub.row_scale)
        .map(|(c, s)| (c * s).abs())
        .sum()
}

/// Objective ∫ Σ w u² dt (unscaled).
fn objective(t: &Transcription, z: &[f64]) -> f64 {
    let weights = t.quadrature_weights();
    let control_weights = t.model.control_weights();
    (0..t.point_count())
        .map(|j| {
            weights[j]
                * control_weights
                    .iter()
                    .enumerate()
                    .map(|(c, w)| w * z[t.control_index(j, c)].powi(2))
                    .sum::<f64>()
        })
        .sum()
}

/// Everything evaluated at one iterate.
#[derive(Clone)]
struct Evaluated {
    z: Vec<f64>,
    constraints: ConstraintValues,
    objective: f64,
    violation_l1: f64,
    violation_max: f64,
}

fn evaluate(
    t: &Transcription,
    sub: &Subproblem,
    z: Vec<f64>,
    modes: Option<&[Vec<bool>]>,
    points: &mut [PointEvaluation],
) -> Result<Evaluated> {
    t.evaluate_points(&z, modes, points)?;
    let mut constraints = ConstraintValues {
        values: vec![0.0; t.constraint_count()],
        jacobian: vec![0.0; t.jacobian_pattern().len()],
    };
    t.constraints(&z, points, &mut constraints);
    let scaled = constraints
        .values
        .iter()
        .zip(&sub.row_scale)
        .map(|(c, s)| (c * s).abs());
    let (violation_l1, violation_max) = scaled.fold((0.0, 0.0), |(sum, max): (f64, f64), v| {
        (sum + v, max.max(v))
    });
    if !(violation_l1.is_finite()) {
        return Err(Error::NonFinite {
            what: "the collocation constraints".into(),
            time: f64::NAN,
        });
    }
    Ok(Evaluated {
        objective: objective(t, &z),
        z,
        constraints,
        violation_l1,
        violation_max,
    })
}

/// The upper triangle of P: per point, a dense block (Lagrangian curvature) whose diagonal also
/// carries the effort objective; no entries for the virtual controls.
struct ObjectiveMatrix {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    width: usize,
}

impl ObjectiveMatrix {
    fn new(n: usize, width: usize, total_columns: usize) -> Self {
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for column in 0..total_columns {
            if column < n {
                let start = column - column % width;
                rowval.extend(start..=column);
            }
            colptr.push(rowval.len());
        }
        Self {
            colptr,
            rowval,
            width,
        }
    }

    /// Values in CSC order: objective diagonal plus the Hessian blocks.
    fn values(&self, objective_diagonal: &[f64], hessian: &HessianBlocks) -> Vec<f64> {
        let w = self.width;
        let mut values = Vec::with_capacity(self.rowval.len());
        for (column, diagonal) in objective_diagonal.iter().enumerate() {
            let (j, b) = (column / w, column % w);
            for a in 0..=b {
                let mut v = hessian.blocks[j][a * w + b];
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
struct SubproblemSolver {
    form: Subproblem,
    objective_matrix: ObjectiveMatrix,
    solver: Option<ReusableQp>,
    penalty: f64,
    /// Whether Clarabel prints its progress.
    verbose: bool,
}

/// What the subproblem is built from at one iteration.
struct SubproblemInputs<'a> {
    objective_diagonal: &'a [f64],
    hessian: &'a HessianBlocks,
    current: &'a Evaluated,
    zeta_bar: &'a [f64],
    radius: f64,
    penalty: f64,
    /// Clarabel's tolerance: loose far from the solution, tight near it.
    tolerance: f64,
    /// The branch each point's switching functions are held on.
    modes: &'a [Vec<bool>],
    /// Whether points must lie on their held branch (no wrong-side allowance).
    strict: bool,
}

impl SubproblemSolver {
    fn new(t: &Transcription, objective_scale: f64, elastic: bool, verbose: bool) -> Result<Self> {
        let form = Subproblem::new(t, objective_scale, elastic)?;
        let columns = t.variable_count() + form.virtual_count;
        Ok(Self {
            objective_matrix: ObjectiveMatrix::new(t.variable_count(), t.point_width(), columns),
            form,
            solver: None,
            penalty: f64::NAN,
            verbose,
        })
    }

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
    fn solve(&mut self, t: &Transcription, inputs: &SubproblemInputs) -> Result<QpSolution> {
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

/// Solves the transcribed problem from the initial guess `z0` (physical units), reporting to
/// no observer (see [`solve_observed`]).
pub fn solve(t: &Transcription, z0: Vec<f64>, settings: &ScpSettings) -> Result<ScpResult> {
    solve_observed(t, z0, settings, &mut NullObserver)
}

/// Solves the transcribed problem from the initial guess `z0` (physical units), reporting
/// every iteration and switching decision to `observer`.
///
/// Each iteration first solves the subproblem with the linearised constraints imposed exactly
/// (smaller and faster); only when that is infeasible (far from a solution, or with a small
/// trust region) is the elastic form with penalised virtual controls solved instead.
pub fn solve_observed(
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
) -> Result<ScpResult> {
    settings.validate("solver")?;
    let n = t.variable_count();
    let m = t.constraint_count();
    let objective_scale = 1.0 / t.duration;
    let mut hard = SubproblemSolver::new(t, objective_scale, false, settings.verbose)?;
    let mut elastic = SubproblemSolver::new(t, objective_scale, true, settings.verbose)?;
    let sub = &hard.form;
    let variable_scale = sub.variable_scale.clone();
    let mut points: Vec<PointEvaluation> = (0..t.point_count())
        .map(|_| PointEvaluation::for_model(t.model))
        .collect();
    let z0: Vec<f64> = z0
        .iter()
        .enumerate()
        .map(|(i, &v)| v.clamp(sub.lower[i], sub.upper[i]))
        .collect();
    let mut current = evaluate(t, sub, z0, None, &mut points)?;
    let mut penalty = settings.penalty;
    let mut radius = settings.initial_trust_radius;
    let scaled =
        |z: &[f64]| -> Vec<f64> { z.iter().zip(&variable_scale).map(|(v, s)| v / s).collect() };
    let objective_diagonal: Vec<f64> = sub
        .objective_diagonal
        .iter()
        .zip(&variable_scale)
        .map(|(d, s)| d * s * s)
        .collect();
    let mut hessian = HessianBlocks::zeros(t.point_width(), t.point_count());
    let states = t.model.state_names().len();
    let mut modes: Vec<Vec<bool>> = (0..t.point_count())
        .map(|j| {
            t.model
                .modes(&current.z[t.state_index(j, 0)..t.state_index(j, 0) + states])
        })
        .collect();
    let mut crossed: Vec<Vec<bool>> = modes.iter().map(|m| vec![false; m.len()]).collect();
    // Set once the KKT test passes with a point a hair on the wrong side of its switch; the
    // iterate that passed it is kept, and returned if the strict phase does not pass within
    // `STRICT_PHASE_ITERATIONS`.
    let mut strict = false;
    let mut passed: Option<(Evaluated, f64, usize)> = None;
    let mut history: Vec<ScpIteration> = Vec::new();
    let merit =
        |e: &Evaluated, penalty: f64| objective_scale * e.objective + penalty * e.violation_l1;
    // Whether the next iteration first tries a Newton step, and the (row-scaled) multipliers
    // of the last Hessian.
    let mut newton_ready = false;
    let mut hessian_multipliers = vec![0.0; m];
    let mut last_duals = vec![0.0; hard.form.rows];

    for iteration in 0..settings.max_iterations {
        if let Some((kept, stationarity, at)) = &passed {
            if history.len() >= at + STRICT_PHASE_ITERATIONS {
                return Ok(finish(
                    ScpStatus::Solved,
                    kept.clone(),
                    *stationarity,
                    history,
                ));
            }
        }
        let zeta_bar = scaled(&current.z);
        if newton_ready {
            newton_ready = false;
            let proposal = try_newton(
                t,
                &hard.form,
                &current,
                &zeta_bar,
                &objective_diagonal,
                radius,
                &hessian_multipliers,
                &last_duals,
                &mut points,
            )?;
            if let Some((candidate, step)) = proposal {
                let old_merit = merit(&current, penalty);
                let new_penalty = raised_penalty(penalty, largest_magnitude(&step.multipliers));
                // The same merit as every other step, at the penalty of both ends.
                let decreased = merit(&candidate, penalty) <= old_merit + 1e-12 * old_merit.abs()
                    && merit(&candidate, new_penalty)
                        <= merit(&current, new_penalty) * (1.0 + 1e-12);
                if decreased {
                    let duals = hard.form.duals_from(&step, m);
                    let zeta_new = scaled(&candidate.z);
                    let stationarity = stationarity(
                        t,
                        &hard.form,
                        &candidate,
                        &duals,
                        &objective_diagonal,
                        &zeta_new,
                        radius,
                        &modes,
                    );
                    penalty = new_penalty;
                    current = candidate;
                    last_duals = duals;
                    let record = ScpIteration {
                        merit: merit(&current, penalty),
                        objective: current.objective,
                        infeasibility: current.violation_max,
                        stationarity,
                        trust_radius: radius,
                        accepted: true,
                        qp_iterations: 0,
                    };
                    history.push(record);
                    observer.observe(&Event::NewtonStep {
                        iteration,
                        record: &record,
                    });
                    if current.violation_max <= settings.feasibility_tolerance
                        && stationarity <= settings.optimality_tolerance
                    {
                        return Ok(finish(ScpStatus::Solved, current, stationarity, history));
                    }
                    if settings.second_order {
                        let multipliers = hard.form.physical_multipliers(&step.multipliers);
                        lagrangian_hessian(
                            t,
                            &current.z,
                            &variable_scale,
                            &multipliers,
                            true,
                            &mut hessian,
                        )?;
                        hessian_multipliers = multipliers;
                    }
                    newton_ready = true;
                    continue;
                }
            }
        }
        // Solve subproblems only as accurately as the iterate deserves.
        let progress = history
            .last()
            .map_or(1.0, |h| h.stationarity.max(current.violation_max));
        // The first subproblem of a smooth model is solved tightly: for a convex problem it is
        // the answer. (A switching model's first step flips branches and is redone anyway.)
        let tolerance = if history.is_empty() && modes.iter().all(|m| m.is_empty()) {
            1e-10
        } else {
            (1e-2 * progress).clamp(1e-10, 1e-6)
        };
        let inputs = SubproblemInputs {
            objective_diagonal: &objective_diagonal,
            hessian: &hessian,
            current: &current,
            zeta_bar: &zeta_bar,
            radius,
            penalty,
            tolerance,
            modes: &modes,
            strict,
        };
        let mut solution = hard.solve(t, &inputs)?;
        let mut used = &hard;
        if !matches!(
            solution.status,
            SolveStatus::Solved | SolveStatus::SolvedInaccurate
        ) {
            solution = elastic.solve(t, &inputs)?;
            used = &elastic;
        }
        if !matches!(
            solution.status,
            SolveStatus::Solved | SolveStatus::SolvedInaccurate
        ) {
            return Ok(finish(
                ScpStatus::NumericalError,
                current,
                f64::NAN,
                history,
            ));
        }
        let sub = &used.form;
        let mut zeta_new = solution.x[..n].to_vec();
        let z_new = sub.physical(&zeta_new);
        let linearized_l1 = linearized_violation(t, sub, &current, &z_new);
        let step: Vec<f64> = zeta_new.iter().zip(&zeta_bar).map(|(a, b)| a - b).collect();
        let curvature = hessian.quadratic_form(&step);
        let mut candidate = match evaluate(t, sub, z_new, Some(&modes), &mut points) {
            Ok(c) => c,
            Err(_) => {
                radius *= 0.25;
                continue;
            }
        };
        let old_merit = merit(&current, penalty);
        let predicted = old_merit
            - (objective_scale * candidate.objective + curvature + penalty * linearized_l1);
        let actual = old_merit - merit(&candidate, penalty);
        // Below this the predicted and actual reductions are at the level of the subproblem's
        // tolerances: the model is exact to working precision and the step is taken.
        let noise = 1e-9 * old_merit.abs().max(f64::MIN_POSITIVE);
        let ratio_of = |actual: f64| {
            if predicted.abs() <= noise {
                1.0
            } else {
                actual / predicted
            }
        };
        let mut ratio = ratio_of(actual);
        let mut accepted = ratio >= 0.1 || (predicted <= 0.0 && actual >= 0.0);
        // The constraints' curvature spoiled a step the model liked (the Maratos effect):
        // a second-order correction pulls the trial point back onto the constraints.
        if !accepted && settings.second_order && candidate.violation_l1 > linearized_l1 {
            if let Some(z) = second_order_correction(t, sub, &current, &candidate, radius) {
                if let Ok(corrected) = evaluate(t, sub, z, Some(&modes), &mut points) {
                    let corrected_ratio = ratio_of(old_merit - merit(&corrected, penalty));
                    if corrected_ratio >= 0.1 && predicted > 0.0 {
                        observer.observe(&Event::SecondOrderCorrection {
                            iteration,
                            ratio,
                            corrected_ratio,
                        });
                        zeta_new = scaled(&corrected.z);
                        candidate = corrected;
                        ratio = corrected_ratio;
                        accepted = true;
                    }
                }
            }
        }
        let stationarity = stationarity(
            t,
            sub,
            &candidate,
            &solution.z,
            &objective_diagonal,
            &zeta_new,
            radius,
            &modes,
        );
        let trial = Trial {
            objective: candidate.objective,
            infeasibility: candidate.violation_max,
            ratio,
            elastic: sub.virtual_count > 0,
        };
        // Multipliers larger than the penalty mean the exact penalty is too weak. One far
        // smaller (after an elastic phase with huge multipliers) would leave the objective
        // negligible in the merit and the steps crawling: the penalty follows it back down,
        // after an accepted step, never below the setting (lowering λ cannot raise φ).
        let largest_multiplier = largest_magnitude(&solution.z[..m]);
        penalty = if accepted && 4.0 * largest_multiplier < 0.01 * penalty {
            (4.0 * largest_multiplier).max(settings.penalty)
        } else {
            raised_penalty(penalty, largest_multiplier)
        };
        let step_length = largest_magnitude(&step);
        if accepted {
            current = candidate;
            // The hard form's rows come first in the elastic form too.
            last_duals.copy_from_slice(&solution.z[..hard.form.rows]);
            let record = ScpIteration {
                merit: merit(&current, penalty),
                objective: current.objective,
                infeasibility: current.violation_max,
                stationarity,
                trust_radius: radius,
                accepted: true,
                qp_iterations: solution.iterations,
            };
            history.push(record);
            observer.observe(&Event::Subproblem {
                iteration,
                record: &record,
                trial,
            });
            // A point held on its branch by an active sign constraint whose multiplier would
            // lower the objective crosses the switch in the next subproblem: an exact
            // active-set treatment of the piecewise-smooth dynamics.
            let flips = flip_modes(
                sub,
                &solution.z,
                &current,
                t,
                &mut modes,
                &mut crossed,
                settings.optimality_tolerance,
            );
            if flips > 0 {
                observer.observe(&Event::SwitchCrossed {
                    iteration,
                    points: flips,
                });
                // The flipped points sit on the switch: relinearise them on their new branch.
                current = evaluate(t, sub, current.z, Some(&modes), &mut points)?;
            }
            // Points beyond the switch tolerance on the wrong side of their held branch are
            // evaluated on that branch (so that the constraints stay continuous), which is
            // not their own dynamics: at a candidate solution they take the branch their
            // states are on, and the iteration goes on.
            let adopted = if flips == 0
                && current.violation_max <= settings.feasibility_tolerance
                && stationarity <= settings.optimality_tolerance
            {
                adopt_own_branches(sub, t, &current, &mut modes, &mut crossed)
            } else {
                0
            };
            if adopted > 0 {
                observer.observe(&Event::BranchesAdopted {
                    iteration,
                    points: adopted,
                });
                current = evaluate(t, sub, current.z, Some(&modes), &mut points)?;
            }
            if flips == 0
                && adopted == 0
                && current.violation_max <= settings.feasibility_tolerance
                && stationarity <= settings.optimality_tolerance
            {
                if strict || !off_branch(sub, t, &current, &modes) {
                    return Ok(finish(ScpStatus::Solved, current, stationarity, history));
                }
                strict = true;
                passed = Some((current.clone(), stationarity, history.len()));
            }
            if settings.second_order {
                let multipliers = sub.physical_multipliers(&solution.z[..m]);
                lagrangian_hessian(
                    t,
                    &current.z,
                    &variable_scale,
                    &multipliers,
                    true,
                    &mut hessian,
                )?;
                hessian_multipliers = multipliers;
            }
            // Close to a smooth solution, with the model in agreement and the trust region
            // not binding, Newton steps on the KKT system take over (see `newton`).
            newton_ready = settings.second_order
                && modes.iter().all(|m| m.is_empty())
                && current.violation_max.max(stationarity) <= NEWTON_START;
            if ratio > 0.75 && step_length > 0.5 * radius {
                radius = (2.0 * radius).min(10.0);
            } else if ratio < 0.25 {
                radius *= 0.5;
            }
        } else {
            let record = ScpIteration {
                merit: merit(&current, penalty),
                objective: current.objective,
                infeasibility: current.violation_max,
                stationarity,
                trust_radius: radius,
                accepted: false,
                qp_iterations: solution.iterations,
            };
            history.push(record);
            observer.observe(&Event::Subproblem {
                iteration,
                record: &record,
                trial,
            });
            radius = 0.25 * radius.min(step_length.max(1e-2 * radius));
        }
        if radius < 1e-12 {
            if let Some((kept, stationarity, _)) = passed {
                return Ok(finish(ScpStatus::Solved, kept, stationarity, history));
            }
            let status = if current.violation_max > settings.feasibility_tolerance {
                ScpStatus::Infeasible
            } else {
                ScpStatus::Stalled
            };
            return Ok(finish(status, current, stationarity, history));
        }
    }
    if let Some((kept, stationarity, _)) = passed {
        return Ok(finish(ScpStatus::Solved, kept, stationarity, history));
    }
    let last = history.last().map_or(f64::NAN, |h| h.stationarity);
    Ok(finish(ScpStatus::MaxIterations, current, last, history))
}

/// Below this scaled violation and stationarity (and with a smooth model) the solver tries
/// Newton steps on the KKT system before each subproblem.
const NEWTON_START: f64 = 1e-3;

/// A Newton step from `current` with the exact Lagrangian Hessian at the multipliers of the
/// KKT system itself, evaluated; `None` when no step is proposed (see `newton::newton_step`).
#[allow(clippy::too_many_arguments)]
fn try_newton(
    t: &Transcription,
    sub: &Subproblem,
    current: &Evaluated,
    zeta_bar: &[f64],
    objective_diagonal: &[f64],
    radius: f64,
    multipliers: &[f64],
    duals: &[f64],
    points: &mut [PointEvaluation],
) -> Result<Option<(Evaluated, NewtonStep)>> {
    let n = t.variable_count();
    let mut exact = HessianBlocks::zeros(t.point_width(), t.point_count());
    lagrangian_hessian(
        t,
        &current.z,
        &sub.variable_scale,
        multipliers,
        false,
        &mut exact,
    )?;
    let jacobian = sub.scaled_jacobian(t, &current.constraints.jacobian);
    let residuals = sub.scaled_residuals(&current.constraints.values);
    let mut bound_duals = vec![[0.0; 2]; n];
    for (k, &i) in sub.free.iter().enumerate() {
        bound_duals[i] = [
            duals[sub.zero_rows + k],
            duals[sub.zero_rows + sub.free.len() + k],
        ];
    }
    let gradient: Vec<f64> = objective_diagonal
        .iter()
        .zip(zeta_bar)
        .map(|(p, z)| p * z)
        .collect();
    let point = KktPoint {
        zeta: zeta_bar,
        lower: &sub.scaled_lower,
        upper: &sub.scaled_upper,
        objective_diagonal,
        gradient: &gradient,
        require_bound_signs: true,
        hold_crossed: true,
        hessian: &exact,
        jacobian_pattern: t.jacobian_pattern(),
        jacobian: &jacobian,
        residuals: &residuals,
        bound_duals: &bound_duals,
        largest_step: radius,
    };
    let Some(step) = newton_step(&point) else {
        return Ok(None);
    };
    let z = sub.physical(&step.zeta);
    Ok(evaluate(t, sub, z, None, points).ok().map(|e| (e, step)))
}

/// The second-order correction of a trial point (Fletcher 1982; Nocedal & Wright 2006,
/// §15.6): the least-norm step d with `J(z̄) d = −c(z_trial)` in scaled variables, the bounds
/// the trial point sits on held, within the trust region; the corrected point in physical
/// units, or `None`.
fn second_order_correction(
    t: &Transcription,
    sub: &Subproblem,
    current: &Evaluated,
    trial: &Evaluated,
    radius: f64,
) -> Option<Vec<f64>> {
    let n = t.variable_count();
    let zeta = sub.scaled(&trial.z);
    let jacobian = sub.scaled_jacobian(t, &current.constraints.jacobian);
    let residuals = sub.scaled_residuals(&trial.constraints.values);
    let no_curvature = HessianBlocks::zeros(t.point_width(), t.point_count());
    let unit = vec![1.0; n];
    let zero = vec![0.0; n];
    let no_duals = vec![[0.0; 2]; n];
    let point = KktPoint {
        zeta: &zeta,
        lower: &sub.scaled_lower,
        upper: &sub.scaled_upper,
        objective_diagonal: &unit,
        gradient: &zero,
        require_bound_signs: false,
        hold_crossed: false,
        hessian: &no_curvature,
        jacobian_pattern: t.jacobian_pattern(),
        jacobian: &jacobian,
        residuals: &residuals,
        bound_duals: &no_duals,
        largest_step: radius,
    };
    let step = newton_step(&point)?;
    Some(
        (0..n)
            .map(|i| {
                step.zeta[i].clamp(sub.scaled_lower[i], sub.scaled_upper[i]) * sub.variable_scale[i]
            })
            .collect(),
    )
}

/// The scaled stationarity residual of the nonlinear problem at the candidate, with the
/// subproblem's multipliers: for every free variable not held by the trust region,
/// `(Pζ)_i + Σ_r J̃_ri(z)·y_r − y_lower,i + y_upper,i`, with J̃ the scaled Jacobian at the
/// candidate itself.
#[allow(clippy::too_many_arguments)]
fn stationarity(
    t: &Transcription,
    sub: &Subproblem,
    candidate: &Evaluated,
    duals: &[f64],
    p_diagonal: &[f64],
    zeta: &[f64],
    radius: f64,
    modes: &[Vec<bool>],
) -> f64 {
    let n = t.variable_count();
    let mut gradient: Vec<f64> = (0..n).map(|i| p_diagonal[i] * zeta[i]).collect();
    for (&(row, col), &v) in t
        .jacobian_pattern()
        .iter()
        .zip(&candidate.constraints.jacobian)
    {
        gradient[col] += sub.row_scale[row] * v * sub.variable_scale[col] * duals[row];
    }
    // Sign constraints of the branches: their multipliers vanish except at points that sit on
    // the switch, where both one-sided problems hold them (a minimum at the kink).
    let width = t.point_width();
    let count = sub.switching.len();
    for (j, point_modes) in modes.iter().enumerate() {
        for (k, (function, &mode)) in sub.switching.iter().zip(point_modes).enumerate() {
            let sign = if mode { 1.0 } else { -1.0 };
            let dual = duals[sub.switch_row_start + j * count + k];
            for &(column, coefficient) in function {
                let i = j * width + column;
                gradient[i] += dual * (-sign * coefficient * sub.variable_scale[i]);
            }
        }
    }
    let base = sub.zero_rows;
    let count = sub.free.len();
    let mut worst = 0.0f64;
    for (k, &i) in sub.free.iter().enumerate() {
        let (lower_dual, upper_dual) = (duals[base + k], duals[base + count + k]);
        // A bound row only counts as the variable's own bound where the trust region is not
        // the tighter limit; a trust-region multiplier is not an NLP multiplier.
        let lower_is_bound = sub.scaled_lower[i] >= zeta[i] - radius - 1e-12;
        let upper_is_bound = sub.scaled_upper[i] <= zeta[i] + radius + 1e-12;
        // Trust-region rows are left out: a binding trust region leaves the residual unbalanced,
        // as it should, and the interior-point duals of inactive rows (≈ μ/slack) are noise.
        let mut residual = gradient[i];
        if lower_is_bound {
            residual -= lower_dual;
        }
        if upper_is_bound {
            residual += upper_dual;
        }
        worst = worst.max(residual.abs());
    }
    worst
        / (1.0
            + p_diagonal
                .iter()
                .zip(zeta)
                .fold(0.0f64, |a, (p, z)| a.max((p * z).abs())))
}

fn finish(
    status: ScpStatus,
    current: Evaluated,
    kkt_residual: f64,
    history: Vec<ScpIteration>,
) -> ScpResult {
    ScpResult {
        status,
        objective: current.objective,
        infeasibility: current.violation_max,
        kkt_residual,
        z: current.z,
        history,
    }
}
