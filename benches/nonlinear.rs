//! Every bundled nonlinear problem (interior point; for switching dynamics on held branches,
//! the trust-region SCP taking over where they do not settle) beside its independent CasADi + IPOPT twin (`tests/data/*_casadi.py`: the same
//! discrete problem, exact Hessian, MUMPS), measured in the same run: musco's median wall time
//! of `solve` (as `benches/walking.rs` measures it), its iterations and KKT residual, the twin's median
//! time of the call `solver(...)` (expressions and `nlpsol` not included) at IPOPT tolerance
//! 1e-12 and at 1e-9, and the ratio. Also the rigid-tendon De Groote elbow at 400 intervals
//! (issue 12's sizes), and both sizes with its first three muscles. The twins run through
//! `python3`; without Python and CasADi their columns read "not run".
//!
//! The Winters–Stark twins find the switch piece by piece (several IPOPT runs; their time is
//! the sum, see tests/data/README.md). The two walking problems with De Groote activation (a
//! few seconds each): `cargo bench --bench walking -- --de-groote`.
//!
//! Run: `cargo bench --bench nonlinear` (5 runs each; `-- --quick` for 1; any other argument
//! keeps only the problems whose file name contains it, e.g. `-- de_groote`).

use std::process::Command;

use musco::ocp::{solve, Problem};

mod support;
use support::{last_line, median_seconds, root};

/// What a twin's `--time` run reports.
struct TwinTiming {
    /// Median time of `solver(...)` at tol 1e-12 and 1e-9 \[s\].
    seconds: [f64; 2],
    /// IPOPT iterations at the two tolerances.
    iterations: [f64; 2],
    /// The objective at tol 1e-12.
    objective: f64,
}

/// Runs `python3 tests/data/<script> --time --repeat <runs> <args>`; otherwise why it did
/// not run: the last line the script wrote to stderr (CasADi missing, say).
fn twin(script: &str, args: &[&str], runs: usize) -> Result<TwinTiming, String> {
    let output = Command::new("python3")
        .arg(root().join("tests/data").join(script))
        .arg("--time")
        .arg("--repeat")
        .arg(runs.to_string())
        .args(args)
        .current_dir(root().join("tests/data"))
        .output()
        .map_err(|e| format!("python3: {e}"))?;
    if !output.status.success() {
        return Err(last_line(&output.stderr));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let value = |key: &str| -> Result<f64, String> {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("# {key} = ")))
            .and_then(|v| v.trim().parse().ok())
            .ok_or_else(|| format!("no `# {key} = ` line in its output"))
    };
    Ok(TwinTiming {
        seconds: [value("solve_time_s")?, value("solve_time_tol1e-9_s")?],
        iterations: [value("iterations")?, value("iterations_tol1e-9")?],
        objective: value("objective")?,
    })
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let runs = if quick { 1 } else { 5 };
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    // (problem file, intervals override, twin script, its arguments); the De Groote elbow also
    // with its first three muscles (the flexors: issue 12's three-muscle measurement).
    let cases: [(&str, Option<usize>, &str, &[&str]); 11] = [
        ("hanging-mass.toml", None, "hanging_mass_casadi.py", &[]),
        (
            "hanging-mass-compliant.toml",
            None,
            "hanging_mass_compliant_casadi.py",
            &[],
        ),
        (
            "hanging-mass-free-time.toml",
            None,
            "hanging_mass_free_time_casadi.py",
            &[],
        ),
        (
            "elbow-point-to-point.toml",
            None,
            "elbow_point_to_point_casadi.py",
            &[],
        ),
        (
            "elbow-point-to-point-winters-stark.toml",
            None,
            "elbow_point_to_point_winters_stark_casadi.py",
            &[],
        ),
        (
            "elbow_winters_stark_asymmetric.toml",
            None,
            "elbow_winters_stark_asymmetric_casadi.py",
            &[],
        ),
        (
            "elbow_compliant_tendon.toml",
            None,
            "elbow_compliant_tendon_casadi.py",
            &[],
        ),
        (
            "elbow_de_groote_activation.toml",
            None,
            "elbow_de_groote_activation_casadi.py",
            &["--intervals", "50"],
        ),
        (
            "elbow_de_groote_activation.toml",
            Some(400),
            "elbow_de_groote_activation_casadi.py",
            &["--intervals", "400"],
        ),
        (
            "elbow_de_groote_activation.toml",
            Some(50),
            "elbow_de_groote_activation_casadi.py",
            &["--intervals", "50", "--muscles", "3"],
        ),
        (
            "elbow_de_groote_activation.toml",
            Some(400),
            "elbow_de_groote_activation_casadi.py",
            &["--intervals", "400", "--muscles", "3"],
        ),
    ];
    println!(
        "musco: median of {runs} solves; IPOPT: median of {runs} calls solver(...), tol 1e-12 \
         (1e-9); ratio = musco / IPOPT"
    );
    println!(
        "{:<56} {:>9} {:>4} {:>8} {:>17} {:>16} {:>16} {:>9} {:>10} {:>9}",
        "problem",
        "musco [s]",
        "its",
        "KKT",
        "musco J",
        "IPOPT 1e-12 [s]",
        "IPOPT 1e-9 [s]",
        "ratio",
        "ratio 1e-9",
        "ΔJ/J"
    );
    for (file, intervals, script, args) in cases {
        if !filters.is_empty() && !filters.iter().any(|f| file.contains(f.as_str())) {
            continue;
        }
        let mut problem: Problem =
            musco::ocp::problem::load(&root().join("problems").join(file)).expect("loads");
        if let Some(n) = intervals {
            problem.intervals = n;
        }
        let three = args.contains(&"--muscles");
        if three {
            problem.muscles.truncate(3);
        }
        let solution = solve(&problem).expect("solves");
        let median = median_seconds(runs, || {
            solve(&problem).expect("solves");
        });
        let label = format!(
            "{} ({} intervals{})",
            file.trim_end_matches(".toml"),
            problem.intervals,
            if three { ", 3 muscles" } else { "" }
        );
        let scp = solution
            .scp_iterations()
            .map_or("-".to_string(), |n| n.to_string());
        let kkt = solution
            .kkt_residual
            .map_or("-".to_string(), |k| format!("{k:.1e}"));
        let head = format!(
            "{label:<56} {median:>9.4} {scp:>4} {kkt:>8} {:>17.10e}",
            solution.objective
        );
        match twin(script, args, runs) {
            Ok(t) => println!(
                "{head} {:>10.4} ({:>3}) {:>10.4} ({:>3}) {:>8.2}× {:>9.2}× {:>9.1e}",
                t.seconds[0],
                t.iterations[0],
                t.seconds[1],
                t.iterations[1],
                median / t.seconds[0],
                median / t.seconds[1],
                (solution.objective - t.objective) / t.objective
            ),
            Err(why) => println!("{head} CasADi + IPOPT: not run ({why})"),
        }
    }
    println!(
        "walking-mocoinverse, walking-mocoinverse-emg (De Groote, 80 muscles): a few seconds \
         each; `cargo bench --bench walking -- --de-groote`"
    );
}
