//! The normalised muscle curves: Hill's force-velocity relation (eqs. 3.1, 3.2) and its
//! eccentric branch, the active force-length curves (eq. 3.3), the passive and tendon curves
//! (section 3.3.2.4), each against an identity of its equations, a published value or a
//! finite difference of itself.

use musco::muscle::{
    ActiveForceLengthCurve, DeGrooteForceLength, DeGrooteForceVelocity, DeGrootePassive,
    DeGrooteTendon, EccentricBranch, ExponentialPassive, ExponentialTendon, ForceVelocityCurve,
    GaussianForceLength, GordonForceLength, HillConstants, HillForceVelocity, HillShape,
    PassiveForceLengthCurve, TendonForceLengthCurve,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Property-test settings with a fixed seed, so every run draws the same cases.
fn fixed_seed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(20_261_213),
        ..ProptestConfig::default()
    }
}

/// Fourth-order central difference `(−f(x+2h) + 8f(x+h) − 8f(x−h) + f(x−2h))/(12h)`.
fn central_difference(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    (-f(x + 2.0 * h) + 8.0 * f(x + h) - 8.0 * f(x - h) + f(x - 2.0 * h)) / (12.0 * h)
}

/// Step of the finite differences (relative to the argument's scale).
const STEP: f64 = 1e-4;
/// Relative tolerance of a derivative against its finite difference.
const RELATIVE: f64 = 1e-6;
/// Absolute floor, for slopes that are about zero (curve tails, flat pieces).
const FLOOR: f64 = 1e-9;

fn check_derivative(label: &str, x: f64, analytic: f64, f: impl Fn(f64) -> f64) {
    let numeric = central_difference(f, x, STEP * x.abs().max(1.0));
    let error = (analytic - numeric).abs();
    assert!(
        error <= RELATIVE * numeric.abs() + FLOOR,
        "{label} at x = {x}: analytic {analytic:e}, finite difference {numeric:e}, |Δ| = {error:e}"
    );
}

fn close(actual: f64, expected: f64, relative: f64, absolute: f64) -> bool {
    (actual - expected).abs() <= relative * expected.abs() + absolute
}

// ---------------------------------------------------------------- Hill, eqs. 3.1 and 3.2

/// (a, b, F0) sets: Hill-like frog constants (a/F0 = 0.25, in F0 and l/s units), the chapter's
/// fast and slow presets at F0 = 1, and Baratta et al. (1995)'s cat soleus (g, cm/s).
fn constant_sets() -> Vec<HillConstants> {
    vec![
        HillConstants::new(0.25, 0.25 * 4.0, 1.0).unwrap(),
        HillConstants::from_shape(HillShape::CHAPTER_FAST_FIBER, 1.0).unwrap(),
        HillConstants::from_shape(HillShape::CHAPTER_SLOW_FIBER, 1.0).unwrap(),
        HillConstants::new(2920.0, 5.4, 3150.0).unwrap(),
    ]
}

#[test]
fn hill_equation_holds_on_a_velocity_grid() {
    for k in constant_sets() {
        let v0 = k.max_velocity();
        let right = k.b * (k.f0 + k.a);
        for i in 0..=200 {
            let v = v0 * i as f64 / 200.0;
            let force = k.force(v);
            // eq. 3.1 evaluated here, independently of the library's `residual`
            let left = (v + k.b) * (force + k.a);
            assert!(
                close(left, right, 1e-12, 0.0),
                "{k:?} v = {v}: {left} vs {right}"
            );
            assert!(
                k.residual(v, force).abs() <= 1e-12 * right,
                "{k:?} residual at v = {v}"
            );
            // eq. 3.1 solved the other way round
            assert!(
                close(k.velocity(force), v, 1e-12, 1e-12 * v0),
                "{k:?} v(F(v)) at {v}"
            );
        }
    }
}

#[test]
fn hill_force_is_isometric_at_rest_and_vanishes_at_v0() {
    for k in constant_sets() {
        assert!(
            close(k.force(0.0), k.f0, 1e-15, 0.0),
            "{k:?}: F(0) = {}",
            k.force(0.0)
        );
        assert!(
            k.force(k.max_velocity()).abs() <= 1e-12 * k.f0,
            "{k:?}: F(v0) ≠ 0"
        );
        let shape = k.shape();
        assert_eq!(shape.g(0.0), 1.0);
        assert_eq!(shape.g(shape.v0), 0.0);
    }
}

