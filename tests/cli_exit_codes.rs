//! One rule for the exit status of every subcommand that reads a problem or data file: 0
//! success, 1 bad input, 2 computed but not solved. A malformed file is bad input: status 1,
//! an error on stderr, nothing on stdout and no file written.

use std::path::Path;
use std::process::Command;

/// Files under `dir` (recursively), relative names.
fn listing(dir: &Path) -> Vec<String> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            names.extend(listing(&path));
        } else {
            names.push(path.strip_prefix(dir).unwrap().display().to_string());
        }
    }
    names
}

/// Runs `musco <args…>` in a directory holding only `file_name` with `contents` (its path
/// replacing `{file}` and the directory replacing `{dir}` in `args`); checks status 1, an
/// error on stderr, empty stdout, and no new files.
fn assert_bad_input(file_name: &str, contents: &str, args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(file_name);
    std::fs::write(&file, contents).unwrap();
    let args: Vec<String> = args
        .iter()
        .map(|a| {
            a.replace("{file}", file.to_str().unwrap())
                .replace("{dir}", dir.path().to_str().unwrap())
        })
        .collect();
    let output = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(&args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(stderr.contains("error"), "{args:?}: {stderr}");
    assert!(output.stdout.is_empty(), "{args:?} printed to stdout");
    assert_eq!(listing(dir.path()), [file_name], "{args:?} wrote files");
}

#[test]
fn simulate_gives_1_on_a_malformed_problem_file() {
    assert_bad_input(
        "problem.toml",
        "format = 1\nname = \"twitch\"\n[muscle\n",
        &["simulate", "{file}", "--out", "{dir}/out", "--json"],
    );
}

#[test]
fn huxley_gives_1_on_a_malformed_problem_file() {
    assert_bad_input(
        "problem.toml",
        "stiffness = \"stiff\"\n",
        &["huxley", "{file}", "--out", "{dir}/out", "--json"],
    );
}

#[test]
fn fit_gives_1_on_a_malformed_data_file() {
    assert_bad_input(
        "data.csv",
        "velocity,force\n0.0,1.0\n0.5,abc\n1.0,0.1\n",
        &["fit", "{file}", "--json", "--plot", "{dir}/plots"],
    );
}

#[test]
fn simulate_and_huxley_name_a_directory_given_for_their_one_file() {
    for command in ["simulate", "huxley"] {
        let dir = tempfile::tempdir().unwrap();
        let output = Command::new(env!("CARGO_BIN_EXE_musco"))
            .args([command, dir.path().to_str().unwrap(), "--out"])
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{command}: {stderr}");
        assert!(stderr.contains("is a directory"), "{command}: {stderr}");
        assert!(stderr.contains("one problem file"), "{command}: {stderr}");
        assert!(!stderr.contains("os error"), "{command}: {stderr}");
    }
}
