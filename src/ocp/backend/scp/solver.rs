//! Sequential convex programming for the transcribed nonlinear problem: an exact-penalty
//! trust-region method in the manner of SCvx (Mao, Szmuk & Açıkmeşe 2018).
//!
//! At the iterate z̄ the equality constraints c(z) = 0 are linearised with their exact
//! Jacobian, `c(z̄) + J(z̄)(z − z̄) = v`, and the virtual control v is penalised by λ‖v‖₁, which
//! keeps every subproblem feasible. The subproblem — the exact quadratic effort objective, the
//! linearised constraints, the variable bounds, and a box trust region |z − z̄| ≤ r (in scaled
//! variables) — is a QP solved by Clarabel. The step is accepted when the true merit
//! `φ(z) = J(z) + λ‖c(z)‖₁` falls by at least a tenth of the predicted fall; the trust region
//! shrinks on poor agreement and grows on good agreement at its boundary.
//!
//! It stops on a first-order (KKT) test of the nonlinear problem, evaluated independently of
//! the subproblem: the constraint violation ‖c(z)‖∞ (scaled) and the stationarity residual
//! ‖∇J(z) + J(z)ᵀy + bound multipliers‖∞, with the subproblem's multipliers y but the
//! Jacobian re-evaluated at the new point. A problem with linear constraints passes the test
//! after its first subproblem.
//!
//! This file holds the main loop ([`solve_observed`]) and its state (`Scp`); the pieces it
//! calls are in the sibling modules: `subproblem` and `qp` (the convex subproblem), `merit`
//! (evaluation and the merit function), `stationarity` (the KKT test), `switching` (the
//! branches of piecewise-smooth dynamics) and `steps` (Newton steps and second-order
//! corrections).

use std::ops::ControlFlow;

use crate::error::Result;
use crate::ocp::backend::clarabel::QpSolution;
use crate::ocp::backend::scp::hessian::{lagrangian_hessian, HessianBlocks};
use crate::ocp::backend::scp::interior_point::{self, NEARLY_FEASIBLE};
use crate::ocp::backend::scp::kkt::Workspace;
use crate::ocp::backend::scp::merit::{
    evaluate, largest_magnitude, linearized_violation, merit, raised_penalty, Evaluated,
};
use crate::ocp::backend::scp::qp::{SubproblemInputs, SubproblemSolver};
use crate::ocp::backend::scp::result::ScpResult;
use crate::ocp::backend::scp::stationarity::stationarity;
use crate::ocp::backend::scp::steps::{second_order_correction, try_newton, NEWTON_START};
use crate::ocp::backend::scp::switching::{
    adopt_own_branches, flip_modes, initial_modes, off_branch, wrong_side, STRICT_PHASE_ITERATIONS,
};
use crate::ocp::model::PointEvaluation;
use crate::ocp::observer::{Event, NullObserver, Observer, Restart, Trial};
use crate::ocp::observer::{IterationKind, ScpIteration};
use crate::ocp::problem::{NonlinearMethod, ScpSettings};
use crate::ocp::status::SolveStatus;
use crate::ocp::transcription::collocation::Transcription;

/// The interior-point method's second, centred start (IPOPT's default `mu_init`).
const COLD_START_BARRIER: f64 = 0.1;

/// How many times the interior point starts again from an attempt's own iterate.
const MAX_RESTARTS: usize = 3;

/// Solves the transcribed problem from the initial guess `z0` (physical units), reporting to
/// no observer (see [`solve_observed`]).
pub fn solve(t: &Transcription, z0: Vec<f64>, settings: &ScpSettings) -> Result<ScpResult> {
    solve_observed(t, z0, settings, &mut NullObserver)
}

/// Solves the transcribed problem from the initial guess `z0` (physical units), reporting
/// every iteration and switching decision to `observer`.
///
/// A smooth model (no switching functions) is solved by the interior-point method
/// (`interior_point`) unless the settings ask for the trust region; if that does not end
/// solved, it starts again (from its own nearly feasible iterates while they improve, and
/// centred from `z0`), and then the trust-region SCP below starts again from `z0`. A
/// piecewise-smooth one is solved by the interior point on held branches
/// (`on_held_branches`), the trust region taking over where the branches do not settle.
///
/// Each iteration first solves the subproblem with the linearised constraints imposed exactly
/// (smaller and faster); only when that is infeasible (far from a solution, or with a small
/// trust region) is the elastic form with penalised virtual controls solved instead.
pub fn solve_observed(
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
) -> Result<ScpResult> {
    solve_in(t, z0, settings, observer, &mut Workspace::default())
}

