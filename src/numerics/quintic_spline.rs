//! The natural quintic interpolating spline: the spline OpenSim fits to tabulated coordinates
//! (`GCVSplineSet` of degree 5 with error variance 0, as `PositionMotion` and MocoInverse
//! build it), with its first and second derivatives.
//!
//! Among all functions with square-integrable third derivative that pass through the data,
//! it is the one minimising ∫ s‴² dt (Schoenberg 1964; de Boor 1978, "A Practical Guide to
//! Splines", ch. XIV; Woltring 1986, "A Fortran package for generalized, cross-validatory
//! spline smoothing and differentiation", Adv. Eng. Software 8, 104–113, with m = 3 and
//! p → 0): a quintic on every interval between knots (the data's times), C⁴ at the knots,
//! and with the *natural* end conditions s‴ = s⁗ = 0 at the first and last knot (outside
//! them it continues as the quadratic with the end's s, s′, s″). It reproduces polynomials
//! of degree ≤ 2 exactly, not cubics: the end conditions bend a cubic's ends.
//!
//! OpenSim's fit is Simbody's port of Woltring's GCVSPL (`SplineFitter::fitFromErrorVariance`
//! with variance 0, mode 3): the search for the smoothing parameter p halves p until it falls
//! below GCVSPL's floor (p·el < 10⁻¹⁵, el GCVSPL's normalisation of the penalty), where the
//! smoothing term is 10⁻¹⁵ of the data term — the interpolant to rounding error. musco solves
//! for the interpolant itself (p = 0).
//!
//! Construction: on each interval the quintic is the Hermite interpolant of s, s′, s″ at its
//! two knots; the unknown s′ and s″ at the n knots follow from continuity of s‴ and s⁗ at
//! the n − 2 interior knots and the four end conditions, a 2n × 2n band system with three
//! sub- and three super-diagonals ([`super::banded`]), solved in O(n).

use crate::error::{Error, Result};
use crate::numerics::banded::BandMatrix;
use crate::numerics::spline::SplineSample;

/// A natural quintic spline: the knots and, on each interval, the quintic's coefficients in
/// the interval's local variable u = (t − tᵢ)/hᵢ ∈ [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct QuinticSpline {
    knots: Vec<f64>,
    /// `coefficients[i][k]` multiplies uᵏ on interval i.
    coefficients: Vec<[f64; 6]>,
}

/// The local Hermite data of one interval, in its variable u: (y₀, D₀, S₀, y₁, D₁, S₁) with
/// D = h·s′ and S = h²·s″ at its two ends.
type Hermite = [f64; 6];

/// u³, u⁴, u⁵ coefficients of the quintic Hermite interpolant as linear functionals of
/// its data (u⁰…u² are y₀, D₀, S₀/2): solving p(1) = y₁, p′(1) = D₁, p″(1) = S₁.
const CUBIC: Hermite = [-10.0, -6.0, -1.5, 10.0, -4.0, 0.5];
const QUARTIC: Hermite = [15.0, 8.0, 1.5, -15.0, 7.0, -1.0];
const QUINTIC: Hermite = [-6.0, -3.0, -0.5, 6.0, -3.0, 0.5];

/// `Σ weightₖ · functionalₖ`.
fn combine(terms: &[(f64, &Hermite)]) -> Hermite {
    let mut out = [0.0; 6];
    for (weight, functional) in terms {
        for (o, f) in out.iter_mut().zip(functional.iter()) {
            *o += weight * f;
        }
    }
    out
}

