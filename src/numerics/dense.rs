//! Fixed-size 3×3 dense algebra: vector and matrix types, a pivoted Gaussian elimination for
//! general (non-symmetric) systems such as the Newton steps of Zahalak's moment model
//! (`muscle::crossbridge::zahalak`), and closed-form eigenvalues of symmetric matrices (the
//! fitter's condition number). Nothing here allocates.

// `!(x > 0.0)` is meant where it appears: it also rejects NaN. Index loops over 3×3 arrays
// read like the formulas they implement.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// Solves a general `A x = b` by Gaussian elimination with partial pivoting; `None` when a
/// pivot is zero or not finite (A singular to working precision).
pub fn solve_general(a: &Mat3, b: &Vec3) -> Option<Vec3> {
    let (mut a, mut b) = (*a, *b);
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &k| a[i][col].abs().total_cmp(&a[k][col].abs()))?;
        if !(a[pivot][col].abs() > 1e-300 && a[pivot][col].is_finite()) {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..3 {
            let factor = a[row][col] / a[col][col];
            for k in col..3 {
                a[row][k] -= factor * a[col][k];
            }
            b[row] -= factor * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let tail: f64 = (row + 1..3).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    Some(x)
}

/// Eigenvalues of a symmetric 3×3 matrix, ascending, in closed form (Smith 1961, "Eigenvalues
/// of a symmetric 3 × 3 matrix", Commun. ACM 4:168): with q = tr A/3, p² = ‖A − qI‖²_F/6 and
/// r = det((A − qI)/p)/2, the eigenvalues are q + 2p·cos(φ + 2πk/3), φ = acos(r)/3.
pub fn symmetric_eigenvalues(a: &Mat3) -> Vec3 {
    let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let d = [a[0][0] - q, a[1][1] - q, a[2][2] - q];
    let p2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * off;
    if p2 == 0.0 {
        return [q; 3];
    }
    let p = (p2 / 6.0).sqrt();
    let b = [
        [d[0] / p, a[0][1] / p, a[0][2] / p],
        [a[1][0] / p, d[1] / p, a[1][2] / p],
        [a[2][0] / p, a[2][1] / p, d[2] / p],
    ];
    let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
        - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    [smallest, 3.0 * q - largest - smallest, largest]
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Mat3 = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];

    #[test]
    fn general_solve_needs_pivoting_and_satisfies_the_system() {
        // A zero leading entry (no factorisation without row exchange) and no symmetry.
        let m = [[0.0, 2.0, -1.0], [3.0, 1e-3, 4.0], [-2.0, 5.0, 1.0]];
        let b = [1.0, -2.0, 0.5];
        let x = solve_general(&m, &b).unwrap();
        for i in 0..3 {
            let mx: f64 = (0..3).map(|j| m[i][j] * x[j]).sum();
            assert!((mx - b[i]).abs() < 1e-14, "row {i}: {mx} vs {}", b[i]);
        }
        // Rank 2 (third row twice the second; elimination is exact): no solution reported.
        let singular = [[2.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 2.0, 2.0]];
        assert!(solve_general(&singular, &b).is_none());
    }

    #[test]
    fn eigenvalues_keep_trace_and_determinant() {
        let e = symmetric_eigenvalues(&A);
        let trace = A[0][0] + A[1][1] + A[2][2];
        let det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1])
            - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
        assert!((e.iter().sum::<f64>() - trace).abs() < 1e-13);
        assert!((e[0] * e[1] * e[2] - det).abs() < 1e-12);
        assert!(e[0] <= e[1] && e[1] <= e[2]);
    }
}
