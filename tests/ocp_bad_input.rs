//! Bad problem files give errors naming the file, the line and the key, exit status 1, and
//! leave no output; an infeasible problem is diagnosed and exits with status 2.
mod ocp_support;

use std::path::Path;
use std::process::Command;

use ocp_support::problems_dir;

fn base() -> String {
    std::fs::read_to_string(problems_dir().join("elbow_effort.toml")).unwrap()
}

/// Runs `musco solve` on `text` with `files` beside it (`ocp_support::solve_text`).
fn run(text: &str, files: &[(&str, &str)]) -> (i32, String, usize) {
    ocp_support::solve_text(text, files)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

fn assert_bad(text: &str, files: &[(&str, &str)], line: Option<usize>, key: &str) {
    let (code, stderr, left) = run(text, files);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(left, 0, "no partial outputs: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(key), "`{key}` missing in: {stderr}");
    if let Some(line) = line {
        assert!(
            stderr.contains(&format!("line {line}")),
            "line {line} missing in: {stderr}"
        );
    }
}

#[test]
fn misspelt_key_names_line_and_key() {
    let text = base().replace(
        "max_isometric_force = 987.26",
        "max_isometric_forse = 987.26",
    );
    let line = line_of(&text, "max_isometric_forse");
    assert_bad(&text, &[], Some(line), "max_isometric_forse");
}

#[test]
fn zero_mesh_intervals() {
    let text = base().replace("intervals = 100", "intervals = 0");
    assert_bad(
        &text,
        &[],
        Some(line_of(&text, "intervals = 0")),
        "mesh.intervals",
    );
}

#[test]
fn non_positive_weight() {
    let text = base().replacen(
        "name = \"brachialis\"",
        "name = \"brachialis\"\nweight = 0.0",
        1,
    );
    assert_bad(
        &text,
        &[],
        Some(line_of(&text, "weight = 0.0")),
        "muscles[2].weight",
    );
}

#[test]
fn exponent_below_one() {
    let text = base().replace("exponent = 2.0", "exponent = 0.5");
    assert_bad(
        &text,
        &[],
        Some(line_of(&text, "exponent = 0.5")),
        "objective.exponent",
    );
}

#[test]
fn bounds_with_lower_above_upper() {
    let text = base().replacen(
        "name = \"biceps_short\"",
        "name = \"biceps_short\"\nexcitation_bounds = [0.6, 0.2]",
        1,
    );
    let line = line_of(&text, "excitation_bounds");
    assert_bad(&text, &[], Some(line), "muscles[1].excitation_bounds");
}

#[test]
fn duplicate_muscle_name() {
    let text = base().replace("name = \"triceps_lateral\"", "name = \"triceps_long\"");
    let line = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains("name = \"triceps_long\""))
        .nth(1)
        .unwrap()
        .0
        + 1;
    assert_bad(&text, &[], Some(line), "muscles[5].name");
}

#[test]
fn asymmetric_winters_stark_needs_hermite_simpson() {
    // Switching activation goes to the trust-region SCP, whose branch handling needs
    // Hermite–Simpson: the trapezoidal base file is refused at its `scheme` key.
    let text = base().replacen(
        "kind = \"first-order\"\ntime_constant = 0.040",
        "kind = \"winters-stark\"\nactivation_time_constant = 0.01\ndeactivation_time_constant = 0.05",
        1,
    );
    let (code, stderr, left) = run(&text, &[]);
    assert_eq!((code, left), (1, 0));
    assert!(
        stderr.contains("switching") && stderr.contains("hermite-simpson"),
        "{stderr}"
    );
    assert!(stderr.contains(&format!("line {}", line_of(&text, "scheme ="))));
}

fn table_problem() -> String {
    let start = base().find("[kinematics]").unwrap();
    let end = base().find("[moment]").unwrap();
    let mut text = base();
    text.replace_range(
        start..end,
        "[kinematics]\nkind = \"table\"\nfile = \"angles.csv\"\ncolumn = \"elbow_flexion\"\n\n",
    );
    // A table is not periodic to the last digit.
    text.replace("kind = \"periodic\"", "kind = \"free\"")
}

fn table(rows: &[(f64, &str)]) -> String {
    let mut text = String::from("time,elbow_flexion\n");
    for (t, v) in rows {
        text.push_str(&format!("{t},{v}\n"));
    }
    text
}

#[test]
fn kinematics_table_errors_name_file_line_and_column() {
    let text = table_problem();
    let good: Vec<(f64, String)> = (0..=20)
        .map(|i| {
            (
                i as f64 * 0.05,
                format!("{}", 65.0 - 35.0 * (i as f64 * 0.314).cos()),
            )
        })
        .collect();
    type Row = (f64, String);
    let rows = |f: &dyn Fn(usize, &Row) -> Row| {
        let r: Vec<(f64, String)> = good.iter().enumerate().map(|(i, r)| f(i, r)).collect();
        table(&r.iter().map(|(t, v)| (*t, v.as_str())).collect::<Vec<_>>())
    };
    // The good table solves.
    let (code, stderr, left) = run(&text, &[("angles.csv", &rows(&|_, r| r.clone()))]);
    assert_eq!((code, left), (0, 3), "{stderr}");
    // Time going backwards on data row 6 (file line 7).
    let backwards = rows(&|i, r| {
        if i == 5 {
            (0.1, r.1.clone())
        } else {
            r.clone()
        }
    });
    assert_bad(&text, &[("angles.csv", &backwards)], Some(7), "angles.csv");
    let (_, stderr, _) = run(&text, &[("angles.csv", &backwards)]);
    assert!(
        stderr.contains("`time`") && stderr.contains("does not increase"),
        "{stderr}"
    );
    // NaN on data row 4 (file line 5).
    let nan = rows(&|i, r| {
        if i == 3 {
            (r.0, "NaN".into())
        } else {
            r.clone()
        }
    });
    assert_bad(&text, &[("angles.csv", &nan)], Some(5), "elbow_flexion");
    // An unknown column.
    let other = text.replace("column = \"elbow_flexion\"", "column = \"elbow_angle\"");
    assert_bad(
        &other,
        &[("angles.csv", &rows(&|_, r| r.clone()))],
        Some(1),
        "elbow_angle",
    );
}

#[test]
fn infeasible_problem_is_diagnosed_with_exit_status_2() {
    let text =
        std::fs::read_to_string(problems_dir().join("elbow_infeasible_heavy_load.toml")).unwrap();
    let (code, stderr, left) = run(&text, &[]);
    assert_eq!(code, 2, "{stderr}");
    // Only the summary (with the diagnosis) is written.
    assert_eq!(left, 1);
    assert!(
        stderr.contains("the flexors (biceps_long) can deliver at most"),
        "{stderr}"
    );
    assert!(stderr.contains("from t = 0.000 s to"), "{stderr}");
    assert!(stderr.contains("reserve"), "{stderr}");
    // The claimed capacity is the muscle's own: biceps at full activation, triceps silent.
    let problem =
        musco::ocp::load(&problems_dir().join("elbow_infeasible_heavy_load.toml")).unwrap();
    let data = musco::ocp::transcription::convex::MeshData::new(&problem).unwrap();
    let j = 7; // t = 0.07 s, the worst point of the first stretch
    let capacity: f64 = data.coordinates[0].passive[j]
        + data
            .muscles
            .iter()
            .map(|m| {
                let r = m.moment_arms[0].1[j];
                let c = r * m.active_force[j];
                r * m.passive_force[j] + c.max(0.0)
            })
            .sum::<f64>();
    assert!(
        stderr.contains(&format!("at most {capacity:.1} N·m")),
        "{capacity} in {stderr}"
    );
    assert!(data.coordinates[0].required[j] > capacity);
}

#[test]
fn existing_outputs_are_kept_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let problem = problems_dir().join("elbow_effort.toml");
    let solve = |force: bool| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_musco"));
        command.args([
            "solve",
            problem.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        if force {
            command.arg("--force");
        }
        command.output().unwrap().status.code().unwrap()
    };
    assert_eq!(solve(false), 0);
    // The same command again replaces musco's own unchanged outputs.
    assert_eq!(solve(false), 0);
    // An output the user changed is kept without --force.
    let sto = out.join("elbow_effort_solution.sto");
    std::fs::write(&sto, "edited").unwrap();
    assert_eq!(solve(false), 1);
    assert_eq!(std::fs::read_to_string(&sto).unwrap(), "edited");
    assert_eq!(solve(true), 0);
    assert!(Path::new(&out.join("elbow_effort_solution.sto")).exists());
}

#[test]
fn moment_table_file_sets_the_required_moment() {
    // Isometric (constant θ), the moment read from a CSV table at 11 points.
    let start = base().find("[kinematics]").unwrap();
    let end = base().find("[mesh]").unwrap();
    let mut text = base();
    text.replace_range(
        start..end,
        "[kinematics]\nkind = \"polynomial\"\ncoefficients = [80.0]\n\n\
         [moment]\nkind = \"table\"\nfile = \"moment.csv\"\ncolumn = \"elbow_moment\"\n\n",
    );
    let text = text.replace("intervals = 100", "intervals = 10");
    let mut table = String::from("time,elbow_moment\n");
    for i in 0..=10 {
        table.push_str(&format!("{},{}\n", i as f64 * 0.1, 5.0 + (i % 5) as f64));
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("moment.csv"), table).unwrap();
    let problem_path = dir.path().join("p.toml");
    std::fs::write(&problem_path, text).unwrap();
    let problem = musco::ocp::load(&problem_path).unwrap();
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(solution.status, musco::ocp::SolveStatus::Solved);
    let coordinate = &solution.coordinates[0];
    for (k, required) in coordinate.required.iter().enumerate() {
        // The interpolating spline passes through the table's values at its knots.
        assert!(
            (required - (5.0 + (k % 5) as f64)).abs() < 1e-12,
            "node {k}: {required}"
        );
        assert!((coordinate.produced[k] - required).abs() < 1e-8);
    }
}

#[test]
fn fixed_start_that_cannot_carry_the_load_is_diagnosed() {
    // Every activation starts at 0, but at t = 0 the load already needs ≈ 11 N·m of flexion.
    let mut problem = musco::ocp::load(&problems_dir().join("elbow_effort.toml")).unwrap();
    problem.boundary = musco::ocp::Boundary::Fixed { activation: 0.0 };
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(solution.status, musco::ocp::SolveStatus::Infeasible);
    let diagnosis = solution.diagnosis.unwrap();
    assert!(
        diagnosis.starts_with("at t = 0.000 s the flexors ("),
        "{diagnosis}"
    );
    assert!(
        diagnosis.contains("with activations starting at 0"),
        "{diagnosis}"
    );
    assert!(
        diagnosis.contains("free the initial activation"),
        "{diagnosis}"
    );
}