/// [`solve_observed`] sharing `workspace` with earlier and later solves (of transcriptions
/// with the same pattern, e.g. the trial final times of a free-time search).
pub fn solve_in(
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
    workspace: &mut Workspace,
) -> Result<ScpResult> {
    settings.validate("solver")?;
    let smooth = t.model.switching_functions().is_empty();
    if smooth && settings.second_order && settings.method == NonlinearMethod::InteriorPoint {
        let mut history = Vec::new();
        // A small barrier keeps a good guess; when that fails, IPOPT's μ₀ = 0.1 centres the
        // start first; then the trust region starts again from the guess. An attempt that
        // stops (nearly) feasible but short of the optimum (stalled, or at the iteration
        // limit) has usually let the barrier fall faster than the stationarity, leaving
        // slacks and bound multipliers squeezed: the interior point starts again from that
        // iterate at the guess's barrier, before the cold start, and again from a later
        // attempt's iterate while each is lower than every one it restarted from (at most
        // MAX_RESTARTS times). The history keeps every attempt. The attempts still to make,
        // the next last: (start, μ₀, whether the start is an earlier attempt's iterate).
        let mut pending: Vec<(Vec<f64>, f64, bool)> = Vec::new();
        if settings.initial_barrier < COLD_START_BARRIER {
            pending.push((z0.clone(), COLD_START_BARRIER, false));
        }
        let (mut start, mut initial_barrier) = (z0.clone(), settings.initial_barrier);
        // Restarts from an iterate so far, and the objective of the last one's (the lowest).
        let (mut restarts, mut restarted_from) = (0, f64::INFINITY);
        loop {
            let attempt = ScpSettings {
                initial_barrier,
                ..*settings
            };
            let mut result = interior_point::solve(t, &start, &attempt, observer, workspace, None)?;
            history.append(&mut result.history);
            if result.status == SolveStatus::Solved {
                result.history = history;
                return Ok(result);
            }
            if restarts < MAX_RESTARTS
                && result.infeasibility <= settings.feasibility_tolerance.max(NEARLY_FEASIBLE)
                && result.objective < restarted_from
            {
                restarts += 1;
                restarted_from = result.objective;
                pending.push((result.z, settings.initial_barrier, true));
            }
            observer.observe(&Event::AttemptEnded {
                status: result.status,
                objective: result.objective,
                infeasibility: result.infeasibility,
                next: match pending.last() {
                    Some(&(_, barrier, true)) => Restart::FromIterate { barrier },
                    Some(&(_, barrier, false)) => Restart::FromGuess { barrier },
                    None => Restart::TrustRegion,
                },
            });
            let Some((next, barrier, _)) = pending.pop() else {
                break;
            };
            (start, initial_barrier) = (next, barrier);
        }
        return trust_region_after(history, t, z0, settings, observer);
    }
    if settings.second_order && settings.method == NonlinearMethod::InteriorPoint {
        return on_held_branches(t, z0, settings, observer, workspace);
    }
    trust_region(t, z0, settings, observer)
}

/// Interior-point solves on held branches before the trust region takes over.
const MAX_BRANCH_ROUNDS: usize = 10;

