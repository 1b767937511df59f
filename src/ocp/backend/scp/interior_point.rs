//! A primal-dual interior-point method for the transcribed nonlinear problem, in the manner of
//! IPOPT (Wächter & Biegler 2006): Newton steps on the perturbed KKT conditions of
//!
//! ```text
//! min ½ζᵀPζ − μ Σ ln(ζ − l) − μ Σ ln(u − ζ)   subject to   c̃(ζ) = 0
//! ```
//!
//! in the scaled variables ζ and rows of the SCP subproblems, with the exact constraint
//! Jacobian and the Lagrangian Hessian of [`super::hessian`] (not convexified: the inertia of
//! the KKT matrix is corrected instead, §3.1 of the paper), the barrier parameter μ chosen
//! every iteration by Mehrotra's probing with his corrector, safeguarded by a monotone mode
//! (Nocedal, Wächter & Waltz 2009), the fraction-to-the-boundary rule for
//! the primal and bound-dual steps (eq. 15), and a backtracking line search on the exact
//! ℓ1-penalty merit of the barrier problem (Nocedal & Wright 2006, "Numerical Optimization",
//! Algorithm 19.2, with the penalty of eq. 18.36) with second-order corrections of a refused
//! full step (Wächter & Biegler 2006, §2.4; [`line_search`](mod@line_search)), and at a
//! first-order point an active-set Newton step with μ = 0 ([`polish`](mod@polish)).
//!
//! Every iteration factorises one sparse symmetric KKT system ([`super::kkt`]) — where the
//! trust-region SCP needs an interior-point solve of a whole conic subproblem — and near the
//! solution the steps are Newton's, so the convergence is superlinear with the active bounds
//! found by the barrier itself. It applies to smooth models, and to a model with switching
//! dynamics (branches decided by the sign of a switching function) with every point held on
//! a branch (`Barrier::modes`); `super::solver` updates the branches between solves and leaves
//! a pattern that does not settle to the trust-region SCP.
//!
//! Wächter, A. & Biegler, L. T. (2006). On the implementation of an interior-point filter
//! line-search algorithm for large-scale nonlinear programming. Mathematical Programming
//! 106(1), 25–57.
//!
//! Nocedal, J., Wächter, A. & Waltz, R. A. (2009). Adaptive barrier update strategies for
//! nonlinear interior methods. SIAM Journal on Optimization 19(4), 1674–1693.
//!
//! Mehrotra, S. (1992). On the implementation of a primal-dual interior point method. SIAM
//! Journal on Optimization 2(4), 575–601.

use crate::error::Result;
use crate::ocp::backend::scp::hessian::{lagrangian_hessian, HessianBlocks};
use crate::ocp::backend::scp::kkt::{KktSystem, Workspace};
use crate::ocp::backend::scp::merit::{evaluate, Evaluated};
use crate::ocp::backend::scp::result::ScpResult;
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::model::PointEvaluation;
use crate::ocp::observer::{Event, IterationKind, Observer, ScpIteration};
use crate::ocp::problem::ScpSettings;
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::collocation::Transcription;

mod line_search;
mod polish;

use line_search::{dual_step_limit, line_search, Search};

/// κ_ε: the barrier problem counts as solved when its error is below κ_ε·μ.
const BARRIER_TOLERANCE_FACTOR: f64 = 10.0;
/// κ₁, κ₂: how far the initial point is pushed inside its bounds (IPOPT's `bound_push`,
/// `bound_frac`, 1e-2 there; the warm start keeps its activations near their bounds).
const BOUND_PUSH: f64 = 1e-5;
const BOUND_FRACTION: f64 = 1e-5;
/// κ_Σ: how far the bound multipliers may drift from the central path μ/slack.
const CENTRAL_PATH_SPREAD: f64 = 1e10;
/// ρ of the penalty update (Nocedal & Wright eq. 18.36).
const PENALTY_MARGIN: f64 = 0.1;
/// The smallest slack a step leaves, relative to 1 + |bound| (a few units of rounding).
const ROUNDING_SLACK: f64 = 8.0 * f64::EPSILON;
/// The smallest barrier parameter.
const SMALLEST_BARRIER: f64 = 1e-16;
/// Largest duality gap Σ slack·z at a solution, relative to the (scaled) objective.
const GAP_TOLERANCE: f64 = 1e-11;
/// Largest least-squares initial multiplier kept (IPOPT's `constr_mult_init_max`).
const MAX_INITIAL_MULTIPLIER: f64 = 1e3;
/// A step cut below this fraction of its longest raises the damping by the growth factor.
const DAMPING_TRIGGER: f64 = 0.1;
const DAMPING_GROWTH: f64 = 10.0;
/// A full step divides the damping by this, more slowly than a cut step raises it: dropping
/// straight back to the damping that failed would make every other step a cut one.
const DAMPING_DECAY: f64 = 4.0;
/// The first inertia correction δ_w, its growth, and where it gives up.
const FIRST_CORRECTION: f64 = 1e-4;
const CORRECTION_GROWTH: f64 = 8.0;
const FIRST_CORRECTION_GROWTH: f64 = 100.0;
const MAX_CORRECTION: f64 = 1e40;

