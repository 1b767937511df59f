//! The fixed-pattern subproblem of one SCP iteration: the scaling of variables and rows, the
//! sparsity pattern of the constraint matrix A (linearised constraints, fixed values, bounds
//! within the trust region, the sign constraints that hold every point on its branch, and the
//! virtual controls of the elastic form), and the assembly of A's values and of b.

use faer::sparse::{Pair, SparseColMat, SymbolicSparseColMat};

use crate::error::{Error, Result};
use crate::ocp::backend::scp::newton::NewtonStep;
use crate::ocp::transcription::collocation::{ConstraintValues, RowKind, Transcription};
use crate::ocp::transcription::program::SparseColumns;

/// The fixed-pattern subproblem of one form (hard or elastic): scaling, pattern, assembly.
pub(super) struct Subproblem {
    /// σ: the scale of every variable (its point's state or control scale).
    pub(super) variable_scale: Vec<f64>,
    /// ρ: the scale of every constraint row.
    pub(super) row_scale: Vec<f64>,
    /// Lower bounds of the variables (physical units).
    pub(super) lower: Vec<f64>,
    /// Upper bounds of the variables (physical units).
    pub(super) upper: Vec<f64>,
    /// The bounds in scaled variables ζ = z/σ.
    pub(super) scaled_lower: Vec<f64>,
    pub(super) scaled_upper: Vec<f64>,
    /// The variables with distinct bounds.
    pub(super) free: Vec<usize>,
    /// The variables fixed by equal bounds.
    pub(super) fixed: Vec<usize>,
    /// The diagonal of the effort objective's P (physical units).
    pub(super) objective_diagonal: Vec<f64>,
    /// The pattern of A.
    symbolic: SymbolicSparseColMat<usize>,
    /// The order of A's nonzeros among the pushed pairs.
    argsort: faer::sparse::Argsort<usize>,
    /// The values of A that do not change (fixed values, bounds, virtual controls).
    constant_values: Vec<f64>,
    /// Number of zero-cone (equality) rows, first.
    pub(super) zero_rows: usize,
    /// Number of rows.
    pub(super) rows: usize,
    /// Number of virtual-control columns (2m for the elastic subproblem, 0 for the hard one).
    pub(super) virtual_count: usize,
    /// The switching functions of the model, and the first row of their sign constraints.
    pub(super) switching: Vec<Vec<(usize, f64)>>,
    pub(super) switch_row_start: usize,
}

impl Subproblem {
    /// The form of `t` (elastic: with virtual controls), the objective weighted by
    /// `objective_scale`.
    pub(super) fn new(t: &Transcription, objective_scale: f64, elastic: bool) -> Result<Self> {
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
                RowKind::Defect(s) | RowKind::Periodic(s) | RowKind::InitialLink(s) => {
                    1.0 / point_scales[s]
                }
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
    pub(super) fn scaled(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(&self.variable_scale)
            .map(|(v, s)| v / s)
            .collect()
    }

    /// z = σ·ζ.
    pub(super) fn physical(&self, zeta: &[f64]) -> Vec<f64> {
        zeta.iter()
            .zip(&self.variable_scale)
            .map(|(v, s)| v * s)
            .collect()
    }

    /// The constraint Jacobian values (pattern order) in scaled rows and variables.
    pub(super) fn scaled_jacobian(&self, t: &Transcription, jacobian: &[f64]) -> Vec<f64> {
        t.jacobian_pattern()
            .iter()
            .zip(jacobian)
            .map(|(&(row, col), v)| self.row_scale[row] * v * self.variable_scale[col])
            .collect()
    }

    /// Constraint values in scaled rows.
    pub(super) fn scaled_residuals(&self, values: &[f64]) -> Vec<f64> {
        values
            .iter()
            .zip(&self.row_scale)
            .map(|(c, s)| c * s)
            .collect()
    }

    /// Multipliers of the scaled rows as multipliers of the physical constraints.
    pub(super) fn physical_multipliers(&self, duals: &[f64]) -> Vec<f64> {
        duals
            .iter()
            .zip(&self.row_scale)
            .map(|(y, r)| y * r)
            .collect()
    }

    /// Nonzeros of A (CSC order) with the Jacobian values of `c` and the sign constraints that
    /// keep every point on its branch, `−σ·s(w) ≤ 0` with σ = ±1 from `modes[j][k]`.
    pub(super) fn a_values(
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
    pub(super) fn b(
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
    pub(super) fn duals_from(&self, step: &NewtonStep, m: usize) -> Vec<f64> {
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
    pub(super) fn a_matrix(&self, values: Vec<f64>) -> SparseColumns {
        SparseColumns {
            nrows: self.rows,
            ncols: self.symbolic.ncols(),
            colptr: self.symbolic.col_ptr().to_vec(),
            rowval: self.symbolic.row_idx().to_vec(),
            nzval: values,
        }
    }
}
