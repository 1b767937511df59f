//! Speed of `musco fit`: one 20-point Hill fit, and 10,000 fits of a batch including reading
//! its CSV (one file, a series column, 15–30 points per series, fitted in parallel).
use std::hint::black_box;
use std::io::Write;

use criterion::{criterion_group, criterion_main, Criterion};
use musco::fit::series::{fit_table, SeriesOptions};
use musco::fit::{fit_hill, FitOptions, Points};
use musco::io::dataset::{read_force_velocity, ColumnSelection};
use musco::muscle::HillConstants;

/// Deterministic pseudo-normal noise (SplitMix64 + Box–Muller).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (1.0 - self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn single_fit(c: &mut Criterion) {
    // The peer's data set hill_F0-1_n20_noise1pct_seed1 (datasets/synthetic_…seed1.csv).
    let table = read_force_velocity(
        std::path::Path::new("datasets/synthetic_hill_F0-1_n20_noise1pct_seed1.csv"),
        &ColumnSelection::default(),
    )
    .unwrap();
    let (v, f) = (&table.series[0].velocity, &table.series[0].force);
    let points = Points {
        velocity: v,
        force: f,
        weights: None,
    };
    c.bench_function("fit_hill_20_points", |bencher| {
        bencher.iter(|| fit_hill(black_box(&points), &FitOptions::default()).unwrap())
    });
}

fn batch(c: &mut Criterion) {
    // Like the peer's batch_specs: n in 15..=30, noise 1–3 % of F0, F0 = 1 or 300.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("batch_10000.csv");
    let mut text =
        String::from("# synthetic batch: 10,000 Hill data sets\ndataset,velocity,force\n");
    let mut noise = Noise(100_000);
    for i in 0..10_000 {
        let n = 15 + (noise.uniform() * 16.0) as usize;
        let sd = 0.01 + 0.02 * noise.uniform();
        let f0 = if i % 2 == 0 { 1.0 } else { 300.0 };
        let hill = HillConstants {
            a: 0.25 * f0,
            b: 2.5,
            f0,
        };
        for k in 0..n {
            let v = 9.0 * k as f64 / (n - 1) as f64;
            let f = hill.force(v) + sd * f0 * noise.normal();
            text.push_str(&format!("{i},{v:.17e},{f:.17e}\n"));
        }
    }
    std::fs::File::create(&path)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let selection = ColumnSelection {
        series: Some("dataset".into()),
        ..ColumnSelection::default()
    };
    let mut group = c.benchmark_group("batch");
    group.sample_size(10);
    group.bench_function("read_csv_and_fit_10000", |bencher| {
        bencher.iter(|| {
            let table = read_force_velocity(black_box(&path), &selection).unwrap();
            let reports = fit_table(&table, &SeriesOptions::default());
            assert_eq!(reports.len(), 10_000);
            reports
        })
    });
    group.bench_function("read_csv_10000", |bencher| {
        bencher.iter(|| read_force_velocity(black_box(&path), &selection).unwrap())
    });
    group.finish();
}

criterion_group!(benches, single_fit, batch);
criterion_main!(benches);
