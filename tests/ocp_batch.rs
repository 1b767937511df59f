//! Batches: several problems solved in parallel, outputs identical to single runs, a summary
//! row per problem, `--set` overrides (by index or by muscle name), and their errors.
mod ocp_support;

use std::path::Path;
use std::process::Command;

use ocp_support::problems_dir;

fn musco(args: &[&str]) -> (i32, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(args)
        .output()
        .unwrap();
    (
        output.status.code().unwrap(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn copy_problem(name: &str, directory: &Path) {
    std::fs::copy(problems_dir().join(name), directory.join(name)).unwrap();
}

#[test]
fn batch_matches_single_runs_and_writes_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in");
    std::fs::create_dir(&inputs).unwrap();
    for name in [
        "elbow_effort.toml",
        "elbow_minmax.toml",
        "elbow_infeasible_heavy_load.toml",
    ] {
        copy_problem(name, &inputs);
    }
    let out = dir.path().join("out");
    let summary = dir.path().join("summary.csv");
    let (code, stderr) = musco(&[
        "solve",
        inputs.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    // One problem is infeasible: the batch ran but did not fully succeed.
    assert_eq!(code, 2, "{stderr}");
    let text = std::fs::read_to_string(&summary).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 4, "{text}");
    assert!(rows[1].contains(",elbow_effort,solved,"));
    assert!(rows[2].contains(",elbow_infeasible_heavy_load,infeasible,"));
    assert!(rows[2].contains("the flexors (biceps_long) can deliver at most"));
    assert!(rows[3].contains(",elbow_minmax,solved,"));
    // The same bytes as a single run.
    let single = dir.path().join("single");
    let (code, _) = musco(&[
        "solve",
        problems_dir().join("elbow_effort.toml").to_str().unwrap(),
        "--out",
        single.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    for file in ["elbow_effort_solution.csv", "elbow_effort_solution.sto"] {
        let batch = std::fs::read(out.join("elbow_effort").join(file)).unwrap();
        assert_eq!(batch, std::fs::read(single.join(file)).unwrap(), "{file}");
    }
}

#[test]
fn set_overrides_values_by_index_and_by_muscle_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let problem = problems_dir().join("elbow_effort.toml");
    let (code, stderr) = musco(&[
        "solve",
        problem.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "mesh.intervals=40",
        "--set",
        "muscles.brachialis.model.max_isometric_force=1500",
        "--set",
        "muscles[0].weight=2",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let csv = std::fs::read_to_string(out.join("elbow_effort_solution.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 41);
    let mut expected = musco::ocp::load(&problem).unwrap();
    expected.intervals = 40;
    expected.muscles[2].model.max_isometric_force = 1500.0;
    expected.muscles[0].weight = 2.0;
    let solution = musco::ocp::solve(&expected).unwrap();
    assert_eq!(csv, musco::ocp::report::csv_text(&solution));
}

#[test]
fn set_errors_name_the_file_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let problem = problems_dir().join("elbow_effort.toml");
    let run = |set: &str| {
        musco(&[
            "solve",
            problem.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            set,
        ])
    };
    let (code, stderr) = run("muscles.biceps.model.max_isometric_force=700");
    assert_eq!(code, 1);
    assert!(
        stderr.contains("elbow_effort.toml") && stderr.contains("named `biceps`"),
        "{stderr}"
    );
    assert!(stderr.contains("biceps_long, biceps_short"), "{stderr}");
    let (code, stderr) = run("mesh.intervals=0");
    assert_eq!(code, 1);
    assert!(
        stderr.contains("mesh.intervals") && stderr.contains("--set"),
        "{stderr}"
    );
    let (code, stderr) = run("mesh.intervalz=10");
    assert_eq!(code, 1);
    assert!(stderr.contains("intervalz"), "{stderr}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0);
}

#[test]
fn clashing_names_are_refused_before_anything_is_solved() {
    let dir = tempfile::tempdir().unwrap();
    let (first, second) = (dir.path().join("a"), dir.path().join("b"));
    for directory in [&first, &second] {
        std::fs::create_dir(directory).unwrap();
        copy_problem("elbow_effort.toml", directory);
    }
    let line = std::fs::read_to_string(problems_dir().join("elbow_effort.toml"))
        .unwrap()
        .lines()
        .position(|l| l.starts_with("name = "))
        .unwrap()
        + 1;
    let out = dir.path().join("out");
    let summary = dir.path().join("summary.csv");
    let (a, b) = (
        first.join("elbow_effort.toml"),
        second.join("elbow_effort.toml"),
    );
    let (code, stderr) = musco(&[
        "solve",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains(a.to_str().unwrap()) && stderr.contains(b.to_str().unwrap()));
    assert!(
        stderr.contains(&format!("line {line}, key `name`")),
        "{stderr}"
    );
    assert!(stderr.contains("rename one"), "{stderr}");
    assert!(!stderr.contains("solved"), "{stderr}");
    assert!(!out.exists() && !summary.exists());
    // A name given by --set to several problems clashes too, and says so.
    let (code, stderr) = musco(&[
        "solve",
        a.to_str().unwrap(),
        problems_dir().join("elbow_minmax.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "name=same",
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("--set name=\"same\""), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn output_targets_are_checked_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let problem = problems_dir().join("elbow_effort.toml");
    let out = dir.path().join("out");
    let mine = dir.path().join("mine.csv");
    std::fs::write(&mine, "mine\n").unwrap();
    // A summary that is not musco's, and --out naming a file.
    for (flag, path) in [("--summary", &mine), ("--out", &mine)] {
        let mut args = vec!["solve", problem.to_str().unwrap()];
        if flag == "--summary" {
            args.extend(["--out", out.to_str().unwrap()]);
        }
        args.extend([flag, path.to_str().unwrap()]);
        let (code, stderr) = musco(&args);
        assert_eq!(code, 1, "{flag}: {stderr}");
        assert!(stderr.contains("mine.csv"), "{stderr}");
        assert!(!stderr.contains("solved"), "{flag}: {stderr}");
        assert!(!out.exists());
        assert_eq!(std::fs::read_to_string(&mine).unwrap(), "mine\n");
    }
    // A figure that may not be replaced: neither the solution nor the figure is written.
    let plots = dir.path().join("plots");
    std::fs::create_dir(&plots).unwrap();
    std::fs::write(plots.join("elbow_effort_solution.svg"), "mine").unwrap();
    let plot_args = [
        "solve",
        problem.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ];
    let (code, stderr) = musco(&plot_args);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("elbow_effort_solution.svg"), "{stderr}");
    assert!(!out.exists());
    // Once it is gone, both are written, and replaced by the same command.
    std::fs::remove_file(plots.join("elbow_effort_solution.svg")).unwrap();
    for _ in 0..2 {
        let (code, stderr) = musco(&plot_args);
        assert_eq!(code, 0, "{stderr}");
    }
    assert!(plots.join("elbow_effort_solution.svg").exists());
    assert!(out.join("elbow_effort_solution.csv").exists());
}

#[test]
fn a_directory_without_problem_files_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not a problem").unwrap();
    let out = dir.path().join("out");
    let (code, stderr) = musco(&[
        "solve",
        dir.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains(dir.path().to_str().unwrap()) && stderr.contains("*.toml"),
        "{stderr}"
    );
    assert!(!out.exists());
}