/// One bound of a free variable (scaled), or none.
fn finite(bound: f64) -> Option<f64> {
    bound.is_finite().then_some(bound)
}

/// The problem in scaled form, its KKT system and scratch space.
struct Barrier<'t> {
    t: &'t Transcription<'t>,
    sub: Subproblem,
    kkt: KktSystem,
    hessian: HessianBlocks,
    points: Vec<PointEvaluation>,
    /// The free variables (distinct bounds).
    free: Vec<usize>,
    /// Scaled bounds of each free variable (±∞ where there is none).
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// P of ½ζᵀPζ = J/T (scaled), per variable.
    objective_diagonal: Vec<f64>,
    objective_scale: f64,
    /// Whether a factorisation has needed δ_c with no δ_w: the constraint Jacobian is rank
    /// deficient (e.g. periodic states with a redundant row), and every later factorisation
    /// starts with δ_c instead of first failing without it (IPOPT's degeneracy memory,
    /// Wächter & Biegler 2006, §3.1).
    degenerate_jacobian: bool,
    /// The branches every point's switching functions are held at (a piecewise-smooth model),
    /// or `None` for a smooth one.
    modes: Option<Vec<Vec<bool>>>,
}

/// An iterate of the primal-dual method.
struct Iterate {
    /// Scaled variables.
    zeta: Vec<f64>,
    /// The evaluation at σ∘ζ.
    at: Evaluated,
    /// Multipliers of the scaled rows (the sign of Clarabel's: Pζ + J̃ᵀy − z_l + z_u = 0).
    y: Vec<f64>,
    /// Multipliers of the lower and upper bounds, per free variable (0 without a bound).
    lower_duals: Vec<f64>,
    upper_duals: Vec<f64>,
}

/// Right-hand sides t of the linearised complementarity z·Δs + s·Δz = t − s·z, per free
/// variable and bound: μ on the central path, μ − Δs_aff·Δz_aff with Mehrotra's corrector.
struct Targets {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Targets {
    fn uniform(count: usize, mu: f64) -> Self {
        Self {
            lower: vec![mu; count],
            upper: vec![mu; count],
        }
    }
}

/// The search direction of one iteration.
struct Direction {
    /// Per free variable.
    zeta: Vec<f64>,
    y: Vec<f64>,
    lower_duals: Vec<f64>,
    upper_duals: Vec<f64>,
}

/// The optimality errors of an iterate at barrier μ.
struct Errors {
    /// Scaled stationarity ‖Pζ + J̃ᵀy − z_l + z_u‖∞ / (1 + ‖Pζ‖∞).
    stationarity: f64,
    /// ‖c̃‖∞.
    infeasibility: f64,
    /// max |slack·z − μ|.
    complementarity: f64,
    /// Σ slack·z: the objective's excess over the barrier-free optimum, to first order.
    gap: f64,
}

impl Errors {
    fn max(&self) -> f64 {
        self.stationarity
            .max(self.infeasibility)
            .max(self.complementarity)
    }
}

impl<'t> Barrier<'t> {
    fn new(t: &'t Transcription<'t>, workspace: &mut Workspace) -> Result<Self> {
        let objective_scale = 1.0 / t.duration;
        let sub = Subproblem::new(t, objective_scale, false)?;
        let hessian = HessianBlocks::new(t);
        let kkt = workspace.kkt(
            t.variable_count(),
            &sub.free,
            t.constraint_count(),
            t.jacobian_pattern(),
            &hessian,
        )?;
        let free = sub.free.clone();
        let lower = free.iter().map(|&i| sub.scaled_lower[i]).collect();
        let upper = free.iter().map(|&i| sub.scaled_upper[i]).collect();
        let objective_diagonal = sub
            .objective_diagonal
            .iter()
            .zip(&sub.variable_scale)
            .map(|(d, s)| d * s * s)
            .collect();
        let points = (0..t.point_count())
            .map(|_| PointEvaluation::for_model(t.model))
            .collect();
        Ok(Self {
            t,
            sub,
            kkt,
            hessian,
            points,
            free,
            lower,
            upper,
            objective_diagonal,
            objective_scale,
            degenerate_jacobian: false,
            modes: None,
        })
    }

    /// Evaluates the constraints at the scaled point ζ.
    fn evaluate(&mut self, zeta: &[f64]) -> Result<Evaluated> {
        let z = self.sub.physical(zeta);
        evaluate(
            self.t,
            &self.sub,
            z,
            self.modes.as_deref(),
            &mut self.points,
        )
    }

    /// The scaled Jacobian values at `at` (pattern order).
    fn jacobian(&self, at: &Evaluated) -> Vec<f64> {
        self.sub.scaled_jacobian(self.t, &at.constraints.jacobian)
    }

    /// J̃ᵀy per free variable.
    fn jacobian_transpose_times(&self, jacobian: &[f64], y: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.free.len()];
        for (&(row, column), &v) in self.t.jacobian_pattern().iter().zip(jacobian) {
            if let Some(k) = self.kkt.column(column) {
                out[k] += v * y[row];
            }
        }
        out
    }

