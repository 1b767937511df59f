//! Interrupts: SIGINT (Ctrl-C) or SIGTERM (Slurm) while outputs are being written removes
//! every staged `.partial` file and exits with 128 + the signal's number (130, 143); the
//! outputs of problems already finished stay, each listed in its directory's manifest.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use musco::io::output::{LOCK, MANIFEST};

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Every file under `directory`, recursively.
fn files_under(directory: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(directory) else {
        return Vec::new();
    };
    entries
        .map(|e| e.unwrap().path())
        .flat_map(|path| {
            if path.is_dir() {
                files_under(&path)
            } else {
                vec![path]
            }
        })
        .collect()
}

fn is_partial(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".partial")
}

/// Waits (polling) until `ready` holds, failing if `child` exits first or after `limit`.
fn wait_until(child: &mut Child, limit: Duration, ready: impl Fn() -> bool) {
    let start = Instant::now();
    while !ready() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("musco finished ({status}) before the outputs were being written");
        }
        assert!(start.elapsed() < limit, "no output work began in {limit:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Sends `signal` to `child` with kill(1) and returns its exit code and stderr, failing if it
/// does not exit within ten seconds.
fn interrupt(mut child: Child, signal: &str) -> (Option<i32>, String) {
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(10) {
            child.kill().unwrap();
            panic!("musco did not exit within 10 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let output = child.wait_with_output().unwrap();
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn sigint_while_a_sweep_is_written_removes_every_staged_file() {
    let dir = tempfile::tempdir().unwrap();
    // The bundled length sweep with 150 values, sampled finely: ~40 MB of trajectories.
    let text = std::fs::read_to_string(problems_dir().join("force_length_sweep.toml")).unwrap();
    let values: Vec<String> = (0..150)
        .map(|i| format!("{:.5}", 0.25 + 0.12 * f64::from(i) / 150.0))
        .collect();
    let text: String = text
        .lines()
        .map(|line| {
            if line.starts_with("values = ") {
                format!("values = [{}]\n", values.join(", "))
            } else if line.starts_with("output_interval = ") {
                "output_interval = 1e-5\nstep = 1e-5\n".to_string()
            } else {
                format!("{line}\n")
            }
        })
        .collect();
    let problem = dir.path().join("long_sweep.toml");
    std::fs::write(&problem, text).unwrap();
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(["simulate", problem.to_str().unwrap(), "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_until(&mut child, Duration::from_secs(120), || {
        files_under(&out).iter().any(|p| is_partial(p))
    });
    let (code, stderr) = interrupt(child, "-INT");
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("interrupted by SIGINT"), "{stderr}");
    let left: Vec<PathBuf> = files_under(&out)
        .into_iter()
        .filter(|p| is_partial(p))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // The sweep is one set: interrupted while staging, none of it was committed.
    assert!(
        files_under(&out)
            .iter()
            .all(|p| !p.to_string_lossy().ends_with(".csv")),
        "{:?}",
        files_under(&out)
    );
}

#[test]
fn sigterm_during_a_batch_keeps_the_finished_problems_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in");
    std::fs::create_dir(&inputs).unwrap();
    let text = std::fs::read_to_string(problems_dir().join("elbow_effort.toml")).unwrap();
    for i in 0..8 {
        let renamed = text.replacen("name = \"elbow_effort\"", &format!("name = \"p{i}\""), 1);
        assert_ne!(renamed, text);
        std::fs::write(inputs.join(format!("p{i}.toml")), renamed).unwrap();
    }
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args([
            "solve",
            inputs.to_str().unwrap(),
            "--set",
            "mesh.intervals=5000",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Once a first problem is committed (its manifest exists), others are being solved or
    // written.
    wait_until(&mut child, Duration::from_secs(120), || {
        files_under(&out).iter().any(|p| p.ends_with(MANIFEST))
    });
    let (code, stderr) = interrupt(child, "-TERM");
    assert_eq!(code, Some(143), "{stderr}");
    assert!(stderr.contains("interrupted by SIGTERM"), "{stderr}");
    let files = files_under(&out);
    assert!(files.iter().all(|p| !is_partial(p)), "{files:?}");
    // Every problem's directory holds all three files, each in its manifest, or nothing.
    let mut finished = 0;
    for entry in std::fs::read_dir(&out).unwrap() {
        let problem = entry.unwrap().path();
        let name = problem.file_name().unwrap().to_string_lossy().into_owned();
        let mut present: Vec<String> = std::fs::read_dir(&problem)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != MANIFEST && n != LOCK)
            .collect();
        present.sort();
        if present.is_empty() {
            continue;
        }
        let expected: Vec<String> = ["solution.csv", "solution.sto", "summary.json"]
            .iter()
            .map(|suffix| format!("{name}_{suffix}"))
            .collect();
        assert_eq!(present, expected, "{name}");
        let manifest = std::fs::read_to_string(problem.join(MANIFEST)).unwrap();
        for file in &expected {
            assert!(
                manifest.lines().any(|l| l.ends_with(&format!(" {file}"))),
                "{file} not in {manifest}"
            );
        }
        finished += 1;
    }
    assert!(
        (1..8).contains(&finished),
        "{finished} of 8 problems finished"
    );
}
