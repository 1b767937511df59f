//! Second-order information for the SCP subproblems: the Hessian of the constraint part of the
//! Lagrangian, `Σ_r y_r·∇²c_r(z)`, which is block diagonal by collocation point because every
//! constraint depends nonlinearly only on the model functions at single points.
//!
//! For point j it is `∇²_w [Σ_s μ_{j,s}·f_s(w) + Σ_p ν_{j,p}·g_p(w)]`, w = (x_j, u_j), with μ, ν
//! the multipliers gathered from every row in which f_s(w_j) or g_p(w_j) appears. A model that
//! has it in closed form gives it ([`crate::ocp::model::ContinuousModel::lagrangian_hessian`]);
//! otherwise it is differentiated as follows. Each block is
//! sparse, on the pattern the model declares
//! ([`crate::ocp::model::ContinuousModel::hessian_pattern`]): in a
//! muscle model a muscle's nonlinearity couples only its own variables (and, in a predictive
//! model, the skeleton's q and q̇). It is the central finite difference of the *exact*
//! gradient `Σ μ∇f + Σ ν∇g` with the columns coloured as Curtis, Powell & Reid (1974) colour
//! a sparse Jacobian: columns that share no row of the pattern are perturbed together, one
//! model evaluation pair per colour instead of per variable, and every change of the gradient
//! is attributed to the one column of its colour the pattern allows in that row. The block is
//! then symmetrised and, for the convex subproblems, made positive semidefinite by clipping the
//! negative eigenvalues (faer's self-adjoint eigendecomposition) of each connected component
//! of the pattern separately — the components are independent diagonal blocks of the matrix
//! after a permutation, so this is the same projection as on the whole block.
//!
//! Curtis, A. R., Powell, M. J. D. & Reid, J. K. (1974). On the estimation of sparse Jacobian
//! matrices. IMA Journal of Applied Mathematics 13(1), 117–119.

use faer::{Mat, Side};

use crate::error::{Error, Result};
use crate::numerics::components::connected_components;
use crate::ocp::model::PointEvaluation;
use crate::ocp::transcription::collocation::Transcription;

/// Lagrangian Hessian blocks, one per point, in the scaled variables ζ = z/σ, on one sparse
/// pattern shared by every point: the upper triangle of the model's pattern closed within each
/// connected component (so that a convexified component, dense in general, fits it).
#[derive(Debug, Clone, PartialEq)]
pub struct HessianBlocks {
    /// Variables per point.
    width: usize,
    /// The stored pairs (a, b), a ≤ b, in CSC order of the upper triangle (by b, then a).
    pattern: Vec<(usize, usize)>,
    /// `index[a·width + b]`: the position of (min, max) in `pattern`, or `usize::MAX`.
    index: Vec<usize>,
    /// The model's own pattern, both triangles: `rows[k]` lists the rows a with a possible
    /// nonzero H_ak (the diagonal included for every column with any).
    rows: Vec<Vec<usize>>,
    /// The colour groups of columns for the finite differences (Curtis, Powell & Reid 1974).
    groups: Vec<Vec<usize>>,
    /// The connected components of the pattern (sorted columns each).
    components: Vec<Vec<usize>>,
    /// One value per pair of `pattern`, per point.
    pub values: Vec<Vec<f64>>,
}

