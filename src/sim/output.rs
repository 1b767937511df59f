//! Simulation results as CSV: the time series of one run, and one row per run of a sweep.
//! Column names carry their units (`_s`, `_m`, `_m_per_s`, `_rad`, `_N`).

use crate::error::{Error, Result};
use crate::io::output::OutputSet;
use crate::plot::{stack, LinePlot, Series, Style};
use crate::sim::summary::run_summaries;
use crate::sim::{problem::Run, SimulationProblem, SimulationResult, Trajectory};

/// The files of a problem's runs: `<run>.csv` per run, `<name>_sweep.csv` for a sweep, and
/// `<name>_summary.json`, in that order.
pub fn file_names(problem: &SimulationProblem, runs: &[Run]) -> Vec<String> {
    let mut names: Vec<String> = runs.iter().map(|r| format!("{}.csv", r.label)).collect();
    if problem.sweep.is_some() {
        names.push(format!("{}_sweep.csv", problem.name));
    }
    names.push(format!("{}_summary.json", problem.name));
    names
}

/// Stages every file of [`file_names`] in `outputs`, for the caller to commit as one set.
pub fn stage(
    problem: &SimulationProblem,
    runs: &[Run],
    results: &[SimulationResult],
    outputs: &mut OutputSet,
) -> Result<()> {
    for (run, result) in runs.iter().zip(results) {
        outputs.stage(
            &format!("{}.csv", run.label),
            &trajectory_csv(&result.trajectory)?,
        )?;
    }
    if let Some(sweep) = &problem.sweep {
        outputs.stage(
            &format!("{}_sweep.csv", problem.name),
            &sweep_csv(sweep.parameter.key(), runs, results)?,
        )?;
    }
    let json = serde_json::to_vec_pretty(&run_summaries(problem, runs, results))
        .map_err(|e| serialization(e.to_string()))?;
    outputs.stage(&format!("{}_summary.json", problem.name), &json)
}

/// The columns of a trajectory's CSV, in its order: time, excitation, the activation states,
/// the active state, the unit's lengths, velocity, pennation angle and forces; each a
/// unit-suffixed header with one value per output time.
pub fn trajectory_columns(trajectory: &Trajectory) -> Vec<(String, Vec<f64>)> {
    let mut names = vec!["time_s".to_string(), "excitation".to_string()];
    names.extend(
        trajectory
            .activation_state_names
            .iter()
            .map(|s| s.to_string()),
    );
    names.extend(
        [
            "active_state",
            "muscle_tendon_length_m",
            "fiber_length_m",
            "fiber_velocity_m_per_s",
            "tendon_length_m",
            "pennation_angle_rad",
            "active_fiber_force_N",
            "passive_force_N",
            "damping_force_N",
            "fiber_force_N",
            "tendon_force_N",
            "muscle_tendon_force_N",
        ]
        .map(String::from),
    );
    let samples = trajectory.samples.len();
    let mut columns: Vec<Vec<f64>> = names.iter().map(|_| Vec::with_capacity(samples)).collect();
    for s in &trajectory.samples {
        let m = &s.muscle;
        let f = &m.forces;
        let values = [s.time, s.excitation]
            .into_iter()
            .chain(s.activation_states.iter().copied())
            .chain([
                s.activation,
                m.muscle_tendon_length,
                m.fiber_length,
                m.fiber_velocity,
                m.tendon_length,
                m.pennation_angle,
                f.active_fiber_force,
                f.passive_force,
                f.damping_force,
                f.fiber_force,
                f.tendon_force,
                f.muscle_tendon_force,
            ]);
        for (column, value) in columns.iter_mut().zip(values) {
            column.push(value);
        }
    }
    names.into_iter().zip(columns).collect()
}

