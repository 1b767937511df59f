//! The files `musco huxley` writes: the steady curve, n(x) snapshots and the transient as CSV
//! text, and the JSON summary (with the Hill fit in the form of `musco fit --json`).

use serde_json::json;

use crate::error::{Error, Result};
use crate::fit::report::hill_fit_json;
use crate::huxley::HuxleyReport;
use crate::io::output::OutputSet;

fn csv_error(error: impl std::fmt::Display) -> Error {
    Error::NoSolution(format!("could not format CSV output: {error}"))
}

fn write_rows(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(header).map_err(csv_error)?;
    for row in rows {
        writer.write_record(&row).map_err(csv_error)?;
    }
    writer.into_inner().map_err(csv_error)
}

fn optional(value: Option<f64>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

/// `velocity,force`, normalised (v_s/v_max, F/F0), shortening positive: what `musco fit` reads.
pub fn force_velocity_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
    write_rows(
        &["velocity", "force"],
        report.curve.points.iter().map(|p| {
            vec![
                p.normalized_velocity.to_string(),
                p.normalized_force.to_string(),
            ]
        }),
    )
}

/// The steady curve with its closed form, energy rates and Zahalak's force, one row per point.
pub fn steady_state_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
    write_rows(
        &[
            "shortening_velocity",
            "normalized_velocity",
            "force",
            "normalized_force",
            "closed_form_normalized_force",
            "atp_rate",
            "normalized_atp_rate",
            "attachment_rate",
            "mechanical_power",
            "work_per_cycle",
            "zahalak_normalized_force",
        ],
        report
            .curve
            .points
            .iter()
            .zip(&report.closed_form_force)
            .zip(&report.zahalak_force)
            .map(|((p, closed), zahalak)| {
                vec![
                    p.shortening_velocity.to_string(),
                    p.normalized_velocity.to_string(),
                    p.force.to_string(),
                    p.normalized_force.to_string(),
                    optional(*closed),
                    p.energy.atp_rate.to_string(),
                    p.normalized_atp_rate.to_string(),
                    p.energy.attachment_rate.to_string(),
                    p.energy.mechanical_power.to_string(),
                    p.energy.work_per_cycle.to_string(),
                    zahalak.to_string(),
                ]
            }),
    )
}

/// The steady n(x) snapshots, one row per (velocity, cell).
pub fn steady_distributions_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
    write_rows(
        &[
            "normalized_velocity",
            "stretch",
            "attached",
            "closed_form_attached",
        ],
        report.steady_snapshots.iter().flat_map(|s| {
            (0..s.stretch.len()).map(move |j| {
                vec![
                    s.normalized_velocity.to_string(),
                    s.stretch[j].to_string(),
                    s.attached[j].to_string(),
                    optional(s.closed_form.as_ref().map(|c| c[j])),
                ]
            })
        }),
    )
}

/// The transient run with Zahalak's force, one row per sample (empty without a transient).
pub fn transient_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
    let Some(transient) = &report.transient else {
        return Ok(Vec::new());
    };
    write_rows(
        &[
            "time",
            "shortening_velocity",
            "shortening",
            "activation",
            "force",
            "normalized_force",
            "attached_amount",
            "atp_rate",
            "attachment_rate",
            "mechanical_power",
            "zahalak_normalized_force",
        ],
        transient
            .samples
            .iter()
            .zip(&report.zahalak_transient_force)
            .map(|(s, zahalak)| {
                vec![
                    s.time.to_string(),
                    s.shortening_velocity.to_string(),
                    s.shortening.to_string(),
                    s.activation.to_string(),
                    s.energy.force.to_string(),
                    s.normalized_force.to_string(),
                    s.attached_amount.to_string(),
                    s.energy.atp_rate.to_string(),
                    s.energy.attachment_rate.to_string(),
                    s.energy.mechanical_power.to_string(),
                    zahalak.to_string(),
                ]
            }),
    )
}

