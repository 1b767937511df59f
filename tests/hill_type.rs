//! The Hill-type muscle-tendon unit (eq. 3.5, fig. 3.12): rigid-tendon kinematics of the
//! constant-width pennation model, the force sums of both passive arrangements, the fibre
//! velocity solve, and the elastic tendon's settling to its static equilibrium.

use musco::muscle::{
    ActiveForceLengthCurve, DeGrooteForceLength, DeGrooteForceVelocity, DeGrootePassive,
    DeGrooteTendon, EccentricBranch, ExponentialPassive, ExponentialTendon, ForceVelocityCurve,
    GaussianForceLength, HillForceVelocity, HillTypeMuscle, PassiveArrangement,
    PassiveForceLengthCurve, TendonCompliance, TendonForceLengthCurve,
};
use musco::Error;
use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestCaseError};

/// Property-test settings with a fixed seed, so every run draws the same cases.
fn fixed_seed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(20_261_213),
        ..ProptestConfig::default()
    }
}

fn close(actual: f64, expected: f64, relative: f64, absolute: f64) -> bool {
    (actual - expected).abs() <= relative * expected.abs() + absolute
}

/// OpenSim's De Groote–Fregly muscle of the test vector (F_max 600 N, l_opt 0.12 m, l_ts 0.2 m).
fn de_groote_muscle(pennation: f64) -> HillTypeMuscle {
    let mut muscle = HillTypeMuscle::new(600.0, 0.12, 0.20);
    muscle.pennation_angle_at_optimal = pennation;
    muscle.fiber_damping = 0.01;
    muscle.force_length = ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength::default());
    muscle.force_velocity = ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity::default());
    muscle.passive = PassiveForceLengthCurve::DeGroote2016(DeGrootePassive::default());
    muscle.tendon_curve = TendonForceLengthCurve::DeGroote2016(DeGrooteTendon::default());
    muscle
}

/// The chapter's curves: Hill's hyperbola (a/F0 = 0.25) with an eccentric branch, Gaussian
/// f(l), exponential parallel and series elements.
fn chapter_muscle(pennation: f64, arrangement: PassiveArrangement) -> HillTypeMuscle {
    let mut muscle = HillTypeMuscle::new(1000.0, 0.08, 0.25);
    muscle.pennation_angle_at_optimal = pennation;
    muscle.max_contraction_velocity = 8.0;
    muscle.force_length = ActiveForceLengthCurve::Gaussian(GaussianForceLength { width: 0.45 });
    muscle.force_velocity = ForceVelocityCurve::Hill(HillForceVelocity {
        shape_factor: 4.0,
        eccentric: EccentricBranch {
            plateau: 1.5,
            slope_factor: 2.0,
        },
    });
    muscle.passive = PassiveForceLengthCurve::Exponential(ExponentialPassive::default());
    muscle.passive_arrangement = arrangement;
    muscle.tendon_curve = TendonForceLengthCurve::Exponential(ExponentialTendon::default());
    muscle
}

fn muscles() -> Vec<HillTypeMuscle> {
    vec![
        de_groote_muscle(0.0),
        de_groote_muscle(0.2),
        chapter_muscle(0.0, PassiveArrangement::ParallelToFiber),
        chapter_muscle(0.35, PassiveArrangement::ParallelToFiber),
        chapter_muscle(0.35, PassiveArrangement::AcrossUnit),
    ]
}

// ---------------------------------------------------------------- rigid tendon

