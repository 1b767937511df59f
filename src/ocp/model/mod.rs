//! The continuous-time optimal control problem that the sequential convex programming solver
//! transcribes: states x, controls u, explicit dynamics ẋ = f(t, x, u), path equalities
//! g(t, x, u) = 0 at every collocation point, bounds, fixed initial and final values, and the
//! effort objective ∫ Σ_j w_j u_j² dt.
//!
//! A model reports its functions together with their exact Jacobians on a fixed sparsity
//! pattern, so that the collocation Jacobian has a pattern that does not change between
//! iterations.

use crate::error::Result;

/// One nonzero of the per-point Jacobian of `[f; g]` with respect to `[x; u]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JacobianEntry {
    /// Row: `0..states` are the dynamics f, `states..` the path constraints g.
    pub row: usize,
    /// Column: `0..states` are the states x, `states..` the controls u.
    pub column: usize,
}

/// What a model reports at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointEvaluation {
    /// f(t, x, u), one per state.
    pub dynamics: Vec<f64>,
    /// g(t, x, u), one per path constraint.
    pub path: Vec<f64>,
    /// Jacobian values in the order of [`ContinuousModel::jacobian_pattern`].
    pub jacobian: Vec<f64>,
}

/// Simple bounds and boundary values of one state or control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariableInfo {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Fixed value at t = 0, if any.
    pub initial: Option<f64>,
    /// Fixed value at t = T, if any.
    pub final_value: Option<f64>,
}

impl VariableInfo {
    /// Bounds without boundary values.
    pub fn bounded(lower: f64, upper: f64) -> Self {
        Self {
            lower,
            upper,
            initial: None,
            final_value: None,
        }
    }
}

/// A continuous-time model with exact derivatives (`Sync`: the transcription evaluates its
/// points side by side).
pub trait ContinuousModel: Sync {
    /// Names of the states (output column labels).
    fn state_names(&self) -> Vec<String>;
    /// Names of the controls.
    fn control_names(&self) -> Vec<String>;
    /// Number of path equalities g = 0.
    fn path_count(&self) -> usize;
    /// Bounds and boundary values of each state.
    fn state_info(&self) -> Vec<VariableInfo>;
    /// Bounds of each control.
    fn control_info(&self) -> Vec<VariableInfo>;
    /// Effort weight w_j of each control in ∫ Σ w_j u_j² dt.
    fn control_weights(&self) -> Vec<f64>;
    /// Whether each control is a control proper, whose Hermite–Simpson midpoint value is tied to
    /// the mean of its neighbours (Moco's default), or an auxiliary variable such as a
    /// tendon-force derivative, which is free at midpoints (as Moco's derivative variables are).
    fn interpolated_controls(&self) -> Vec<bool> {
        vec![true; self.control_names().len()]
    }
    /// The structurally nonzero entries of ∂[f; g]/∂[x; u].
    fn jacobian_pattern(&self) -> Vec<JacobianEntry>;
    /// The structurally possible nonzeros (a, b), a ≤ b, of the per-point Hessian of the
    /// constraint Lagrangian `Σ_s μ_s·∇²f_s + Σ_p ν_p·∇²g_p` in the point's variables `[x; u]`,
    /// for any multipliers μ, ν. The SCP backend differentiates only these entries (a coloured
    /// finite difference) and keeps only them in its subproblems' objective matrix. The
    /// default is every pair (a dense Hessian): always right, never cheap.
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        let width = self.state_names().len() + self.control_names().len();
        (0..width)
            .flat_map(|b| (0..=b).map(move |a| (a, b)))
            .collect()
    }
    /// Whether [`ContinuousModel::lagrangian_hessian`] gives the Hessian in closed form (the
    /// SCP backend otherwise differentiates the exact gradient, a coloured finite difference).
    fn has_closed_form_hessian(&self) -> bool {
        false
    }
    /// The exact Hessian of the constraint Lagrangian `Σ_s μ_s·f_s + Σ_p ν_p·g_p` at (t, x, u)
    /// in `[x; u]`, for the multipliers `dynamics_weights` (μ) and `path_weights` (ν): entries
    /// (a, b, value), a ≤ b, on [`ContinuousModel::hessian_pattern`], pushed onto `out`
    /// (repeated pairs add up). Only called where [`ContinuousModel::has_closed_form_hessian`].
    fn lagrangian_hessian(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _dynamics_weights: &[f64],
        _path_weights: &[f64],
        _out: &mut Vec<(usize, usize, f64)>,
    ) -> Result<()> {
        Err(crate::error::Error::NoSolution(
            "this model has no closed-form Hessian".into(),
        ))
    }
    /// Evaluates f, g and the Jacobian values at (t, x, u) into `out`.
    fn evaluate(&self, t: f64, x: &[f64], u: &[f64], out: &mut PointEvaluation) -> Result<()>;
    /// The switching functions of a piecewise-smooth model, one per entry of
    /// [`ContinuousModel::modes`]: each is linear in the point's variables, given as
    /// (column in [x; u], coefficient); the mode is `true` where the function is positive.
    fn switching_functions(&self) -> Vec<Vec<(usize, f64)>> {
        Vec::new()
    }
    /// The branches a piecewise-smooth model is on at x (e.g. the Winters–Stark activation
    /// switch); empty for smooth models.
    fn modes(&self, _x: &[f64]) -> Vec<bool> {
        Vec::new()
    }
    /// Like [`ContinuousModel::evaluate`] with the branches held at `modes`, so that finite
    /// differences of the Jacobian stay on one smooth piece.
    fn evaluate_in_modes(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        _modes: &[bool],
        out: &mut PointEvaluation,
    ) -> Result<()> {
        self.evaluate(t, x, u, out)
    }
    /// Typical magnitude of each state (scales trust regions and residuals).
    fn state_scales(&self) -> Vec<f64> {
        self.state_info()
            .iter()
            .map(|i| scale_of(i.lower, i.upper))
            .collect()
    }
    /// Typical magnitude of each control.
    fn control_scales(&self) -> Vec<f64> {
        self.control_info()
            .iter()
            .map(|i| scale_of(i.lower, i.upper))
            .collect()
    }
}