    /// The slacks ζ − l and u − ζ of free variable k (∞ without the bound).
    fn slacks(&self, zeta: &[f64], k: usize) -> (f64, f64) {
        let z = zeta[self.free[k]];
        (z - self.lower[k], self.upper[k] - z)
    }

    /// The barrier objective ½ζᵀPζ − μ Σ ln(slacks); `None` outside the bounds.
    fn barrier_objective(&self, zeta: &[f64], at: &Evaluated, mu: f64) -> Option<f64> {
        let mut value = self.objective_scale * at.objective;
        for k in 0..self.free.len() {
            let (sl, su) = self.slacks(zeta, k);
            for s in [sl, su] {
                if s.is_finite() {
                    if s <= 0.0 {
                        return None;
                    }
                    value -= mu * s.ln();
                }
            }
        }
        Some(value)
    }

    /// The ℓ1 merit of the barrier problem with penalty ν.
    fn merit(&self, zeta: &[f64], at: &Evaluated, mu: f64, penalty: f64) -> Option<f64> {
        self.barrier_objective(zeta, at, mu)
            .map(|b| b + penalty * at.violation_l1)
    }

    /// The optimality errors of `it` at barrier μ (μ = 0: of the problem itself).
    fn errors(&self, it: &Iterate, jacobian: &[f64], mu: f64) -> Errors {
        let jty = self.jacobian_transpose_times(jacobian, &it.y);
        let mut worst = 0.0f64;
        let mut gradient_size = 0.0f64;
        let mut complementarity = 0.0f64;
        let mut gap = 0.0;
        for (k, &i) in self.free.iter().enumerate() {
            let g = self.objective_diagonal[i] * it.zeta[i];
            gradient_size = gradient_size.max(g.abs());
            let r = g + jty[k] - it.lower_duals[k] + it.upper_duals[k];
            worst = worst.max(r.abs());
            let (sl, su) = self.slacks(&it.zeta, k);
            if sl.is_finite() {
                complementarity = complementarity.max((sl * it.lower_duals[k] - mu).abs());
                gap += sl * it.lower_duals[k];
            }
            if su.is_finite() {
                complementarity = complementarity.max((su * it.upper_duals[k] - mu).abs());
                gap += su * it.upper_duals[k];
            }
        }
        Errors {
            stationarity: worst / (1.0 + gradient_size),
            infeasibility: it.at.violation_max,
            complementarity,
            gap,
        }
    }

    /// The initial iterate: `z0` pushed inside its bounds, the bound multipliers on the
    /// central path μ₀/slack, and least-squares constraint multipliers (IPOPT's §3.6).
    fn initial(&mut self, z0: &[f64], mu: f64) -> Result<Iterate> {
        let mut zeta = self.sub.scaled(z0);
        for (k, &i) in self.free.iter().enumerate() {
            let (lo, hi) = (self.lower[k], self.upper[k]);
            let range = hi - lo;
            let push = |bound: f64| {
                let p = BOUND_PUSH * bound.abs().max(1.0);
                if range.is_finite() {
                    p.min(BOUND_FRACTION * range)
                } else {
                    p
                }
            };
            if let Some(lo) = finite(lo) {
                zeta[i] = zeta[i].max(lo + push(lo));
            }
            if let Some(hi) = finite(hi) {
                zeta[i] = zeta[i].min(hi - push(hi));
            }
        }
        for &i in &self.sub.fixed {
            zeta[i] = self.sub.scaled_lower[i];
        }
        let at = self.evaluate(&zeta)?;
        let nf = self.free.len();
        let (mut lower_duals, mut upper_duals) = (vec![0.0; nf], vec![0.0; nf]);
        for k in 0..nf {
            let (sl, su) = self.slacks(&zeta, k);
            if sl.is_finite() {
                lower_duals[k] = mu / sl;
            }
            if su.is_finite() {
                upper_duals[k] = mu / su;
            }
        }
        let jacobian = self.jacobian(&at);
        let m = self.t.constraint_count();
        let ones = vec![1.0; nf];
        let mut y = vec![0.0; m];
        if self.kkt.factor(&ones, None, &jacobian, 0.0)? {
            let mut rhs = vec![0.0; nf + m];
            for (k, &i) in self.free.iter().enumerate() {
                rhs[k] = -(self.objective_diagonal[i] * zeta[i] - lower_duals[k] + upper_duals[k]);
            }
            self.kkt.solve(&mut rhs)?;
            let estimate = &rhs[nf..];
            if estimate.iter().all(|v| v.abs() <= MAX_INITIAL_MULTIPLIER) {
                y.copy_from_slice(estimate);
            }
        }
        Ok(Iterate {
            zeta,
            at,
            y,
            lower_duals,
            upper_duals,
        })
    }

    /// Σ = z_l/(ζ − l) + z_u/(u − ζ) per free variable.
    fn barrier_curvature(&self, it: &Iterate) -> Vec<f64> {
        (0..self.free.len())
            .map(|k| {
                let (sl, su) = self.slacks(&it.zeta, k);
                let mut s = 0.0;
                if sl.is_finite() {
                    s += it.lower_duals[k] / sl;
                }
                if su.is_finite() {
                    s += it.upper_duals[k] / su;
                }
                s
            })
            .collect()
    }

