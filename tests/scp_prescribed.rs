//! Nonlinear muscle-redundancy problems (prescribed motion) solved by sequential convex
//! programming through `ocp::solve`: asymmetric Winters–Stark activation, elastic tendons,
//! De Groote activation.

use std::path::PathBuf;

use musco::muscle::{ActivationDynamics, TendonCompliance, WintersStark};
use musco::ocp::backend::scp::ScpSettings;
use musco::ocp::model::prescribed::PrescribedModel;
use musco::ocp::model::{ContinuousModel, PointEvaluation};
use musco::ocp::observer::{Event, Observer, Restart};
use musco::ocp::problem::NonlinearMethod;
use musco::ocp::study::prescribed;
use musco::ocp::{self, Boundary, Problem, SolveStatus};

fn problem(name: &str) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(format!("{name}.toml"));
    ocp::load(&path).unwrap()
}

/// Central-difference check of the model's Jacobian at (t, x, u), relative 1e-6.
fn check_jacobian(model: &dyn ContinuousModel, t: f64, x: &[f64], u: &[f64]) {
    let pattern = model.jacobian_pattern();
    let mut at = PointEvaluation::for_model(model);
    model.evaluate(t, x, u, &mut at).unwrap();
    let nx = x.len();
    let mut dense = vec![vec![0.0; nx + u.len()]; nx + model.path_count()];
    for (entry, value) in pattern.iter().zip(&at.jacobian) {
        dense[entry.row][entry.column] += value;
    }
    let values = |w: &[f64]| {
        let mut e = PointEvaluation::for_model(model);
        model.evaluate(t, &w[..nx], &w[nx..], &mut e).unwrap();
        e.dynamics.into_iter().chain(e.path).collect::<Vec<f64>>()
    };
    let w: Vec<f64> = x.iter().chain(u).copied().collect();
    let mut checked = 0;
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
                "∂f{row}/∂w{column} at t = {t}: exact {exact}, FD {fd}"
            );
            checked += usize::from(exact != 0.0);
        }
    }
    // Only ∂Ṅ_a/∂ψ of Winters–Stark is a structural zero of the pattern.
    assert!(
        checked + 4 >= pattern.len(),
        "{checked} of {}",
        pattern.len()
    );
}

#[test]
fn prescribed_model_jacobian_matches_finite_differences() {
    // Six muscles: biceps long asymmetric Winters–Stark (rigid), biceps short curvilinear
    // Winters–Stark (rigid), the rest De Groote activation with elastic tendons; a reserve.
    let mut p = problem("elbow_compliant_tendon");
    p.muscles[0].model.tendon = TendonCompliance::Rigid;
    p.muscles[0].activation = ActivationDynamics::WintersStark(WintersStark {
        activation_time_constant: 0.01,
        deactivation_time_constant: 0.04,
        ..WintersStark::default()
    });
    p.muscles[1].model.tendon = TendonCompliance::Rigid;
    p.muscles[1].activation = ActivationDynamics::WintersStark(WintersStark {
        active_state: musco::muscle::ActiveStateRelation::default(),
        ..WintersStark::default()
    });
    p.reserve = Some(ocp::problem::Reserve {
        optimal_moment: 5.0,
        weight: 10.0,
    });
    let model = PrescribedModel::new(&p).unwrap();
    assert_eq!(model.path_count(), 1 + 4);
    // States: [N_a, ψ] ×2, then [a, f̃_T] ×4; controls: e ×2, [e, ḟ_T] ×4, reserve.
    let x = [
        0.6, 0.3, 0.2, 0.45, 0.3, 0.35, 0.2, 0.25, 0.4, 0.3, 0.15, 0.2,
    ];
    let u = [0.8, 0.1, 0.5, 1.5, 0.05, -2.0, 0.7, 0.5, 0.3, 3.0, 0.4];
    for t in [0.13, 0.61] {
        check_jacobian(&model, t, &x, &u);
    }
}

