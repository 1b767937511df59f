//! One-dimensional minimisation on a closed interval: without derivatives, Brent's method
//! (Brent 1973, "Algorithms for Minimization without Derivatives", ch. 5), golden-section
//! search safeguarding successive parabolic interpolation; with the slope, the secant method on
//! f′ = 0 safeguarded by bisection of the bracket the slopes' signs keep (Dekker 1969, as
//! Brent 1973 ch. 4 safeguards it for roots).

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

/// A value of the function minimised by [`minimize_with_slope`], and its slope if known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sloped {
    /// f(x).
    pub value: f64,
    /// f′(x), `None` when the evaluation could not give it.
    pub slope: Option<f64>,
}

/// Minimises a unimodal `f` on `[lower, upper]` from `start`, already evaluated as `first`,
/// with its slope: the secant method on f′ = 0, each step kept inside the bracket that the
/// slopes' signs leave (f′ > 0: the minimiser is to the left) and replaced by the bracket's
/// midpoint where it falls outside or is not shorter than half the step before last; far from
/// the minimiser, where the values still differ, the minimiser of the cubic through two values
/// and slopes replaces the secant step. It stops when a step, or the next one predicted, is
/// below the tolerance `tolerance` (plus a relative √ε·|x|), or the bracket is; a minimum at
/// an end of the interval is confirmed by the slope there. `None` when an
/// evaluation has no slope (the caller can search without slopes instead); an error of `f`
/// stops the search and is returned. `evaluations` counts the calls of `f`.
pub fn minimize_with_slope(
    mut f: impl FnMut(f64) -> Result<Sloped>,
    start: f64,
    first: Sloped,
    lower: f64,
    upper: f64,
    tolerance: f64,
    max_evaluations: usize,
) -> Result<Option<ScalarMinimum>> {
    let relative = f64::EPSILON.sqrt();
    let Some(slope) = first.slope else {
        return Ok(None);
    };
    let (mut lo, mut hi) = (lower, upper);
    let mut best = (start, first.value);
    // (x, f, f′) of the last two evaluations.
    let mut current = (start, first.value, slope);
    let mut previous: Option<(f64, f64, f64)> = None;
    let mut steps = [upper - lower; 2];
    let narrow = |lo: &mut f64, hi: &mut f64, x: f64, slope: f64| {
        if slope > 0.0 {
            *hi = hi.min(x);
        } else if slope < 0.0 {
            *lo = lo.max(x);
        } else {
            (*lo, *hi) = (x, x);
        }
    };
    narrow(&mut lo, &mut hi, start, slope);
    let mut evaluations = 0;
    while evaluations < max_evaluations {
        let (x, value, slope) = current;
        let tol = tolerance + relative * x.abs();
        if hi - lo <= 2.0 * tol {
            break;
        }
        // The minimiser of the cubic through the last two values and slopes (Nocedal &
        // Wright 2006, eq. 3.59) while their values differ by more than a solve's rounding,
        // the secant step on the slopes closer in; with equal slopes (f linear there) the end
        // of the interval the slope descends to.
        let cubic = previous
            .filter(|&(xp, fp, _)| xp != x && (fp - value).abs() > VALUE_RESOLUTION * value.abs())
            .and_then(|p| cubic_minimizer(p, current));
        let raw = match (cubic, previous) {
            (Some(c), _) => c,
            (None, Some((xp, _, sp))) if sp != slope && xp != x => {
                x - slope * (x - xp) / (slope - sp)
            }
            (None, Some(_)) if slope < 0.0 => upper,
            (None, Some(_)) => lower,
            (None, None) => 0.5 * (lo + hi),
        };
        // Converged: the interpolation puts the minimiser within the tolerance of x.
        if previous.is_some() && raw > lo && raw < hi && (raw - x).abs() < tol {
            break;
        }
        let mut next = if !(raw > lo && raw < hi) {
            // Beyond the bracket: an end of the interval, if the bracket reaches it (its own
            // slope then says whether it is the minimiser); otherwise bisect.
            if raw >= hi && hi == upper && x != upper {
                upper
            } else if raw <= lo && lo == lower && x != lower {
                lower
            } else {
                0.5 * (lo + hi)
            }
        } else if (raw - x).abs() < 0.5 * steps[0] {
            // Shorter than half the step before last (as in Brent's zeroin).
            raw
        } else {
            0.5 * (lo + hi)
        };
        // A step below the tolerance is lengthened to it, toward the bracket's far side, so
        // that the slope there confirms the minimiser within the tolerance.
        if (next - x).abs() < tol {
            next = if slope > 0.0 { x - tol } else { x + tol }.clamp(lower, upper);
        }
        let found = f(next)?;
        evaluations += 1;
        let Some(next_slope) = found.slope else {
            return Ok(None);
        };
        if found.value < best.1 {
            best = (next, found.value);
        }
        narrow(&mut lo, &mut hi, next, next_slope);
        let step = (next - x).abs();
        steps = [steps[1], step];
        previous = Some(current);
        current = (next, found.value, next_slope);
        let at_end = (next == upper && next_slope <= 0.0) || (next == lower && next_slope >= 0.0);
        if at_end || step <= tol {
            break;
        }
    }
    Ok(Some(ScalarMinimum {
        x: best.0,
        value: best.1,
        evaluations,
    }))
}

