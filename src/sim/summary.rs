//! The numbers a user reads off a simulation: peak force and time to peak, final forces, the
//! ripple of a pulse train (summation into a fused tetanus, chapter figs. 3.8 and 3.14), and
//! the shortening velocity after an isotonic release (a point of the force-velocity curve).

use serde::Serialize;

use crate::sim::problem::Run;
use crate::sim::{
    Excitation, LoadingCondition, Sample, Simulation, SimulationProblem, SimulationResult,
    Trajectory,
};

/// One run's line of `musco simulate --json` and of its `<name>_summary.json`: the problem
/// and run names, the swept parameter and value, the [`Summary`] and the step-size check.
#[derive(Debug, Serialize)]
pub struct RunSummary<'a> {
    /// The problem's name.
    pub name: &'a str,
    /// The run's label (its output file stem).
    pub run: &'a str,
    /// The swept parameter's key, in a sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swept_parameter: Option<&'a str>,
    /// The run's swept value, in a sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swept_value: Option<f64>,
    /// The run's numbers.
    #[serde(flatten)]
    pub summary: &'a Summary,
    /// Relative change of the force when the step is halved.
    pub step_change: f64,
}

/// The summary line of each run of `problem` ([`SimulationProblem::runs`]) with its result.
pub fn run_summaries<'a>(
    problem: &'a SimulationProblem,
    runs: &'a [Run],
    results: &'a [SimulationResult],
) -> Vec<RunSummary<'a>> {
    let parameter = problem.sweep.as_ref().map(|s| s.parameter.key());
    runs.iter()
        .zip(results)
        .map(|(run, result)| RunSummary {
            name: &problem.name,
            run: &run.label,
            swept_parameter: parameter,
            swept_value: run.value,
            summary: &result.summary,
            step_change: result.step_change,
        })
        .collect()
}

/// Summary of one simulation (forces are muscle-tendon forces F_mus \[N\]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Largest F_mus \[N\].
    pub peak_force: f64,
    /// Time from the stimulation onset to the peak \[s\].
    pub time_to_peak: f64,
    /// F_mus at the end \[N\].
    pub final_force: f64,
    /// Active fibre force F_CE at the end \[N\].
    pub final_active_fiber_force: f64,
    /// Passive force F_PE at the end \[N\].
    pub final_passive_force: f64,
    /// Fibre length at the end \[m\].
    pub final_fiber_length: f64,
    /// Ripple over the last full period of a pulse train.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ripple: Option<Ripple>,
    /// Shortening after an isotonic release.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub isotonic: Option<IsotonicMeasurement>,
}

/// Force fluctuation over one stimulation period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ripple {
    /// Start of the period \[s\].
    pub period_start: f64,
    /// Peak-to-trough force over the period \[N\].
    pub peak_to_trough: f64,
    /// Time-averaged force over the period \[N\].
    pub mean_force: f64,
    /// peak_to_trough / mean_force.
    pub fraction: f64,
}

/// The contraction `measure_delay` after an isotonic release.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsotonicMeasurement {
    /// The load \[N\].
    pub load: f64,
    /// Time of the measurement \[s\].
    pub time: f64,
    /// Fibre shortening velocity −dl_M/dt [m/s].
    pub fiber_shortening_velocity: f64,
    /// Fibre shortening velocity in optimal fibre lengths per second.
    pub normalized_shortening_velocity: f64,
    /// Fibre length \[m\].
    pub fiber_length: f64,
    /// Active state q.
    pub activation: f64,
}

impl Summary {
    /// Computes the summary of `trajectory`, simulated from `simulation`.
    pub fn of(simulation: &Simulation, trajectory: &Trajectory) -> Self {
        let samples = &trajectory.samples;
        let force = |s: &Sample| s.muscle.forces.muscle_tendon_force;
        let (peak_index, peak_force) =
            samples
                .iter()
                .map(force)
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (i, f)| {
                    if f > best.1 {
                        (i, f)
                    } else {
                        best
                    }
                });
        let last = &samples[samples.len() - 1];
        Summary {
            peak_force,
            time_to_peak: samples[peak_index].time - simulation.excitation.onset(),
            final_force: force(last),
            final_active_fiber_force: last.muscle.forces.active_fiber_force,
            final_passive_force: last.muscle.forces.passive_force,
            final_fiber_length: last.muscle.fiber_length,
            ripple: ripple(simulation, samples),
            isotonic: isotonic(simulation, samples),
        }
    }
}

/// Ripple over the last complete stimulation period of a pulse train (needs two periods).
fn ripple(simulation: &Simulation, samples: &[Sample]) -> Option<Ripple> {
    let Excitation::PulseTrain {
        frequency,
        start,
        duration,
        ..
    } = simulation.excitation
    else {
        return None;
    };
    let period = 1.0 / frequency;
    let end = duration.map_or(simulation.settings.duration, |d| {
        (start + d).min(simulation.settings.duration)
    });
    let periods = ((end - start) / period + 1e-9).floor();
    if periods < 2.0 {
        return None;
    }
    let period_start = start + (periods - 1.0) * period;
    let period_end = period_start + period;
    let window: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.time >= period_start - 1e-12 && s.time <= period_end + 1e-12)
        .collect();
    if window.len() < 3 {
        return None;
    }
    let force = |s: &Sample| s.muscle.forces.muscle_tendon_force;
    let high = window
        .iter()
        .map(|s| force(s))
        .fold(f64::NEG_INFINITY, f64::max);
    let low = window
        .iter()
        .map(|s| force(s))
        .fold(f64::INFINITY, f64::min);
    let area: f64 = window
        .windows(2)
        .map(|w| 0.5 * (force(w[0]) + force(w[1])) * (w[1].time - w[0].time))
        .sum();
    let span = window[window.len() - 1].time - window[0].time;
    let mean_force = area / span;
    Some(Ripple {
        period_start,
        peak_to_trough: high - low,
        mean_force,
        fraction: (high - low) / mean_force,
    })
}

/// The sample `measure_delay` after an isotonic release.
fn isotonic(simulation: &Simulation, samples: &[Sample]) -> Option<IsotonicMeasurement> {
    let LoadingCondition::Isotonic {
        load,
        release_time,
        measure_delay,
        ..
    } = simulation.condition
    else {
        return None;
    };
    let time = release_time + measure_delay;
    let sample = samples.iter().find(|s| (s.time - time).abs() < 1e-9)?;
    let muscle = &simulation.muscle;
    let shortening = -sample.muscle.fiber_velocity;
    Some(IsotonicMeasurement {
        load,
        time,
        fiber_shortening_velocity: shortening,
        normalized_shortening_velocity: shortening / muscle.optimal_fiber_length,
        fiber_length: sample.muscle.fiber_length,
        activation: sample.activation,
    })
}
