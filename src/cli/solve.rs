//! `musco solve`: minimal-effort excitations by direct collocation on Clarabel.
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::{report_error, EXIT_BAD_INPUT, EXIT_NOT_SOLVED};
use crate::ocp::{self, report, SolveStatus};

/// Arguments of `musco solve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file (TOML, see docs/problem-format.md).
    pub problem: PathBuf,
    /// Output directory for `<name>_solution.csv`, `<name>_solution.sto`, `<name>_summary.json`.
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// Show the solver's iterations.
    #[arg(long)]
    pub verbose: bool,
}

/// Runs `musco solve`.
pub fn run(args: Args) -> ExitCode {
    let mut problem = match ocp::load(&args.problem) {
        Ok(problem) => problem,
        Err(error) => {
            report_error(&error);
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    problem.solver.verbose |= args.verbose;
    let solution = match ocp::solve(&problem) {
        Ok(solution) => solution,
        Err(error) => {
            report_error(&error);
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Err(error) = report::write(&solution, &args.out, args.force) {
        report_error(&error);
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if args.json {
        match report::summary_json(&solution) {
            Ok(json) => {
                // A closed pipe (e.g. `| head`) is not an error of the solve.
                let _ = writeln!(std::io::stdout(), "{json}");
            }
            Err(error) => report_error(&error),
        }
    } else if solution.status == SolveStatus::Solved {
        eprintln!(
            "{}: {} (objective {:.6e}, {} iterations, {:.3} s; max defect {:.1e}, max moment error {:.1e} N·m)",
            solution.name,
            solution.status.name(),
            solution.objective,
            solution.iterations,
            solution.solve_time + solution.assembly_time,
            solution.max_defect,
            solution.max_moment_error
        );
    } else {
        eprintln!(
            "{}: {} after {} iterations",
            solution.name,
            solution.status.name(),
            solution.iterations
        );
    }
    for warning in &solution.warnings {
        eprintln!("{}: warning: {warning}", solution.name);
    }
    if let Some(diagnosis) = &solution.diagnosis {
        eprintln!("{}: infeasible: {diagnosis}", solution.name);
    }
    if solution.status == SolveStatus::Solved {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_NOT_SOLVED)
    }
}
