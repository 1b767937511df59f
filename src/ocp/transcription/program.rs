//! A conic program in Clarabel's standard form, assembled directly in compressed sparse columns:
//!
//! minimise ½xᵀPx + qᵀx  subject to  A·x + s = b,  s ∈ K,
//!
//! with K a product of zero (equality), non-negative and 3-D power cones, P given by its upper
//! triangle. Rows are built from affine expressions in the variables ([`LinExpr`]).

/// A sparse matrix in compressed sparse columns (sorted rows, no duplicates).
#[derive(Debug, Clone, PartialEq)]
pub struct SparseColumns {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Column pointers (length ncols + 1).
    pub colptr: Vec<usize>,
    /// Row index of each entry.
    pub rowval: Vec<usize>,
    /// Value of each entry.
    pub nzval: Vec<f64>,
}

impl SparseColumns {
    /// Builds the matrix from triplets, summing duplicates (a counting sort by column, then
    /// a sort of each column by row: O(nnz log(nnz per column)), deterministic).
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &Triplets) -> Self {
        let mut counts = vec![0usize; ncols + 1];
        for &c in &triplets.cols {
            counts[c + 1] += 1;
        }
        for c in 0..ncols {
            counts[c + 1] += counts[c];
        }
        let mut next = counts.clone();
        let nnz = triplets.vals.len();
        let mut rows = vec![0usize; nnz];
        let mut vals = vec![0.0; nnz];
        for ((&r, &c), &v) in triplets.rows.iter().zip(&triplets.cols).zip(&triplets.vals) {
            rows[next[c]] = r;
            vals[next[c]] = v;
            next[c] += 1;
        }
        let mut colptr = Vec::with_capacity(ncols + 1);
        let mut rowval = Vec::with_capacity(nnz);
        let mut nzval = Vec::with_capacity(nnz);
        colptr.push(0);
        let mut column: Vec<(usize, f64)> = Vec::new();
        for c in 0..ncols {
            column.clear();
            column.extend(
                rows[counts[c]..counts[c + 1]]
                    .iter()
                    .copied()
                    .zip(vals[counts[c]..counts[c + 1]].iter().copied()),
            );
            column.sort_by_key(|&(r, _)| r);
            for &(r, v) in column.iter() {
                if rowval.len() > colptr[c] && rowval[rowval.len() - 1] == r {
                    let last = nzval.len() - 1;
                    nzval[last] += v;
                } else {
                    rowval.push(r);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        Self {
            nrows,
            ncols,
            colptr,
            rowval,
            nzval,
        }
    }
}

/// Triplets (row, column, value) of a matrix under construction.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    /// Adds `value` at (row, col).
    pub fn push(&mut self, row: usize, col: usize, value: f64) {
        self.rows.push(row);
        self.cols.push(col);
        self.vals.push(value);
    }
}

/// A decision variable or a value fixed by the problem (an eliminated boundary value).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Slot {
    /// Variable index.
    Var(usize),
    /// Fixed value.
    Fixed(f64),
}

/// An affine expression `Σ c_j x_j + constant`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinExpr {
    /// (variable, coefficient) pairs; may repeat a variable until [`LinExpr::compact`].
    pub terms: Vec<(usize, f64)>,
    /// The constant.
    pub constant: f64,
}

impl LinExpr {
    /// The value or variable in `slot`, times `factor`.
    pub fn slot(slot: Slot, factor: f64) -> Self {
        let mut e = Self::default();
        e.add_slot(slot, factor);
        e
    }

    /// A constant.
    pub fn constant(value: f64) -> Self {
        Self {
            terms: Vec::new(),
            constant: value,
        }
    }

    /// self += factor·slot.
    pub fn add_slot(&mut self, slot: Slot, factor: f64) {
        match slot {
            Slot::Var(j) => self.terms.push((j, factor)),
            Slot::Fixed(v) => self.constant += factor * v,
        }
    }

    /// self += factor·other.
    pub fn add(&mut self, other: &LinExpr, factor: f64) {
        self.terms
            .extend(other.terms.iter().map(|&(j, c)| (j, c * factor)));
        self.constant += factor * other.constant;
    }

    /// `a·x + b·y` for expressions x, y.
    pub fn combine(a: f64, x: &LinExpr, b: f64, y: &LinExpr) -> Self {
        let mut e = Self::default();
        e.add(x, a);
        e.add(y, b);
        e
    }

