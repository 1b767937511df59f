//! Sequential convex programming: convex problems in one subproblem, the hanging-mass problem
//! against OpenSim Moco, Jacobians against finite differences.

use musco::error::Result;
use musco::muscle::{
    ActivationDynamics, ActiveForceLengthCurve, DeGrooteActivation, DeGrooteForceLength,
    DeGrooteForceVelocity, DeGrootePassive, ForceVelocityCurve, HillTypeMuscle, MusclePath,
    PassiveForceLengthCurve,
};
use musco::ocp::backend::scp::{solve, ScpSettings};
use musco::ocp::model::predictive::PredictiveModel;
use musco::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use musco::ocp::problem::equilibrium::static_equilibrium;
use musco::ocp::problem::Muscle;
use musco::ocp::problem::NonlinearMethod;
use musco::ocp::problem::{Bounds, Skeleton};
use musco::ocp::transcription::collocation::Transcription;
use musco::ocp::Scheme;
use musco::ocp::SolveStatus;

/// ẍ = u from rest at 0 to rest at 1 in 1 s, minimising ∫u²: u = 6 − 12t, J = 12.
struct DoubleIntegrator;

impl ContinuousModel for DoubleIntegrator {
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u".into()]
    }
    fn path_count(&self) -> usize {
        0
    }
    fn state_info(&self) -> Vec<VariableInfo> {
        let fixed = |a: f64, b: f64| VariableInfo {
            lower: -10.0,
            upper: 10.0,
            initial: Some(a),
            final_value: Some(b),
        };
        vec![fixed(0.0, 1.0), fixed(0.0, 0.0)]
    }
    fn control_info(&self) -> Vec<VariableInfo> {
        vec![VariableInfo::bounded(-100.0, 100.0)]
    }
    fn control_weights(&self) -> Vec<f64> {
        vec![1.0]
    }
    fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
        vec![
            JacobianEntry { row: 0, column: 1 },
            JacobianEntry { row: 1, column: 2 },
        ]
    }
    fn evaluate(&self, _t: f64, x: &[f64], u: &[f64], out: &mut PointEvaluation) -> Result<()> {
        out.dynamics[0] = x[1];
        out.dynamics[1] = u[0];
        out.jacobian.copy_from_slice(&[1.0, 1.0]);
        Ok(())
    }
}

#[test]
fn convex_problem_is_solved_in_one_subproblem() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let model = DoubleIntegrator;
        let t = Transcription::new(&model, scheme, 20, 1.0).unwrap();
        // The trust region's first subproblem is the convex program itself.
        let settings = ScpSettings {
            initial_trust_radius: 10.0,
            method: NonlinearMethod::TrustRegion,
            ..ScpSettings::default()
        };
        let result = solve(&t, t.initial_guess(false), &settings).unwrap();
        assert_eq!(result.status, SolveStatus::Solved, "{scheme:?}");
        assert_eq!(result.history.len(), 1, "{scheme:?}: {:?}", result.history);
        // Both schemes integrate the cubic x(t) exactly; the effort is exact for HS.
        let expected = 12.0;
        let tolerance = if scheme == Scheme::HermiteSimpson {
            1e-8
        } else {
            0.2
        };
        assert!(
            (result.objective - expected).abs() < tolerance,
            "{scheme:?}: J = {}",
            result.objective
        );
    }
}

fn hanging_mass_muscle() -> HillTypeMuscle {
    HillTypeMuscle {
        pennation_angle_at_optimal: 0.0,
        max_contraction_velocity: 10.0,
        fiber_damping: 0.01,
        force_length: ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength::default()),
        force_velocity: ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity::default()),
        passive: PassiveForceLengthCurve::DeGroote2016(DeGrootePassive::default()),
        ..HillTypeMuscle::new(30.0, 0.10, 0.05)
    }
}

/// Starts `muscle` at the static equilibrium that holds `skeleton` at rest at its start.
fn start_at_rest(skeleton: &Skeleton, muscle: &mut Muscle) {
    let start = static_equilibrium(skeleton, muscle, "test").unwrap();
    muscle.initial_activation = Some(start.activation);
    if muscle.model.tendon == musco::muscle::TendonCompliance::Elastic {
        muscle.initial_tendon_force = Some(start.normalized_tendon_force);
    }
}