/// A piecewise-smooth model by the interior point on held branches: every point is held on
/// the branch its states are on at the start and the smooth problem of that pattern is
/// solved; the points it leaves beyond the switch tolerance on the wrong side take the branch
/// they are on, and the new pattern is solved from there, until a solve leaves every point on
/// its own side — a KKT point of the problem with every point's own dynamics, which musco's
/// checks then confirm. An attempt that does not solve, a pattern that comes back (points at
/// a kink, crossing back and forth) or [`MAX_BRANCH_ROUNDS`] rounds hand over to the
/// trust-region SCP, whose sign constraints can hold a point at a kink: from the last solved
/// round's iterate, or from the guess if none solved.
fn on_held_branches(
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
    workspace: &mut Workspace,
) -> Result<ScpResult> {
    let functions = t.model.switching_functions();
    let mut modes = initial_modes(t, &z0);
    let mut seen = vec![modes.clone()];
    let mut history = Vec::new();
    let mut start: Option<Vec<f64>> = None;
    for round in 0..MAX_BRANCH_ROUNDS {
        let from = start.as_deref().unwrap_or(&z0);
        let mut result =
            interior_point::solve(t, from, settings, observer, workspace, Some(modes.clone()))?;
        history.append(&mut result.history);
        if result.status != SolveStatus::Solved {
            observer.observe(&Event::AttemptEnded {
                status: result.status,
                objective: result.objective,
                infeasibility: result.infeasibility,
                next: if start.is_some() {
                    Restart::TrustRegionFromIterate
                } else {
                    Restart::TrustRegion
                },
            });
            break;
        }
        let changes = wrong_side(&functions, t, &result.z, &modes);
        if changes.is_empty() {
            result.history = history;
            return Ok(result);
        }
        observer.observe(&Event::BranchesAdopted {
            iteration: round,
            points: changes.len(),
        });
        for (j, k) in changes {
            modes[j][k] = !modes[j][k];
        }
        let recurred = seen.contains(&modes);
        if recurred || round + 1 == MAX_BRANCH_ROUNDS {
            observer.observe(&Event::AttemptEnded {
                status: result.status,
                objective: result.objective,
                infeasibility: result.infeasibility,
                next: Restart::TrustRegionFromIterate,
            });
        }
        seen.push(modes.clone());
        start = Some(result.z);
        if recurred {
            break;
        }
    }
    trust_region_after(history, t, start.unwrap_or(z0), settings, observer)
}

/// The trust-region SCP from `z0` after interior-point attempts whose iterations are
/// `history` (kept first in the result's).
fn trust_region_after(
    mut history: Vec<ScpIteration>,
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
) -> Result<ScpResult> {
    let mut fallback = trust_region(t, z0, settings, observer)?;
    history.append(&mut fallback.history);
    fallback.history = history;
    Ok(fallback)
}

/// The trust-region SCP from `z0`.
fn trust_region(
    t: &Transcription,
    z0: Vec<f64>,
    settings: &ScpSettings,
    observer: &mut dyn Observer,
) -> Result<ScpResult> {
    let mut scp = Scp::new(t, z0, settings, observer)?;
    for iteration in 0..settings.max_iterations {
        if let Some(stop) = scp.strict_phase_over() {
            return Ok(scp.into_result(stop));
        }
        let zeta_bar = scp.hard.form.scaled(&scp.current.z);
        if scp.newton_ready {
            scp.newton_ready = false;
            match scp.newton_iteration(iteration, &zeta_bar)? {
                Some(ControlFlow::Break(stop)) => return Ok(scp.into_result(stop)),
                Some(ControlFlow::Continue(())) => continue,
                None => {}
            }
        }
        if let ControlFlow::Break(stop) = scp.subproblem_iteration(iteration, &zeta_bar)? {
            return Ok(scp.into_result(stop));
        }
    }
    let stop = match scp.passed.take() {
        Some(passed) => Stop::Passed(passed),
        None => {
            let last = scp.history.last().map_or(f64::NAN, |h| h.stationarity);
            Stop::Current(SolveStatus::MaxIterations, last)
        }
    };
    Ok(scp.into_result(stop))
}

/// An iterate that passed the KKT test with a point a hair on the wrong side of its switch,
/// kept while the strict phase runs.
struct Passed {
    /// The iterate.
    at: Evaluated,
    /// Its stationarity residual.
    stationarity: f64,
    /// The length of the history when it passed.
    history_len: usize,
}

/// Where the iteration ends.
enum Stop {
    /// With this status at the current iterate, with this stationarity residual.
    Current(SolveStatus, f64),
    /// Solved, at the iterate kept before the strict phase.
    Passed(Passed),
}

/// The trial point of a subproblem step, with the merit's verdict on it.
struct TrialStep {
    /// The (possibly corrected) trial point.
    candidate: Evaluated,
    /// It in scaled variables.
    zeta_new: Vec<f64>,
    /// The subproblem's step in scaled variables (before any correction).
    step: Vec<f64>,
    /// Actual over predicted merit reduction.
    ratio: f64,
    /// Whether the step is taken.
    accepted: bool,
}

