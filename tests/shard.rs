//! Batches in parts: `--shard K/N` run as concurrent processes into one `--out` (and one
//! `--plot`) and joined by `musco merge-summaries` give the unsharded batch's summary and
//! files; `--resume` runs again only what is missing or partial and never replaces a file the
//! user changed; bad `--shard` values are refused naming the flag.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use musco::io::output::MANIFEST;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn musco(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Runs the N shards of `args` (each with `--shard K/N` and its own `--summary
/// summaries/shard-K.csv`) as N processes at once; returns their exit codes and the summaries.
fn run_shards(args: &[&str], n: usize, summaries: &Path) -> (Vec<i32>, Vec<PathBuf>) {
    let files: Vec<PathBuf> = (1..=n)
        .map(|k| summaries.join(format!("shard-{k}.csv")))
        .collect();
    let children: Vec<_> = (1..=n)
        .map(|k| {
            Command::new(env!("CARGO_BIN_EXE_musco"))
                .args(args)
                .args(["--shard", &format!("{k}/{n}"), "--summary"])
                .arg(&files[k - 1])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let codes = children
        .into_iter()
        .map(|child| {
            let output = child.wait_with_output().unwrap();
            let text = stderr(&output);
            assert!(!text.contains("panicked"), "{text}");
            output.status.code().unwrap()
        })
        .collect();
    (codes, files)
}

/// A directory of problems: `count` copies of the bundled `elbow_effort` (named after their
/// files, p01…), and the bundled infeasible and min-max problems under their own names.
fn problem_directory(dir: &Path, count: usize) -> PathBuf {
    let inputs = dir.join("problems");
    std::fs::create_dir(&inputs).unwrap();
    let text = std::fs::read_to_string(root().join("problems/elbow_effort.toml")).unwrap();
    let unnamed = text.replacen("name = \"elbow_effort\"\n", "", 1);
    assert_ne!(unnamed, text);
    for i in 1..=count {
        std::fs::write(inputs.join(format!("p{i:02}.toml")), &unnamed).unwrap();
    }
    for name in ["elbow_infeasible_heavy_load.toml", "elbow_minmax.toml"] {
        std::fs::copy(root().join("problems").join(name), inputs.join(name)).unwrap();
    }
    inputs
}

/// The rows of a `musco solve` summary without the wall times (columns 5 and 6), which no
/// two runs share.
fn untimed(summary: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(summary).unwrap();
    let mut rows = vec![reader.headers().unwrap().iter().map(String::from).collect()];
    for record in reader.records() {
        let record = record.unwrap();
        let row: Vec<String> = record
            .iter()
            .enumerate()
            .map(|(i, field)| {
                if i == 5 || i == 6 {
                    assert!(field.parse::<f64>().unwrap() >= 0.0);
                    String::new()
                } else {
                    field.to_string()
                }
            })
            .collect();
        rows.push(row);
    }
    rows
}

/// A `<name>_summary.json` without its wall times.
fn untimed_json(path: &Path) -> serde_json::Value {
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let object = value.as_object_mut().unwrap();
    assert!(object.remove("solve_time_s").is_some());
    assert!(object.remove("assembly_time_s").is_some());
    value
}

/// The data lines of a CSV file (no header).
fn data_lines(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().skip(1).map(String::from).collect()
}

#[test]
fn solve_in_three_concurrent_shards_merges_into_the_unsharded_batch() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = problem_directory(dir.path(), 22);
    let input = inputs.to_str().unwrap();
    // Unsharded.
    let (out, plots, summary) = (
        dir.path().join("out"),
        dir.path().join("plots"),
        dir.path().join("summary.csv"),
    );
    let output = musco(&[
        "solve",
        input,
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    // The infeasible problem: ran, did not succeed.
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    // Three shards at once, sharing --out, --plot and the summaries' directory.
    let (shard_out, shard_plots, summaries) = (
        dir.path().join("shard-out"),
        dir.path().join("shard-plots"),
        dir.path().join("summaries"),
    );
    let args = [
        "solve",
        input,
        "--out",
        shard_out.to_str().unwrap(),
        "--plot",
        shard_plots.to_str().unwrap(),
    ];
    let (codes, files) = run_shards(&args, 3, &summaries);
    // 24 problems, round-robin: elbow_infeasible_heavy_load is first (sorted), in shard 1.
    assert_eq!(codes, [2, 0, 0]);
    let counts: Vec<usize> = files.iter().map(|f| data_lines(f).len()).collect();
    assert_eq!(counts, [8, 8, 8]);
    let merged = dir.path().join("merged.csv");
    let output = musco(&[
        "merge-summaries",
        summaries.to_str().unwrap(),
        "--summary",
        merged.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("merged 24 rows of 3 summaries"));
    // The unsharded summary, row for row and number for number (the wall times aside)…
    assert_eq!(untimed(&merged), untimed(&summary));
    // …and every row copied byte for byte from its shard's summary.
    let shard_lines: Vec<String> = files.iter().flat_map(|f| data_lines(f)).collect();
    let merged_lines = data_lines(&merged);
    assert_eq!(merged_lines.len(), 24);
    assert!(merged_lines.iter().all(|l| shard_lines.contains(l)));
    // The same files, byte for byte (the summaries' wall times aside).
    let mut compared = 0;
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        for suffix in ["solution.csv", "solution.sto"] {
            let file = format!("{name}/{name}_{suffix}");
            if out.join(&file).exists() {
                let bytes = std::fs::read(shard_out.join(&file)).unwrap();
                assert_eq!(bytes, std::fs::read(out.join(&file)).unwrap(), "{file}");
                compared += 1;
            }
        }
        let file = format!("{name}/{name}_summary.json");
        assert_eq!(
            untimed_json(&shard_out.join(&file)),
            untimed_json(&out.join(&file))
        );
    }
    assert_eq!(compared, 2 * 23, "23 solved problems");
    // One figure per solved problem, and the shared manifest lists every one of them:
    // three processes updated it at once without losing an entry.
    let manifest = std::fs::read_to_string(shard_plots.join(MANIFEST)).unwrap();
    assert_eq!(manifest.lines().count(), 23, "{manifest}");
    assert_eq!(
        manifest,
        std::fs::read_to_string(plots.join(MANIFEST)).unwrap()
    );
    for line in manifest.lines() {
        let name = line.split_once(' ').unwrap().1;
        let bytes = std::fs::read(shard_plots.join(name)).unwrap();
        assert_eq!(bytes, std::fs::read(plots.join(name)).unwrap(), "{name}");
    }
    let manifest = std::fs::read_to_string(summaries.join(MANIFEST)).unwrap();
    assert_eq!(manifest.lines().count(), 3, "{manifest}");
    // Leftovers of staging: none.
    for directory in [&shard_out, &shard_plots, &summaries] {
        let partial = walk(directory)
            .into_iter()
            .filter(|p| p.to_string_lossy().ends_with(".partial"))
            .collect::<Vec<_>>();
        assert!(partial.is_empty(), "{partial:?}");
    }
}

/// Every file under `directory`.
fn walk(directory: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(directory)
        .unwrap()
        .map(|e| e.unwrap().path())
        .flat_map(|p| if p.is_dir() { walk(&p) } else { vec![p] })
        .collect()
}

#[test]
fn resume_solves_only_what_is_missing_or_partial_and_keeps_what_the_user_changed() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = problem_directory(dir.path(), 6);
    let out = dir.path().join("out");
    let first = dir.path().join("first.csv");
    let run = |summary: &Path, extra: &[&str]| {
        let mut args = vec![
            "solve",
            inputs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        musco(&args)
    };
    assert_eq!(run(&first, &[]).status.code(), Some(2));
    let json = |name: &str| out.join(name).join(format!("{name}_summary.json"));
    let before = std::fs::read(json("p01")).unwrap();
    // What an interrupted run leaves (a problem not reached), a partial set, a user's edit.
    std::fs::remove_dir_all(out.join("p02")).unwrap();
    std::fs::remove_file(out.join("p04/p04_solution.sto")).unwrap();
    let edited = out.join("p05/p05_solution.csv");
    std::fs::write(&edited, "mine\n").unwrap();
    // The user's file is not replaced: refused before anything is solved.
    let second = dir.path().join("second.csv");
    let output = run(&second, &["--resume"]);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    assert!(stderr(&output).contains("p05_solution.csv"));
    assert!(stderr(&output).contains("--force"));
    assert_eq!(std::fs::read(&edited).unwrap(), b"mine\n");
    assert!(!out.join("p02").exists() && !second.exists());
    // With the edit gone, only the three incomplete problems are solved again.
    std::fs::remove_file(&edited).unwrap();
    let output = run(&second, &["--resume"]);
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(2), "{text}");
    for name in ["p02", "p04", "p05"] {
        assert!(
            text.contains(&format!("{name}: solved (objective")),
            "{text}"
        );
    }
    for name in ["p01", "p03", "p06", "elbow_minmax"] {
        assert!(
            text.contains(&format!("{name}: solved by an earlier run")),
            "{text}"
        );
    }
    // The infeasible problem's outputs (its summary) are complete too: not solved again, and
    // still counted as not solved.
    assert!(text.contains("elbow_infeasible_heavy_load: infeasible by an earlier run"));
    assert_eq!(std::fs::read(json("p01")).unwrap(), before);
    // The summary: the skipped problems' rows exactly as the first run wrote them, the
    // others' numbers the same (their wall times new).
    assert_eq!(untimed(&second), untimed(&first));
    let (first_lines, second_lines) = (data_lines(&first), data_lines(&second));
    for (a, b) in first_lines.iter().zip(&second_lines) {
        let rerun = ["p02", "p04", "p05"]
            .iter()
            .any(|n| a.contains(&format!("/{n}.toml")));
        if !rerun {
            assert_eq!(a, b);
        }
    }
    assert!(out.join("p04/p04_solution.sto").exists());
    // Everything complete: a shard with --resume solves nothing, and the JSON is the same.
    let third = dir.path().join("third.csv");
    let output = run(&third, &["--resume", "--shard", "2/3", "--json"]);
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(0), "{text}");
    assert_eq!(text.matches("by an earlier run").count(), 3, "{text}");
    assert!(!text.contains("(objective"), "{text}");
    let values: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(values.as_array().unwrap().len(), 3);
    // Shard 2 of [elbow_infeasible_heavy_load, elbow_minmax, p01, …, p06]: the 2nd, 5th, 8th.
    assert_eq!(values[0]["name"], "elbow_minmax");
    assert_eq!(values[2]["name"], "p06");
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json("elbow_minmax")).unwrap()).unwrap();
    assert_eq!(values[0], on_disk);
}

