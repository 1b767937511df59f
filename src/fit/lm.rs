//! Levenberg–Marquardt (Marquardt 1963, with Nielsen's 1999 damping update, as in
//! Madsen, Nielsen & Tingleff 2004, "Methods for non-linear least squares problems", alg. 3.16)
//! written as an argmin [`Solver`], on three parameters with fixed-size algebra. This is the
//! only module of musco that uses argmin.
//!
//! One argmin iteration is one trial step: `(JᵀJ + λ·diag JᵀJ) δ = −Jᵀr`; the step is taken
//! when it lowers `½‖r‖²`, and λ follows the gain ratio ρ of actual to predicted decrease.

use argmin::core::{Error as ArgminError, Executor, IterState, Problem, Solver, State, KV};
use serde::Serialize;

use super::linalg::solve_spd;
use crate::numerics::dense::{Mat3, Vec3};

/// `½‖r‖²`, `Jᵀr` and `JᵀJ` of a least-squares problem at one parameter vector.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NormalEquations {
    /// ½ Σ rᵢ².
    pub half_ssr: f64,
    /// Rounding error of `half_ssr`: Σ |rᵢ|·ε·(|yᵢ| + |rᵢ|), since each residual is a difference
    /// of the model and a measured value `yᵢ` that may be much larger than rᵢ.
    pub half_ssr_rounding: f64,
    /// Jᵀr.
    pub gradient: Vec3,
    /// JᵀJ (the Gauss–Newton matrix).
    pub hessian: Mat3,
    /// Σ rᵢ∇²rᵢ, the rest of the exact Hessian of ½‖r‖² (zero when not asked for).
    pub second_order: Mat3,
}

/// A least-squares problem in three parameters (some may be held fixed).
pub(crate) trait LeastSquaresProblem {
    /// The normal equations at `theta`, with the second-order term when `second_order`;
    /// `None` outside the model's domain.
    fn normal_equations(&self, theta: &Vec3, second_order: bool) -> Option<NormalEquations>;
}

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// Every free component of Jᵀr is below the tolerance relative to ‖Jⱼ‖·‖r‖.
    GradientVanished,
    /// The last step changed every parameter by less than the step tolerance.
    StepNegligible,
    /// No step lowers the objective any more, even with heavy damping (machine precision).
    NoFurtherDecrease,
    /// The iteration limit was reached first.
    IterationLimit,
}

impl Termination {
    /// Plain-words description for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Self::GradientVanished => "converged: gradient vanished",
            Self::StepNegligible => "converged: step negligible",
            Self::NoFurtherDecrease => "converged: no further decrease at machine precision",
            Self::IterationLimit => "iteration limit reached",
        }
    }

    /// Whether the result is an optimum.
    pub fn converged(self) -> bool {
        self != Self::IterationLimit
    }
}

/// Tolerances of the iteration.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settings {
    pub max_iterations: u64,
    /// Relative gradient tolerance: |Jⱼᵀr| ≤ tol·‖Jⱼ‖‖r‖ for every free j.
    pub gradient_tolerance: f64,
    /// Absolute tolerance on the step of each parameter.
    pub step_tolerance: f64,
}

/// The outcome of [`minimise`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome {
    pub theta: Vec3,
    /// The normal equations at `theta`.
    pub normal_equations: NormalEquations,
    pub iterations: u64,
    pub termination: Termination,
}

struct LevenbergMarquardt {
    free: [bool; 3],
    settings: Settings,
    lambda: f64,
    growth: f64,
    current: Option<NormalEquations>,
    /// Whether the exact-Hessian end game has started.
    newton: bool,
    termination: Termination,
}

type LmState = IterState<Vec3, (), (), (), (), f64>;

fn gradient_vanished(eq: &NormalEquations, free: [bool; 3], tolerance: f64) -> bool {
    let residual_norm = (2.0 * eq.half_ssr).sqrt();
    (0..3).all(|j| {
        !free[j] || eq.gradient[j].abs() <= tolerance * eq.hessian[j][j].sqrt() * residual_norm
    })
}

/// Below this relative gradient the trial points are evaluated with the second-order term.
const NEWTON_SWITCH: f64 = 1e-3;
/// The damping kept once the exact Hessian is used.
const NEWTON_DAMPING: f64 = 1e-9;

/// max over free j of |Jⱼᵀr| / (‖Jⱼ‖‖r‖).
fn relative_gradient(eq: &NormalEquations, free: [bool; 3]) -> f64 {
    let residual_norm = (2.0 * eq.half_ssr).sqrt();
    (0..3)
        .filter(|&j| free[j] && eq.hessian[j][j] > 0.0)
        .map(|j| eq.gradient[j].abs() / (eq.hessian[j][j].sqrt() * residual_norm))
        .fold(0.0, f64::max)
}

/// max over free j of |Jⱼᵀr| / ‖Jⱼ‖.
fn scaled_gradient(eq: &NormalEquations, free: [bool; 3]) -> f64 {
    (0..3)
        .filter(|&j| free[j] && eq.hessian[j][j] > 0.0)
        .map(|j| eq.gradient[j].abs() / eq.hessian[j][j].sqrt())
        .fold(0.0, f64::max)
}

fn domain_error() -> ArgminError {
    ArgminError::msg("the starting point lies outside the model's domain")
}