/// The state of the SCP iteration.
struct Scp<'t, 'o> {
    t: &'t Transcription<'t>,
    settings: &'t ScpSettings,
    observer: &'o mut dyn Observer,
    /// The subproblem with the linearised constraints imposed exactly.
    hard: SubproblemSolver,
    /// The subproblem with penalised virtual controls.
    elastic: SubproblemSolver,
    /// Scratch evaluations of every collocation point.
    points: Vec<PointEvaluation>,
    /// 1/T: the objective's weight in the merit.
    objective_scale: f64,
    /// The diagonal of the effort objective's P in scaled variables.
    objective_diagonal: Vec<f64>,
    /// The convexified Lagrangian Hessian of the subproblems.
    hessian: HessianBlocks,
    /// The (row-scaled) multipliers of the last Hessian.
    hessian_multipliers: Vec<f64>,
    /// The hard form's duals at the current iterate.
    last_duals: Vec<f64>,
    /// The current iterate.
    current: Evaluated,
    /// Penalty weight λ.
    penalty: f64,
    /// Trust radius (scaled variables).
    radius: f64,
    /// The branch each point's switching functions are held on.
    modes: Vec<Vec<bool>>,
    /// Whether each point has crossed each switch and is held at it.
    crossed: Vec<Vec<bool>>,
    /// Set once the KKT test passes with a point a hair on the wrong side of its switch: then
    /// points must lie on their held branch.
    strict: bool,
    /// The iterate that passed the test then, returned if the strict phase does not pass
    /// within [`STRICT_PHASE_ITERATIONS`].
    passed: Option<Passed>,
    /// Whether the next iteration first tries a Newton step.
    newton_ready: bool,
    /// Every iteration so far.
    history: Vec<ScpIteration>,
}

impl<'t, 'o> Scp<'t, 'o> {
    /// The state at the initial guess `z0`, clamped to the bounds.
    fn new(
        t: &'t Transcription<'t>,
        z0: Vec<f64>,
        settings: &'t ScpSettings,
        observer: &'o mut dyn Observer,
    ) -> Result<Self> {
        let m = t.constraint_count();
        let objective_scale = 1.0 / t.duration;
        let hessian = HessianBlocks::new(t);
        let hard = SubproblemSolver::new(t, &hessian, objective_scale, false, settings.verbose)?;
        let elastic = SubproblemSolver::new(t, &hessian, objective_scale, true, settings.verbose)?;
        let sub = &hard.form;
        let mut points: Vec<PointEvaluation> = (0..t.point_count())
            .map(|_| PointEvaluation::for_model(t.model))
            .collect();
        let z0: Vec<f64> = z0
            .iter()
            .enumerate()
            .map(|(i, &v)| v.clamp(sub.lower[i], sub.upper[i]))
            .collect();
        let current = evaluate(t, sub, z0, None, &mut points)?;
        let objective_diagonal: Vec<f64> = sub
            .objective_diagonal
            .iter()
            .zip(&sub.variable_scale)
            .map(|(d, s)| d * s * s)
            .collect();
        let modes = initial_modes(t, &current.z);
        let crossed: Vec<Vec<bool>> = modes.iter().map(|m| vec![false; m.len()]).collect();
        let last_duals = vec![0.0; sub.rows];
        Ok(Self {
            t,
            settings,
            observer,
            hard,
            elastic,
            points,
            objective_scale,
            objective_diagonal,
            hessian,
            hessian_multipliers: vec![0.0; m],
            last_duals,
            current,
            penalty: settings.penalty,
            radius: settings.initial_trust_radius,
            modes,
            crossed,
            strict: false,
            passed: None,
            newton_ready: false,
            history: Vec::new(),
        })
    }

    /// The merit of `e` at penalty λ.
    fn merit(&self, e: &Evaluated, penalty: f64) -> f64 {
        merit(e, self.objective_scale, penalty)
    }

    /// Whether the KKT test is met at the current iterate with this stationarity residual.
    fn kkt_passed(&self, stationarity: f64) -> bool {
        self.current.violation_max <= self.settings.feasibility_tolerance
            && stationarity <= self.settings.optimality_tolerance
    }

    /// Records an iteration at the current iterate, penalty and trust radius.
    fn record(&mut self, stationarity: f64, accepted: bool, qp_iterations: u32) -> ScpIteration {
        let record = ScpIteration {
            merit: self.merit(&self.current, self.penalty),
            objective: self.current.objective,
            infeasibility: self.current.violation_max,
            stationarity,
            trust_radius: self.radius,
            accepted,
            qp_iterations,
            kind: IterationKind::TrustRegion,
        };
        self.history.push(record);
        record
    }