#[test]
fn both_parametrisations_give_the_same_curve_and_round_trip() {
    for k in constant_sets() {
        let shape = k.shape();
        // c = F0/a, v0 = b·c (eq. 3.2)
        assert!(close(shape.c, k.f0 / k.a, 1e-15, 0.0));
        assert!(close(shape.v0, k.b * k.f0 / k.a, 1e-15, 0.0));
        let back = HillConstants::from_shape(shape, k.f0).unwrap();
        for (x, y) in [(back.a, k.a), (back.b, k.b), (back.f0, k.f0)] {
            assert!(close(x, y, 1e-14, 0.0), "{k:?} → {shape:?} → {back:?}");
        }
        let again = back.shape();
        assert!(close(again.c, shape.c, 1e-14, 0.0) && close(again.v0, shape.v0, 1e-14, 0.0));
        for i in 0..=50 {
            let v = shape.v0 * i as f64 / 50.0;
            assert!(
                close(k.force(v), k.f0 * shape.g(v), 1e-13, 1e-13 * k.f0),
                "{k:?}: eq. 3.1 and eq. 3.2 differ at v = {v}"
            );
        }
    }
}

#[test]
fn baratta_1995_constants_give_their_published_v0() {
    // Baratta et al. (1995), cat soleus, fig. 5G: a = 2920 g, b = 5.4 cm/s, P0 = 3150 g and
    // V0 = 5.84 cm/s printed on the figure; eq. 3.2 gives v0 = b·F0/a = 5.825 cm/s.
    let k = HillConstants::new(2920.0, 5.4, 3150.0).unwrap();
    let v0 = k.max_velocity();
    assert!((v0 - 5.84).abs() / 5.84 < 0.005, "v0 = {v0} cm/s");
}

#[test]
fn chapter_fibre_presets_are_as_written_and_nearly_linear() {
    let fast = HillShape::CHAPTER_FAST_FIBER;
    let slow = HillShape::CHAPTER_SLOW_FIBER;
    assert_eq!((fast.c, fast.v0), (0.1, 8.0));
    assert_eq!((slow.c, slow.v0), (1.0, 2.0));
    // With c = F0/a: a/F0 = 10 (fast) and 1 (slow), b = v0/c = 80 and 2 l_r/s.
    let k_fast = HillConstants::from_shape(fast, 1.0).unwrap();
    let k_slow = HillConstants::from_shape(slow, 1.0).unwrap();
    assert!(close(k_fast.a, 10.0, 1e-15, 0.0) && close(k_fast.b, 80.0, 1e-15, 0.0));
    assert!(close(k_slow.a, 1.0, 1e-15, 0.0) && close(k_slow.b, 2.0, 1e-15, 0.0));
    // Largest distance of g from the straight line 1 − v/v0: (√(1 + c) − 1)²/c at
    // v/v0 = (√(1 + c) − 1)/c. 0.024 for the fast preset, 0.17 for the slow one, 0.38 for a
    // measured curvature a/F0 = 0.25 (c = 4).
    for (shape, expected) in [
        (fast, 0.023_823),
        (slow, 0.171_573),
        (HillShape { c: 4.0, v0: 1.0 }, 0.381_966),
    ] {
        let closed_form = ((1.0 + shape.c).sqrt() - 1.0).powi(2) / shape.c;
        assert!(
            (closed_form - expected).abs() < 1e-6,
            "{shape:?}: {closed_form}"
        );
        let on_grid = (0..=100_000)
            .map(|i| {
                let v = shape.v0 * i as f64 / 100_000.0;
                (1.0 - v / shape.v0) - shape.g(v)
            })
            .fold(0.0, f64::max);
        assert!(
            (on_grid - closed_form).abs() < 1e-9,
            "{shape:?}: grid {on_grid} vs {closed_form}"
        );
        // Peak power F·v/(F0·v0) = x*², reached at the same x* = (√(1 + c) − 1)/c: 0.238 for
        // the fast preset, 0.095 for c = 4 (docs/model.md).
        let x_star = ((1.0 + shape.c).sqrt() - 1.0) / shape.c;
        let peak_power = (0..=100_000)
            .map(|i| {
                let x = i as f64 / 100_000.0;
                x * shape.g(x * shape.v0)
            })
            .fold(0.0, f64::max);
        assert!(
            (peak_power - x_star * x_star).abs() < 1e-9,
            "{shape:?}: {peak_power}"
        );
    }
    let power = |c: f64| (((1.0 + c).sqrt() - 1.0) / c).powi(2);
    assert!((power(0.1) - 0.2382).abs() < 1e-4 && (power(4.0) - 0.0955).abs() < 1e-4);
    assert!((power(0.1) / power(4.0) - 2.5).abs() < 0.05);
}