    /// Factorises the KKT matrix with the smallest inertia correction δ_w ≥ `damping` that
    /// gives the right inertia (IPOPT's Algorithm IC, with δ_c for a singular Jacobian); the
    /// correction used, or `None` when none up to [`MAX_CORRECTION`] does.
    fn factor(
        &mut self,
        jacobian: &[f64],
        sigma: &[f64],
        last_correction: f64,
        damping: f64,
        mu: f64,
    ) -> Result<Option<f64>> {
        let base: Vec<f64> = self
            .free
            .iter()
            .zip(sigma)
            .map(|(&i, s)| self.objective_diagonal[i] + s)
            .collect();
        let mut correction = damping;
        let degenerate_regularization = 1e-8 * mu.powf(0.25);
        let mut dual_regularization = if self.degenerate_jacobian {
            degenerate_regularization
        } else {
            0.0
        };
        loop {
            let diagonal: Vec<f64> = base.iter().map(|d| d + correction).collect();
            if self.kkt.factor(
                &diagonal,
                Some(&self.hessian),
                jacobian,
                dual_regularization,
            )? {
                return Ok(Some(correction));
            }
            // A wrong inertia with no correction may be a singular Jacobian: try δ_c first.
            if dual_regularization == 0.0 {
                dual_regularization = degenerate_regularization;
                let diagonal: Vec<f64> = base.iter().map(|d| d + correction).collect();
                if self.kkt.factor(
                    &diagonal,
                    Some(&self.hessian),
                    jacobian,
                    dual_regularization,
                )? {
                    self.degenerate_jacobian = correction == 0.0;
                    return Ok(Some(correction));
                }
            }
            correction = if correction == 0.0 {
                if last_correction == 0.0 {
                    FIRST_CORRECTION
                } else {
                    (last_correction / 3.0).max(1e-20)
                }
            } else if last_correction == 0.0 {
                correction * FIRST_CORRECTION_GROWTH
            } else {
                correction * CORRECTION_GROWTH
            };
            if correction > MAX_CORRECTION {
                return Ok(None);
            }
        }
    }

    /// Solves the factorised system for the primal-dual direction with the constraint
    /// residuals `residuals` (c̃, or a second-order correction's) and the complementarity
    /// targets `targets` (μ on the central path).
    fn direction(
        &mut self,
        it: &Iterate,
        jacobian: &[f64],
        residuals: &[f64],
        targets: &Targets,
    ) -> Result<Direction> {
        let nf = self.free.len();
        let m = residuals.len();
        let jty = self.jacobian_transpose_times(jacobian, &it.y);
        let mut rhs = vec![0.0; nf + m];
        for (k, &i) in self.free.iter().enumerate() {
            let (sl, su) = self.slacks(&it.zeta, k);
            let mut r = self.objective_diagonal[i] * it.zeta[i] + jty[k];
            if sl.is_finite() {
                r -= targets.lower[k] / sl;
            }
            if su.is_finite() {
                r += targets.upper[k] / su;
            }
            rhs[k] = -r;
        }
        for (r, c) in rhs[nf..].iter_mut().zip(residuals) {
            *r = -c;
        }
        self.kkt.solve(&mut rhs)?;
        let zeta = rhs[..nf].to_vec();
        let y = rhs[nf..].to_vec();
        let mut lower_duals = vec![0.0; nf];
        let mut upper_duals = vec![0.0; nf];
        for k in 0..nf {
            let (sl, su) = self.slacks(&it.zeta, k);
            if sl.is_finite() {
                lower_duals[k] =
                    targets.lower[k] / sl - it.lower_duals[k] - it.lower_duals[k] / sl * zeta[k];
            }
            if su.is_finite() {
                upper_duals[k] =
                    targets.upper[k] / su - it.upper_duals[k] + it.upper_duals[k] / su * zeta[k];
            }
        }
        Ok(Direction {
            zeta,
            y,
            lower_duals,
            upper_duals,
        })
    }