/// A magnitude for a variable with bounds [lower, upper].
fn scale_of(lower: f64, upper: f64) -> f64 {
    let span = upper - lower;
    if span.is_finite() && span > 0.0 {
        span
    } else {
        1.0
    }
}

impl PointEvaluation {
    /// Buffers for `model`.
    pub fn for_model(model: &dyn ContinuousModel) -> Self {
        Self {
            dynamics: vec![0.0; model.state_names().len()],
            path: vec![0.0; model.path_count()],
            jacobian: vec![0.0; model.jacobian_pattern().len()],
        }
    }
}

pub(crate) mod muscle_block;
pub mod predictive;
pub mod prescribed;

/// Asserts that `model`'s closed-form Lagrangian Hessian at (t, w = [x; u]) equals the central
/// difference of its exact gradient Σ μ_s∇f_s + Σ ν_p∇g_p on every pair of the point's
/// variables (so that no curvature is missing), for fixed multipliers μ, ν of both signs.
#[cfg(test)]
pub(crate) fn assert_hessian_matches_differences(
    model: &dyn ContinuousModel,
    t: f64,
    w: &[f64],
    label: &str,
) {
    assert!(model.has_closed_form_hessian(), "{label}");
    let nx = model.state_names().len();
    let width = w.len();
    let mu: Vec<f64> = (0..nx).map(|s| 0.3 - 0.1 * s as f64).collect();
    let nu: Vec<f64> = (0..model.path_count()).map(|p| 1.0 + p as f64).collect();
    let pattern = model.jacobian_pattern();
    let gradient = |w: &[f64]| {
        let mut out = PointEvaluation::for_model(model);
        model.evaluate(t, &w[..nx], &w[nx..], &mut out).unwrap();
        let mut g = vec![0.0; width];
        for (entry, value) in pattern.iter().zip(&out.jacobian) {
            let weight = if entry.row < nx {
                mu[entry.row]
            } else {
                nu[entry.row - nx]
            };
            g[entry.column] += weight * value;
        }
        g
    };
    let mut entries = Vec::new();
    model
        .lagrangian_hessian(t, &w[..nx], &w[nx..], &mu, &nu, &mut entries)
        .unwrap();
    let mut exact = vec![vec![0.0; width]; width];
    for (a, b, value) in entries {
        assert!(a <= b, "{label}: entry ({a}, {b}) below the diagonal");
        exact[a][b] += value;
    }
    let h = 1e-6;
    for b in 0..width {
        let (mut plus, mut minus) = (w.to_vec(), w.to_vec());
        plus[b] += h;
        minus[b] -= h;
        let (gp, gm) = (gradient(&plus), gradient(&minus));
        for a in 0..=b {
            let difference = (gp[a] - gm[a]) / (2.0 * h);
            assert!(
                (exact[a][b] - difference).abs() <= 1e-5 * (1.0 + difference.abs()),
                "{label}: H[{a}][{b}] = {} vs {difference}",
                exact[a][b]
            );
        }
    }
}