    /// The Lagrangian Hessian of the next subproblems at the current iterate, convexified,
    /// with the (row-scaled) multipliers `multipliers`.
    fn relinearise_hessian(&mut self, multipliers: Vec<f64>) -> Result<()> {
        lagrangian_hessian(
            self.t,
            &self.current.z,
            &self.hard.form.variable_scale,
            &multipliers,
            true,
            &mut self.hessian,
        )?;
        self.hessian_multipliers = multipliers;
        Ok(())
    }

    /// The kept iterate, once the strict phase has taken its iterations without passing.
    fn strict_phase_over(&mut self) -> Option<Stop> {
        let over = self.passed.as_ref().is_some_and(|passed| {
            self.history.len() >= passed.history_len + STRICT_PHASE_ITERATIONS
        });
        if over {
            self.passed.take().map(Stop::Passed)
        } else {
            None
        }
    }

    /// A Newton step on the KKT system from the current iterate, taken when it does not raise
    /// the merit; `None` when there is none to take (then a subproblem is solved).
    fn newton_iteration(
        &mut self,
        iteration: usize,
        zeta_bar: &[f64],
    ) -> Result<Option<ControlFlow<Stop>>> {
        let t = self.t;
        let m = t.constraint_count();
        let proposal = try_newton(
            t,
            &self.hard.form,
            &self.current,
            zeta_bar,
            &self.objective_diagonal,
            self.radius,
            &self.hessian_multipliers,
            &self.last_duals,
            &mut self.points,
        )?;
        let Some((candidate, step)) = proposal else {
            return Ok(None);
        };
        let old_merit = self.merit(&self.current, self.penalty);
        let new_penalty = raised_penalty(self.penalty, largest_magnitude(&step.multipliers));
        // The same merit as every other step, at the penalty of both ends.
        let decreased = self.merit(&candidate, self.penalty) <= old_merit + 1e-12 * old_merit.abs()
            && self.merit(&candidate, new_penalty)
                <= self.merit(&self.current, new_penalty) * (1.0 + 1e-12);
        if !decreased {
            return Ok(None);
        }
        let duals = self.hard.form.duals_from(&step, m);
        let zeta_new = self.hard.form.scaled(&candidate.z);
        let stationarity = stationarity(
            t,
            &self.hard.form,
            &candidate,
            &duals,
            &self.objective_diagonal,
            &zeta_new,
            self.radius,
            &self.modes,
        );
        self.penalty = new_penalty;
        self.current = candidate;
        self.last_duals = duals;
        let record = self.record(stationarity, true, 0);
        self.observer.observe(&Event::NewtonStep {
            iteration,
            record: &record,
        });
        if self.kkt_passed(stationarity) {
            return Ok(Some(ControlFlow::Break(Stop::Current(
                SolveStatus::Solved,
                stationarity,
            ))));
        }
        if self.settings.second_order {
            let multipliers = self.hard.form.physical_multipliers(&step.multipliers);
            self.relinearise_hessian(multipliers)?;
        }
        self.newton_ready = true;
        Ok(Some(ControlFlow::Continue(())))
    }

    /// Solves the subproblem at the current iterate, the hard form first and the elastic one
    /// when that fails; the solution and whether it is the elastic form's, or `None` when
    /// neither is solved.
    fn solve_subproblem(&mut self, zeta_bar: &[f64]) -> Result<Option<(QpSolution, bool)>> {
        // The first subproblem of a smooth model is solved tightly: for a convex problem it is
        // the answer. (A switching model's first step flips branches and is redone anyway.)
        let tolerance = if self.history.is_empty() && self.modes.iter().all(|m| m.is_empty()) {
            1e-10
        } else {
            self.qp_tolerance()
        };
        let inputs = SubproblemInputs {
            objective_diagonal: &self.objective_diagonal,
            hessian: &self.hessian,
            current: &self.current,
            zeta_bar,
            radius: self.radius,
            penalty: self.penalty,
            tolerance,
            modes: &self.modes,
            strict: self.strict,
        };
        let solved = |s: &QpSolution| {
            matches!(
                s.status,
                SolveStatus::Solved | SolveStatus::SolvedInaccurate
            )
        };
        let solution = self.hard.solve(self.t, &inputs)?;
        if solved(&solution) {
            return Ok(Some((solution, false)));
        }
        let solution = self.elastic.solve(self.t, &inputs)?;
        Ok(solved(&solution).then_some((solution, true)))
    }

