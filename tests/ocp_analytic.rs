//! Solutions known in closed form: a single muscle forced by the moment balance, load
//! sharing of identical muscles, min–max equalisation, and the p-norm allocation.
mod ocp_support;

use musco::muscle::{HillTypeMuscle, MusclePath};
use musco::ocp::problem::kinematics::Trajectory;
use musco::ocp::problem::{Motion, RequiredMoment};
use musco::ocp::{solve, Boundary, Muscle, Objective, PeakQuantity, Problem, Scheme, SolveStatus};
use ocp_support::*;

const INERTIA: f64 = 0.28;
const GRAVITY_MOMENT: f64 = 9.0;
const HORIZONTAL: f64 = std::f64::consts::FRAC_PI_2;

fn flexor(name: &str) -> Muscle {
    let model = HillTypeMuscle::new(600.0, 0.12, 0.25);
    let path = MusclePath::ConstantMomentArm {
        moment_arm: 0.04,
        length_at_reference: 0.37,
        reference_angle: 1.1,
    };
    Muscle::first_order(name, model, path, TAU)
}

fn elbow_problem(muscles: Vec<Muscle>, intervals: usize, scheme: Scheme) -> Problem {
    let mut problem = isometric_problem(
        muscles,
        RequiredMoment::Segment {
            inertia: INERTIA,
            gravity_moment: GRAVITY_MOMENT,
            horizontal_angle: HORIZONTAL,
        },
        intervals,
        scheme,
        Objective::Effort { exponent: 2.0 },
        Boundary::Free,
    );
    let Motion::Prescribed(motion) = &mut problem.motion else {
        panic!("an isometric problem is prescribed")
    };
    motion.trajectory = Trajectory::Fourier {
        period: 1.0,
        mean: 1.1,
        cosine: vec![-0.6],
        sine: vec![],
    };
    problem
}

/// The activation that alone balances the moment, from the curves themselves:
/// `q = (M_req − r·F_max·f_P)/(r·F_max·f_L·f_V)`.
fn forced_activation(muscle: &Muscle, t: f64) -> f64 {
    let sample = Trajectory::Fourier {
        period: 1.0,
        mean: 1.1,
        cosine: vec![-0.6],
        sine: vec![],
    }
    .sample(t);
    let required =
        INERTIA * sample.acceleration + GRAVITY_MOMENT * (sample.angle - HORIZONTAL).cos();
    let m = &muscle.model;
    let r = 0.04;
    let fiber_length = 0.37 - r * (sample.angle - 1.1) - m.tendon_slack_length;
    let normalized_length = fiber_length / m.optimal_fiber_length;
    // Fibre lengthening rate −r·θ̇; shortening velocity ν = r·θ̇/(v_max·l_opt).
    let nu = r * sample.velocity / (m.max_contraction_velocity * m.optimal_fiber_length);
    let f_max = m.max_isometric_force;
    (required - r * f_max * m.passive.value(normalized_length))
        / (r * f_max * m.force_length.value(normalized_length) * m.force_velocity.value(nu))
}

#[test]
fn single_muscle_equals_the_closed_form() {
    let muscle = flexor("alone");
    let n = 200;
    let solution = solve(&elbow_problem(vec![muscle.clone()], n, Scheme::Trapezoidal)).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let h = 1.0 / n as f64;
    let q: Vec<f64> = solution
        .times
        .iter()
        .map(|&t| forced_activation(&muscle, t))
        .collect();
    assert!(
        q.iter().all(|&v| 0.01 < v && v < 0.99),
        "bounds must be inactive"
    );
    let computed = &solution.muscles[0];
    for (k, q_k) in q.iter().enumerate() {
        assert!(
            (computed.activation()[k] - q_k).abs() < 1e-8,
            "q at node {k}"
        );
    }
    for k in 0..n {
        // The trapezoidal defect solved for the interval's excitation.
        let u = TAU * (q[k + 1] - q[k]) / h + 0.5 * (q[k] + q[k + 1]);
        assert!(
            (computed.excitation[k] - u).abs() < 1e-8,
            "u on interval {k}"
        );
    }
    // The continuous excitation τq' + q at the interval midpoint is matched to O(h²).
    let step = 1e-6;
    let k = n / 3;
    let t = solution.excitation_times[k];
    let q_rate = (forced_activation(&muscle, t + step) - forced_activation(&muscle, t - step))
        / (2.0 * step);
    let continuous = TAU * q_rate + forced_activation(&muscle, t);
    assert!((computed.excitation[k] - continuous).abs() < 10.0 * h * h);
}

#[test]
fn single_muscle_hermite_simpson_activation_is_forced_at_every_point() {
    let muscle = flexor("alone");
    let solution = solve(&elbow_problem(
        vec![muscle.clone()],
        60,
        Scheme::HermiteSimpson,
    ))
    .unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    for (j, &t) in solution.times.iter().enumerate() {
        let q = forced_activation(&muscle, t);
        assert!(
            (solution.muscles[0].activation()[j] - q).abs() < 1e-8,
            "point {j}"
        );
    }
}

