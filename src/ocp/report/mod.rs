//! The output files of `musco solve`: `<name>_solution.csv`, `<name>_solution.sto` (Moco's
//! labels) and `<name>_summary.json`, staged into an [`crate::io::output::OutputSet`] that the
//! caller commits (with any other file of the problem, e.g. its figure) all-or-nothing.

use crate::error::{Error, Result};
use crate::io::output::OutputSet;
use crate::io::sto::StoTable;
use crate::ocp::model::muscle_block::{
    excitation_label, state_labels, tendon_force_derivative_label,
};
use crate::ocp::solution::{Coordinate, Solution};
use crate::ocp::status::SolveStatus;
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

/// The CSV column names of coordinate `c`'s value and speed, and of its balance (required,
/// produced by the muscles and the passive force, passive, actuators). One coordinate keeps
/// the joint's names (`angle_rad`, `required_moment_Nm`, …); several are prefixed with their
/// names, with N·m or N by their kind.
fn coordinate_columns(c: &Coordinate, only: bool) -> ([String; 2], [String; 4]) {
    let (value, speed, force) = if c.rotational {
        ("angle_rad", "angular_velocity_rad_s", "Nm")
    } else {
        ("position_m", "velocity_m_s", "N")
    };
    if only {
        let balance = [
            "required_moment_Nm",
            "produced_moment_Nm",
            "passive_joint_torque_Nm",
            "reserve_moment_Nm",
        ];
        return ([value, speed].map(String::from), balance.map(String::from));
    }
    let name = c.name();
    (
        [format!("{name}_{value}"), format!("{name}_{speed}")],
        ["required", "produced", "passive", "actuators"]
            .map(|what| format!("{name}_{what}_{force}")),
    )
}

/// Whose trajectory a [`Column`] of the solution is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// The time column.
    Time,
    /// Coordinate `i` of [`Solution::coordinates`].
    Coordinate(usize),
    /// Muscle `i` of [`Solution::muscles`].
    Muscle(usize),
}

/// One column of the solution CSV: its unit-suffixed header, whose trajectory it is, the
/// quantity without owner or unit (`excitation`, `activation`, a state's name,
/// `normalized_tendon_force`, `normalized_tendon_force_rate`, `fiber_length`,
/// `fiber_velocity`, `force`; for a coordinate `value`, `speed`, `required`, `produced`,
/// `passive`, `actuated`), and one value per collocation point.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The CSV header.
    pub name: String,
    /// Whose trajectory it is.
    pub owner: Owner,
    /// The quantity.
    pub quantity: String,
    /// One value per collocation point.
    pub values: Vec<f64>,
}

