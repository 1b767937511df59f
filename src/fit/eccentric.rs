//! Fit of the eccentric (lengthening) branch of [`EccentricBranch`] to lengthening points, with
//! the isometric force F0 known (from the concentric fit or measured).
//!
//! In the data's units, with v < 0 for lengthening, the branch is
//! `F = F0·[P − (P − 1)/(1 − k·v/(P − 1))]`, where `k = s/v0` is the slope `−(dF/dv)/F0` at
//! v = 0 and `s = slope_factor·(1 + c)` (van Soest & Bobbert 1993; Haeufle et al. 2014). The
//! constants are fitted as ln(P − 1) and ln k so that P > 1 and k > 0.

use serde::Serialize;

use crate::error::{require_positive, Error, Result};
use crate::muscle::{EccentricBranch, HillConstants};

use super::linalg::inverse_spd;
use super::lm::{self, LeastSquaresProblem, NormalEquations, Termination};
use super::{stats, Estimate};
use crate::numerics::dense::Vec3;

/// The fitted eccentric branch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EccentricFit {
    /// Number of lengthening points.
    pub n: usize,
    /// The isometric force used.
    pub f0: f64,
    /// Force plateau P in units of F0.
    pub plateau: Estimate,
    /// Slope k = −(dF/dv)/F0 at v = 0 (1/velocity units).
    pub slope: Estimate,
    /// The branch as musco's curves use it, when the concentric constants are known
    /// (`slope_factor = k·v0/(1 + c)`).
    pub branch: Option<EccentricBranch>,
    /// sqrt(Σr²/n) in force units.
    pub rmse: f64,
    /// Iterations of Levenberg–Marquardt.
    pub iterations: u64,
    /// Why the iteration stopped.
    pub termination: Termination,
}

struct EccentricProblem<'a> {
    velocity: &'a [f64],
    force: &'a [f64],
    f0: f64,
}

/// Residual F_model − F and its gradient with respect to (P − 1, k).
fn residual(f0: f64, excess: f64, k: f64, v: f64, force: f64) -> (f64, [f64; 2]) {
    let d = 1.0 - k * v / excess;
    let g = 1.0 + excess - excess / d;
    let dg_dexcess = (d - 1.0) * (d - 1.0) / (d * d);
    let dg_dk = -v / (d * d);
    (f0 * g - force, [f0 * dg_dexcess, f0 * dg_dk])
}

impl LeastSquaresProblem for EccentricProblem<'_> {
    fn normal_equations(&self, theta: &Vec3, _second_order: bool) -> Option<NormalEquations> {
        let (excess, k) = (theta[0].exp(), theta[1].exp());
        let mut eq = NormalEquations {
            half_ssr: 0.0,
            half_ssr_rounding: 0.0,
            gradient: [0.0; 3],
            hessian: [[0.0; 3]; 3],
            second_order: [[0.0; 3]; 3],
        };
        for (&v, &f) in self.velocity.iter().zip(self.force) {
            let (r, g) = residual(self.f0, excess, k, v, f);
            let j = [g[0] * excess, g[1] * k];
            eq.half_ssr += 0.5 * r * r;
            eq.half_ssr_rounding += r.abs() * f64::EPSILON * (f.abs() + r.abs());
            for a in 0..2 {
                eq.gradient[a] += j[a] * r;
                for b in 0..2 {
                    eq.hessian[a][b] += j[a] * j[b];
                }
            }
        }
        eq.half_ssr.is_finite().then_some(eq)
    }
}

