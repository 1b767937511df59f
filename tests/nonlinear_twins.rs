//! musco's optimum of each bundled nonlinear problem against its independent CasADi + IPOPT
//! twin (`tests/data/*_casadi.py`, the same discrete problem, exact Hessian, MUMPS, tol 1e-12;
//! `tests/data/README.md`): the objective to 1e-6 relative and the excitations at every
//! collocation point. The twins' outputs are checked in; no Python runs here.
//!
//! Covered elsewhere, not repeated: `hanging-mass`, `hanging-mass-compliant` and
//! `elbow-point-to-point` (`tests/scp.rs`), the walking problems (`tests/opensim_walking_solve.rs`;
//! the De Groote ones are too slow for the suite).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use musco::ocp::{Solution, SolveStatus};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// A twin's output: its `# key = value` lines and its excitation columns by muscle name.
struct Twin {
    values: HashMap<String, String>,
    columns: HashMap<String, Vec<f64>>,
}

impl Twin {
    fn read(file: &str) -> Self {
        let text = std::fs::read_to_string(root().join("tests/data").join(file)).unwrap();
        let mut values = HashMap::new();
        let mut names: Vec<String> = Vec::new();
        let mut columns: HashMap<String, Vec<f64>> = HashMap::new();
        for line in text.lines() {
            if let Some(entry) = line.strip_prefix("# ") {
                if let Some((key, value)) = entry.split_once(" = ") {
                    values.insert(key.to_string(), value.to_string());
                }
            } else if names.is_empty() {
                names = line.split(',').map(str::to_string).collect();
            } else {
                for (name, v) in names.iter().zip(line.split(',')) {
                    columns
                        .entry(name.clone())
                        .or_default()
                        .push(v.parse().unwrap());
                }
            }
        }
        Self { values, columns }
    }

    fn number(&self, key: &str) -> f64 {
        self.values[key].parse().unwrap()
    }
}

/// Solves a bundled problem and compares it with its twin: status, objective to `relative`,
/// and each excitation's RMS difference over the points (Simpson-weighted, as the objective)
/// below `rms_tolerance`. Returns the solution.
fn check(problem: &str, twin_file: &str, relative: f64, rms_tolerance: f64) -> Solution {
    check_problem(load(problem), twin_file, relative, rms_tolerance)
}

/// A bundled problem.
fn load(problem: &str) -> musco::ocp::Problem {
    musco::ocp::problem::load(&root().join("problems").join(problem)).unwrap()
}

/// [`check`] for a problem as given.
fn check_problem(
    problem: musco::ocp::Problem,
    twin_file: &str,
    relative: f64,
    rms_tolerance: f64,
) -> Solution {
    let twin = Twin::read(twin_file);
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let ipopt = twin.number("objective");
    let difference = (solution.objective - ipopt) / ipopt;
    assert!(
        difference.abs() < relative,
        "{}: J = {:.15e}, IPOPT {ipopt:.15e}, relative difference {difference:.2e}",
        problem.name,
        solution.objective
    );
    let points = 2 * problem.intervals + 1;
    let weights: Vec<f64> = (0..points)
        .map(|j| match j {
            0 => 1.0,
            j if j == points - 1 => 1.0,
            j if j % 2 == 1 => 4.0,
            _ => 2.0,
        })
        .map(|w| w / (3.0 * (points - 1) as f64))
        .collect();
    for muscle in &problem.muscles {
        let reference = &twin.columns[&muscle.name];
        let ours = &solution
            .muscles
            .iter()
            .find(|m| m.name == muscle.name)
            .unwrap()
            .excitation;
        assert_eq!(ours.len(), reference.len());
        let rms = ours
            .iter()
            .zip(reference)
            .zip(&weights)
            .map(|((u, r), w)| w * (u - r).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            rms < rms_tolerance,
            "{}: excitation of {} differs from IPOPT's by {rms:.2e} RMS",
            problem.name,
            muscle.name
        );
    }
    solution
}

#[test]
fn elbow_de_groote_activation_matches_its_ipopt_twin() {
    // tests/data/elbow_de_groote_activation_casadi.py: 7e-10 relative when written.
    check(
        "elbow_de_groote_activation.toml",
        "elbow_de_groote_activation_casadi_hs50.csv",
        1e-6,
        1e-6, // RMS up to 3e-8 when written
    );
}

