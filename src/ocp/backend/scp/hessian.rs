//! Second-order information for the SCP subproblems: the Hessian of the constraint part of the
//! Lagrangian, `Σ_r y_r·∇²c_r(z)`, which is block diagonal by collocation point because every
//! constraint depends nonlinearly only on the model functions at single points.
//!
//! For point j it is `∇²_w [Σ_s μ_{j,s}·f_s(w) + Σ_p ν_{j,p}·g_p(w)]`, w = (x_j, u_j), with μ, ν
//! the multipliers gathered from every row in which f_s(w_j) or g_p(w_j) appears. Each block is
//! the central finite difference of the *exact* gradient `Σ μ∇f + Σ ν∇g` (one model evaluation
//! pair per variable of the point), symmetrised, and made positive semidefinite by clipping its
//! negative eigenvalues (faer's self-adjoint eigendecomposition), so that every subproblem stays
//! a convex QP.

use faer::{Mat, Side};

use crate::error::{Error, Result};
use crate::ocp::model::PointEvaluation;
use crate::ocp::transcription::collocation::Transcription;

/// Positive semidefinite Hessian blocks, one dense `width × width` block per point, in the
/// scaled variables ζ = z/σ (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct HessianBlocks {
    /// Variables per point.
    pub width: usize,
    /// One block per point.
    pub blocks: Vec<Vec<f64>>,
}

impl HessianBlocks {
    /// All-zero blocks.
    pub fn zeros(width: usize, points: usize) -> Self {
        Self {
            width,
            blocks: vec![vec![0.0; width * width]; points],
        }
    }

    /// ½ dᵀHd for a step d in scaled variables.
    pub fn quadratic_form(&self, d: &[f64]) -> f64 {
        let w = self.width;
        let mut total = 0.0;
        for (j, block) in self.blocks.iter().enumerate() {
            let dj = &d[j * w..(j + 1) * w];
            for a in 0..w {
                for b in 0..w {
                    total += dj[a] * block[a * w + b] * dj[b];
                }
            }
        }
        0.5 * total
    }

    /// H·v for scaled variables.
    pub fn multiply(&self, v: &[f64]) -> Vec<f64> {
        let w = self.width;
        let mut out = vec![0.0; v.len()];
        for (j, block) in self.blocks.iter().enumerate() {
            for a in 0..w {
                out[j * w + a] = (0..w).map(|b| block[a * w + b] * v[j * w + b]).sum();
            }
        }
        out
    }
}

/// Computes the Lagrangian Hessian blocks at z for the row multipliers `multipliers` (already
/// multiplied by the row scales), into `out`: convexified (negative eigenvalues clipped) for
/// the convex subproblems, or exact (only symmetrised) for Newton steps on the KKT system.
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
    for j in 0..points {
        let has_weight = dynamics_weight[j].iter().any(|&m| m != 0.0)
            || (0..paths).any(|p| multipliers[t.path_constraint_row(j, p)] != 0.0);
        let block = &mut out.blocks[j];
        block.fill(0.0);
        if !has_weight {
            continue;
        }
        w.copy_from_slice(&z[j * width..(j + 1) * width]);
        // Differences are taken on the smooth piece the point is on.
        let modes = t.model.modes(&w[..states]);
        let mut raw = vec![0.0; width * width];
        for k in 0..width {
            let sigma = variable_scale[j * width + k];
            let delta = 1e-6 * sigma;
            let original = w[k];
            w[k] = original + delta;
            gradient_at(&w, j, &modes, &mut gradient_plus, &mut evaluation)?;
            w[k] = original - delta;
            gradient_at(&w, j, &modes, &mut gradient_minus, &mut evaluation)?;
            w[k] = original;
            // Column k of H in ζ: σ_a·∂g_a/∂w_k·σ_k.
            for a in 0..width {
                let sigma_a = variable_scale[j * width + a];
                raw[a * width + k] =
                    sigma_a * (gradient_plus[a] - gradient_minus[a]) / (2.0 * delta) * sigma;
            }
        }
        if !convexify {
            for a in 0..width {
                for b in 0..width {
                    block[a * width + b] = 0.5 * (raw[a * width + b] + raw[b * width + a]);
                }
            }
            continue;
        }
        let symmetric = Mat::<f64>::from_fn(width, width, |a, b| {
            0.5 * (raw[a * width + b] + raw[b * width + a])
        });
        let eigen = symmetric
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::NoSolution(format!("Hessian eigendecomposition: {e:?}")))?;
        let (vectors, values) = (eigen.U(), eigen.S().column_vector());
        for e in 0..width {
            let lambda = values[e];
            if !(lambda > 0.0 && lambda.is_finite()) {
                continue;
            }
            for a in 0..width {
                for b in 0..width {
                    block[a * width + b] += lambda * vectors[(a, e)] * vectors[(b, e)];
                }
            }
        }
    }
    Ok(())
}
