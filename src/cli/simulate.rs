//! `musco simulate`.
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `musco simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file (TOML).
    pub problem: PathBuf,
}

/// Runs `musco simulate`.
pub fn run(_args: Args) -> ExitCode {
    ExitCode::SUCCESS
}
