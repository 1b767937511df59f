//! The `musco` command line: a thin layer over the library. Each subcommand has its own file
//! with its `Args` and `run`; `run` returns the process exit code (0 success, 1 bad input,
//! 2 a computation that ran but did not succeed; 128 + the signal's number, 130 for Ctrl-C and
//! 143 for SIGTERM, when interrupted, see `interrupt`).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use musco::error::Error;

mod batch;
pub mod fit;
pub mod huxley;
#[cfg(unix)]
mod interrupt;
pub mod merge;
pub mod simulate;
pub mod solve;

/// musco: Hill-type muscle models, optimal control by direct collocation, parameter fitting.
#[derive(Debug, Parser)]
#[command(name = "musco", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Forward-simulate a muscle under a given excitation (twitch, pulse train, tetanus).
    Simulate(simulate::Args),
    /// Huxley's cross-bridge model: steady force-velocity curve, transients, energy, Hill fit.
    Huxley(huxley::Args),
    /// Identify Hill's constants a, b, F0 from force-velocity CSV files.
    Fit(fit::Args),
    /// Minimal-effort muscle excitations by direct collocation (convex problems on Clarabel,
    /// nonlinear and predictive ones by interior point and sequential convex programming).
    Solve(solve::Args),
    /// Join the `--summary` files of a batch's shards (`--shard K/N`) into the summary of the
    /// whole batch, as an unsharded run writes it.
    MergeSummaries(merge::Args),
}

// Shared by `solve` and `fit`, which name it from here (a subcommand file names no other).
pub use batch::{BatchArgs, Resumed};

/// The work budget shared by the subcommands that read problem files.
#[derive(Debug, Clone, clap::Args)]
pub struct WorkArgs {
    /// Raise every stated work budget (mesh intervals, integration steps) by FACTOR ≥ 1; a
    /// problem above a budget is refused with a message naming the key.
    #[arg(long, value_name = "FACTOR", default_value_t = 1.0)]
    pub max_work: f64,
}

impl WorkArgs {
    /// The budgets the flag asks for.
    pub fn limits(&self) -> musco::error::Result<musco::limits::Limits> {
        musco::limits::Limits::scaled(self.max_work)
    }
}

/// Exit status for bad input.
pub const EXIT_BAD_INPUT: u8 = 1;
/// Exit status for a computation that ran but did not succeed.
pub const EXIT_NOT_SOLVED: u8 = 2;

/// The exit status for `error`: [`EXIT_BAD_INPUT`] for bad input, [`EXIT_NOT_SOLVED`] for a
/// computation that ran but did not succeed (see [`Error::is_bad_input`]).
pub fn exit_code(error: &Error) -> ExitCode {
    ExitCode::from(if error.is_bad_input() {
        EXIT_BAD_INPUT
    } else {
        EXIT_NOT_SOLVED
    })
}

/// Parses the command line and runs the subcommand.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => {
            // Help and version go to stdout with status 0; a malformed command line is bad
            // input (status 1), not clap's default 2, which musco reserves for failed solves.
            let _ = error.print();
            return if error.use_stderr() {
                ExitCode::from(EXIT_BAD_INPUT)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    #[cfg(unix)]
    interrupt::install();
    match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Huxley(args) => huxley::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Solve(args) => solve::run(args),
        Command::MergeSummaries(args) => merge::run(args),
    }
}

/// Prints an error and its chain of causes to stderr (a cause the message already quotes, as
/// `path: reason` errors do, is not repeated).
pub fn report_error(error: &dyn std::error::Error) {
    eprintln!("error: {}", musco::error::describe(error));
}