/// (a) A convex problem (first-order activation, rigid tendons) posed to the SCP from the
/// bounds' midpoints, with free and with periodic boundaries: one subproblem, and the convex
/// path's optimum.
#[test]
fn convex_problem_through_scp_equals_the_convex_solution_in_one_subproblem() {
    for boundary in [Boundary::Free, Boundary::Periodic] {
        let mut p = problem("elbow_effort_hermite_simpson");
        p.boundary = boundary;
        assert!(!p.is_nonlinear());
        let convex = ocp::solve(&p).unwrap();
        assert_eq!(convex.status, SolveStatus::Solved);
        let settings = ScpSettings {
            method: NonlinearMethod::TrustRegion,
            ..ScpSettings::default()
        };
        let run = prescribed::solve_with(&p, &settings, false).unwrap();
        assert_eq!(run.result.status, SolveStatus::Solved);
        assert_eq!(run.result.history.len(), 1, "{boundary:?}: SCP subproblems");
        let relative = (run.solution.objective - convex.objective).abs() / convex.objective;
        assert!(
            relative <= 1e-8,
            "{boundary:?}: SCP {} vs convex {} (relative {relative:e})",
            run.solution.objective,
            convex.objective
        );
        // The same trajectories, to the solvers' tolerances.
        for (a, b) in run.solution.muscles.iter().zip(&convex.muscles) {
            for (u, v) in a.excitation.iter().zip(&b.excitation) {
                assert!((u - v).abs() < 1e-5, "{boundary:?} {}: {u} vs {v}", a.name);
            }
        }
    }
}

/// The calcium time constant of eq. 3.6 written out: τ_a while N_a > ψ, τ_d otherwise.
fn calcium_rate(ws: &WintersStark, excitation_state: f64, calcium: f64) -> f64 {
    let tau = if excitation_state > calcium {
        ws.activation_time_constant
    } else {
        ws.deactivation_time_constant
    };
    (excitation_state - calcium) / tau
}

/// Largest separated Hermite–Simpson defect of a series x with rates f.
fn hermite_simpson_defect(h: f64, x: &[f64], f: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for k in 0..(x.len() - 1) / 2 {
        let (a, m, b) = (2 * k, 2 * k + 1, 2 * k + 2);
        let midpoint = x[m] - 0.5 * (x[a] + x[b]) - h / 8.0 * (f[a] - f[b]);
        let simpson = x[b] - x[a] - h / 6.0 * (f[a] + 4.0 * f[m] + f[b]);
        worst = worst.max(midpoint.abs()).max(simpson.abs());
    }
    worst
}

/// (b) Asymmetric Winters–Stark activation on the bundled elbow: solved by `musco solve`'s
/// own entry point, with the exact switching dynamics satisfied at every collocation point.
#[test]
fn asymmetric_winters_stark_elbow_satisfies_the_exact_dynamics() {
    let p = problem("elbow_winters_stark_asymmetric");
    assert!(p.is_nonlinear());
    let solution = ocp::solve(&p).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    // The interior point on held branches: 33 iterations over 7 rounds when written, no
    // trust-region subproblem (which took 8 iterations of about 30 ms each).
    let iterations = solution.scp_iterations().unwrap();
    assert_eq!(solution.interior_point_iterations(), Some(iterations));
    assert!(iterations <= 40, "{iterations} interior-point iterations");
    assert!(solution.kkt_residual.unwrap() <= 1e-8);
    let h = (p.final_time - p.initial_time) / p.intervals as f64;
    let (mut activating, mut deactivating) = (0, 0);
    for (muscle, s) in p.muscles.iter().zip(&solution.muscles) {
        let ActivationDynamics::WintersStark(ws) = muscle.activation else {
            panic!("{} is not Winters–Stark", muscle.name)
        };
        assert!(ws.activation_time_constant < ws.deactivation_time_constant);
        let (n_a, psi) = (&s.states[0], &s.states[1]);
        let excitation_rate: Vec<f64> = (0..n_a.len())
            .map(|j| (s.excitation[j] - n_a[j]) / ws.excitation_time_constant)
            .collect();
        let rate: Vec<f64> = (0..n_a.len())
            .map(|j| calcium_rate(&ws, n_a[j], psi[j]))
            .collect();
        let defect = hermite_simpson_defect(h, n_a, &excitation_rate)
            .max(hermite_simpson_defect(h, psi, &rate));
        assert!(defect <= 1e-6, "{}: exact defect {defect:e}", muscle.name);
        for j in 0..n_a.len() {
            if n_a[j] > psi[j] + 1e-6 {
                activating += 1;
            } else if n_a[j] < psi[j] - 1e-6 {
                deactivating += 1;
            }
        }
    }
    assert!(
        activating > 20 && deactivating > 20,
        "both branches: {activating} / {deactivating}"
    );
    // The moment balance, from the reported forces and moment arms.
    for j in 0..solution.times.len() {
        let muscles: f64 = solution
            .muscles
            .iter()
            .map(|m| m.moment_arms[0].1[j] * m.force[j])
            .sum();
        let coordinate = &solution.coordinates[0];
        let error = muscles + coordinate.passive[j] - coordinate.required[j];
        assert!(
            error.abs() <= 1e-6,
            "t = {}: {error:e} N·m",
            solution.times[j]
        );
    }
}