impl HessianBlocks {
    /// All-zero blocks for `points` points of `width` variables on the model pattern `pairs`
    /// ((a, b) with a ≤ b < width, in any order, repeats allowed).
    pub fn with_pattern(width: usize, pairs: &[(usize, usize)], points: usize) -> Self {
        let mut rows = vec![Vec::new(); width];
        for &(a, b) in pairs {
            rows[a].extend([a, b]);
            rows[b].extend([a, b]);
        }
        for r in &mut rows {
            r.sort_unstable();
            r.dedup();
        }
        // Connected components of the pairs, without the variables no pair names.
        let components: Vec<Vec<usize>> = connected_components(width, pairs.iter().copied())
            .into_iter()
            .filter(|c| !rows[c[0]].is_empty())
            .collect();
        let mut pattern: Vec<(usize, usize)> = components
            .iter()
            .flat_map(|c| {
                c.iter()
                    .enumerate()
                    .flat_map(move |(i, &b)| c[..=i].iter().map(move |&a| (a, b)))
            })
            .collect();
        pattern.sort_unstable_by_key(|&(a, b)| (b, a));
        let mut index = vec![usize::MAX; width * width];
        for (e, &(a, b)) in pattern.iter().enumerate() {
            index[a * width + b] = e;
            index[b * width + a] = e;
        }
        // Greedy colouring: a column joins the first colour none of whose columns shares a
        // row of the pattern with it; columns without curvature are never perturbed.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut taken: Vec<Vec<bool>> = Vec::new();
        for (k, column_rows) in rows.iter().enumerate() {
            if column_rows.is_empty() {
                continue;
            }
            let colour = taken
                .iter()
                .position(|t| column_rows.iter().all(|&a| !t[a]))
                .unwrap_or_else(|| {
                    groups.push(Vec::new());
                    taken.push(vec![false; width]);
                    groups.len() - 1
                });
            groups[colour].push(k);
            for &a in column_rows {
                taken[colour][a] = true;
            }
        }
        let values = vec![vec![0.0; pattern.len()]; points];
        Self {
            width,
            pattern,
            index,
            rows,
            groups,
            components,
            values,
        }
    }

    /// All-zero blocks on the model pattern of `t`.
    pub fn new(t: &Transcription) -> Self {
        Self::with_pattern(t.point_width(), &t.model.hessian_pattern(), t.point_count())
    }

    /// Blocks with no entries (no curvature) for `points` points of `width` variables.
    pub fn empty(width: usize, points: usize) -> Self {
        Self::with_pattern(width, &[], points)
    }

    /// Variables per point.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The stored pairs (a, b), a ≤ b, of every point's block, in CSC order of the upper
    /// triangle; [`HessianBlocks::values`] follow it.
    pub fn pattern(&self) -> &[(usize, usize)] {
        &self.pattern
    }

    /// The position of the pair (a, b) (either order) in [`HessianBlocks::pattern`].
    pub fn position(&self, a: usize, b: usize) -> Option<usize> {
        let e = self.index[a * self.width + b];
        (e != usize::MAX).then_some(e)
    }

    /// The number of model evaluation pairs one point's finite differences take.
    #[cfg(test)]
    pub fn colours(&self) -> usize {
        self.groups.len()
    }

    /// H_ab of point j (zero outside the pattern).
    #[cfg(test)]
    pub fn get(&self, j: usize, a: usize, b: usize) -> f64 {
        self.position(a, b).map_or(0.0, |e| self.values[j][e])
    }

    /// ½ dᵀHd for a step d in scaled variables.
    pub fn quadratic_form(&self, d: &[f64]) -> f64 {
        let w = self.width;
        let mut total = 0.0;
        for (j, values) in self.values.iter().enumerate() {
            let dj = &d[j * w..(j + 1) * w];
            for (&(a, b), &v) in self.pattern.iter().zip(values) {
                let product = dj[a] * v * dj[b];
                total += if a == b { product } else { 2.0 * product };
            }
        }
        0.5 * total
    }

    /// H·v for scaled variables.
    pub fn multiply(&self, v: &[f64]) -> Vec<f64> {
        let w = self.width;
        let mut out = vec![0.0; v.len()];
        for (j, values) in self.values.iter().enumerate() {
            let (vj, oj) = (&v[j * w..(j + 1) * w], &mut out[j * w..(j + 1) * w]);
            for (&(a, b), &h) in self.pattern.iter().zip(values) {
                oj[a] += h * vj[b];
                if a != b {
                    oj[b] += h * vj[a];
                }
            }
        }
        out
    }
}

