//! exampleMocoInverse's walking problem (80 muscles, 29 coordinates, 0.48–1.61 s,
//! Hermite–Simpson): musco's median solve time beside an independent CasADi + IPOPT
//! transcription of the same discrete problem measured in the same run
//! (`tests/data/opensim-walking/walking_casadi.py`, exact Hessian, MUMPS; skipped when Python
//! with CasADi is not installed), the cost per halving of the mesh interval, and the peak
//! memory of the process.
//!
//! Run: `cargo bench --bench walking` (`-- --quick` for 1 run per case and no mesh study;
//! `-- --de-groote` adds MocoInverse's De Groote activation, which the interior-point method
//! solves in 1.5–2 s, 31–37 iterations, with three runs each: on MocoInverse's grid data beside
//! the twin, and the bundled problem from the user's IK and ID files).

use std::path::Path;
use std::process::Command;

use musco::ocp::{solve, Problem};

mod support;
use support::{last_line, median_seconds, root};

fn load(path: &Path) -> Problem {
    musco::ocp::problem::load(path).expect("the walking problem loads")
}

/// The peak resident memory of this process so far \[MB\] (Linux `VmHWM`).
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The CasADi twin's solve time \[s\] and objective, if Python with CasADi runs it; `args`
/// pick the variant (`--activation`, `--emg`). Otherwise why not: the last line the script
/// wrote to stderr (a missing module, say).
fn casadi(args: &[&str]) -> Result<(f64, f64), String> {
    let script = root().join("tests/data/opensim-walking/walking_casadi.py");
    let out = std::env::temp_dir().join(format!("musco_bench_walking_{}.csv", args.join("_")));
    let output = Command::new("python3")
        .arg(&script)
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .map_err(|e| format!("python3: {e}"))?;
    if !output.status.success() {
        return Err(last_line(&output.stderr));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let value = |key: &str| -> Result<f64, String> {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("# {key} = ")))
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| format!("no `# {key} = ` line in its output"))
    };
    Ok((value("solve_time_s")?, value("objective")?))
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let de_groote = std::env::args().any(|a| a == "--de-groote");
    let runs = if quick { 1 } else { 5 };
    let cases = [
        (
            "walking_grid_convex (first-order activation, one conic program)",
            root().join("tests/data/opensim-walking/walking_grid_convex.toml"),
            &["--activation", "first-order"][..],
        ),
        (
            "walking_grid_emg_convex (the same with EMG tracking)",
            root().join("tests/data/opensim-walking/walking_grid_emg_convex.toml"),
            &["--activation", "first-order", "--emg"][..],
        ),
        (
            "walking_grid (De Groote activation, interior point)",
            root().join("tests/data/opensim-walking/walking_grid.toml"),
            &["--activation", "de-groote-2016"][..],
        ),
        (
            "walking_grid_emg (the same with EMG tracking)",
            root().join("tests/data/opensim-walking/walking_grid_emg.toml"),
            &["--activation", "de-groote-2016", "--emg"][..],
        ),
        (
            "problems/walking-mocoinverse.toml (De Groote activation, from the user's IK and ID files)",
            root().join("problems/walking-mocoinverse.toml"),
            &["--activation", "de-groote-2016", "--no-twin"][..],
        ),
    ];
    for (title, path, twin) in cases {
        let nonlinear = twin.contains(&"de-groote-2016");
        if nonlinear && !de_groote {
            continue;
        }
        let problem = load(&path);
        let solution = solve(&problem).expect("solves");
        // A nonlinear solve takes seconds: 3 runs (1 with --quick).
        let runs = if nonlinear { runs.min(3) } else { runs };
        let median = median_seconds(runs, || {
            solve(&problem).expect("solves");
        });
        let iterations = match solution.interior_point_iterations() {
            Some(n) => format!("{n} interior-point iterations"),
            None => format!("{} Clarabel iterations", solution.iterations),
        };
        println!(
            "{title}: musco median {median:.3} s over {runs} runs, {} ({iterations}), J = {:.12e}",
            solution.status.name(),
            solution.objective
        );
        if twin.contains(&"--no-twin") {
            continue;
        }
        match casadi(twin) {
            Ok((seconds, objective)) => println!(
                "    CasADi + IPOPT (exact Hessian, MUMPS, tol 1e-12) in the same run: {seconds:.2} \
                 s in the solver, J = {objective:.12e}; musco takes {:.2}× its time",
                median / seconds
            ),
            Err(why) => println!("    CasADi + IPOPT: not run ({why})"),
        }
    }
    if !quick {
        // Cost per halving of the mesh interval (the bundled convex problem from the user's
        // IK and ID files).
        let path = root().join("problems/walking-mocoinverse-convex.toml");
        let mut previous: Option<f64> = None;
        for intervals in [57, 114, 228] {
            let mut problem = load(&path);
            problem.intervals = intervals;
            let median = median_seconds(3, || {
                solve(&problem).expect("solves");
            });
            let ratio = previous.map_or(String::new(), |p| {
                format!(", {:.2}× the coarser mesh", median / p)
            });
            println!(
                "walking-mocoinverse-convex, {intervals} intervals: median {median:.3} s{ratio}"
            );
            previous = Some(median);
        }
    }
    if let Some(mb) = peak_memory_mb() {
        println!("peak resident memory of the benchmark process: {mb:.0} MB");
    }
}
