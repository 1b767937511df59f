//! Fixed-size 3×3 algebra: a masked Cholesky solve for the fitter's damped normal equations, a
//! scaled Cholesky inverse for its covariance, closed-form eigenvalues for its condition number,
//! and a pivoted Gaussian elimination for general (non-symmetric) systems such as the Newton
//! steps of Zahalak's moment model (`muscle::crossbridge::zahalak`). Nothing here allocates.

/// A 3-vector.
pub(crate) type Vec3 = [f64; 3];
/// A 3×3 matrix, row-major.
pub(crate) type Mat3 = [[f64; 3]; 3];

/// The matrix with the rows and columns of fixed parameters replaced by the identity, so the
/// free block can be factored alone.
fn masked(a: &Mat3, free: [bool; 3]) -> Mat3 {
    let mut m = *a;
    for i in 0..3 {
        for j in 0..3 {
            if !(free[i] && free[j]) {
                m[i][j] = if i == j { 1.0 } else { 0.0 };
            }
        }
    }
    m
}

/// Solves `A x = b` on the free parameters (fixed ones get `x = 0`) by an unrolled LDLᵀ
/// factorisation (no square roots); `None` when the free block of `A` is not positive definite.
pub(crate) fn solve_spd(a: &Mat3, b: &Vec3, free: [bool; 3]) -> Option<Vec3> {
    let m = masked(a, free);
    let reciprocal = |d: f64| (d > 0.0 && d.is_finite()).then(|| 1.0 / d);
    let d0 = m[0][0];
    let r0 = reciprocal(d0)?;
    let (l10, l20) = (m[1][0] * r0, m[2][0] * r0);
    let d1 = m[1][1] - l10 * l10 * d0;
    let r1 = reciprocal(d1)?;
    let l21 = (m[2][1] - l20 * l10 * d0) * r1;
    let d2 = m[2][2] - l20 * l20 * d0 - l21 * l21 * d1;
    let r2 = reciprocal(d2)?;
    let rhs = [0, 1, 2].map(|k| if free[k] { b[k] } else { 0.0 });
    let y0 = rhs[0];
    let y1 = rhs[1] - l10 * y0;
    let y2 = rhs[2] - l20 * y0 - l21 * y1;
    let x2 = y2 * r2;
    let x1 = y1 * r1 - l21 * x2;
    let x0 = y0 * r0 - l10 * x1 - l20 * x2;
    Some([x0, x1, x2])
}

/// `A⁻¹` on the free parameters (zero rows/columns for fixed ones) of a symmetric positive
/// definite `A`, by Cholesky after scaling to unit diagonal (so the error grows with the
/// condition number of the scaled matrix only, van der Sluis 1969); `None` if singular.
pub(crate) fn inverse_spd(a: &Mat3, free: [bool; 3]) -> Option<Mat3> {
    let scale = [0, 1, 2].map(|k| {
        if free[k] && a[k][k] > 0.0 {
            1.0 / a[k][k].sqrt()
        } else {
            1.0
        }
    });
    let mut scaled = *a;
    for i in 0..3 {
        for j in 0..3 {
            scaled[i][j] *= scale[i] * scale[j];
        }
    }
    let mut inverse = [[0.0; 3]; 3];
    for col in 0..3 {
        if !free[col] {
            continue;
        }
        let mut unit = [0.0; 3];
        unit[col] = 1.0;
        let x = solve_spd(&scaled, &unit, free)?;
        for row in 0..3 {
            inverse[row][col] = x[row] * scale[row] * scale[col];
        }
    }
    Some(inverse)
}

/// Solves a general `A x = b` by Gaussian elimination with partial pivoting; `None` when a
/// pivot is zero or not finite (A singular to working precision).
pub(crate) fn solve_general(a: &Mat3, b: &Vec3) -> Option<Vec3> {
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
pub(crate) fn symmetric_eigenvalues(a: &Mat3) -> Vec3 {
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
    fn spd_solve_satisfies_the_system() {
        let b = [1.0, -2.0, 0.5];
        let x = solve_spd(&A, &b, [true; 3]).unwrap();
        for i in 0..3 {
            let ax: f64 = (0..3).map(|j| A[i][j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-14);
        }
        // With the last parameter fixed only the 2×2 block is solved.
        let x = solve_spd(&A, &b, [true, true, false]).unwrap();
        assert_eq!(x[2], 0.0);
        for i in 0..2 {
            let ax: f64 = (0..2).map(|j| A[i][j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn scaled_cholesky_inverse_is_an_inverse() {
        // Badly scaled rows and columns (like a, b, F0 in different units).
        let d = [1e-3, 1.0, 3e2];
        let mut m = A;
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] *= d[i] * d[j];
            }
        }
        let inv = inverse_spd(&m, [true; 3]).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| m[i][k] * inv[k][j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-13, "{p}");
            }
        }
        let inv = inverse_spd(&m, [true, true, false]).unwrap();
        assert_eq!(inv[2], [0.0; 3]);
    }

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
