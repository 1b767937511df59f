//! `musco huxley PROBLEM.toml --out DIR [--json] [--force]`: Huxley's cross-bridge model
//! (eqs. 3.7, 3.8). Writes the steady force-velocity curve, n(x) snapshots, energy rates, an
//! optional transient, and the Hill constants the rates imply (fitted by `musco::fit`, as
//! `musco fit DIR/force_velocity.csv` would).
use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::{exit_code, report_error, WorkArgs};
use musco::error::{fixed, number, Result};
use musco::huxley::output::{file_names, stage, summary};
use musco::huxley::{locate, run as run_problem, HuxleyProblem};
use musco::io::output::{self, OutputSet};
use musco::io::problem_file;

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
    /// The work budget.
    #[command(flatten)]
    pub work: WorkArgs,
}

/// Runs `musco huxley`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            report_error(&error);
            exit_code(&error)
        }
    }
}

fn execute(args: &Args) -> Result<()> {
    output::check_directory(&args.out)?;
    let mut problem: HuxleyProblem = problem_file::load(&args.problem)?;
    problem.limits = args.work.limits()?;
    // Outputs that may not be replaced are refused before the model runs.
    let files = file_names(problem.transient.is_some());
    output::check_files(
        &args.out,
        files.iter().copied().chain(["summary.json"]),
        args.force,
    )?;
    let report = run_problem(&problem).map_err(|e| locate(e, &args.problem))?;
    let mut outputs = OutputSet::new(&args.out, args.force)?;
    stage(&report, &mut outputs)?;
    let summary = summary(&report, &files);
    outputs.commit()?;
    if args.json {
        println!("{summary:#}");
    } else {
        let fit = &report.hill_fit;
        println!(
            "v_max = {} (closed form: {}), F0 = {}",
            number(report.curve.max_shortening_velocity),
            report
                .closed_form_max_velocity
                .map(number)
                .unwrap_or_else(|| "n/a".into()),
            number(report.curve.isometric_force)
        );
        // Half-widths of the symmetric t intervals.
        let half = |ci: [f64; 2]| 0.5 * (ci[1] - ci[0]);
        println!(
            "Hill fit (musco::fit; v in units of v_max, F in F0): a/F0 = {} ± {}, \
             b = {} ± {}, v0 = {} ± {}, F0 = {} ± {} (95 %), RMSE {:.2e}, \
             largest residual {:.2e}{}",
            fixed(fit.curvature.value, 4),
            fixed(half(fit.curvature.ci95), 4),
            fixed(fit.constants.b, 4),
            fixed(half(fit.ci95[1]), 4),
            fixed(fit.v0.value, 4),
            fixed(half(fit.v0.ci95), 4),
            fixed(fit.constants.f0, 4),
            fixed(half(fit.ci95[2]), 4),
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
