//! One-dimensional minimisation without derivatives: Brent's method (Brent 1973, "Algorithms
//! for Minimization without Derivatives", ch. 5), golden-section search safeguarding
//! successive parabolic interpolation, on a closed interval.

use crate::error::Result;

/// The minimiser found by [`minimize_on_interval`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarMinimum {
    /// Where the least value was found.
    pub x: f64,
    /// The value there.
    pub value: f64,
    /// Function evaluations.
    pub evaluations: usize,
}

/// Minimises `f` on `[lower, upper]` to the absolute tolerance `tolerance` in x (plus a
/// relative √ε·|x|), with at most `max_evaluations` evaluations. An error of `f` stops the
/// search and is returned. The minimum may be at an end of the interval (within the tolerance).
pub fn minimize_on_interval(
    mut f: impl FnMut(f64) -> Result<f64>,
    lower: f64,
    upper: f64,
    tolerance: f64,
    max_evaluations: usize,
) -> Result<ScalarMinimum> {
    // (3 − √5)/2: the golden-section fraction.
    const GOLDEN: f64 = 0.381_966_011_250_105_1;
    let relative = f64::EPSILON.sqrt();
    let (mut a, mut b) = (lower, upper);
    let mut x = a + GOLDEN * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x)?;
    let (mut fw, mut fv) = (fx, fx);
    let mut evaluations = 1;
    let (mut d, mut e): (f64, f64) = (0.0, 0.0);
    while evaluations < max_evaluations {
        let middle = 0.5 * (a + b);
        let tol1 = relative * x.abs() + tolerance / 3.0;
        let tol2 = 2.0 * tol1;
        if (x - middle).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            // A parabola through (v, fv), (w, fw), (x, fx).
            let r = (x - w) * (fx - fv);
            let q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let previous = e;
            e = d;
            // Accept the parabolic step if it falls inside (a, b) and is less than half the
            // step before last.
            if p.abs() < (0.5 * q * previous).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if middle >= x { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= middle { a - x } else { b - x };
            d = GOLDEN * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = f(u)?;
        evaluations += 1;
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    Ok(ScalarMinimum {
        x,
        value: fx,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_interior_and_boundary_minima() {
        // (x − 0.7)² + 0.1·x⁴: f′ = 2(x − 0.7) + 0.4x³ = 0 at x* ≈ 0.621 (solved below).
        let f = |x: f64| (x - 0.7).powi(2) + 0.1 * x.powi(4);
        let found = minimize_on_interval(|x| Ok(f(x)), 0.0, 2.0, 1e-10, 100).unwrap();
        let derivative = 2.0 * (found.x - 0.7) + 0.4 * found.x.powi(3);
        assert!(derivative.abs() < 1e-7, "f'({}) = {derivative:e}", found.x);
        assert!(found.evaluations < 30, "{} evaluations", found.evaluations);
        // A decreasing function: the minimum is the upper end, to the tolerance.
        let found = minimize_on_interval(|x| Ok(-x), 0.0, 1.0, 1e-8, 100).unwrap();
        assert!((found.x - 1.0).abs() < 1e-7, "{}", found.x);
    }

    #[test]
    fn an_error_stops_the_search() {
        let result = minimize_on_interval(
            |_| Err(crate::error::Error::NoSolution("no".into())),
            0.0,
            1.0,
            1e-8,
            10,
        );
        assert!(result.is_err());
    }
}
