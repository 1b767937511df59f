//! Huxley's cross-bridge model (eqs. 3.7, 3.8): the moving-grid solver against the closed-form
//! steady state, analytic transients, identities of the equations and published numbers.

use musco::fit::{fit_hill, FitOptions};
use musco::muscle::crossbridge::*;
use musco::muscle::{ActivationDynamics, WintersStark};

/// Attachment range h [nm] and rate sum f1 + g1 [1/s] used throughout (Huxley's ratios).
const H: f64 = 15.6;
const RATE_SUM: f64 = 53.33;

fn huxley() -> HuxleyRates {
    HuxleyRates::huxley_1957(H, RATE_SUM)
}

fn model() -> CrossBridgeModel {
    CrossBridgeModel::new(RateFunctions::Huxley1957(huxley()), 1.0).unwrap()
}

/// A grid with `per_h` cells per attachment range, long enough for steady lengthening.
fn grid(per_h: usize) -> Grid {
    model()
        .grid(&GridSpec::new(-200.0, 400.0, H / per_h as f64))
        .unwrap()
}

/// Largest |F_num − F_closed|/F0 over 21 shortening and 10 lengthening velocities.
fn steady_force_error(per_h: usize) -> f64 {
    let (rates, model, grid) = (huxley(), model(), grid(per_h));
    let v_max = rates.max_shortening_velocity().unwrap();
    let f0 = rates.isometric_stretch_moment();
    (-10..=20)
        .map(|i| {
            let u = v_max * i as f64 / 20.0;
            let numerical = steady_distribution(&model, &grid, u, 1.0)
                .unwrap()
                .stretch_moment()
                / f0;
            (numerical - rates.steady_normalized_force(u).unwrap()).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn closed_form_reproduces_the_datasets_formula_and_v_max() {
    // T/T0 = 1 − (V/φ)(1 − e^(−φ/V))(1 + ½((f1+g1)/g2)²·V/φ), with V/φ = w.
    let rates = huxley();
    for w in [0.05, 0.3, 1.0, 2.5, 4.0] {
        let u = w * RATE_SUM * H / 2.0;
        let expected =
            1.0 - w * (1.0 - (-1.0 / w).exp()) * (1.0 + 0.5 * (1.0f64 / 3.919).powi(2) * w);
        let got = rates.steady_normalized_force(u).unwrap();
        assert!(
            (got - expected).abs() < 1e-13,
            "w = {w}: {got} vs {expected}"
        );
    }
    // Huxley's g2 puts the unloaded velocity at w = 4 (V_max = 4φ).
    let w_max = rates.dimensionless_velocity(rates.max_shortening_velocity().unwrap());
    assert!((w_max - 3.99973).abs() < 1e-4, "w_max = {w_max}");
    assert!(
        rates
            .steady_normalized_force(rates.max_shortening_velocity().unwrap())
            .unwrap()
            .abs()
            < 1e-12
    );
}

#[test]
fn closed_form_force_is_the_integral_of_the_closed_form_distribution() {
    // Eq. 3.8 applied to the closed-form n(x) by fine Simpson quadrature.
    let rates = huxley();
    for u in [-800.0, -100.0, 50.0, 400.0, 1500.0] {
        let (a, b, m) = (-400.0, 600.0, 400_000);
        let dx = (b - a) / m as f64;
        let integrand = |x: f64| x * rates.steady_attached(x, u).unwrap();
        let mut sum = integrand(a) + integrand(b);
        for i in 1..m {
            sum += integrand(a + i as f64 * dx) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let quadrature = sum * dx / 3.0;
        let (moment, _) = rates.steady_moments(u).unwrap();
        assert!(
            (quadrature - moment).abs() < 1e-6 * rates.isometric_stretch_moment(),
            "u = {u}"
        );
    }
}

#[test]
fn numerical_steady_force_matches_closed_form_to_1e_4() {
    // Δx = h/160: every velocity from 2·v_max lengthening to v_max shortening.
    let error = steady_force_error(160);
    assert!(error < 1e-4, "max |ΔF|/F0 = {error:e}");
    // Relative error where the force is not near its zero.
    let (rates, model, grid) = (huxley(), model(), grid(160));
    let v_max = rates.max_shortening_velocity().unwrap();
    for i in 0..=16 {
        let u = v_max * i as f64 / 20.0;
        let numerical = steady_distribution(&model, &grid, u, 1.0)
            .unwrap()
            .stretch_moment()
            / rates.isometric_stretch_moment();
        let exact = rates.steady_normalized_force(u).unwrap();
        assert!(
            ((numerical - exact) / exact).abs() < 1e-4,
            "u = {u}: {numerical} vs {exact}"
        );
    }
    let numerical_v_max = max_shortening_velocity(&model, &grid).unwrap();
    assert!(
        (numerical_v_max / v_max - 1.0).abs() < 1e-5,
        "{numerical_v_max} vs {v_max}"
    );
}

#[test]
fn steady_state_converges_at_second_order() {
    // Measured orders: 1.91, 1.95, 1.97 (the kinks of n at 0 and h cost a little on coarse
    // grids); asymptotically 2.
    let errors: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&k| steady_force_error(k))
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 2.0).abs() < 0.12,
            "observed order {order} from {errors:?}"
        );
    }
}