#[test]
fn the_rigid_hanging_mass_starts_at_opensims_equilibrium_activation() {
    // The activation the earlier files typed: solved from OpenSim's own curves for
    // F_max·q·f_L(l̃_M) + F_max·f_P(l̃_M) = m·g at x = 0.15 m.
    let start = static_equilibrium(&hanging_mass().skeleton, &hanging_mass().muscles[0], "test");
    assert!((start.unwrap().activation - 0.14527117617992852).abs() < 1e-15);
}

fn hanging_mass() -> PredictiveModel {
    let skeleton = Skeleton::Slider {
        mass: 0.5,
        gravity: 9.81,
        position: Bounds {
            lower: 0.10,
            upper: 0.20,
            initial: Some(0.15),
            final_value: Some(0.13),
        },
        velocity: Bounds {
            lower: -1.0,
            upper: 1.0,
            initial: Some(0.0),
            final_value: Some(0.0),
        },
    };
    let mut muscle = Muscle::first_order(
        "muscle",
        hanging_mass_muscle(),
        MusclePath::Linear {
            offset: 0.0,
            direction: 1.0,
        },
        0.015,
    );
    muscle.activation = ActivationDynamics::DeGroote2016(DeGrooteActivation::default());
    muscle.stage_time_constants = Vec::new();
    muscle.state_names = vec!["activation".into()];
    start_at_rest(&skeleton, &mut muscle);
    PredictiveModel::new(skeleton, vec![muscle]).unwrap()
}

#[test]
fn hanging_mass_matches_moco() {
    let model = hanging_mass();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
    let settings = ScpSettings {
        verbose: true,
        ..ScpSettings::default()
    };
    let result = solve(&t, t.initial_guess(false), &settings).unwrap();
    eprintln!(
        "status {:?} J {} iterations {}",
        result.status,
        result.objective,
        result.history.len()
    );
    assert_eq!(result.status, SolveStatus::Solved);
    // OpenSim Moco 4.6, IPOPT tolerance 1e-9: J = 0.0161243963.
    assert!(
        (result.objective - 0.0161243963).abs() < 1e-6 * 0.0161243963,
        "J = {}",
        result.objective
    );
}

fn compliant_hanging_mass() -> PredictiveModel {
    let mut model = hanging_mass();
    let muscle = &mut model.muscles[0];
    muscle.model.tendon = musco::muscle::TendonCompliance::Elastic;
    muscle.model.tendon_curve =
        musco::muscle::TendonForceLengthCurve::DeGroote2016(musco::muscle::DeGrooteTendon {
            strain_at_one_norm_force: 0.10,
        });
    start_at_rest(&model.skeleton, muscle);
    PredictiveModel::new(model.skeleton, model.muscles).unwrap()
}

#[test]
fn compliant_hanging_mass_converges() {
    let model = compliant_hanging_mass();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
    let settings = ScpSettings {
        verbose: true,
        ..ScpSettings::default()
    };
    let result = solve(&t, t.initial_guess(false), &settings).unwrap();
    eprintln!(
        "status {:?} J {} iterations {}",
        result.status,
        result.objective,
        result.history.len()
    );
    assert_eq!(result.status, SolveStatus::Solved);
}

/// Central-difference check of a model's Jacobian at (x, u).
fn check_jacobian(model: &dyn ContinuousModel, x: &[f64], u: &[f64]) {
    let pattern = model.jacobian_pattern();
    let mut at = PointEvaluation::for_model(model);
    model.evaluate(0.1, x, u, &mut at).unwrap();
    let nx = x.len();
    let mut dense = vec![vec![0.0; nx + u.len()]; nx + model.path_count()];
    for (entry, value) in pattern.iter().zip(&at.jacobian) {
        dense[entry.row][entry.column] += value;
    }
    let values = |w: &[f64]| {
        let mut e = PointEvaluation::for_model(model);
        model.evaluate(0.1, &w[..nx], &w[nx..], &mut e).unwrap();
        e.dynamics.into_iter().chain(e.path).collect::<Vec<f64>>()
    };
    let w: Vec<f64> = x.iter().chain(u).copied().collect();
    for column in 0..w.len() {
        let h = 1e-6 * w[column].abs().max(1e-2);
        let (mut plus, mut minus) = (w.clone(), w.clone());
        plus[column] += h;
        minus[column] -= h;
        let (fp, fm) = (values(&plus), values(&minus));
        for row in 0..fp.len() {
            let fd = (fp[row] - fm[row]) / (2.0 * h);
            let exact = dense[row][column];
            let scale = exact.abs().max(fd.abs()).max(1e-3);
            assert!(
                (fd - exact).abs() <= 1e-6 * scale,
                "∂f{row}/∂w{column}: exact {exact}, FD {fd}"
            );
        }
    }
}

