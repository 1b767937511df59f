//! Forward simulation: twitch summation, step-size convergence, isotonic release against Hill's
//! equation, isometric force-length sweep, elastic-tendon equilibrium, state bounds.

use std::path::Path;

use musco::muscle::{
    ActivationDynamics, EccentricBranch, ForceVelocityCurve, HillForceVelocity, WintersStark,
};
use musco::sim::{Excitation, LoadingCondition, Simulation, SimulationProblem};

fn problem(name: &str) -> SimulationProblem {
    SimulationProblem::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(name),
    )
    .unwrap()
}

fn single(name: &str) -> Simulation {
    problem(name).runs().unwrap().remove(0).simulation
}

#[test]
fn pulse_trains_summate_into_a_fused_tetanus() {
    let problem = problem("pulse_trains.toml");
    let runs = problem.runs().unwrap();
    let ripples: Vec<_> = runs
        .iter()
        .map(|run| run.simulation.run().unwrap().summary.ripple.unwrap())
        .collect();
    for pair in ripples.windows(2) {
        assert!(
            pair[1].fraction < pair[0].fraction,
            "ripple must fall: {pair:?}"
        );
        assert!(
            pair[1].mean_force > pair[0].mean_force,
            "mean must rise: {pair:?}"
        );
    }
    let lowest = ripples.first().unwrap();
    let highest = ripples.last().unwrap();
    // 5 Hz: separate twitches (force falls back almost to zero between pulses).
    assert!(lowest.fraction > 1.5, "5 Hz ripple {}", lowest.fraction);
    // 80 Hz: fused, ripple below 1 % of the mean.
    assert!(highest.fraction < 0.01, "80 Hz ripple {}", highest.fraction);
}

/// Largest difference of the muscle-tendon force between two runs on the same output grid.
fn force_difference(a: &Simulation, b: &Simulation) -> f64 {
    let ta = a.run().unwrap().trajectory;
    let tb = b.run().unwrap().trajectory;
    assert_eq!(ta.samples.len(), tb.samples.len());
    ta.samples
        .iter()
        .zip(&tb.samples)
        .map(|(x, y)| {
            (x.muscle.forces.muscle_tendon_force - y.muscle.forces.muscle_tendon_force).abs()
        })
        .fold(0.0, f64::max)
}

fn with_step(simulation: &Simulation, step: f64) -> Simulation {
    let mut s = simulation.clone();
    s.settings.step = step;
    s
}

/// Successive changes of the force when the step is halved from `h`: (d(h, h/2), d(h/2, h/4)).
fn successive_changes(simulation: &Simulation, h: f64) -> (f64, f64) {
    (
        force_difference(&with_step(simulation, h), &with_step(simulation, h / 2.0)),
        force_difference(
            &with_step(simulation, h / 2.0),
            &with_step(simulation, h / 4.0),
        ),
    )
}

/// The twitch at a length where the parallel element is always stretched, with a force-velocity
/// curve whose slope is continuous at v = 0 (eccentric slope factor 1).
fn smooth_twitch() -> Simulation {
    let mut twitch = single("twitch.toml");
    twitch.condition = LoadingCondition::Isometric {
        muscle_tendon_length: Some(0.31),
    };
    twitch.muscle.force_velocity = ForceVelocityCurve::Hill(HillForceVelocity {
        shape_factor: 4.0,
        eccentric: EccentricBranch {
            plateau: 1.5,
            slope_factor: 1.0,
        },
    });
    twitch.settings.duration = 0.2;
    twitch
}

#[test]
fn halving_the_step_shows_fourth_order_convergence_with_tau_a_equal_tau_d() {
    // τa = τd: the right-hand side is smooth between the pulse edges, which are step
    // boundaries, so classical Runge–Kutta shows order 4: successive changes fall 16×.
    let mut twitch = smooth_twitch();
    twitch.activation = ActivationDynamics::WintersStark(WintersStark {
        activation_time_constant: 0.02,
        deactivation_time_constant: 0.02,
        ..WintersStark::default()
    });
    let (d1, d2) = successive_changes(&twitch, 6.25e-5);
    assert!(
        (14.0..19.0).contains(&(d1 / d2)),
        "ratio {} (d1 {d1:e}, d2 {d2:e})",
        d1 / d2
    );
}

#[test]
fn locating_the_winters_stark_switch_keeps_fourth_order() {
    // τa = 10 ms ≠ τd = 50 ms: the switch N_a = ψ is located and made a step boundary.
    let twitch = smooth_twitch();
    let (d1, d2) = successive_changes(&twitch, 6.25e-5);
    assert!(
        (14.0..19.0).contains(&(d1 / d2)),
        "ratio {} (d1 {d1:e}, d2 {d2:e})",
        d1 / d2
    );
}

#[test]
fn kinked_force_velocity_curve_still_converges() {
    // The bundled twitch: Hill's curve with an eccentric slope twice the concentric one has a
    // kink at v = 0, which the fibre crosses; the order drops (to about 1), but the change from
    // halving the default step stays below 1e-6 of the peak force.
    let twitch = single("twitch.toml");
    let (d1, d2) = successive_changes(&twitch, 1e-4);
    assert!(d1 / d2 > 1.8, "ratio {} (d1 {d1:e}, d2 {d2:e})", d1 / d2);
    let result = twitch.run().unwrap();
    assert!(
        result.step_change < 1e-6,
        "step change {}",
        result.step_change
    );
}