/// (c) Elastic tendons (De Groote 2016 tendon curve and activation, MocoInverse-like): solved,
/// with the implicit tendon equilibrium holding at every collocation point.
#[test]
fn compliant_tendon_elbow_satisfies_the_tendon_equilibrium() {
    let p = problem("elbow_compliant_tendon");
    assert!(p
        .muscles
        .iter()
        .all(|m| m.model.tendon == TendonCompliance::Elastic));
    let mut trust_region = p.clone();
    trust_region.solver.scp.method = NonlinearMethod::TrustRegion;
    let iterations = ocp::solve(&trust_region).unwrap().scp_iterations().unwrap();
    // 13 with the second-order correction against the Maratos effect (181 without it).
    assert!(iterations <= 30, "{iterations} SCP iterations");
    let solution = ocp::solve(&p).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let mut worst: f64 = 0.0;
    for (muscle, s) in p.muscles.iter().zip(&solution.muscles) {
        assert_eq!(s.normalized_tendon_force.len(), solution.times.len());
        for j in 0..solution.times.len() {
            let angle = solution.coordinates[0].value[j];
            let path = muscle.path.as_ref().unwrap();
            let length = path.length(angle);
            let velocity = path.lengthening_velocity(angle, solution.coordinates[0].speed[j]);
            let q = muscle.activation.activation(&[s.states[0][j]]);
            let e = muscle
                .model
                .tendon_equilibrium(
                    q,
                    s.normalized_tendon_force[j],
                    s.tendon_force_rate[j],
                    length,
                    velocity,
                )
                .unwrap();
            worst = worst.max(e.residual.abs());
            // The reported force is the tendon's.
            let tendon = muscle.model.max_isometric_force * s.normalized_tendon_force[j];
            assert!((s.force[j] - tendon).abs() <= 1e-9 * tendon.abs().max(1.0));
        }
        // The tendon starts at rest.
        assert!(s.tendon_force_rate[0].abs() <= 1e-12);
    }
    assert!(
        worst <= 1e-8,
        "largest tendon-equilibrium residual {worst:e}"
    );
    assert!(solution.max_moment_error <= 1e-6);
    assert!(solution.max_defect <= 1e-8);
}

/// Nonlinear problems outside the SCP path's reach are refused with the key to change.
#[test]
fn unsupported_nonlinear_settings_are_refused_with_the_key() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("problems/elbow_winters_stark_asymmetric.toml");
    for (key, value, expected) in [
        ("mesh.scheme", "\"trapezoidal\"", "mesh.scheme"),
        ("objective.exponent", "3.0", "objective.kind"),
    ] {
        let set = ocp::problem::Override::parse(&format!("{key}={value}")).unwrap();
        let error = ocp::problem::load_with_overrides(&path, &[set])
            .unwrap_err()
            .to_string();
        assert!(error.contains(expected), "{key}: {error}");
        assert!(
            error.contains("elbow_winters_stark_asymmetric.toml"),
            "{error}"
        );
    }
}

