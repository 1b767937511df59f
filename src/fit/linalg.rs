//! The fitter's masked 3×3 solves: a Cholesky solve of the damped normal equations and a scaled
//! Cholesky inverse for the covariance, both restricted to the free parameters (fixed ones get
//! identity rows). General small dense algebra is in [`crate::numerics::dense`]. Nothing here
//! allocates.

use crate::numerics::dense::{Mat3, Vec3};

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
}