#[test]
fn isometric_rise_follows_the_analytic_exponential() {
    // From rest at constant N: n(x, t) = P·(1 − exp(−(f1 + g1)(x/h)·t)) on 0 < x < h, so the
    // force is F/F0 = 1 − 2(1 − e^(−c)(1 + c))/c² with c = (f1 + g1)·t.
    let (rates, model) = (huxley(), model());
    let grid = grid(100);
    let spec = TransientSpec {
        duration: 0.1,
        time_step: 1e-3,
        initial: InitialState::Relaxed,
        loading: Loading::PrescribedVelocity { segments: vec![] },
        activation: None,
        snapshot_times: vec![0.02, 0.1],
    };
    let result = simulate(&model, &grid, &spec).unwrap();
    let p = rates.attachment_rate / RATE_SUM;
    for snapshot in &result.snapshots {
        for (&x, &n) in snapshot.stretch.iter().zip(&snapshot.attached) {
            let expected = if x > 0.0 && x < H {
                p * (1.0 - (-RATE_SUM * x / H * snapshot.time).exp())
            } else {
                0.0
            };
            assert!(
                (n - expected).abs() < 1e-14,
                "x = {x}, t = {}",
                snapshot.time
            );
        }
    }
    for sample in result.samples.iter().skip(1) {
        let c = RATE_SUM * sample.time;
        let expected = 1.0 - 2.0 * (1.0 - (-c).exp() * (1.0 + c)) / (c * c);
        // The midpoint rule's O(Δx²) error relative to the rising force.
        assert!(
            (sample.normalized_force - expected).abs() < 1e-4 * expected,
            "t = {}: {} vs {expected}",
            sample.time,
            sample.normalized_force
        );
    }
}