#[test]
fn isotonic_release_points_lie_on_hills_hyperbola() {
    let problem = problem("isotonic_release.toml");
    let mut previous_velocity = f64::INFINITY;
    for run in problem.runs().unwrap() {
        let simulation = &run.simulation;
        let muscle = &simulation.muscle;
        let result = simulation.run().unwrap();
        let measured = result.summary.isotonic.unwrap();
        // Heavier loads shorten more slowly.
        assert!(measured.fiber_shortening_velocity < previous_velocity);
        previous_velocity = measured.fiber_shortening_velocity;
        // At the measurement the isometric force is F0 = Fmax·q·f(l) (eq. 3.3); the active
        // fibre force and velocity must satisfy (v + b)(F + a) = b(F0 + a) with a = F0/c,
        // b = v_max·l_opt/c (eqs. 3.1, 3.2).
        let ForceVelocityCurve::Hill(HillForceVelocity {
            shape_factor: c, ..
        }) = muscle.force_velocity
        else {
            panic!("the problem uses Hill's curve")
        };
        let l = measured.fiber_length / muscle.optimal_fiber_length;
        let f0 = muscle.max_isometric_force * measured.activation * muscle.force_length.value(l);
        let sample = result
            .trajectory
            .samples
            .iter()
            .find(|s| (s.time - measured.time).abs() < 1e-12)
            .unwrap();
        let active = sample.muscle.forces.active_fiber_force;
        let (a, b) = (
            f0 / c,
            muscle.max_contraction_velocity * muscle.optimal_fiber_length / c,
        );
        let v = measured.fiber_shortening_velocity;
        let relative = ((v + b) * (active + a) - b * (f0 + a)).abs() / (b * (f0 + a));
        assert!(
            relative < 1e-9,
            "load {:?}: residual {relative:e}",
            run.value
        );
        // The tendon carries exactly the load after the release.
        assert!((sample.muscle.forces.tendon_force - measured.load).abs() < 1e-9 * measured.load);
    }
}

#[test]
fn isometric_sweep_traces_the_force_length_curves() {
    let problem = problem("force_length_sweep.toml");
    for run in problem.runs().unwrap() {
        let simulation = &run.simulation;
        let muscle = &simulation.muscle;
        let summary = simulation.run().unwrap().summary;
        let l = summary.final_fiber_length / muscle.optimal_fiber_length;
        let expected_fibre = run.value.unwrap() - muscle.tendon_slack_length;
        assert!((summary.final_fiber_length - expected_fibre).abs() < 1e-15);
        let f_max = muscle.max_isometric_force;
        assert!(
            (summary.final_active_fiber_force - f_max * muscle.force_length.value(l)).abs() < 1e-9
        );
        assert!((summary.final_passive_force - f_max * muscle.passive.value(l)).abs() < 1e-9);
        assert!(
            (summary.final_force - summary.final_active_fiber_force - summary.final_passive_force)
                .abs()
                < 1e-9
        );
    }
}

#[test]
fn elastic_tendon_settles_where_tendon_force_equals_fibre_force_times_cos_alpha() {
    let mut simulation = single("twitch.toml");
    simulation.muscle.pennation_angle_at_optimal = 0.2;
    simulation.excitation = Excitation::Step {
        initial: 0.2,
        final_value: 0.9,
        time: 0.02,
    };
    simulation.condition = LoadingCondition::Isometric {
        muscle_tendon_length: Some(0.31),
    };
    simulation.settings.duration = 1.5;
    simulation.settings.output_interval = 0.01;
    let result = simulation.run().unwrap();
    let last = result.trajectory.samples.last().unwrap();
    let muscle = &simulation.muscle;
    // At rest the fibre force is Fmax·(q·f(l) + f_P(l)) with g(0) = 1 (eq. 3.5).
    let geometry = muscle
        .geometry_from_fiber_length(last.muscle.fiber_length)
        .unwrap();
    let isometric = muscle.forces(last.activation, geometry, 0.0, 0.31);
    let relative =
        (last.muscle.forces.tendon_force - isometric.fiber_force * geometry.cos_pennation).abs()
            / last.muscle.forces.tendon_force;
    assert!(relative < 1e-9, "residual {relative:e}");
    assert!(
        last.muscle.fiber_velocity.abs() < 1e-9,
        "still moving: {}",
        last.muscle.fiber_velocity
    );
}

#[test]
fn activation_states_stay_in_the_unit_interval() {
    for name in ["twitch.toml", "pulse_trains.toml", "isotonic_release.toml"] {
        for run in problem(name).runs().unwrap() {
            for s in run.simulation.run().unwrap().trajectory.samples {
                for &x in s
                    .activation_states
                    .iter()
                    .chain([s.excitation, s.activation].iter())
                {
                    assert!((0.0..=1.0).contains(&x), "{name}: {x} at t = {}", s.time);
                }
            }
        }
    }
}

#[test]
fn repeated_runs_are_bit_identical() {
    let simulation = single("twitch.toml");
    let a = musco::sim::output::trajectory_csv(&simulation.run().unwrap().trajectory).unwrap();
    let b = musco::sim::output::trajectory_csv(&simulation.run().unwrap().trajectory).unwrap();
    assert_eq!(a, b);
}