fn check_rigid_tendon_kinematics_and_forces(
    which: usize,
    stretch: f64,
    velocity: f64,
    activation: f64,
) -> Result<(), TestCaseError> {
    let muscle = &muscles()[which];
    let (l_opt, l_ts) = (muscle.optimal_fiber_length, muscle.tendon_slack_length);
    let alpha_opt = muscle.pennation_angle_at_optimal;
    let length = l_ts + stretch * l_opt;
    let velocity = velocity * muscle.max_contraction_velocity * l_opt;
    let state = muscle
        .rigid_tendon_state(activation, length, velocity)
        .unwrap();
    let (l_m, alpha) = (state.fiber_length, state.pennation_angle);
    prop_assert_eq!(state.tendon_length, l_ts);
    // constant fibre width (planimetric model) and the projection on the line of pull
    prop_assert!(close(
        l_m * alpha.sin(),
        l_opt * alpha_opt.sin(),
        1e-12,
        1e-15
    ));
    prop_assert!(close(l_m * alpha.cos(), length - l_ts, 1e-12, 0.0));
    // v_M = v_MT cos α, and it is the rate of the fibre length along the path
    prop_assert!(close(
        state.fiber_velocity,
        velocity * alpha.cos(),
        1e-12,
        1e-15
    ));
    let h = 1e-6;
    let ahead = muscle
        .rigid_tendon_state(activation, length + h * velocity, velocity)
        .unwrap();
    let behind = muscle
        .rigid_tendon_state(activation, length - h * velocity, velocity)
        .unwrap();
    let rate = (ahead.fiber_length - behind.fiber_length) / (2.0 * h);
    prop_assert!(
        close(state.fiber_velocity, rate, 1e-6, 1e-12),
        "{} vs {rate}",
        state.fiber_velocity
    );

    // forces, recomputed from the curves (eq. 3.5; damping as in De Groote et al. 2016)
    let f_max = muscle.max_isometric_force;
    let normalized = l_m / l_opt;
    let nu = -state.fiber_velocity / (muscle.max_contraction_velocity * l_opt);
    let forces = state.forces;
    let active = f_max
        * activation
        * muscle.force_length.value(normalized)
        * muscle.force_velocity.value(nu);
    prop_assert!(close(forces.active_fiber_force, active, 1e-12, 1e-12));
    prop_assert!(close(
        forces.damping_force,
        -f_max * muscle.fiber_damping * nu,
        1e-12,
        1e-12
    ));
    let cos = alpha.cos();
    match muscle.passive_arrangement {
        PassiveArrangement::ParallelToFiber => {
            prop_assert!(close(
                forces.passive_force,
                f_max * muscle.passive.value(normalized),
                1e-12,
                1e-12
            ));
            prop_assert!(close(
                forces.fiber_force,
                active + forces.damping_force + forces.passive_force,
                1e-12,
                1e-12
            ));
            prop_assert_eq!(forces.muscle_tendon_force, forces.tendon_force);
        }
        PassiveArrangement::AcrossUnit => {
            let unit = 1.0 + (length - muscle.slack_muscle_tendon_length()) / l_opt;
            prop_assert!(close(
                forces.passive_force,
                f_max * muscle.passive.value(unit),
                1e-12,
                1e-12
            ));
            prop_assert!(close(
                forces.fiber_force,
                active + forces.damping_force,
                1e-12,
                1e-12
            ));
            // F_mus = F_SE + F_PE (eq. 3.5)
            prop_assert!(close(
                forces.muscle_tendon_force,
                forces.tendon_force + forces.passive_force,
                1e-12,
                1e-12
            ));
        }
    }
    // F_SE = F_fibre·cos α (Zajac 1989), not the chapter's F_CE/cos α
    prop_assert!(close(
        forces.tendon_force,
        forces.fiber_force * cos,
        1e-12,
        1e-12
    ));
    Ok(())
}

proptest! {
    #![proptest_config(fixed_seed(256))]

    #[test]
    fn rigid_tendon_kinematics_and_forces(
        which in 0usize..5, stretch in 0.6f64..1.5, velocity in -1.0f64..1.0,
        activation in 0.0f64..1.0,
    ) {
        check_rigid_tendon_kinematics_and_forces(which, stretch, velocity, activation)?;
    }
}

#[test]
fn at_the_slack_length_the_fibre_is_optimal_and_at_its_reference_pennation() {
    for muscle in muscles() {
        let state = muscle
            .rigid_tendon_state(1.0, muscle.slack_muscle_tendon_length(), 0.0)
            .unwrap();
        assert!(close(
            state.fiber_length,
            muscle.optimal_fiber_length,
            1e-14,
            0.0
        ));
        assert!(close(
            state.pennation_angle,
            muscle.pennation_angle_at_optimal,
            1e-12,
            1e-12
        ));
        // fully active and isometric at l_opt: F = F_max (+ the passive force there), projected
        let f_max = muscle.max_isometric_force;
        let at_optimum = muscle.force_length.value(1.0) * muscle.force_velocity.value(0.0);
        assert!(close(
            state.forces.active_fiber_force,
            f_max * at_optimum,
            1e-14,
            0.0
        ));
        assert!(close(at_optimum, 1.0, 5e-16, 0.0));
    }
}

