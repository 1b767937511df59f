//! The bundled measured data sets: a published fit reproduced (Baratta et al. 1995), the
//! identifiability verdict on a nearly linear and a well-curved set, and every set fittable
//! with the command documented in `datasets/README.md`.

use std::path::{Path, PathBuf};
use std::process::Command;

use musco::fit::series::{fit_series, SeriesOptions};
use musco::fit::{FitOptions, ResidualKind};
use musco::io::dataset::{read_force_velocity, ColumnSelection};

fn dataset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets")
        .join(name)
}

#[test]
fn baratta_1995_published_v0_and_p0_within_two_percent() {
    // Fig. 5g of Baratta et al. (1995) prints its fit: a = 2920 g, b = 5.4 cm/s, V0 = 5.84 cm/s,
    // P0 = 3150 g, for load-moving (isotonic) trials: velocity carries the error.
    let selection = ColumnSelection {
        velocity: Some("velocity_mid_cm_per_s".into()),
        force: Some("load_kg".into()),
        ..ColumnSelection::default()
    };
    let table =
        read_force_velocity(&dataset("baratta_1995_cat_soleus_fig5g.csv"), &selection).unwrap();
    assert_eq!(table.velocity.unit.as_deref(), Some("cm/s"));
    assert_eq!(table.force.unit.as_deref(), Some("kg"));
    let options = SeriesOptions {
        fit: FitOptions {
            residuals: ResidualKind::Velocity,
            ..FitOptions::default()
        },
        ..SeriesOptions::default()
    };
    let fit = fit_series(&table, &table.series[0], &options).fit.unwrap();
    let v0 = fit.v0.value;
    let p0 = fit.constants.f0;
    assert!((v0 / 5.84 - 1.0).abs() < 0.02, "V0 = {v0}");
    assert!((p0 / 3.150 - 1.0).abs() < 0.02, "P0 = {p0} kg");
    // a and b differ more (3.03 kg, 5.66 cm/s) because they are poorly determined: the
    // published values lie well inside the 95 % intervals, which reach zero.
    assert!(fit.ci95[0][0] < 2.920 && 2.920 < fit.ci95[0][1]);
    assert!(fit.ci95[1][0] < 5.4 && 5.4 < fit.ci95[1][1]);
    assert!(!fit.identifiability.identifiable());
    assert!(fit.identifiability.ci_ratio[0].is_infinite());
}

#[test]
fn identifiability_verdict_on_nearly_linear_and_well_curved_data() {
    // Holzer et al. 2023, participant 1: in vivo human data, force falls almost linearly
    // with velocity after the isometric point; the best positive fit drives a to 0.
    let selection = ColumnSelection {
        velocity: Some("gm_fascicle_velocity_mm_per_s".into()),
        series: Some("participant".into()),
        ..ColumnSelection::default()
    };
    let table = read_force_velocity(
        &dataset("holzer_2023_human_gastrocnemius_medialis_in_vivo.csv"),
        &selection,
    )
    .unwrap();
    assert_eq!(table.series.len(), 11);
    for data in &table.series {
        let report = fit_series(&table, data, &SeriesOptions::default());
        let fit = report.fit.as_ref().unwrap();
        assert!(
            !fit.identifiability.identifiable(),
            "participant {:?}",
            data.label
        );
        assert!(report
            .warnings
            .iter()
            .any(|w| w.contains("not identifiable")));
    }
    // Synthetic, a/F0 = 0.25 over 0–0.9 v0 with 1 % noise: clearly curved.
    let table = read_force_velocity(
        &dataset("synthetic_hill_F0-1_n20_noise1pct_seed1.csv"),
        &ColumnSelection::default(),
    )
    .unwrap();
    let report = fit_series(&table, &table.series[0], &SeriesOptions::default());
    let fit = report.fit.unwrap();
    assert!(
        fit.identifiability.identifiable(),
        "{:?}",
        fit.identifiability
    );
    assert!(fit.identifiability.ci_ratio.iter().all(|&r| r < 1.2));
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
}

/// The commands of `datasets/README.md` (kept in step with it by `readme_lists_every_command`).
const COMMANDS: [&str; 14] = [
    "baratta_1995_cat_soleus_fig5g.csv --force-column load_kg --velocity-column velocity_mid_cm_per_s --residuals velocity",
    "brown_scott_loeb_1996_cat_soleus_fig8a_concentric.csv --shortening-negative",
    "brown_scott_loeb_1996_cat_soleus_fig9a_eccentric.csv --shortening-negative --eccentric --f0 1",
    "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv --series-column series",
    "holzer_2023_human_gastrocnemius_medialis_in_vivo.csv --velocity-column gm_fascicle_velocity_mm_per_s --series-column participant",
    "joyce_rack_westbury_1969_cat_soleus_fig5.csv --series-column stim_rate_pps --shortening-negative --eccentric",
    "mashima_akazawa_kushima_fujii_1972_frog_fig4.csv --series-column curve --where method=isotonic_shortening --residuals velocity",
    "scott_brown_loeb_1996_cat_soleus_fig4a.csv --shortening-negative --eccentric",
    "vanderzee_2024_human_quadriceps_torque_angular_velocity.csv --force-column torque_N_m --f0 259.426 --eccentric",
    "synthetic_hill_F0-1_n15_noise3pct_seed2.csv",
    "synthetic_hill_F0-1_n20_noise1pct_seed1.csv",
    "synthetic_hill_F0-300_n25_noise1pct_seed4.csv",
    "synthetic_hill_F0-300_n30_noise2pct_seed3.csv",
    "synthetic_hill_noise_free.csv",
];

