//! The natural cubic smoothing spline (Reinsch 1967; Green & Silverman 1994, ch. 2) of
//! tabulated values, with its first and second derivatives, and the banded LDLᵀ solve of its
//! symmetric pentadiagonal system.

/// g, g', g'' of a spline at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineSample {
    /// g.
    pub value: f64,
    /// dg/dt.
    pub first_derivative: f64,
    /// d²g/dt².
    pub second_derivative: f64,
}

/// A natural cubic spline given by its knot values and second derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    knots: Vec<f64>,
    values: Vec<f64>,
    second_derivatives: Vec<f64>,
}

impl CubicSpline {
    /// The cubic smoothing spline of `(times, values)` with smoothing parameter λ ≥ 0: it
    /// minimises `Σ (y_i − g(t_i))² + λ ∫ g''² dt` (λ = 0 interpolates). Reinsch's algorithm:
    /// `(R + λ QᵀQ) γ = Qᵀ y`, `g = y − λ Q γ` (Green & Silverman 1994, eqs. 2.4 and 2.23).
    /// `times` must be strictly increasing with at least 3 points.
    pub fn smoothing(times: &[f64], values: &[f64], smoothing: f64) -> Self {
        let n = times.len();
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let interior = n - 2;
        // Q is n × (n−2): column j (knot j+1) has 1/h_j, −1/h_j − 1/h_{j+1}, 1/h_{j+1}.
        let q_column = |j: usize| -> [(usize, f64); 3] {
            [
                (j, 1.0 / h[j]),
                (j + 1, -1.0 / h[j] - 1.0 / h[j + 1]),
                (j + 2, 1.0 / h[j + 1]),
            ]
        };
        // The symmetric pentadiagonal matrix R + λQᵀQ: bands 0, 1, 2.
        let mut band = vec![[0.0; 3]; interior];
        let mut rhs = vec![0.0; interior];
        for j in 0..interior {
            band[j][0] += (h[j] + h[j + 1]) / 3.0;
            if j + 1 < interior {
                band[j][1] += h[j + 1] / 6.0;
            }
            let cj = q_column(j);
            rhs[j] = cj.iter().map(|&(i, q)| q * values[i]).sum();
            for (offset, entry) in band[j].iter_mut().enumerate() {
                if j + offset >= interior {
                    break;
                }
                let ck = q_column(j + offset);
                let dot: f64 = cj
                    .iter()
                    .map(|&(i, a)| {
                        ck.iter()
                            .filter(|&&(k, _)| k == i)
                            .map(|&(_, b)| a * b)
                            .sum::<f64>()
                    })
                    .sum();
                *entry += smoothing * dot;
            }
        }
        let gamma_interior = solve_pentadiagonal(&band, &rhs);
        let mut smoothed = values.to_vec();
        for (j, g) in gamma_interior.iter().enumerate() {
            for (i, q) in q_column(j) {
                smoothed[i] -= smoothing * q * g;
            }
        }
        let mut second_derivatives = vec![0.0; n];
        second_derivatives[1..n - 1].copy_from_slice(&gamma_interior);
        Self {
            knots: times.to_vec(),
            values: smoothed,
            second_derivatives,
        }
    }

    /// First and last knot.
    pub fn range(&self) -> (f64, f64) {
        (self.knots[0], self.knots[self.knots.len() - 1])
    }

    /// g, g', g'' at `time` (clamped to the knot range's end pieces).
    pub fn sample(&self, time: f64) -> SplineSample {
        let n = self.knots.len();
        let i = match self.knots.partition_point(|&k| k <= time) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let h = self.knots[i + 1] - self.knots[i];
        let a = (self.knots[i + 1] - time) / h;
        let b = 1.0 - a;
        let (y0, y1) = (self.values[i], self.values[i + 1]);
        let (g0, g1) = (self.second_derivatives[i], self.second_derivatives[i + 1]);
        SplineSample {
            value: a * y0 + b * y1 + ((a * a * a - a) * g0 + (b * b * b - b) * g1) * h * h / 6.0,
            first_derivative: (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * g0
                + (3.0 * b * b - 1.0) / 6.0 * h * g1,
            second_derivative: a * g0 + b * g1,
        }
    }
}

/// Solves a symmetric positive definite pentadiagonal system given by its bands
/// (`band[j] = [A_jj, A_j,j+1, A_j,j+2]`) by banded LDLᵀ.
fn solve_pentadiagonal(band: &[[f64; 3]], rhs: &[f64]) -> Vec<f64> {
    let n = band.len();
    // L has unit diagonal and two sub-diagonals; d the pivots.
    let mut d = vec![0.0; n];
    let mut l1 = vec![0.0; n];
    let mut l2 = vec![0.0; n];
    for j in 0..n {
        let mut djj = band[j][0];
        if j >= 1 {
            djj -= l1[j - 1] * l1[j - 1] * d[j - 1];
        }
        if j >= 2 {
            djj -= l2[j - 2] * l2[j - 2] * d[j - 2];
        }
        d[j] = djj;
        if j + 1 < n {
            let mut a = band[j][1];
            if j >= 1 {
                a -= l1[j - 1] * d[j - 1] * l2[j - 1];
            }
            l1[j] = a / djj;
        }
        if j + 2 < n {
            l2[j] = band[j][2] / djj;
        }
    }
    let mut x = rhs.to_vec();
    for j in 0..n {
        if j >= 1 {
            x[j] -= l1[j - 1] * x[j - 1];
        }
        if j >= 2 {
            x[j] -= l2[j - 2] * x[j - 2];
        }
    }
    for j in 0..n {
        x[j] /= d[j];
    }
    for j in (0..n).rev() {
        if j + 1 < n {
            x[j] -= l1[j] * x[j + 1];
        }
        if j + 2 < n {
            x[j] -= l2[j] * x[j + 2];
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolating_spline_converges_at_fourth_order() {
        let errors: Vec<f64> = [20usize, 40, 80]
            .iter()
            .map(|&n| {
                let times: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
                let values: Vec<f64> = times.iter().map(|t| (3.0 * t).sin()).collect();
                let spline = CubicSpline::smoothing(&times, &values, 0.0);
                (0..200)
                    .map(|i| 0.2 + 0.6 * i as f64 / 199.0)
                    .map(|t| (spline.sample(t).value - (3.0 * t).sin()).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        let order = (errors[1] / errors[2]).log2();
        assert!(
            order > 3.5 && order < 4.5,
            "order {order}, errors {errors:?}"
        );
    }

    #[test]
    fn smoothing_spline_tends_to_the_least_squares_line() {
        // λ → ∞ leaves only the straight line with ∫g''² = 0: the least-squares line.
        let times: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        let values: Vec<f64> = times
            .iter()
            .map(|t| 2.0 * t + 0.3 * (7.0 * t).sin())
            .collect();
        let spline = CubicSpline::smoothing(&times, &values, 1e9);
        let n = times.len() as f64;
        let (mt, mv) = (
            times.iter().sum::<f64>() / n,
            values.iter().sum::<f64>() / n,
        );
        let slope = times
            .iter()
            .zip(&values)
            .map(|(t, v)| (t - mt) * (v - mv))
            .sum::<f64>()
            / times.iter().map(|t| (t - mt) * (t - mt)).sum::<f64>();
        let at = |t: f64| mv + slope * (t - mt);
        for t in [0.05, 0.5, 0.93] {
            assert!((spline.sample(t).value - at(t)).abs() < 1e-6);
        }
    }
}