    /// Mehrotra's probing (Mehrotra 1992; the `probing` oracle of Nocedal, Wächter & Waltz
    /// 2009, §3.2): the affine-scaling direction (targets 0) taken to the boundary predicts the
    /// complementarity μ_aff it reaches; the barrier is μ = σ·μ̄ with σ = (μ_aff/μ̄)³ and μ̄
    /// the mean complementarity, and the targets μ − Δs_aff·Δz_aff add the corrector
    /// (the second-order term the linearisation of s·z = μ drops). `None` without bounds.
    fn probe(
        &mut self,
        it: &Iterate,
        jacobian: &[f64],
        residuals: &[f64],
        smallest_barrier: f64,
    ) -> Result<Option<(f64, Targets)>> {
        let nf = self.free.len();
        let affine = self.direction(it, jacobian, residuals, &Targets::uniform(nf, 0.0))?;
        let alpha_primal = self.primal_step_limit(&it.zeta, &affine.zeta, 1.0);
        let alpha_dual = dual_step_limit(self, it, &affine, 1.0);
        let (mut now, mut predicted, mut count) = (0.0, 0.0, 0usize);
        for k in 0..nf {
            let (sl, su) = self.slacks(&it.zeta, k);
            for (s, ds, z, dz) in [
                (sl, affine.zeta[k], it.lower_duals[k], affine.lower_duals[k]),
                (
                    su,
                    -affine.zeta[k],
                    it.upper_duals[k],
                    affine.upper_duals[k],
                ),
            ] {
                if s.is_finite() {
                    now += s * z;
                    predicted += (s + alpha_primal * ds) * (z + alpha_dual * dz);
                    count += 1;
                }
            }
        }
        if count == 0 || now <= 0.0 {
            return Ok(None);
        }
        let sigma = (predicted.max(0.0) / now).powi(3).min(1.0);
        let mu = (sigma * now / count as f64).max(smallest_barrier);
        let mut targets = Targets::uniform(nf, mu);
        for k in 0..nf {
            targets.lower[k] -= affine.zeta[k] * affine.lower_duals[k];
            targets.upper[k] += affine.zeta[k] * affine.upper_duals[k];
        }
        Ok(Some((mu, targets)))
    }

    /// The mean complementarity Σ s·z / (number of bounds).
    fn mean_complementarity(&self, it: &Iterate) -> f64 {
        let (mut sum, mut count) = (0.0, 0usize);
        for k in 0..self.free.len() {
            let (sl, su) = self.slacks(&it.zeta, k);
            if sl.is_finite() {
                sum += sl * it.lower_duals[k];
                count += 1;
            }
            if su.is_finite() {
                sum += su * it.upper_duals[k];
                count += 1;
            }
        }
        sum / count.max(1) as f64
    }

    /// Puts the exact Lagrangian curvature at `it` (its multipliers) into `self.hessian`.
    fn curvature_at(&mut self, it: &Iterate) -> Result<()> {
        let multipliers = self.sub.physical_multipliers(&it.y);
        lagrangian_hessian(
            self.t,
            &it.at.z,
            &self.sub.variable_scale,
            &multipliers,
            false,
            &mut self.hessian,
        )
    }

    /// The largest step in (0, 1] that keeps every slack above (1 − τ) of its value, and
    /// above a few units of rounding of its bound: with τ → 1 a slack (1 − τ)·s is not
    /// representable next to a bound of order one, and ζ + α·d would land on the bound.
    fn primal_step_limit(&self, zeta: &[f64], d: &[f64], tau: f64) -> f64 {
        let kept = |s: f64, bound: f64| {
            ((1.0 - tau) * s)
                .max(ROUNDING_SLACK * (1.0 + bound.abs()))
                .min(0.5 * s)
        };
        let mut alpha = 1.0f64;
        for (k, &dk) in d.iter().enumerate() {
            let (sl, su) = self.slacks(zeta, k);
            if sl.is_finite() && dk < 0.0 {
                alpha = alpha.min((sl - kept(sl, self.lower[k])) / -dk);
            }
            if su.is_finite() && dk > 0.0 {
                alpha = alpha.min((su - kept(su, self.upper[k])) / dk);
            }
        }
        alpha
    }

    /// ζ + α·d (fixed variables stay).
    fn moved(&self, zeta: &[f64], d: &[f64], alpha: f64) -> Vec<f64> {
        let mut out = zeta.to_vec();
        for (k, &i) in self.free.iter().enumerate() {
            out[i] += alpha * d[k];
        }
        out
    }

    /// ½dᵀ(P + H + Σ)d for a direction on the free variables.
    fn curvature(&self, d: &[f64], sigma: &[f64]) -> f64 {
        let mut full = vec![0.0; self.t.variable_count()];
        for (k, &i) in self.free.iter().enumerate() {
            full[i] = d[k];
        }
        let diagonal: f64 = self
            .free
            .iter()
            .enumerate()
            .map(|(k, &i)| (self.objective_diagonal[i] + sigma[k]) * d[k] * d[k])
            .sum();
        0.5 * diagonal + self.hessian.quadratic_form(&full)
    }

    /// ∇(barrier objective)ᵀd.
    fn barrier_slope(&self, zeta: &[f64], d: &[f64], mu: f64) -> f64 {
        self.free
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let (sl, su) = self.slacks(zeta, k);
                let mut g = self.objective_diagonal[i] * zeta[i];
                if sl.is_finite() {
                    g -= mu / sl;
                }
                if su.is_finite() {
                    g += mu / su;
                }
                g * d[k]
            })
            .sum()
    }
}

/// How the barrier parameter is chosen (Nocedal, Wächter & Waltz 2009).
#[derive(Clone, Copy, PartialEq)]
enum BarrierMode {
    /// Every iteration by Mehrotra's probing, with the corrector, while the KKT error keeps
    /// falling.
    Free,
    /// Fixed until the barrier problem is solved (error ≤ κ_ε·μ), then free again: the
    /// safeguard when a free step made too little progress, and the start with
    /// `hold_initial_barrier`.
    Monotone,
}

