//! Progress reports of the solvers, in the manner of argmin's observers: the library prints
//! nothing itself but reports [`Event`]s to an [`Observer`] that the caller passes in
//! (`musco solve --verbose` installs one that prints them to stderr). [`NullObserver`] and `()`
//! ignore every event.

use serde::Serialize;

use crate::ocp::status::SolveStatus;

/// One iteration of the nonlinear solver (an interior-point step or an SCP subproblem), as
/// observers are shown it and the history records it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScpIteration {
    /// Merit φ at the iterate after this iteration.
    pub merit: f64,
    /// Objective at that iterate.
    pub objective: f64,
    /// Scaled constraint violation there.
    pub infeasibility: f64,
    /// Scaled stationarity residual there.
    pub stationarity: f64,
    /// Trust radius used.
    pub trust_radius: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
    /// Clarabel iterations of the subproblem (0 for a Newton step).
    pub qp_iterations: u32,
    /// What the iteration was.
    pub kind: IterationKind,
}

/// Which of the nonlinear solver's methods took an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum IterationKind {
    /// A Newton step of the interior-point method on the perturbed KKT conditions.
    InteriorPoint,
    /// An iteration of the trust-region SCP: a Clarabel subproblem, or a Newton step of its
    /// end game (0 Clarabel iterations).
    TrustRegion,
}

/// Something a solver reports while it runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event<'a> {
    /// An SCP iteration ended with an (accepted) Newton step on the KKT system.
    NewtonStep {
        /// Iteration index, from 0.
        iteration: usize,
        /// The iteration as recorded in the history.
        record: &'a ScpIteration,
    },
    /// An iteration of the interior-point method: a Newton step on the barrier problem.
    InteriorPointStep {
        /// Iteration index, from 0.
        iteration: usize,
        /// The iteration as recorded in the history (its trust radius is 0).
        record: &'a ScpIteration,
        /// The barrier parameter μ of the step.
        barrier: f64,
        /// The step length α taken.
        step: f64,
        /// The inertia correction δ_w added to the Hessian (0: the exact one).
        regularization: f64,
    },
    /// An SCP iteration ended with the step of a subproblem, accepted or not.
    Subproblem {
        /// Iteration index, from 0.
        iteration: usize,
        /// The iteration as recorded in the history (at the iterate kept after it).
        record: &'a ScpIteration,
        /// The trial point of the step.
        trial: Trial,
    },
    /// A second-order correction made a rejected trial point acceptable.
    SecondOrderCorrection {
        /// Iteration index, from 0.
        iteration: usize,
        /// Ratio of actual to predicted merit reduction of the trial point.
        ratio: f64,
        /// That ratio after the correction.
        corrected_ratio: f64,
    },
    /// Points held at an activation switch by an active sign constraint cross it.
    SwitchCrossed {
        /// Iteration index, from 0.
        iteration: usize,
        /// Number of points.
        points: usize,
    },
    /// Points beyond the switch tolerance on the wrong side of their held branch take the
    /// branch they are on.
    BranchesAdopted {
        /// Iteration index, from 0.
        iteration: usize,
        /// Number of points.
        points: usize,
    },
    /// An interior-point attempt ended without a solution (or, on held branches, with points
    /// on the wrong side in a pattern that came back), and the solver starts again.
    AttemptEnded {
        /// How the attempt ended.
        status: SolveStatus,
        /// Objective at its last iterate.
        objective: f64,
        /// Scaled constraint violation there.
        infeasibility: f64,
        /// Where the solver starts again.
        next: Restart,
    },
}

/// Where the nonlinear solver starts again after an interior-point attempt that did not solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Restart {
    /// The interior point again, from the attempt's own (nearly) feasible iterate, at this
    /// barrier.
    FromIterate {
        /// The initial barrier parameter μ₀.
        barrier: f64,
    },
    /// The interior point again, from the initial guess, at this barrier.
    FromGuess {
        /// The initial barrier parameter μ₀.
        barrier: f64,
    },
    /// The trust-region SCP, from the initial guess.
    TrustRegion,
    /// The trust-region SCP, from the attempt's own iterate.
    TrustRegionFromIterate,
}

/// The trial point of a subproblem step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// Objective ∫ Σ w u² dt there.
    pub objective: f64,
    /// Scaled constraint violation there.
    pub infeasibility: f64,
    /// Ratio of actual to predicted merit reduction.
    pub ratio: f64,
    /// Whether the elastic subproblem (penalised virtual controls) produced it.
    pub elastic: bool,
}

/// Receives the events of a solve.
pub trait Observer {
    /// Called once per event, in the order they happen.
    fn observe(&mut self, event: &Event<'_>);
}

/// Ignores every event.
impl Observer for () {
    fn observe(&mut self, _event: &Event<'_>) {}
}

/// An observer that ignores every event.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NullObserver;

impl Observer for NullObserver {
    fn observe(&mut self, _event: &Event<'_>) {}
}
