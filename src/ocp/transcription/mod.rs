//! Transcription of the continuous problem onto the mesh: the collocation schemes
//! ([`trapezoidal`], [`hermite_simpson`], one [`Scheme`] to choose between them), the
//! nonlinear program of a [`crate::ocp::model::ContinuousModel`] ([`collocation`]), the
//! convex program of a linear muscle-redundancy problem ([`convex`]), and the conic-program
//! data both hand to the solver backends ([`program`]).
//!
//! A scheme is its grid, its quadrature weights and its defects. The defects are coefficient
//! tables ([`Term`]) over the points of one mesh interval, so that the nonlinear program emits
//! its Jacobian from them, the convex program builds its affine rows from them, and the
//! post-solve checks evaluate `f64` residuals from them ([`residual`]), all from the one
//! definition in the scheme's file.

pub mod collocation;
pub mod convex;
pub mod hermite_simpson;
pub mod parts;
pub mod program;
pub mod trapezoidal;

pub use crate::ocp::problem::Scheme;

/// What a defect term multiplies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// The state x.
    State,
    /// Its rate f = ẋ.
    Rate,
}

/// One term of a collocation defect, `coefficient · x(point)` or `coefficient · f(point)`; a
/// defect is the sum of its terms, zero when the dynamics are satisfied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    /// State or rate.
    pub quantity: Quantity,
    /// The point, counted from the interval's first point.
    pub point: usize,
    /// The coefficient.
    pub coefficient: f64,
}

impl Term {
    /// `coefficient · x(point)`.
    pub const fn state(point: usize, coefficient: f64) -> Self {
        Self {
            quantity: Quantity::State,
            point,
            coefficient,
        }
    }

    /// `coefficient · f(point)`.
    pub const fn rate(point: usize, coefficient: f64) -> Self {
        Self {
            quantity: Quantity::Rate,
            point,
            coefficient,
        }
    }
}

impl Scheme {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trapezoidal => "trapezoidal",
            Self::HermiteSimpson => "hermite-simpson",
        }
    }

    /// Collocation points per mesh interval after its first: interval k spans the points
    /// `stride·k ..= stride·(k + 1)`.
    pub fn stride(self) -> usize {
        match self {
            Self::Trapezoidal => trapezoidal::STRIDE,
            Self::HermiteSimpson => hermite_simpson::STRIDE,
        }
    }

    /// Number of defects per state and interval.
    pub fn defect_count(self) -> usize {
        match self {
            Self::Trapezoidal => trapezoidal::DEFECTS,
            Self::HermiteSimpson => hermite_simpson::DEFECTS,
        }
    }

    /// Number of collocation points for `intervals` mesh intervals.
    pub fn point_count(self, intervals: usize) -> usize {
        match self {
            Self::Trapezoidal => trapezoidal::point_count(intervals),
            Self::HermiteSimpson => hermite_simpson::point_count(intervals),
        }
    }

    /// Times of the collocation points on [start, start + duration] \[s\] (uniform).
    pub fn times(self, intervals: usize, start: f64, duration: f64) -> Vec<f64> {
        let count = self.point_count(intervals);
        let spacing = duration / (count - 1) as f64;
        (0..count).map(|j| start + j as f64 * spacing).collect()
    }

    /// Quadrature weight of each collocation point for `intervals` intervals of length `h`.
    pub fn quadrature_weights(self, intervals: usize, h: f64) -> Vec<f64> {
        match self {
            Self::Trapezoidal => trapezoidal::quadrature_weights(intervals, h),
            Self::HermiteSimpson => hermite_simpson::quadrature_weights(intervals, h),
        }
    }

    /// The defects of one interval of length `h`, in row order.
    pub fn defects(self, h: f64) -> Vec<Vec<Term>> {
        match self {
            Self::Trapezoidal => trapezoidal::defects(h).iter().map(|d| d.to_vec()).collect(),
            Self::HermiteSimpson => hermite_simpson::defects(h)
                .iter()
                .map(|d| d.to_vec())
                .collect(),
        }
    }

    /// The interpolation rows of the controls tied to their neighbours within an interval, as
    /// (point, coefficient): `Σ coefficient·u(point) = 0` (none for trapezoidal).
    pub fn control_interpolation(self) -> &'static [(usize, f64)] {
        match self {
            Self::Trapezoidal => &[],
            Self::HermiteSimpson => &hermite_simpson::CONTROL_INTERPOLATION,
        }
    }

    /// The largest |defect| of the state series `x` (one value per point) whose rate at point
    /// j, as interval k sees it, is `rate(k, j)`.
    pub fn max_defect(self, h: f64, x: &[f64], rate: impl Fn(usize, usize) -> f64) -> f64 {
        match self {
            Self::Trapezoidal => trapezoidal::max_defect(h, x, rate),
            Self::HermiteSimpson => hermite_simpson::max_defect(h, x, rate),
        }
    }
}