    /// The trial point of the subproblem's solution and the merit's verdict on it, with a
    /// second-order correction of a rejected one; `None` when the trial point cannot be
    /// evaluated (then the trust region shrinks).
    fn trial_step(
        &mut self,
        iteration: usize,
        zeta_bar: &[f64],
        solution: &QpSolution,
        elastic: bool,
    ) -> Result<Option<TrialStep>> {
        let t = self.t;
        let n = t.variable_count();
        let sub = if elastic {
            &self.elastic.form
        } else {
            &self.hard.form
        };
        let (current, penalty, radius) = (&self.current, self.penalty, self.radius);
        let objective_scale = self.objective_scale;
        let merit_of = move |e: &Evaluated| merit(e, objective_scale, penalty);
        let mut zeta_new = solution.x[..n].to_vec();
        let z_new = sub.physical(&zeta_new);
        let linearized_l1 = linearized_violation(t, sub, current, &z_new);
        let step: Vec<f64> = zeta_new.iter().zip(zeta_bar).map(|(a, b)| a - b).collect();
        let curvature = self.hessian.quadratic_form(&step);
        let Ok(mut candidate) = evaluate(t, sub, z_new, Some(&self.modes), &mut self.points) else {
            self.radius *= 0.25;
            return Ok(None);
        };
        let old_merit = merit_of(current);
        let predicted = old_merit
            - (self.objective_scale * candidate.objective + curvature + penalty * linearized_l1);
        let actual = old_merit - merit_of(&candidate);
        // Below this the predicted and actual reductions are at the level of the subproblem's
        // tolerances: the model is exact to working precision and the step is taken.
        let noise = 1e-9 * old_merit.abs().max(f64::MIN_POSITIVE);
        let ratio_of = |actual: f64| {
            if predicted.abs() <= noise {
                1.0
            } else {
                actual / predicted
            }
        };
        let mut ratio = ratio_of(actual);
        let mut accepted = ratio >= 0.1 || (predicted <= 0.0 && actual >= 0.0);
        // The constraints' curvature spoiled a step the model liked (the Maratos effect):
        // a second-order correction pulls the trial point back onto the constraints.
        if !accepted && self.settings.second_order && candidate.violation_l1 > linearized_l1 {
            // The least-norm correction first; where it cannot hold the bounds (it only holds
            // what the trial point sits on, and projects the rest back, which spoils it when
            // many variables lie on their bounds), the subproblem itself with the trial point's
            // nonlinear remainder in its constraints, which keeps the bounds and the trust
            // region (Nocedal & Wright 2006, §18.3). Only for a smooth model: the branch
            // decisions of a switching one read the first subproblem's multipliers, which
            // belong to the uncorrected step.
            let least_norm = second_order_correction(t, sub, current, &candidate, radius)
                .and_then(|z| evaluate(t, sub, z, Some(&self.modes), &mut self.points).ok());
            let mut corrected = least_norm.map(|c| (ratio_of(old_merit - merit_of(&c)), c));
            let smooth = self.modes.iter().all(|m| m.is_empty());
            if smooth && !elastic && !corrected.as_ref().is_some_and(|(r, _)| *r >= 0.1) {
                if let Some(z) = self.qp_correction(zeta_bar, &candidate)? {
                    let sub = &self.hard.form;
                    if let Ok(c) = evaluate(t, sub, z, Some(&self.modes), &mut self.points) {
                        corrected = Some((ratio_of(old_merit - merit_of(&c)), c));
                    }
                }
            }
            if let Some((corrected_ratio, corrected)) = corrected {
                if corrected_ratio >= 0.1 && predicted > 0.0 {
                    self.observer.observe(&Event::SecondOrderCorrection {
                        iteration,
                        ratio,
                        corrected_ratio,
                    });
                    zeta_new = self.hard.form.scaled(&corrected.z);
                    candidate = corrected;
                    ratio = corrected_ratio;
                    accepted = true;
                }
            }
        }
        Ok(Some(TrialStep {
            candidate,
            zeta_new,
            step,
            ratio,
            accepted,
        }))
    }

