//! `musco simulate` end to end: outputs, JSON summary, and clear errors on bad input with no
//! partial output left behind.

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

/// Runs `musco simulate` on `problem_text` written to a temporary file; returns (exit code,
/// stderr, output directory listing).
fn simulate_text(problem_text: &str) -> (i32, String, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, problem_text).unwrap();
    let out = dir.path().join("out");
    let output = musco()
        .args([
            "simulate",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let listing = std::fs::read_dir(&out)
        .map(|entries| {
            entries
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    (
        output.status.code().unwrap(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
        listing,
    )
}

fn twitch_text() -> String {
    std::fs::read_to_string(bundled("twitch.toml")).unwrap()
}

#[test]
fn twitch_writes_csv_and_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let output = musco()
        .args([
            "simulate",
            bundled("twitch.toml").to_str().unwrap(),
            "--out",
        ])
        .arg(dir.path())
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let line = String::from_utf8(output.stdout).unwrap();
    let summary: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    let peak = summary["peak_force"].as_f64().unwrap();
    let final_force = summary["final_force"].as_f64().unwrap();
    // A twitch is a small fraction of the 1000 N tetanus and has decayed after 0.5 s.
    assert!(peak > 20.0 && peak < 300.0, "peak {peak}");
    assert!(final_force < 0.01 * peak, "final {final_force}");
    let csv = std::fs::read_to_string(dir.path().join("twitch.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for column in [
        "time_s",
        "excitation",
        "excitation_state",
        "calcium",
        "active_state",
        "fiber_length_m",
        "fiber_velocity_m_per_s",
        "active_fiber_force_N",
        "passive_force_N",
        "tendon_force_N",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "missing {column} in {header}"
        );
    }
    assert_eq!(
        csv.lines().count(),
        1 + 501,
        "0.5 s at 1 ms plus the header"
    );
}

#[test]
fn refuses_to_overwrite_what_is_not_its_own_output_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        musco()
            .args([
                "simulate",
                bundled("twitch.toml").to_str().unwrap(),
                "--out",
            ])
            .arg(dir.path())
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(run(&[]).status.success());
    // Re-running replaces musco's own unchanged outputs.
    assert!(run(&[]).status.success());
    // A result the user edited is not musco's any more: refused without --force.
    let edited = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap();
    std::fs::write(&edited, "my notes\n").unwrap();
    let second = run(&[]);
    assert_eq!(second.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&second.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&edited).unwrap(), "my notes\n");
    assert!(run(&["--force"]).status.success());
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let text = twitch_text().replace("tendon_slack_length = 0.20", "tendon_slak_length = 0.20");
    let (code, stderr, files) = simulate_text(&text);
    assert_eq!(code, 1);
    assert!(stderr.contains("problem.toml"), "{stderr}");
    assert!(stderr.contains("tendon_slak_length"), "{stderr}");
    let line = text
        .lines()
        .position(|l| l.starts_with("tendon_slak_length"))
        .unwrap()
        + 1;
    assert!(stderr.contains(&format!("line {line}")), "{stderr}");
    assert!(files.is_empty(), "partial output: {files:?}");
}

#[test]
fn wrong_type_names_the_line() {
    let text = twitch_text().replace(
        "max_isometric_force = 1000.0",
        "max_isometric_force = \"big\"",
    );
    let (code, stderr, _) = simulate_text(&text);
    assert_eq!(code, 1);
    let line = text
        .lines()
        .position(|l| l.starts_with("max_isometric_force"))
        .unwrap()
        + 1;
    assert!(stderr.contains(&format!("line {line}")), "{stderr}");
}

#[test]
fn out_of_range_values_are_named() {
    let cases = [
        (
            "max_isometric_force = 1000.0",
            "max_isometric_force = -5.0",
            "muscle.max_isometric_force",
        ),
        (
            "optimal_fiber_length = 0.10",
            "optimal_fiber_length = 0.0",
            "muscle.optimal_fiber_length",
        ),
        (
            "pennation_angle_at_optimal = 0.0",
            "pennation_angle_at_optimal = 1.6",
            "muscle.pennation_angle_at_optimal",
        ),
        (
            "excitation_time_constant = 0.030",
            "excitation_time_constant = -0.03",
            "activation.excitation_time_constant",
        ),
        (
            "width = 0.005",
            "width = 0.005\namplitude = 1.5",
            "excitation.amplitude",
        ),
        ("duration = 0.5", "duration = 0.0", "simulation.duration"),
    ];
    for (from, to, field) in cases {
        let text = twitch_text().replace(from, to);
        assert_ne!(text, twitch_text(), "{from}");
        let (code, stderr, files) = simulate_text(&text);
        assert_eq!(code, 1, "{field}: {stderr}");
        assert!(stderr.contains(field), "{field}: {stderr}");
        let key = field.rsplit('.').next().unwrap();
        let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        assert!(
            stderr.contains(&format!("line {line}")),
            "{field}: {stderr}"
        );
        assert!(files.is_empty(), "{field}: partial output {files:?}");
    }
}

#[test]
fn missing_file_is_a_clear_error() {
    let output = musco()
        .args(["simulate", "no/such/problem.toml"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("no/such/problem.toml"));
}

#[test]
fn excitation_table_is_read_from_csv() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("u.csv"),
        "# a ramp up and down\ntime,excitation\n0,0\n0.1,1\n0.2,0\n",
    )
    .unwrap();
    let text = twitch_text().replace(
        "kind = \"pulse\"\nstart = 0.01\nwidth = 0.005",
        "kind = \"table\"\nfile = \"u.csv\"",
    );
    std::fs::write(dir.path().join("p.toml"), &text).unwrap();
    let output = musco()
        .args(["simulate", "p.toml", "--out", "out", "--json"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    // A bad value in the table names the file and line.
    std::fs::write(dir.path().join("u.csv"), "time,excitation\n0,0\n0.1,1.5\n").unwrap();
    let output = musco()
        .args(["simulate", "p.toml", "--out", "out2"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("u.csv") && stderr.contains("line 3"),
        "{stderr}"
    );
}

#[test]
fn malformed_command_line_is_bad_input_and_help_succeeds() {
    let unknown = musco()
        .args(["simulate", "--no-such-flag"])
        .output()
        .unwrap();
    assert_eq!(unknown.status.code(), Some(1));
    let help = musco().arg("--help").output().unwrap();
    assert_eq!(help.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&help.stdout).contains("simulate"));
}

#[test]
fn a_repeated_sweep_value_is_refused_before_running() {
    let text = std::fs::read_to_string(bundled("force_length_sweep.toml")).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("values = "))
        .unwrap()
        + 1;
    let repeated: String = text
        .lines()
        .map(|l| {
            if l.starts_with("values = ") {
                "values = [0.25, 0.3, 0.25]\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let (code, stderr, listing) = simulate_text(&repeated);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("problem.toml"), "{stderr}");
    assert!(
        stderr.contains(&format!("line {line} (key `sweep.values`)")),
        "{stderr}"
    );
    assert!(stderr.contains("values 1 and 3 are both 0.25"), "{stderr}");
    assert!(listing.is_empty(), "{listing:?}");
}

#[test]
fn figures_are_committed_with_the_results_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let (out, plots) = (dir.path().join("out"), dir.path().join("plots"));
    std::fs::create_dir(&plots).unwrap();
    std::fs::write(plots.join("twitch.svg"), "mine").unwrap();
    let run = || {
        musco()
            .args([
                "simulate",
                bundled("twitch.toml").to_str().unwrap(),
                "--out",
            ])
            .arg(&out)
            .arg("--plot")
            .arg(&plots)
            .output()
            .unwrap()
    };
    // A figure that may not be replaced: refused before running, no result written.
    let output = run();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("twitch.svg") && stderr.contains("--force"),
        "{stderr}"
    );
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_to_string(plots.join("twitch.svg")).unwrap(),
        "mine"
    );
    // Without it, results and figure are written together, and again on a second run.
    std::fs::remove_file(plots.join("twitch.svg")).unwrap();
    for _ in 0..2 {
        let output = run();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    assert!(out.join("twitch.csv").exists());
    let manifest = std::fs::read_to_string(plots.join(musco::io::output::MANIFEST)).unwrap();
    assert!(manifest.contains(" twitch.svg"), "{manifest}");
}