/// How many recent KKT errors a free-mode iterate is compared with, and the reduction it must
/// show against the largest of them (IPOPT's `adaptive_mu_kkterror_red_iters`/`_fact`; 4
/// there: with 16 the walking problem takes 36 iterations instead of 42, the compliant elbow
/// 42 instead of 48).
const PROGRESS_MEMORY: usize = 16;
const PROGRESS_FACTOR: f64 = 0.9999;
/// Adds a free-mode KKT error to the last [`PROGRESS_MEMORY`], forgetting the oldest.
fn remember(recent_errors: &mut Vec<f64>, error: f64) {
    if recent_errors.len() == PROGRESS_MEMORY {
        recent_errors.remove(0);
    }
    recent_errors.push(error);
}

/// A switch to the monotone mode starts at this fraction of the mean complementarity
/// (IPOPT's `adaptive_mu_monotone_init_factor`).
const MONOTONE_START: f64 = 0.8;

/// An attempt that ends without a solution is started again from its own iterate when its
/// constraint violation is at most this (or the feasibility tolerance, if larger): nearer
/// the optimum than the guess (`super::solver`). The walking problem with elastic tendons
/// ended its first attempt at the iteration limit with |c| = 7e-8 against a tolerance of
/// 1e-8; from its iterate it is solved in 17 more iterations, where the cold start from the
/// guess took 316 and ended 7.7e-5 higher.
pub(super) const NEARLY_FEASIBLE: f64 = 1e-6;

/// A monotone phase that cannot finish: μ below this fraction of the KKT error, and
/// [`STALL_ITERATIONS`] monotone iterations that have not halved the error since it was
/// last halved. The free mode had let μ fall far faster than the stationarity, and at that μ
/// inertia corrections of 1–40 turn every step into a crawl: the walking problem at mesh
/// interval 0.005 s sat at μ = 2.7e-13 with its KKT error at 3.3e-4 for 150 iterations. A
/// nearly feasible iterate there ends the attempt stalled, so that the caller starts again
/// from it at the guess's barrier (`super::solver`): 86 iterations instead of 224, at the
/// same optimum. At 1e-6 more such crawls are cut short (the same problem on 226 intervals,
/// μ = 9e-12 against 1e-4: 87 iterations instead of 195), but the compliant elbow started at
/// μ₀ = 1e-3 (μ = 1.6e-12 against 1e-4) then restarts into another basin, and the trust
/// region ends 1.1 % above the optimum it reaches today.
const STALLED_BARRIER_RATIO: f64 = 1e-8;
const STALL_ITERATIONS: usize = 10;

/// The KKT error a monotone phase must halve, and the iteration it was recorded at.
struct MonotoneProgress {
    reference: f64,
    since: usize,
}

impl MonotoneProgress {
    /// Records the error of monotone iteration `iteration`; returns the iterations since the
    /// error was last halved (0 when this one halves it, or starts the phase).
    fn record(progress: &mut Option<Self>, error: f64, iteration: usize) -> usize {
        match progress {
            Some(p) if error >= 0.5 * p.reference => iteration - p.since,
            _ => {
                *progress = Some(Self {
                    reference: error,
                    since: iteration,
                });
                0
            }
        }
    }
}

/// Solves the transcribed problem from `z0` (physical units) by the primal-dual
/// interior-point method, reporting every iteration to `observer`; a piecewise-smooth model
/// is evaluated on the branches `modes` holds at every point (the smooth problem of that
/// pattern).
///
/// Returns a status other than solved (`Stalled`, `MaxIterations`, `NumericalError`) when the
/// line search or the inertia correction fails, or the iterations run out: the caller may then
/// fall back to the trust-region SCP.
pub(super) fn solve(
    t: &Transcription,
    z0: &[f64],
    settings: &ScpSettings,
    observer: &mut dyn Observer,
    workspace: &mut Workspace,
    modes: Option<Vec<Vec<bool>>>,
) -> Result<ScpResult> {
    let mut problem = Barrier::new(t, workspace)?;
    problem.modes = modes;
    let result = iterate(&mut problem, z0, settings, observer);
    workspace.keep(problem.kkt);
    result
}

