//! Activation dynamics (eq. 3.6, Winters & Stark 1985; De Groote et al. 2016) against the
//! closed-form step responses of their linear stages, integrated here with a small fixed-step
//! classical Runge–Kutta method (its error at these steps is ~1e-12, far below the 1e-6
//! tolerances).

use musco::muscle::{
    ActivationDynamics, ActiveStateRelation, DeGrooteActivation, FirstOrderActivation, WintersStark,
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

/// Time step of the test integrations [s]: 100 steps per 10 ms time constant.
const DT: f64 = 1e-4;

/// One classical RK4 step of the activation states at constant excitation `u`.
fn rk4_step(model: &ActivationDynamics, u: f64, state: &mut [f64], dt: f64) {
    let n = state.len();
    let derivative = |s: &[f64]| {
        let mut out = vec![0.0; n];
        model.derivatives_into(u, s, &mut out);
        out
    };
    let shifted = |k: &[f64], factor: f64| -> Vec<f64> {
        state.iter().zip(k).map(|(s, k)| s + factor * k).collect()
    };
    let k1 = derivative(state);
    let k2 = derivative(&shifted(&k1, 0.5 * dt));
    let k3 = derivative(&shifted(&k2, 0.5 * dt));
    let k4 = derivative(&shifted(&k3, dt));
    for i in 0..n {
        state[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// Integrates from `initial` at constant `u` for `steps` steps and returns the states after
/// every step (index 0 = the initial state).
fn trajectory(model: &ActivationDynamics, u: f64, initial: &[f64], steps: usize) -> Vec<Vec<f64>> {
    let mut state = initial.to_vec();
    let mut out = vec![state.clone()];
    for _ in 0..steps {
        rk4_step(model, u, &mut state, DT);
        out.push(state.clone());
    }
    out
}

fn winters_stark(tau1: f64, tau_a: f64, tau_d: f64) -> ActivationDynamics {
    ActivationDynamics::WintersStark(WintersStark {
        excitation_time_constant: tau1,
        activation_time_constant: tau_a,
        deactivation_time_constant: tau_d,
        active_state: ActiveStateRelation::Linear,
    })
}

/// Closed-form response of two first-order stages in series (τ1 then τ) to a unit step from
/// rest: `1 − (τ1 e^(−t/τ1) − τ e^(−t/τ))/(τ1 − τ)`.
fn bi_exponential(t: f64, tau1: f64, tau: f64) -> f64 {
    1.0 - (tau1 * (-t / tau1).exp() - tau * (-t / tau).exp()) / (tau1 - tau)
}

#[test]
fn first_stage_step_response_is_exponential() {
    for tau1 in [0.030, 0.010, 0.080] {
        let model = winters_stark(tau1, 0.010, 0.050);
        let up = trajectory(&model, 1.0, &[0.0, 0.0], 3000);
        let down = trajectory(&model, 0.0, &[1.0, 1.0], 3000);
        for (i, (rise, fall)) in up.iter().zip(&down).enumerate() {
            let t = i as f64 * DT;
            let exact = 1.0 - (-t / tau1).exp();
            assert!(
                (rise[0] - exact).abs() < 1e-6,
                "τ1 = {tau1}, t = {t}: N_a = {}",
                rise[0]
            );
            assert!(
                (fall[0] - (1.0 - exact)).abs() < 1e-6,
                "τ1 = {tau1}, t = {t} (off)"
            );
        }
    }
    // the one-stage model is the same linear stage
    let model = ActivationDynamics::FirstOrder(FirstOrderActivation {
        time_constant: 0.040,
    });
    for (i, q) in trajectory(&model, 1.0, &[0.0], 2000).iter().enumerate() {
        let t = i as f64 * DT;
        assert!((q[0] - (1.0 - (-t / 0.040).exp())).abs() < 1e-6);
    }
}

#[test]
fn equal_time_constants_give_the_closed_form_bi_exponential() {
    for (tau1, tau) in [(0.030, 0.020), (0.030, 0.050), (0.010, 0.040)] {
        let model = winters_stark(tau1, tau, tau);
        for (i, state) in trajectory(&model, 1.0, &[0.0, 0.0], 4000)
            .iter()
            .enumerate()
        {
            let t = i as f64 * DT;
            let exact = bi_exponential(t, tau1, tau);
            assert!(
                (state[1] - exact).abs() < 1e-6,
                "τ1 = {tau1}, τ = {tau}, t = {t}: ψ = {}",
                state[1]
            );
            assert_eq!(
                model.activation(state),
                state[1],
                "q = h(ψ) = ψ for linear h"
            );
        }
    }
}

#[test]
fn calcium_rises_with_tau_a_and_falls_with_tau_d() {
    // Chapter defaults τ1 = 30 ms, τa = 10 ms, τd = 50 ms. During a rise from rest N_a > ψ
    // throughout, so ψ follows the bi-exponential with τa; during a fall from 1, N_a < ψ, so
    // it mirrors the bi-exponential with τd.
    let (tau1, tau_a, tau_d) = (0.030, 0.010, 0.050);
    let model = winters_stark(tau1, tau_a, tau_d);
    let up = trajectory(&model, 1.0, &[0.0, 0.0], 4000);
    let down = trajectory(&model, 0.0, &[1.0, 1.0], 4000);
    for (i, (rise, fall)) in up.iter().zip(&down).enumerate() {
        let t = i as f64 * DT;
        assert!(
            (rise[1] - bi_exponential(t, tau1, tau_a)).abs() < 1e-6,
            "rise at t = {t}"
        );
        assert!(
            (fall[1] - (1.0 - bi_exponential(t, tau1, tau_d))).abs() < 1e-6,
            "fall at t = {t}"
        );
    }
}

/// Time constant observed on a first-order approach to `target`: (t2 − t1)/ln(r1/r2), with
/// r the remaining distance, from the trajectory samples at steps `i1` and `i2`.
fn observed_time_constant(
    path: &[Vec<f64>],
    index: usize,
    target: f64,
    i1: usize,
    i2: usize,
) -> f64 {
    let r1 = (path[i1][index] - target).abs();
    let r2 = (path[i2][index] - target).abs();
    (i2 - i1) as f64 * DT / (r1 / r2).ln()
}

/// First time the state crosses `level`, by linear interpolation between steps.
fn crossing_time(path: &[Vec<f64>], index: usize, level: f64) -> f64 {
    let i = path
        .windows(2)
        .position(|w| (w[0][index] - level) * (w[1][index] - level) <= 0.0)
        .expect("level reached");
    let (a, b) = (path[i][index], path[i + 1][index]);
    (i as f64 + (level - a) / (b - a)) * DT
}

#[test]
fn second_stage_rises_faster_than_it_falls_by_the_ratio_of_time_constants() {
    // N_a stepped (it starts at u and stays there), so ψ alone responds: 1 − e^(−t/τa) up,
    // e^(−t/τd) down.
    for (tau_a, tau_d) in [(0.010, 0.050), (0.015, 0.060), (0.005, 0.040)] {
        let model = winters_stark(0.030, tau_a, tau_d);
        let up = trajectory(&model, 1.0, &[1.0, 0.0], 3000);
        let down = trajectory(&model, 0.0, &[0.0, 1.0], 3000);
        let rise = observed_time_constant(&up, 1, 1.0, 20, 200);
        let fall = observed_time_constant(&down, 1, 0.0, 20, 200);
        assert!(
            (rise - tau_a).abs() < 1e-6 * tau_a,
            "rise τ = {rise}, τa = {tau_a}"
        );
        assert!(
            (fall - tau_d).abs() < 1e-6 * tau_d,
            "fall τ = {fall}, τd = {tau_d}"
        );
        assert!(((fall / rise) - tau_d / tau_a).abs() < 1e-5 * tau_d / tau_a);
        // the same from the 63 % times read off the curves
        let e = (-1.0f64).exp();
        let t_up = crossing_time(&up, 1, 1.0 - e);
        let t_down = crossing_time(&down, 1, e);
        assert!((t_up - tau_a).abs() < 1e-4 * tau_a, "63 % rise at {t_up} s");
        assert!((t_down / t_up - tau_d / tau_a).abs() < 1e-4 * tau_d / tau_a);
    }
}

#[test]
fn de_groote_follows_the_published_formula_and_switches_with_large_smoothing() {
    let model = DeGrooteActivation::default();
    assert_eq!(
        (
            model.activation_time_constant,
            model.deactivation_time_constant,
            model.smoothing
        ),
        (0.015, 0.060, 0.1)
    );
    // at rest wherever e = a, and da/dt has the sign of e − a
    for a in [0.0, 0.3, 1.0] {
        assert_eq!(model.derivative(a, a), 0.0);
        assert!(model.derivative((a + 0.1).min(1.0), a) >= 0.0);
        assert!(model.derivative((a - 0.1).max(0.0), a) <= 0.0);
    }
    // With a sharp switch (large b) the rate is (e − a)/(τa(0.5 + 1.5a)) for e > a and
    // (e − a)(0.5 + 1.5a)/τd for e < a (De Groote et al. 2016).
    let sharp = DeGrooteActivation {
        smoothing: 1e4,
        ..model
    };
    for (e, a) in [(0.8, 0.2), (1.0, 0.5), (0.6, 0.0)] {
        let expected = (e - a) / (0.015 * (0.5 + 1.5 * a));
        assert!((sharp.derivative(e, a) - expected).abs() < 1e-9 * expected.abs());
        let expected = (a - e) * (0.5 + 1.5 * e) / 0.060;
        assert!((sharp.derivative(a, e) - expected).abs() < 1e-9 * expected.abs());
    }
}

#[test]
fn exponential_active_state_relation_maps_zero_and_one_to_themselves() {
    for shape_factor in [-3.0, -1.0, -0.2, 2.0] {
        let h = ActiveStateRelation::Exponential { shape_factor };
        assert_eq!(h.value(0.0), 0.0);
        assert!((h.value(1.0) - 1.0).abs() < 1e-15);
        for psi in [0.1, 0.5, 0.9] {
            let step = 1e-5;
            let numeric = (h.value(psi + step) - h.value(psi - step)) / (2.0 * step);
            assert!((h.derivative(psi) - numeric).abs() < 1e-6 * numeric.abs());
            // A < 0 bends the curve upward (q above ψ)
            assert_eq!(
                h.value(psi) > psi,
                shape_factor < 0.0,
                "A = {shape_factor}, ψ = {psi}"
            );
        }
        let model = ActivationDynamics::WintersStark(WintersStark {
            active_state: h,
            ..WintersStark::default()
        });
        assert_eq!(model.activation(&[0.2, 0.5]), h.value(0.5));
    }
}

#[test]
fn steady_states_have_zero_derivatives() {
    let models = [
        ActivationDynamics::default(),
        ActivationDynamics::DeGroote2016(DeGrooteActivation::default()),
        ActivationDynamics::FirstOrder(FirstOrderActivation::default()),
    ];
    for model in models {
        assert_eq!(model.state_names().len(), model.state_count());
        for u in [0.0, 0.37, 1.0] {
            let state = model.steady_state(u);
            assert_eq!(state.len(), model.state_count());
            let mut out = vec![f64::NAN; state.len()];
            model.derivatives_into(u, &state, &mut out);
            assert!(
                out.iter().all(|&d| d == 0.0),
                "{model:?} at u = {u}: {out:?}"
            );
            assert_eq!(model.activation(&state), u);
        }
    }
}

#[test]
fn validate_rejects_non_positive_time_constants() {
    let ws = WintersStark::default();
    let cases = [
        (
            ActivationDynamics::WintersStark(WintersStark {
                excitation_time_constant: 0.0,
                ..ws
            }),
            "act.excitation_time_constant",
        ),
        (
            ActivationDynamics::WintersStark(WintersStark {
                activation_time_constant: -0.01,
                ..ws
            }),
            "act.activation_time_constant",
        ),
        (
            ActivationDynamics::WintersStark(WintersStark {
                deactivation_time_constant: f64::NAN,
                ..ws
            }),
            "act.deactivation_time_constant",
        ),
        (
            ActivationDynamics::WintersStark(WintersStark {
                active_state: ActiveStateRelation::Exponential { shape_factor: 0.0 },
                ..ws
            }),
            "act.active_state.shape_factor",
        ),
        (
            ActivationDynamics::DeGroote2016(DeGrooteActivation {
                activation_time_constant: 0.0,
                ..Default::default()
            }),
            "act.activation_time_constant",
        ),
        (
            ActivationDynamics::DeGroote2016(DeGrooteActivation {
                deactivation_time_constant: -1.0,
                ..Default::default()
            }),
            "act.deactivation_time_constant",
        ),
        (
            ActivationDynamics::DeGroote2016(DeGrooteActivation {
                smoothing: 0.0,
                ..Default::default()
            }),
            "act.smoothing",
        ),
        (
            ActivationDynamics::FirstOrder(FirstOrderActivation {
                time_constant: f64::INFINITY,
            }),
            "act.time_constant",
        ),
    ];
    for (model, field) in cases {
        let message = model
            .validate("act")
            .expect_err("must be rejected")
            .to_string();
        assert!(message.contains(&format!("`{field}`")), "{message}");
    }
    assert!(ActivationDynamics::default().validate("act").is_ok());
}

fn any_model() -> impl Strategy<Value = ActivationDynamics> {
    prop_oneof![
        (
            0.005f64..0.1,
            0.005f64..0.1,
            0.005f64..0.2,
            prop::option::of(-3.0f64..-0.1)
        )
            .prop_map(|(tau1, tau_a, tau_d, shape)| {
                ActivationDynamics::WintersStark(WintersStark {
                    excitation_time_constant: tau1,
                    activation_time_constant: tau_a,
                    deactivation_time_constant: tau_d,
                    active_state: shape.map_or(ActiveStateRelation::Linear, |shape_factor| {
                        ActiveStateRelation::Exponential { shape_factor }
                    }),
                })
            }),
        (0.005f64..0.1, 0.005f64..0.2, 0.1f64..20.0).prop_map(|(tau_a, tau_d, b)| {
            ActivationDynamics::DeGroote2016(DeGrooteActivation {
                activation_time_constant: tau_a,
                deactivation_time_constant: tau_d,
                smoothing: b,
            })
        }),
        (0.005f64..0.2).prop_map(|tau| ActivationDynamics::FirstOrder(FirstOrderActivation {
            time_constant: tau
        })),
    ]
}

proptest! {
    #![proptest_config(fixed_seed(64))]

    #[test]
    fn states_stay_in_the_unit_interval(
        model in any_model(),
        pieces in prop::collection::vec(
            (prop_oneof![Just(0.0), Just(1.0), 0.0f64..1.0], 1usize..400),
            1..12,
        ),
    ) {
        let mut state = model.steady_state(0.0);
        for (u, steps) in pieces {
            for _ in 0..steps {
                rk4_step(&model, u, &mut state, DT);
                for &s in &state {
                    prop_assert!((0.0..=1.0).contains(&s), "{model:?}: state {s} at u = {u}");
                }
                let q = model.activation(&state);
                prop_assert!((0.0..=1.0 + 1e-15).contains(&q), "q = {q}");
            }
        }
    }
}

proptest! {
    #![proptest_config(fixed_seed(512))]

    #[test]
    fn derivatives_point_into_the_unit_interval_on_its_boundary(
        model in any_model(), u in 0.0f64..=1.0, other in 0.0f64..=1.0, which in 0usize..2,
        at_one in any::<bool>(),
    ) {
        let n = model.state_count();
        let mut state = vec![other; n];
        let index = which % n;
        state[index] = if at_one { 1.0 } else { 0.0 };
        let mut out = vec![0.0; n];
        model.derivatives_into(u, &state, &mut out);
        if at_one {
            prop_assert!(out[index] <= 0.0, "{model:?}: d/dt = {} at 1", out[index]);
        } else {
            prop_assert!(out[index] >= 0.0, "{model:?}: d/dt = {} at 0", out[index]);
        }
    }

    #[test]
    fn active_state_relation_derivative_matches_finite_differences(
        shape_factor in -3.0f64..-0.05, psi in 0.0f64..1.0,
    ) {
        let h = ActiveStateRelation::Exponential { shape_factor };
        let step = 1e-4;
        let numeric = (-h.value(psi + 2.0 * step) + 8.0 * h.value(psi + step)
            - 8.0 * h.value(psi - step)
            + h.value(psi - 2.0 * step))
            / (12.0 * step);
        prop_assert!((h.derivative(psi) - numeric).abs() <= 1e-6 * numeric.abs() + 1e-9);
        prop_assert!((0.0..=1.0).contains(&h.value(psi)));
    }

    #[test]
    fn de_groote_partials_match_finite_differences(
        e in 0.0f64..1.0, a in 0.0f64..1.0,
        tau_a in 0.005f64..0.1, tau_d in 0.005f64..0.2, b in 0.1f64..20.0,
    ) {
        let model = DeGrooteActivation {
            activation_time_constant: tau_a,
            deactivation_time_constant: tau_d,
            smoothing: b,
        };
        let (d_de, d_da) = model.partials(e, a);
        let h = 1e-4;
        let fd = |f: &dyn Fn(f64) -> f64, x: f64| {
            (-f(x + 2.0 * h) + 8.0 * f(x + h) - 8.0 * f(x - h) + f(x - 2.0 * h)) / (12.0 * h)
        };
        let numeric_e = fd(&|x| model.derivative(x, a), e);
        let numeric_a = fd(&|x| model.derivative(e, x), a);
        // rates are O(1/τ) ~ 10–200 1/s: the absolute floor is far below them
        let tolerance = |numeric: f64| 1e-6 * numeric.abs() + 1e-6;
        let (error_e, error_a) = ((d_de - numeric_e).abs(), (d_da - numeric_a).abs());
        prop_assert!(error_e <= tolerance(numeric_e), "∂/∂e {d_de} vs {numeric_e}");
        prop_assert!(error_a <= tolerance(numeric_a), "∂/∂a {d_da} vs {numeric_a}");
    }
}

#[test]
fn the_calcium_branch_follows_the_sign_of_n_a_minus_psi() {
    let ws = WintersStark::default();
    let model = ActivationDynamics::WintersStark(ws);
    let (tau_a, tau_d) = (ws.activation_time_constant, ws.deactivation_time_constant);
    // releasing calcium while N_a > ψ, pumping it back otherwise (eq. 3.6)
    assert_eq!(ws.calcium_time_constant(0.6, 0.2), tau_a);
    assert_eq!(ws.calcium_time_constant(0.2, 0.6), tau_d);
    assert_eq!(model.branch(&[0.6, 0.2]), Some(true));
    assert_eq!(model.branch(&[0.2, 0.6]), Some(false));
    assert_eq!(model.switching_function(&[0.6, 0.2]), 0.6 - 0.2);
    // with the branch held, the other time constant is used even across the switch
    let mut out = [0.0; 2];
    model.derivatives_on_branch(0.5, &[0.6, 0.2], Some(false), &mut out);
    assert_eq!(
        out,
        [
            (0.5 - 0.6) / ws.excitation_time_constant,
            (0.6 - 0.2) / tau_d
        ]
    );
    model.derivatives_into(0.5, &[0.6, 0.2], &mut out);
    assert_eq!(out[1], (0.6 - 0.2) / tau_a);
    // no switch when the two time constants are equal, nor for the one-stage models
    let equal = winters_stark(0.03, 0.02, 0.02);
    assert_eq!(equal.branch(&[0.6, 0.2]), None);
    let first_order = ActivationDynamics::FirstOrder(FirstOrderActivation::default());
    assert_eq!(first_order.branch(&[0.3]), None);
}