/// (d) The bundled asymmetric Winters–Stark elbow is a periodic movement (its kinematics
/// repeat every second): every state ends where it starts, the exact switching dynamics hold,
/// and periodicity costs effort compared with free initial activations.
#[test]
fn periodic_asymmetric_winters_stark_elbow() {
    let p = problem("elbow_winters_stark_asymmetric");
    assert_eq!(p.boundary, Boundary::Periodic);
    let mut free = p.clone();
    free.boundary = Boundary::Free;
    let solution = ocp::solve(&p).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    assert!(solution.kkt_residual.unwrap() <= 1e-8);
    let iterations = solution.scp_iterations().unwrap();
    assert!(iterations <= 40, "{iterations} iterations");
    let h = (p.final_time - p.initial_time) / p.intervals as f64;
    for (muscle, s) in p.muscles.iter().zip(&solution.muscles) {
        let ActivationDynamics::WintersStark(ws) = muscle.activation else {
            panic!("{} is not Winters–Stark", muscle.name)
        };
        for state in &s.states {
            let (first, last) = (state[0], state[state.len() - 1]);
            assert!(
                (first - last).abs() <= 1e-8,
                "{}: {first} vs {last}",
                muscle.name
            );
        }
        let (n_a, psi) = (&s.states[0], &s.states[1]);
        let excitation_rate: Vec<f64> = (0..n_a.len())
            .map(|j| (s.excitation[j] - n_a[j]) / ws.excitation_time_constant)
            .collect();
        let rate: Vec<f64> = (0..n_a.len())
            .map(|j| calcium_rate(&ws, n_a[j], psi[j]))
            .collect();
        let defect = hermite_simpson_defect(h, n_a, &excitation_rate)
            .max(hermite_simpson_defect(h, psi, &rate));
        assert!(defect <= 1e-6, "{}: exact defect {defect:e}", muscle.name);
    }
    let unconstrained = ocp::solve(&free).unwrap();
    assert!(
        solution.objective >= unconstrained.objective * (1.0 - 1e-9),
        "periodic {} < free {}",
        solution.objective,
        unconstrained.objective
    );
}

/// (e) A nonlinear problem beyond the muscles' reach (the bundled 8 kg load, with asymmetric
/// Winters–Stark activation): reported infeasible, saying when and which muscle group falls
/// short — the same static capacities as the convex path's diagnosis.
#[test]
fn infeasible_nonlinear_problem_says_when_and_which_group() {
    let mut p = problem("elbow_infeasible_heavy_load");
    let convex = ocp::solve(&p).unwrap();
    assert_eq!(convex.status, SolveStatus::Infeasible);
    p.scheme = ocp::Scheme::HermiteSimpson;
    for muscle in &mut p.muscles {
        muscle.activation = ActivationDynamics::WintersStark(WintersStark {
            activation_time_constant: 0.010,
            deactivation_time_constant: 0.040,
            ..WintersStark::default()
        });
    }
    assert!(p.is_nonlinear());
    let solution = ocp::solve(&p).unwrap();
    assert_eq!(solution.status, SolveStatus::Infeasible);
    let diagnosis = solution.diagnosis.unwrap();
    assert!(
        diagnosis.contains("flexors (biceps_long) can deliver at most")
            && diagnosis.contains("from t = 0.000 s"),
        "{diagnosis}"
    );
}

/// Smooth nonlinear problems take the trapezoidal scheme too (Moco offers both): on the
/// De Groote-activation elbow its optimum converges to the Hermite–Simpson one at second order,
/// each halving of the mesh interval shrinking the difference about fourfold.
#[test]
fn trapezoidal_nonlinear_elbow_converges_at_second_order() {
    let mut p = problem("elbow_de_groote_activation");
    assert!(p.is_nonlinear());
    p.intervals = 400;
    let reference = ocp::solve(&p).unwrap();
    assert_eq!(reference.status, SolveStatus::Solved);
    p.scheme = ocp::Scheme::Trapezoidal;
    let differences: Vec<f64> = [50, 100, 200]
        .into_iter()
        .map(|intervals| {
            p.intervals = intervals;
            let solution = ocp::solve(&p).unwrap();
            assert_eq!(
                solution.status,
                SolveStatus::Solved,
                "{intervals} intervals"
            );
            assert!(solution.kkt_residual.unwrap() <= 1e-8);
            (solution.objective - reference.objective).abs()
        })
        .collect();
    for pair in differences.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!(
            (3.0..6.0).contains(&ratio),
            "{differences:?}: ratio {ratio}"
        );
    }
}

