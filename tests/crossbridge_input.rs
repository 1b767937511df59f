//! Bad input to the cross-bridge model and the `musco huxley` command line: clear errors that
//! name the key (and file and line), never a panic; outputs written all-or-nothing.

use std::path::Path;
use std::process::Command;

use musco::muscle::crossbridge::*;

fn huxley() -> HuxleyRates {
    HuxleyRates::huxley_1957(15.6, 53.33)
}

fn error_of<T: std::fmt::Debug>(result: musco::Result<T>) -> String {
    result.unwrap_err().to_string()
}

#[test]
fn negative_rates_and_non_positive_h_are_rejected() {
    let mut rates = huxley();
    rates.detachment_rate = -1.0;
    let message = error_of(CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0));
    assert!(
        message.contains("rates.detachment_rate") && message.contains("-1"),
        "{message}"
    );
    let mut rates = huxley();
    rates.attachment_range = 0.0;
    let message = error_of(CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0));
    assert!(message.contains("rates.attachment_range"), "{message}");
    let mut rates = huxley();
    rates.overstretch_detachment_rate = f64::NAN;
    assert!(CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0).is_err());
}

#[test]
fn piecewise_linear_rates_are_checked() {
    let unsorted = RateFunctions::PiecewiseLinear(PiecewiseLinearRates {
        attachment: PiecewiseLinearRate {
            knots: vec![[0.0, 0.0], [10.0, 5.0], [5.0, 0.0]],
        },
        detachment: PiecewiseLinearRate {
            knots: vec![[0.0, 1.0]],
        },
    });
    let message = error_of(CrossBridgeModel::new(unsorted, 1.0));
    assert!(
        message.contains("rates.attachment.knots[2]") && message.contains("sorted"),
        "{message}"
    );
    let open_ended = RateFunctions::PiecewiseLinear(PiecewiseLinearRates {
        attachment: PiecewiseLinearRate {
            knots: vec![[0.0, 0.0], [10.0, 5.0]],
        },
        detachment: PiecewiseLinearRate {
            knots: vec![[0.0, 1.0]],
        },
    });
    let message = error_of(CrossBridgeModel::new(open_ended, 1.0));
    assert!(message.contains("must be 0 at both end knots"), "{message}");
    let negative = RateFunctions::PiecewiseLinear(PiecewiseLinearRates {
        attachment: PiecewiseLinearRate {
            knots: vec![[0.0, 0.0], [5.0, 1.0], [10.0, 0.0]],
        },
        detachment: PiecewiseLinearRate {
            knots: vec![[0.0, -3.0]],
        },
    });
    let message = error_of(CrossBridgeModel::new(negative, 1.0));
    assert!(message.contains("rates.detachment.knots[0]"), "{message}");
}

#[test]
fn grid_errors_are_clear() {
    let model = CrossBridgeModel::new(RateFunctions::Huxley1957(huxley()), 1.0).unwrap();
    // Too coarse: 15.6/5.2 = 3 cells per h.
    let message = error_of(model.grid(&GridSpec::new(-200.0, 40.0, 5.2)));
    assert!(
        message.contains("grid too coarse") && message.contains("grid.cell_width"),
        "{message}"
    );
    // h = 15.6 is not a multiple of 0.25.
    let message = error_of(model.grid(&GridSpec::new(-200.0, 40.0, 0.25)));
    assert!(
        message.contains("not a cell edge") && message.contains("15.6"),
        "{message}"
    );
    // The grid must contain the breakpoints with margin.
    let message = error_of(model.grid(&GridSpec::new(-200.0, 15.6, 0.156)));
    assert!(message.contains("grid.x_max"), "{message}");
    let message = error_of(model.grid(&GridSpec::new(40.0, -200.0, 0.156)));
    assert!(message.contains("x_min < x_max"), "{message}");
    let message = error_of(model.grid(&GridSpec::new(-200.0, 40.0, -0.1)));
    assert!(message.contains("grid.cell_width"), "{message}");
}

