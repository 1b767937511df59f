//! Reliability of `musco fit` (issue 14): 10,000 noisy synthetic series, forces dipping below
//! zero near v0 included, are all fitted with finite constants whose 95 % intervals cover the
//! truth; a reversed sign convention and a zero iteration limit are bad input (exit status 1).

use std::path::PathBuf;
use std::process::Command;

use musco::fit::series::{fit_series, SeriesOptions};
use musco::io::dataset::{Column, ForceVelocityTable, SeriesData};
use musco::muscle::HillConstants;

/// xorshift64* with Box–Muller: reproducible standard normal deviates, no crates.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn table(series: Vec<SeriesData>) -> ForceVelocityTable {
    ForceVelocityTable {
        path: PathBuf::from("synthetic.csv"),
        provenance: Vec::new(),
        velocity: Column {
            name: "velocity".into(),
            unit: None,
        },
        force: Column {
            name: "force".into(),
            unit: None,
        },
        weights: None,
        series_column: None,
        series,
    }
}

#[test]
fn ten_thousand_noisy_series_are_all_fitted_and_covered() {
    const SERIES: usize = 10_000;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut truths = Vec::with_capacity(SERIES);
    let mut data = Vec::with_capacity(SERIES);
    let mut with_negative = 0;
    // What the old rule (forces below −1 % of the largest refused) would have refused.
    let mut refused_before = 0;
    for _ in 0..SERIES {
        let f0 = if rng.uniform() < 0.5 { 1.0 } else { 300.0 };
        let a = f0 * (0.15 + 0.35 * rng.uniform());
        let b = 0.1 + 0.9 * rng.uniform();
        let truth = HillConstants { a, b, f0 };
        let v0 = b * f0 / a;
        let n = 15 + (rng.next() % 16) as usize;
        let noise = 0.01 + 0.02 * rng.uniform();
        let velocity: Vec<f64> = (0..n).map(|i| v0 * i as f64 / (n - 1) as f64).collect();
        let force: Vec<f64> = velocity
            .iter()
            .map(|&v| truth.force(v) + noise * f0 * rng.normal())
            .collect();
        with_negative += usize::from(force.iter().any(|&f| f < 0.0));
        let f_max = force.iter().copied().fold(f64::MIN, f64::max);
        refused_before += usize::from(force.iter().any(|&f| f < -0.01 * f_max));
        data.push(SeriesData {
            label: None,
            velocity,
            force,
            weights: None,
            lines: (2..2 + n).collect(),
        });
        truths.push(truth);
    }
    // Every series is a separate table: one shared one would be fitted in parallel anyway,
    // but per-series tables keep the truth next to its report.
    let shared = table(Vec::new());
    let options = SeriesOptions::default();
    let mut fitted = 0;
    let mut covered = [0usize; 3];
    let mut failures = Vec::new();
    for (truth, series) in truths.iter().zip(&data) {
        let report = fit_series(&shared, series, &options);
        match &report.fit {
            Ok(fit) => {
                let c = fit.constants;
                assert!(
                    [c.a, c.b, c.f0].iter().all(|x| x.is_finite())
                        && fit.standard_errors.iter().all(|x| x.is_finite()),
                    "{fit:?}"
                );
                fitted += 1;
                for (k, t) in [truth.a, truth.b, truth.f0].iter().enumerate() {
                    let [lo, hi] = fit.ci95[k];
                    covered[k] += usize::from(lo <= *t && *t <= hi);
                }
            }
            Err(reason) => failures.push(reason.clone()),
        }
    }
    let fraction = covered.map(|c| c as f64 / SERIES as f64);
    println!(
        "fitted {fitted} of {SERIES} ({with_negative} with a negative force, \
         {refused_before} below −1 % of the largest); 95 % CI coverage a {:.4}, b {:.4}, \
         F0 {:.4}",
        fraction[0], fraction[1], fraction[2]
    );
    assert!(with_negative > 500, "{with_negative} series dip below zero");
    assert_eq!(
        fitted,
        SERIES,
        "failures: {:?}",
        &failures[..failures.len().min(5)]
    );
    for (name, f) in ["a", "b", "F0"].iter().zip(fraction) {
        assert!(f >= 0.90, "95 % CI of {name} covers the truth in only {f}");
    }
}

fn musco(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_musco"))
        .arg("fit")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("musco runs")
}

#[test]
fn a_reversed_sign_convention_is_bad_input_naming_the_flag_and_the_header() {
    let out = musco(&["datasets/scott_brown_loeb_1996_cat_soleus_fig4a.csv"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    for needle in [
        "sign convention looks reversed",
        "--shortening-negative",
        "fascicle_velocity_L0_per_s",
        "< 0 = SHORTENING",
    ] {
        assert!(stderr.contains(needle), "`{needle}` missing: {stderr}");
    }
    // With the flag the same file fits.
    let ok = musco(&[
        "datasets/scott_brown_loeb_1996_cat_soleus_fig4a.csv",
        "--shortening-negative",
    ]);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

#[test]
fn zero_iterations_is_bad_input_naming_the_flag() {
    let out = musco(&[
        "datasets/synthetic_hill_noise_free.csv",
        "--max-iterations",
        "0",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--max-iterations"), "{stderr}");
}

#[test]
fn summaries_have_no_nan() {
    let dir = std::env::temp_dir().join(format!("musco_fit14_{}", std::process::id()));
    let summary = dir.join("summary.csv");
    let _ = musco(&[
        "datasets/",
        "--summary",
        summary.to_str().expect("utf-8 path"),
    ]);
    let text = std::fs::read_to_string(&summary).expect("summary written");
    // Numeric fields only: error messages may quote a NaN they refused.
    for line in text.lines() {
        for field in line.split(',') {
            assert!(
                !matches!(field.to_lowercase().as_str(), "nan" | "inf" | "-inf"),
                "{line}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