#[test]
fn passive_arrangements_agree_without_pennation_and_differ_with_it() {
    // Rigid tendon, α_opt = 0: the PE across the unit stretches exactly as much as the fibre.
    let parallel = chapter_muscle(0.0, PassiveArrangement::ParallelToFiber);
    let across = chapter_muscle(0.0, PassiveArrangement::AcrossUnit);
    for stretch in [0.8, 1.0, 1.2, 1.4] {
        let length = parallel.tendon_slack_length + stretch * parallel.optimal_fiber_length;
        let a = parallel
            .rigid_tendon_state(0.6, length, -0.1)
            .unwrap()
            .forces;
        let b = across.rigid_tendon_state(0.6, length, -0.1).unwrap().forces;
        assert!(
            close(a.muscle_tendon_force, b.muscle_tendon_force, 1e-13, 1e-12),
            "{a:?} vs {b:?}"
        );
        assert!(close(a.passive_force, b.passive_force, 1e-13, 1e-12));
    }
    // Pennated: the parallel element is projected by cos α, the one across the unit is not.
    let parallel = chapter_muscle(0.35, PassiveArrangement::ParallelToFiber);
    let across = chapter_muscle(0.35, PassiveArrangement::AcrossUnit);
    let length = parallel.slack_muscle_tendon_length() + 0.3 * parallel.optimal_fiber_length;
    let a = parallel.rigid_tendon_state(0.0, length, 0.0).unwrap();
    let b = across.rigid_tendon_state(0.0, length, 0.0).unwrap();
    assert!(b.forces.muscle_tendon_force > 0.0 && a.forces.muscle_tendon_force > 0.0);
    assert!(close(
        a.forces.muscle_tendon_force,
        a.forces.passive_force * a.pennation_angle.cos(),
        1e-14,
        0.0
    ));
    assert_eq!(b.forces.muscle_tendon_force, b.forces.passive_force);
}

// ---------------------------------------------------------------- fibre velocity solve

proptest! {
    #![proptest_config(fixed_seed(512))]

    #[test]
    fn solve_shortening_velocity_round_trips(
        which in 0usize..5, damping in prop_oneof![Just(0.0), Just(0.01), 0.0f64..0.2],
        activation in 0.05f64..1.0, normalized in 0.6f64..1.4, nu in -1.0f64..0.9,
    ) {
        let mut muscle = muscles()[which].clone();
        muscle.fiber_damping = damping;
        let scale = activation * muscle.force_length.value(normalized);
        let target = scale * muscle.force_velocity.value(nu) - damping * nu;
        let solved = muscle.solve_shortening_velocity(activation, normalized, target).unwrap();
        prop_assert!((solved - nu).abs() < 1e-10, "ν = {nu}, solved {solved}, target {target}");
    }

    #[test]
    fn damping_alone_balances_any_force_at_zero_activation(
        target in -2.0f64..2.0, damping in 0.001f64..0.5,
    ) {
        let mut muscle = de_groote_muscle(0.0);
        muscle.fiber_damping = damping;
        let nu = muscle.solve_shortening_velocity(0.0, 1.0, target).unwrap();
        prop_assert!(close(nu, -target / damping, 1e-12, 1e-12));
    }
}

#[test]
fn zero_activation_without_damping_is_an_error_not_a_panic() {
    for mut muscle in muscles() {
        muscle.fiber_damping = 0.0;
        let result = muscle.solve_shortening_velocity(0.0, 1.0, 0.1);
        assert!(matches!(result, Err(Error::NoSolution(_))), "{result:?}");
        muscle.tendon = TendonCompliance::Elastic;
        let length = muscle.slack_muscle_tendon_length() + 0.005;
        let result = muscle.elastic_tendon_derivative(0.0, 0.1, length, 0.0);
        assert!(matches!(result, Err(Error::NoSolution(_))), "{result:?}");
    }
}

