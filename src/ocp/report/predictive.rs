//! The output files of a predictive problem solved by `musco solve`: `<name>_solution.csv`,
//! `<name>_solution.sto` (Moco's labels: states, then controls) and `<name>_summary.json`,
//! written all-or-nothing.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::output::OutputSet;
use crate::io::sto::StoTable;
use crate::ocp::problem::{Motion, Problem};
use crate::ocp::report::format_csv;
use crate::ocp::study::predictive::PredictiveSolution;

/// The summary written as JSON (and printed by `--json`).
#[derive(Debug, Clone, Serialize)]
pub struct PredictiveSummary<'a> {
    /// Problem name.
    pub name: &'a str,
    /// Status: `solved`, `infeasible`, `max-iterations`, `stalled`, `numerical-error`.
    pub status: &'static str,
    /// ∫ Σ w e² dt.
    pub objective: f64,
    /// SCP iterations (subproblems solved).
    pub iterations: usize,
    /// The same, under the name issue readers look for.
    pub scp_iterations: usize,
    /// Clarabel iterations of each subproblem.
    pub qp_iterations: Vec<u32>,
    /// Scaled stationarity residual of the nonlinear problem.
    pub kkt_residual: f64,
    /// Largest scaled constraint violation (defects, path constraints).
    pub max_defect: f64,
    /// Wall time \[s\].
    pub solve_time_s: f64,
    /// Scheme.
    pub scheme: &'static str,
    /// N.
    pub mesh_intervals: usize,
    /// Muscle names.
    pub muscles: Vec<&'a str>,
    /// Final time T of the solution \[s\].
    pub final_time_s: f64,
    /// Whether T was free (chosen by the solver).
    pub free_final_time: bool,
    /// Problems solved to choose T (1 for a fixed T).
    pub final_time_evaluations: usize,
    /// ∫ Σ w e² dt + weight·T, the objective T was chosen by (= `objective` for a fixed T).
    pub total_objective: f64,
}

/// The summary of `solution`.
pub fn summary<'a>(problem: &'a Problem, solution: &PredictiveSolution) -> PredictiveSummary<'a> {
    PredictiveSummary {
        name: &problem.name,
        status: solution.status.name(),
        objective: solution.objective,
        iterations: solution.history.len(),
        scp_iterations: solution.history.len(),
        qp_iterations: solution.history.iter().map(|h| h.qp_iterations).collect(),
        kkt_residual: solution.kkt_residual,
        max_defect: solution.max_defect,
        solve_time_s: solution.solve_time,
        scheme: problem.scheme.name(),
        mesh_intervals: problem.intervals,
        muscles: problem.muscles.iter().map(|m| m.name.as_str()).collect(),
        final_time_s: solution.final_time,
        free_final_time: matches!(
            problem.motion,
            Motion::Skeleton {
                free_final_time: Some(_),
                ..
            }
        ),
        final_time_evaluations: solution.final_time_evaluations,
        total_objective: solution.total_objective,
    }
}

/// CSV: time, every state and control (Moco labels), one row per collocation point.
pub fn csv_text(solution: &PredictiveSolution) -> String {
    let mut text = String::from("time_s");
    for label in solution.state_names.iter().chain(&solution.control_names) {
        text.push(',');
        text.push_str(label);
    }
    text.push('\n');
    for (j, t) in solution.times.iter().enumerate() {
        text.push_str(&format_csv(*t));
        for value in solution.states[j].iter().chain(&solution.controls[j]) {
            text.push(',');
            text.push_str(&format_csv(*value));
        }
        text.push('\n');
    }
    text
}

/// The `.sto` table with Moco's header keys.
pub fn sto_table(solution: &PredictiveSolution) -> StoTable {
    let labels: Vec<String> = solution
        .state_names
        .iter()
        .chain(&solution.control_names)
        .cloned()
        .collect();
    let rows = (0..solution.times.len())
        .map(|j| {
            solution.states[j]
                .iter()
                .chain(&solution.controls[j])
                .copied()
                .collect()
        })
        .collect();
    let header = vec![
        ("inDegrees".into(), "no".into()),
        (
            "num_controls".into(),
            solution.control_names.len().to_string(),
        ),
        ("num_derivatives".into(), "0".into()),
        ("num_iterations".into(), solution.history.len().to_string()),
        ("num_multipliers".into(), "0".into()),
        ("num_parameters".into(), "0".into()),
        ("num_slacks".into(), "0".into()),
        ("num_states".into(), solution.state_names.len().to_string()),
        ("objective".into(), format!("{:.15e}", solution.objective)),
        ("status".into(), solution.status.name().into()),
        (
            "success".into(),
            (solution.status.name() == "solved").to_string(),
        ),
    ];
    StoTable {
        header,
        labels,
        times: solution.times.clone(),
        rows,
    }
}

/// Writes the files into `directory`: all three for a solved problem, only the summary
/// otherwise; nothing if any file fails or exists without `overwrite`.
pub fn write(
    problem: &Problem,
    solution: &PredictiveSolution,
    directory: &Path,
    overwrite: bool,
) -> Result<Vec<PathBuf>> {
    let mut outputs = OutputSet::new(directory, overwrite)?;
    let name = &problem.name;
    if solution.status.name() == "solved" {
        outputs.stage(
            &format!("{name}_solution.csv"),
            csv_text(solution).as_bytes(),
        )?;
        let sto = sto_table(solution).to_text(&format!("{name}_solution"));
        outputs.stage(&format!("{name}_solution.sto"), sto.as_bytes())?;
    }
    let json = serde_json::to_string_pretty(&summary(problem, solution)).map_err(|e| {
        Error::Serialization {
            what: "the summary".into(),
            message: e.to_string(),
        }
    })?;
    outputs.stage(&format!("{name}_summary.json"), json.as_bytes())?;
    outputs.commit()
}
