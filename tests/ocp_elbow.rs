//! The bundled elbow problem: optimality and self-check residuals, no zig-zag under mesh
//! refinement, convergence of the objective at the scheme's order, bit-identical repeats.
mod ocp_support;

use musco::ocp::{self, report, Scheme, Solution, SolveStatus};
use ocp_support::problems_dir;

fn solve_bundled(file: &str, intervals: usize, scheme: Scheme) -> Solution {
    solve_with_tolerance(file, intervals, scheme, 1e-9)
}

fn solve_with_tolerance(file: &str, intervals: usize, scheme: Scheme, tolerance: f64) -> Solution {
    let mut problem = ocp::load(&problems_dir().join(file)).unwrap();
    problem.intervals = intervals;
    problem.scheme = scheme;
    problem.solver.tolerance = tolerance;
    let solution = ocp::solve(&problem).unwrap();
    assert_eq!(
        solution.status,
        SolveStatus::Solved,
        "{file} N = {intervals}"
    );
    solution
}

/// Fraction of consecutive excitation differences that flip sign, over active muscles
/// (differences below 1e-8 — an inactive muscle's interior-point noise — do not count).
fn flip_fraction(solution: &Solution) -> f64 {
    let (mut flips, mut pairs) = (0usize, 0usize);
    for muscle in &solution.muscles {
        let differences: Vec<f64> = muscle
            .excitation
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| d.abs() > 1e-8)
            .collect();
        for pair in differences.windows(2) {
            pairs += 1;
            if pair[0] * pair[1] < 0.0 {
                flips += 1;
            }
        }
    }
    flips as f64 / pairs.max(1) as f64
}

/// max |u_{k+1} − 2u_k + u_{k−1}| over muscles.
fn max_second_difference(solution: &Solution) -> f64 {
    solution
        .muscles
        .iter()
        .flat_map(|m| {
            m.excitation
                .windows(3)
                .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn residuals_and_self_check_are_below_1e_8() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let solution = solve_bundled("elbow_effort.toml", 100, scheme);
        assert!(
            solution.primal_residual <= 1e-8,
            "{}",
            solution.primal_residual
        );
        assert!(solution.dual_residual <= 1e-8, "{}", solution.dual_residual);
        assert!(solution.max_defect <= 1e-8, "{}", solution.max_defect);
        assert!(
            solution.max_moment_error <= 1e-8,
            "{}",
            solution.max_moment_error
        );
        assert!(solution.max_bound_violation <= 1e-8);
        let relative = (solution.objective - solution.solver_objective).abs() / solution.objective;
        assert!(
            relative < 1e-8,
            "objective {} vs solver {}",
            solution.objective,
            solution.solver_objective
        );
    }
}

fn refinement(scheme: Scheme, meshes: &[usize], order: f64) {
    // A tight tolerance keeps the solver's error below the fourth-order objective changes.
    let solutions: Vec<Solution> = meshes
        .iter()
        .map(|&n| solve_with_tolerance("elbow_effort.toml", n, scheme, 1e-12))
        .collect();
    let flips: Vec<f64> = solutions.iter().map(flip_fraction).collect();
    let curvature: Vec<f64> = solutions.iter().map(max_second_difference).collect();
    let objectives: Vec<f64> = solutions.iter().map(|s| s.objective).collect();
    let changes: Vec<f64> = objectives.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    eprintln!("{scheme:?} N = {meshes:?}: flips {flips:?}, max |Δ²u| {curvature:?}, objective changes {changes:?}");
    for f in &flips {
        assert!(*f < 0.10, "sign flips {flips:?}");
    }
    for pair in curvature.windows(2) {
        assert!(pair[1] < pair[0], "max |Δ²u| must shrink: {curvature:?}");
    }
    // Successive changes shrink by about 2^order.
    for pair in changes.windows(2) {
        let observed = (pair[0] / pair[1]).log2();
        assert!(
            (order - 0.5..order + 0.7).contains(&observed),
            "objective changes {changes:?}: observed order {observed}"
        );
    }
}

#[test]
fn trapezoidal_has_no_zig_zag_and_converges_at_second_order() {
    refinement(Scheme::Trapezoidal, &[50, 100, 200, 400, 800], 2.0);
}

#[test]
fn hermite_simpson_has_no_zig_zag_and_converges_at_fourth_order() {
    refinement(Scheme::HermiteSimpson, &[25, 50, 100, 200], 4.0);
}

#[test]
fn repeated_runs_are_bit_identical() {
    let first = solve_bundled("elbow_effort.toml", 100, Scheme::Trapezoidal);
    let second = solve_bundled("elbow_effort.toml", 100, Scheme::Trapezoidal);
    assert_eq!(report::csv_text(&first), report::csv_text(&second));
    let name = "x";
    assert_eq!(
        report::sto_table(&first).to_text(name),
        report::sto_table(&second).to_text(name)
    );
    assert_eq!(first.objective.to_bits(), second.objective.to_bits());
}

#[test]
fn every_bundled_problem_solves_and_checks() {
    let mut count = 0;
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        // The convex muscle-redundancy problems (the other files are simulation, cross-bridge
        // and predictive problems).
        let convex = stem.starts_with("elbow_");
        if path.extension().map(|e| e != "toml").unwrap_or(true)
            || !convex
            || stem.contains("infeasible")
        {
            continue;
        }
        let problem = ocp::load(&path).unwrap();
        let solution = ocp::solve(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved, "{stem}");
        assert!(
            solution.max_defect < 1e-8,
            "{stem}: defect {}",
            solution.max_defect
        );
        assert!(
            solution.max_moment_error < 1e-6,
            "{stem}: moment {}",
            solution.max_moment_error
        );
        count += 1;
    }
    assert!(count >= 1);
}