/// Computes the Lagrangian Hessian blocks at z for the row multipliers `multipliers` (already
/// multiplied by the row scales), into `out` (on its pattern, normally [`HessianBlocks::new`]):
/// convexified (negative eigenvalues clipped per connected component) for the convex
/// subproblems, or exact (only symmetrised) for Newton steps on the KKT system.
pub fn lagrangian_hessian(
    t: &Transcription,
    z: &[f64],
    variable_scale: &[f64],
    multipliers: &[f64],
    convexify: bool,
    out: &mut HessianBlocks,
) -> Result<()> {
    let width = t.point_width();
    let states = t.model.state_names().len();
    let paths = t.model.path_count();
    let pattern = t.model.jacobian_pattern();
    let points = t.point_count();
    // Gather μ_{j,s} and ν_{j,p}.
    let mut dynamics_weight = vec![vec![0.0; states]; points];
    for (row, point, state, coefficient) in t.dynamics_occurrences() {
        dynamics_weight[point][state] += multipliers[row] * coefficient;
    }
    let times = t.times();
    let mut evaluation = PointEvaluation::for_model(t.model);
    let mut w = vec![0.0; width];
    let mut gradient_plus = vec![0.0; width];
    let mut gradient_minus = vec![0.0; width];
    let gradient_at = |w: &[f64],
                       j: usize,
                       modes: &[bool],
                       gradient: &mut [f64],
                       evaluation: &mut PointEvaluation|
     -> Result<()> {
        t.model
            .evaluate_in_modes(times[j], &w[..states], &w[states..], modes, evaluation)?;
        gradient.fill(0.0);
        for (index, entry) in pattern.iter().enumerate() {
            let weight = if entry.row < states {
                dynamics_weight[j][entry.row]
            } else {
                multipliers[t.path_constraint_row(j, entry.row - states)]
            };
            gradient[entry.column] += weight * evaluation.jacobian[index];
        }
        Ok(())
    };
    let HessianBlocks {
        pattern: pairs,
        index,
        rows,
        groups,
        components,
        values,
        ..
    } = out;
    let mut symmetric = vec![0.0; pairs.len()];
    let closed_form = t.model.has_closed_form_hessian();
    let (mut path_weights, mut entries) = (Vec::new(), Vec::new());
    for j in 0..points {
        let has_weight = dynamics_weight[j].iter().any(|&m| m != 0.0)
            || (0..paths).any(|p| multipliers[t.path_constraint_row(j, p)] != 0.0);
        let block = &mut values[j];
        block.fill(0.0);
        if !has_weight {
            continue;
        }
        let sigma = &variable_scale[j * width..(j + 1) * width];
        w.copy_from_slice(&z[j * width..(j + 1) * width]);
        symmetric.fill(0.0);
        if closed_form {
            path_weights.clear();
            path_weights.extend((0..paths).map(|p| multipliers[t.path_constraint_row(j, p)]));
            entries.clear();
            t.model.lagrangian_hessian(
                times[j],
                &w[..states],
                &w[states..],
                &dynamics_weight[j],
                &path_weights,
                &mut entries,
            )?;
            for &(a, b, value) in &entries {
                let e = index[a * width + b];
                if e == usize::MAX {
                    return Err(Error::NoSolution(format!(
                        "the model's closed-form Hessian has an entry ({a}, {b}) outside its \
                         pattern"
                    )));
                }
                symmetric[e] += sigma[a] * value * sigma[b];
            }
        } else {
            // Differences are taken on the smooth piece the point is on.
            let modes = t.model.modes(&w[..states]);
            for group in groups.iter() {
                let original: Vec<f64> = group.iter().map(|&k| w[k]).collect();
                for (&k, &o) in group.iter().zip(&original) {
                    w[k] = o + 1e-6 * sigma[k];
                }
                gradient_at(&w, j, &modes, &mut gradient_plus, &mut evaluation)?;
                for (&k, &o) in group.iter().zip(&original) {
                    w[k] = o - 1e-6 * sigma[k];
                }
                gradient_at(&w, j, &modes, &mut gradient_minus, &mut evaluation)?;
                for (&k, &o) in group.iter().zip(&original) {
                    w[k] = o;
                }
                // Column k of H in ζ, σ_a·∂g_a/∂w_k·σ_k, on the rows the pattern gives k (no
                // other column of the group has them), symmetrised as it is stored.
                for &k in group {
                    let delta = 1e-6 * sigma[k];
                    for &a in &rows[k] {
                        let raw = sigma[a] * (gradient_plus[a] - gradient_minus[a]) / (2.0 * delta)
                            * sigma[k];
                        let e = index[a * width + k];
                        symmetric[e] += if a == k { raw } else { 0.5 * raw };
                    }
                }
            }
        }
        if !convexify {
            block.copy_from_slice(&symmetric);
            continue;
        }
        for component in components.iter() {
            let n = component.len();
            let at = |a: usize, b: usize| symmetric[index[component[a] * width + component[b]]];
            if n == 1 {
                let v = at(0, 0);
                block[index[component[0] * width + component[0]]] =
                    if v > 0.0 && v.is_finite() { v } else { 0.0 };
                continue;
            }
            let matrix = Mat::<f64>::from_fn(n, n, at);
            let eigen = matrix
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| Error::NoSolution(format!("Hessian eigendecomposition: {e:?}")))?;
            let (vectors, eigenvalues) = (eigen.U(), eigen.S().column_vector());
            for e in 0..n {
                let lambda = eigenvalues[e];
                if !(lambda > 0.0 && lambda.is_finite()) {
                    continue;
                }
                for b in 0..n {
                    for a in 0..=b {
                        block[index[component[a] * width + component[b]]] +=
                            lambda * vectors[(a, e)] * vectors[(b, e)];
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::{ActivationDynamics, ActiveStateRelation, WintersStark};
    use crate::ocp::model::prescribed::PrescribedModel;
    use crate::ocp::model::ContinuousModel;
    use crate::ocp::transcription::collocation::Transcription;

    /// Every pair (a, b), a ≤ b: the dense Hessian of the default pattern.
    fn all_pairs(width: usize) -> Vec<(usize, usize)> {
        (0..width)
            .flat_map(|b| (0..=b).map(move |a| (a, b)))
            .collect()
    }

    /// The coloured finite differences on the model's pattern agree with the dense ones (one
    /// column at a time) to 1e-6 relative, and the dense ones vanish outside the pattern, on
    /// the six elastic-tendon muscles of `problems/elbow_compliant_tendon.toml` given the
    /// two-stage Winters–Stark activation of `problems/elbow_winters_stark_asymmetric.toml` with
    /// Lloyd & Besier's curvilinear active state (with De Groote's or the linear one the model
    /// has its Hessian in closed form), exactly and convexified.
    #[test]
    fn coloured_hessian_equals_the_dense_one_on_the_declared_pattern() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        let mut problem = crate::ocp::load(&dir.join("elbow_compliant_tendon.toml")).unwrap();
        let two_stage = crate::ocp::load(&dir.join("elbow_winters_stark_asymmetric.toml")).unwrap();
        let ActivationDynamics::WintersStark(ws) = two_stage.muscles[0].activation else {
            panic!("elbow_winters_stark_asymmetric.toml has Winters–Stark activation");
        };
        for muscle in &mut problem.muscles {
            muscle.activation = ActivationDynamics::WintersStark(WintersStark {
                active_state: ActiveStateRelation::Exponential { shape_factor: -2.0 },
                ..ws
            });
        }
        let model = PrescribedModel::new(&problem).unwrap();
        assert!(!model.has_closed_form_hessian());
        let duration = problem.final_time - problem.initial_time;
        let t = Transcription::new(&model, problem.scheme, problem.intervals, duration).unwrap();
        let (width, points) = (t.point_width(), t.point_count());
        // Off the midpoints of the bounds, so that no curvature vanishes by symmetry.
        let mut z = t.initial_guess(true);
        let (lower, upper) = t.variable_bounds();
        for (i, v) in z.iter_mut().enumerate() {
            let wiggle = 0.2 * ((i as f64) * 0.731).sin();
            *v = (*v * (1.0 + wiggle)).clamp(lower[i], upper[i]);
        }
        let scales: Vec<f64> = model
            .state_scales()
            .into_iter()
            .chain(model.control_scales())
            .collect();
        let variable_scale: Vec<f64> = (0..points).flat_map(|_| scales.clone()).collect();
        let multipliers: Vec<f64> = (0..t.constraint_count())
            .map(|r| ((r as f64) * 1.37).cos())
            .collect();
        let sparse_pattern = model.hessian_pattern();
        let mut sparse = HessianBlocks::new(&t);
        let mut dense = HessianBlocks::with_pattern(width, &all_pairs(width), points);
        assert!(sparse.pattern().len() < dense.pattern().len());
        // One perturbation pair per variable of a muscle (its two activation states, f̃_T, e,
        // ḟ_T), not per variable.
        assert_eq!(sparse.colours(), 5);
        assert_eq!(dense.colours(), width);
        for convexify in [false, true] {
            lagrangian_hessian(
                &t,
                &z,
                &variable_scale,
                &multipliers,
                convexify,
                &mut sparse,
            )
            .unwrap();
            lagrangian_hessian(&t, &z, &variable_scale, &multipliers, convexify, &mut dense)
                .unwrap();
            let mut compared = 0;
            for j in 0..points {
                let scale = dense.values[j]
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()))
                    .max(1e-12);
                for &(a, b) in dense.pattern() {
                    let (d, s) = (dense.get(j, a, b), sparse.get(j, a, b));
                    let declared = sparse_pattern.contains(&(a, b));
                    if declared {
                        assert!(
                            (d - s).abs() <= 1e-6 * scale.max(d.abs()),
                            "point {j}, H[{a}][{b}]: dense {d}, coloured {s} (convexify: {convexify})"
                        );
                        compared += usize::from(d != 0.0);
                    } else {
                        assert_eq!(s, 0.0);
                        assert!(
                            d.abs() <= 1e-7 * scale,
                            "point {j}, H[{a}][{b}] = {d} outside the declared pattern"
                        );
                    }
                }
            }
            // Not vacuous: the tendon equilibrium curves at least five pairs of each muscle's
            // (a, f̃_T, ḟ_T) at every point.
            assert!(compared >= 5 * problem.muscles.len() * points, "{compared}");
        }
    }

    /// The colouring groups columns that share no row, and the components are the muscles.
    #[test]
    fn colouring_and_components_of_two_independent_pairs() {
        // Columns 0–1 and 3–4 coupled, column 2 linear.
        let h = HessianBlocks::with_pattern(5, &[(0, 1), (3, 4), (0, 0), (4, 4)], 2);
        assert_eq!(h.groups, vec![vec![0, 3], vec![1, 4]]);
        assert_eq!(h.components, vec![vec![0, 1], vec![3, 4]]);
        assert_eq!(
            h.pattern(),
            &[(0, 0), (0, 1), (1, 1), (3, 3), (3, 4), (4, 4)]
        );
        assert_eq!(h.position(1, 0), Some(1));
        assert_eq!(h.position(2, 2), None);
        let mut h = h;
        h.values[1] = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let v = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 7.0, 1.0, 2.0];
        assert_eq!(
            h.multiply(&v),
            vec![0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 5.0, 0.0, 14.0, 17.0]
        );
        // ½(1 + 4 + 3) + ½(4 + 2·5·2 + 6·4) = 4 + 24.
        assert_eq!(h.quadratic_form(&v), 28.0);
    }
}
