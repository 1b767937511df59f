//! Outputs: the same command run twice replaces musco's own earlier outputs, and still
//! refuses to touch a file it did not write or that was changed since.

use std::process::Command;

use musco::io::output::{OutputSet, MANIFEST};

#[test]
fn own_unchanged_outputs_are_replaced_others_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut first = OutputSet::new(dir.path(), false).unwrap();
    first.stage("a.csv", b"1,2\n").unwrap();
    first.commit().unwrap();
    assert!(dir.path().join(MANIFEST).exists());
    // Musco's own file, unchanged: replaced without --force.
    let mut again = OutputSet::new(dir.path(), false).unwrap();
    again.stage("a.csv", b"3,4\n").unwrap();
    again.commit().unwrap();
    assert_eq!(std::fs::read(dir.path().join("a.csv")).unwrap(), b"3,4\n");
    // A file the user changed, and one musco never wrote: refused, nothing written.
    std::fs::write(dir.path().join("a.csv"), b"edited\n").unwrap();
    std::fs::write(dir.path().join("b.csv"), b"mine\n").unwrap();
    for name in ["a.csv", "b.csv"] {
        let mut set = OutputSet::new(dir.path(), false).unwrap();
        let error = set.stage(name, b"new\n").unwrap_err().to_string();
        assert!(error.contains("--force"), "{error}");
    }
    assert_eq!(
        std::fs::read(dir.path().join("a.csv")).unwrap(),
        b"edited\n"
    );
    assert_eq!(std::fs::read(dir.path().join("b.csv")).unwrap(), b"mine\n");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty());
    // --force replaces it.
    let mut forced = OutputSet::new(dir.path(), true).unwrap();
    forced.stage("b.csv", b"new\n").unwrap();
    forced.commit().unwrap();
    assert_eq!(std::fs::read(dir.path().join("b.csv")).unwrap(), b"new\n");
}

#[test]
fn the_readme_main_command_runs_twice() {
    let dir = tempfile::tempdir().unwrap();
    let problem =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_effort.toml");
    for run in 0..2 {
        let output = Command::new(env!("CARGO_BIN_EXE_musco"))
            .args(["solve", problem.to_str().unwrap(), "--out"])
            .arg(dir.path().join("results"))
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "run {run}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let csv =
        std::fs::read_to_string(dir.path().join("results/elbow_effort_solution.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 101);
}

#[test]
fn a_set_spanning_two_directories_is_committed_whole_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let (results, figures) = (dir.path().join("results"), dir.path().join("figures"));
    std::fs::create_dir(&figures).unwrap();
    std::fs::write(figures.join("a.svg"), b"mine").unwrap();
    let mut set = OutputSet::new(&results, false).unwrap();
    set.stage("a.csv", b"1\n").unwrap();
    // The figure may not replace the user's file: the whole set is discarded.
    let error = set.stage_in(&figures, "a.svg", b"<svg/>").unwrap_err();
    assert!(error.to_string().contains("--force"), "{error}");
    drop(set);
    assert_eq!(std::fs::read_dir(&results).unwrap().count(), 0);
    assert_eq!(std::fs::read(figures.join("a.svg")).unwrap(), b"mine");
    // A file staged twice in one set is refused as well.
    let mut set = OutputSet::new(&results, false).unwrap();
    set.stage("a.csv", b"1\n").unwrap();
    assert!(set.stage("a.csv", b"2\n").is_err());
    drop(set);
    assert_eq!(std::fs::read_dir(&results).unwrap().count(), 0);
    // Otherwise both directories get their file and their manifest entry.
    std::fs::remove_file(figures.join("a.svg")).unwrap();
    let mut set = OutputSet::new(&results, false).unwrap();
    set.stage("a.csv", b"1\n").unwrap();
    set.stage_in(&figures, "a.svg", b"<svg/>").unwrap();
    let written = set.commit().unwrap();
    assert_eq!(written, [results.join("a.csv"), figures.join("a.svg")]);
    for (directory, name) in [(&results, "a.csv"), (&figures, "a.svg")] {
        let manifest = std::fs::read_to_string(directory.join(MANIFEST)).unwrap();
        assert!(manifest.ends_with(&format!(" {name}\n")), "{manifest}");
    }
    // The up-front check agrees with staging: own files pass, others need --force.
    musco::io::output::check_file(&results.join("a.csv"), false).unwrap();
    std::fs::write(results.join("b.csv"), b"mine").unwrap();
    assert!(musco::io::output::check_file(&results.join("b.csv"), false).is_err());
    musco::io::output::check_file(&results.join("b.csv"), true).unwrap();
    assert!(musco::io::output::check_file(&results, true).is_err());
}
