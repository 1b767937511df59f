//! Zahalak's (1981) distribution-moment approximation: its moment equations against direct
//! integration of eq. 3.7 for a Gaussian n, and its steady force against Huxley's closed form.

use musco::muscle::crossbridge::zahalak::{
    self, isometric_guess, moment_derivatives, steady_moments, DistributionMoments,
};
use musco::muscle::crossbridge::*;

const H: f64 = 15.6;

fn rates() -> HuxleyRates {
    let mut rates = HuxleyRates::huxley_1957(H, 53.33);
    rates.overstretch_detachment_rate = 120.0;
    rates
}

/// Composite 3-point Gauss–Legendre on [a, b] with `m` panels (never evaluates the ends, so
/// the one-sided values at a jump of the rates are the right ones).
fn gauss_legendre(a: f64, b: f64, m: usize, f: impl Fn(f64) -> f64) -> f64 {
    let nodes = [
        (-(0.6f64).sqrt(), 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        ((0.6f64).sqrt(), 5.0 / 9.0),
    ];
    let width = (b - a) / m as f64;
    let mut sum = 0.0;
    for i in 0..m {
        let mid = a + (i as f64 + 0.5) * width;
        for (node, weight) in nodes {
            sum += weight * f(mid + 0.5 * width * node);
        }
    }
    sum * 0.5 * width
}

#[test]
fn moment_equations_are_exact_for_a_gaussian_distribution() {
    // n = A·exp(−(x − μ)²/2σ²), spanning x < 0, the attachment range and beyond h (where
    // g3 acts), integrated piecewise between the rates' breakpoints so the quadrature sees
    // smooth integrands.
    let rates = rates();
    let model = CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0).unwrap();
    let (amplitude, mean, sd) = (0.4, 6.0, 5.0);
    let n = |x: f64| amplitude * (-0.5 * ((x - mean) / sd).powi(2)).exp();
    let q0 = amplitude * sd * (2.0 * std::f64::consts::PI).sqrt();
    let moments = DistributionMoments {
        amount: q0,
        first: q0 * mean,
        second: q0 * (sd * sd + mean * mean),
    };
    let (u, activation) = (300.0, 0.7);
    let got = moment_derivatives(&model, &moments, u, activation);
    let q = [moments.amount, moments.first, moments.second];
    for lambda in 0..3 {
        let reaction = |x: f64| {
            x.powi(lambda as i32)
                * (rates.attachment(x) * (activation - n(x)) - rates.detachment(x) * n(x))
        };
        let pieces = [(-120.0, 0.0), (0.0, H), (H, 140.0)];
        let integral: f64 = pieces
            .iter()
            .map(|&(a, b)| gauss_legendre(a, b, 20_000, reaction))
            .sum();
        let transport = if lambda == 0 {
            0.0
        } else {
            lambda as f64 * u * q[lambda - 1]
        };
        let expected = integral - transport;
        assert!(
            (got[lambda] - expected).abs() < 1e-9 * expected.abs().max(1.0),
            "λ = {lambda}: {} vs {expected}",
            got[lambda]
        );
    }
}