/// The iterations of [`solve`] on `problem`.
fn iterate(
    problem: &mut Barrier,
    z0: &[f64],
    settings: &ScpSettings,
    observer: &mut dyn Observer,
) -> Result<ScpResult> {
    let t = problem.t;
    let mut mu = settings.initial_barrier;
    let tolerance = settings
        .feasibility_tolerance
        .min(settings.optimality_tolerance);
    let mut it = problem.initial(z0, mu)?;
    let nf = problem.free.len();
    // The objective must be as exact as the conic programs' (duality gap ~1e-10 relative), so
    // μ goes below the KKT tolerance: the gap is about μ per bound.
    let bounds = (0..nf)
        .map(|k| problem.lower[k].is_finite() as usize + problem.upper[k].is_finite() as usize)
        .sum::<usize>()
        .max(1) as f64;
    let gap_tolerance = |f: f64| GAP_TOLERANCE * (f.abs() + settings.optimality_tolerance);
    // Below SMALLEST_BARRIER the barrier terms are at rounding level and the line search
    // cannot tell steps apart: a gap that needs less is accepted there.
    let smallest_barrier = |f: f64| {
        (tolerance / 10.0)
            .min(gap_tolerance(f) / (10.0 * bounds))
            .max(SMALLEST_BARRIER)
    };
    let mut mode = if settings.hold_initial_barrier {
        BarrierMode::Monotone
    } else {
        BarrierMode::Free
    };
    let mut recent_errors: Vec<f64> = Vec::with_capacity(PROGRESS_MEMORY);
    let mut penalty = 1.0f64;
    let mut last_correction = 0.0;
    // Levenberg–Marquardt damping of the Hessian after a step the line search had to cut
    // short: the quadratic model was poor there, so the next step is shorter and turned
    // towards steepest descent; it decays as full steps are taken, leaving Newton's steps
    // near the solution.
    let mut damping = 0.0f64;
    let mut polished_at: Option<f64> = None;
    // Set when the line search refused a free step and the iteration is taken again monotone:
    // that retry takes the monotone direction (switching straight back to the free mode
    // would repeat the refused free step without end).
    let mut monotone_retry = false;
    let mut monotone_progress: Option<MonotoneProgress> = None;
    let mut history = Vec::new();
    // The barrier problem minimises J·(objective scale) subject to the scaled rows: its
    // multipliers, times the rows' scales over the objective's, are those of min J.
    let multiplier_scales = problem
        .sub
        .physical_multipliers(&vec![1.0 / problem.objective_scale; t.constraint_count()]);
    let finish = |status, it: Iterate, kkt: f64, history| ScpResult {
        status,
        objective: it.at.objective,
        infeasibility: it.at.violation_max,
        kkt_residual: kkt,
        multipliers: it
            .y
            .iter()
            .zip(&multiplier_scales)
            .map(|(y, s)| y * s)
            .collect(),
        z: it.at.z,
        history,
    };
    let mut jacobian = problem.jacobian(&it.at);
    let mut errors = problem.errors(&it, &jacobian, 0.0);
    let mut iteration = 0;
    while iteration < settings.max_iterations {
        let smallest_barrier = smallest_barrier(problem.objective_scale * it.at.objective);
        let first_order = errors.infeasibility <= settings.feasibility_tolerance
            && errors.stationarity <= settings.optimality_tolerance
            && errors.complementarity <= settings.optimality_tolerance;
        // At the smallest barrier a stationarity at rounding level cannot fall to κ_ε·μ: the
        // complementarity alone decides there.
        let gap_closed = errors.gap <= gap_tolerance(problem.objective_scale * it.at.objective)
            || (mu <= smallest_barrier
                && problem.errors(&it, &jacobian, mu).complementarity
                    <= BARRIER_TOLERANCE_FACTOR * mu);
        if first_order && gap_closed {
            return Ok(finish(
                SolveStatus::Solved,
                it,
                errors.stationarity,
                history,
            ));
        }
        problem.curvature_at(&it)?;
        // A polishing attempt whenever μ has fallen a hundredfold since the last: until then
        // the active set it would hold is the same.
        if first_order && polished_at.is_none_or(|last| mu <= 0.01 * last) {
            polished_at = Some(mu);
            if let Some(polished) = problem.polished_solution(&it, &jacobian, settings)? {
                return Ok(finish(
                    SolveStatus::Solved,
                    polished.it,
                    polished.stationarity,
                    history,
                ));
            }
        }
        // The free mode continues while the KKT error falls against the recent ones.
        let kkt_error = errors.max();
        if mode == BarrierMode::Free {
            let reference = recent_errors.iter().fold(0.0f64, |a, &e| a.max(e));
            if !recent_errors.is_empty() && kkt_error > PROGRESS_FACTOR * reference {
                mode = BarrierMode::Monotone;
                mu = (MONOTONE_START * problem.mean_complementarity(&it)).max(smallest_barrier);
            } else {
                remember(&mut recent_errors, kkt_error);
            }
        }
        if mode == BarrierMode::Monotone {
            // The barrier problem is solved well enough: back to the free mode, judged still
            // against the free iterates before the excursion (a free step cut short by the
            // fraction to the boundary leaves a stationarity spike that the next free step
            // removes; compared with the monotone iterate alone it would end the free mode at
            // once, so that every free step cost a monotone one).
            if !monotone_retry
                && problem.errors(&it, &jacobian, mu).max() <= BARRIER_TOLERANCE_FACTOR * mu
            {
                mode = BarrierMode::Free;
                remember(&mut recent_errors, kkt_error);
            }
        }
        if mode == BarrierMode::Monotone {
            let stagnant = MonotoneProgress::record(&mut monotone_progress, kkt_error, iteration);
            if stagnant >= STALL_ITERATIONS
                && mu <= STALLED_BARRIER_RATIO * kkt_error
                && it.at.violation_max <= settings.feasibility_tolerance.max(NEARLY_FEASIBLE)
            {
                return Ok(finish(
                    SolveStatus::Stalled,
                    it,
                    errors.stationarity,
                    history,
                ));
            }
        } else {
            monotone_progress = None;
        }
        let sigma = problem.barrier_curvature(&it);
        let Some(correction) = problem.factor(&jacobian, &sigma, last_correction, damping, mu)?
        else {
            return Ok(finish(
                SolveStatus::NumericalError,
                it,
                errors.stationarity,
                history,
            ));
        };
        if correction > damping {
            last_correction = correction;
        }
        let residuals = problem.sub.scaled_residuals(&it.at.constraints.values);
        let targets = match mode {
            BarrierMode::Free => {
                match problem.probe(&it, &jacobian, &residuals, smallest_barrier)? {
                    Some((probed, targets)) => {
                        mu = probed;
                        targets
                    }
                    None => Targets::uniform(nf, mu),
                }
            }
            BarrierMode::Monotone => Targets::uniform(nf, mu),
        };
        let d = problem.direction(&it, &jacobian, &residuals, &targets)?;
        let tau = (1.0 - mu).max(0.99);
        let alpha_max = problem.primal_step_limit(&it.zeta, &d.zeta, tau);
        // The penalty that makes d a descent direction of the merit (N&W eq. 18.36).
        let slope = problem.barrier_slope(&it.zeta, &d.zeta, mu);
        let violation = it.at.violation_l1;
        if violation > 0.0 {
            let curvature = problem.curvature(&d.zeta, &sigma).max(0.0);
            let needed = (slope + curvature) / ((1.0 - PENALTY_MARGIN) * violation);
            if needed > penalty {
                penalty = needed.max(2.0 * penalty);
            }
        }
        let Some(merit0) = problem.merit(&it.zeta, &it.at, mu, penalty) else {
            return Ok(finish(
                SolveStatus::NumericalError,
                it,
                errors.stationarity,
                history,
            ));
        };
        let search = Search {
            jacobian: &jacobian,
            mu,
            targets: &targets,
            penalty,
            tau,
            merit0,
            directional: slope - penalty * violation,
        };
        let Some((accepted, alpha)) = line_search(problem, &it, &d, &search, alpha_max)? else {
            if mode == BarrierMode::Free {
                // The corrector's direction may not descend: the iteration again, monotone.
                mode = BarrierMode::Monotone;
                mu = (MONOTONE_START * problem.mean_complementarity(&it)).max(smallest_barrier);
                monotone_retry = true;
                continue;
            }
            return Ok(finish(
                SolveStatus::Stalled,
                it,
                errors.stationarity,
                history,
            ));
        };
        damping = if alpha < DAMPING_TRIGGER * alpha_max {
            (DAMPING_GROWTH * damping).max(FIRST_CORRECTION)
        } else if alpha == alpha_max {
            let lower = damping / DAMPING_DECAY;
            if lower < FIRST_CORRECTION * 1e-4 {
                0.0
            } else {
                lower
            }
        } else {
            damping
        };
        it = accepted;
        monotone_retry = false;
        // Keep the bound multipliers near the central path (IPOPT eq. 16).
        for k in 0..nf {
            let (sl, su) = problem.slacks(&it.zeta, k);
            if sl.is_finite() {
                it.lower_duals[k] = it.lower_duals[k].clamp(
                    mu / (CENTRAL_PATH_SPREAD * sl),
                    CENTRAL_PATH_SPREAD * mu / sl,
                );
            }
            if su.is_finite() {
                it.upper_duals[k] = it.upper_duals[k].clamp(
                    mu / (CENTRAL_PATH_SPREAD * su),
                    CENTRAL_PATH_SPREAD * mu / su,
                );
            }
        }
        jacobian = problem.jacobian(&it.at);
        errors = problem.errors(&it, &jacobian, 0.0);
        let record = ScpIteration {
            merit: problem.objective_scale * it.at.objective + penalty * it.at.violation_l1,
            objective: it.at.objective,
            infeasibility: it.at.violation_max,
            stationarity: errors.stationarity,
            trust_radius: 0.0,
            accepted: true,
            qp_iterations: 0,
            kind: IterationKind::InteriorPoint,
        };
        history.push(record);
        observer.observe(&Event::InteriorPointStep {
            iteration,
            record: &record,
            barrier: mu,
            step: alpha,
            regularization: correction,
        });
        iteration += 1;
    }
    Ok(finish(
        SolveStatus::MaxIterations,
        it,
        errors.stationarity,
        history,
    ))
}

#[cfg(test)]
mod tests {
    use super::MonotoneProgress;

    #[test]
    fn monotone_progress_counts_the_iterations_since_the_error_was_last_halved() {
        let mut progress = None;
        // 1.0 at iteration 3, then 0.6 (not half), then 0.4 (half of 1.0: a new start).
        assert_eq!(MonotoneProgress::record(&mut progress, 1.0, 3), 0);
        assert_eq!(MonotoneProgress::record(&mut progress, 0.6, 4), 1);
        assert_eq!(MonotoneProgress::record(&mut progress, 2.0, 6), 3);
        assert_eq!(MonotoneProgress::record(&mut progress, 0.4, 7), 0);
        assert_eq!(MonotoneProgress::record(&mut progress, 0.3, 9), 2);
        assert_eq!(MonotoneProgress::record(&mut progress, 0.19, 10), 0);
    }
}