#[test]
fn fit_over_the_datasets_in_three_shards_merges_into_the_unsharded_batch() {
    let dir = tempfile::tempdir().unwrap();
    let datasets = root().join("datasets");
    let datasets = datasets.to_str().unwrap();
    let (summary, plots) = (dir.path().join("summary.csv"), dir.path().join("plots"));
    let output = musco(&[
        "fit",
        datasets,
        "--summary",
        summary.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ]);
    // Some bundled files need column flags: their series fail (bad input), the rest fit.
    assert_eq!(output.status.code(), Some(1));
    let (shard_plots, summaries) = (dir.path().join("shard-plots"), dir.path().join("s"));
    let args = ["fit", datasets, "--plot", shard_plots.to_str().unwrap()];
    let (codes, files) = run_shards(&args, 3, &summaries);
    assert!(codes.iter().all(|&c| c == 0 || c == 1), "{codes:?}");
    let merged = dir.path().join("merged.csv");
    let mut merge = vec!["merge-summaries"];
    merge.extend(files.iter().map(|f| f.to_str().unwrap()));
    merge.extend(["--summary", merged.to_str().unwrap()]);
    let output = musco(&merge);
    assert!(output.status.success(), "{}", stderr(&output));
    // A fit is deterministic: the merged summary is the unsharded one, byte for byte.
    let text = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), text);
    assert!(text.lines().count() > 10, "{text}");
    // Every row has the header's 17 columns, a failed series' too.
    let mut reader = csv::Reader::from_path(&summary).unwrap();
    let mut failed = 0;
    for record in reader.records() {
        let record = record.unwrap();
        assert_eq!(record.len(), 17);
        failed += usize::from(!record[16].is_empty());
    }
    assert!(failed > 0);
    // The figures and their shared manifest, as the unsharded run wrote them.
    let manifest = std::fs::read_to_string(plots.join(MANIFEST)).unwrap();
    assert_eq!(
        std::fs::read_to_string(shard_plots.join(MANIFEST)).unwrap(),
        manifest
    );
    for line in manifest.lines() {
        let name = line.split_once(' ').unwrap().1;
        let bytes = std::fs::read(shard_plots.join(name)).unwrap();
        assert_eq!(bytes, std::fs::read(plots.join(name)).unwrap(), "{name}");
    }
    // --resume: a shard whose summary and figures are complete does nothing…
    let mut again: Vec<&str> = args.to_vec();
    again.extend([
        "--shard",
        "2/3",
        "--resume",
        "--summary",
        files[1].to_str().unwrap(),
    ]);
    let output = musco(&again);
    assert!(
        stderr(&output).contains("nothing to do (--resume)"),
        "{}",
        stderr(&output)
    );
    assert!(output.stdout.is_empty());
    // …and one whose figure is gone runs again.
    let figure = manifest.lines().next().unwrap().split_once(' ').unwrap().1;
    std::fs::remove_file(shard_plots.join(figure)).unwrap();
    let mut all_resumed = 0;
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let mut again: Vec<&str> = args.to_vec();
        again.extend(["--shard", &shard, "--resume", "--summary"]);
        again.push(files[k - 1].to_str().unwrap());
        let output = musco(&again);
        all_resumed += usize::from(stderr(&output).contains("nothing to do"));
    }
    assert_eq!(all_resumed, 2);
    assert!(shard_plots.join(figure).exists());
    // Without a summary there is no record of what is done.
    let output = musco(&["fit", datasets, "--resume"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(stderr(&output).contains("--resume") && stderr(&output).contains("--summary"));
}

#[test]
fn a_shard_with_no_inputs_succeeds_and_names_clash_across_shards() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("problems");
    std::fs::create_dir(&inputs).unwrap();
    let text = std::fs::read_to_string(root().join("problems/elbow_effort.toml")).unwrap();
    std::fs::write(inputs.join("a.toml"), &text).unwrap();
    std::fs::write(inputs.join("b.toml"), &text).unwrap();
    let out = dir.path().join("out");
    let summary = dir.path().join("s.csv");
    let run = |shard: &str| {
        musco(&[
            "solve",
            inputs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            shard,
            "--summary",
            summary.to_str().unwrap(),
        ])
    };
    // a.toml and b.toml (shards 1 and 2) both name their problem elbow_effort: every shard
    // refuses, also the one that holds neither, as the unsharded batch would.
    for shard in ["1/3", "2/3", "3/3"] {
        let output = run(shard);
        assert_eq!(output.status.code(), Some(1), "{shard}");
        assert!(stderr(&output).contains("is also the name of"), "{shard}");
    }
    assert!(!out.exists() && !summary.exists());
    std::fs::write(
        inputs.join("b.toml"),
        text.replace("name = \"elbow_effort\"", "name = \"b\""),
    )
    .unwrap();
    let output = run("3/3");
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(stderr(&output).contains("shard 3/3: 0 of the batch's 2 inputs"));
    assert_eq!(
        std::fs::read_to_string(&summary).unwrap().lines().count(),
        1
    );
}