#[test]
fn a_grid_too_short_for_the_velocity_is_an_error() {
    // Compressed bridges at v_s = 1600 nm/s decay over v_s/g2 ≈ 7.7 nm: 20 nm is too short.
    let model = CrossBridgeModel::new(RateFunctions::Huxley1957(huxley()), 1.0).unwrap();
    let grid = model.grid(&GridSpec::new(-20.0, 40.0, 0.156)).unwrap();
    let message = error_of(steady_distribution(&model, &grid, 1600.0, 1.0));
    assert!(
        message.contains("grid.x_min") && message.contains("grid too short"),
        "{message}"
    );
    // And during a transient: a long fast shortening carries attached bridges out.
    let spec = TransientSpec {
        duration: 0.05,
        time_step: 1e-4,
        initial: InitialState::Isometric,
        loading: Loading::PrescribedVelocity {
            segments: vec![VelocitySegment {
                start_time: 0.0,
                shortening_velocity: 1600.0,
                shortening_step: 0.0,
            }],
        },
        activation: None,
        snapshot_times: vec![],
    };
    let message = error_of(simulate(&model, &grid, &spec));
    assert!(
        message.contains("grid.x_min") && message.contains("t = "),
        "{message}"
    );
}

#[test]
fn transient_settings_are_checked() {
    let model = CrossBridgeModel::new(RateFunctions::Huxley1957(huxley()), 1.0).unwrap();
    let grid = model.grid(&GridSpec::new(-200.0, 40.0, 0.156)).unwrap();
    let mut spec = TransientSpec {
        duration: 0.1,
        time_step: 0.0,
        initial: InitialState::Isometric,
        loading: Loading::PrescribedVelocity { segments: vec![] },
        activation: None,
        snapshot_times: vec![],
    };
    assert!(error_of(simulate(&model, &grid, &spec)).contains("transient.time_step"));
    spec.time_step = 1e-3;
    spec.activation = Some(ActivationCoupling {
        dynamics: Default::default(),
        excitation: vec![[0.0, 1.5]],
    });
    assert!(error_of(simulate(&model, &grid, &spec)).contains("transient.activation.excitation[0]"));
    spec.activation = None;
    spec.snapshot_times = vec![0.2];
    assert!(error_of(simulate(&model, &grid, &spec)).contains("transient.snapshot_times[0]"));
}

fn musco(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_musco"))
        .args(args)
        .output()
        .unwrap()
}

