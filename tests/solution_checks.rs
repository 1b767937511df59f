//! Issue 14, "no solved that isn't": musco's own checks of a solution at the problem's scale
//! (`Solution::failed_check`, `CHECK_TOLERANCE`), and the work budget a loader is given
//! (`Limits`). A bundled solution passes every check; the same solution with one quantity
//! pushed past its tolerance fails exactly that check and is no longer `solved`.

use std::path::Path;

use musco::limits::Limits;
use musco::ocp::problem::{load, load_with_limits, Problem};
use musco::ocp::solution::CHECK_TOLERANCE;
use musco::ocp::{Solution, SolveStatus};

fn bundled(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name)
}

fn solved(name: &str) -> (Problem, Solution) {
    let problem = load(&bundled(name)).unwrap();
    let solution = musco::solve(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved, "{name}");
    assert_eq!(solution.failed_check(&problem), None, "{name}");
    (problem, solution)
}

#[test]
fn the_moment_scale_is_the_required_moment_plus_every_muscles_capacity() {
    let (problem, solution) = solved("elbow_effort.toml");
    // Independently: max |M| plus Σ F_max·max|r| over the muscles (no reserve here).
    let mut expected = solution.coordinates[0]
        .required
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    for (muscle, spec) in solution.muscles.iter().zip(&problem.muscles) {
        let arm = muscle.moment_arms[0]
            .1
            .iter()
            .fold(0.0_f64, |m, r| m.max(r.abs()));
        expected += spec.model.max_isometric_force * arm;
    }
    let scale = solution.moment_scale(&problem);
    assert!(
        (scale - expected).abs() <= 1e-12 * expected,
        "{scale} vs {expected}"
    );
    assert!(scale > 10.0, "{scale}");
}

#[test]
fn each_check_fails_just_beyond_its_tolerance() {
    let (problem, solution) = solved("elbow_effort.toml");
    let scale = solution.moment_scale(&problem);
    let fails = |change: &dyn Fn(&mut Solution), needle: &str, status: SolveStatus| {
        let mut bad = solution.clone();
        change(&mut bad);
        let failed = bad.failed_check(&problem).expect(needle);
        assert!(failed.contains(needle), "{needle}: {failed}");
        bad.apply_checks(&problem);
        assert_eq!(bad.status, status, "{failed}");
        assert!(
            bad.warnings.iter().any(|w| w.contains(needle)),
            "{:?}",
            bad.warnings
        );
    };
    let inaccurate = SolveStatus::SolvedInaccurate;
    fails(
        &|s| s.max_defect = 2.0 * CHECK_TOLERANCE,
        "collocation defect",
        inaccurate,
    );
    fails(
        &|s| s.max_moment_error = 2.0 * CHECK_TOLERANCE * scale,
        "moment-balance error",
        inaccurate,
    );
    fails(
        &|s| s.max_bound_violation = 2.0 * CHECK_TOLERANCE,
        "bound",
        inaccurate,
    );
    fails(
        &|s| s.muscles[2].force[5] = f64::NAN,
        "the force of muscle `brachialis` at t = ",
        SolveStatus::NumericalError,
    );
    // Just inside every tolerance: still solved.
    let mut fine = solution.clone();
    fine.max_defect = 0.5 * CHECK_TOLERANCE;
    fine.max_moment_error = 0.5 * CHECK_TOLERANCE * scale;
    fine.apply_checks(&problem);
    assert_eq!(fine.status, SolveStatus::Solved);
}

#[test]
fn a_nonlinear_solution_is_checked_by_its_kkt_residual_and_state_scale() {
    let (problem, solution) = solved("hanging-mass.toml");
    let mut bad = solution.clone();
    bad.kkt_residual = Some(2.0 * CHECK_TOLERANCE);
    let failed = bad.failed_check(&problem).unwrap();
    assert!(failed.contains("KKT"), "{failed}");
    // The defect tolerance scales with the largest state (here activations ≤ 1 and the
    // position ≈ 0.15 m: the scale is 1).
    let mut bad = solution;
    bad.max_defect = 1.5 * CHECK_TOLERANCE;
    assert!(bad.failed_check(&problem).is_some());
}

#[test]
fn a_raised_budget_admits_a_larger_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("hanging-mass.toml"))
        .unwrap()
        .replace("intervals = 50", "intervals = 200000");
    let path = dir.path().join("large.toml");
    std::fs::write(&path, text).unwrap();
    let refused = load(&path).unwrap_err().to_string();
    assert!(refused.contains("--max-work"), "{refused}");
    let limits = Limits::scaled(10.0).unwrap();
    assert_eq!(limits.mesh_intervals, 10 * Limits::default().mesh_intervals);
    let problem = load_with_limits(&path, &[], limits).unwrap();
    assert_eq!(problem.intervals, 200_000);
    assert!(Limits::scaled(0.5).is_err());
    assert!(Limits::scaled(f64::NAN).is_err());
}
