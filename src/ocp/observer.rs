//! Progress reports of the solvers, in the manner of argmin's observers: the library prints
//! nothing itself but reports [`Event`]s to an [`Observer`] that the caller passes in
//! (`musco solve --verbose` installs one that prints them to stderr). [`NullObserver`] and `()`
//! ignore every event.

use crate::ocp::backend::scp::ScpIteration;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ocp::study::predictive::{solve_skeleton, solve_skeleton_observed};

    /// Keeps the iteration records it is shown.
    #[derive(Default)]
    struct Recorder {
        records: Vec<ScpIteration>,
    }

    impl Observer for Recorder {
        fn observe(&mut self, event: &Event<'_>) {
            match *event {
                Event::NewtonStep { record, .. } | Event::Subproblem { record, .. } => {
                    self.records.push(*record)
                }
                _ => {}
            }
        }
    }

    #[test]
    fn every_iteration_of_the_history_is_observed_in_order() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/hanging-mass.toml");
        let problem = crate::ocp::problem::load(&path).unwrap();
        let mut recorder = Recorder::default();
        let observed = solve_skeleton_observed(&problem, &mut recorder).unwrap();
        let silent = solve_skeleton(&problem).unwrap();
        assert!(!recorder.records.is_empty());
        assert_eq!(recorder.records, observed.history);
        assert_eq!(observed.history, silent.history);
    }
}
