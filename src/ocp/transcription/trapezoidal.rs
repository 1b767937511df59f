//! The trapezoidal scheme, as OpenSim Moco's `CasOCTrapezoidal` (Betts 2010, §4.5): the N + 1
//! mesh points are the collocation points, each interval has the defect
//! `x_{k+1} − x_k − h/2·(f_k + f_{k+1}) = 0`, and integrals are taken by the trapezoid rule
//! (weights h/2, h/2 per interval), exact for integrands of degree 1.

use super::Term;

/// Points per interval after its first: interval k spans points k and k + 1.
pub const STRIDE: usize = 1;

/// Defects per state and interval.
pub const DEFECTS: usize = 1;

/// Number of collocation points for `intervals` mesh intervals: N + 1.
pub fn point_count(intervals: usize) -> usize {
    intervals + 1
}

/// The trapezoid weights of an interval's two points.
pub fn interval_weights(h: f64) -> [f64; 2] {
    [0.5 * h, 0.5 * h]
}

/// Quadrature weight of each mesh point: h/2 at the ends, h inside.
pub fn quadrature_weights(intervals: usize, h: f64) -> Vec<f64> {
    super::composite_weights(intervals, STRIDE, &interval_weights(h))
}

/// The defect of an interval of length `h`: `x_{k+1} − x_k − h/2·(f_k + f_{k+1})`.
pub fn defect(h: f64) -> [Term; 4] {
    [
        Term::state(1, 1.0),
        Term::state(0, -1.0),
        Term::rate(0, -0.5 * h),
        Term::rate(1, -0.5 * h),
    ]
}

/// The defects of an interval, in row order (the one defect).
pub fn defects(h: f64) -> [[Term; 4]; DEFECTS] {
    [defect(h)]
}

/// The largest |defect| of the state series `x` on the mesh points whose rate at point j, as
/// interval k sees it, is `rate(k, j)` (a piecewise-constant input makes the rate at a mesh
/// point depend on the interval).
pub fn max_defect(h: f64, x: &[f64], rate: impl Fn(usize, usize) -> f64) -> f64 {
    super::largest_defect(&defects(h), STRIDE, x, rate)
}

#[cfg(test)]
mod tests {
    use super::{max_defect, quadrature_weights};
    use crate::ocp::transcription::Scheme;

    /// The test grid: N intervals on [0, T].
    const N: usize = 8;
    const T: f64 = 1.7;

    fn integrate(f: impl Fn(f64) -> f64) -> f64 {
        let times = Scheme::Trapezoidal.times(N, 0.0, T);
        let weights = quadrature_weights(N, T / N as f64);
        times.iter().zip(&weights).map(|(&t, w)| w * f(t)).sum()
    }

    #[test]
    fn weights_sum_to_the_duration_and_integrate_lines_exactly() {
        assert_eq!(quadrature_weights(N, T / N as f64).len(), N + 1);
        assert!((integrate(|_| 1.0) - T).abs() < 1e-14);
        assert!((integrate(|t| 3.0 - 2.0 * t) - (3.0 * T - T * T)).abs() < 1e-13);
        // Not exact for a parabola: the error is T·h²/6 for t².
        let h = T / N as f64;
        let error = integrate(|t| t * t) - T.powi(3) / 3.0;
        assert!((error - T * h * h / 6.0).abs() < 1e-12, "{error}");
    }

    #[test]
    fn defect_vanishes_for_the_exact_linear_solution_only() {
        let h = T / N as f64;
        let times = Scheme::Trapezoidal.times(N, 0.0, T);
        let line: Vec<f64> = times.iter().map(|&t| 0.4 - 1.5 * t).collect();
        assert!(max_defect(h, &line, |_, _| -1.5) < 1e-14);
        // A cubic with its exact rate is not integrated exactly.
        let cubic: Vec<f64> = times.iter().map(|&t| t * t * t).collect();
        let worst = max_defect(h, &cubic, |_, j| 3.0 * times[j] * times[j]);
        assert!((worst - h.powi(3) / 2.0).abs() < 1e-12, "{worst}");
        // Nor is a wrong rate.
        assert!(max_defect(h, &line, |_, _| -1.4) > 0.9 * 0.1 * h);
    }

    #[test]
    fn defect_check_agrees_with_the_collocation_rows() {
        crate::ocp::transcription::tests::check_agrees_with_collocation(Scheme::Trapezoidal);
    }
}