#[test]
fn predictive_model_jacobians_match_finite_differences() {
    check_jacobian(&hanging_mass(), &[0.152, -0.3, 0.4], &[0.7]);
    check_jacobian(
        &compliant_hanging_mass(),
        &[0.152, -0.3, 0.4, 0.3],
        &[0.7, 2.0],
    );
    // A hinge with two muscles on constant moment arms, Winters–Stark activation off its
    // switch, one elastic tendon.
    let mut flexor = hanging_mass().muscles.remove(0);
    flexor.name = "flexor".into();
    flexor.path = Some(MusclePath::ConstantMomentArm {
        moment_arm: 0.03,
        length_at_reference: 0.16,
        reference_angle: 0.5,
    });
    flexor.activation = ActivationDynamics::WintersStark(musco::muscle::WintersStark::default());
    let mut extensor = compliant_hanging_mass().muscles.remove(0);
    extensor.name = "extensor".into();
    extensor.path = Some(MusclePath::ConstantMomentArm {
        moment_arm: -0.025,
        length_at_reference: 0.155,
        reference_angle: 0.5,
    });
    let hinge = Skeleton::Hinge {
        inertia: 0.1,
        gravity_moment: 2.0,
        damping: 0.05,
        angle: Bounds {
            lower: -1.0,
            upper: 2.5,
            initial: None,
            final_value: None,
        },
        angular_velocity: Bounds {
            lower: -10.0,
            upper: 10.0,
            initial: None,
            final_value: None,
        },
    };
    let model = PredictiveModel::new(hinge, vec![flexor, extensor]).unwrap();
    // States: θ, θ̇, N_a, ψ (flexor), a, f̃_T (extensor); controls: e_flexor, e_extensor, ḟ_T.
    check_jacobian(&model, &[0.7, 1.5, 0.6, 0.3, 0.35, 0.25], &[0.8, 0.2, -1.5]);
    check_jacobian(&model, &[0.7, 1.5, 0.2, 0.3, 0.35, 0.25], &[0.8, 0.2, -1.5]);
}

#[test]
fn accepted_steps_decrease_the_merit_and_iterations_stay_bounded() {
    for model in [hanging_mass(), compliant_hanging_mass()] {
        let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
        let settings = ScpSettings {
            method: NonlinearMethod::TrustRegion,
            ..ScpSettings::default()
        };
        let result = solve(&t, t.initial_guess(false), &settings).unwrap();
        assert_eq!(result.status, SolveStatus::Solved);
        // Subproblems until the violation and stationarity are below 1e-3, then Newton steps
        // on the KKT system with the exact Hessian: 5 and 8 iterations here.
        assert!(
            result.history.len() <= 10,
            "{} iterations",
            result.history.len()
        );
        let accepted: Vec<f64> = result
            .history
            .iter()
            .filter(|h| h.accepted)
            .map(|h| h.merit)
            .collect();
        for pair in accepted.windows(2) {
            // Equal to rounding once converged.
            assert!(pair[1] <= pair[0] * (1.0 + 1e-9), "merit rose: {pair:?}");
        }
        assert!(result.infeasibility <= 1e-8 && result.kkt_residual <= 1e-8);
        // The quadratic end game overshoots the 1e-8 tolerance by orders of magnitude
        // (2.5e-13 and 4.2e-11 here); linear convergence would stop just below it.
        assert!(result.kkt_residual <= 1e-10, "{:e}", result.kkt_residual);
    }
}