#[test]
fn elbow_winters_stark_asymmetric_matches_its_ipopt_twin() {
    // The twin finds the switch piece by piece (tests/data/README.md); the trust region, whose
    // sign constraints flip points as the twin's rounds do, reaches its optimum (2.6e-8
    // relative below it when written).
    let mut problem = load("elbow_winters_stark_asymmetric.toml");
    problem.solver.scp.method = musco::ocp::problem::NonlinearMethod::TrustRegion;
    check_problem(
        problem,
        "elbow_winters_stark_asymmetric_casadi_hs50.csv",
        1e-6,
        1e-4, // up to 2.6e-5: other pieces at a few points
    );
    // The interior point on held branches, each round's points taking the branch they end
    // on, settles on another pattern 9.2e-5 lower when written, where musco's checks pass
    // with every point's own dynamics.
    let solution = musco::ocp::solve(&load("elbow_winters_stark_asymmetric.toml")).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let ipopt = Twin::read("elbow_winters_stark_asymmetric_casadi_hs50.csv").number("objective");
    assert!(
        solution.objective < ipopt * (1.0 - 1e-5),
        "J = {} vs IPOPT {ipopt}",
        solution.objective
    );
    assert!(solution.kkt_residual.unwrap() <= 1e-9 && solution.max_defect <= 1e-9);
}

#[test]
fn hanging_mass_free_time_matches_its_ipopt_twin() {
    let twin = Twin::read("hanging_mass_free_time_casadi_hs50.csv");
    let solution = check(
        "hanging-mass-free-time.toml",
        "hanging_mass_free_time_casadi_hs50.csv",
        1e-6,
        1e-5, // 4e-7 (the two final times differ by 3e-7 s)
    );
    // IPOPT takes T as a variable; musco searches it (tolerance 1e-6 s; 3.2e-7 s apart when written).
    let t = twin.number("final_time_s");
    let ours = solution.final_time.value;
    assert!((ours - t).abs() < 2e-6, "T = {ours} s vs IPOPT {t} s");
}

#[test]
fn elbow_compliant_tendon_matches_its_ipopt_twin() {
    // Started with IPOPT's barrier of the same order (μ₀ = 1e-3) the interior-point method
    // reaches the twin's optimum, trajectory and all: the same discrete problem (the trust
    // region stopped at a worse local minimum 1.1e-2 above it).
    let mut problem = load("elbow_compliant_tendon.toml");
    problem.solver.scp.initial_barrier = 1e-3;
    check_problem(
        problem,
        "elbow_compliant_tendon_casadi_hs50.csv",
        1e-6,
        1e-4,
    );
    // From the default μ₀ = 1e-4 it keeps the guess closer and ends at another local minimum
    // of that problem, 0.9 % lower, where musco's checks (defects, KKT) pass.
    let solution = musco::ocp::solve(&load("elbow_compliant_tendon.toml")).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let ipopt = Twin::read("elbow_compliant_tendon_casadi_hs50.csv").number("objective");
    assert!(
        solution.objective < ipopt * (1.0 - 1e-3),
        "J = {} vs IPOPT {ipopt}",
        solution.objective
    );
    assert!(solution.kkt_residual.unwrap() <= 1e-9 && solution.max_defect <= 1e-9);
}

#[test]
fn elbow_point_to_point_winters_stark_matches_its_ipopt_twin() {
    // The interior point on held branches (its branch pattern comes back after four rounds:
    // two points at a kink), then four trust-region iterations from its iterate: 4.0e-8
    // relative below the twin when written.
    let solution = check(
        "elbow-point-to-point-winters-stark.toml",
        "elbow_point_to_point_winters_stark_casadi_hs50.csv",
        1e-6,
        1e-4,
    );
    let ipopt =
        Twin::read("elbow_point_to_point_winters_stark_casadi_hs50.csv").number("objective");
    assert!(
        solution.objective <= ipopt,
        "J = {} vs IPOPT {ipopt}",
        solution.objective
    );
    // The trust region starts from the rounds' iterate: a few subproblems (from the guess it
    // took 50).
    let subproblems =
        solution.scp_iterations().unwrap() - solution.interior_point_iterations().unwrap();
    assert!(
        (1..=10).contains(&subproblems),
        "{subproblems} trust-region subproblems"
    );
}