/// The Python peer's situation: the chapter's kinked curves (Hill with eccentric slope
/// factor 2, exponential passive element). One excitation per interval still does not
/// zig-zag; Hermite–Simpson warns about the kinks.
#[test]
fn kinked_curves_do_not_zig_zag_with_trapezoidal_and_warn_with_hermite_simpson() {
    let kinked = |scheme: Scheme, intervals: usize| {
        let mut problem = ocp::load(&problems_dir().join("elbow_effort.toml")).unwrap();
        for muscle in &mut problem.muscles {
            muscle.model.force_length = Default::default();
            muscle.model.force_velocity = Default::default();
            muscle.model.passive = Default::default();
        }
        problem.intervals = intervals;
        problem.scheme = scheme;
        let solution = ocp::solve(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved);
        solution
    };
    for n in [50, 100, 200, 400, 800] {
        let solution = kinked(Scheme::Trapezoidal, n);
        let flips = flip_fraction(&solution);
        assert!(flips < 0.10, "N = {n}: {flips}");
        assert!(solution.warnings.is_empty());
    }
    let solution = kinked(Scheme::HermiteSimpson, 50);
    assert!(
        solution
            .warnings
            .iter()
            .any(|w| w.contains("kink at v = 0")),
        "{:?}",
        solution.warnings
    );
    let smooth = solve_bundled("elbow_effort.toml", 50, Scheme::HermiteSimpson);
    assert!(smooth.warnings.is_empty(), "{:?}", smooth.warnings);
}

#[test]
fn winters_stark_meets_the_self_check_under_both_schemes() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let solution = solve_bundled("elbow_winters_stark.toml", 100, scheme);
        assert_eq!(solution.muscles[0].states.len(), 2);
        assert!(
            solution.max_defect <= 1e-9,
            "{scheme:?}: {}",
            solution.max_defect
        );
        assert!(
            solution.max_moment_error <= 1e-8,
            "{scheme:?}: {}",
            solution.max_moment_error
        );
        assert!(solution.max_bound_violation <= 1e-9);
    }
}
