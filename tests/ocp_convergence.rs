//! Convergence order on a linear-quadratic problem with an analytic optimum.
//!
//! Two agonists held isometric (so each force is `F_max·q`, moments `c_i·q_i` with constant
//! `c_i = r_i·F_max,i`), first-order activation `τq' + q = u`, periodic, required moment
//! M(t) smooth and periodic, objective ∫ Σ w_i u_i². In Fourier components every frequency
//! has the same factor |1 + iωτ|², so the optimum is the static allocation at every instant:
//! `q_i = (c_i/w_i)·M/S` with `S = Σ c_j²/w_j`, and `J* = ∫ (τM' + M)² dt / S`.
mod ocp_support;

use musco::ocp::{solve, Boundary, Objective, Scheme, SolveStatus};
use ocp_support::*;

fn exact_objective(c: [f64; 2], w: [f64; 2]) -> f64 {
    let s: f64 = c[0] * c[0] / w[0] + c[1] * c[1] / w[1];
    // Composite Simpson on a fine grid: error ~1e-14.
    let n = 20_000;
    let f = |t: f64| (TAU * smooth_moment_rate(t) + smooth_moment(t)).powi(2);
    let h = 1.0 / n as f64;
    let sum: f64 = (0..=n)
        .map(|k| {
            let weight = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            weight * f(k as f64 * h)
        })
        .sum();
    sum * h / 3.0 / s
}

fn objective_errors(scheme: Scheme, meshes: &[usize]) -> Vec<f64> {
    let (c, w) = ([0.04 * 600.0, 0.02 * 900.0], [1.0, 2.0]);
    let exact = exact_objective(c, w);
    meshes
        .iter()
        .map(|&n| {
            let mut a = isometric_muscle("a", 600.0, 0.04);
            let mut b = isometric_muscle("b", 900.0, 0.02);
            a.weight = w[0];
            b.weight = w[1];
            let problem = isometric_problem(
                vec![a, b],
                moment_table(smooth_moment),
                n,
                scheme,
                Objective::Effort { exponent: 2.0 },
                Boundary::Periodic,
            );
            let solution = solve(&problem).unwrap();
            assert_eq!(solution.status, SolveStatus::Solved);
            // The activations are the static allocation at every point, exactly.
            let s = c[0] * c[0] / w[0] + c[1] * c[1] / w[1];
            for (j, &t) in solution.times.iter().enumerate() {
                let q = c[0] / w[0] * smooth_moment(t) / s;
                assert!((solution.muscles[0].activation()[j] - q).abs() < 1e-7);
            }
            (solution.objective - exact).abs()
        })
        .collect()
}

fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

#[test]
fn trapezoidal_objective_converges_at_second_order() {
    let errors = objective_errors(Scheme::Trapezoidal, &[20, 40, 80, 160]);
    let orders = observed_orders(&errors);
    eprintln!("errors {errors:?}, observed orders {orders:?}");
    for order in &orders {
        assert!(
            (1.9..2.1).contains(order),
            "orders {orders:?}, errors {errors:?}"
        );
    }
}

#[test]
fn hermite_simpson_objective_converges_at_fourth_order() {
    let errors = objective_errors(Scheme::HermiteSimpson, &[10, 20, 40, 80]);
    let orders = observed_orders(&errors);
    eprintln!("errors {errors:?}, observed orders {orders:?}");
    for order in &orders {
        assert!(
            (3.7..4.3).contains(order),
            "orders {orders:?}, errors {errors:?}"
        );
    }
}