#[test]
fn no_damping_and_an_unreachable_force_is_an_error() {
    // The Hill curve's range is (−1/c, plateau) = (−0.25, 1.5): without damping a fibre at
    // q·f_L = 1 cannot carry 1.6 F_max or −0.3 F_max at any velocity.
    let mut muscle = chapter_muscle(0.0, PassiveArrangement::ParallelToFiber);
    muscle.fiber_damping = 0.0;
    for target in [1.6, 1.5, -0.3] {
        let result = muscle.solve_shortening_velocity(1.0, 1.0, target);
        assert!(
            matches!(result, Err(Error::NoSolution(_))),
            "target {target}: {result:?}"
        );
    }
    // with damping the same force is reached, by lengthening fast enough
    muscle.fiber_damping = 0.01;
    let nu = muscle.solve_shortening_velocity(1.0, 1.0, 1.6).unwrap();
    let balance = muscle.force_velocity.value(nu) - 0.01 * nu;
    assert!(
        nu < 0.0 && (balance - 1.6).abs() < 1e-12,
        "ν = {nu}, balance {balance}"
    );
}

#[test]
fn impossible_geometry_is_an_error_not_a_panic() {
    let muscle = de_groote_muscle(0.2);
    let result = muscle.rigid_tendon_state(0.5, 0.9 * muscle.tendon_slack_length, 0.0);
    assert!(matches!(result, Err(Error::NoSolution(_))), "{result:?}");
    let result = muscle.geometry_from_fiber_length(0.5 * muscle.fiber_width());
    assert!(matches!(result, Err(Error::NoSolution(_))), "{result:?}");
    let result = muscle.equilibrium_tendon_force(0.5, 0.9 * muscle.tendon_slack_length);
    assert!(
        result.is_err(),
        "l_MT shorter than the slack tendon: {result:?}"
    );
    assert!(muscle.rigid_tendon_state(0.5, f64::NAN, 0.0).is_err());
}

// ---------------------------------------------------------------- elastic tendon

