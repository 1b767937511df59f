//! Loads a bundled problem, solves it and prints each muscle's excitation over time.
//!
//! Run: `cargo run --release --example solve_elbow [PROBLEM.toml]` (default
//! `problems/elbow_effort.toml`).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let path = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_effort.toml")
        });
    let solved = musco::ocp::problem::load(&path).and_then(|problem| musco::solve(&problem));
    let solution = match solved {
        Ok(solution) => solution,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::from(1);
        }
    };
    println!(
        "{}: {} with objective {:.6e} (max defect {:.1e})",
        solution.name,
        solution.status.name(),
        solution.objective,
        solution.max_defect
    );
    let names: Vec<&str> = solution.muscles.iter().map(|m| m.name.as_str()).collect();
    println!("time_s,{}", names.join(","));
    // Excitations are per collocation point (Hermite–Simpson) or per mesh interval
    // (trapezoidal, held over the interval from `excitation_times`).
    for (k, t) in solution.excitation_times.iter().enumerate() {
        let row: Vec<String> = solution
            .muscles
            .iter()
            .map(|m| format!("{:.4}", m.excitation[k]))
            .collect();
        println!("{t:.4},{}", row.join(","));
    }
    ExitCode::SUCCESS
}