/// The transient's n(x) snapshots, one row per (time, cell) (empty without a transient).
pub fn snapshots_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
    let Some(transient) = &report.transient else {
        return Ok(Vec::new());
    };
    write_rows(
        &["time", "stretch", "attached"],
        transient.snapshots.iter().flat_map(|s| {
            (0..s.stretch.len()).map(move |j| {
                vec![
                    s.time.to_string(),
                    s.stretch[j].to_string(),
                    s.attached[j].to_string(),
                ]
            })
        }),
    )
}

/// The `summary.json` object (also `musco huxley --json`), naming the written `files`.
pub fn summary(report: &HuxleyReport, files: &[&str]) -> serde_json::Value {
    // The same fields as `musco fit --json` on force_velocity.csv, plus units and the largest
    // residual.
    let mut hill_fit = hill_fit_json(&report.hill_fit);
    if let serde_json::Value::Object(map) = &mut hill_fit {
        map.insert(
            "units".into(),
            json!("velocity in v_max, force in F0 (shortening points only)"),
        );
        map.insert("max_residual".into(), json!(report.hill_fit_max_residual()));
    }
    let zahalak_error = |lengthening: bool| {
        report
            .curve
            .points
            .iter()
            .zip(&report.zahalak_force)
            .filter(|(p, _)| (p.normalized_velocity < 0.0) == lengthening)
            .map(|(p, z)| (z - p.normalized_force).abs())
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e))))
    };
    json!({
        "max_shortening_velocity": report.curve.max_shortening_velocity,
        "closed_form_max_shortening_velocity": report.closed_form_max_velocity,
        "isometric_force": report.curve.isometric_force,
        "hill_fit": hill_fit,
        "zahalak_max_error_shortening": zahalak_error(false),
        "zahalak_max_error_lengthening": zahalak_error(true),
        "transient_final_normalized_force": report
            .transient
            .as_ref()
            .and_then(|t| t.samples.last())
            .map(|s| s.normalized_force),
        "files": files,
    })
}

/// Writes one CSV file of a report.
type CsvWriter = fn(&HuxleyReport) -> Result<Vec<u8>>;

/// The CSV files of a report and their writers, in the order they are written: the steady
/// curve, state and distributions, then (with a transient) its time series and snapshots.
const CSV_FILES: [(&str, CsvWriter); 5] = [
    ("force_velocity.csv", force_velocity_csv),
    ("steady_state.csv", steady_state_csv),
    ("steady_distributions.csv", steady_distributions_csv),
    ("transient.csv", transient_csv),
    ("snapshots.csv", snapshots_csv),
];

/// How many of [`CSV_FILES`] a report has.
fn csv_count(transient: bool) -> usize {
    if transient {
        5
    } else {
        3
    }
}

/// The names of a report's CSV files (`summary.json` besides), with or without a transient.
pub fn file_names(transient: bool) -> Vec<&'static str> {
    CSV_FILES[..csv_count(transient)]
        .iter()
        .map(|(name, _)| *name)
        .collect()
}

/// The CSV files of a report: names ([`file_names`]) and contents.
pub fn csv_files(report: &HuxleyReport) -> Result<Vec<(&'static str, Vec<u8>)>> {
    CSV_FILES[..csv_count(report.transient.is_some())]
        .iter()
        .map(|(name, write)| Ok((*name, write(report)?)))
        .collect()
}

/// Stages every file of the report in `outputs` ([`csv_files`] and `summary.json`), for the
/// caller to commit as one set.
pub fn stage(report: &HuxleyReport, outputs: &mut OutputSet) -> Result<()> {
    let files = csv_files(report)?;
    for (name, contents) in &files {
        outputs.stage(name, contents)?;
    }
    let names: Vec<&str> = files.iter().map(|(name, _)| *name).collect();
    let summary = summary(report, &names);
    outputs.stage("summary.json", format!("{summary:#}\n").as_bytes())
}
