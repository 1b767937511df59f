//! `musco solve` on predictive problem files (solved by SCP): outputs, summary keys, errors.

use std::path::{Path, PathBuf};
use std::process::Command;

fn musco() -> Command {
    Command::new(env!("CARGO_BIN_EXE_musco"))
}

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name)
}

#[test]
fn hanging_mass_writes_csv_sto_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let output = musco()
        .args([
            "solve",
            bundled("hanging-mass.toml").to_str().unwrap(),
            "--json",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["status"], "solved");
    let objective = summary["objective"].as_f64().unwrap();
    assert!(
        (objective - 0.0161243963).abs() < 1e-6 * 0.0161243963,
        "{objective}"
    );
    for key in [
        "scp_iterations",
        "kkt_residual",
        "max_defect",
        "solve_time_s",
        "mesh_intervals",
    ] {
        assert!(summary.get(key).is_some(), "missing {key}");
    }
    assert!(summary["kkt_residual"].as_f64().unwrap() <= 1e-8);
    // The interior point solves it alone: every iteration is one of its steps.
    let iterations = summary["scp_iterations"].as_u64().unwrap();
    assert!(iterations > 0);
    assert_eq!(
        summary["interior_point_iterations"].as_u64(),
        Some(iterations)
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!("{iterations} interior-point iterations")),
        "{stderr}"
    );
    let sto = std::fs::read_to_string(dir.path().join("hanging-mass_solution.sto")).unwrap();
    let labels = sto
        .lines()
        .skip_while(|l| *l != "endheader")
        .nth(1)
        .unwrap();
    assert_eq!(
        labels,
        "time\t/jointset/slider/position/value\t/jointset/slider/position/speed\t/forceset/muscle/activation\t/forceset/muscle"
    );
    let csv = std::fs::read_to_string(dir.path().join("hanging-mass_solution.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 101,
        "header and the 2N + 1 collocation points"
    );
}

#[test]
fn the_trust_region_counts_its_iterations_as_scp_iterations() {
    let dir = tempfile::tempdir().unwrap();
    let output = musco()
        .args([
            "solve",
            bundled("hanging-mass.toml").to_str().unwrap(),
            "--set",
            "solver.scp.method=trust-region",
            "--json",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let iterations = summary["scp_iterations"].as_u64().unwrap();
    assert!(iterations > 0);
    assert_eq!(summary["interior_point_iterations"].as_u64(), Some(0));
    assert!(
        stderr.contains(&format!("{iterations} SCP iterations,")),
        "{stderr}"
    );
    // One entry per iteration; the trust region starts with a Clarabel subproblem (its
    // Newton end game takes none).
    let qp = summary["qp_iterations"].as_array().unwrap();
    assert_eq!(qp.len() as u64, iterations);
    assert!(qp[0].as_u64().unwrap() > 0, "{qp:?}");
}

#[test]
fn unknown_key_in_a_predictive_problem_names_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("hanging-mass.toml"))
        .unwrap()
        .replace("mass = 0.5", "mas = 0.5");
    let path = dir.path().join("p.toml");
    std::fs::write(&path, &text).unwrap();
    let output = musco()
        .args(["solve", path.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let line = text.lines().position(|l| l.starts_with("mas = ")).unwrap() + 1;
    assert!(
        stderr.contains("p.toml")
            && stderr.contains("mas")
            && stderr.contains(&format!("line {line}")),
        "{stderr}"
    );
    assert!(!dir
        .path()
        .join("out")
        .join("hanging-mass_summary.json")
        .exists());
}

#[test]
fn out_of_bounds_boundary_value_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("hanging-mass.toml"))
        .unwrap()
        .replace(
            "initial = 0.15, final = 0.13",
            "initial = 0.25, final = 0.13",
        );
    let path = dir.path().join("p.toml");
    std::fs::write(&path, &text).unwrap();
    let output = musco()
        .args(["solve", path.to_str().unwrap(), "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("skeleton.position.initial"), "{stderr}");
}

#[test]
fn solve_plot_writes_one_svg_per_solved_problem() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let output = musco()
        .args([
            "solve",
            bundled("elbow_reserve.toml").to_str().unwrap(),
            "--out",
        ])
        .arg(dir.path().join("out"))
        .arg("--plot")
        .arg(&plots)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let svg = std::fs::read_to_string(plots.join("elbow_reserve_solution.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for text in [
        "excitation",
        "activation",
        "muscle force",
        "moment balance",
        "reserve",
    ] {
        assert!(svg.contains(text), "missing {text}");
    }
}

#[test]
fn set_overrides_apply_to_predictive_problems() {
    let dir = tempfile::tempdir().unwrap();
    let output = musco()
        .args([
            "solve",
            bundled("hanging-mass.toml").to_str().unwrap(),
            "--json",
            "--set",
            "mesh.intervals=20",
            "--set",
            "solver.initial_guess=forward-simulation",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["mesh_intervals"], 20);
    assert_eq!(summary["status"], "solved");
    // An unknown key is named, and nothing is solved.
    let output = musco()
        .args([
            "solve",
            bundled("hanging-mass.toml").to_str().unwrap(),
            "--set",
            "solver.mesh_intervalz=20",
            "--out",
        ])
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("mesh_intervalz"), "{stderr}");
    assert!(!dir.path().join("bad").exists());
}

#[test]
fn bad_free_final_time_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("hanging-mass-free-time.toml")).unwrap();
    for (bad, named) in [
        (
            "free_final_time = { lower = 0.6, upper = 0.1 }",
            "free_final_time.upper",
        ),
        (
            "free_final_time = { lower = 0.1, upper = 0.2 }",
            "final_time",
        ),
        (
            "free_final_time = { lower = 0.1, upper = 0.6, weigth = 1.0 }",
            "weigth",
        ),
    ] {
        let edited = text.replace("free_final_time = { lower = 0.1, upper = 0.6 }", bad);
        assert_ne!(edited, text);
        let file = dir.path().join("free.toml");
        std::fs::write(&file, edited).unwrap();
        let output = musco()
            .args(["solve", file.to_str().unwrap(), "--out"])
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        assert_eq!(output.status.code(), Some(1), "{bad}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains(named) && stderr.contains("line"),
            "{bad}: {stderr}"
        );
        assert!(!dir.path().join("out").exists());
    }
}
