//! Square band matrices and their LU factorisation with partial pivoting: O(n·(p+q)²) work
//! and O(n·(p+q)) storage for p sub- and q super-diagonals (Golub & Van Loan 2013, "Matrix
//! Computations", 4th ed., § 4.3.5, band Gaussian elimination with partial pivoting; the
//! row-compact storage is that of Press et al. 2007, "Numerical Recipes", 3rd ed., § 2.4).
//!
//! Each row is stored from its first possibly nonzero column; after elimination step k every
//! candidate pivot row starts at column k, so a row interchange swaps whole stored rows, and
//! the upper factor U has p + q super-diagonals (the fill of the interchanges).

use crate::error::{Error, Result};

/// A square band matrix being assembled: `lower` sub-diagonals, `upper` super-diagonals.
#[derive(Debug, Clone, PartialEq)]
pub struct BandMatrix {
    size: usize,
    lower: usize,
    /// Row `i` holds columns `first_column(i) ..`, `width` entries each.
    entries: Vec<f64>,
    width: usize,
}

/// The LU factors of a [`BandMatrix`] with the row interchanges of partial pivoting.
#[derive(Debug, Clone, PartialEq)]
pub struct BandLu {
    size: usize,
    lower: usize,
    width: usize,
    /// Row `k` of U, from its diagonal: `width` entries.
    upper_factor: Vec<f64>,
    /// The multipliers of elimination step k, for rows k+1 … k+lower.
    multipliers: Vec<f64>,
    /// The row interchanged with row k at step k.
    pivots: Vec<usize>,
}

impl BandMatrix {
    /// The zero `size` × `size` matrix with `lower` sub- and `upper` super-diagonals.
    pub fn zeros(size: usize, lower: usize, upper: usize) -> Self {
        let width = lower + upper + 1;
        Self {
            size,
            lower,
            entries: vec![0.0; size * width],
            width,
        }
    }

    /// The first column row `row` stores.
    fn first_column(&self, row: usize) -> usize {
        row.saturating_sub(self.lower)
    }

    /// Adds `value` to entry (`row`, `column`), which must lie inside the band.
    pub fn add(&mut self, row: usize, column: usize, value: f64) {
        let slot = column - self.first_column(row);
        debug_assert!(slot < self.width && column + self.lower >= row);
        self.entries[row * self.width + slot] += value;
    }

    /// LU factorisation with partial pivoting; an error if a pivot column is exactly zero
    /// (the matrix is singular).
    pub fn factor(self) -> Result<BandLu> {
        let (n, p, w) = (self.size, self.lower, self.width);
        let mut rows = self.entries;
        let mut multipliers = vec![0.0; n * p];
        let mut pivots = vec![0; n];
        for k in 0..n {
            let last = (k + p).min(n - 1);
            let pivot = (k..=last)
                .max_by(|&a, &b| rows[a * w].abs().total_cmp(&rows[b * w].abs()))
                .unwrap_or(k);
            if rows[pivot * w] == 0.0 {
                return Err(Error::NoSolution(format!(
                    "band matrix of size {n} is singular (column {k})"
                )));
            }
            pivots[k] = pivot;
            if pivot != k {
                for j in 0..w {
                    rows.swap(k * w + j, pivot * w + j);
                }
            }
            let diagonal = rows[k * w];
            for i in k + 1..=last {
                let factor = rows[i * w] / diagonal;
                multipliers[k * p + (i - k - 1)] = factor;
                // Row i loses its column k and moves one slot left, to start at column k+1.
                for j in 1..w {
                    rows[i * w + j - 1] = rows[i * w + j] - factor * rows[k * w + j];
                }
                rows[i * w + w - 1] = 0.0;
            }
        }
        Ok(BandLu {
            size: n,
            lower: p,
            width: w,
            upper_factor: rows,
            multipliers,
            pivots,
        })
    }
}

impl BandLu {
    /// Solves A x = b in place (`rhs` holds b on entry, x on return).
    pub fn solve(&self, rhs: &mut [f64]) {
        let (n, p, w) = (self.size, self.lower, self.width);
        for k in 0..n {
            rhs.swap(k, self.pivots[k]);
            for i in k + 1..=(k + p).min(n - 1) {
                rhs[i] -= self.multipliers[k * p + (i - k - 1)] * rhs[k];
            }
        }
        for i in (0..n).rev() {
            let row = &self.upper_factor[i * w..(i + 1) * w];
            let mut x = rhs[i];
            for (j, u) in row
                .iter()
                .enumerate()
                .skip(1)
                .take_while(|(j, _)| i + j < n)
            {
                x -= u * rhs[i + j];
            }
            rhs[i] = x / row[0];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A band matrix whose leading entries are small, so partial pivoting must interchange
    /// rows, solved against the same matrix multiplied out densely.
    #[test]
    fn solves_a_system_that_needs_pivoting() {
        let (n, p, q) = (23usize, 3usize, 2usize);
        let entry = |i: usize, j: usize| -> f64 {
            let k = (7 * i + 3 * j) % 11;
            if i == j {
                1e-3 * (1.0 + k as f64)
            } else {
                1.0 + k as f64 - 5.0
            }
        };
        let mut matrix = BandMatrix::zeros(n, p, q);
        let mut dense = vec![vec![0.0; n]; n];
        for (i, row) in dense.iter_mut().enumerate() {
            for (j, value) in row
                .iter_mut()
                .enumerate()
                .take((i + q).min(n - 1) + 1)
                .skip(i.saturating_sub(p))
            {
                matrix.add(i, j, entry(i, j));
                *value = entry(i, j);
            }
        }
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1).collect();
        let mut rhs: Vec<f64> = dense
            .iter()
            .map(|row| row.iter().zip(&x_true).map(|(a, x)| a * x).sum())
            .collect();
        matrix.factor().unwrap().solve(&mut rhs);
        for (x, t) in rhs.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-12, "{x} vs {t}");
        }
    }

    #[test]
    fn a_singular_matrix_is_an_error() {
        let mut matrix = BandMatrix::zeros(3, 1, 1);
        matrix.add(0, 0, 1.0);
        matrix.add(1, 0, 2.0);
        assert!(matrix.factor().is_err());
    }
}