impl<O: LeastSquaresProblem> Solver<O, LmState> for LevenbergMarquardt {
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        _problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), ArgminError> {
        // The caller has evaluated the start (to check its domain); no second evaluation.
        let eq = self.current.ok_or_else(domain_error)?;
        // λ is relative to each parameter's own curvature (Marquardt's scaling). Little initial
        // damping: the linearised start is usually close, and a bad step costs one rejection.
        self.lambda = 1e-3;
        self.current = Some(eq);
        let state = state.cost(eq.half_ssr);
        if gradient_vanished(&eq, self.free, self.settings.gradient_tolerance) {
            self.termination = Termination::GradientVanished;
            return Ok((
                state.terminate_with(argmin::core::TerminationReason::SolverConverged),
                None,
            ));
        }
        Ok((state, None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), ArgminError> {
        let converged = argmin::core::TerminationReason::SolverConverged;
        let current = self.current.ok_or_else(domain_error)?;
        let theta = *state.get_param().ok_or_else(domain_error)?;
        // Near the optimum Gauss–Newton converges only linearly when the residuals are not
        // small; there the exact Hessian JᵀJ + Σrᵢ∇²rᵢ (when the problem provides it) restores
        // quadratic convergence. Marquardt's scaling: damping in proportion to each
        // parameter's own Gauss–Newton curvature.
        let near = relative_gradient(&current, self.free) < NEWTON_SWITCH;
        if near && !self.newton {
            // Close to the optimum the exact quadratic model is trusted: drop the damping
            // (it would otherwise slow the convergence to linear again).
            self.newton = true;
            self.lambda = self.lambda.min(NEWTON_DAMPING);
        }
        let damp = |matrix: &Mat3| {
            let mut damped = *matrix;
            for j in 0..3 {
                damped[j][j] += self.lambda * current.hessian[j][j].max(1e-300);
            }
            damped
        };
        let minus_gradient = current.gradient.map(|g| -g);
        let mut exact = current.hessian;
        for i in 0..3 {
            for j in 0..3 {
                exact[i][j] += current.second_order[i][j];
            }
        }
        let step = solve_spd(&damp(&exact), &minus_gradient, self.free)
            .or_else(|| solve_spd(&damp(&current.hessian), &minus_gradient, self.free));
        let Some(step) = step else {
            self.lambda *= self.growth;
            self.growth *= 2.0;
            return Ok((state, None));
        };
        if step.iter().all(|s| s.abs() <= self.settings.step_tolerance) {
            self.termination = Termination::StepNegligible;
            return Ok((state.terminate_with(converged), None));
        }
        let trial = [theta[0] + step[0], theta[1] + step[1], theta[2] + step[2]];
        // The problem directly (not `Problem::problem`): evaluation counting hashes a key per
        // call, a measurable share of a microsecond fit; the iteration count says as much.
        let evaluated = problem
            .problem
            .as_ref()
            .ok_or_else(domain_error)?
            .normal_equations(&trial, near);
        // Predicted decrease of the quadratic model: −δᵀg − ½δᵀHδ = ½δᵀ(λD δ − g).
        let mut predicted = 0.0;
        for i in 0..3 {
            predicted += 0.5
                * step[i]
                * (self.lambda * current.hessian[i][i].max(1e-300) * step[i] - current.gradient[i]);
        }
        // Near the optimum the decrease of ½‖r‖² falls below its rounding error long before
        // Jᵀr vanishes; there a step is also taken when the cost is unchanged to rounding and
        // the scaled gradient shrinks (the Gauss–Newton end game).
        let noise = 4.0 * current.half_ssr_rounding + 8.0 * f64::EPSILON * current.half_ssr;
        let accept = evaluated.filter(|eq| eq.half_ssr.is_finite()).filter(|eq| {
            eq.half_ssr < current.half_ssr
                || (eq.half_ssr <= current.half_ssr + noise
                    && scaled_gradient(eq, self.free) < scaled_gradient(&current, self.free))
        });
        match accept {
            Some(eq) => {
                let decrease = current.half_ssr - eq.half_ssr;
                // A decrease below rounding says nothing about the model's quality: keep GN.
                let rho = if decrease > noise {
                    decrease / predicted
                } else {
                    1.0
                };
                self.lambda *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                self.growth = 2.0;
                self.current = Some(eq);
                let state = state.param(trial).cost(eq.half_ssr);
                if gradient_vanished(&eq, self.free, self.settings.gradient_tolerance) {
                    self.termination = Termination::GradientVanished;
                    return Ok((state.terminate_with(converged), None));
                }
                Ok((state, None))
            }
            None => {
                self.lambda *= self.growth;
                self.growth *= 2.0;
                if self.lambda > 1e16 {
                    self.termination = Termination::NoFurtherDecrease;
                    return Ok((state.terminate_with(converged), None));
                }
                Ok((state, None))
            }
        }
    }
}

/// Minimises `½‖r(θ)‖²` from `start`, whose normal equations are `at_start`, varying only
/// the `free` parameters.
pub(crate) fn minimise<O: LeastSquaresProblem>(
    problem: O,
    start: Vec3,
    at_start: NormalEquations,
    free: [bool; 3],
    settings: Settings,
) -> Result<Outcome, String> {
    let solver = LevenbergMarquardt {
        free,
        settings,
        lambda: 0.0,
        growth: 2.0,
        current: Some(at_start),
        newton: false,
        termination: Termination::IterationLimit,
    };
    let result = Executor::new(problem, solver)
        .configure(|state| {
            state
                .param(start)
                .max_iters(settings.max_iterations)
                .counting(false)
        })
        .run()
        .map_err(|e| e.to_string())?;
    let state = result.state();
    let theta = *state
        .get_param()
        .ok_or("no parameters after the iteration")?;
    let normal_equations = result
        .solver()
        .current
        .ok_or("no evaluation after the iteration")?;
    Ok(Outcome {
        theta,
        normal_equations,
        iterations: state.get_iter(),
        termination: result.solver().termination,
    })
}
