//! The piecewise-smooth dynamics: every point is held on one branch of each switching function
//! (a sign constraint in the subproblem); the branches flip where an active sign constraint's
//! multiplier says crossing lowers the objective, and a candidate solution's points take the
//! branch they are on.

use crate::ocp::backend::scp::merit::Evaluated;
use crate::ocp::backend::scp::subproblem::Subproblem;
use crate::ocp::transcription::collocation::{Transcription, SWITCH_TOLERANCE};

/// The branch of every point's switching functions at the iterate `z`: the one its states are
/// on.
pub(super) fn initial_modes(t: &Transcription, z: &[f64]) -> Vec<Vec<bool>> {
    let states = t.model.state_names().len();
    (0..t.point_count())
        .map(|j| {
            t.model
                .modes(&z[t.state_index(j, 0)..t.state_index(j, 0) + states])
        })
        .collect()
}

/// A switching function (linear in the point's variables) at the point whose variables start
/// `point`.
fn switching_value(function: &[(usize, f64)], point: &[f64]) -> f64 {
    function.iter().map(|&(column, c)| c * point[column]).sum()
}

/// Flips the branch of every point whose sign constraint is active (switching function within
/// 1e-6 of zero) with a multiplier above `threshold`; returns how many were flipped.
///
/// A point that has already crossed once and is pressed back against the switch from the other
/// side is at a minimum on the kink (both one-sided problems want to cross): it stays, and its
/// sign constraint's multiplier counts in the stationarity test.
pub(super) fn flip_modes(
    sub: &Subproblem,
    duals: &[f64],
    at: &Evaluated,
    t: &Transcription,
    modes: &mut [Vec<bool>],
    crossed: &mut [Vec<bool>],
    threshold: f64,
) -> usize {
    let width = t.point_width();
    let count = sub.switching.len();
    let mut flips = 0;
    for (j, (point_modes, point_crossed)) in modes.iter_mut().zip(crossed.iter_mut()).enumerate() {
        for (k, function) in sub.switching.iter().enumerate() {
            let value = switching_value(function, &at.z[j * width..]);
            let dual = duals[sub.switch_row_start + j * count + k];
            if value.abs() > SWITCH_TOLERANCE {
                // Away from the switch: no longer held at a kink.
                point_crossed[k] = false;
            } else if dual > threshold && !point_crossed[k] {
                point_modes[k] = !point_modes[k];
                point_crossed[k] = true;
                flips += 1;
            }
        }
    }
    flips
}

/// Sets the branch of every point that lies beyond the switch tolerance on the wrong side of
/// its held branch to the branch it is on; returns how many.
pub(super) fn adopt_own_branches(
    sub: &Subproblem,
    t: &Transcription,
    at: &Evaluated,
    modes: &mut [Vec<bool>],
    crossed: &mut [Vec<bool>],
) -> usize {
    let changes = wrong_side(&sub.switching, t, &at.z, modes);
    for &(j, k) in &changes {
        modes[j][k] = !modes[j][k];
        crossed[j][k] = false;
    }
    changes.len()
}

/// The (point, switching function) pairs of `z` that lie beyond the switch tolerance on the
/// wrong side of their held branch in `modes`.
pub(super) fn wrong_side(
    functions: &[Vec<(usize, f64)>],
    t: &Transcription,
    z: &[f64],
    modes: &[Vec<bool>],
) -> Vec<(usize, usize)> {
    let width = t.point_width();
    let mut changes = Vec::new();
    for (j, point_modes) in modes.iter().enumerate() {
        for (k, function) in functions.iter().enumerate() {
            let value = switching_value(function, &z[j * width..]);
            if value.abs() > SWITCH_TOLERANCE && (value > 0.0) != point_modes[k] {
                changes.push((j, k));
            }
        }
    }
    changes
}

/// Subproblems the strict final phase may take before the iterate that passed the KKT test
/// with the wrong-side allowance is returned instead.
pub(super) const STRICT_PHASE_ITERATIONS: usize = 3;

/// Whether some point lies on the wrong side of the switch its branch is held at (within the
/// switch tolerance, where it is linearised on the held branch).
pub(super) fn off_branch(
    sub: &Subproblem,
    t: &Transcription,
    at: &Evaluated,
    modes: &[Vec<bool>],
) -> bool {
    let width = t.point_width();
    modes.iter().enumerate().any(|(j, point_modes)| {
        sub.switching
            .iter()
            .zip(point_modes)
            .any(|(function, &mode)| {
                let value = switching_value(function, &at.z[j * width..]);
                if mode {
                    value < 0.0
                } else {
                    value > 0.0
                }
            })
    })
}