    /// The second-order correction as a subproblem (hard form): the linearised constraints
    /// `c(z̄) + J(z̄)(z − z̄) = 0` with c(z̄) replaced by `c(z_t) − J(z̄)(z_t − z̄)`, so that
    /// the step is the trial step less the least change that removes the violation the
    /// constraints' curvature left at z_t, with the bounds, the trust region and the model's
    /// curvature of the subproblem; the corrected point (physical units), or `None` when that
    /// subproblem is not solved.
    fn qp_correction(&mut self, zeta_bar: &[f64], trial: &Evaluated) -> Result<Option<Vec<f64>>> {
        let t = self.t;
        let n = t.variable_count();
        let mut shifted = self.current.clone();
        shifted
            .constraints
            .values
            .copy_from_slice(&trial.constraints.values);
        for (&(row, col), &v) in t
            .jacobian_pattern()
            .iter()
            .zip(&self.current.constraints.jacobian)
        {
            shifted.constraints.values[row] -= v * (trial.z[col] - self.current.z[col]);
        }
        let inputs = SubproblemInputs {
            objective_diagonal: &self.objective_diagonal,
            hessian: &self.hessian,
            current: &shifted,
            zeta_bar,
            radius: self.radius,
            penalty: self.penalty,
            tolerance: self.qp_tolerance(),
            modes: &self.modes,
            strict: self.strict,
        };
        let solution = self.hard.solve(t, &inputs)?;
        let solved = matches!(
            solution.status,
            SolveStatus::Solved | SolveStatus::SolvedInaccurate
        );
        Ok(solved.then(|| self.hard.form.physical(&solution.x[..n])))
    }

    /// Clarabel's tolerance for the next subproblem: only as accurate as the iterate deserves.
    fn qp_tolerance(&self) -> f64 {
        let progress = self
            .history
            .last()
            .map_or(1.0, |h| h.stationarity.max(self.current.violation_max));
        (1e-2 * progress).clamp(1e-10, 1e-6)
    }

    /// One subproblem iteration: solve, judge the trial point, update the penalty, take or
    /// reject the step, and stop when the trust region has collapsed.
    fn subproblem_iteration(
        &mut self,
        iteration: usize,
        zeta_bar: &[f64],
    ) -> Result<ControlFlow<Stop>> {
        let t = self.t;
        let m = t.constraint_count();
        let Some((solution, elastic)) = self.solve_subproblem(zeta_bar)? else {
            return Ok(ControlFlow::Break(Stop::Current(
                SolveStatus::NumericalError,
                f64::NAN,
            )));
        };
        let Some(trial) = self.trial_step(iteration, zeta_bar, &solution, elastic)? else {
            return Ok(ControlFlow::Continue(()));
        };
        let sub = if elastic {
            &self.elastic.form
        } else {
            &self.hard.form
        };
        let stationarity = stationarity(
            t,
            sub,
            &trial.candidate,
            &solution.z,
            &self.objective_diagonal,
            &trial.zeta_new,
            self.radius,
            &self.modes,
        );
        let reported = Trial {
            objective: trial.candidate.objective,
            infeasibility: trial.candidate.violation_max,
            ratio: trial.ratio,
            elastic: sub.virtual_count > 0,
        };
        // Multipliers larger than the penalty mean the exact penalty is too weak. One far
        // smaller (after an elastic phase with huge multipliers) would leave the objective
        // negligible in the merit and the steps crawling: the penalty follows it back down,
        // after an accepted step, never below the setting (lowering λ cannot raise φ).
        let largest_multiplier = largest_magnitude(&solution.z[..m]);
        self.penalty = if trial.accepted && 4.0 * largest_multiplier < 0.01 * self.penalty {
            (4.0 * largest_multiplier).max(self.settings.penalty)
        } else {
            raised_penalty(self.penalty, largest_multiplier)
        };
        let step_length = largest_magnitude(&trial.step);
        if trial.accepted {
            let (ratio, candidate) = (trial.ratio, trial.candidate);
            if let ControlFlow::Break(stop) = self.accept(
                iteration,
                candidate,
                &solution,
                elastic,
                stationarity,
                reported,
            )? {
                return Ok(ControlFlow::Break(stop));
            }
            if ratio > 0.75 && step_length > 0.5 * self.radius {
                self.radius = (2.0 * self.radius).min(10.0);
            } else if ratio < 0.25 {
                self.radius *= 0.5;
            }
        } else {
            let record = self.record(stationarity, false, solution.iterations);
            self.observer.observe(&Event::Subproblem {
                iteration,
                record: &record,
                trial: reported,
            });
            self.radius = 0.25 * self.radius.min(step_length.max(1e-2 * self.radius));
        }
        if self.radius < 1e-12 {
            if let Some(passed) = self.passed.take() {
                return Ok(ControlFlow::Break(Stop::Passed(passed)));
            }
            let status = if self.current.violation_max > self.settings.feasibility_tolerance {
                SolveStatus::Infeasible
            } else {
                SolveStatus::Stalled
            };
            return Ok(ControlFlow::Break(Stop::Current(status, stationarity)));
        }
        Ok(ControlFlow::Continue(()))
    }