/// The columns of the solution CSV, in its order: time, the coordinates, per muscle its
/// excitation, states, activation, tendon force and rate (elastic tendon), fibre length and
/// velocity and force, then each coordinate's balance (prescribed kinematics).
pub fn columns(solution: &Solution) -> Vec<Column> {
    let only = solution.coordinates.len() == 1;
    let names: Vec<_> = solution
        .coordinates
        .iter()
        .map(|c| coordinate_columns(c, only))
        .collect();
    let column = |name: String, owner: Owner, quantity: &str, values: Vec<f64>| Column {
        name,
        owner,
        quantity: quantity.to_string(),
        values,
    };
    let mut out = vec![column(
        "time_s".into(),
        Owner::Time,
        "time",
        solution.times.clone(),
    )];
    for (i, (c, (kinematics, _))) in solution.coordinates.iter().zip(&names).enumerate() {
        let [value, speed] = kinematics.clone();
        out.push(column(
            value,
            Owner::Coordinate(i),
            "value",
            c.value.clone(),
        ));
        out.push(column(
            speed,
            Owner::Coordinate(i),
            "speed",
            c.speed.clone(),
        ));
    }
    let points = solution.times.len();
    for (i, m) in solution.muscles.iter().enumerate() {
        let owner = Owner::Muscle(i);
        let excitation = (0..points).map(|j| excitation_at(solution, i, j)).collect();
        out.push(column(
            format!("{}_excitation", m.name),
            owner,
            "excitation",
            excitation,
        ));
        for (state, values) in m.state_names.iter().zip(&m.states) {
            out.push(column(
                format!("{}_{state}", m.name),
                owner,
                state,
                values.clone(),
            ));
        }
        if m.state_names.last().map(String::as_str) != Some("activation") {
            out.push(column(
                format!("{}_activation", m.name),
                owner,
                "activation",
                m.activation().to_vec(),
            ));
        }
        if !m.normalized_tendon_force.is_empty() {
            out.push(column(
                format!("{}_normalized_tendon_force", m.name),
                owner,
                "normalized_tendon_force",
                m.normalized_tendon_force.clone(),
            ));
            out.push(column(
                format!("{}_normalized_tendon_force_rate_1_s", m.name),
                owner,
                "normalized_tendon_force_rate",
                m.tendon_force_rate.clone(),
            ));
        }
        out.push(column(
            format!("{}_fiber_length_m", m.name),
            owner,
            "fiber_length",
            m.fiber_length.clone(),
        ));
        out.push(column(
            format!("{}_fiber_velocity_m_s", m.name),
            owner,
            "fiber_velocity",
            m.fiber_velocity.clone(),
        ));
        out.push(column(
            format!("{}_force_N", m.name),
            owner,
            "force",
            m.force.clone(),
        ));
    }
    // The balanced coordinates (a model's coupled ones follow them and have no balance).
    for (i, (c, (_, balance))) in solution.coordinates.iter().zip(names).enumerate() {
        if c.required.is_empty() {
            continue;
        }
        let values = [&c.required, &c.produced, &c.passive, &c.actuated];
        let quantities = ["required", "produced", "passive", "actuated"];
        for ((name, quantity), values) in balance.into_iter().zip(quantities).zip(values) {
            out.push(column(name, Owner::Coordinate(i), quantity, values.clone()));
        }
    }
    out
}