#[test]
fn bad_shard_values_and_summaries_are_refused_naming_the_flag_or_file() {
    let problem = root().join("problems/elbow_effort.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (value, fragment) in [
        ("0/3", "K counts from 1"),
        ("4/3", "more than the N = 3 parts"),
        ("1/0", "N must be at least 1"),
        ("abc", "is not K/N"),
        ("3", "is not K/N"),
        ("-1/3", "is not K/N"),
        ("1/2/3", "is not K/N"),
        ("", "is not K/N"),
    ] {
        for command in [
            vec![
                "solve",
                problem.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            vec!["fit", "datasets/synthetic_hill_noise_free.csv"],
        ] {
            let mut args = command.clone();
            args.extend(["--shard", value]);
            let output = musco(&args);
            let text = stderr(&output);
            assert_eq!(output.status.code(), Some(1), "{value}: {text}");
            assert!(
                text.contains("--shard") && text.contains(fragment),
                "{value}: {text}"
            );
            assert!(!text.contains("panicked"), "{text}");
        }
    }
    assert!(!out.exists());
    // A 0-based array is told how to count from 1.
    let output = musco(&["fit", "x.csv", "--shard", "0/4"]);
    assert!(stderr(&output).contains("--array=1-4"));
    // merge-summaries: a file that is no summary, summaries of two kinds, one named twice.
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let solve = write(
        "solve.csv",
        "file,name,status,objective,iterations,solve_time_s,assembly_time_s,scheme,\
         mesh_intervals,max_defect,max_moment_error_Nm,diagnosis\na.toml,a,solved,1,2,3,4,\
         trapezoidal,5,6,7,\n",
    );
    let fit = write(
        "fit.csv",
        "file,series,residuals,n,a,b,f0,se_a,se_b,se_f0,c,v0,rmse,r2,iterations,identifiable,\
         error\n",
    );
    let other = write("other.csv", "x,y\n1,2\n");
    let merged = dir.path().join("merged.csv");
    let merged = merged.to_str().unwrap();
    for (inputs, fragment) in [
        (
            vec![other.as_str()],
            "is not a summary of `musco solve` or `musco fit`",
        ),
        (
            vec![solve.as_str(), fit.as_str()],
            "has another header than",
        ),
        (
            vec![solve.as_str(), solve.as_str()],
            "the shards of a batch are disjoint",
        ),
    ] {
        let mut args = vec!["merge-summaries"];
        args.extend(&inputs);
        args.extend(["--summary", merged]);
        let output = musco(&args);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{text}");
        assert!(text.contains(fragment), "{text}");
        assert!(text.contains(inputs.last().unwrap()), "{text}");
    }
    assert!(!Path::new(merged).exists());
    // The user's file is not replaced without --force.
    std::fs::write(merged, "mine\n").unwrap();
    let output = musco(&["merge-summaries", &solve, "--summary", merged]);
    assert_eq!(output.status.code(), Some(1));
    assert!(stderr(&output).contains("--force"));
    assert_eq!(std::fs::read_to_string(merged).unwrap(), "mine\n");
    let output = musco(&["merge-summaries", &solve, "--summary", merged, "--force"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        std::fs::read_to_string(merged).unwrap(),
        std::fs::read_to_string(&solve).unwrap()
    );
}

#[test]
fn resume_after_sigterm_solves_exactly_the_problems_the_interrupted_run_did_not_finish() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = problem_directory(dir.path(), 12);
    std::fs::remove_file(inputs.join("elbow_infeasible_heavy_load.toml")).unwrap();
    std::fs::remove_file(inputs.join("elbow_minmax.toml")).unwrap();
    let out = dir.path().join("out");
    // A finer mesh: about 0.15 s a problem, so that SIGTERM comes in the middle.
    let args = [
        "solve",
        inputs.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "mesh.intervals=1500",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !(out.exists() && walk(&out).iter().any(|p| p.ends_with(MANIFEST))) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before SIGTERM"
        );
        assert!(
            start.elapsed().as_secs() < 20,
            "no problem finished in 20 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(143), "{}", stderr(&output));
    // The problems the interrupted run finished: all three files, none of the others.
    let complete = |name: &str| {
        ["solution.csv", "solution.sto", "summary.json"]
            .iter()
            .all(|s| out.join(name).join(format!("{name}_{s}")).exists())
    };
    let names: Vec<String> = (1..=12).map(|i| format!("p{i:02}")).collect();
    let finished: Vec<&String> = names.iter().filter(|n| complete(n)).collect();
    assert!(!finished.is_empty() && finished.len() < 12, "{finished:?}");
    let mut resume = args.to_vec();
    resume.push("--resume");
    let output = musco(&resume);
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(0), "{text}");
    for name in &names {
        let skipped = text.contains(&format!("{name}: solved by an earlier run"));
        let solved = text.contains(&format!("{name}: solved (objective"));
        assert_eq!(skipped, finished.contains(&name), "{name}: {text}");
        assert_eq!(solved, !skipped, "{name}: {text}");
        assert!(complete(name), "{name}");
    }
    // Copies of one problem: the same solution, whichever run solved it.
    let csv = |name: &str| std::fs::read(out.join(name).join(format!("{name}_solution.csv")));
    let first = csv("p01").unwrap();
    assert!(names.iter().all(|n| csv(n).unwrap() == first));
    assert!(walk(&out)
        .iter()
        .all(|p| !p.to_string_lossy().ends_with(".partial")));
}

#[test]
fn shards_given_one_summary_file_refuse_to_replace_each_others_rows() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = problem_directory(dir.path(), 16);
    let (out, summary) = (dir.path().join("out"), dir.path().join("summary.csv"));
    let args = |shard: &str, intervals: &str| -> Vec<String> {
        [
            "solve",
            inputs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            shard,
            "--summary",
            summary.to_str().unwrap(),
            "--set",
            &format!("mesh.intervals={intervals}"),
        ]
        .map(String::from)
        .into()
    };
    // Shard 2 on a fine mesh (about a second) begins; shard 1, on a coarse one, ends while it
    // runs and writes the summary both were given.
    let mut slow = Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(args("2/2", "1500"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !(out.exists() && walk(&out).iter().any(|p| p.ends_with(MANIFEST))) {
        assert!(slow.try_wait().unwrap().is_none(), "shard 2 ended too soon");
        assert!(start.elapsed().as_secs() < 20);
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let fast = musco(
        &args("1/2", "100")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let output = slow.wait_with_output().unwrap();
    // (Shard 1 holds the infeasible problem: status 2.)
    assert_eq!(fast.status.code(), Some(2), "{}", stderr(&fast));
    let written = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(written.lines().count(), 10, "shard 1's 9 rows");
    // Shard 2 solved its problems but does not replace shard 1's rows with its own.
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(text.contains("written by another process"), "{text}");
    assert!(text.contains("summary.csv"), "{text}");
    assert_eq!(std::fs::read_to_string(&summary).unwrap(), written);
    // Run after shard 1 has ended, shard 2 refuses before solving anything.
    let output = musco(
        &args("2/2", "100")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(text.contains("holds the summary of other inputs"), "{text}");
    assert!(!text.contains("(objective"), "{text}");
    assert_eq!(std::fs::read_to_string(&summary).unwrap(), written);
    // Its own summary it replaces, as any run does.
    let output = musco(
        &args("1/2", "100")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(!stderr(&output).contains("another"), "{}", stderr(&output));
}

#[test]
fn fit_shards_refuse_figure_names_that_clash_across_the_batch() {
    let dir = tempfile::tempdir().unwrap();
    let data = root().join("datasets/synthetic_hill_noise_free.csv");
    for sub in ["a", "b"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
        std::fs::copy(&data, dir.path().join(sub).join("same.csv")).unwrap();
    }
    let plots = dir.path().join("plots");
    // a/same.csv is in shard 1, b/same.csv in shard 2: both would write plots/same.svg.
    for shard in ["1/2", "2/2"] {
        let output = musco(&[
            "fit",
            dir.path().join("a").to_str().unwrap(),
            dir.path().join("b").to_str().unwrap(),
            "--plot",
            plots.to_str().unwrap(),
            "--shard",
            shard,
        ]);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{shard}: {text}");
        assert!(
            text.contains("both would write figures named same"),
            "{text}"
        );
    }
    assert!(!plots.exists());
}

#[test]
fn merge_with_the_inputs_follows_the_batch_order_of_files_named_out_of_order() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = problem_directory(dir.path(), 3);
    let files: Vec<String> = ["p03.toml", "elbow_minmax.toml", "p01.toml", "p02.toml"]
        .iter()
        .map(|f| inputs.join(f).to_str().unwrap().to_string())
        .collect();
    let mut args: Vec<&str> = vec!["solve"];
    args.extend(files.iter().map(String::as_str));
    let out = dir.path().join("out");
    args.extend(["--out", out.to_str().unwrap()]);
    let summary = dir.path().join("summary.csv");
    let mut unsharded = args.clone();
    unsharded.extend(["--summary", summary.to_str().unwrap()]);
    assert!(musco(&unsharded).status.success());
    let summaries = dir.path().join("summaries");
    let (codes, _) = run_shards(&args, 2, &summaries);
    assert_eq!(codes, [0, 0]);
    let merge = |extra: &[&str]| {
        let merged = dir.path().join("merged.csv");
        let mut command = vec!["merge-summaries", summaries.to_str().unwrap()];
        command.extend(["--summary", merged.to_str().unwrap(), "--force"]);
        command.extend_from_slice(extra);
        let output = musco(&command);
        (output, merged)
    };
    // By path: p01, p02, p03 — not the order the batch named them in.
    let (output, merged) = merge(&[]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_ne!(untimed(&merged), untimed(&summary));
    // With the inputs as the shards were given them: the unsharded summary.
    let mut with_inputs = Vec::new();
    for file in &files {
        with_inputs.extend(["--inputs", file.as_str()]);
    }
    let (output, merged) = merge(&with_inputs);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(untimed(&merged), untimed(&summary));
    // A row of an input not given is refused.
    let (output, _) = merge(&with_inputs[..6]);
    assert_eq!(output.status.code(), Some(1));
    assert!(stderr(&output).contains("--inputs") && stderr(&output).contains("p02.toml"));
}
