//! Hill fits on synthetic data with known constants: exact recovery without noise from far
//! starts, coverage of the 95 % intervals over 100 noise seeds, the optimality condition
//! Jᵀr = 0, the covariance formula, and identities of weights and fixed F0.

use musco::fit::{fit_hill, FitOptions, Points, ResidualKind};
use musco::muscle::HillConstants;

const TRUTH: HillConstants = HillConstants {
    a: 0.25,
    b: 2.5,
    f0: 1.0,
};

/// SplitMix64 + Box–Muller: reproducible standard normal deviates.
struct Normal(u64);
impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn velocities(n: usize) -> Vec<f64> {
    (0..n).map(|i| 9.0 * i as f64 / (n - 1) as f64).collect()
}

fn points<'a>(v: &'a [f64], f: &'a [f64]) -> Points<'a> {
    Points {
        velocity: v,
        force: f,
        weights: None,
    }
}

fn relative_error(fit: &HillConstants, truth: &HillConstants) -> f64 {
    [(fit.a, truth.a), (fit.b, truth.b), (fit.f0, truth.f0)]
        .iter()
        .map(|(x, t)| ((x - t) / t).abs())
        .fold(0.0, f64::max)
}

#[test]
fn noise_free_data_are_recovered_exactly_from_far_starts() {
    let v = velocities(12);
    let f: Vec<f64> = v.iter().map(|&v| TRUTH.force(v)).collect();
    let starts = [
        None,
        Some(HillConstants {
            a: 25.0,
            b: 0.025,
            f0: 3.0,
        }),
        Some(HillConstants {
            a: 0.0025,
            b: 250.0,
            f0: 0.3,
        }),
        Some(HillConstants {
            a: 10.0,
            b: 100.0,
            f0: 10.0,
        }),
        Some(HillConstants {
            a: 0.01,
            b: 0.01,
            f0: 0.1,
        }),
    ];
    // When Levenberg–Marquardt from the given start ends in a degenerate corner (a constant
    // at 0 or ∞), the fitter restarts from the linearisation; that must stay the exception.
    let mut restarted = Vec::new();
    for kind in [
        ResidualKind::Force,
        ResidualKind::Velocity,
        ResidualKind::Orthogonal,
    ] {
        for start in starts {
            let options = FitOptions {
                residuals: kind,
                start,
                ..FitOptions::default()
            };
            let fit = fit_hill(&points(&v, &f), &options).unwrap();
            let err = relative_error(&fit.constants, &TRUTH);
            assert!(
                err < 1e-10,
                "{kind:?} from {start:?}: {:?} (error {err:e})",
                fit.constants
            );
            assert!(fit.termination.converged());
            if start.is_some_and(|start| fit.start != start) {
                restarted.push(format!("{kind:?} from {start:?}"));
            }
        }
    }
    assert!(restarted.len() <= 3, "restarted: {restarted:?}");
}

#[test]
fn fixed_f0_recovers_a_and_b_and_has_no_f0_uncertainty() {
    let v = velocities(10);
    let mut noise = Normal(7);
    let f: Vec<f64> = v
        .iter()
        .map(|&v| TRUTH.force(v) + 0.01 * noise.sample())
        .collect();
    let options = FitOptions {
        fixed_f0: Some(1.0),
        ..FitOptions::default()
    };
    let fit = fit_hill(&points(&v, &f), &options).unwrap();
    assert_eq!(fit.constants.f0, 1.0);
    assert_eq!(fit.standard_errors[2], 0.0);
    assert_eq!(fit.identifiability.degrees_of_freedom, 8);
    // Noise-free with F0 fixed: exact.
    let exact: Vec<f64> = v.iter().map(|&v| TRUTH.force(v)).collect();
    let fit = fit_hill(&points(&v, &exact), &options).unwrap();
    assert!(
        relative_error(&fit.constants, &TRUTH) < 1e-10,
        "{:?}",
        fit.constants
    );
}

#[test]
fn ninety_of_a_hundred_seeds_fall_inside_the_95_percent_intervals() {
    let v = velocities(20);
    let mut inside = [0usize; 3];
    for seed in 0..100u64 {
        let mut noise = Normal(1000 + seed);
        let f: Vec<f64> = v
            .iter()
            .map(|&v| TRUTH.force(v) + 0.01 * noise.sample())
            .collect();
        let fit = fit_hill(&points(&v, &f), &FitOptions::default()).unwrap();
        let truth = [TRUTH.a, TRUTH.b, TRUTH.f0];
        for k in 0..3 {
            let [lo, hi] = fit.ci95[k];
            if lo <= truth[k] && truth[k] <= hi {
                inside[k] += 1;
            }
        }
    }
    // Nominal 95; binomial sd ≈ 2.2, so ≥ 90 fails only for an interval that is too narrow.
    assert!(
        inside.iter().all(|&k| k >= 90),
        "coverage of a, b, F0 out of 100: {inside:?}"
    );
}