#[test]
fn hill_curve_from_curvature_uses_c_equal_f0_over_a() {
    let curve = HillForceVelocity::from_curvature(0.25);
    assert_eq!(curve.shape_factor, 4.0);
    // Concentric branch is eq. 3.2 with v0 = v_max: g(ν) = (1 − ν)/(1 + 4ν).
    let shape = HillShape { c: 4.0, v0: 1.0 };
    for nu in [0.0, 0.1, 0.3, 0.5, 0.9, 1.0] {
        assert!(close(curve.value(nu), shape.g(nu), 1e-15, 1e-16));
    }
    assert_eq!(curve.value(1.0), 0.0);
}

#[test]
fn eccentric_branch_is_continuous_and_reaches_its_plateau() {
    for (c, plateau, slope) in [(4.0, 1.5, 2.0), (2.0, 1.8, 1.0), (10.0, 1.2, 3.5)] {
        let curve = HillForceVelocity {
            shape_factor: c,
            eccentric: EccentricBranch {
                plateau,
                slope_factor: slope,
            },
        };
        assert_eq!(curve.value(0.0), 1.0);
        assert!((curve.value(-1e-12) - 1.0).abs() < 1e-10, "jump at ν = 0");
        // tends to the plateau, monotonically
        assert!((curve.value(-1e9) - plateau).abs() < 1e-6 * plateau);
        let mut last = 1.0;
        for i in 1..=1000 {
            let g = curve.value(-0.01 * i as f64);
            assert!(
                g > last && g < plateau,
                "not rising towards the plateau at ν = {}",
                -0.01 * i as f64
            );
            last = g;
        }
        // van Soest & Bobbert (1993) hyperbola: half-way to the plateau at ν = −(P − 1)/s,
        // s = slope_factor·(1 + c).
        let s = slope * (1.0 + c);
        assert!(close(
            curve.value(-(plateau - 1.0) / s),
            0.5 * (plateau + 1.0),
            1e-14,
            0.0
        ));
        // ratio of the one-sided slopes at 0 (second-order one-sided differences)
        let h = 1e-6;
        let g = |x: f64| curve.value(x);
        let left = (3.0 * g(0.0) - 4.0 * g(-h) + g(-2.0 * h)) / (2.0 * h);
        let right = (-3.0 * g(0.0) + 4.0 * g(h) - g(2.0 * h)) / (2.0 * h);
        assert!(
            close(left / right, slope, 1e-5, 0.0),
            "slope ratio {} vs {slope}",
            left / right
        );
        assert!(close(
            curve.derivative(-1e-300) / curve.derivative(0.0),
            slope,
            1e-14,
            0.0
        ));
    }
}

#[test]
fn hill_inverse_is_undefined_outside_the_curve_range() {
    // g(ν) ranges over (−1/c, plateau); a force outside has no velocity.
    let curve = HillForceVelocity::default();
    let (c, plateau) = (curve.shape_factor, curve.eccentric.plateau);
    for force in [plateau, plateau + 0.1, 10.0, -1.0 / c, -1.0 / c - 0.5, -5.0] {
        let nu = curve.inverse(force);
        assert!(
            !nu.is_finite(),
            "inverse({force}) = {nu}, but g(ν) = {force} has no solution (g({nu}) = {})",
            curve.value(nu)
        );
    }
}

