//! Safeguarded Newton iteration for scalar monotone equations (fibre-velocity and tendon-force
//! equilibria): Newton steps kept inside a bracket that bisection shrinks, so it always
//! converges when a sign change is bracketed.

/// Finds x with `f(x) = 0` for a function that is monotone on [`low`, `high`] and changes sign
/// there; `f_and_slope` returns (f, df/dx). Returns `None` if the bracket has no sign change or
/// the function is not finite.
pub fn solve_bracketed(
    mut f_and_slope: impl FnMut(f64) -> (f64, f64),
    mut low: f64,
    mut high: f64,
    tolerance: f64,
) -> Option<f64> {
    let (f_low, _) = f_and_slope(low);
    let (f_high, _) = f_and_slope(high);
    if !(f_low.is_finite() && f_high.is_finite()) || f_low * f_high > 0.0 {
        return None;
    }
    if f_low == 0.0 {
        return Some(low);
    }
    if f_high == 0.0 {
        return Some(high);
    }
    // Orient so that f(low) < 0 < f(high).
    if f_low > 0.0 {
        std::mem::swap(&mut low, &mut high);
    }
    let mut x = 0.5 * (low + high);
    for _ in 0..200 {
        let (fx, slope) = f_and_slope(x);
        if !fx.is_finite() {
            return None;
        }
        if fx == 0.0 {
            return Some(x);
        }
        if fx < 0.0 {
            low = x;
        } else {
            high = x;
        }
        let newton = x - fx / slope;
        let inside = (newton - low) * (newton - high) < 0.0;
        let next = if slope != 0.0 && slope.is_finite() && inside {
            newton
        } else {
            0.5 * (low + high)
        };
        if (next - x).abs() <= tolerance * (1.0 + x.abs()) || (high - low).abs() <= tolerance {
            return Some(next);
        }
        x = next;
    }
    Some(x)
}

/// Expands a bracket [x0 − step, x0 + step] geometrically until `f` changes sign over it (for
/// a monotone `f`), then solves with [`solve_bracketed`].
pub fn solve_monotone(
    mut f_and_slope: impl FnMut(f64) -> (f64, f64),
    x0: f64,
    step: f64,
    tolerance: f64,
) -> Option<f64> {
    let (mut low, mut high) = (x0 - step, x0 + step);
    let mut width = step;
    for _ in 0..60 {
        let (fl, _) = f_and_slope(low);
        let (fh, _) = f_and_slope(high);
        if fl.is_finite() && fh.is_finite() && fl * fh <= 0.0 {
            return solve_bracketed(f_and_slope, low, high, tolerance);
        }
        width *= 2.0;
        low = x0 - width;
        high = x0 + width;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_cube_root_of_two() {
        let x = solve_monotone(|x| (x * x * x - 2.0, 3.0 * x * x), 0.0, 0.5, 1e-15).unwrap();
        assert!((x - 2f64.cbrt()).abs() < 1e-14, "{x}");
    }

    #[test]
    fn reports_missing_sign_change() {
        assert!(solve_bracketed(|x| (x * x + 1.0, 2.0 * x), -1.0, 1.0, 1e-12).is_none());
    }
}