/// Integrates df̃_T/dt at constant activation and fixed l_MT with RK4 until the rate falls
/// below `1e-10` per second; checks the force balance F_max f̃_T = F_fibre cos α at every
/// evaluation on the way. Returns the settled f̃_T and the number of steps.
fn settle(muscle: &HillTypeMuscle, activation: f64, length: f64, initial: f64) -> (f64, usize) {
    let rate = |force: f64| {
        let (derivative, state) = muscle
            .elastic_tendon_derivative(activation, force, length, 0.0)
            .unwrap();
        let along_tendon = state.forces.tendon_force / muscle.max_isometric_force;
        assert!(
            close(along_tendon, force, 1e-10, 1e-13),
            "force balance: {along_tendon} vs {force}"
        );
        derivative
    };
    let dt = 1e-4;
    let mut force = initial;
    for step in 0..100_000 {
        let k1 = rate(force);
        if k1.abs() < 1e-10 {
            return (force, step);
        }
        let k2 = rate(force + 0.5 * dt * k1);
        let k3 = rate(force + 0.5 * dt * k2);
        let k4 = rate(force + dt * k3);
        force += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    panic!(
        "did not settle in 10 s: f̃_T = {force}, rate {}",
        rate(force)
    );
}

#[test]
fn elastic_tendon_settles_where_tendon_force_equals_projected_isometric_fibre_force() {
    let cases = [
        (de_groote_muscle(0.0), 0.5, 0.01),
        (de_groote_muscle(0.2), 1.0, 0.015),
        (de_groote_muscle(0.2), 0.2, 0.0),
        (
            chapter_muscle(0.0, PassiveArrangement::ParallelToFiber),
            0.8,
            0.01,
        ),
        (
            chapter_muscle(0.35, PassiveArrangement::ParallelToFiber),
            0.4,
            0.02,
        ),
        (
            chapter_muscle(0.35, PassiveArrangement::AcrossUnit),
            1.0,
            0.01,
        ),
    ];
    for (mut muscle, activation, extra_length) in cases {
        muscle.tendon = TendonCompliance::Elastic;
        muscle.fiber_damping = muscle.fiber_damping.max(0.01);
        let length = muscle.slack_muscle_tendon_length() + extra_length;
        // From below and from above the equilibrium; the start above stays within the
        // fibre's eccentric capacity (beyond it only the small damping would hold the force,
        // a stiff transient that a fixed step cannot follow).
        for initial in [0.05, 1.2 * activation + 0.05] {
            let (settled, steps) = settle(&muscle, activation, length, initial);
            assert!(
                (settled - 0.05) * (settled - 1.2 * activation - 0.05) < 0.0,
                "{settled} not between the starts"
            );
            // isometric fibre force at the settled tendon length, projected on the tendon
            let tendon_length = muscle.tendon_slack_length * muscle.tendon_curve.inverse(settled);
            let geometry = muscle.fiber_geometry(length - tendon_length).unwrap();
            let isometric = muscle.forces(activation, geometry, 0.0, length);
            let projected =
                isometric.fiber_force * geometry.cos_pennation / muscle.max_isometric_force;
            assert!(
                close(settled, projected, 1e-9, 0.0),
                "q = {activation}, l_MT = {length} m, start {initial}: f̃_T = {settled} vs {projected}"
            );
            let equilibrium = muscle.equilibrium_tendon_force(activation, length).unwrap();
            eprintln!(
                "q = {activation}, l_MT = {length:.4} m, start {initial:.2}: f̃_T = {settled:.12} \
                 after {steps} steps; |Δ|/f vs fibre·cos α {:.1e}, vs equilibrium {:.1e}",
                (settled - projected).abs() / projected,
                (settled - equilibrium).abs() / equilibrium
            );
            assert!(
                close(settled, equilibrium, 1e-9, 0.0),
                "settled {settled} vs equilibrium {equilibrium}"
            );
            assert!(
                muscle
                    .isometric_equilibrium_residual(activation, equilibrium, length)
                    .unwrap()
                    .abs()
                    < 1e-12
            );
            // the fibre has come to rest
            let (_, state) = muscle
                .elastic_tendon_derivative(activation, settled, length, 0.0)
                .unwrap();
            assert!(
                state.fiber_velocity.abs() < 1e-9,
                "fibre still moving at {} m/s",
                state.fiber_velocity
            );
        }
    }
}

#[test]
fn elastic_tendon_rate_is_the_tendon_stretch_rate_times_its_stiffness() {
    // df̃_T/dt = f_T'(l̃_T)·v_T/l_ts with v_T = v_MT − v_M/cos α: lengthening the unit faster
    // by Δv at a fixed state raises the rate by f_T'·Δv/l_ts (v_M depends on f̃_T only).
    let mut muscle = de_groote_muscle(0.2);
    muscle.tendon = TendonCompliance::Elastic;
    let length = muscle.slack_muscle_tendon_length() + 0.01;
    let force = 0.4;
    let (slow, a) = muscle
        .elastic_tendon_derivative(0.7, force, length, 0.0)
        .unwrap();
    let (fast, b) = muscle
        .elastic_tendon_derivative(0.7, force, length, 0.3)
        .unwrap();
    assert_eq!(a.fiber_velocity, b.fiber_velocity);
    let stiffness = muscle
        .tendon_curve
        .derivative(muscle.tendon_curve.inverse(force));
    let expected = stiffness * 0.3 / muscle.tendon_slack_length;
    assert!(
        close(fast - slow, expected, 1e-12, 0.0),
        "{} vs {expected}",
        fast - slow
    );
    let tendon_velocity = -a.fiber_velocity / a.pennation_angle.cos();
    assert!(close(
        slow,
        stiffness * tendon_velocity / muscle.tendon_slack_length,
        1e-12,
        1e-15
    ));
}

// ---------------------------------------------------------------- validation

#[test]
fn validate_rejects_bad_parameters_and_names_them() {
    let good = chapter_muscle(0.2, PassiveArrangement::ParallelToFiber);
    assert!(good.validate("muscle").is_ok());
    type Edit = fn(&mut HillTypeMuscle);
    let cases: [(Edit, &str); 13] = [
        (
            |m| m.max_isometric_force = 0.0,
            "muscle.max_isometric_force",
        ),
        (
            |m| m.max_isometric_force = -600.0,
            "muscle.max_isometric_force",
        ),
        (
            |m| m.optimal_fiber_length = 0.0,
            "muscle.optimal_fiber_length",
        ),
        (
            |m| m.tendon_slack_length = -0.1,
            "muscle.tendon_slack_length",
        ),
        (
            |m| m.tendon_slack_length = f64::NAN,
            "muscle.tendon_slack_length",
        ),
        (
            |m| m.max_contraction_velocity = 0.0,
            "muscle.max_contraction_velocity",
        ),
        (|m| m.fiber_damping = -0.01, "muscle.fiber_damping"),
        (
            |m| m.pennation_angle_at_optimal = std::f64::consts::FRAC_PI_2,
            "muscle.pennation_angle_at_optimal",
        ),
        (
            |m| m.pennation_angle_at_optimal = 1.7,
            "muscle.pennation_angle_at_optimal",
        ),
        (
            |m| m.pennation_angle_at_optimal = -0.1,
            "muscle.pennation_angle_at_optimal",
        ),
        (
            |m| {
                m.force_length =
                    ActiveForceLengthCurve::Gaussian(GaussianForceLength { width: 0.0 })
            },
            "muscle.force_length.width",
        ),
        (
            |m| {
                m.passive = PassiveForceLengthCurve::Exponential(ExponentialPassive {
                    strain_at_one_norm_force: -0.6,
                    shape_factor: 4.0,
                })
            },
            "muscle.passive.strain_at_one_norm_force",
        ),
        (
            |m| {
                m.tendon_curve = TendonForceLengthCurve::DeGroote2016(DeGrooteTendon {
                    strain_at_one_norm_force: 0.0,
                })
            },
            "muscle.tendon_curve.strain_at_one_norm_force",
        ),
    ];
    for (edit, field) in cases {
        let mut muscle = good.clone();
        edit(&mut muscle);
        let message = muscle.validate("muscle").expect_err(field).to_string();
        assert!(
            message.contains(&format!("`{field}`")),
            "expected `{field}` in: {message}"
        );
    }
    let mut almost_right_angle = good.clone();
    almost_right_angle.pennation_angle_at_optimal = 1.5;
    assert!(almost_right_angle.validate("muscle").is_ok());
}

#[test]
fn equilibrium_is_found_when_a_unit_tendon_force_would_leave_no_room_for_the_fibre() {
    // A long tendon (l_ts = 0.4 m, stretched by 19.6 mm at F_max) and a short fibre: at
    // l_MT = l_ts + 15 mm a tendon force of F_max is geometrically impossible, but the (small)
    // equilibrium force is not.
    let mut muscle = de_groote_muscle(0.0);
    muscle.optimal_fiber_length = 0.05;
    muscle.tendon_slack_length = 0.4;
    muscle.tendon = TendonCompliance::Elastic;
    let length = 0.415;
    assert!(muscle
        .isometric_equilibrium_residual(1.0, 1.0, length)
        .is_err());
    let equilibrium = muscle.equilibrium_tendon_force(1.0, length).unwrap();
    let residual = muscle
        .isometric_equilibrium_residual(1.0, equilibrium, length)
        .unwrap();
    assert!(
        equilibrium > 0.0 && residual.abs() < 1e-12,
        "f̃_T = {equilibrium}, residual {residual}"
    );
}

// ---------------------------------------------------------------- exact partials for collocation

/// Fourth-order central difference of `f` at `x` with step `h`.
fn central_difference(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    (-f(x + 2.0 * h) + 8.0 * f(x + h) - 8.0 * f(x - h) + f(x - 2.0 * h)) / (12.0 * h)
}

fn assert_partial(label: &str, exact: f64, numeric: f64, scale: f64) {
    assert!(
        (exact - numeric).abs() <= 1e-6 * numeric.abs() + 1e-9 * scale,
        "{label}: exact {exact:e}, finite difference {numeric:e}"
    );
}

/// The pennated De Groote muscle and the chapter muscle (Hill's curve has a kink at ν = 0, so
/// the velocities drawn below keep away from it).
fn collocation_muscles() -> Vec<HillTypeMuscle> {
    vec![
        de_groote_muscle(0.2),
        chapter_muscle(0.35, PassiveArrangement::ParallelToFiber),
        chapter_muscle(0.35, PassiveArrangement::AcrossUnit),
    ]
}

fn check_rigid_tendon_force_partials(
    which: usize,
    activation: f64,
    stretch: f64,
    speed: f64,
    lengthening: bool,
) -> Result<(), TestCaseError> {
    let mut muscle = collocation_muscles()[which].clone();
    muscle.fiber_damping = 0.01;
    let scale = muscle.max_contraction_velocity * muscle.optimal_fiber_length;
    let velocity = if lengthening { speed } else { -speed } * scale;
    let length = muscle.tendon_slack_length + stretch * muscle.optimal_fiber_length;
    let exact = muscle
        .rigid_tendon_force(activation, length, velocity)
        .unwrap();
    let state = muscle
        .rigid_tendon_state(activation, length, velocity)
        .unwrap();
    prop_assume!((state.fiber_length / muscle.optimal_fiber_length - 1.0).abs() > 1e-3);
    prop_assert!(close(
        exact.force,
        state.forces.muscle_tendon_force,
        1e-12,
        1e-9
    ));
    let force = |q: f64, l: f64, v: f64| muscle.rigid_tendon_force(q, l, v).unwrap().force;
    let f_max = muscle.max_isometric_force;
    assert_partial(
        "∂F/∂q",
        exact.d_activation,
        central_difference(|x| force(x, length, velocity), activation, 1e-4),
        f_max,
    );
    assert_partial(
        "∂F/∂l_MT",
        exact.d_muscle_tendon_length,
        central_difference(|x| force(activation, x, velocity), length, 1e-6),
        f_max / muscle.optimal_fiber_length,
    );
    assert_partial(
        "∂F/∂v_MT",
        exact.d_muscle_tendon_velocity,
        central_difference(
            |x| force(activation, length, x),
            velocity,
            1e-4 * speed * scale,
        ),
        f_max / scale,
    );
    Ok(())
}

fn check_implicit_tendon_residual(
    which: usize,
    activation: f64,
    fraction: f64,
    extra: f64,
    velocity: f64,
) -> Result<(), TestCaseError> {
    // Tendon forces near what the fibre can carry, so that the fibre moves at physiological
    // speeds (far beyond, only damping holds the force, the fibre moves at tens of m/s and
    // the residual's terms cancel too much for a finite difference).
    let tendon_force = fraction * activation;
    let mut muscle = collocation_muscles()[which].clone();
    muscle.fiber_damping = 0.01;
    muscle.tendon = TendonCompliance::Elastic;
    let length = muscle.slack_muscle_tendon_length() + extra;
    let (rate, state) = muscle
        .elastic_tendon_derivative(activation, tendon_force, length, velocity)
        .unwrap();
    // Away from Hill's kink at ν = 0 (the residual's slope jumps there).
    let nu =
        -state.fiber_velocity / (muscle.max_contraction_velocity * muscle.optimal_fiber_length);
    prop_assume!(nu.abs() > 1e-3 && nu.abs() < 2.0);
    // and away from the exponential PE's slack point
    prop_assume!((state.fiber_length / muscle.optimal_fiber_length - 1.0).abs() > 1e-2);
    let exact = muscle
        .tendon_equilibrium(activation, tendon_force, rate, length, velocity)
        .unwrap();
    prop_assert!(
        exact.residual.abs() < 1e-11,
        "residual {} on the explicit solution",
        exact.residual
    );
    let r = |q: f64, f: f64, rate: f64, l: f64, v: f64| {
        muscle
            .tendon_equilibrium(q, f, rate, l, v)
            .unwrap()
            .residual
    };
    let rate_step = 1e-4 * rate.abs().max(1.0);
    assert_partial(
        "∂r/∂q",
        exact.d_activation,
        central_difference(
            |x| r(x, tendon_force, rate, length, velocity),
            activation,
            1e-4,
        ),
        1.0,
    );
    assert_partial(
        "∂r/∂f̃_T",
        exact.d_tendon_force,
        central_difference(
            |x| r(activation, x, rate, length, velocity),
            tendon_force,
            1e-4,
        ),
        1.0,
    );
    assert_partial(
        "∂r/∂ḟ_T",
        exact.d_tendon_force_rate,
        central_difference(
            |x| r(activation, tendon_force, x, length, velocity),
            rate,
            rate_step,
        ),
        1.0 / rate.abs().max(1.0),
    );
    assert_partial(
        "∂r/∂l_MT",
        exact.d_muscle_tendon_length,
        central_difference(
            |x| r(activation, tendon_force, rate, x, velocity),
            length,
            1e-4,
        ),
        1.0 / muscle.optimal_fiber_length,
    );
    assert_partial(
        "∂r/∂v_MT",
        exact.d_muscle_tendon_velocity,
        central_difference(
            |x| r(activation, tendon_force, rate, length, x),
            velocity,
            1e-4,
        ),
        1.0,
    );
    Ok(())
}

proptest! {
    #![proptest_config(fixed_seed(256))]

    #[test]
    fn rigid_tendon_force_and_its_partials(
        which in 0usize..3, activation in 0.05f64..1.0, stretch in 0.7f64..1.4,
        speed in 0.02f64..0.8, lengthening in any::<bool>(),
    ) {
        check_rigid_tendon_force_partials(which, activation, stretch, speed, lengthening)?;
    }

    #[test]
    fn implicit_tendon_residual_vanishes_on_the_explicit_dynamics_and_has_exact_partials(
        which in 0usize..3, activation in 0.2f64..1.0, fraction in 0.3f64..1.2,
        extra in 0.0f64..0.02, velocity in -0.3f64..0.3,
    ) {
        check_implicit_tendon_residual(which, activation, fraction, extra, velocity)?;
    }
}

// ---------------------------------------------------------------- problem-file keys

/// The three keys without defaults.
const REQUIRED: &str =
    "max_isometric_force = 1.0\noptimal_fiber_length = 1.0\ntendon_slack_length = 1.0";

#[test]
fn the_documented_muscle_keys_deserialize() {
    // Every key of the [muscle] table in docs/model.md, with non-default values.
    let text = r#"
        max_isometric_force = 800.0
        optimal_fiber_length = 0.09
        tendon_slack_length = 0.3
        pennation_angle_at_optimal = 0.1
        max_contraction_velocity = 12.0
        fiber_damping = 0.02
        tendon = "elastic"
        passive_arrangement = "across-unit"
        [force_length]
        kind = "gordon-1966"
        optimal_sarcomere_length_um = 2.1
        [force_velocity]
        kind = "hill"
        shape_factor = 5.0
        [force_velocity.eccentric]
        plateau = 1.6
        slope_factor = 1.5
        [passive]
        kind = "exponential"
        strain_at_one_norm_force = 0.5
        shape_factor = 5.0
        [tendon_curve]
        kind = "exponential"
        strain_at_one_norm_force = 0.04
        shape_factor = 2.5
    "#;
    let muscle: HillTypeMuscle = toml::from_str(text).unwrap();
    assert_eq!(muscle.tendon, TendonCompliance::Elastic);
    assert_eq!(muscle.passive_arrangement, PassiveArrangement::AcrossUnit);
    assert_eq!(muscle.fiber_damping, 0.02);
    assert_eq!(
        muscle.force_velocity,
        ForceVelocityCurve::Hill(HillForceVelocity {
            shape_factor: 5.0,
            eccentric: EccentricBranch {
                plateau: 1.6,
                slope_factor: 1.5
            },
        })
    );
    assert_eq!(
        muscle.tendon_curve,
        TendonForceLengthCurve::Exponential(ExponentialTendon {
            strain_at_one_norm_force: 0.04,
            shape_factor: 2.5,
        })
    );
    assert!(muscle.validate("muscle").is_ok());
    // the documented defaults
    let minimal: HillTypeMuscle = toml::from_str(
        "max_isometric_force = 800.0\noptimal_fiber_length = 0.09\ntendon_slack_length = 0.3",
    )
    .unwrap();
    assert_eq!(minimal, HillTypeMuscle::new(800.0, 0.09, 0.3));
    assert_eq!(minimal.max_contraction_velocity, 10.0);
    assert_eq!(
        minimal.force_length,
        ActiveForceLengthCurve::Gaussian(GaussianForceLength { width: 0.45 })
    );
    assert_eq!(
        minimal.tendon_curve,
        TendonForceLengthCurve::DeGroote2016(DeGrooteTendon {
            strain_at_one_norm_force: 0.049
        })
    );
    for (kind, curve) in [
        (
            "de-groote-2016",
            ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength { width_scale: 1.0 }),
        ),
        (
            "gaussian",
            ActiveForceLengthCurve::Gaussian(GaussianForceLength { width: 0.45 }),
        ),
    ] {
        let text = format!("{REQUIRED}\n[force_length]\nkind = \"{kind}\"");
        let muscle: HillTypeMuscle = toml::from_str(&text).unwrap();
        assert_eq!(muscle.force_length, curve);
    }
    // a misspelt key is an error, not silently ignored
    let typo = format!("{REQUIRED}\nfibre_damping = 0.1");
    let message = toml::from_str::<HillTypeMuscle>(&typo)
        .unwrap_err()
        .to_string();
    assert!(message.contains("fibre_damping"), "{message}");
}