#[test]
fn hill_validate_rejects_bad_parameters() {
    let good = HillForceVelocity::default();
    assert!(good.validate("fv").is_ok());
    let mut bad = good;
    bad.shape_factor = 0.0;
    assert!(bad
        .validate("fv")
        .unwrap_err()
        .to_string()
        .contains("fv.shape_factor"));
    let mut bad = good;
    bad.eccentric.plateau = 1.0;
    assert!(bad
        .validate("fv")
        .unwrap_err()
        .to_string()
        .contains("fv.eccentric.plateau"));
    let mut bad = good;
    bad.eccentric.slope_factor = -1.0;
    assert!(bad
        .validate("fv")
        .unwrap_err()
        .to_string()
        .contains("fv.eccentric.slope_factor"));
    assert!(HillConstants::new(-1.0, 1.0, 1.0).is_err());
    assert!(HillConstants::new(1.0, 0.0, 1.0).is_err());
    assert!(HillConstants::new(1.0, 1.0, f64::NAN).is_err());
    assert!(HillConstants::from_shape(HillShape { c: 0.0, v0: 1.0 }, 1.0).is_err());
}

// ---------------------------------------------------------------- force-length, eq. 3.3

#[test]
fn gordon_curve_passes_through_the_published_points() {
    let curve = GordonForceLength::default();
    let s_opt = curve.optimal_sarcomere_length_um;
    for (&s, &t) in GordonForceLength::SARCOMERE_LENGTHS_UM
        .iter()
        .zip(&GordonForceLength::TENSIONS)
    {
        // value at the point and just left of it: the curve is continuous through every corner
        assert!((curve.value(s / s_opt) - t).abs() < 1e-12, "at {s} µm");
        assert!(
            (curve.value((s - 1e-9) / s_opt) - t).abs() < 1e-8,
            "left of {s} µm"
        );
    }
    assert_eq!(curve.value(1.0), 1.0);
    // zero below O (1 µm) and beyond D (4 µm)
    assert_eq!(curve.value(1.0 / s_opt), 0.0);
    assert_eq!(curve.value(4.0 / s_opt), 0.0);
    // descending limb: 1/(3.65 − 2.25) per µm, so the force at 3.0 µm is 0.65/1.4
    assert!((curve.value(3.0 / s_opt) - 0.65 / 1.4).abs() < 1e-12);
}

#[test]
fn gaussian_and_de_groote_curves_peak_at_the_optimal_length() {
    for width in [0.3, 0.45, 0.8] {
        let curve = GaussianForceLength { width };
        assert_eq!(curve.value(1.0), 1.0);
        assert!((curve.value(1.0 + width) - (-1.0f64).exp()).abs() < 1e-15);
        assert!((curve.value(1.0 - width) - (-1.0f64).exp()).abs() < 1e-15);
    }
    for width_scale in [1.0, 1.5, 0.7] {
        let curve = DeGrooteForceLength { width_scale };
        assert!(
            (curve.value(1.0) - 1.0).abs() < 1e-15,
            "f(1) = {}",
            curve.value(1.0)
        );
        // width scaling: f_s(l) = f_1((l − 1)/s + 1)
        let unit = DeGrooteForceLength { width_scale: 1.0 };
        for l in [0.5, 0.8, 1.2, 1.6] {
            assert!((curve.value(l) - unit.value((l - 1.0) / width_scale + 1.0)).abs() < 1e-15);
        }
    }
}

// ---------------------------------------------------------------- passive and tendon

#[test]
fn passive_and_tendon_curves_reach_one_at_their_reference_strain() {
    for (e0, k) in [(0.6, 4.0), (0.5, 5.0)] {
        let curve = ExponentialPassive {
            strain_at_one_norm_force: e0,
            shape_factor: k,
        };
        assert_eq!(curve.value(1.0), 0.0);
        assert_eq!(curve.value(0.7), 0.0); // slack: no resistance to compression
        assert!((curve.value(1.0 + e0) - 1.0).abs() < 1e-14);
        let curve = DeGrootePassive {
            strain_at_one_norm_force: e0,
        };
        assert!(curve.value(DeGrootePassive::MIN_NORM_FIBER_LENGTH).abs() < 1e-16);
        assert!((curve.value(1.0 + e0) - 1.0).abs() < 1e-14);
    }
    for (e0, k) in [(0.049, 3.0), (0.1, 2.0)] {
        let curve = ExponentialTendon {
            strain_at_one_norm_force: e0,
            shape_factor: k,
        };
        assert_eq!(curve.value(1.0), 0.0);
        assert!((curve.value(1.0 + e0) - 1.0).abs() < 1e-13);
        assert_eq!(curve.inverse(0.0), 1.0);
        assert_eq!(curve.inverse(-0.3), 1.0);
        let curve = DeGrooteTendon {
            strain_at_one_norm_force: e0,
        };
        assert_eq!(curve.value(1.0), 0.0);
        assert!((curve.value(1.0 + e0) - 1.0).abs() < 1e-13);
        assert!((curve.stiffness_exponent() - 6f64.ln() / e0).abs() < 1e-12);
    }
    assert_eq!(
        TendonForceLengthCurve::DeGroote2016(DeGrooteTendon::default()).min_force(),
        -0.2
    );
}

