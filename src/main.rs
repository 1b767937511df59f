//! The `musco` command line: a thin binary-side layer over the library's problem loaders,
//! solvers and report writers (`src/cli/`, one file per subcommand).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