#[test]
fn with_zero_rates_the_scheme_only_transports() {
    let rates = RateFunctions::PiecewiseLinear(PiecewiseLinearRates {
        // Breakpoints away from the bump, so the quadrature is the plain cell sum there.
        attachment: PiecewiseLinearRate {
            knots: vec![[30.0, 0.0], [40.0, 0.0]],
        },
        detachment: PiecewiseLinearRate {
            knots: vec![[30.0, 0.0]],
        },
    });
    let model = CrossBridgeModel::new(rates, 1.0).unwrap();
    let grid = model.grid(&GridSpec::new(-50.0, 50.0, 0.5)).unwrap();
    let initial: Vec<f64> = (0..grid.cells())
        .map(|j| {
            let x = grid.centre(j);
            if x.abs() < 10.0 {
                0.5 * (1.0 + (std::f64::consts::PI * x / 10.0).cos())
            } else {
                0.0
            }
        })
        .collect();
    let mut state = Distribution::from_attached(&grid, initial.clone()).unwrap();
    let (amount, moment) = (state.attached_amount(), state.stretch_moment());
    // Irregular displacements, in both directions, some larger than a cell.
    let steps = [0.13, -0.71, 1.9, 0.05, -2.3, 3.7, 0.333];
    let total: f64 = steps.iter().sum();
    for (i, &d) in steps.iter().enumerate() {
        state.advance(&model, d, 1e-3, 1.0, i as f64).unwrap();
    }
    // The profile is unchanged, only carried by `total`.
    for j in 0..grid.cells() {
        let x = state.centre(j) - total;
        let expected = if x.abs() < 10.0 {
            0.5 * (1.0 + (std::f64::consts::PI * x / 10.0).cos())
        } else {
            0.0
        };
        assert!(
            (state.attached()[j] - expected).abs() < 1e-12,
            "x = {}",
            state.centre(j)
        );
    }
    assert!((state.attached_amount() - amount).abs() < 1e-12);
    assert!((state.stretch_moment() - (moment + total * amount)).abs() < 1e-10);
}

#[test]
fn attached_fraction_stays_within_zero_and_n() {
    // Quick stretch, fast lengthening, quick release, fast shortening, activation on and off.
    let model = model();
    let grid = grid(20);
    let spec = TransientSpec {
        duration: 0.4,
        time_step: 2e-3,
        initial: InitialState::Isometric,
        loading: Loading::PrescribedVelocity {
            segments: vec![
                VelocitySegment {
                    start_time: 0.05,
                    shortening_velocity: -2000.0,
                    shortening_step: -8.0,
                },
                VelocitySegment {
                    start_time: 0.15,
                    shortening_velocity: 1500.0,
                    shortening_step: 12.0,
                },
                VelocitySegment {
                    start_time: 0.3,
                    shortening_velocity: 0.0,
                    shortening_step: 0.0,
                },
            ],
        },
        activation: Some(ActivationCoupling {
            dynamics: ActivationDynamics::WintersStark(WintersStark::default()),
            excitation: vec![[0.0, 1.0], [0.1, 0.2], [0.25, 1.0]],
        }),
        snapshot_times: (1..40).map(|i| i as f64 * 0.01).collect(),
    };
    let result = simulate(&model, &grid, &spec).unwrap();
    assert_eq!(result.snapshots.len(), 39);
    for snapshot in &result.snapshots {
        for &n in &snapshot.attached {
            assert!((0.0..=1.0).contains(&n), "n = {n} at t = {}", snapshot.time);
        }
    }
    // The quick stretch raises the force by its step times the stiffness ∫n dx at once.
    let before = result
        .samples
        .iter()
        .rev()
        .find(|s| s.time <= 0.05 - 1e-12)
        .unwrap();
    let expected_rise = 8.0 * before.attached_amount / huxley().isometric_stretch_moment();
    let after_stretch = result.samples.iter().find(|s| s.time > 0.05).unwrap();
    // One 2-ms step of lengthening follows the jump; bound it by the step's own contribution.
    assert!(after_stretch.normalized_force - before.normalized_force > 0.9 * expected_rise);
}

#[test]
fn isovelocity_transient_settles_on_the_numerical_steady_state() {
    // At Courant number 1 every cell moves one cell per step, so the transient's limit is the
    // sweep of `steady_distribution` exactly.
    let model = model();
    let grid = grid(40);
    let u = 500.0;
    let spec = TransientSpec {
        duration: 2000.0 * grid.cell_width() / u,
        time_step: grid.cell_width() / u,
        initial: InitialState::Isometric,
        loading: Loading::PrescribedVelocity {
            segments: vec![VelocitySegment {
                start_time: 0.0,
                shortening_velocity: u,
                shortening_step: 0.0,
            }],
        },
        activation: None,
        snapshot_times: vec![],
    };
    let transient = simulate(&model, &grid, &spec).unwrap();
    let steady = steady_distribution(&model, &grid, u, 1.0).unwrap();
    let last = transient.samples.last().unwrap();
    let steady_force = steady.stretch_moment() / huxley().isometric_stretch_moment();
    assert!(
        (last.normalized_force - steady_force).abs() < 1e-9,
        "{} vs {steady_force}",
        last.normalized_force
    );
}