// ---------------------------------------------------------------- finite differences

/// Normalised lengths away from the Gordon corners (sarcomere lengths O…D).
fn away_from_gordon_corners(l: f64, s_opt: f64) -> bool {
    GordonForceLength::SARCOMERE_LENGTHS_UM
        .iter()
        .all(|&s| (l - s / s_opt).abs() > 10.0 * STEP)
}

proptest! {
    #![proptest_config(fixed_seed(512))]

    #[test]
    fn hill_constants_derivatives_match_finite_differences(
        curvature in 0.05f64..2.0, b in 0.1f64..20.0, f0 in 0.5f64..2000.0, fraction in 0.0f64..1.0,
    ) {
        let k = HillConstants::new(curvature * f0, b, f0).unwrap();
        let v = fraction * k.max_velocity();
        let scale = k.max_velocity();
        let numeric = central_difference(|x| k.force(x), v, STEP * scale);
        prop_assert!(close(k.force_derivative(v), numeric, RELATIVE, FLOOR * f0 / scale));
        let force = k.force(v);
        let numeric = central_difference(|x| k.velocity(x), force, STEP * f0);
        prop_assert!(close(k.velocity_derivative(force), numeric, RELATIVE, FLOOR * scale / f0));
        let shape = k.shape();
        let numeric = central_difference(|x| shape.g(x), v, STEP * scale);
        prop_assert!(close(shape.g_derivative(v), numeric, RELATIVE, FLOOR / scale));
    }

    #[test]
    fn hill_curve_derivative_matches_finite_differences_on_both_branches(
        c in 0.1f64..10.0, plateau in 1.2f64..1.8, slope in 0.5f64..4.0, nu in -3.0f64..1.5,
    ) {
        prop_assume!(nu.abs() > 10.0 * STEP); // the slope jumps at ν = 0 unless slope = 1
        let curve = ForceVelocityCurve::Hill(HillForceVelocity {
            shape_factor: c,
            eccentric: EccentricBranch { plateau, slope_factor: slope },
        });
        check_derivative("Hill g(ν)", nu, curve.derivative(nu), |x| curve.value(x));
        check_derivative("Hill g′(ν)", nu, curve.second_derivative(nu), |x| curve.derivative(x));
    }

    #[test]
    fn hill_inverse_undoes_the_curve_on_both_branches(
        c in 0.1f64..10.0, plateau in 1.2f64..1.8, slope in 0.5f64..4.0, nu in -2.0f64..3.0,
    ) {
        let curve = ForceVelocityCurve::Hill(HillForceVelocity {
            shape_factor: c,
            eccentric: EccentricBranch { plateau, slope_factor: slope },
        });
        let back = curve.inverse(curve.value(nu));
        let g = curve.value(nu);
        prop_assert!(close(back, nu, 1e-12, 1e-12), "ν = {nu} → g = {g} → {back}");
    }

    #[test]
    fn de_groote_force_velocity_matches_finite_differences_and_inverts(nu in -1.0f64..1.0) {
        let inner = DeGrooteForceVelocity::default();
        let curve = ForceVelocityCurve::DeGroote2016(inner);
        check_derivative("De Groote f_V(ν)", nu, curve.derivative(nu), |x| curve.value(x));
        let slope = inner.derivative_lengthening(-nu);
        check_derivative("De Groote f_V(ṽ)", -nu, slope, |x| inner.value_lengthening(x));
        let second = curve.second_derivative(nu);
        check_derivative("De Groote f_V′(ν)", nu, second, |x| curve.derivative(x));
        prop_assert!((curve.inverse(curve.value(nu)) - nu).abs() < 1e-12);
    }

    #[test]
    fn gaussian_force_length_matches_finite_differences(width in 0.2f64..1.0, l in 0.2f64..2.0) {
        let curve = ActiveForceLengthCurve::Gaussian(GaussianForceLength { width });
        check_derivative("Gaussian f(l)", l, curve.derivative(l), |x| curve.value(x));
        check_derivative("Gaussian f′(l)", l, curve.second_derivative(l), |x| curve.derivative(x));
    }

    #[test]
    fn gordon_force_length_matches_finite_differences(s_opt in 2.0f64..2.25, l in 0.4f64..2.0) {
        prop_assume!(away_from_gordon_corners(l, s_opt));
        let curve = ActiveForceLengthCurve::Gordon1966(GordonForceLength {
            optimal_sarcomere_length_um: s_opt,
        });
        check_derivative("Gordon f(l)", l, curve.derivative(l), |x| curve.value(x));
        check_derivative("Gordon f′(l)", l, curve.second_derivative(l), |x| curve.derivative(x));
    }

    #[test]
    fn de_groote_force_length_matches_finite_differences(
        width_scale in 0.8f64..1.6, l in 0.4f64..1.8,
    ) {
        let curve = ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength { width_scale });
        check_derivative("De Groote f_L(l)", l, curve.derivative(l), |x| curve.value(x));
        let second = curve.second_derivative(l);
        check_derivative("De Groote f_L′(l)", l, second, |x| curve.derivative(x));
    }

    #[test]
    fn passive_curves_match_finite_differences(
        e0 in 0.3f64..1.0, k in 1.0f64..6.0, l in 0.3f64..1.9,
    ) {
        let exponential = PassiveForceLengthCurve::Exponential(ExponentialPassive {
            strain_at_one_norm_force: e0,
            shape_factor: k,
        });
        // away from the slack point, where the slope jumps
        if (l - 1.0).abs() > 10.0 * STEP {
            let slope = exponential.derivative(l);
            check_derivative("exponential f_P", l, slope, |x| exponential.value(x));
            let second = exponential.second_derivative(l);
            check_derivative("exponential f_P′", l, second, |x| exponential.derivative(x));
        }
        let de_groote = PassiveForceLengthCurve::DeGroote2016(DeGrootePassive {
            strain_at_one_norm_force: e0,
        });
        check_derivative("De Groote f_P", l, de_groote.derivative(l), |x| de_groote.value(x));
        let second = de_groote.second_derivative(l);
        check_derivative("De Groote f_P′", l, second, |x| de_groote.derivative(x));
    }

    #[test]
    fn tendon_curves_match_finite_differences_and_invert(
        e0 in 0.02f64..0.15, k in 1.0f64..5.0, strain_fraction in -0.5f64..1.5,
    ) {
        let l = 1.0 + strain_fraction * e0;
        let exponential = TendonForceLengthCurve::Exponential(ExponentialTendon {
            strain_at_one_norm_force: e0,
            shape_factor: k,
        });
        let de_groote = TendonForceLengthCurve::DeGroote2016(DeGrooteTendon {
            strain_at_one_norm_force: e0,
        });
        check_derivative("De Groote f_T", l, de_groote.derivative(l), |x| de_groote.value(x));
        let third = de_groote.third_derivative(l);
        check_derivative("De Groote f_T″", l, third, |x| de_groote.second_derivative(x));
        prop_assert!((de_groote.inverse(de_groote.value(l)) - l).abs() < 1e-12);
        if strain_fraction > 0.0 {
            if strain_fraction * e0 > 10.0 * STEP {
                let slope = exponential.derivative(l);
                check_derivative("exponential f_T", l, slope, |x| exponential.value(x));
                let third = exponential.third_derivative(l);
                check_derivative("exponential f_T″", l, third, |x| exponential.second_derivative(x));
            }
            prop_assert!((exponential.inverse(exponential.value(l)) - l).abs() < 1e-12);
        }
    }
}
