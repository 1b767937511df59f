//! The `musco` command line: a thin layer over the library. Each subcommand has its own file
//! with its `Args` and `run`; `run` returns the process exit code (0 success, 1 bad input,
//! 2 a computation that ran but did not succeed).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    /// Minimal-effort muscle excitations by direct collocation (a convex conic program).
    Solve(solve::Args),
}

/// Exit status for bad input.
pub const EXIT_BAD_INPUT: u8 = 1;
/// Exit status for a computation that ran but did not succeed.
pub const EXIT_NOT_SOLVED: u8 = 2;

/// Parses the command line and runs the subcommand.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Solve(args) => solve::run(args),
    }
}

/// Prints an error and its chain of causes to stderr.
pub fn report_error(error: &dyn std::error::Error) {
    eprintln!("error: {error}");
    let mut source = error.source();
    while let Some(cause) = source {
        eprintln!("  caused by: {cause}");
        source = cause.source();
    }
}
