//! Issue 14: a table of `problems/elbow_effort.toml`'s own motion over exactly its mesh
//! (0–1 s) must pose the same problem as the formula. The natural spline's invented θ̈ = 0 at
//! the table's ends made the periodic problem infeasible and the free one's objective 62 % too
//! high; not-a-knot end conditions (de Boor 1978) take θ̈ there from the data.

use std::path::{Path, PathBuf};

use musco::ocp::SolveStatus;

const FORMULA_KINEMATICS: &str = "[kinematics]
kind = \"fourier\"          # θ = 65° − 35°·cos(2πt/1 s)
period = 1.0
mean = 65.0
cosine = [-35.0]
";

fn elbow_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_effort.toml");
    std::fs::read_to_string(path).unwrap()
}

/// The elbow problem with `boundary` ("periodic" or "free"), driven by the formula or by a
/// table of it sampled at `rows` points over exactly 0–1 s.
fn write_problem(dir: &Path, boundary: &str, rows: Option<usize>) -> PathBuf {
    let mut text = elbow_text();
    assert!(text.contains(FORMULA_KINEMATICS));
    assert!(text.contains("[boundary]\nkind = \"periodic\""));
    text = text.replace(
        "[boundary]\nkind = \"periodic\"",
        &format!("[boundary]\nkind = \"{boundary}\""),
    );
    let name = match rows {
        Some(rows) => {
            let mut csv = String::from("time,elbow_flexion\n");
            for i in 0..rows {
                let t = i as f64 / (rows - 1) as f64;
                let angle = 65.0 - 35.0 * (2.0 * std::f64::consts::PI * t).cos();
                csv.push_str(&format!("{t:.17},{angle:.17}\n"));
            }
            std::fs::write(dir.join("motion.csv"), csv).unwrap();
            text = text.replace(
                FORMULA_KINEMATICS,
                "[kinematics]\nkind = \"table\"\nfile = \"motion.csv\"\ncolumn = \"elbow_flexion\"\n",
            );
            format!("table-{boundary}.toml")
        }
        None => format!("formula-{boundary}.toml"),
    };
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn objective(path: &Path) -> (f64, Vec<String>) {
    let problem = musco::ocp::problem::load(path).unwrap();
    let solution = musco::solve(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved, "{}", path.display());
    // The solution carries the problem's warnings (a mesh reaching a table's end).
    (solution.objective, solution.warnings)
}

fn check(boundary: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (formula, none) = objective(&write_problem(dir.path(), boundary, None));
    assert!(none.is_empty());
    let (table, warnings) = objective(&write_problem(dir.path(), boundary, Some(201)));
    eprintln!("{boundary}: formula {formula:.10e}, table {table:.10e}");
    assert!(
        (table - formula).abs() < 1e-4 * formula,
        "{boundary}: table {table} vs formula {formula}"
    );
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("motion.csv") || warnings[0].contains("kinematics"));
}

#[test]
fn a_periodic_table_of_the_formula_gives_the_formula_objective() {
    check("periodic");
}

#[test]
fn a_free_table_of_the_formula_gives_the_formula_objective() {
    check("free");
}