#[test]
fn steady_error_against_the_full_model() {
    // Huxley's own rates (g3 = 0, closed form for both branches).
    let rates = HuxleyRates::huxley_1957(H, 53.33);
    let model = CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0).unwrap();
    let v_max = rates.max_shortening_velocity().unwrap();
    let p = 13.0 / 16.0;
    let start = DistributionMoments {
        amount: p * H,
        first: p * H * H / 2.0,
        second: p * H * H * H / 3.0,
    };
    let velocities: Vec<f64> = (-10..=20).map(|i| v_max * i as f64 / 20.0).collect();
    let steady = steady_moments(&model, &velocities, start).unwrap();
    // Every solution is a steady state of the moment equations.
    for (&u, m) in velocities.iter().zip(&steady) {
        let r = moment_derivatives(&model, m, u, 1.0);
        assert!(
            r[0].abs() < 1e-8 * m.amount && r[1].abs() < 1e-8 * m.first.abs().max(1.0),
            "u = {u}"
        );
    }
    let f0 = rates.isometric_stretch_moment();
    let error = |range: std::ops::RangeInclusive<usize>| {
        range
            .map(|i| {
                (steady[i].first / f0 - rates.steady_normalized_force(velocities[i]).unwrap()).abs()
            })
            .fold(0.0, f64::max)
    };
    // Measured: the Gaussian overestimates the isometric force by 7.8 % (n is a block on
    // (0, h) there), shortening errors stay below that, lengthening errors reach 0.53 F0 at
    // v_s = −v_max/2.
    let isometric = steady[10].first / f0;
    assert!(
        (isometric - 1.0775).abs() < 1e-3,
        "isometric F/F0 = {isometric}"
    );
    let shortening = error(10..=30);
    assert!(
        (shortening - 0.0775).abs() < 1e-3,
        "shortening max error {shortening}"
    );
    let lengthening = error(0..=9);
    assert!(
        (lengthening - 0.531).abs() < 2e-3,
        "lengthening max error {lengthening}"
    );
}

fn huxley_model() -> (HuxleyRates, CrossBridgeModel) {
    let rates = HuxleyRates::huxley_1957(H, 53.33);
    (
        rates,
        CrossBridgeModel::new(RateFunctions::Huxley1957(rates), 1.0).unwrap(),
    )
}

#[test]
fn isotonic_moment_model_settles_on_its_own_steady_curve() {
    let (rates, model) = huxley_model();
    let spec = TransientSpec {
        duration: 0.4,
        time_step: 2e-4,
        initial: InitialState::Isometric,
        loading: Loading::Isotonic {
            release_time: 0.01,
            normalized_load: 0.3,
        },
        activation: None,
        snapshot_times: vec![],
    };
    let samples = zahalak::simulate(&model, &spec).unwrap();
    let last = samples.last().unwrap();
    assert!((last.normalized_force - 0.3).abs() < 1e-12);
    // Identity: the settled velocity is where the model's own steady force is 0.3 of its F0.
    let isometric = steady_moments(&model, &[0.0], isometric_guess(&model)).unwrap()[0];
    let steady = steady_moments(&model, &[last.shortening_velocity], isometric).unwrap()[0];
    assert!(
        (steady.first / isometric.first - 0.3).abs() < 1e-6,
        "{}",
        steady.first / isometric.first
    );
    // Against the full model (closed form: 490.37 nm/s at 0.3 F0): measured 465.6 nm/s, 5.1 %
    // slow.
    let (mut low, mut high) = (0.0, rates.max_shortening_velocity().unwrap());
    for _ in 0..100 {
        let mid = 0.5 * (low + high);
        if rates.steady_normalized_force(mid).unwrap() > 0.3 {
            low = mid
        } else {
            high = mid
        }
    }
    let relative = last.shortening_velocity / low - 1.0;
    assert!(
        (relative + 0.0505).abs() < 0.001,
        "DM velocity {} vs {low}: {relative}",
        last.shortening_velocity
    );
}

#[test]
fn moment_model_transient_against_the_full_model() {
    // Tetanus from rest, a 4 nm release at 0.3 s and 400 nm/s shortening to 0.6 s, recovery.
    let (_, model) = huxley_model();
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
        activation: None,
        snapshot_times: vec![],
    };
    let reduced = zahalak::simulate(&model, &spec).unwrap();
    let grid = model.grid(&GridSpec::new(-200.0, 40.0, H / 80.0)).unwrap();
    let full = simulate(&model, &grid, &spec).unwrap();
    assert_eq!(reduced.len(), full.samples.len());
    let error = reduced
        .iter()
        .zip(&full.samples)
        .map(|(r, f)| (r.normalized_force - f.normalized_force).abs())
        .fold(0.0, f64::max);
    // Measured: the forces (each over its own F0) differ by at most 0.087 F0.
    assert!((error - 0.0868).abs() < 0.002, "max |ΔF|/F0 = {error}");
}