#[test]
fn mesh_refinement_shows_the_schemes_orders() {
    // Richardson estimate of the observed order of the optimal objective:
    // p = log2((J_N − J_2N)/(J_2N − J_4N)).
    let model = hanging_mass();
    for (scheme, band) in [
        (Scheme::Trapezoidal, 1.6..2.4),
        (Scheme::HermiteSimpson, 3.3..4.7),
    ] {
        let objective = |n: usize| {
            let t = Transcription::new(&model, scheme, n, 0.5).unwrap();
            let result = solve(&t, t.initial_guess(false), &ScpSettings::default()).unwrap();
            assert_eq!(result.status, SolveStatus::Solved, "{scheme:?} N = {n}");
            result.objective
        };
        let (j1, j2, j3) = (objective(40), objective(80), objective(160));
        let order = ((j1 - j2) / (j2 - j3)).log2();
        eprintln!("{scheme:?}: J = {j1}, {j2}, {j3}; order {order}");
        assert!(band.contains(&order), "{scheme:?}: observed order {order}");
    }
}

#[test]
fn bundled_problem_files_solve() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let rigid = musco::ocp::problem::load(&dir.join("hanging-mass.toml")).unwrap();
    let solution = musco::ocp::study::predictive::solve_skeleton(&rigid).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    assert!((solution.objective - 0.0161243963).abs() < 1e-6 * 0.0161243963);
    // The file and the hand-built model are the same problem.
    let model = hanging_mass();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
    let direct = solve(&t, t.initial_guess(false), &ScpSettings::default()).unwrap();
    assert_eq!(direct.objective, solution.solver_objective);
    let compliant = musco::ocp::problem::load(&dir.join("hanging-mass-compliant.toml")).unwrap();
    let solution = musco::ocp::study::predictive::solve_skeleton(&compliant).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
}

/// The excitation at the collocation points of an IPOPT reference file under `tests/data/`,
/// and the `# key = value` numbers of its comment lines.
fn ipopt_reference(file: &str) -> (Vec<f64>, std::collections::HashMap<String, f64>) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(dir.join("tests/data").join(file)).unwrap();
    let values = text
        .lines()
        .filter_map(|l| l.strip_prefix("# ")?.split_once(" = "))
        .filter_map(|(k, v)| Some((k.to_string(), v.parse().ok()?)))
        .collect();
    let excitation = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("time"))
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    (excitation, values)
}

/// Solves a bundled predictive problem (HS50 over 0.5 s) and returns the solution and the
/// integrated RMS difference of its excitation from `reference`, with the mesh's Simpson weights.
fn solve_against(problem_file: &str, reference: &[f64]) -> (musco::ocp::Solution, f64) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let problem = musco::ocp::problem::load(&dir.join("problems").join(problem_file)).unwrap();
    let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let excitation = &solution.muscles[0].excitation;
    assert_eq!(excitation.len(), reference.len());
    let model = musco::ocp::study::predictive::model(&problem).unwrap();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
    let squared: f64 = excitation
        .iter()
        .zip(reference)
        .zip(&t.quadrature_weights())
        .map(|((u, r), w)| w * (u - r).powi(2))
        .sum();
    let rms = (squared / 0.5).sqrt();
    (solution, rms)
}

#[test]
fn hanging_mass_trajectory_matches_an_independent_ipopt_solution() {
    let (reference, _) = ipopt_reference("hanging_mass_casadi_hs50.csv");
    let (solution, rms) = solve_against("hanging-mass.toml", &reference);
    assert!(rms < 1e-4, "integrated RMS difference {rms:e}");
    // IPOPT's optimum of the same transcription.
    assert!((solution.objective - 0.016124396254765243).abs() < 1e-7 * 0.016124396254765243);
}