fn problem(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn cli_writes_a_fit_ready_force_velocity_curve_and_refuses_to_overwrite_edited_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_str = out.display().to_string();
    let run = musco(&[
        "huxley",
        &problem("huxley_1957.toml"),
        "--out",
        &out_str,
        "--json",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let a_over_f0 = summary["hill_fit"]["a_over_f0"].as_f64().unwrap();
    assert!((a_over_f0 - 0.1964).abs() < 1e-4, "{a_over_f0}");
    let numerical = summary["max_shortening_velocity"].as_f64().unwrap();
    let closed = summary["closed_form_max_shortening_velocity"]
        .as_f64()
        .unwrap();
    assert!((numerical / closed - 1.0).abs() < 1e-5);

    // velocity,force: normalised, shortening positive, 20 lengthening + 100 shortening rows.
    let text = std::fs::read_to_string(out.join("force_velocity.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("velocity,force"));
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (v, f) = l.split_once(',').unwrap();
            (v.parse().unwrap(), f.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 120);
    assert_eq!(rows[20], (0.0, 1.0));
    let (last_v, last_f) = rows[119];
    assert_eq!(last_v, 1.0);
    assert!(last_f.abs() < 1e-9, "F(v_max) = {last_f}");
    assert!(
        rows.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1),
        "monotone curve"
    );
    for file in [
        "steady_state.csv",
        "steady_distributions.csv",
        "summary.json",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }

    // A second run replaces musco's own unchanged outputs with the same bytes.
    let before = std::fs::read(out.join("force_velocity.csv")).unwrap();
    let again = musco(&["huxley", &problem("huxley_1957.toml"), "--out", &out_str]);
    assert_eq!(again.status.code(), Some(0));
    assert_eq!(
        std::fs::read(out.join("force_velocity.csv")).unwrap(),
        before
    );
    // Once the user edits an output it is theirs: exit 1 without --force, nothing changed.
    std::fs::write(out.join("force_velocity.csv"), b"edited\n").unwrap();
    let again = musco(&["huxley", &problem("huxley_1957.toml"), "--out", &out_str]);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(
        std::fs::read(out.join("force_velocity.csv")).unwrap(),
        b"edited\n"
    );
    let forced = musco(&[
        "huxley",
        &problem("huxley_1957.toml"),
        "--out",
        &out_str,
        "--force",
    ]);
    assert!(forced.status.success());
    // Deterministic: the same bytes again.
    assert_eq!(
        std::fs::read(out.join("force_velocity.csv")).unwrap(),
        before
    );
}

#[test]
fn musco_fit_on_the_written_curve_gives_the_hill_constants_musco_huxley_reports() {
    // The two-command bridge: `musco huxley … --out DIR`, then `musco fit DIR/force_velocity.csv`.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_str = out.display().to_string();
    let huxley = musco(&[
        "huxley",
        &problem("huxley_1957.toml"),
        "--out",
        &out_str,
        "--json",
    ]);
    assert!(
        huxley.status.success(),
        "{}",
        String::from_utf8_lossy(&huxley.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&huxley.stdout).unwrap();
    let reported = &summary["hill_fit"];

    let csv = out.join("force_velocity.csv").display().to_string();
    let fit = musco(&["fit", &csv, "--json"]);
    assert!(
        fit.status.success(),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );
    // One JSON object per series; the file has one.
    let objects: Vec<serde_json::Value> = serde_json::Deserializer::from_slice(&fit.stdout)
        .into_iter()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(objects.len(), 1);
    let fitted = &objects[0];
    // The 20 lengthening rows go to the eccentric side, the 100 shortening rows are fitted.
    assert_eq!(fitted["n"].as_u64(), Some(100));
    assert_eq!(fitted["n_lengthening"].as_u64(), Some(20));

    let agree = |what: &str, x: &serde_json::Value, y: &serde_json::Value| {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        assert!(
            ((x - y) / y).abs() <= 1e-9,
            "{what}: musco huxley {x} vs musco fit {y}"
        );
    };
    let a_over_f0 = reported["a_over_f0"].as_f64().unwrap();
    assert!((a_over_f0 - 0.196398).abs() < 1e-6, "{a_over_f0}");
    agree("a/F0", &reported["a_over_f0"], &fitted["a_over_f0"]);
    for end in 0..2 {
        agree(
            "a/F0 95 % bound",
            &reported["ci95"]["a_over_f0"][end],
            &fitted["ci95"]["a_over_f0"][end],
        );
    }
    for key in ["a", "b", "f0", "v0"] {
        agree(key, &reported[key], &fitted[key]);
    }
}

#[test]
fn a_curve_too_short_for_the_hill_fit_names_the_steady_points_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(problem("huxley_1957.toml")).unwrap();
    let path = dir.path().join("two_points.toml");
    std::fs::write(&path, base.replace("points = 100", "points = 2")).unwrap();
    let out = dir.path().join("out").display().to_string();
    let run = musco(&["huxley", &path.display().to_string(), "--out", &out]);
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("two_points.toml")
            && stderr.contains("key `points`")
            && stderr.contains("hill_fit.points")
            && stderr.contains("at least 3"),
        "{stderr}"
    );
    assert!(!dir.path().join("out").join("summary.json").exists());
}

#[test]
fn cli_names_file_line_and_key_of_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    };
    let base = std::fs::read_to_string(problem("huxley_1957.toml")).unwrap();
    let out = dir.path().join("out").display().to_string();

    let typo = write(
        "typo.toml",
        &base.replace("detachment_rate = 10.0", "detachment_rat = 10.0"),
    );
    let run = musco(&["huxley", &typo, "--out", &out]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1));
    assert!(
        stderr.contains("typo.toml")
            && stderr.contains("line")
            && stderr.contains("detachment_rat"),
        "{stderr}"
    );

    let negative = write(
        "negative.toml",
        &base.replace("attachment_rate = 43.33", "attachment_rate = -43.33"),
    );
    let run = musco(&["huxley", &negative, "--out", &out]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1));
    assert!(
        stderr.contains("negative.toml") && stderr.contains("line 11") && stderr.contains("-43.33"),
        "{stderr}"
    );

    let coarse = write(
        "coarse.toml",
        &base.replace("cell_width = 0.0975", "cell_width = 7.8"),
    );
    let run = musco(&["huxley", &coarse, "--out", &out]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1));
    assert!(
        stderr.contains("coarse.toml") && stderr.contains("grid too coarse"),
        "{stderr}"
    );
    assert!(!dir.path().join("out").join("force_velocity.csv").exists());
}
