//! `musco huxley PROBLEM.toml --out DIR [--json] [--force]`: Huxley's cross-bridge model
//! (eqs. 3.7, 3.8). Writes the steady force-velocity curve, n(x) snapshots, energy rates, an
//! optional transient, and the Hill constants the rates imply (fitted by `musco::fit`, as
//! `musco fit DIR/force_velocity.csv` would).
use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;

use crate::cli::fit::hill_fit_json;
use crate::cli::{report_error, EXIT_BAD_INPUT, EXIT_NOT_SOLVED};
use crate::error::{Error, Result};
use crate::io::output::OutputSet;
use crate::io::problem_file;
use crate::muscle::crossbridge::{problem, HuxleyProblem, HuxleyReport};

/// Arguments of `musco huxley`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file (TOML).
    pub problem: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary to stdout instead of text.
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// Runs `musco huxley`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            report_error(&error);
            match error {
                Error::NoSolution(_) | Error::NonFinite { .. } => ExitCode::from(EXIT_NOT_SOLVED),
                _ => ExitCode::from(EXIT_BAD_INPUT),
            }
        }
    }
}

fn execute(args: &Args) -> Result<()> {
    let problem: HuxleyProblem = problem_file::load(&args.problem)?;
    let report = problem::run(&problem).map_err(|e| locate(e, args))?;
    let mut outputs = OutputSet::new(&args.out, args.force)?;
    let mut files = vec![
        "force_velocity.csv",
        "steady_state.csv",
        "steady_distributions.csv",
    ];
    outputs.stage("force_velocity.csv", &force_velocity_csv(&report)?)?;
    outputs.stage("steady_state.csv", &steady_state_csv(&report)?)?;
    outputs.stage(
        "steady_distributions.csv",
        &steady_distributions_csv(&report)?,
    )?;
    if report.transient.is_some() {
        outputs.stage("transient.csv", &transient_csv(&report)?)?;
        outputs.stage("snapshots.csv", &snapshots_csv(&report)?)?;
        files.extend(["transient.csv", "snapshots.csv"]);
    }
    let summary = summary(&report, &files);
    outputs.stage("summary.json", format!("{summary:#}\n").as_bytes())?;
    outputs.commit()?;
    if args.json {
        println!("{summary:#}");
    } else {
        let fit = &report.hill_fit;
        println!(
            "v_max = {} (closed form: {}), F0 = {}",
            report.curve.max_shortening_velocity,
            report
                .closed_form_max_velocity
                .map(|v| v.to_string())
                .unwrap_or_else(|| "n/a".into()),
            report.curve.isometric_force
        );
        // Half-widths of the symmetric t intervals.
        let half = |ci: [f64; 2]| 0.5 * (ci[1] - ci[0]);
        println!(
            "Hill fit (musco::fit; v in units of v_max, F in F0): a/F0 = {:.4} ± {:.4}, \
             b = {:.4} ± {:.4}, v0 = {:.4} ± {:.4}, F0 = {:.4} ± {:.4} (95 %), RMSE {:.2e}, \
             largest residual {:.2e}{}",
            fit.curvature.value,
            half(fit.curvature.ci95),
            fit.constants.b,
            half(fit.ci95[1]),
            fit.v0.value,
            half(fit.v0.ci95),
            fit.constants.f0,
            half(fit.ci95[2]),
            fit.rmse,
            report.hill_fit_max_residual(),
            if fit.identifiability.identifiable() {
                ""
            } else {
                " (not identifiable)"
            }
        );
        println!(
            "wrote {} and summary.json to {}",
            files.join(", "),
            args.out.display()
        );
    }
    Ok(())
}

/// Names the problem file, and the line of the key where it can be found, in a parameter
/// error.
fn locate(error: Error, args: &Args) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            let text = std::fs::read_to_string(&args.problem).unwrap_or_default();
            let key = field
                .rsplit('.')
                .next()
                .unwrap_or(&field)
                .split(['[', ' '])
                .next()
                .unwrap_or_default()
                .to_string();
            let lines: Vec<usize> = text
                .lines()
                .enumerate()
                .filter(|(_, line)| {
                    let line = line.trim_start().trim_start_matches('{').trim_start();
                    line.strip_prefix(key.as_str())
                        .is_some_and(|rest| rest.trim_start().starts_with('='))
                })
                .map(|(i, _)| i + 1)
                .collect();
            let location = match lines.as_slice() {
                [line] => format!("line {line} (key `{key}`): "),
                _ => String::new(),
            };
            Error::ProblemFile {
                path: args.problem.clone(),
                message: format!("{location}`{field}`: {reason}"),
            }
        }
        other => other,
    }
}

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
fn force_velocity_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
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

fn steady_state_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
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

fn steady_distributions_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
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

fn transient_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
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

fn snapshots_csv(report: &HuxleyReport) -> Result<Vec<u8>> {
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

fn summary(report: &HuxleyReport, files: &[&str]) -> serde_json::Value {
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
