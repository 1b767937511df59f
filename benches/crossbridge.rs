//! Huxley cross-bridge model: a 100-point steady force-velocity curve (target ≤ 50 ms) and a
//! 1 s transient on a 1,000-cell x-grid (target ≤ 100 ms), and Zahalak's moment model doing
//! the same.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use musco::muscle::crossbridge::*;
use musco::muscle::ActivationDynamics;

fn model() -> CrossBridgeModel {
    CrossBridgeModel::new(
        RateFunctions::Huxley1957(HuxleyRates::huxley_1957(15.6, 53.33)),
        1.0,
    )
    .unwrap()
}

fn steady_curve(c: &mut Criterion) {
    let model = model();
    // The grid that meets the 1e-4 F0 accuracy target (Δx = h/160, 6,155 cells), v_max search
    // included.
    let grid = model
        .grid(&GridSpec::new(-200.0, 400.0, 15.6 / 160.0))
        .unwrap();
    let spec = SteadyCurveSpec::default();
    c.bench_function("steady_fv_curve_100_points_h_over_160", |b| {
        b.iter(|| force_velocity_curve(&model, black_box(&grid), &spec).unwrap())
    });
    let rates = HuxleyRates::huxley_1957(15.6, 53.33);
    c.bench_function("steady_fv_curve_100_points_closed_form", |b| {
        b.iter(|| {
            let v_max = rates.max_shortening_velocity().unwrap();
            (0..100)
                .map(|i| {
                    rates
                        .steady_normalized_force(black_box(v_max * i as f64 / 99.0))
                        .unwrap()
                })
                .sum::<f64>()
        })
    });
}

fn transient(c: &mut Criterion) {
    let model = model();
    // 1,000 cells of 0.24 nm on [−192, 48] nm (h = 65 cells).
    let grid = model.grid(&GridSpec::new(-192.0, 48.0, 0.24)).unwrap();
    assert_eq!(grid.cells(), 1000);
    let spec = TransientSpec {
        duration: 1.0,
        time_step: 1e-4,
        initial: InitialState::Relaxed,
        loading: Loading::PrescribedVelocity {
            segments: vec![
                VelocitySegment {
                    start_time: 0.3,
                    shortening_velocity: 0.0,
                    shortening_step: 4.0,
                },
                VelocitySegment {
                    start_time: 0.31,
                    shortening_velocity: 400.0,
                    shortening_step: 0.0,
                },
                VelocitySegment {
                    start_time: 0.6,
                    shortening_velocity: 0.0,
                    shortening_step: 0.0,
                },
            ],
        },
        activation: Some(ActivationCoupling {
            dynamics: ActivationDynamics::default(),
            excitation: vec![[0.0, 1.0], [0.8, 0.0]],
        }),
        snapshot_times: vec![0.5, 1.0],
    };
    c.bench_function("transient_1s_1000_cells_dt_1e-4", |b| {
        b.iter(|| simulate(&model, black_box(&grid), &spec).unwrap())
    });
    c.bench_function("zahalak_transient_1s_dt_1e-4", |b| {
        b.iter(|| zahalak::simulate(&model, black_box(&spec)).unwrap())
    });
}

fn zahalak_steady(c: &mut Criterion) {
    let model = model();
    let start = zahalak::isometric_guess(&model);
    let v_max = 1663.78;
    let velocities: Vec<f64> = (0..100).map(|i| v_max * i as f64 / 99.0).collect();
    c.bench_function("zahalak_steady_fv_curve_100_points", |b| {
        b.iter(|| zahalak::steady_moments(&model, black_box(&velocities), start).unwrap())
    });
}

criterion_group!(benches, steady_curve, transient, zahalak_steady);
criterion_main!(benches);