#[test]
fn transient_converges_at_second_order() {
    // Force 30 ms into an isovelocity shortening from the isometric state, Δt = Δx/v (so time
    // and space are refined together and the end lands on a whole cell shift), against a fine
    // reference.
    let model = model();
    let u = 520.0;
    let force_at = |per_h: usize| {
        let grid = model
            .grid(&GridSpec::new(-200.0, 40.0, H / per_h as f64))
            .unwrap();
        let spec = TransientSpec {
            duration: 0.03,
            time_step: grid.cell_width() / u,
            initial: InitialState::Isometric,
            loading: Loading::PrescribedVelocity {
                segments: vec![VelocitySegment {
                    start_time: 0.0,
                    shortening_velocity: u,
                    shortening_step: 0.0,
                }],
            },
            activation: None,
            snapshot_times: vec![],
        };
        simulate(&model, &grid, &spec)
            .unwrap()
            .samples
            .last()
            .unwrap()
            .normalized_force
    };
    let reference = force_at(1280);
    let errors: Vec<f64> = [10, 20, 40, 80]
        .iter()
        .map(|&k| (force_at(k) - reference).abs())
        .collect();
    let order = ((errors[0] / errors[3]).log2()) / 3.0;
    assert!(
        (order - 2.0).abs() < 0.2,
        "observed order {order} from {errors:?}"
    );
}

#[test]
fn isotonic_release_settles_at_the_closed_form_velocity() {
    let (rates, model) = (huxley(), model());
    let grid = grid(80);
    let load = 0.3;
    let spec = TransientSpec {
        duration: 0.3,
        time_step: 2e-4,
        initial: InitialState::Isometric,
        loading: Loading::Isotonic {
            release_time: 0.01,
            normalized_load: load,
        },
        activation: None,
        snapshot_times: vec![],
    };
    let result = simulate(&model, &grid, &spec).unwrap();
    for sample in result.samples.iter().filter(|s| s.time > 0.01) {
        assert!(
            (sample.normalized_force - load).abs() < 1e-9,
            "t = {}",
            sample.time
        );
    }
    // The closed-form velocity at F = 0.3 F0, by bisection.
    let (mut low, mut high) = (0.0, rates.max_shortening_velocity().unwrap());
    for _ in 0..100 {
        let mid = 0.5 * (low + high);
        if rates.steady_normalized_force(mid).unwrap() > load {
            low = mid
        } else {
            high = mid
        }
    }
    let last = result.samples.last().unwrap();
    assert!(
        (last.shortening_velocity / low - 1.0).abs() < 1e-3,
        "{} vs {low}",
        last.shortening_velocity
    );
}

#[test]
fn activation_scales_the_available_bridges() {
    // Constant excitation 0.4: Winters–Stark rests at q = 0.4 and n = q·f/(f + g), so F = 0.4 F0.
    let model = model();
    let grid = grid(20);
    let spec = TransientSpec {
        duration: 0.05,
        time_step: 1e-3,
        initial: InitialState::Isometric,
        loading: Loading::PrescribedVelocity { segments: vec![] },
        activation: Some(ActivationCoupling {
            dynamics: ActivationDynamics::default(),
            excitation: vec![[0.0, 0.4]],
        }),
        snapshot_times: vec![],
    };
    let result = simulate(&model, &grid, &spec).unwrap();
    for sample in &result.samples {
        assert!((sample.normalized_force - 0.4).abs() < 1e-12);
        assert!((sample.activation - 0.4).abs() < 1e-12);
    }
}

