//! Control tracking (`[tracking]`, Moco's `MocoControlTrackingGoal`): the convex program and
//! sequential convex programming (where the goal is a weighted deviation control d = u − s·r
//! tied to the excitation by a linear path row) must reach the same optimum of the same
//! discrete problem, and the goal must pull the tracked excitation to its reference.

use std::path::Path;

use musco::ocp::SolveStatus;

fn problem_text(reference: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let base =
        std::fs::read_to_string(root.join("problems/elbow_effort_hermite_simpson.toml")).unwrap();
    format!(
        "{base}\n[tracking]\nfile = \"{reference}\"\nweight = 5.0\ncontrols = [\n  {{ muscle = \"brachioradialis\", column = \"emg\", scale = 0.5 }},\n  {{ muscle = \"triceps_long\", column = \"emg\", scale = 0.2 }},\n]\n"
    )
}

/// A smooth reference on 0–1 s: (1 − cos 2πt)/2.
fn reference_csv() -> String {
    let mut text = String::from("time,emg\n");
    for k in 0..=200 {
        let t = k as f64 / 200.0;
        text.push_str(&format!(
            "{t},{}\n",
            0.5 * (1.0 - (2.0 * std::f64::consts::PI * t).cos())
        ));
    }
    text
}

#[test]
fn the_convex_program_and_sequential_convex_programming_agree_on_a_tracking_problem() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("emg.csv"), reference_csv()).unwrap();
    let path = dir.path().join("tracking.toml");
    std::fs::write(&path, problem_text("emg.csv")).unwrap();
    // The bundled problem reads its muscles relative to itself: none here, all inline.
    let problem = musco::ocp::load(&path).unwrap();
    assert!(!problem.is_nonlinear());
    let convex = musco::ocp::solve(&problem).unwrap();
    assert_eq!(convex.status, SolveStatus::Solved);
    let scp = musco::ocp::study::prescribed::solve(&problem).unwrap();
    assert_eq!(scp.status, SolveStatus::Solved, "{:?}", scp.warnings);
    let relative = (scp.objective - convex.objective).abs() / convex.objective;
    assert!(
        relative < 1e-8,
        "convex J = {}, SCP J = {} ({relative:e})",
        convex.objective,
        scp.objective
    );
    // Without the goal the tracked excitations are farther from their targets.
    let mut untracked_problem = problem.clone();
    untracked_problem.tracking = None;
    let untracked = musco::ocp::solve(&untracked_problem).unwrap();
    let tracking = problem.tracking.as_ref().unwrap();
    for control in &tracking.controls {
        let distance = |s: &musco::ocp::Solution| -> f64 {
            s.muscles[control.muscle]
                .excitation
                .iter()
                .zip(&s.times)
                .map(|(u, &t)| (u - control.target(t)).powi(2))
                .sum()
        };
        assert!(
            distance(&convex) < distance(&untracked),
            "{}: {} with tracking, {} without",
            problem.muscles[control.muscle].name,
            distance(&convex),
            distance(&untracked)
        );
    }
    println!(
        "convex J = {}, SCP J = {} ({relative:e}), untracked effort {}",
        convex.objective, scp.objective, untracked.objective
    );
}

#[test]
fn bad_tracking_input_is_refused_on_its_key() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("emg.csv"), reference_csv()).unwrap();
    for (edit, expected) in [
        (
            ("\"brachioradialis\"", "\"biceps_x\""),
            "tracking.controls[0].muscle",
        ),
        (
            (
                "column = \"emg\", scale = 0.5",
                "column = \"nope\", scale = 0.5",
            ),
            "no column `nope`",
        ),
        (
            ("scale = 0.5", "scale = -1.0"),
            "tracking.controls[0].scale",
        ),
        (("weight = 5.0", "weight = 0.0"), "tracking.weight"),
        (
            ("triceps_long", "brachioradialis"),
            "tracked by tracking.controls[0] too",
        ),
        (("\"emg.csv\"", "\"missing.csv\""), "tracking.file"),
    ] {
        let path = dir.path().join("tracking.toml");
        // The edit applies to the [tracking] table only.
        let text = problem_text("emg.csv");
        let at = text.find("[tracking]").unwrap();
        let edited = format!("{}{}", &text[..at], text[at..].replacen(edit.0, edit.1, 1));
        std::fs::write(&path, edited).unwrap();
        let error = musco::ocp::load(&path).unwrap_err().to_string();
        assert!(error.contains(expected), "`{expected}` not in: {error}");
    }
    // A reference that does not cover the mesh.
    let short: String = reference_csv()
        .lines()
        .take(101)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.path().join("short.csv"), short).unwrap();
    let path = dir.path().join("tracking.toml");
    std::fs::write(&path, problem_text("short.csv")).unwrap();
    let error = musco::ocp::load(&path).unwrap_err().to_string();
    assert!(
        error.contains("short.csv") && error.contains("covers the mesh"),
        "{error}"
    );
}
