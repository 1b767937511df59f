//! The cubic smoothing spline (Reinsch 1967; Green & Silverman 1994, ch. 2) of tabulated
//! values, with its first and second derivatives, and the banded LDLᵀ solve of its symmetric
//! pentadiagonal system.
//!
//! End conditions come from the data, not from an assumption: the spline is the not-a-knot
//! cubic interpolant (de Boor 1978, "A Practical Guide to Splines", ch. IV) of the data
//! (λ = 0) or of the smoothed values (λ > 0). A natural spline instead forces g'' = 0 at both
//! ends, which invents zero acceleration at a table's ends: a motion whose θ̈ ≠ 0 there then
//! requires a wrong joint moment over the first and last intervals.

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

/// A cubic spline given by its knot values and second derivatives (not-a-knot end conditions).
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
    ///
    /// The smoothed values `g` are then interpolated by the not-a-knot cubic spline
    /// ([`CubicSpline::not_a_knot`]), so the ends' g'' come from the data instead of being 0 as
    /// in Reinsch's natural spline. For λ = 0 this is exactly the not-a-knot interpolant, which
    /// reproduces a cubic polynomial. For λ > 0 the smoothed values near the ends still carry
    /// the natural penalty's pull towards a straight line (a bias of order λ there).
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
        Self::not_a_knot(times, &smoothed)
    }

    /// The periodic cubic smoothing spline: Reinsch's smoothing as in [`CubicSpline::smoothing`],
    /// then the periodic cubic interpolant ([`CubicSpline::periodic`]) of the smoothed values,
    /// the two end values replaced by their mean. For a table that spans exactly one period of
    /// a periodic motion: g, g' and g'' then agree at both ends, as the motion's do.
    pub fn smoothing_periodic(times: &[f64], values: &[f64], smoothing: f64) -> Self {
        let mut smoothed = Self::smoothing(times, values, smoothing).values;
        let n = smoothed.len();
        let mean = 0.5 * (smoothed[0] + smoothed[n - 1]);
        smoothed[0] = mean;
        smoothed[n - 1] = mean;
        Self::periodic(times, &smoothed)
    }

    /// The periodic cubic interpolant of `(times, values)` (de Boor 1978, "A Practical Guide
    /// to Splines", ch. IV): g, g', g'' are equal at the first and last knot, which needs
    /// `values[0] == values[n−1]` (the last value is taken as the first). Its cyclic
    /// tridiagonal system is solved by the Thomas algorithm with a Sherman–Morrison correction
    /// (Press et al. 2007, "Numerical Recipes", 3rd ed., § 2.7.2). At least 3 points.
    pub fn periodic(times: &[f64], values: &[f64]) -> Self {
        let n = times.len();
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let mut y = values.to_vec();
        y[n - 1] = y[0];
        let slope: Vec<f64> = y
            .windows(2)
            .zip(&h)
            .map(|(w, h)| (w[1] - w[0]) / h)
            .collect();
        // Unknowns M_0..M_{n−2} (M_{n−1} = M_0); row i is g' continuous at knot i, knot 0
        // joining the last piece to the first.
        let m = n - 1;
        let previous = |i: usize| if i == 0 { m - 1 } else { i - 1 };
        let mut lower = vec![0.0; m];
        let mut diagonal = vec![0.0; m];
        let mut upper = vec![0.0; m];
        let mut rhs = vec![0.0; m];
        for i in 0..m {
            let p = previous(i);
            lower[i] = h[p];
            diagonal[i] = 2.0 * (h[p] + h[i]);
            upper[i] = h[i];
            rhs[i] = 6.0 * (slope[i] - slope[p]);
        }
        let moments = if m == 2 {
            // Two unknowns, each coupled to the other twice.
            let off = lower[0] + upper[0];
            let det = diagonal[0] * diagonal[1] - off * off;
            vec![
                (rhs[0] * diagonal[1] - off * rhs[1]) / det,
                (diagonal[0] * rhs[1] - off * rhs[0]) / det,
            ]
        } else {
            // A = T + u vᵀ with the corners moved into u = (γ, 0, …, 0, c),
            // v = (1, 0, …, 0, a/γ), a = A_{0,m−1}, c = A_{m−1,0}.
            let (a, c) = (lower[0], upper[m - 1]);
            let gamma = -diagonal[0];
            let mut d = diagonal.clone();
            d[0] -= gamma;
            d[m - 1] -= a * c / gamma;
            let x = solve_tridiagonal(&lower, &d, &upper, &rhs);
            let mut u = vec![0.0; m];
            u[0] = gamma;
            u[m - 1] = c;
            let z = solve_tridiagonal(&lower, &d, &upper, &u);
            let factor = (x[0] + a * x[m - 1] / gamma) / (1.0 + z[0] + a * z[m - 1] / gamma);
            x.iter().zip(&z).map(|(x, z)| x - factor * z).collect()
        };
        let mut second_derivatives = moments.clone();
        second_derivatives.push(moments[0]);
        Self {
            knots: times.to_vec(),
            values: y,
            second_derivatives,
        }
    }

    /// The not-a-knot cubic interpolant of `(times, values)`: the third derivative is
    /// continuous at the second and the second-to-last knot, so the first two and the last two
    /// pieces are one cubic each (de Boor 1978, "A Practical Guide to Splines", ch. IV). It
    /// reproduces any cubic polynomial exactly, ends included. With 3 points it is the
    /// interpolating parabola. `times` must be strictly increasing with at least 3 points.
    pub fn not_a_knot(times: &[f64], values: &[f64]) -> Self {
        let n = times.len();
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = values
            .windows(2)
            .zip(&h)
            .map(|(w, h)| (w[1] - w[0]) / h)
            .collect();
        let mut second_derivatives = vec![0.0; n];
        if n == 3 {
            let curvature = 2.0 * (slope[1] - slope[0]) / (h[0] + h[1]);
            second_derivatives.fill(curvature);
        } else {
            // Unknowns M_1..M_{n−2}; continuity of g' at knot i:
            // h_{i−1} M_{i−1} + 2(h_{i−1}+h_i) M_i + h_i M_{i+1} = 6 (s_i − s_{i−1}),
            // with M_0 = M_1 + h_0 (M_1 − M_2)/h_1 and
            // M_{n−1} = M_{n−2} + h_{n−2} (M_{n−2} − M_{n−3})/h_{n−3} (the third derivative
            // continuous at knots 1 and n−2) substituted into the first and last rows.
            let m = n - 2;
            let mut lower = vec![0.0; m];
            let mut diagonal = vec![0.0; m];
            let mut upper = vec![0.0; m];
            let mut rhs = vec![0.0; m];
            for r in 0..m {
                let i = r + 1;
                lower[r] = h[i - 1];
                diagonal[r] = 2.0 * (h[i - 1] + h[i]);
                upper[r] = h[i];
                rhs[r] = 6.0 * (slope[i] - slope[i - 1]);
            }
            let (h0, h1) = (h[0], h[1]);
            diagonal[0] = (h0 + h1) * (h0 + 2.0 * h1) / h1;
            upper[0] = (h1 * h1 - h0 * h0) / h1;
            let (a, b) = (h[n - 3], h[n - 2]);
            lower[m - 1] = (a * a - b * b) / a;
            diagonal[m - 1] = (a + b) * (2.0 * a + b) / a;
            let interior = solve_tridiagonal(&lower, &diagonal, &upper, &rhs);
            second_derivatives[1..n - 1].copy_from_slice(&interior);
            second_derivatives[0] = interior[0] + h0 * (interior[0] - interior[1]) / h1;
            second_derivatives[n - 1] =
                interior[m - 1] + b * (interior[m - 1] - interior[m - 2]) / a;
        }
        Self {
            knots: times.to_vec(),
            values: values.to_vec(),
            second_derivatives,
        }
    }

    /// The knots (the table's times), increasing.
    pub fn knots(&self) -> &[f64] {
        &self.knots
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

/// Solves a diagonally dominant tridiagonal system (`lower[0]` and `upper[n−1]` unused) by
/// Gaussian elimination without pivoting (the Thomas algorithm).
fn solve_tridiagonal(lower: &[f64], diagonal: &[f64], upper: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diagonal.len();
    let mut d = diagonal.to_vec();
    let mut x = rhs.to_vec();
    for i in 1..n {
        let factor = lower[i] / d[i - 1];
        d[i] -= factor * upper[i - 1];
        x[i] -= factor * x[i - 1];
    }
    x[n - 1] /= d[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = (x[i] - upper[i] * x[i + 1]) / d[i];
    }
    x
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

    #[test]
    fn a_cubic_is_reproduced_up_to_the_ends() {
        // A natural spline has g'' = 0 at both ends; this cubic has g''(0) = 4, g''(1) = −2.
        let cubic = |t: f64| {
            (
                1.0 - 3.0 * t + 2.0 * t * t - t * t * t,
                -3.0 + 4.0 * t - 3.0 * t * t,
                4.0 - 6.0 * t,
            )
        };
        for n in [4usize, 5, 21, 100] {
            // Uneven spacing, to exercise the unequal-h end rows.
            let times: Vec<f64> = (0..n)
                .map(|i| {
                    let u = i as f64 / (n - 1) as f64;
                    u + 0.05 * (std::f64::consts::PI * u).sin()
                })
                .collect();
            let values: Vec<f64> = times.iter().map(|&t| cubic(t).0).collect();
            let spline = CubicSpline::smoothing(&times, &values, 0.0);
            for t in [0.0, 1e-3, 0.37, 0.999, 1.0] {
                let s = spline.sample(t);
                let (v, d1, d2) = cubic(t);
                assert!(
                    (s.value - v).abs() < 1e-9,
                    "n {n} t {t}: {} vs {v}",
                    s.value
                );
                assert!((s.first_derivative - d1).abs() < 1e-9, "n {n} t {t}");
                assert!(
                    (s.second_derivative - d2).abs() < 1e-9,
                    "n {n} t {t}: {} vs {d2}",
                    s.second_derivative
                );
            }
        }
    }

    #[test]
    fn a_periodic_motion_has_its_true_acceleration_at_the_ends() {
        // θ = 65° − 35° cos 2πt on [0, 1]: θ̈(0) = θ̈(1) = 35°·(2π)² ≈ 1382 °/s², where a
        // natural spline says 0.
        let deg = std::f64::consts::PI / 180.0;
        let omega = 2.0 * std::f64::consts::PI;
        let times: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let values: Vec<f64> = times
            .iter()
            .map(|t| (65.0 - 35.0 * (omega * t).cos()) * deg)
            .collect();
        let spline = CubicSpline::smoothing(&times, &values, 0.0);
        let truth = 35.0 * deg * omega * omega;
        for t in [0.0, 1.0] {
            let s = spline.sample(t);
            assert!(
                (s.second_derivative - truth).abs() < 5e-3 * truth,
                "t {t}: {} vs {truth}",
                s.second_derivative
            );
            assert!(s.first_derivative.abs() < 1e-4 * truth);
        }
    }

    #[test]
    fn three_points_give_the_parabola() {
        let times = [0.0, 0.3, 1.0];
        let values: Vec<f64> = times.iter().map(|t| 2.0 - t + 3.0 * t * t).collect();
        let spline = CubicSpline::smoothing(&times, &values, 0.0);
        let s = spline.sample(0.8);
        assert!((s.value - (2.0 - 0.8 + 3.0 * 0.64)).abs() < 1e-12);
        assert!((s.second_derivative - 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_periodic_spline_of_one_period_matches_at_the_ends() {
        let omega = 2.0 * std::f64::consts::PI;
        for n in [4usize, 5, 101] {
            let times: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
            let values: Vec<f64> = times
                .iter()
                .map(|t| 1.0 - 0.6 * (omega * t).cos() + 0.2 * (omega * t).sin())
                .collect();
            let spline = CubicSpline::smoothing_periodic(&times, &values, 0.0);
            let (a, b) = (spline.sample(0.0), spline.sample(1.0));
            assert!((a.value - b.value).abs() < 1e-12, "n {n}");
            assert!(
                (a.first_derivative - b.first_derivative).abs() < 1e-9,
                "n {n}"
            );
            assert!(
                (a.second_derivative - b.second_derivative).abs() < 1e-9,
                "n {n}"
            );
            for (i, &t) in times.iter().enumerate() {
                assert!((spline.sample(t).value - values[i]).abs() < 1e-12, "n {n}");
            }
            if n == 101 {
                let truth = 0.6 * omega * omega;
                assert!((a.second_derivative - truth).abs() < 1e-3 * truth);
                assert!((a.first_derivative - 0.2 * omega).abs() < 1e-4);
            }
        }
    }
}