    /// Merges repeated variables and drops exact zeros; sorted by variable.
    pub fn compact(&mut self) {
        self.terms.sort_by_key(|&(j, _)| j);
        let mut merged: Vec<(usize, f64)> = Vec::with_capacity(self.terms.len());
        for &(j, c) in &self.terms {
            match merged.last_mut() {
                Some(last) if last.0 == j => last.1 += c,
                _ => merged.push((j, c)),
            }
        }
        merged.retain(|&(_, c)| c != 0.0);
        self.terms = merged;
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms.iter().map(|&(j, c)| c * x[j]).sum::<f64>() + self.constant
    }

    /// The largest |coefficient| (0 if none).
    pub fn max_coefficient(&self) -> f64 {
        self.terms.iter().fold(0.0, |m, &(_, c)| m.max(c.abs()))
    }
}

/// One cone of K, in row order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cone {
    /// `s = 0` on this many rows (equalities).
    Zero(usize),
    /// `s ≥ 0` on this many rows.
    Nonnegative(usize),
    /// `(s1, s2, s3)` with `s1^α·s2^(1−α) ≥ |s3|`, s1, s2 ≥ 0.
    Power(f64),
}

/// The assembled program.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicProgram {
    /// Upper triangle of P.
    pub p: SparseColumns,
    /// q.
    pub q: Vec<f64>,
    /// A.
    pub a: SparseColumns,
    /// b.
    pub b: Vec<f64>,
    /// K, in row order.
    pub cones: Vec<Cone>,
    /// The problem's objective is `(½xᵀPx + qᵀx)/objective_scale + objective_constant`.
    pub objective_scale: f64,
    /// Constant term of the objective (already in problem units).
    pub objective_constant: f64,
}

/// Collects rows and objective terms, then assembles the program.
#[derive(Debug, Default)]
pub struct ProgramBuilder {
    variables: usize,
    equalities: Vec<(LinExpr, f64)>,
    inequalities: Vec<(LinExpr, f64)>,
    power_cones: Vec<(f64, [LinExpr; 3])>,
    quadratic: Triplets,
    linear: Vec<f64>,
    constant: f64,
    objective_scale: f64,
}

impl ProgramBuilder {
    /// A builder whose objective terms are multiplied by `objective_scale` in the program.
    pub fn new(objective_scale: f64) -> Self {
        Self {
            objective_scale,
            ..Self::default()
        }
    }

    /// A new variable.
    pub fn variable(&mut self) -> usize {
        self.variables += 1;
        self.linear.push(0.0);
        self.variables - 1
    }

    /// Number of variables so far.
    pub fn variable_count(&self) -> usize {
        self.variables
    }

    /// `expr = 0`, the row divided by its largest coefficient (row equilibration). A row
    /// without variables is kept only if its constant is non-zero (it makes the program
    /// infeasible, which the solver then certifies).
    pub fn equal_zero(&mut self, mut expr: LinExpr) {
        expr.compact();
        let scale = expr.max_coefficient();
        if scale == 0.0 && expr.constant == 0.0 {
            return;
        }
        self.equalities
            .push((expr, if scale > 0.0 { 1.0 / scale } else { 1.0 }));
    }

    /// `expr ≤ 0`, equilibrated like [`ProgramBuilder::equal_zero`]; rows without variables
    /// that hold are dropped.
    pub fn at_most_zero(&mut self, mut expr: LinExpr) {
        expr.compact();
        let scale = expr.max_coefficient();
        if scale == 0.0 && expr.constant <= 0.0 {
            return;
        }
        self.inequalities
            .push((expr, if scale > 0.0 { 1.0 / scale } else { 1.0 }));
    }

    /// `lower ≤ expr ≤ upper` (one equality if they coincide).
    pub fn between(&mut self, expr: &LinExpr, lower: f64, upper: f64) {
        if lower == upper {
            let mut e = expr.clone();
            e.constant -= lower;
            self.equal_zero(e);
            return;
        }
        let mut above = expr.clone();
        above.constant -= upper;
        self.at_most_zero(above);
        let mut below = LinExpr::default();
        below.add(expr, -1.0);
        below.constant += lower;
        self.at_most_zero(below);
    }

