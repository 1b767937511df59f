//! Issue 14, "no panic, no hang": bad or oversized values in a bundled problem file (edited in
//! memory, written to a temporary directory) end with exit code 1 and an error naming the file,
//! the line and the key, within a few seconds — never a panic, an abort or an unbounded run.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// How long a refusal may take.
const PROMPT: Duration = Duration::from_secs(10);

fn bundled(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// Replaces the one line starting with `from` (after indentation) by `to`.
fn edit(text: &str, from: &str, to: &str) -> String {
    let hits = text
        .lines()
        .filter(|l| l.trim_start().starts_with(from))
        .count();
    assert_eq!(hits, 1, "`{from}` should start exactly one line");
    text.lines()
        .map(|l| {
            if l.trim_start().starts_with(from) {
                to.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Runs `musco COMMAND FILE --out DIR EXTRA…` on `text`, and checks the exit code 1, the
/// file, `key` and `line` in stderr, no panic, and a prompt return; returns stderr.
fn refused(command: &str, text: &str, extra: &[&str], key: &str, line: usize) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args([
            command,
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > PROMPT {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("`musco {command}` ran longer than {PROMPT:?} ({key})");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(1), "{key}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(key), "{key} missing in {stderr}");
    assert!(
        stderr.contains(&format!("line {line}")),
        "line {line}: {stderr}"
    );
    assert!(stderr.contains("problem.toml"), "{stderr}");
    stderr
}

/// The compliant hanging mass with its start typed instead of computed.
fn typed_compliant_start() -> String {
    bundled("hanging-mass-compliant.toml").replace(
        "initial_activation = \"static-equilibrium\"",
        "initial_activation = 0.15\ninitial_tendon_force = 0.1635",
    )
}

fn line_of(text: &str, start: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(start))
        .unwrap()
        + 1
}

#[test]
fn nan_initial_values_by_set_are_refused() {
    let text = bundled("hanging-mass.toml");
    let line = line_of(&text, "initial_activation");
    let err = refused(
        "solve",
        &text,
        &["--set", "muscles[0].initial_activation=nan"],
        "muscles[0].initial_activation",
        line,
    );
    assert!(err.contains("NaN"), "{err}");
    let text = typed_compliant_start();
    let line = line_of(&text, "initial_tendon_force");
    refused(
        "solve",
        &text,
        &["--set", "muscles[0].initial_tendon_force=nan"],
        "muscles[0].initial_tendon_force",
        line,
    );
}

#[test]
fn nan_and_out_of_range_initial_values_in_the_file_are_refused() {
    let text = bundled("hanging-mass.toml");
    let line = line_of(&text, "initial_activation");
    for value in ["nan", "1.5", "-0.1"] {
        let edited = edit(
            &text,
            "initial_activation",
            &format!("initial_activation = {value}"),
        );
        refused("solve", &edited, &[], "muscles[0].initial_activation", line);
    }
    let text = typed_compliant_start();
    let line = line_of(&text, "initial_tendon_force");
    for value in ["nan", "6.0", "-1.0"] {
        let edited = edit(
            &text,
            "initial_tendon_force",
            &format!("initial_tendon_force = {value}"),
        );
        refused(
            "solve",
            &edited,
            &[],
            "muscles[0].initial_tendon_force",
            line,
        );
    }
}

#[test]
fn a_simulation_shorter_than_two_steps_is_refused() {
    let text = bundled("twitch.toml");
    let line = line_of(&text, "duration");
    let edited = edit(&text, "duration", "duration = 1e-12");
    refused("simulate", &edited, &[], "simulation.duration", line);
}

#[test]
fn too_many_simulation_steps_are_refused() {
    let text = bundled("twitch.toml");
    let line = line_of(&text, "step =");
    let edited = edit(&text, "step =", "step = 1e-12");
    let err = refused("simulate", &edited, &[], "simulation.step", line);
    assert!(err.contains("1e7"), "{err}");
}

#[test]
fn a_tiny_activation_time_constant_is_refused() {
    let text = bundled("twitch.toml");
    let line = line_of(&text, "activation_time_constant");
    let edited = edit(
        &text,
        "activation_time_constant",
        "activation_time_constant = 1e-9",
    );
    let err = refused(
        "simulate",
        &edited,
        &[],
        "activation.activation_time_constant",
        line,
    );
    assert!(err.contains("1e7"), "{err}");
    // Few steps in all, but a step far beyond the time constant.
    let edited = edit(
        &text,
        "activation_time_constant",
        "activation_time_constant = 1e-6",
    );
    refused(
        "simulate",
        &edited,
        &[],
        "activation.activation_time_constant",
        line,
    );
}

#[test]
fn too_many_mesh_intervals_are_refused() {
    let text = bundled("hanging-mass.toml");
    let line = line_of(&text, "intervals");
    let edited = edit(&text, "intervals", "intervals = 1000000");
    let err = refused("solve", &edited, &[], "mesh.intervals", line);
    assert!(err.contains("100000"), "{err}");
}

#[test]
fn oversized_crossbridge_transients_are_refused() {
    let text = bundled("huxley_quick_release.toml");
    let line = line_of(&text, "time_step");
    let edited = edit(&text, "time_step", "time_step = 1e-12");
    let err = refused("huxley", &edited, &[], "transient.time_step", line);
    assert!(err.contains("1e7"), "{err}");
    assert!(err.contains("--max-work"), "{err}");
    let edited = edit(&text, "duration", "duration = 1e9");
    let err = refused("huxley", &edited, &[], "transient.time_step", line);
    assert!(err.contains("duration"), "{err}");
}

#[test]
fn oversized_steady_curves_are_refused() {
    let text = bundled("huxley_1957.toml");
    let line = line_of(&text, "points =");
    let edited = edit(&text, "points =", "points = 1000000000");
    let err = refused("huxley", &edited, &[], "steady.points", line);
    assert!(err.contains("10000"), "{err}");
    // A raised budget raises the limit the message states.
    let err = refused(
        "huxley",
        &edited,
        &["--max-work", "10"],
        "steady.points",
        line,
    );
    assert!(err.contains("100000 steady points"), "{err}");
    let line = line_of(&text, "lengthening_points");
    let edited = edit(&text, "lengthening_points", "lengthening_points = 10000000");
    refused("huxley", &edited, &[], "steady.lengthening_points", line);
}

#[test]
fn a_predictive_problem_with_a_duplicated_muscle_name_is_refused() {
    let text = bundled("hanging-mass.toml");
    let start = text.find("[[muscles]]").unwrap();
    let end = text.find("[solver]").unwrap();
    let muscle = &text[start..end];
    let edited = format!("{}{muscle}{muscle}{}", &text[..start], &text[end..]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, &edited).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(["solve", path.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("muscles[1].name"), "{stderr}");
    assert!(stderr.contains("problem.toml"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// No run of more than 20 digits: numbers in messages are printed shortest round-trip or in
/// exponent form, never as Rust's 309-digit `{}` of 1e308.
fn assert_short_numbers(text: &str) {
    let longest = text
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(longest <= 20, "a run of {longest} digits in {text}");
}

#[test]
fn physically_meaningless_magnitudes_are_refused_at_load() {
    let cases = [
        (
            "elbow_effort.toml",
            "max_isometric_force",
            "muscles[0].model.max_isometric_force",
            "1e308",
        ),
        (
            "hanging-mass.toml",
            "activation_time_constant",
            "muscles[0].activation.activation_time_constant",
            "1e-300",
        ),
        (
            "elbow_effort.toml",
            "time_constant",
            "muscles[0].activation.time_constant",
            "1e-300",
        ),
        (
            "elbow-point-to-point.toml",
            "final_time",
            "mesh.final_time",
            "1e300",
        ),
    ];
    for (file, start, key, value) in cases {
        let text = bundled(file);
        let line = line_of(&text, start);
        let set = format!("{key}={value}");
        let err = refused("solve", &text, &["--set", &set], key, line);
        assert!(err.contains(value), "{err}");
        assert_short_numbers(&err);
    }
    // The floor of activation time constants is the one `musco simulate` states, 1e-4 s.
    let text = bundled("elbow_effort.toml");
    let line = line_of(&text, "time_constant");
    let err = refused(
        "solve",
        &text,
        &["--set", "muscles[0].activation.time_constant=5e-5"],
        "muscles[0].activation.time_constant",
        line,
    );
    assert!(err.contains("0.0001"), "{err}");
}

#[test]
fn a_budget_names_the_flag_that_raises_it() {
    let text = bundled("hanging-mass.toml");
    let line = line_of(&text, "intervals");
    let edited = edit(&text, "intervals", "intervals = 200000");
    let err = refused("solve", &edited, &[], "mesh.intervals", line);
    assert!(err.contains("--max-work"), "{err}");
    let text = bundled("twitch.toml");
    let line = line_of(&text, "step =");
    let edited = edit(&text, "step =", "step = 1e-12");
    let err = refused("simulate", &edited, &[], "simulation.step", line);
    assert!(err.contains("--max-work"), "{err}");
    assert_short_numbers(&err);
}

#[test]
fn a_missing_table_names_its_key_line_and_path() {
    let text = bundled("elbow_effort.toml");
    let start = text.find("[kinematics]").unwrap();
    let end = text.find("[moment]").unwrap();
    let edited = format!(
        "{}[kinematics]\nkind = \"table\"\nfile = \"no-such-table.csv\"\ncolumn = \"angle\"\n\n{}",
        &text[..start],
        &text[end..]
    );
    let line = line_of(&edited, "file = \"no-such-table.csv\"");
    let err = refused("solve", &edited, &[], "kinematics.file", line);
    assert!(err.contains("no-such-table.csv"), "{err}");
}

#[test]
fn a_tendon_longer_than_the_muscle_is_refused_with_its_lengths() {
    let text = bundled("hanging-mass.toml");
    let line = line_of(&text, "tendon_slack_length");
    let err = refused(
        "solve",
        &text,
        &["--set", "muscles[0].model.tendon_slack_length=0.12"],
        "muscles[0].model.tendon_slack_length",
        line,
    );
    // The muscle, the coordinate where it happens, both lengths and the keys to change.
    for part in [
        "`muscle`",
        "skeleton.position",
        "0.1 m",
        "0.12 m",
        "muscles[0].path",
    ] {
        assert!(err.contains(part), "{part}: {err}");
    }
}

#[test]
fn a_non_finite_rate_names_the_state_and_the_time() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, bundled("hanging-mass.toml")).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(["solve", path.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .args([
            "--set",
            "muscles[0].model.passive.strain_at_one_norm_force=1e-300",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("non-finite value in the rate of state `/"),
        "{stderr}"
    );
    assert!(!stderr.contains("NaN s"), "{stderr}");
    assert!(stderr.contains("at t = 0"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_short_numbers(&stderr);
}

#[test]
fn subnormal_cross_bridge_rates_are_refused_promptly() {
    // 1e-308 /s took a Huxley run from 0.3 s to minutes (subnormal arithmetic); 1e-7 is also
    // below the floor, and 0 switches the optional overstretch rate off.
    let text = bundled("huxley_isotonic.toml");
    let line = line_of(&text, "attachment_rate");
    for value in ["1e-308", "1e-7"] {
        let edited = edit(
            &text,
            "attachment_rate",
            &format!("attachment_rate = {value}"),
        );
        let err = refused("huxley", &edited, &[], "attachment_rate", line);
        assert!(err.contains("smallest rate"), "{err}");
    }
}