/// The trajectory as CSV text: the [`trajectory_columns`], one row per output time.
pub fn trajectory_csv(trajectory: &Trajectory) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let columns = trajectory_columns(trajectory);
    let csv_error = |e: csv::Error| serialization(e.to_string());
    writer
        .write_record(columns.iter().map(|(name, _)| name))
        .map_err(csv_error)?;
    for j in 0..trajectory.samples.len() {
        writer
            .write_record(columns.iter().map(|(_, values)| format!("{:e}", values[j])))
            .map_err(csv_error)?;
    }
    writer
        .into_inner()
        .map_err(|e| serialization(e.to_string()))
}

/// One row per run: the swept value and the summary numbers.
pub fn sweep_csv(parameter: &str, runs: &[Run], results: &[SimulationResult]) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |e: csv::Error| serialization(e.to_string());
    writer
        .write_record([
            parameter,
            "peak_force_N",
            "time_to_peak_s",
            "final_force_N",
            "final_active_fiber_force_N",
            "final_passive_force_N",
            "final_fiber_length_m",
            "ripple_peak_to_trough_N",
            "ripple_mean_force_N",
            "ripple_fraction",
            "isotonic_shortening_velocity_m_per_s",
            "isotonic_fiber_length_m",
            "step_change",
        ])
        .map_err(csv_error)?;
    let optional = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
    for (run, result) in runs.iter().zip(results) {
        let s = &result.summary;
        writer
            .write_record([
                optional(run.value),
                format!("{:e}", s.peak_force),
                format!("{:e}", s.time_to_peak),
                format!("{:e}", s.final_force),
                format!("{:e}", s.final_active_fiber_force),
                format!("{:e}", s.final_passive_force),
                format!("{:e}", s.final_fiber_length),
                optional(s.ripple.map(|r| r.peak_to_trough)),
                optional(s.ripple.map(|r| r.mean_force)),
                optional(s.ripple.map(|r| r.fraction)),
                optional(s.isotonic.map(|i| i.fiber_shortening_velocity)),
                optional(s.isotonic.map(|i| i.fiber_length)),
                format!("{:e}", result.step_change),
            ])
            .map_err(csv_error)?;
    }
    writer
        .into_inner()
        .map_err(|e| serialization(e.to_string()))
}

fn serialization(message: String) -> Error {
    Error::Serialization {
        what: "CSV".into(),
        message,
    }
}

/// A figure of one run: excitation and active state, forces, and fibre length against time.
pub fn trajectory_svg(title: &str, trajectory: &Trajectory) -> String {
    let time: Vec<f64> = trajectory.samples.iter().map(|s| s.time).collect();
    let series = |name: &str, color: &str, value: &dyn Fn(&crate::sim::Sample) -> f64| Series {
        name: name.to_string(),
        x: time.clone(),
        y: trajectory.samples.iter().map(value).collect(),
        style: Style::line(color),
    };
    let activation = LinePlot {
        title: format!("{title}: excitation and activation"),
        x_label: "time [s]".into(),
        y_label: "[0, 1]".into(),
        series: vec![
            series("excitation u", "#999999", &|s| s.excitation),
            series("active state q", "#d62728", &|s| s.activation),
        ],
    };
    let forces = LinePlot {
        title: "forces".into(),
        x_label: "time [s]".into(),
        y_label: "force [N]".into(),
        series: vec![
            series("active fibre F_CE", "#1f77b4", &|s| {
                s.muscle.forces.active_fiber_force
            }),
            series("passive F_PE", "#2ca02c", &|s| {
                s.muscle.forces.passive_force
            }),
            series("muscle-tendon F_mus", "#000000", &|s| {
                s.muscle.forces.muscle_tendon_force
            }),
        ],
    };
    let length = LinePlot {
        title: "fibre length".into(),
        x_label: "time [s]".into(),
        y_label: "length [m]".into(),
        series: vec![series("fibre l_M", "#9467bd", &|s| s.muscle.fiber_length)],
    };
    stack(&[activation, forces, length], 800.0, 260.0)
}