    /// `(x, y, z)` in the power cone `x^α·y^(1−α) ≥ |z|`.
    pub fn power_cone(&mut self, alpha: f64, components: [LinExpr; 3]) {
        self.power_cones.push((alpha, components));
    }

    /// Adds `weight·expr²` to the objective.
    pub fn add_square(&mut self, mut expr: LinExpr, weight: f64) {
        expr.compact();
        let w = weight * self.objective_scale;
        for (a, &(ja, ca)) in expr.terms.iter().enumerate() {
            for &(jb, cb) in &expr.terms[a..] {
                // ½xᵀPx = w(Σc x + c0)²: P_ab = 2w c_a c_b, stored once in the upper triangle.
                let (row, col) = if ja <= jb { (ja, jb) } else { (jb, ja) };
                self.quadratic.push(row, col, 2.0 * w * ca * cb);
            }
            self.linear[ja] += 2.0 * w * expr.constant * ca;
        }
        self.constant += weight * expr.constant * expr.constant;
    }

    /// Adds `weight·expr` to the objective.
    pub fn add_linear(&mut self, expr: &LinExpr, weight: f64) {
        for &(j, c) in &expr.terms {
            self.linear[j] += weight * self.objective_scale * c;
        }
        self.constant += weight * expr.constant;
    }

    /// Assembles P, q, A, b and K.
    pub fn build(self) -> ConicProgram {
        let n = self.variables;
        let mut a = Triplets::default();
        let mut b = Vec::new();
        let mut row = 0;
        let mut cones = Vec::new();
        // A·x + s = b with s = 0 (or ≥ 0) ⇔ expr·scale = 0 (≤ 0): A = scale·terms, b = −scale·c.
        for (block, is_equality) in [(&self.equalities, true), (&self.inequalities, false)] {
            for (expr, scale) in block.iter() {
                for &(j, c) in &expr.terms {
                    a.push(row, j, c * scale);
                }
                b.push(-expr.constant * scale);
                row += 1;
            }
            if !block.is_empty() {
                cones.push(if is_equality {
                    Cone::Zero(block.len())
                } else {
                    Cone::Nonnegative(block.len())
                });
            }
        }
        // s = b − A·x = expr: A = −terms, b = constant.
        for (alpha, components) in &self.power_cones {
            for expr in components {
                for &(j, c) in &expr.terms {
                    a.push(row, j, -c);
                }
                b.push(expr.constant);
                row += 1;
            }
            cones.push(Cone::Power(*alpha));
        }
        ConicProgram {
            p: SparseColumns::from_triplets(n, n, &self.quadratic),
            q: self.linear,
            a: SparseColumns::from_triplets(row, n, &a),
            b,
            cones,
            objective_scale: self.objective_scale,
            objective_constant: self.constant,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_sum_duplicates_and_sort_rows() {
        let mut t = Triplets::default();
        t.push(2, 0, 1.0);
        t.push(0, 0, 2.0);
        t.push(2, 0, 3.0);
        t.push(1, 2, 4.0);
        let m = SparseColumns::from_triplets(3, 3, &t);
        assert_eq!(m.colptr, vec![0, 2, 2, 3]);
        assert_eq!(m.rowval, vec![0, 2, 1]);
        assert_eq!(m.nzval, vec![2.0, 4.0, 4.0]);
    }

    #[test]
    fn square_term_reproduces_the_quadratic_form() {
        let mut builder = ProgramBuilder::new(1.0);
        let (x, y) = (builder.variable(), builder.variable());
        let mut e = LinExpr::slot(Slot::Var(x), 2.0);
        e.add_slot(Slot::Var(y), -1.0);
        e.add_slot(Slot::Var(x), 1.0);
        e.constant = 0.5;
        builder.add_square(e.clone(), 3.0);
        let program = builder.build();
        let point = [0.7, -0.2];
        // ½xᵀPx with P from its upper triangle.
        let p = &program.p;
        let mut quad = 0.0;
        for c in 0..2 {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                let factor = if r == c { 0.5 } else { 1.0 };
                quad += factor * p.nzval[k] * point[r] * point[c];
            }
        }
        let linear: f64 = program.q.iter().zip(point).map(|(q, x)| q * x).sum();
        let value = quad + linear + program.objective_constant;
        let expected = 3.0 * e.eval(&point).powi(2);
        assert!((value - expected).abs() < 1e-14, "{value} vs {expected}");
    }
}