    /// Takes the accepted trial point `candidate`: the branch decisions of piecewise-smooth
    /// dynamics, the KKT test, and the Hessian and Newton readiness of the next iteration.
    fn accept(
        &mut self,
        iteration: usize,
        candidate: Evaluated,
        solution: &QpSolution,
        elastic: bool,
        stationarity: f64,
        reported: Trial,
    ) -> Result<ControlFlow<Stop>> {
        let t = self.t;
        let m = t.constraint_count();
        self.current = candidate;
        // The hard form's rows come first in the elastic form too.
        let hard_rows = self.hard.form.rows;
        self.last_duals.copy_from_slice(&solution.z[..hard_rows]);
        let record = self.record(stationarity, true, solution.iterations);
        self.observer.observe(&Event::Subproblem {
            iteration,
            record: &record,
            trial: reported,
        });
        let sub = if elastic {
            &self.elastic.form
        } else {
            &self.hard.form
        };
        // A point held on its branch by an active sign constraint whose multiplier would
        // lower the objective crosses the switch in the next subproblem: an exact
        // active-set treatment of the piecewise-smooth dynamics.
        let flips = flip_modes(
            sub,
            &solution.z,
            &self.current,
            t,
            &mut self.modes,
            &mut self.crossed,
            self.settings.optimality_tolerance,
        );
        if flips > 0 {
            self.observer.observe(&Event::SwitchCrossed {
                iteration,
                points: flips,
            });
            // The flipped points sit on the switch: relinearise them on their new branch.
            let z = std::mem::take(&mut self.current.z);
            self.current = evaluate(t, sub, z, Some(&self.modes), &mut self.points)?;
        }
        // Points beyond the switch tolerance on the wrong side of their held branch are
        // evaluated on that branch (so that the constraints stay continuous), which is
        // not their own dynamics: at a candidate solution they take the branch their
        // states are on, and the iteration goes on.
        let adopted = if flips == 0 && self.kkt_passed(stationarity) {
            adopt_own_branches(sub, t, &self.current, &mut self.modes, &mut self.crossed)
        } else {
            0
        };
        if adopted > 0 {
            self.observer.observe(&Event::BranchesAdopted {
                iteration,
                points: adopted,
            });
            let z = std::mem::take(&mut self.current.z);
            self.current = evaluate(t, sub, z, Some(&self.modes), &mut self.points)?;
        }
        if flips == 0 && adopted == 0 && self.kkt_passed(stationarity) {
            if self.strict || !off_branch(sub, t, &self.current, &self.modes) {
                return Ok(ControlFlow::Break(Stop::Current(
                    SolveStatus::Solved,
                    stationarity,
                )));
            }
            self.strict = true;
            self.passed = Some(Passed {
                at: self.current.clone(),
                stationarity,
                history_len: self.history.len(),
            });
        }
        if self.settings.second_order {
            let multipliers = sub.physical_multipliers(&solution.z[..m]);
            self.relinearise_hessian(multipliers)?;
        }
        // Close to a smooth solution, with the model in agreement and the trust region
        // not binding, Newton steps on the KKT system take over (see `newton`).
        self.newton_ready = self.settings.second_order
            && self.modes.iter().all(|m| m.is_empty())
            && self.current.violation_max.max(stationarity) <= NEWTON_START;
        Ok(ControlFlow::Continue(()))
    }

    /// The result at `stop`.
    fn into_result(self, stop: Stop) -> ScpResult {
        let (status, at, kkt_residual) = match stop {
            Stop::Current(status, stationarity) => (status, self.current, stationarity),
            Stop::Passed(passed) => (SolveStatus::Solved, passed.at, passed.stationarity),
        };
        ScpResult {
            status,
            objective: at.objective,
            infeasibility: at.violation_max,
            kkt_residual,
            z: at.z,
            multipliers: Vec::new(),
            history: self.history,
        }
    }
}