/// Series of a documented command whose best fit is degenerate: Mashima et al. curve 6 has 3
/// shortening points (no degrees of freedom) and interpolates a step, b ≈ 4.5e-13 L0/s with
/// F0 ≈ 4.4e10.
const DEGENERATE: [(&str, &str); 1] = [("mashima_akazawa_kushima_fujii_1972_frog_fig4.csv", "6")];

#[test]
fn every_bundled_set_fits_with_its_documented_command() {
    for command in COMMANDS {
        let mut words = command.split_whitespace();
        let file = dataset(words.next().unwrap());
        let output = Command::new(env!("CARGO_BIN_EXE_musco"))
            .arg("fit")
            .arg(&file)
            .args(words)
            .arg("--json")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        // A series whose best fit is degenerate fails with exit status 2 (docs/fitting.md,
        // "No usable fit"); every other series of every command fits.
        let degenerate = DEGENERATE.iter().find(|(c, _)| command.starts_with(c));
        match degenerate {
            None => assert!(output.status.success(), "{command}: {stderr}"),
            Some((_, series)) => {
                assert_eq!(output.status.code(), Some(2), "{command}: {stderr}");
                assert!(
                    stderr.contains(&format!("[series {series}]: no usable Hill curve")),
                    "{command}: {stderr}"
                );
            }
        }
        let stdout = String::from_utf8(output.stdout).unwrap();
        let mut objects = 0;
        for line in stdout.lines() {
            let value: serde_json::Value = serde_json::from_str(line).unwrap();
            let concentric = value.get("a").is_some_and(|a| a.is_number());
            let eccentric = value
                .pointer("/eccentric/plateau/value")
                .is_some_and(|p| p.is_number());
            let expected_failure = degenerate.is_some_and(|(_, series)| {
                value.get("series").and_then(|s| s.as_str()) == Some(series)
                    && value
                        .get("error")
                        .and_then(|e| e.as_str())
                        .is_some_and(|e| e.contains("no usable Hill curve"))
            });
            assert!(
                concentric || eccentric || expected_failure,
                "{command}: {line}"
            );
            objects += 1;
        }
        assert!(objects >= 1, "{command}");
    }
}

#[test]
fn readme_lists_every_command() {
    let readme = std::fs::read_to_string(dataset("README.md")).unwrap();
    for command in COMMANDS {
        assert!(
            readme.contains(&format!("musco fit datasets/{command}")),
            "README lacks: {command}"
        );
    }
    // And every CSV in datasets/ has a command.
    for entry in std::fs::read_dir(dataset("")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".csv") {
            assert!(
                COMMANDS.iter().any(|c| c.starts_with(&name)),
                "no command for {name}"
            );
        }
    }
}

#[test]
fn scott_1996_text_values_and_brown_1996_eccentric_plateau() {
    // Scott, Brown & Loeb (1996) p. 211: F = 0.5 F0 at 0.5 L0/s and 0.3 F0 at 1 L0/s
    // shortening; vmax ≈ 4.65 L0/s read off their Fig. 4.
    let table = read_force_velocity(
        &dataset("scott_brown_loeb_1996_cat_soleus_fig4a.csv"),
        &ColumnSelection::default(),
    )
    .unwrap();
    let options = SeriesOptions {
        shortening_negative: true,
        eccentric: true,
        ..SeriesOptions::default()
    };
    let report = fit_series(&table, &table.series[0], &options);
    let fit = report.fit.unwrap();
    let hill = fit.constants;
    assert!(
        (hill.force(0.5) / hill.f0 - 0.5).abs() < 0.03,
        "{}",
        hill.force(0.5) / hill.f0
    );
    assert!(
        (hill.force(1.0) / hill.f0 - 0.3).abs() < 0.03,
        "{}",
        hill.force(1.0) / hill.f0
    );
    assert!(
        fit.v0.ci95[0] < 4.65 && 4.65 < fit.v0.ci95[1],
        "{:?}",
        fit.v0
    );
    assert_eq!(report.eccentric_velocity.len(), 39);
    // Brown, Scott & Loeb (1996) Fig. 9A: lengthening plateau ≈ 1.5–1.6 F0 (forces are F/F0).
    let table = read_force_velocity(
        &dataset("brown_scott_loeb_1996_cat_soleus_fig9a_eccentric.csv"),
        &ColumnSelection::default(),
    )
    .unwrap();
    let options = SeriesOptions {
        fit: FitOptions {
            fixed_f0: Some(1.0),
            ..FitOptions::default()
        },
        shortening_negative: true,
        eccentric: true,
        ..SeriesOptions::default()
    };
    let report = fit_series(&table, &table.series[0], &options);
    assert!(report.fit.is_err() && !report.failed());
    let eccentric = report.eccentric.unwrap().unwrap();
    assert!(
        (1.5..=1.65).contains(&eccentric.plateau.value),
        "{:?}",
        eccentric.plateau
    );
}
