//! The output files of `musco solve`: `<name>_solution.csv`, `<name>_solution.sto` (Moco's
//! labels) and `<name>_summary.json`, written all-or-nothing through
//! [`crate::io::output::OutputSet`].

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::output::OutputSet;
use crate::io::sto::StoTable;
use crate::ocp::solution::Solution;
use crate::ocp::transcription::Scheme;
use crate::plot::{stack, LinePlot, Series, Style};

/// The excitation of a muscle at collocation point `j` (a trapezoidal interval's value is
/// held from its start node; the last node repeats the last interval).
fn excitation_at(solution: &Solution, muscle: usize, j: usize) -> f64 {
    let u = &solution.muscles[muscle].excitation;
    match solution.scheme {
        Scheme::Trapezoidal => u[j.min(u.len() - 1)],
        Scheme::HermiteSimpson => u[j],
    }
}

/// Shortest round-trip decimal, in exponent form when very small or large; −0 prints as 0.
pub fn format_csv(value: f64) -> String {
    let value = value + 0.0;
    if value == 0.0 || (1e-4..1e15).contains(&value.abs()) || !value.is_finite() {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// The CSV text: one row per collocation point, unit-suffixed column names.
pub fn csv_text(solution: &Solution) -> String {
    let mut header = vec![
        "time_s".to_string(),
        "angle_rad".into(),
        "angular_velocity_rad_s".into(),
    ];
    for m in &solution.muscles {
        header.push(format!("{}_excitation", m.name));
        for state in &m.state_names {
            header.push(format!("{}_{state}", m.name));
        }
        if m.state_names.last().map(String::as_str) != Some("activation") {
            header.push(format!("{}_activation", m.name));
        }
        header.push(format!("{}_fiber_length_m", m.name));
        header.push(format!("{}_fiber_velocity_m_s", m.name));
        header.push(format!("{}_force_N", m.name));
    }
    header.extend(
        [
            "required_moment_Nm",
            "produced_moment_Nm",
            "passive_joint_torque_Nm",
            "reserve_moment_Nm",
        ]
        .map(String::from),
    );
    let mut text = header.join(",");
    text.push('\n');
    for j in 0..solution.times.len() {
        let mut row = vec![
            solution.times[j],
            solution.angle[j],
            solution.angular_velocity[j],
        ];
        for (i, m) in solution.muscles.iter().enumerate() {
            row.push(excitation_at(solution, i, j));
            for state in &m.states {
                row.push(state[j]);
            }
            if m.state_names.last().map(String::as_str) != Some("activation") {
                row.push(m.activation()[j]);
            }
            row.push(m.fiber_length[j]);
            row.push(m.fiber_velocity[j]);
            row.push(m.force[j]);
        }
        row.push(solution.required_moment[j]);
        row.push(solution.produced_moment[j]);
        row.push(solution.passive_torque[j]);
        row.push(solution.reserve_moment[j]);
        let fields: Vec<String> = row.iter().map(|&v| format_csv(v)).collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text
}

/// The `.sto` table: states (`/forceset/<m>/activation`, …), then controls
/// (`/forceset/<m>`, and `/forceset/reserve` for a reserve actuator).
pub fn sto_table(solution: &Solution) -> StoTable {
    let mut labels = Vec::new();
    for m in &solution.muscles {
        for (s, state) in m.state_names.iter().enumerate() {
            let name = if s + 1 == m.state_names.len() {
                "activation"
            } else {
                state.as_str()
            };
            labels.push(format!("/forceset/{}/{name}", m.name));
        }
    }
    let num_states = labels.len();
    for m in &solution.muscles {
        labels.push(format!("/forceset/{}", m.name));
    }
    let has_reserve = solution.reserve_moment.iter().any(|&r| r != 0.0);
    if has_reserve {
        labels.push("/forceset/reserve".into());
    }
    let rows = (0..solution.times.len())
        .map(|j| {
            let mut row: Vec<f64> = solution
                .muscles
                .iter()
                .flat_map(|m| m.states.iter().map(move |s| s[j]))
                .collect();
            row.extend((0..solution.muscles.len()).map(|i| excitation_at(solution, i, j)));
            if has_reserve {
                row.push(solution.reserve_moment[j]);
            }
            row
        })
        .collect();
    let header = vec![
        ("inDegrees".into(), "no".into()),
        (
            "num_controls".into(),
            (labels.len() - num_states).to_string(),
        ),
        ("num_derivatives".into(), "0".into()),
        ("num_iterations".into(), solution.iterations.to_string()),
        ("num_multipliers".into(), "0".into()),
        ("num_parameters".into(), "0".into()),
        ("num_slacks".into(), "0".into()),
        ("num_states".into(), num_states.to_string()),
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

/// The summary as pretty JSON.
pub fn summary_json(solution: &Solution) -> Result<String> {
    serde_json::to_string_pretty(&solution.summary())
        .map_err(|e| Error::NoSolution(format!("cannot encode the summary: {e}")))
}

/// Writes the files into `directory`: all three for a solved problem, only the summary
/// otherwise. Nothing is written if any file fails (or exists without `overwrite`).
pub fn write(solution: &Solution, directory: &Path, overwrite: bool) -> Result<Vec<PathBuf>> {
    let mut outputs = OutputSet::new(directory, overwrite)?;
    let name = &solution.name;
    if solution.status.name() == "solved" {
        outputs.stage(
            &format!("{name}_solution.csv"),
            csv_text(solution).as_bytes(),
        )?;
        let sto = sto_table(solution).to_text(&format!("{name}_solution"));
        outputs.stage(&format!("{name}_solution.sto"), sto.as_bytes())?;
    }
    outputs.stage(
        &format!("{name}_summary.json"),
        summary_json(solution)?.as_bytes(),
    )?;
    outputs.commit()
}

/// Colours cycled over the muscles of a figure.
const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];

/// A figure of the solution: excitation, activation and force per muscle against time, and the
/// moment balance (required, produced by the muscles, reserve).
pub fn solution_svg(solution: &Solution) -> String {
    let panel =
        |title: &str, y_label: &str, value: &dyn Fn(usize) -> (Vec<f64>, Vec<f64>)| LinePlot {
            title: title.to_string(),
            x_label: "time [s]".into(),
            y_label: y_label.to_string(),
            series: solution
                .muscles
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    let (x, y) = value(i);
                    Series {
                        name: m.name.clone(),
                        x,
                        y,
                        style: Style::line(PALETTE[i % PALETTE.len()]),
                    }
                })
                .collect(),
        };
    let times = solution.times.clone();
    let excitation = panel(&format!("{}: excitation", solution.name), "u", &|i| {
        let x = match solution.scheme {
            Scheme::Trapezoidal => solution.excitation_times.clone(),
            Scheme::HermiteSimpson => times.clone(),
        };
        (x, solution.muscles[i].excitation.clone())
    });
    let activation = panel("activation", "q", &|i| {
        (times.clone(), solution.muscles[i].activation().to_vec())
    });
    let force = panel("muscle force", "force [N]", &|i| {
        (times.clone(), solution.muscles[i].force.clone())
    });
    let line = |name: &str, y: &[f64], color: &str, dashed: bool| Series {
        name: name.to_string(),
        x: times.clone(),
        y: y.to_vec(),
        style: Style::Line {
            color: color.to_string(),
            width: 2.0,
            dashed,
        },
    };
    let mut moments = vec![
        line("required", &solution.required_moment, "#000000", false),
        line(
            "produced by the muscles",
            &solution.produced_moment,
            "#d62728",
            true,
        ),
    ];
    if solution.reserve_moment.iter().any(|&r| r != 0.0) {
        moments.push(line("reserve", &solution.reserve_moment, "#7f7f7f", false));
    }
    let balance = LinePlot {
        title: "moment balance".into(),
        x_label: "time [s]".into(),
        y_label: "moment [N·m]".into(),
        series: moments,
    };
    stack(&[excitation, activation, force, balance], 800.0, 260.0)
}

pub mod predictive;