/// The value of `defect` on the interval starting at point `first`, with states `x(j)` and
/// rates `f(j)`: the terms summed from zero in their order (as the nonlinear program's rows
/// are accumulated).
pub fn residual(
    defect: &[Term],
    first: usize,
    x: impl Fn(usize) -> f64,
    f: impl Fn(usize) -> f64,
) -> f64 {
    defect.iter().fold(0.0, |sum, term| {
        let value = match term.quantity {
            Quantity::State => x(first + term.point),
            Quantity::Rate => f(first + term.point),
        };
        sum + term.coefficient * value
    })
}

/// `defect` solved for its term in (`quantity`, `point`): the other terms, each divided by
/// minus the pivot's coefficient, whose sum is the pivot's value that zeroes the defect (an
/// empty list if the defect has no such term).
pub fn solve_for(defect: &[Term], quantity: Quantity, point: usize) -> Vec<Term> {
    let is_pivot = |t: &Term| t.quantity == quantity && t.point == point;
    let Some(pivot) = defect.iter().find(|t| is_pivot(t)) else {
        return Vec::new();
    };
    defect
        .iter()
        .filter(|t| !is_pivot(t))
        .map(|t| Term {
            coefficient: -t.coefficient / pivot.coefficient,
            ..*t
        })
        .collect()
}

/// Composite quadrature: the per-interval weights `interval` summed onto `intervals`
/// intervals of `stride` points each.
fn composite_weights(intervals: usize, stride: usize, interval: &[f64]) -> Vec<f64> {
    let mut weights = vec![0.0; stride * intervals + 1];
    for k in 0..intervals {
        for (i, w) in interval.iter().enumerate() {
            weights[stride * k + i] += w;
        }
    }
    weights
}

/// The largest |defect| over all intervals of a series `x` (see [`Scheme::max_defect`]).
fn largest_defect<const N: usize>(
    defects: &[[Term; N]],
    stride: usize,
    x: &[f64],
    rate: impl Fn(usize, usize) -> f64,
) -> f64 {
    let intervals = x.len().saturating_sub(1) / stride;
    let mut worst: f64 = 0.0;
    for k in 0..intervals {
        for defect in defects {
            let value = residual(defect, stride * k, |j| x[j], |j| rate(k, j));
            worst = worst.max(value.abs());
        }
    }
    worst
}

#[cfg(test)]
pub(crate) mod tests {
    //! Shared checks of the schemes against the nonlinear program.

    use super::Scheme;
    use crate::error::Result;
    use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
    use crate::ocp::transcription::collocation::{ConstraintValues, RowKind, Transcription};

    /// ẋ = t² − x·u, one state and one (interpolated) control, no path constraints.
    struct Decay;

    impl ContinuousModel for Decay {
        fn state_names(&self) -> Vec<String> {
            vec!["x".into()]
        }
        fn control_names(&self) -> Vec<String> {
            vec!["u".into()]
        }
        fn path_count(&self) -> usize {
            0
        }
        fn state_info(&self) -> Vec<VariableInfo> {
            vec![VariableInfo::bounded(-10.0, 10.0)]
        }
        fn control_info(&self) -> Vec<VariableInfo> {
            vec![VariableInfo::bounded(-10.0, 10.0)]
        }
        fn control_weights(&self) -> Vec<f64> {
            vec![1.0]
        }
        fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
            vec![
                JacobianEntry { row: 0, column: 0 },
                JacobianEntry { row: 0, column: 1 },
            ]
        }
        fn evaluate(&self, t: f64, x: &[f64], u: &[f64], out: &mut PointEvaluation) -> Result<()> {
            out.dynamics[0] = t * t - x[0] * u[0];
            out.jacobian[0] = -u[0];
            out.jacobian[1] = -x[0];
            Ok(())
        }
    }

    /// The defect check of `scheme` on an arbitrary iterate equals, bit for bit, the largest
    /// defect row that the nonlinear program evaluates there, and is not zero.
    pub(crate) fn check_agrees_with_collocation(scheme: Scheme) {
        let model = Decay;
        let t = Transcription::new(&model, scheme, 7, 1.3).unwrap();
        let z: Vec<f64> = (0..t.variable_count())
            .map(|i| (0.37 * i as f64).sin())
            .collect();
        let mut points = vec![PointEvaluation::for_model(&model); t.point_count()];
        t.evaluate_points(&z, None, &mut points).unwrap();
        let mut values = ConstraintValues {
            values: vec![0.0; t.constraint_count()],
            jacobian: vec![0.0; t.jacobian_pattern().len()],
        };
        t.constraints(&z, &points, &mut values);
        let rows = (0..t.constraint_count())
            .filter(|&r| t.row_kind(r) == RowKind::Defect(0))
            .map(|r| values.values[r].abs())
            .fold(0.0, f64::max);
        let x: Vec<f64> = (0..t.point_count())
            .map(|j| z[t.state_index(j, 0)])
            .collect();
        let check = scheme.max_defect(t.interval(), &x, |_, j| points[j].dynamics[0]);
        assert!(check > 1e-3, "{check}");
        assert_eq!(check, rows);
    }
}
