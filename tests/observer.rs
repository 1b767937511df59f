//! The observer sees every iteration (interior-point or SCP) the history records, in order, and observing does
//! not change the result.

use musco::ocp::observer::{Event, Observer, ScpIteration};
use musco::ocp::study::predictive::{solve_skeleton, solve_skeleton_observed};

/// Keeps the iteration records it is shown.
#[derive(Default)]
struct Recorder {
    records: Vec<ScpIteration>,
}

impl Observer for Recorder {
    fn observe(&mut self, event: &Event<'_>) {
        match *event {
            Event::NewtonStep { record, .. }
            | Event::Subproblem { record, .. }
            | Event::InteriorPointStep { record, .. } => self.records.push(*record),
            _ => {}
        }
    }
}

#[test]
fn every_iteration_of_the_history_is_observed_in_order() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/hanging-mass.toml");
    let problem = musco::ocp::problem::load(&path).unwrap();
    let mut recorder = Recorder::default();
    let observed = solve_skeleton_observed(&problem, &mut recorder).unwrap();
    let silent = solve_skeleton(&problem).unwrap();
    assert!(!recorder.records.is_empty());
    assert_eq!(recorder.records, observed.history);
    assert_eq!(observed.history, silent.history);
}
