//! `musco simulate PROBLEM.toml --out DIR`: forward simulation of a problem file (and of each
//! run of its sweep). Writes `DIR/<run>.csv` per run, `DIR/<name>_sweep.csv` for a sweep and
//! `DIR/<name>_summary.json`; `--json` prints one summary line per run to stdout.

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;

use crate::cli::{exit_code, report_error, WorkArgs};
use musco::error::{Error, Result};
use musco::io::output::OutputSet;
use musco::sim::{output, SimulationProblem, SimulationResult, Summary};

/// Arguments of `musco simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file (TOML), e.g. problems/twitch.toml.
    pub problem: PathBuf,
    /// Directory for the results (created if missing).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Print one JSON summary line per run to stdout.
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing result files.
    #[arg(long)]
    pub force: bool,
    /// Also write an SVG figure per run (excitation, activation, forces, fibre length) into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// The work budget.
    #[command(flatten)]
    pub work: WorkArgs,
}

/// One run's line of `--json` output and of the summary file.
#[derive(Debug, Serialize)]
struct RunSummary<'a> {
    name: &'a str,
    run: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    swept_parameter: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    swept_value: Option<f64>,
    #[serde(flatten)]
    summary: &'a Summary,
    /// Relative change of the force when the step is halved.
    step_change: f64,
}

/// Runs `musco simulate`.
pub fn run(args: Args) -> ExitCode {
    match simulate(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            report_error(&error);
            exit_code(&error)
        }
    }
}

fn simulate(args: &Args) -> Result<()> {
    let problem = SimulationProblem::load_with_limits(&args.problem, args.work.limits()?)?;
    let runs = problem.runs()?;
    let results = runs
        .iter()
        .map(|run| run.simulation.run())
        .collect::<Result<Vec<SimulationResult>>>()?;
    let parameter = problem.sweep.as_ref().map(|s| s.parameter.key());
    let lines: Vec<RunSummary> = runs
        .iter()
        .zip(&results)
        .map(|(run, result)| RunSummary {
            name: &problem.name,
            run: &run.label,
            swept_parameter: parameter,
            swept_value: run.value,
            summary: &result.summary,
            step_change: result.step_change,
        })
        .collect();

    let mut outputs = OutputSet::new(&args.out, args.force)?;
    for (run, result) in runs.iter().zip(&results) {
        outputs.stage(
            &format!("{}.csv", run.label),
            &output::trajectory_csv(&result.trajectory)?,
        )?;
    }
    if let Some(sweep) = &problem.sweep {
        outputs.stage(
            &format!("{}_sweep.csv", problem.name),
            &output::sweep_csv(sweep.parameter.key(), &runs, &results)?,
        )?;
    }
    let json = serde_json::to_vec_pretty(&lines).map_err(|e| Error::Serialization {
        what: "the summary".into(),
        message: e.to_string(),
    })?;
    outputs.stage(&format!("{}_summary.json", problem.name), &json)?;
    let mut plots = match &args.plot {
        Some(directory) => {
            let mut plots = OutputSet::new(directory, args.force)?;
            for (run, result) in runs.iter().zip(&results) {
                let svg = output::trajectory_svg(&run.label, &result.trajectory);
                plots.stage(&format!("{}.svg", run.label), svg.as_bytes())?;
            }
            Some(plots)
        }
        None => None,
    };
    let mut written = outputs.commit()?;
    if let Some(plots) = plots.take() {
        written.extend(plots.commit()?);
    }

    for line in &lines {
        if args.json {
            let text = serde_json::to_string(line).map_err(|e| Error::Serialization {
                what: "the summary".into(),
                message: e.to_string(),
            })?;
            println!("{text}");
        } else {
            println!(
                "{}: peak force {:.4} N at {:.4} s after onset, final force {:.4} N{}",
                line.run,
                line.summary.peak_force,
                line.summary.time_to_peak,
                line.summary.final_force,
                line.summary
                    .ripple
                    .map(|r| format!(
                        ", ripple {:.3} % of the mean {:.4} N",
                        100.0 * r.fraction,
                        r.mean_force
                    ))
                    .unwrap_or_default()
            );
        }
        if line.step_change > 1e-4 {
            eprintln!(
                "warning: {}: halving the step changes the force by {:.2e} (relative); \
                 consider a smaller simulation.step",
                line.run, line.step_change
            );
        }
    }
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
