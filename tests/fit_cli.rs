//! `musco fit` from the outside: every bad input of the issue gives a clear error naming the
//! file (and line, where there is one) with exit status 1 and no panic; a batch with one bad
//! file completes the others; output is the same whatever the thread count; JSON, summary,
//! plots and bootstrap.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn musco(args: &[&str], threads: Option<usize>) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_musco"));
    command.arg("fit").args(args);
    if let Some(n) = threads {
        command.env("RAYON_NUM_THREADS", n.to_string());
    }
    command.output().unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn dataset(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets")
        .join(name)
        .display()
        .to_string()
}

/// Runs on one bad file and checks exit status 1, no panic, and the message fragments.
fn expect_bad_input(text: &str, extra: &[&str], fragments: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "bad.csv", text);
    let mut args = vec![path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let output = musco(&args, None);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{text:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("bad.csv"), "{stderr}");
    for fragment in fragments {
        assert!(
            stderr.contains(fragment),
            "expected `{fragment}` in: {stderr}"
        );
    }
}

#[test]
fn bad_inputs_give_clear_errors() {
    let header = "# provenance\nvelocity,force\n";
    expect_bad_input(
        &format!("{header}0,1\n1,0.5\n"),
        &[],
        &["2 usable shortening points", "at least 3"],
    );
    expect_bad_input(
        "speed,force\n0,1\n1,0.5\n2,0.3\n",
        &[],
        &["line 1", "no velocity column", "speed, force"],
    );
    expect_bad_input(
        &format!("{header}0,1\n1,0.5\n2,0.3\n"),
        &["--force-column", "load"],
        &["line 1", "no column `load`"],
    );
    expect_bad_input(
        &format!("{header}0,1\n1,abc\n2,0.3\n"),
        &[],
        &["line 4", "`abc` is not a number", "column `force`"],
    );
    expect_bad_input(
        &format!("{header}0,1\n1,NaN\n2,0.3\n"),
        &[],
        &["line 4", "`NaN` is not a finite number"],
    );
    expect_bad_input(
        &format!("{header}0,1\ninf,0.5\n2,0.3\n"),
        &[],
        &[
            "line 4",
            "`inf` is not a finite number",
            "column `velocity`",
        ],
    );
    expect_bad_input(
        &format!("{header}1,1\n1,0.5\n1,0.3\n"),
        &[],
        &["all 3 points are at one velocity"],
    );
    expect_bad_input(
        &format!("{header}0,1\n1,-0.5\n2,0.3\n"),
        &[],
        &["line 4", "force -0.5 is negative"],
    );
    expect_bad_input(&format!("{header}0,0\n1,0\n2,0\n"), &[], &["one force"]);
    expect_bad_input(&format!("{header}0,1\n1,0.5,7\n2,0.3\n"), &[], &["line 4"]);
    expect_bad_input("", &[], &["no header row"]);
    let good = dataset("synthetic_hill_noise_free.csv");
    let negative_f0 = musco(&[&good, "--f0=-2"], None);
    assert_eq!(negative_f0.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&negative_f0.stderr)
        .contains("`--f0`: must be a finite number > 0, got -2"));
    let missing = musco(&["/nonexistent/dir/missing.csv"], None);
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(1));
    assert!(
        stderr.contains("missing.csv") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

#[test]
fn a_bad_file_in_a_batch_is_skipped_and_the_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.csv", "velocity,force\n0,1\n");
    let good = dataset("synthetic_hill_F0-1_n20_noise1pct_seed1.csv");
    let output = musco(&[&good, bad.to_str().unwrap(), &good, "--json"], None);
    assert_eq!(output.status.code(), Some(1));
    let stdout = String::from_utf8(output.stdout).unwrap();
    let objects: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(objects.len(), 3);
    assert!(objects[0]["a"].is_number() && objects[2]["a"].is_number());
    assert!(objects[1]["error"].as_str().unwrap().contains("bad.csv"));
}