#[test]
fn compliant_hanging_mass_starts_at_its_equilibrium_and_matches_ipopt() {
    let (reference, values) = ipopt_reference("hanging_mass_compliant_casadi_hs50.csv");
    let (solution, rms) = solve_against("hanging-mass-compliant.toml", &reference);
    assert!(rms < 1e-4, "integrated RMS difference {rms:e}");
    let j = values["J"];
    assert!(
        (solution.objective - j).abs() < 1e-7 * j,
        "J {} vs {j}",
        solution.objective
    );
    // The start the script computed on its own: f̃_T = m·g/F_max, the activation from the
    // isometric fibre balance at the stretched tendon's fibre length.
    let muscle = &solution.muscles[0];
    assert!((muscle.normalized_tendon_force[0] - 0.5 * 9.81 / 30.0).abs() < 1e-14);
    let a0 = values["initial_activation"];
    let activation = muscle.states.last().unwrap()[0];
    assert!((activation - a0).abs() < 1e-12, "a(0) {activation} vs {a0}");
}

#[test]
fn elbow_point_to_point_converges() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut problem = musco::ocp::problem::load(&dir.join("elbow-point-to-point.toml")).unwrap();
    // Both methods reach the same optimum: the trust region in at most 15 subproblems, the
    // interior-point method in at most 60 (cheaper) Newton steps.
    let mut objectives = Vec::new();
    for (method, largest) in [
        (NonlinearMethod::TrustRegion, 15),
        (NonlinearMethod::InteriorPoint, 60),
    ] {
        problem.solver.scp.method = method;
        let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved);
        assert!(
            solution.history.len() <= largest,
            "{method:?}: {} iterations",
            solution.history.len()
        );
        objectives.push(solution.objective);
    }
    let relative = (objectives[0] - objectives[1]).abs() / objectives[1];
    assert!(relative < 1e-7, "{objectives:?}");
    let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
    // The motion reaches its end points at rest.
    let (angle, speed) = (
        &solution.coordinates[0].value,
        &solution.coordinates[0].speed,
    );
    let (first, last) = (angle[0], angle[angle.len() - 1]);
    assert!(
        (first - 0.3).abs() < 1e-12
            && (last - 1.5).abs() < 1e-12
            && speed[speed.len() - 1].abs() < 1e-12
    );
    // Flexion against gravity: the flexors work harder than the triceps on average.
    let mean = |c: usize| {
        let u = &solution.muscles[c].excitation;
        u.iter().sum::<f64>() / u.len() as f64
    };
    assert!(mean(0) > mean(2) && mean(1) > mean(2));
}

#[test]
fn asymmetric_winters_stark_solution_satisfies_the_exact_switching_dynamics() {
    // The hanging mass driven through Winters–Stark activation with τa = 10 ms ≠ τd = 50 ms
    // (eq. 3.6): the switch is treated exactly (each point held on its branch by a sign
    // constraint, branches flipped by their multipliers), so the solution must satisfy the
    // non-smoothed dynamics at every collocation point.
    let mut model = hanging_mass();
    let ws = musco::muscle::WintersStark::default();
    model.muscles[0].activation = ActivationDynamics::WintersStark(ws);
    let model = PredictiveModel::new(model.skeleton, model.muscles).unwrap();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.5).unwrap();
    let result = solve(&t, t.initial_guess(false), &ScpSettings::default()).unwrap();
    assert_eq!(result.status, SolveStatus::Solved);
    assert!(
        result.history.len() <= 120,
        "{} iterations",
        result.history.len()
    );
    // Recompute the calcium defects of eq. 3.6 independently, with the branch chosen from the
    // states at each point (τa while N_a > ψ, τd otherwise).
    let width = t.point_width();
    let (n_a, psi) = (2, 3);
    let calcium_rate = |j: usize| {
        let (na, p) = (result.z[j * width + n_a], result.z[j * width + psi]);
        (na - p) / ws.calcium_time_constant(na, p)
    };
    let h = 0.5 / 50.0;
    let mut worst: f64 = 0.0;
    let (mut activating, mut deactivating) = (0, 0);
    for k in 0..50 {
        let (a, m, b) = (2 * k, 2 * k + 1, 2 * k + 2);
        let x = |j: usize| result.z[j * width + psi];
        let simpson =
            x(b) - x(a) - h / 6.0 * (calcium_rate(a) + 4.0 * calcium_rate(m) + calcium_rate(b));
        let midpoint = x(m) - 0.5 * (x(a) + x(b)) - h / 8.0 * (calcium_rate(a) - calcium_rate(b));
        worst = worst.max(simpson.abs()).max(midpoint.abs());
        for j in [a, m] {
            if result.z[j * width + n_a] > result.z[j * width + psi] {
                activating += 1
            } else {
                deactivating += 1
            }
        }
    }
    assert!(worst < 1e-6, "largest calcium defect {worst:e}");
    assert!(
        activating > 5 && deactivating > 5,
        "both branches: {activating} / {deactivating}"
    );
}