/// A free step the line search refuses is taken again monotone, and that retry takes the
/// monotone direction. Before, the retry switched straight back to the free mode (the iterate
/// met the monotone barrier's tolerance) and repeated the refused step without end: the
/// walking problem with EMG tracking over 0.48–0.9 s, started from the convex solution with the
/// barrier at 1e-10, ran for minutes without an iteration. Now it ends at the optimum the
/// defaults find (the same to 1e-9), within a bounded time (the solve runs on a thread, so
/// that a hang fails the test instead of stalling the suite).
#[test]
fn a_refused_free_step_retried_monotone_does_not_loop() {
    let load = |settings: &[&str]| {
        walking_emg(
            &["mesh.final_time=0.9", "solver.initial_guess=\"convex\""],
            settings,
        )
    };
    let retried = load(&["solver.scp.initial_barrier=1e-10"]);
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = sender.send(ocp::solve(&retried).unwrap());
    });
    let solution = receiver
        .recv_timeout(std::time::Duration::from_secs(120))
        .expect("the solve ends");
    assert_same_optimum(&solution, &ocp::solve(&load(&[])).unwrap());
}

/// Both solved with a KKT residual ≤ 1e-9, at the same objective to 1e-9 relative.
fn assert_same_optimum(solution: &ocp::Solution, reference: &ocp::Solution) {
    for s in [solution, reference] {
        assert_eq!(s.status, SolveStatus::Solved);
        assert!(s.kkt_residual.unwrap() <= 1e-9, "{:?}", s.kkt_residual);
    }
    let relative = (solution.objective - reference.objective).abs() / reference.objective;
    assert!(
        relative <= 1e-9,
        "J = {} vs {} ({relative:e})",
        solution.objective,
        reference.objective
    );
}

/// How each interior-point attempt that did not solve ended, and where the solver went next.
#[derive(Default)]
struct Attempts {
    ends: Vec<(SolveStatus, Restart)>,
    /// Each attempt's final constraint violation.
    violations: Vec<f64>,
    /// Each attempt's final objective.
    objectives: Vec<f64>,
}

impl Observer for Attempts {
    fn observe(&mut self, event: &Event<'_>) {
        if let Event::AttemptEnded {
            status,
            next,
            infeasibility,
            objective,
        } = *event
        {
            self.ends.push((status, next));
            self.violations.push(infeasibility);
            self.objectives.push(objective);
        }
    }
}

/// The walking problem with EMG tracking, edited by `--set`-style overrides.
fn walking_emg(window: &[&str], settings: &[&str]) -> Problem {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/walking-mocoinverse-emg.toml");
    let overrides: Vec<ocp::problem::Override> = window
        .iter()
        .chain(settings)
        .map(|s| ocp::problem::Override::parse(s).unwrap())
        .collect();
    ocp::problem::load_with_overrides(&path, &overrides).unwrap()
}

/// An attempt that stops at the iteration limit nearly feasible (|c| = 1.7e-7, above the
/// tolerance of 1e-8) starts again from its own iterate, not from the guess: the De Groote
/// elbow held to five iterations per attempt is then solved by the interior point alone, at
/// the optimum of the unlimited solve. Before, the centred start from the guess did not solve
/// within five iterations either, and the trust region took over.
#[test]
fn an_attempt_that_ends_nearly_feasible_starts_again_from_its_iterate() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_de_groote_activation.toml");
    let limited = ocp::problem::load_with_overrides(
        &path,
        &[ocp::problem::Override::parse("solver.scp.max_iterations=5").unwrap()],
    )
    .unwrap();
    let mut attempts = Attempts::default();
    let solution = ocp::solve_observed(&limited, &mut attempts).unwrap();
    assert_eq!(
        attempts.ends,
        [(
            SolveStatus::MaxIterations,
            Restart::FromIterate {
                barrier: limited.solver.scp.initial_barrier
            }
        )]
    );
    let violation = attempts.violations[0];
    let tolerance = limited.solver.scp.feasibility_tolerance;
    assert!(
        violation > tolerance && violation <= 1e-6,
        "the attempt ended at |c| = {violation:e}, not between the tolerance {tolerance:e} and 1e-6"
    );
    assert_eq!(
        solution.interior_point_iterations(),
        solution.scp_iterations(),
        "the trust region ran"
    );
    assert_same_optimum(&solution, &ocp::solve(&ocp::load(&path).unwrap()).unwrap());
}

