//! `musco simulate PROBLEM.toml --out DIR`: forward simulation of a problem file (and of each
//! run of its sweep). Writes `DIR/<run>.csv` per run, `DIR/<name>_sweep.csv` for a sweep and
//! `DIR/<name>_summary.json`; `--json` prints one summary line per run to stdout.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::{exit_code, report_error, WorkArgs};
use musco::error::{Error, Result};
use musco::io::output::{self, OutputSet};
use musco::sim::summary::run_summaries;
use musco::sim::{output as sim_output, SimulationProblem, SimulationResult};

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
    output::check_directory(&args.out)?;
    if let Some(plots) = &args.plot {
        output::check_directory(plots)?;
    }
    let problem = SimulationProblem::load_with_limits(&args.problem, args.work.limits()?)?;
    let runs = problem.runs()?;
    // Outputs that may not be replaced are refused before the simulations run.
    let names = sim_output::file_names(&problem, &runs);
    output::check_files(&args.out, names.iter().map(String::as_str), args.force)?;
    let svg_names: Vec<String> = runs.iter().map(|r| format!("{}.svg", r.label)).collect();
    if let Some(plots) = &args.plot {
        output::check_files(plots, svg_names.iter().map(String::as_str), args.force)?;
    }
    let results = runs
        .iter()
        .map(|run| run.simulation.run())
        .collect::<Result<Vec<SimulationResult>>>()?;
    let lines = run_summaries(&problem, &runs, &results);
    let mut outputs = OutputSet::new(&args.out, args.force)?;
    sim_output::stage(&problem, &runs, &results, &mut outputs)?;
    // The figures go into their own directory but are committed with the rest: all or none.
    if let Some(directory) = &args.plot {
        for ((run, result), name) in runs.iter().zip(&results).zip(&svg_names) {
            let svg = sim_output::trajectory_svg(&run.label, &result.trajectory);
            outputs.stage_in(directory, name, svg.as_bytes())?;
        }
    }
    let written = outputs.commit()?;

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
