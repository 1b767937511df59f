//! The `musco` binary: see [`musco::cli`].
fn main() -> std::process::ExitCode {
    musco::cli::main()
}