/// A restart from an attempt's iterate is followed by another from its own while each ends
/// lower, at most three times: the point-to-point elbow held to eight iterations per attempt
/// restarts from its first and second attempts' iterates (the second lower), not from the
/// third's (higher); held to ten, from three in a row and not from the fourth (the limit).
/// Before, a single restart from an iterate was allowed.
#[test]
fn restarts_from_iterates_follow_one_another_while_they_improve() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/elbow-point-to-point.toml");
    let attempts_at = |limit: u32| {
        let problem = ocp::problem::load_with_overrides(
            &path,
            &[
                ocp::problem::Override::parse(&format!("solver.scp.max_iterations={limit}"))
                    .unwrap(),
            ],
        )
        .unwrap();
        let mut attempts = Attempts::default();
        let solution = ocp::solve_observed(&problem, &mut attempts).unwrap();
        assert_eq!(solution.status, SolveStatus::Solved);
        (attempts, problem.solver.scp.initial_barrier)
    };
    let from_iterate = |barrier| (SolveStatus::MaxIterations, Restart::FromIterate { barrier });
    let from_guess = (
        SolveStatus::MaxIterations,
        Restart::FromGuess { barrier: 0.1 },
    );
    let trust_region = (SolveStatus::MaxIterations, Restart::TrustRegion);

    let (eight, barrier) = attempts_at(8);
    assert_eq!(
        eight.ends,
        [
            from_iterate(barrier),
            from_iterate(barrier),
            from_guess,
            trust_region
        ]
    );
    let j = &eight.objectives;
    assert!(j[1] < j[0] && j[2] >= j[1], "objectives {j:?}");

    let (ten, barrier) = attempts_at(10);
    assert_eq!(
        ten.ends,
        [
            from_iterate(barrier),
            from_iterate(barrier),
            from_iterate(barrier),
            from_guess,
            trust_region
        ]
    );
    let j = &ten.objectives;
    assert!(
        j[1] < j[0] && j[2] < j[1] && j[3] < j[2],
        "objectives {j:?}"
    );
    assert!(
        ten.violations[..4].iter().all(|&c| c <= 1e-6),
        "{:?}",
        ten.violations
    );
}

/// An interior-point attempt that stalls feasible short of the optimum starts once more from
/// its own iterate: the walking problem with EMG tracking over 0.48–1.1 s, from the bounds'
/// midpoints with the barrier at 1e-10, stalls at J = 2.31160677 with stationarity 5e-12.
/// Before, the centred start from the guess stalled too and the trust region then took 56
/// iterations (about 45 s); now the stalled attempt starts again from its iterate, and the
/// interior point alone reaches the defaults' optimum (to 1e-9).
#[test]
fn a_stalled_interior_point_starts_again_from_its_feasible_iterate() {
    let window = ["mesh.final_time=1.1"];
    let mut attempts = Attempts::default();
    let solution = ocp::solve_observed(
        &walking_emg(&window, &["solver.scp.initial_barrier=1e-10"]),
        &mut attempts,
    )
    .unwrap();
    assert_eq!(
        attempts.ends,
        [(
            SolveStatus::Stalled,
            Restart::FromIterate { barrier: 1e-10 }
        )]
    );
    assert_eq!(
        solution.interior_point_iterations(),
        solution.scp_iterations(),
        "the trust region ran"
    );
    assert_same_optimum(&solution, &ocp::solve(&walking_emg(&window, &[])).unwrap());
}