impl QuinticSpline {
    /// The natural quintic spline through `(times, values)`. `times` must be finite and
    /// strictly increasing with at least 3 points (fewer do not determine it), `values`
    /// finite and as many.
    pub fn natural_interpolant(times: &[f64], values: &[f64]) -> Result<Self> {
        let n = times.len();
        if n < 3 || values.len() != n {
            return Err(Error::invalid(
                "spline data",
                format!(
                    "a natural quintic spline needs at least 3 points and one value per time, \
                     got {n} times and {} values",
                    values.len()
                ),
            ));
        }
        let bad_time = |i: usize| !times[i].is_finite() || (i > 0 && times[i] <= times[i - 1]);
        if let Some(i) = (0..n).find(|&i| bad_time(i)) {
            return Err(Error::invalid(
                "spline data",
                format!(
                    "times must be finite and strictly increasing; time {i} is {}{}",
                    times[i],
                    if i > 0 {
                        format!(" after {}", times[i - 1])
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "spline data",
                format!("values must be finite, got {v}"),
            ));
        }
        // Unknowns D̂ₖ = h̄ s′(tₖ), Ŝₖ = h̄² s″(tₖ) at columns 2k, 2k+1 (h̄ the mean step, so
        // that the equations, scaled by h̄³ and h̄⁴, have entries of order one).
        let mean_step = (times[n - 1] - times[0]) / (n - 1) as f64;
        let ratio: Vec<f64> = times
            .windows(2)
            .map(|w| (w[1] - w[0]) / mean_step)
            .collect();
        // s‴ and s⁗ at the start (u = 0) and end (u = 1) of an interval, times h³ and h⁴.
        let third_start = combine(&[(6.0, &CUBIC)]);
        let fourth_start = combine(&[(24.0, &QUARTIC)]);
        let third_end = combine(&[(6.0, &CUBIC), (24.0, &QUARTIC), (60.0, &QUINTIC)]);
        let fourth_end = combine(&[(24.0, &QUARTIC), (120.0, &QUINTIC)]);
        let mut matrix = BandMatrix::zeros(2 * n, 3, 3);
        let mut rhs = vec![0.0; 2 * n];
        // Adds weight·functional(interval i) to row `row`; y terms go to the right-hand side
        // as differences y₁ − y₀ (every functional weighs y₀ and y₁ oppositely).
        let mut add = |row: usize, interval: usize, functional: &Hermite, order: i32| {
            let r = ratio[interval];
            let weight = r.powi(-order);
            rhs[row] -= weight * functional[3] * (values[interval + 1] - values[interval]);
            let column = 2 * interval;
            matrix.add(row, column, weight * functional[1] * r);
            matrix.add(row, column + 1, weight * functional[2] * r * r);
            matrix.add(row, column + 2, weight * functional[4] * r);
            matrix.add(row, column + 3, weight * functional[5] * r * r);
        };
        add(0, 0, &third_start, 3);
        add(1, 0, &fourth_start, 4);
        for k in 1..n - 1 {
            add(2 * k, k - 1, &third_end, 3);
            add(2 * k, k, &third_start.map(|c| -c), 3);
            add(2 * k + 1, k - 1, &fourth_end, 4);
            add(2 * k + 1, k, &fourth_start.map(|c| -c), 4);
        }
        add(2 * n - 2, n - 2, &third_end, 3);
        add(2 * n - 1, n - 2, &fourth_end, 4);
        matrix.factor()?.solve(&mut rhs);
        let coefficients = (0..n - 1)
            .map(|i| {
                let r = ratio[i];
                let data: Hermite = [
                    values[i],
                    r * rhs[2 * i],
                    r * r * rhs[2 * i + 1],
                    values[i + 1],
                    r * rhs[2 * i + 2],
                    r * r * rhs[2 * i + 3],
                ];
                let dot = |f: &Hermite| -> f64 {
                    f[0] * (data[0] - data[3])
                        + f[1] * data[1]
                        + f[2] * data[2]
                        + f[4] * data[4]
                        + f[5] * data[5]
                };
                // f[3] = −f[0]: the y terms enter as −f[0]·(y₁ − y₀) = f[0]·(y₀ − y₁).
                [
                    data[0],
                    data[1],
                    0.5 * data[2],
                    dot(&CUBIC),
                    dot(&QUARTIC),
                    dot(&QUINTIC),
                ]
            })
            .collect::<Vec<_>>();
        // Values near the largest float pass the check above, but their differences and the
        // band system's sums do not fit in one.
        if coefficients.iter().flatten().any(|c| !c.is_finite()) {
            let largest = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            return Err(Error::invalid(
                "spline data",
                format!(
                    "the spline through these values overflows (the largest is {largest:e} in \
                     magnitude); values must stay well inside ±1e300"
                ),
            ));
        }
        Ok(Self {
            knots: times.to_vec(),
            coefficients,
        })
    }

    /// The knots (the data's times), increasing.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The interval [tᵢ, tᵢ₊₁] holding `time` (inside the knots): the guess of evenly spaced
    /// knots (tables are mostly sampled evenly), else a binary search.
    fn interval(&self, time: f64) -> usize {
        let n = self.knots.len();
        let (first, last) = (self.knots[0], self.knots[n - 1]);
        let guess = (((time - first) / (last - first) * (n - 1) as f64) as usize).min(n - 2);
        if self.knots[guess] <= time && time <= self.knots[guess + 1] {
            guess
        } else {
            self.knots.partition_point(|&k| k <= time).clamp(1, n - 1) - 1
        }
    }

    /// s, s′, s″ at `time`; outside the knots the natural continuation (the quadratic with
    /// the end knot's s, s′, s″). No allocation.
    pub fn sample(&self, time: f64) -> SplineSample {
        let n = self.knots.len();
        let (first, last) = (self.knots[0], self.knots[n - 1]);
        if time < first || time > last {
            let end = self.sample(if time < first { first } else { last });
            let d = time - if time < first { first } else { last };
            return SplineSample {
                value: end.value + d * end.first_derivative + 0.5 * d * d * end.second_derivative,
                first_derivative: end.first_derivative + d * end.second_derivative,
                second_derivative: end.second_derivative,
            };
        }
        let i = self.interval(time);
        let h = self.knots[i + 1] - self.knots[i];
        let u = (time - self.knots[i]) / h;
        let a = &self.coefficients[i];
        let value = a[0] + u * (a[1] + u * (a[2] + u * (a[3] + u * (a[4] + u * a[5]))));
        let first = a[1] + u * (2.0 * a[2] + u * (3.0 * a[3] + u * (4.0 * a[4] + u * 5.0 * a[5])));
        let second = 2.0 * a[2] + u * (6.0 * a[3] + u * (12.0 * a[4] + u * 20.0 * a[5]));
        SplineSample {
            value,
            first_derivative: first / h,
            second_derivative: second / (h * h),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uneven knots on [0, 1].
    fn uneven(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let u = i as f64 / (n - 1) as f64;
                u + 0.04 * (std::f64::consts::PI * u).sin() * (3.0 * u).cos()
            })
            .collect()
    }

    #[test]
    fn values_whose_spline_would_overflow_are_refused() {
        let times = [0.0, 0.1, 0.2, 0.3];
        let large = QuinticSpline::natural_interpolant(&times, &[0.0, 1e300, -1e300, 0.0]).unwrap();
        let s = large.sample(0.15);
        assert!(s.value.is_finite() && s.second_derivative.is_finite());
        let error = QuinticSpline::natural_interpolant(&times, &[0.0, 1e308, -1e308, 0.0])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("overflows (the largest is 1e308 in magnitude)"),
            "{error}"
        );
    }

    #[test]
    fn a_quadratic_is_reproduced_everywhere() {
        let quadratic = |t: f64| (0.3 - 2.0 * t + 1.7 * t * t, -2.0 + 3.4 * t, 3.4);
        for n in [3usize, 4, 7, 50] {
            let times = uneven(n);
            let values: Vec<f64> = times.iter().map(|&t| quadratic(t).0).collect();
            let spline = QuinticSpline::natural_interpolant(&times, &values).unwrap();
            for t in [-0.2, 0.0, 0.013, 0.5, 0.999, 1.0, 1.3] {
                let s = spline.sample(t);
                let (v, d1, d2) = quadratic(t);
                assert!((s.value - v).abs() < 1e-12, "n {n} t {t}");
                assert!((s.first_derivative - d1).abs() < 1e-10, "n {n} t {t}");
                assert!((s.second_derivative - d2).abs() < 1e-8, "n {n} t {t}");
            }
        }
    }

    #[test]
    fn converges_at_least_at_sixth_order_away_from_the_ends() {
        let errors: Vec<f64> = [20usize, 40, 80]
            .iter()
            .map(|&n| {
                let times: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
                let values: Vec<f64> = times.iter().map(|t| (3.0 * t).sin()).collect();
                let spline = QuinticSpline::natural_interpolant(&times, &values).unwrap();
                (0..200)
                    .map(|i| 0.4 + 0.2 * i as f64 / 199.0)
                    .map(|t| (spline.sample(t).value - (3.0 * t).sin()).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        // Sixth order inside; the ends' influence decays geometrically inwards, so the
        // coarsest grid's error is larger still (apparent order above 6 there).
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!(order > 5.5, "order {order}, errors {errors:?}");
        }
    }

    /// s‴ and s⁗ from interval i's coefficients at u = 0 or 1.
    fn third_and_fourth(spline: &QuinticSpline, i: usize, u: f64) -> (f64, f64) {
        let a = &spline.coefficients[i];
        let h = spline.knots[i + 1] - spline.knots[i];
        let third = 6.0 * a[3] + 24.0 * a[4] * u + 60.0 * a[5] * u * u;
        let fourth = 24.0 * a[4] + 120.0 * a[5] * u;
        (third / h.powi(3), fourth / h.powi(4))
    }

    #[test]
    fn is_c4_at_the_knots_with_natural_ends() {
        let times = uneven(30);
        let values: Vec<f64> = times.iter().map(|t| (5.0 * t).sin() + t * t * t).collect();
        let spline = QuinticSpline::natural_interpolant(&times, &values).unwrap();
        let mut scale = (0.0f64, 0.0f64);
        for i in 0..times.len() - 1 {
            let (t, f) = third_and_fourth(&spline, i, 0.5);
            scale = (scale.0.max(t.abs()), scale.1.max(f.abs()));
        }
        for (i, &t) in times.iter().enumerate() {
            assert!((spline.sample(t).value - values[i]).abs() < 1e-14);
        }
        for i in 1..times.len() - 1 {
            let right_data = third_and_fourth(&spline, i, 0.0);
            let left_data = third_and_fourth(&spline, i - 1, 1.0);
            assert!(
                (right_data.0 - left_data.0).abs() < 1e-9 * scale.0,
                "s‴ at knot {i}"
            );
            assert!(
                (right_data.1 - left_data.1).abs() < 1e-9 * scale.1,
                "s⁗ at knot {i}"
            );
        }
        let n = times.len();
        let (start, end) = (
            third_and_fourth(&spline, 0, 0.0),
            third_and_fourth(&spline, n - 2, 1.0),
        );
        for (value, peak) in [
            (start.0, scale.0),
            (start.1, scale.1),
            (end.0, scale.0),
            (end.1, scale.1),
        ] {
            assert!(value.abs() < 1e-9 * peak, "{value} vs {peak}");
        }
    }

    #[test]
    fn derivatives_do_not_depend_on_an_offset_of_the_data() {
        // Only differences of the data enter s′ and s″: adding 1024 to data on a grid of
        // 2⁻³⁰ (exact in floating point, so the data's differences stay the same) leaves them
        // as they were, where an evaluation from B-spline coefficients of the data's size
        // would lose about 20·ε·1024/h² ≈ 5·10⁻⁶ in s″.
        let times: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
        let grid = (30.0f64).exp2();
        let wave: Vec<f64> = times
            .iter()
            .map(|t| ((7.0 * t).sin() * grid).round() / grid)
            .collect();
        let lifted: Vec<f64> = wave.iter().map(|v| v + 1024.0).collect();
        let a = QuinticSpline::natural_interpolant(&times, &wave).unwrap();
        let b = QuinticSpline::natural_interpolant(&times, &lifted).unwrap();
        for t in [0.1234, 0.5, 0.8765] {
            let (sa, sb) = (a.sample(t), b.sample(t));
            let speed = (sa.first_derivative - sb.first_derivative).abs();
            let acceleration = (sa.second_derivative - sb.second_derivative).abs();
            assert!(
                speed < 1e-12 && acceleration < 1e-10,
                "{speed:e} {acceleration:e}"
            );
        }
    }

    #[test]
    fn bad_data_are_errors_not_panics() {
        assert!(QuinticSpline::natural_interpolant(&[0.0, 1.0], &[0.0, 1.0]).is_err());
        assert!(QuinticSpline::natural_interpolant(&[0.0, 1.0, 1.0], &[0.0; 3]).is_err());
        assert!(
            QuinticSpline::natural_interpolant(&[0.0, 1.0, 2.0], &[0.0, f64::NAN, 0.0]).is_err()
        );
        assert!(QuinticSpline::natural_interpolant(&[0.0, f64::NAN, 2.0], &[0.0; 3]).is_err());
    }
}
