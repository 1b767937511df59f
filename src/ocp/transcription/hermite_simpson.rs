//! The separated Hermite–Simpson scheme, as OpenSim Moco's `CasOCHermiteSimpson`
//! (Hargraves & Paris 1987; Betts 2010, §4.6.6): the collocation points are the N + 1 mesh
//! points and the N interval midpoints (2N + 1 points; point 2k is node k, point 2k + 1 the
//! midpoint of interval k), each interval has the two defects
//!
//! * midpoint (Hermite interpolation): `x_m − (x_k + x_{k+1})/2 − h/8·(f_k − f_{k+1}) = 0`,
//! * Simpson: `x_{k+1} − x_k − h/6·(f_k + 4f_m + f_{k+1}) = 0`,
//!
//! midpoint controls are tied to the mean of their neighbours, `u_m = (u_k + u_{k+1})/2`
//! (Moco's default), and integrals are taken by Simpson's rule (weights h/6, 2h/3, h/6 per
//! interval), exact for integrands of degree 3.

use super::Term;

/// Points per interval after its first: interval k spans points 2k, 2k + 1 and 2k + 2.
pub const STRIDE: usize = 2;

/// The midpoint's place among an interval's points.
pub const MIDPOINT: usize = 1;

/// Defects per state and interval.
pub const DEFECTS: usize = 2;

/// Index of the midpoint defect in [`defects`].
pub const MIDPOINT_DEFECT: usize = 0;

/// Index of the Simpson defect in [`defects`].
pub const SIMPSON_DEFECT: usize = 1;

/// The midpoint-control interpolation `u_m − (u_k + u_{k+1})/2 = 0`, as (point in the
/// interval, coefficient).
pub const CONTROL_INTERPOLATION: [(usize, f64); 3] = [(MIDPOINT, 1.0), (0, -0.5), (2, -0.5)];

/// Number of collocation points for `intervals` mesh intervals: 2N + 1.
pub fn point_count(intervals: usize) -> usize {
    2 * intervals + 1
}

/// Simpson's weights of an interval's node, midpoint and next node: h/6, 2h/3, h/6.
pub fn interval_weights(h: f64) -> [f64; 3] {
    [h / 6.0, 4.0 * h / 6.0, h / 6.0]
}

/// Quadrature weight of each collocation point: h/6 at the ends, h/3 at inner nodes, 2h/3 at
/// midpoints.
pub fn quadrature_weights(intervals: usize, h: f64) -> Vec<f64> {
    super::composite_weights(intervals, STRIDE, &interval_weights(h))
}

/// The midpoint defect of an interval of length `h`:
/// `x_m − (x_k + x_{k+1})/2 − h/8·(f_k − f_{k+1})`.
pub fn midpoint_defect(h: f64) -> [Term; 5] {
    [
        Term::state(MIDPOINT, 1.0),
        Term::state(0, -0.5),
        Term::state(2, -0.5),
        Term::rate(0, -h / 8.0),
        Term::rate(2, h / 8.0),
    ]
}

/// The Simpson defect of an interval of length `h`:
/// `x_{k+1} − x_k − h/6·(f_k + 4f_m + f_{k+1})`.
pub fn simpson_defect(h: f64) -> [Term; 5] {
    [
        Term::state(2, 1.0),
        Term::state(0, -1.0),
        Term::rate(0, -h / 6.0),
        Term::rate(MIDPOINT, -4.0 * h / 6.0),
        Term::rate(2, -h / 6.0),
    ]
}

/// The defects of an interval, in row order: midpoint, then Simpson.
pub fn defects(h: f64) -> [[Term; 5]; DEFECTS] {
    [midpoint_defect(h), simpson_defect(h)]
}

/// The largest |defect| of the state series `x` on the 2N + 1 points whose rate at point j,
/// as interval k sees it, is `rate(k, j)`.
pub fn max_defect(h: f64, x: &[f64], rate: impl Fn(usize, usize) -> f64) -> f64 {
    super::largest_defect(&defects(h), STRIDE, x, rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ocp::transcription::{residual, solve_for, Quantity, Scheme};

    const N: usize = 6;
    const T: f64 = 1.3;

    /// An exact cubic solution x(t) of ẋ = f(t) with [`rate`].
    fn cubic(t: f64) -> f64 {
        0.3 - t + 2.0 * t * t - 0.7 * t * t * t
    }

    /// The rate of [`cubic`].
    fn rate(t: f64) -> f64 {
        -1.0 + 4.0 * t - 2.1 * t * t
    }

    fn times() -> Vec<f64> {
        Scheme::HermiteSimpson.times(N, 0.0, T)
    }

    fn integrate(f: impl Fn(f64) -> f64) -> f64 {
        let weights = quadrature_weights(N, T / N as f64);
        times().iter().zip(&weights).map(|(&t, w)| w * f(t)).sum()
    }

    #[test]
    fn weights_sum_to_the_duration_and_integrate_cubics_exactly() {
        assert_eq!(quadrature_weights(N, T / N as f64).len(), 2 * N + 1);
        assert!((integrate(|_| 1.0) - T).abs() < 1e-14);
        let cubic = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t + 4.0 * t * t * t;
        let exact = T - T * T + T.powi(3) / 6.0 + T.powi(4);
        assert!((integrate(cubic) - exact).abs() < 1e-13);
        // Not exact for a quartic: Simpson's error is T·h⁴/120 for t⁴.
        let h = T / N as f64;
        let error = integrate(|t| t.powi(4)) - T.powi(5) / 5.0;
        assert!((error - T * h.powi(4) / 120.0).abs() < 1e-12, "{error}");
    }

    #[test]
    fn defects_vanish_for_the_exact_cubic_solution_only() {
        let h = T / N as f64;
        let times = times();
        let exact: Vec<f64> = times.iter().map(|&t| cubic(t)).collect();
        assert!(max_defect(h, &exact, |_, j| rate(times[j])) < 1e-14);
        // t⁴ passes Simpson's defect but not the Hermite midpoint, off by h⁴/16.
        let quartic: Vec<f64> = times.iter().map(|&t| t.powi(4)).collect();
        let quartic_rate = |j: usize| 4.0 * times[j].powi(3);
        let worst = max_defect(h, &quartic, |_, j| quartic_rate(j));
        assert!((worst - h.powi(4) / 16.0).abs() < 1e-14, "{worst}");
        let simpson = simpson_defect(h);
        for k in 0..N {
            assert!(residual(&simpson, 2 * k, |j| quartic[j], quartic_rate).abs() < 1e-14);
        }
        // A wrong rate fails.
        assert!(max_defect(h, &exact, |_, j| rate(times[j]) + 0.1) > 0.09 * h);
    }

    #[test]
    fn the_defects_solved_for_the_midpoint_give_the_cubic_there() {
        let h = T / N as f64;
        let times = times();
        let value = |terms: &[Term], k: usize| {
            residual(terms, 2 * k, |j| cubic(times[j]), |j| rate(times[j]))
        };
        let state = solve_for(&midpoint_defect(h), Quantity::State, MIDPOINT);
        let slope = solve_for(&simpson_defect(h), Quantity::Rate, MIDPOINT);
        assert_eq!((state.len(), slope.len()), (4, 4));
        for k in 0..N {
            let m = times[2 * k + 1];
            assert!((value(&state, k) - cubic(m)).abs() < 1e-14);
            assert!((value(&slope, k) - rate(m)).abs() < 1e-13);
        }
    }

    #[test]
    fn defect_check_agrees_with_the_collocation_rows() {
        crate::ocp::transcription::tests::check_agrees_with_collocation(Scheme::HermiteSimpson);
    }
}