/// Jᵀr and (JᵀJ)⁻¹ computed here from the formulas of eq. 3.1 solved for F, independently
/// of the library's accumulation.
fn check_optimality_and_covariance(v: &[f64], f: &[f64]) {
    let fit = fit_hill(&points(v, f), &FitOptions::default()).unwrap();
    let HillConstants { a, b, f0 } = fit.constants;
    let mut jtr = [0.0; 3];
    let mut jtj = [[0.0; 3]; 3];
    let mut col = [0.0; 3];
    let mut ssr = 0.0;
    for (&v, &f) in v.iter().zip(f) {
        let r = (b * f0 - a * v) / (v + b) - f;
        let j = [
            -v / (v + b),
            v * (f0 + a) / ((v + b) * (v + b)),
            b / (v + b),
        ];
        ssr += r * r;
        for k in 0..3 {
            jtr[k] += j[k] * r;
            col[k] += j[k] * j[k];
            for l in 0..3 {
                jtj[k][l] += j[k] * j[l];
            }
        }
    }
    for k in 0..3 {
        let relative = jtr[k].abs() / (col[k].sqrt() * ssr.sqrt());
        assert!(relative < 1e-10, "|J_{k}ᵀr| relative {relative:e}");
    }
    // Covariance s²(JᵀJ)⁻¹ by the adjugate formula.
    let m = jtj;
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let inv00 = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    let inv11 = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    let inv22 = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    let s2 = ssr / (v.len() - 3) as f64;
    for (k, inv) in [inv00, inv11, inv22].iter().enumerate() {
        let se = (s2 * inv).sqrt();
        assert!(
            ((fit.standard_errors[k] - se) / se).abs() < 1e-8,
            "se {k}: {} vs {se}",
            fit.standard_errors[k]
        );
    }
}

#[test]
fn gradient_vanishes_and_covariance_is_s2_inverse_normal_matrix() {
    for (seed, n, sd) in [(3u64, 20usize, 0.01), (4, 15, 0.03), (5, 40, 0.02)] {
        let v = velocities(n);
        let mut noise = Normal(seed);
        let f: Vec<f64> = v
            .iter()
            .map(|&v| TRUTH.force(v) + sd * noise.sample())
            .collect();
        check_optimality_and_covariance(&v, &f);
    }
}

#[test]
fn a_weight_of_two_equals_a_duplicated_point() {
    let v = velocities(8);
    let mut noise = Normal(11);
    let f: Vec<f64> = v
        .iter()
        .map(|&v| TRUTH.force(v) + 0.02 * noise.sample())
        .collect();
    let mut w = vec![1.0; v.len()];
    w[3] = 2.0;
    let weighted = fit_hill(
        &Points {
            velocity: &v,
            force: &f,
            weights: Some(&w),
        },
        &FitOptions::default(),
    )
    .unwrap();
    let (mut v2, mut f2) = (v.clone(), f.clone());
    v2.push(v[3]);
    f2.push(f[3]);
    let duplicated = fit_hill(&points(&v2, &f2), &FitOptions::default()).unwrap();
    assert!(relative_error(&weighted.constants, &duplicated.constants) < 1e-9);
    assert!(((weighted.ssr - duplicated.ssr) / duplicated.ssr).abs() < 1e-10);
}

#[test]
fn velocity_residuals_minimise_the_velocity_misfit() {
    // Isotonic trials: loads set, velocities noisy. The velocity-residual fit must have a
    // smaller velocity misfit than the force-residual fit on the same points.
    let loads: Vec<f64> = (0..15).map(|i| 0.05 + 0.9 * i as f64 / 14.0).collect();
    let mut noise = Normal(21);
    let v: Vec<f64> = loads
        .iter()
        .map(|&f| TRUTH.velocity(f) + 0.1 * noise.sample())
        .collect();
    let velocity_misfit = |h: &HillConstants| -> f64 {
        loads
            .iter()
            .zip(&v)
            .map(|(&f, &v)| (h.velocity(f) - v).powi(2))
            .sum()
    };
    let by_velocity = fit_hill(
        &points(&v, &loads),
        &FitOptions {
            residuals: ResidualKind::Velocity,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let by_force = fit_hill(&points(&v, &loads), &FitOptions::default()).unwrap();
    assert!((by_velocity.ssr - velocity_misfit(&by_velocity.constants)).abs() < 1e-12);
    assert!(velocity_misfit(&by_velocity.constants) < velocity_misfit(&by_force.constants));
}

#[test]
fn bootstrap_intervals_are_reproducible_and_close_to_the_t_intervals() {
    use musco::fit::bootstrap;
    let v = velocities(40);
    let mut noise = Normal(31);
    let f: Vec<f64> = v
        .iter()
        .map(|&v| TRUTH.force(v) + 0.01 * noise.sample())
        .collect();
    let pts = points(&v, &f);
    let options = FitOptions::default();
    let fit = fit_hill(&pts, &options).unwrap();
    let first = bootstrap(&pts, &options, &fit, 2000, 7);
    assert_eq!(
        first,
        bootstrap(&pts, &options, &fit, 2000, 7),
        "same seed, same intervals"
    );
    assert_ne!(first.ci95, bootstrap(&pts, &options, &fit, 2000, 8).ci95);
    assert_eq!(first.successful, 2000);
    // With 40 points and Gaussian noise the percentile and t intervals should have similar
    // widths (both estimate the same sampling spread).
    for k in 0..3 {
        let t_width = fit.ci95[k][1] - fit.ci95[k][0];
        let b_width = first.ci95[k][1] - first.ci95[k][0];
        let ratio = b_width / t_width;
        assert!(
            (0.7..1.3).contains(&ratio),
            "constant {k}: bootstrap/t width {ratio}"
        );
    }
}
