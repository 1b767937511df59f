//! Fixed-size 3×3 algebra for the fitter: a masked Cholesky solve for the damped normal
//! equations, a streaming Givens QR of the Jacobian for the covariance (no n×3 matrix is ever
//! stored), and the Jacobi eigenvalue sweep for the condition number.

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

/// Lower Cholesky factor of a symmetric positive definite matrix, `None` otherwise.
fn cholesky(a: &Mat3) -> Option<Mat3> {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

/// Solves `A x = b` on the free parameters (fixed ones get `x = 0`); `None` when the free block
/// of `A` is not positive definite.
pub(crate) fn solve_spd(a: &Mat3, b: &Vec3, free: [bool; 3]) -> Option<Vec3> {
    let l = cholesky(&masked(a, free))?;
    let mut y = [0.0; 3];
    for i in 0..3 {
        let rhs = if free[i] { b[i] } else { 0.0 };
        let mut s = rhs;
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let mut s = y[i];
        for k in i + 1..3 {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

/// Upper-triangular R of the QR factorisation of a tall matrix fed one row at a time
/// (Givens rotations), so `JᵀJ = RᵀR` without the squared condition number of `JᵀJ`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StreamingQr {
    r: Mat3,
}

impl StreamingQr {
    /// Rotates one Jacobian row into R.
    pub(crate) fn push(&mut self, row: Vec3) {
        let mut row = row;
        for k in 0..3 {
            if row[k] == 0.0 {
                continue;
            }
            let (x, y) = (self.r[k][k], row[k]);
            let h = x.hypot(y);
            let (c, s) = (x / h, y / h);
            self.r[k][k] = h;
            row[k] = 0.0;
            for j in k + 1..3 {
                let (rk, rj) = (self.r[k][j], row[j]);
                self.r[k][j] = c * rk + s * rj;
                row[j] = c * rj - s * rk;
            }
        }
    }

    /// `(JᵀJ)⁻¹` on the free parameters (zero rows/columns for fixed ones), `None` if the
    /// free columns of J are linearly dependent.
    pub(crate) fn inverse_normal_matrix(&self, free: [bool; 3]) -> Option<Mat3> {
        // Fixed parameters have zero Jacobian columns; give them a unit pivot and drop them.
        let mut r = self.r;
        for k in 0..3 {
            if !free[k] {
                for j in 0..3 {
                    r[k][j] = 0.0;
                    r[j][k] = 0.0;
                }
                r[k][k] = 1.0;
            }
        }
        let scale = (0..3).map(|k| r[k][k].abs()).fold(0.0, f64::max);
        if (0..3).any(|k| !(r[k][k].abs() > 1e-300_f64.max(scale * 1e-15))) {
            return None;
        }
        // R⁻¹ by back substitution (upper triangular).
        let mut inv = [[0.0; 3]; 3];
        for col in 0..3 {
            for i in (0..3).rev() {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for k in i + 1..3 {
                    s -= r[i][k] * inv[k][col];
                }
                inv[i][col] = s / r[i][i];
            }
        }
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                if free[i] && free[j] {
                    out[i][j] = (0..3).map(|k| inv[i][k] * inv[j][k]).sum();
                }
            }
        }
        Some(out)
    }
}

/// Eigenvalues of a symmetric 3×3 matrix (cyclic Jacobi rotations), ascending.
pub(crate) fn symmetric_eigenvalues(a: &Mat3) -> Vec3 {
    let mut m = *a;
    for _ in 0..50 {
        let off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        let diag = m[0][0] * m[0][0] + m[1][1] * m[1][1] + m[2][2] * m[2][2];
        if off <= 1e-30 * diag || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if m[p][q] == 0.0 {
                continue;
            }
            let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (mkp, mkq) = (m[k][p], m[k][q]);
                m[k][p] = c * mkp - s * mkq;
                m[k][q] = s * mkp + c * mkq;
            }
            for k in 0..3 {
                let (mpk, mqk) = (m[p][k], m[q][k]);
                m[p][k] = c * mpk - s * mqk;
                m[q][k] = s * mpk + c * mqk;
            }
        }
    }
    let mut e = [m[0][0], m[1][1], m[2][2]];
    e.sort_by(f64::total_cmp);
    e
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
    fn streaming_qr_inverts_the_normal_matrix() {
        let rows = [[1.0, 2.0, 0.5], [0.3, -1.0, 2.0], [2.0, 0.1, 1.0], [-1.0, 1.0, 1.0]];
        let mut qr = StreamingQr::default();
        let mut ata = [[0.0; 3]; 3];
        for row in rows {
            qr.push(row);
            for i in 0..3 {
                for j in 0..3 {
                    ata[i][j] += row[i] * row[j];
                }
            }
        }
        let inv = qr.inverse_normal_matrix([true; 3]).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| ata[i][k] * inv[k][j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-13, "{p}");
            }
        }
    }

    #[test]
    fn jacobi_eigenvalues_keep_trace_and_determinant() {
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