/// The CSV text: one row per collocation point of the [`columns`], unit-suffixed column
/// names.
pub fn csv_text(solution: &Solution) -> String {
    let columns = columns(solution);
    let header: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
    let mut text = header.join(",");
    text.push('\n');
    for j in 0..solution.times.len() {
        let fields: Vec<String> = columns.iter().map(|c| format_csv(c.values[j])).collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text
}

/// The `.sto` table with Moco's labels and header keys: the states (the coordinate's value and
/// speed, `<path>/value|speed` — states of a skeleton, the prescribed data otherwise, as
/// MocoInverse puts its kinematics into its solution — then per muscle its activation states and
/// normalised tendon force), the controls (`/forceset/<m>`, and each coordinate actuator's
/// control, its generalized force over its optimal force), then the derivatives
/// (`/forceset/<m>/implicitderiv_normalized_tendon_force`), counted as Moco counts them.
pub fn sto_table(solution: &Solution) -> StoTable {
    let points = solution.times.len();
    let mut labels = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for coordinate in &solution.coordinates {
        labels.push(format!("{}/value", coordinate.label));
        labels.push(format!("{}/speed", coordinate.label));
        columns.push(coordinate.value.clone());
        columns.push(coordinate.speed.clone());
    }
    for m in &solution.muscles {
        let elastic = !m.normalized_tendon_force.is_empty();
        labels.extend(state_labels(&m.name, &m.state_names, elastic));
        columns.extend(m.states.iter().cloned());
        if elastic {
            columns.push(m.normalized_tendon_force.clone());
        }
    }
    let num_states = labels.len();
    for (i, m) in solution.muscles.iter().enumerate() {
        labels.push(excitation_label(&m.name));
        columns.push((0..points).map(|j| excitation_at(solution, i, j)).collect());
    }
    for actuator in &solution.actuators {
        labels.push(actuator.label.clone());
        columns.push(actuator.control.clone());
    }
    let num_controls = labels.len() - num_states;
    for m in &solution.muscles {
        if !m.tendon_force_rate.is_empty() {
            labels.push(tendon_force_derivative_label(&m.name));
            columns.push(m.tendon_force_rate.clone());
        }
    }
    let num_derivatives = labels.len() - num_states - num_controls;
    let rows = (0..points)
        .map(|j| columns.iter().map(|c| c[j]).collect())
        .collect();
    let iterations = solution
        .scp_iterations()
        .unwrap_or(solution.iterations as usize);
    let header = vec![
        ("inDegrees".into(), "no".into()),
        ("num_controls".into(), num_controls.to_string()),
        ("num_derivatives".into(), num_derivatives.to_string()),
        ("num_iterations".into(), iterations.to_string()),
        ("num_multipliers".into(), "0".into()),
        ("num_parameters".into(), "0".into()),
        ("num_slacks".into(), "0".into()),
        ("num_states".into(), num_states.to_string()),
        ("objective".into(), format!("{:.15e}", solution.objective)),
        ("status".into(), solution.status.name().into()),
        (
            "success".into(),
            (solution.status == SolveStatus::Solved).to_string(),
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
    serde_json::to_string_pretty(&solution.summary()).map_err(|e| Error::Serialization {
        what: "the summary".into(),
        message: e.to_string(),
    })
}

/// The files of a problem named `name`: solution CSV and `.sto` (written when solved) and the
/// summary JSON.
pub fn file_names(name: &str) -> [String; 3] {
    [
        format!("{name}_solution.csv"),
        format!("{name}_solution.sto"),
        format!("{name}_summary.json"),
    ]
}

/// Stages the files in `outputs`: all three for a solved problem, only the summary otherwise.
pub fn stage(solution: &Solution, outputs: &mut OutputSet) -> Result<()> {
    let name = &solution.name;
    let [csv, sto, summary] = file_names(name);
    if solution.status == SolveStatus::Solved {
        outputs.stage(&csv, csv_text(solution).as_bytes())?;
        let text = sto_table(solution).to_text(&format!("{name}_solution"));
        outputs.stage(&sto, text.as_bytes())?;
    }
    outputs.stage(&summary, summary_json(solution)?.as_bytes())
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
    // The moment balance (one prescribed coordinate), the actuators' forces (several), or
    // the coordinate a skeleton followed.
    let coordinate = &solution.coordinates[0];
    let last = if solution.coordinates.len() > 1 {
        LinePlot {
            title: "coordinate actuators (reserves, residuals)".into(),
            x_label: "time [s]".into(),
            y_label: "generalized force [N·m or N]".into(),
            series: solution
                .actuators
                .iter()
                .enumerate()
                .map(|(k, a)| Series {
                    name: a.label.trim_start_matches("/forceset/").to_string(),
                    x: times.clone(),
                    y: a.force().collect(),
                    style: Style::line(PALETTE[k % PALETTE.len()]),
                })
                .collect(),
        }
    } else if solution.has_moment_balance() {
        let mut moments = vec![
            line("required", &coordinate.required, "#000000", false),
            line(
                "produced by the muscles",
                &coordinate.produced,
                "#d62728",
                true,
            ),
        ];
        if coordinate.actuated.iter().any(|&r| r != 0.0) {
            moments.push(line("reserve", &coordinate.actuated, "#7f7f7f", false));
        }
        LinePlot {
            title: "moment balance".into(),
            x_label: "time [s]".into(),
            y_label: "moment [N·m]".into(),
            series: moments,
        }
    } else {
        let (name, unit) = if coordinate.rotational {
            ("angle", "angle [rad]")
        } else {
            ("position", "position [m]")
        };
        LinePlot {
            title: "coordinate".into(),
            x_label: "time [s]".into(),
            y_label: unit.into(),
            series: vec![line(name, &coordinate.value, "#000000", false)],
        }
    };
    stack(&[excitation, activation, force, last], 800.0, 260.0)
}