/// Values closer than this (relative) are not told apart by the cubic step: the solves
/// behind them are exact to about 1e-10.
const VALUE_RESOLUTION: f64 = 1e-8;

/// The minimiser of the cubic with values and slopes (x, f, f′) at two points (Nocedal &
/// Wright 2006, eq. 3.59), `None` where it has none.
fn cubic_minimizer(a: (f64, f64, f64), b: (f64, f64, f64)) -> Option<f64> {
    let ((x0, f0, g0), (x1, f1, g1)) = (a, b);
    let d1 = g0 + g1 - 3.0 * (f0 - f1) / (x0 - x1);
    let discriminant = d1 * d1 - g0 * g1;
    // Near zero (f linear between the points) the minimiser is rounding; NaN has none either.
    if discriminant.partial_cmp(&(1e-10 * d1 * d1)) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let d2 = (x1 - x0).signum() * discriminant.sqrt();
    let denominator = g1 - g0 + 2.0 * d2;
    let x = x1 - (x1 - x0) * (g1 + d2 - d1) / denominator;
    x.is_finite().then_some(x)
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

    fn sloped(f: impl Fn(f64) -> (f64, f64)) -> impl Fn(f64) -> Result<Sloped> {
        move |x| {
            let (value, slope) = f(x);
            Ok(Sloped {
                value,
                slope: Some(slope),
            })
        }
    }

    #[test]
    fn the_slope_search_finds_interior_and_boundary_minima_in_few_evaluations() {
        // (x − 0.7)² + 0.1·x⁴, f′ = 2(x − 0.7) + 0.4x³, from either side of x* ≈ 0.621.
        let quartic = |x: f64| {
            (
                (x - 0.7).powi(2) + 0.1 * x.powi(4),
                2.0 * (x - 0.7) + 0.4 * x.powi(3),
            )
        };
        for start in [0.05, 1.9] {
            let f = sloped(quartic);
            let first = f(start).unwrap();
            let found = minimize_with_slope(&f, start, first, 0.0, 2.0, 1e-10, 100)
                .unwrap()
                .unwrap();
            let derivative = quartic(found.x).1;
            assert!(derivative.abs() < 1e-8, "f'({}) = {derivative:e}", found.x);
            assert!(
                found.evaluations <= 10,
                "{} evaluations from {start}",
                found.evaluations
            );
        }
        // Monotone functions: the minimum is at the end the slope points to.
        for (slope, end) in [(-1.0, 1.0), (1.0, 0.0)] {
            let f = sloped(move |x: f64| (slope * x, slope));
            let found = minimize_with_slope(&f, 0.3, f(0.3).unwrap(), 0.0, 1.0, 1e-8, 100)
                .unwrap()
                .unwrap();
            assert_eq!(found.x, end);
            assert!(found.evaluations <= 2, "{}", found.evaluations);
        }
    }

    #[test]
    fn the_slope_search_gives_up_without_a_slope() {
        let first = Sloped {
            value: 0.0,
            slope: Some(1.0),
        };
        let none = |_| {
            Ok(Sloped {
                value: 0.0,
                slope: None,
            })
        };
        assert_eq!(
            minimize_with_slope(none, 0.5, first, 0.0, 1.0, 1e-8, 10).unwrap(),
            None
        );
    }
}