/// Fits plateau and slope to lengthening points (`velocity` < 0) with isometric force `f0`;
/// `concentric` (when known) turns the slope into the branch's `slope_factor`.
pub fn fit_eccentric(
    velocity: &[f64],
    force: &[f64],
    f0: f64,
    concentric: Option<&HillConstants>,
) -> Result<EccentricFit> {
    require_positive("f0", f0)?;
    let n = velocity.len();
    if n < 3 {
        return Err(Error::invalid(
            "eccentric points",
            format!("{n} lengthening points; at least 3 are needed for plateau and slope"),
        ));
    }
    if let Some((v, f)) = velocity
        .iter()
        .zip(force)
        .find(|(v, f)| !(v.is_finite() && f.is_finite() && **v < 0.0))
    {
        return Err(Error::invalid(
            "eccentric points",
            format!("point (v = {v}, F = {f}) is not a finite lengthening point (v < 0)"),
        ));
    }
    let f_max = force.iter().copied().fold(f64::MIN, f64::max);
    let excess0 = (f_max / f0 * 1.05 - 1.0).max(0.05);
    // Initial slope from the slowest lengthening point: F/F0 ≈ 1 − k·v.
    let slowest = (0..n)
        .min_by(|&i, &j| velocity[i].abs().total_cmp(&velocity[j].abs()))
        .unwrap_or(0);
    let k0 = ((force[slowest] / f0 - 1.0) / -velocity[slowest]).max(excess0 / -velocity[slowest]);
    let problem = EccentricProblem {
        velocity,
        force,
        f0,
    };
    let settings = lm::Settings {
        max_iterations: 500,
        gradient_tolerance: 1e-13,
        step_tolerance: 1e-15,
    };
    let start = [excess0.ln(), k0.ln(), 0.0];
    let at_start = problem.normal_equations(&start, false).ok_or_else(|| {
        Error::NoSolution("eccentric fit: the starting point is not finite".into())
    })?;
    let outcome = lm::minimise(problem, start, at_start, [true, true, false], settings)
        .map_err(|reason| Error::NoSolution(format!("eccentric fit failed: {reason}")))?;
    let (excess, k) = (outcome.theta[0].exp(), outcome.theta[1].exp());
    let mut normal = [[0.0; 3]; 3];
    let mut ssr = 0.0;
    for (&v, &f) in velocity.iter().zip(force) {
        let (r, g) = residual(f0, excess, k, v, f);
        for a in 0..2 {
            for b in 0..2 {
                normal[a][b] += g[a] * g[b];
            }
        }
        ssr += r * r;
    }
    let dof = n - 2;
    let t95 = stats::student_t_975(dof);
    let s2 = if dof > 0 { ssr / dof as f64 } else { f64::NAN };
    let inverse = inverse_spd(&normal, [true, true, false]).unwrap_or([[f64::NAN; 3]; 3]);
    let estimate = |value: f64, variance: f64| {
        let se = (s2 * variance).sqrt();
        Estimate {
            value,
            standard_error: se,
            ci95: [value - t95 * se, value + t95 * se],
        }
    };
    Ok(EccentricFit {
        n,
        f0,
        plateau: estimate(1.0 + excess, inverse[0][0]),
        slope: estimate(k, inverse[1][1]),
        branch: concentric.map(|hill| {
            let shape = hill.shape();
            EccentricBranch {
                plateau: 1.0 + excess,
                slope_factor: k * shape.v0 / (1.0 + shape.c),
            }
        }),
        rmse: (ssr / n as f64).sqrt(),
        iterations: outcome.iterations,
        termination: outcome.termination,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::HillForceVelocity;

    #[test]
    fn recovers_a_noise_free_branch_and_its_slope_factor() {
        let hill = HillConstants::new(0.25, 2.5, 1.0).unwrap();
        let shape = hill.shape();
        let curve = HillForceVelocity {
            shape_factor: shape.c,
            eccentric: EccentricBranch {
                plateau: 1.6,
                slope_factor: 2.0,
            },
        };
        let velocity: Vec<f64> = (1..=10).map(|i| -0.4 * i as f64).collect();
        let force: Vec<f64> = velocity
            .iter()
            .map(|&v| curve.value(v / shape.v0))
            .collect();
        let fit = fit_eccentric(&velocity, &force, 1.0, Some(&hill)).unwrap();
        let branch = fit.branch.unwrap();
        assert!((branch.plateau - 1.6).abs() < 1e-10, "{branch:?}");
        assert!((branch.slope_factor - 2.0).abs() < 1e-9, "{branch:?}");
    }

    #[test]
    fn residual_gradient_matches_finite_differences() {
        let (f0, excess, k, v, f) = (2.0, 0.5, 0.8, -0.7, 2.6);
        let (_, g) = residual(f0, excess, k, v, f);
        let h = 1e-6;
        let fd_e =
            (residual(f0, excess + h, k, v, f).0 - residual(f0, excess - h, k, v, f).0) / (2.0 * h);
        let fd_k =
            (residual(f0, excess, k + h, v, f).0 - residual(f0, excess, k - h, v, f).0) / (2.0 * h);
        assert!((fd_e - g[0]).abs() < 1e-8 && (fd_k - g[1]).abs() < 1e-8);
    }
}