#[test]
fn forward_simulation_guess_follows_the_dynamics_and_leads_to_the_same_optimum() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    for (name, reference) in [
        ("hanging-mass.toml", 0.016124396254765243),
        ("elbow-point-to-point.toml", 4.5850327974e-4),
    ] {
        let mut problem = musco::ocp::problem::load(&dir.join(name)).unwrap();
        let model = musco::ocp::study::predictive::model(&problem).unwrap();
        let t = Transcription::new(
            &model,
            Scheme::HermiteSimpson,
            problem.intervals,
            problem.final_time,
        )
        .unwrap();
        let guess = musco::ocp::backend::scp::guess::forward_simulation(&t).unwrap();
        // RK4 with 4 steps per point spacing: the guess satisfies the Hermite–Simpson defects
        // to their truncation error, far better than the bounds-midpoint guess does.
        let defect = |z: &[f64]| {
            let mut points: Vec<PointEvaluation> = (0..t.point_count())
                .map(|_| PointEvaluation::for_model(&model))
                .collect();
            t.evaluate_points(z, None, &mut points).unwrap();
            let mut c = musco::ocp::transcription::collocation::ConstraintValues {
                values: vec![0.0; t.constraint_count()],
                jacobian: vec![0.0; t.jacobian_pattern().len()],
            };
            t.constraints(z, &points, &mut c);
            c.values.iter().fold(0.0f64, |a, v| a.max(v.abs()))
        };
        let (simulated, midpoint) = (defect(&guess), defect(&t.initial_guess(false)));
        assert!(
            simulated < 1e-5 * midpoint,
            "{name}: defects {simulated:e} vs {midpoint:e}"
        );
        problem.solver.initial_guess = Some(musco::ocp::problem::InitialGuess::ForwardSimulation);
        let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved, "{name}");
        assert!(
            (solution.objective - reference).abs() < 1e-7 * reference,
            "{name}: J = {:e}",
            solution.objective
        );
    }
}

#[test]
fn free_final_time_minimises_the_effort_over_t() {
    // The hanging mass with T free in [0.1, 0.6] s: holding the mass costs effort per second,
    // moving fast costs effort too, so J*(T) has an interior minimum. At the chosen T* the
    // envelope condition of a free final time holds: dJ*/dT = −weight = 0 (central
    // differences of J* from fixed-T solves), and T* beats its neighbours.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let problem = musco::ocp::problem::load(&dir.join("hanging-mass-free-time.toml")).unwrap();
    let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let best = solution.final_time.value;
    assert!(best > 0.12 && best < 0.3, "T* = {best}");
    // The secant search on the slope the multipliers give: 6 solves (Brent's method took 12).
    assert!(
        solution.final_time.evaluations <= 8,
        "{}",
        solution.final_time.evaluations
    );
    let effort_at = |final_time: f64| {
        let mut fixed = problem.clone();
        if let musco::ocp::problem::Motion::Skeleton {
            free_final_time, ..
        } = &mut fixed.motion
        {
            *free_final_time = None;
        }
        fixed.final_time = final_time;
        let s = musco::ocp::study::predictive::solve_skeleton(&fixed).unwrap();
        assert_eq!(s.status, SolveStatus::Solved);
        s.objective
    };
    let h = 1e-3;
    let (below, above) = (effort_at(best - h), effort_at(best + h));
    let derivative = (above - below) / (2.0 * h);
    // J*/T* ≈ 0.057 per second sets the scale; J*'' ≈ 0.16 s⁻² times a T* error of 1e-5 s
    // would give 1.6e-6.
    assert!(derivative.abs() < 1e-4, "dJ*/dT = {derivative:e}");
    assert!(solution.objective <= below && solution.objective <= above);
    // The same optimum as a fixed-T solve at T* from the naive guess, to the KKT tolerance.
    let again = effort_at(best);
    assert!(
        (again - solution.objective).abs() < 1e-7 * solution.objective,
        "{again} vs {}",
        solution.objective
    );
}