#[test]
fn energy_identities_closed_form_and_fenn_effect() {
    // Δx = h/640: the compressed-bridge layer x < 0 has width v_s/g2, which the detachment
    // flux (g jumps to g2 there) must resolve at the slowest velocity tested.
    let (rates, model, grid) = (huxley(), model(), grid(640));
    let v_max = rates.max_shortening_velocity().unwrap();
    let isometric_flux = rates.isometric_detachment_flux();
    let mut previous = 0.0;
    for i in 0..=10 {
        let u = v_max * i as f64 / 10.0;
        let state = steady_distribution(&model, &grid, u, 1.0).unwrap();
        let energy = EnergyRates::of(&model, &state, u, 1.0);
        let (_, closed_flux) = rates.steady_moments(u).unwrap();
        // ATP rate against the closed form, and the steady-state identity attach = detach.
        assert!(
            (energy.atp_rate / closed_flux - 1.0).abs() < 1e-4,
            "u = {u}"
        );
        assert!(
            (energy.attachment_rate / energy.atp_rate - 1.0).abs() < 1e-4,
            "u = {u}"
        );
        // Closed form: Φ/Φ0 = 1 + w·E·f1/g1 grows with shortening velocity (Fenn effect).
        let w = rates.dimensionless_velocity(u);
        let fenn = if u == 0.0 {
            1.0
        } else {
            1.0 + w * (1.0 - (-1.0 / w).exp()) * 13.0 / 3.0
        };
        assert!((closed_flux / isometric_flux - fenn).abs() < 1e-12);
        assert!(energy.atp_rate > previous);
        previous = energy.atp_rate;
        assert!(
            (energy.mechanical_power - energy.force * u).abs()
                < 1e-12 * energy.force.abs().max(1.0) * u.max(1.0)
        );
    }
}

/// Hill's eq. 3.1 in the form the cross-bridge curve is read in,
/// F = F0·(1 − v/v0)/(1 + v/(κ·v0)) with κ = a/F0 (so a = κ·F0, b = κ·v0), and its gradient
/// with respect to (F0, κ, v0).
fn hyperbola([f0, kappa, v0]: [f64; 3], v: f64) -> (f64, [f64; 3]) {
    let numerator = 1.0 - v / v0;
    let denominator = 1.0 + v / (kappa * v0);
    let d2 = denominator * denominator;
    (
        f0 * numerator / denominator,
        [
            numerator / denominator,
            f0 * numerator * v / (kappa * kappa * v0 * d2),
            f0 * v / (v0 * v0) * (denominator + numerator / kappa) / d2,
        ],
    )
}

fn points<'a>(velocity: &'a [f64], force: &'a [f64]) -> musco::fit::Points<'a> {
    musco::fit::Points {
        velocity,
        force,
        weights: None,
    }
}

#[test]
fn shared_fitter_recovers_an_exact_hyperbola_in_the_curvature_form() {
    let velocity: Vec<f64> = (0..30).map(|i| i as f64 / 29.0 * 3.0).collect();
    let truth = [2.0, 0.3, 3.0];
    let force: Vec<f64> = velocity.iter().map(|&v| hyperbola(truth, v).0).collect();
    let fit = fit_hill(&points(&velocity, &force), &FitOptions::default()).unwrap();
    assert!(
        (fit.constants.f0 - 2.0).abs() < 1e-9
            && (fit.curvature.value - 0.3).abs() < 1e-9
            && (fit.v0.value - 3.0).abs() < 1e-9
            && (fit.constants.b - 0.9).abs() < 1e-9,
        "{fit:?}"
    );
    assert!(fit.curvature.ci95[1] - fit.curvature.ci95[0] < 1e-8);
    // The test's own gradient of the curvature form, against central differences.
    for v in [0.1, 1.0, 2.5] {
        let (_, gradient) = hyperbola(truth, v);
        for i in 0..3 {
            let step = 1e-6 * truth[i];
            let (mut up, mut down) = (truth, truth);
            up[i] += step;
            down[i] -= step;
            let fd = (hyperbola(up, v).0 - hyperbola(down, v).0) / (2.0 * step);
            assert!(
                (fd - gradient[i]).abs() < 1e-7 * gradient[i].abs().max(1.0),
                "∂/∂p{i} at v = {v}"
            );
        }
    }
}