#[test]
fn json_has_the_documented_keys_and_output_is_thread_count_independent() {
    let file = dataset("joyce_rack_westbury_1969_cat_soleus_fig5.csv");
    let args = [
        file.as_str(),
        "--series-column",
        "stim_rate_pps",
        "--shortening-negative",
        "--json",
        "--bootstrap",
        "200",
    ];
    let one = musco(&args, Some(1));
    let two = musco(&args, Some(2));
    assert!(one.status.success());
    assert_eq!(one.stdout, two.stdout, "output depends on the thread count");
    let stdout = String::from_utf8(one.stdout).unwrap();
    let objects: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let series: Vec<&str> = objects
        .iter()
        .map(|o| o["series"].as_str().unwrap())
        .collect();
    assert_eq!(series, ["35", "15", "7", "4"], "file order");
    for o in &objects {
        for key in [
            "file",
            "series",
            "n",
            "a",
            "b",
            "f0",
            "c",
            "v0",
            "stderr",
            "ci95",
            "correlation",
            "rmse",
            "r2",
            "iterations",
            "identifiable",
            "warnings",
            "bootstrap",
        ] {
            assert!(o.get(key).is_some(), "missing key {key}");
        }
        for k in ["a", "b", "f0"] {
            assert!(o["stderr"][k].is_number());
            assert_eq!(o["ci95"][k].as_array().unwrap().len(), 2);
        }
        assert_eq!(o["correlation"].as_array().unwrap().len(), 3);
        assert_eq!(o["units"]["velocity"], "mm/s");
        assert_eq!(o["units"]["force"], "kg-wt");
        // v0 = b·F0/a and c = F0/a are consistent with the constants.
        let (a, b, f0) = (
            o["a"].as_f64().unwrap(),
            o["b"].as_f64().unwrap(),
            o["f0"].as_f64().unwrap(),
        );
        assert!((o["v0"].as_f64().unwrap() - b * f0 / a).abs() < 1e-12 * b * f0 / a);
        assert!((o["c"].as_f64().unwrap() - f0 / a).abs() < 1e-12 * f0 / a);
        let warnings = o["warnings"].as_array().unwrap();
        assert!(warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("lengthening point(s)")));
    }
}

#[test]
fn summary_and_plots_are_written_and_edited_ones_not_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("summary.csv");
    let plots = dir.path().join("plots");
    let file = dataset("fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv");
    let args = [
        file.as_str(),
        "--series-column",
        "series",
        "--summary",
        summary.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ];
    let output = musco(&args, None);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(&summary).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 4, "header + 3 series");
    assert!(rows[0].starts_with("file,series,residuals,n,a,b,f0"));
    for series in ["fascicleLow", "fascicleMean", "fascicleHigh"] {
        let svg = std::fs::read_to_string(plots.join(format!(
            "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves_{series}.svg"
        )))
        .unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("95 % band") && svg.contains("residuals"));
    }
    // The same command again replaces musco's own unchanged outputs.
    let again = musco(&args, None);
    assert!(again.status.success());
    // An output the user edited is refused without --force, and kept.
    std::fs::write(&summary, "mine\n").unwrap();
    let again = musco(&args, None);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&summary).unwrap(), "mine\n");
}

#[test]
fn clashing_figure_names_and_empty_directories_are_refused_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(dataset("synthetic_hill_noise_free.csv")).unwrap();
    for sub in ["a", "b", "empty"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
    }
    let a = write(&dir.path().join("a"), "x.csv", &text);
    let b = write(&dir.path().join("b"), "x.csv", &text);
    let plots = dir.path().join("plots");
    let summary = dir.path().join("summary.csv");
    let output = musco(
        &[
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--plot",
            plots.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ],
        None,
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(a.to_str().unwrap()) && stderr.contains(b.to_str().unwrap()));
    assert!(stderr.contains("rename one"), "{stderr}");
    assert!(!plots.exists() && !summary.exists());
    // Without figures nothing clashes: the summary names each file by its path.
    let output = musco(
        &[
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&summary).unwrap().lines().count(),
        3
    );
    // A directory without CSV files.
    let empty = dir.path().join("empty");
    let output = musco(&[empty.to_str().unwrap()], None);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(empty.to_str().unwrap()) && stderr.contains("*.csv"),
        "{stderr}"
    );
    // A summary path that is not musco's: refused before anything is fitted or drawn.
    let mine = write(dir.path(), "mine.csv", "mine\n");
    let output = musco(
        &[
            a.to_str().unwrap(),
            "--plot",
            plots.to_str().unwrap(),
            "--summary",
            mine.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--force"));
    assert!(output.stdout.is_empty() && !plots.exists());
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "mine\n");
}