#[test]
fn predictive_elbow_with_asymmetric_winters_stark_satisfies_the_exact_dynamics() {
    // The bundled three-muscle elbow flexion with Winters–Stark activation (τ1 = 30 ms,
    // τa = 10 ms ≠ τd = 40 ms, eq. 3.6): points that end beyond the switch on the wrong side
    // of their held branch take their own branch before the solver may stop, so the
    // non-smoothed calcium dynamics hold at every collocation point.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let problem =
        musco::ocp::problem::load(&dir.join("elbow-point-to-point-winters-stark.toml")).unwrap();
    let ActivationDynamics::WintersStark(ws) = problem.muscles[0].activation else {
        panic!("not Winters–Stark")
    };
    assert!(ws.activation_time_constant < ws.deactivation_time_constant);
    assert!(problem
        .muscles
        .iter()
        .all(|m| m.activation == problem.muscles[0].activation));
    let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    assert!(
        solution.history.len() <= 80,
        "{} iterations",
        solution.history.len()
    );
    let h = problem.final_time / problem.intervals as f64;
    let (mut activating, mut deactivating) = (0, 0);
    for m in 0..problem.muscles.len() {
        // The states of Winters–Stark activation: the excitation state n_a, then ψ.
        let states = &solution.muscles[m].states;
        let x = |j: usize| states[1][j];
        let rate = |j: usize| {
            let (na, p) = (states[0][j], states[1][j]);
            (na - p) / ws.calcium_time_constant(na, p)
        };
        let mut worst: f64 = 0.0;
        for k in 0..problem.intervals {
            let (a, mid, b) = (2 * k, 2 * k + 1, 2 * k + 2);
            let simpson = x(b) - x(a) - h / 6.0 * (rate(a) + 4.0 * rate(mid) + rate(b));
            let midpoint = x(mid) - 0.5 * (x(a) + x(b)) - h / 8.0 * (rate(a) - rate(b));
            worst = worst.max(simpson.abs()).max(midpoint.abs());
        }
        assert!(worst < 1e-6, "muscle {m}: largest calcium defect {worst:e}");
        for (na, p) in states[0].iter().zip(&states[1]) {
            if *na > p + 1e-6 {
                activating += 1;
            } else if *na < p - 1e-6 {
                deactivating += 1;
            }
        }
    }
    assert!(
        activating > 20 && deactivating > 20,
        "both branches: {activating} / {deactivating}"
    );
}

#[test]
fn elbow_point_to_point_matches_an_independent_ipopt_solution() {
    // tests/data/elbow_point_to_point_casadi.py: the same transcription of the bundled
    // three-muscle elbow written independently in CasADi, solved by IPOPT (tol 1e-12).
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(dir.join("tests/data/elbow_point_to_point_casadi_hs50.csv"))
        .unwrap();
    let reference: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("time"))
        .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
        .collect();
    let problem =
        musco::ocp::problem::load(&dir.join("problems/elbow-point-to-point.toml")).unwrap();
    let solution = musco::ocp::study::predictive::solve_skeleton(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let ipopt = 0.0004585032928417091;
    assert!(
        (solution.objective - ipopt).abs() < 1e-7 * ipopt,
        "J = {:e} vs IPOPT {ipopt:e}",
        solution.objective
    );
    let model = musco::ocp::study::predictive::model(&problem).unwrap();
    let t = Transcription::new(&model, Scheme::HermiteSimpson, 50, 0.6).unwrap();
    let weights = t.quadrature_weights();
    for m in 0..3 {
        let excitation = &solution.muscles[m].excitation;
        assert_eq!(excitation.len(), reference.len());
        let squared: f64 = excitation
            .iter()
            .zip(&reference)
            .zip(&weights)
            .map(|((u, r), w)| w * (u - r[m]).powi(2))
            .sum();
        let rms = (squared / 0.6).sqrt();
        // 6e-8 to 8e-8 here.
        assert!(rms < 1e-6, "muscle {m}: integrated RMS difference {rms:e}");
    }
}