#[test]
fn huxley_rates_imply_hill_curvature_near_0_2() {
    // The 100-point steady curve (shortening), fitted by musco::fit with a, b, F0 free.
    let (model, grid) = (model(), grid(100));
    let curve = force_velocity_curve(&model, &grid, &SteadyCurveSpec::default()).unwrap();
    let velocity: Vec<f64> = curve.points.iter().map(|p| p.normalized_velocity).collect();
    let force: Vec<f64> = curve.points.iter().map(|p| p.normalized_force).collect();
    let fit = fit_hill(&points(&velocity, &force), &FitOptions::default()).unwrap();
    // Measured at Δx = h/100: a/F0 = 0.196380 ± 0.006213 (95 %, t with 97 dof), F0 = 1.02404,
    // v0 = 1.05420 v_max, b = 0.20702 v_max; at h/160 (problems/huxley_1957.toml) 0.196398
    // ± 0.006212. SciPy curve_fit on the closed form gives 0.19641 ± 0.0062. Hill's frog value
    // is 0.25; the hyperbola misses Huxley's curve by up to 0.024 F0 (at the isometric end).
    let curvature = fit.curvature;
    let half_width = 0.5 * (curvature.ci95[1] - curvature.ci95[0]);
    assert!((curvature.value - 0.196380).abs() < 1e-6, "{curvature:?}");
    assert!((half_width - 0.006213).abs() < 1e-6, "{curvature:?}");
    assert!(
        (fit.constants.f0 - 1.02404).abs() < 1e-5
            && (fit.v0.value - 1.05420).abs() < 1e-5
            && (fit.constants.b - 0.20702).abs() < 1e-5,
        "{fit:?}"
    );
    assert!(fit.identifiability.identifiable(), "{fit:?}");
    let max_residual = velocity
        .iter()
        .zip(&force)
        .map(|(&v, &f)| (fit.constants.force(v) - f).abs())
        .fold(0.0, f64::max);
    assert!((max_residual - 0.024).abs() < 1e-3, "{max_residual}");

    // The delta-method intervals of a/F0 and v0 are those of a fit in (F0, a/F0, v0) itself:
    // the linearised covariance s²(JᵀJ)⁻¹ transforms with the Jacobian of the
    // reparametrisation, exactly, at the common optimum.
    let parameters = [fit.constants.f0, curvature.value, fit.v0.value];
    let mut jtj = [[0.0; 3]; 3];
    for &v in &velocity {
        let (_, j) = hyperbola(parameters, v);
        for k in 0..3 {
            for l in 0..3 {
                jtj[k][l] += j[k] * j[l];
            }
        }
    }
    let m = jtj;
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let inverse_diagonal = [
        (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det,
        (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
        (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det,
    ];
    let dof = velocity.len() - 3;
    let s2 = fit.ssr / dof as f64;
    let direct = inverse_diagonal.map(|d| (s2 * d).sqrt());
    for (name, shared, direct) in [
        ("F0", fit.standard_errors[2], direct[0]),
        ("a/F0", curvature.standard_error, direct[1]),
        ("v0", fit.v0.standard_error, direct[2]),
    ] {
        assert!(
            (shared / direct - 1.0).abs() < 1e-7,
            "{name}: delta method {shared} vs direct {direct}"
        );
    }
    // c = F0/a = 1/(a/F0): its standard error is that of a/F0 divided by (a/F0)².
    assert!(
        (fit.c.standard_error * curvature.value.powi(2) / curvature.standard_error - 1.0).abs()
            < 1e-12
    );
    let t = musco::fit::stats::student_t_975(dof);
    assert!((half_width / (t * curvature.standard_error) - 1.0).abs() < 1e-12);
}

#[test]
fn isometric_equilibrium_is_exact_when_a_cell_straddles_h() {
    // After a shift of 0.37 Δx no cell edge is at h; a long isometric step must still relax to
    // the cell averages of f/(f + g), so F0 is recovered to the quadrature's O(Δx²).
    let (rates, model) = (huxley(), model());
    let grid = model.grid(&GridSpec::new(-200.0, 40.0, H / 40.0)).unwrap();
    let mut state = Distribution::isometric(&model, &grid, 1.0);
    state
        .advance(&model, -0.37 * grid.cell_width(), 0.0, 1.0, 0.0)
        .unwrap();
    state.advance(&model, 0.0, 1e4, 1.0, 0.0).unwrap();
    let error = state.stretch_moment() / rates.isometric_stretch_moment() - 1.0;
    assert!(error.abs() < 1e-4, "F/F0 − 1 = {error:e}");
}

#[test]
fn isotonic_stretch_settles_at_the_closed_form_lengthening_velocity() {
    // A load of 1.5 F0 lengthens the muscle; the closed form (g3 = 0) gives the velocity.
    let (rates, model) = (huxley(), model());
    let grid = grid(80);
    let load = 1.5;
    let spec = TransientSpec {
        duration: 0.4,
        time_step: 2e-4,
        initial: InitialState::Isometric,
        loading: Loading::Isotonic {
            release_time: 0.01,
            normalized_load: load,
        },
        activation: None,
        snapshot_times: vec![],
    };
    let result = simulate(&model, &grid, &spec).unwrap();
    let (mut low, mut high) = (-rates.max_shortening_velocity().unwrap(), 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (low + high);
        if rates.steady_normalized_force(mid).unwrap() > load {
            low = mid
        } else {
            high = mid
        }
    }
    let last = result.samples.last().unwrap();
    assert!((last.normalized_force - load).abs() < 1e-9);
    assert!(
        (last.shortening_velocity / low - 1.0).abs() < 1e-3,
        "{} vs {low}",
        last.shortening_velocity
    );
}

mod bounds {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        // A fixed seed keeps the test deterministic.
        #![proptest_config(ProptestConfig {
            cases: 24,
            rng_seed: proptest::test_runner::RngSeed::Fixed(20261213),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]
        /// Any velocity history with length steps and any excitation steps keep 0 ≤ n ≤ N.
        #[test]
        fn attached_fraction_stays_in_bounds(
            velocities in proptest::collection::vec(-1500.0f64..1500.0, 1..5),
            steps in proptest::collection::vec(-6.0f64..6.0, 1..5),
            excitations in proptest::collection::vec(0.0f64..=1.0, 1..4),
        ) {
            let model = model();
            let grid = model.grid(&GridSpec::new(-300.0, 500.0, H / 10.0)).unwrap();
            let segments = velocities
                .iter()
                .zip(steps.iter().chain(std::iter::repeat(&0.0)))
                .enumerate()
                .map(|(i, (&v, &s))| VelocitySegment {
                    start_time: 0.02 * i as f64,
                    shortening_velocity: v,
                    shortening_step: s,
                })
                .collect();
            let excitation = excitations.iter().enumerate().map(|(i, &u)| [0.03 * i as f64, u]).collect();
            let spec = TransientSpec {
                duration: 0.1,
                time_step: 1e-3,
                initial: InitialState::Isometric,
                loading: Loading::PrescribedVelocity { segments },
                activation: Some(ActivationCoupling { dynamics: ActivationDynamics::default(), excitation }),
                snapshot_times: vec![0.025, 0.05, 0.075, 0.1],
            };
            let result = simulate(&model, &grid, &spec).unwrap();
            for snapshot in &result.snapshots {
                for &n in &snapshot.attached {
                    prop_assert!((0.0..=1.0).contains(&n), "n = {} at t = {}", n, snapshot.time);
                }
            }
        }
    }
}