#[test]
fn two_identical_muscles_share_the_load_equally() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        // Periodic: with a free start, q_a − q_b = d₀·e^(−t/τ) would cost nothing.
        let mut problem = elbow_problem(vec![flexor("a"), flexor("b")], 100, scheme);
        problem.boundary = Boundary::Periodic;
        let solution = solve(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved);
        let (a, b) = (&solution.muscles[0], &solution.muscles[1]);
        for (x, y) in a.excitation.iter().zip(&b.excitation) {
            assert!((x - y).abs() < 1e-8);
        }
        // Together they act as one muscle of twice the strength (passive force included).
        let mut double = flexor("double");
        double.model.max_isometric_force *= 2.0;
        for (j, &t) in solution.times.iter().enumerate() {
            let q = forced_activation(&double, t);
            assert!(
                (a.activation()[j] - q).abs() < 1e-8,
                "{scheme:?} point {j}: {} vs {q}",
                a.activation()[j]
            );
            assert!((b.activation()[j] - q).abs() < 1e-8, "{scheme:?} point {j}");
        }
    }
}

/// Two unequal agonists (moments per unit activation 24 and 9 N·m) under a constant moment.
fn unequal_pair(objective: Objective, tolerance: f64) -> musco::ocp::Solution {
    let muscles = vec![
        isometric_muscle("strong", 600.0, 0.04),
        isometric_muscle("weak", 450.0, 0.02),
    ];
    let mut problem = isometric_problem(
        muscles,
        moment_table(|_| 8.0),
        40,
        Scheme::Trapezoidal,
        objective,
        Boundary::Periodic,
    );
    problem.solver.tolerance = tolerance;
    let solution = solve(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved, "{objective:?}");
    solution
}

#[test]
fn min_max_equalises_the_activations() {
    let solution = unequal_pair(
        Objective::MinMax {
            quantity: PeakQuantity::Activation,
        },
        1e-9,
    );
    let level = 8.0 / (24.0 + 9.0);
    for muscle in &solution.muscles {
        for &q in muscle.activation() {
            assert!((q - level).abs() < 1e-6, "{q} vs {level}");
        }
    }
    assert!((solution.objective - level).abs() < 1e-6);
}

#[test]
fn raising_p_moves_the_allocation_towards_min_max() {
    let c = [24.0, 9.0];
    let mut spreads = Vec::new();
    for p in [1.5, 2.0, 3.0, 5.0] {
        let solution = unequal_pair(Objective::Effort { exponent: p }, 1e-10);
        // Static optimum of Σ q^p subject to Σ c q = M: q_i ∝ c_i^{1/(p−1)}.
        let e = 1.0 / (p - 1.0);
        let denominator: f64 = c.iter().map(|ci: &f64| ci * ci.powf(e)).sum();
        for (muscle, ci) in solution.muscles.iter().zip(c) {
            let expected = 8.0 * ci.powf(e) / denominator;
            // Power cones converge less tightly than the QP: 1e-5 still separates p's.
            for &q in muscle.activation() {
                assert!((q - expected).abs() < 1e-5, "p = {p}: {q} vs {expected}");
            }
        }
        spreads.push(solution.muscles[0].activation()[0] - solution.muscles[1].activation()[0]);
    }
    for pair in spreads.windows(2) {
        assert!(
            pair[1] < pair[0],
            "spread must shrink as p grows: {spreads:?}"
        );
    }
}

/// One isometric muscle (24 N·m per unit activation) against 30 N·m with a reserve R = 10 N·m
/// penalised by w·∫a²: steady state q = u, so min q² + w·a² subject to 24q + 10a = 30 gives
/// q = 720w/(576w + 100) unless that exceeds 1, where q = 1 and a = 0.6.
#[test]
fn reserve_actuator_takes_the_optimal_share() {
    for (weight, expected_q) in [(0.1, 72.0 / 157.6), (10.0, 1.0)] {
        let mut problem = isometric_problem(
            vec![isometric_muscle("alone", 600.0, 0.04)],
            moment_table(|_| 30.0),
            40,
            Scheme::Trapezoidal,
            Objective::Effort { exponent: 2.0 },
            Boundary::Periodic,
        );
        problem.reserve = Some(musco::ocp::problem::Reserve {
            optimal_moment: 10.0,
            weight,
        });
        let solution = solve(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved);
        let expected_reserve = 30.0 - 24.0 * expected_q;
        for j in 0..solution.times.len() {
            let q = solution.muscles[0].activation()[j];
            assert!((q - expected_q).abs() < 1e-6, "w = {weight}: q = {q}");
            assert!((solution.coordinates[0].actuated[j] - expected_reserve).abs() < 1e-5);
        }
        assert!(solution.max_moment_error < 1e-8);
    }
}
