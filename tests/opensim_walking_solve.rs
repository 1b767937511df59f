//! exampleMocoInverse's walking problem posed by an `[opensim]` problem file and solved by
//! musco: the convex variant (first-order activation, one conic program) on MocoInverse's own
//! grid data (`tests/data/opensim-walking/walking_grid_convex.toml`) against an independent
//! CasADi + IPOPT transcription of the same discrete problem
//! (`walking_casadi.py --activation first-order`, its output checked in), the balance of all 29
//! coordinates recomputed here through musco's OpenSim chain at every collocation point, and
//! bad `[opensim]` input refused with the file, the key or column, and nothing written.

use std::path::{Path, PathBuf};

use musco::ocp::SolveStatus;

mod ocp_support;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn data() -> PathBuf {
    root().join("tests/data/opensim-walking")
}

/// `# key = value` of a CasADi output file.
fn header_value(path: &Path, key: &str) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("# {key} = ")))
        .unwrap_or_else(|| panic!("no {key} in {}", path.display()))
        .to_string()
}

#[test]
fn the_convex_walking_problem_reaches_the_casadi_optimum_and_balances_every_coordinate() {
    the_grid_problem_reaches_the_casadi_optimum(
        "walking_grid_convex.toml",
        "walking_casadi_convex_solution.csv",
    );
}

#[test]
fn emg_tracking_reaches_the_casadi_optimum_and_pulls_the_tracked_excitations_to_the_emg() {
    let solution = the_grid_problem_reaches_the_casadi_optimum(
        "walking_grid_emg_convex.toml",
        "walking_casadi_convex_emg_solution.csv",
    );
    let untracked =
        musco::ocp::solve(&musco::ocp::load(&data().join("walking_grid_convex.toml")).unwrap())
            .unwrap();
    // Optimality of both: with E the effort and T the tracking cost, E + T is least at the
    // tracking solution and E at the untracked one, so T(tracked) ≤ T(untracked) and
    // E(tracked) ≥ E(untracked) (up to the solvers' tolerance).
    let problem = musco::ocp::load(&data().join("walking_grid_emg_convex.toml")).unwrap();
    let tracking = problem.tracking.as_ref().unwrap();
    assert_eq!(tracking.controls.len(), 4);
    let weights = musco::ocp::Scheme::HermiteSimpson.quadrature_weights(57, 1.13 / 57.0);
    let tracking_cost = |s: &musco::ocp::Solution| -> f64 {
        tracking
            .controls
            .iter()
            .map(|c| {
                let u = &s.muscles[c.muscle].excitation;
                tracking.weight
                    * u.iter()
                        .zip(&s.times)
                        .zip(&weights)
                        .map(|((u, &t), w)| w * (u - c.target(t)).powi(2))
                        .sum::<f64>()
            })
            .sum()
    };
    let (with, without) = (tracking_cost(&solution), tracking_cost(&untracked));
    let effort = solution.objective - with;
    assert!(
        with < without,
        "T = {with} with tracking, {without} without"
    );
    assert!(
        effort >= untracked.objective - 1e-7,
        "E = {effort} with tracking, {} without",
        untracked.objective
    );
    println!(
        "tracking cost {with} (untracked {without}); effort {effort} (untracked {})",
        untracked.objective
    );
}

/// Solves the grid problem `toml` and checks it against the CasADi + IPOPT optimum in
/// `reference` (objective to 1e-6 relative) and OpenSim's own balance on the grid.
fn the_grid_problem_reaches_the_casadi_optimum(
    toml: &str,
    reference: &str,
) -> musco::ocp::Solution {
    let problem = musco::ocp::load(&data().join(toml)).unwrap();
    assert_eq!(problem.muscles.len(), 80);
    assert_eq!(problem.intervals, 57, "⌈1.13 s / 0.02 s⌉ mesh intervals");
    assert!(
        !problem.is_nonlinear(),
        "first-order activation, rigid tendons"
    );
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(
        solution.status,
        SolveStatus::Solved,
        "{:?}",
        solution.warnings
    );
    // 29 free coordinates with their balance, then the knees' coupled β without one.
    assert_eq!(solution.coordinates.len(), 31);
    assert!(solution.coordinates[..29]
        .iter()
        .all(|c| c.required.len() == 115));
    assert!(solution.coordinates[29..]
        .iter()
        .all(|c| c.required.is_empty()));
    assert_eq!(solution.actuators.len(), 29);
    assert_eq!(solution.times.len(), 115);

    // The independent optimum of the same discrete problem.
    let reference: f64 = header_value(&data().join(reference), "objective")
        .parse()
        .unwrap();
    let relative = (solution.objective - reference).abs() / reference;
    assert!(
        relative < 1e-6,
        "musco J = {} vs CasADi + IPOPT J = {reference} ({relative:e} relative)",
        solution.objective
    );

    // The balance of every coordinate at every point, from the reported muscle forces and
    // OpenSim's own moment arms and generalized forces on this grid.
    let grid = |name: &str| {
        let text = std::fs::read_to_string(data().join(name)).unwrap();
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (header, rows)
    };
    let (f_header, forces) = grid("opensim_generalized_forces_grid.csv");
    let (m_header, muscles) = grid("opensim_muscles_grid.csv");
    let muscle_column = m_header.iter().position(|h| h == "muscle").unwrap();
    let mut worst = 0.0_f64;
    for (c, coordinate) in solution.coordinates[..29].iter().enumerate() {
        let name = coordinate.name();
        let f_column = f_header.iter().position(|h| h == name).unwrap();
        let arm_column = m_header
            .iter()
            .position(|h| *h == format!("moment_arm_{name}"))
            .unwrap();
        for j in 0..solution.times.len() {
            let required: f64 = forces[j][f_column].parse().unwrap();
            let mut produced = 0.0;
            for (i, muscle) in solution.muscles.iter().enumerate() {
                let row = &muscles[j * 80 + i];
                assert_eq!(row[muscle_column], muscle.name);
                let arm: f64 = row[arm_column].parse().unwrap();
                produced += arm * muscle.force[j];
            }
            for a in solution.actuators.iter().filter(|a| a.coordinate == c) {
                produced += a.optimal_force * a.control[j];
            }
            let error = (produced - required).abs();
            assert!(
                error < 1e-6,
                "{name} at t = {}: Σ r·F + actuators − τ = {error:e}",
                solution.times[j]
            );
            worst = worst.max(error);
        }
    }
    // MocoInverse's initial condition, a(0) = e(0), and the activation bounds [0.01, 1].
    for m in &solution.muscles {
        assert!(
            (m.activation()[0] - m.excitation[0]).abs() < 1e-9,
            "{}",
            m.name
        );
        assert!(
            m.activation().iter().all(|&a| a >= 0.01 - 1e-9),
            "{}",
            m.name
        );
    }
    println!(
        "{toml}: J = {} (CasADi {reference}, {relative:e}); largest balance error {worst:e}",
        solution.objective
    );
    solution
}

/// Runs `musco solve` on the convex grid problem with `edit` applied to its text, in a
/// directory holding copies of `files` (name, contents); returns exit code, stderr and the
/// number of files written.
fn run(edit: &dyn Fn(String) -> String, files: &[(&str, String)]) -> (i32, String, usize) {
    let base = std::fs::read_to_string(data().join("walking_grid_convex.toml")).unwrap();
    // Absolute paths, so that the copy reads the repository's data.
    let text = base
        .replace(
            "\"../../../datasets/",
            &format!("\"{}/datasets/", root().display()),
        )
        .replace(
            "\"mocoinverse_coordinates.sto\"",
            &format!(
                "\"{}\"",
                data().join("mocoinverse_coordinates.sto").display()
            ),
        )
        .replace(
            "\"opensim_generalized_forces_grid.csv\"",
            &format!(
                "\"{}\"",
                data().join("opensim_generalized_forces_grid.csv").display()
            ),
        );
    let files: Vec<(&str, &str)> = files.iter().map(|(n, c)| (*n, c.as_str())).collect();
    ocp_support::solve_text(&edit(text), &files)
}

fn refused(edit: &dyn Fn(String) -> String, files: &[(&str, String)], expected: &[&str]) {
    let (code, stderr, written) = run(edit, files);
    assert_eq!(code, 1, "exit code for: {stderr}");
    assert_eq!(written, 0, "files written for: {stderr}");
    for text in expected {
        assert!(stderr.contains(text), "`{text}` missing from: {stderr}");
    }
}

#[test]
fn bad_opensim_input_is_refused_with_the_file_and_the_column_and_nothing_written() {
    let grid_forces = data().join("opensim_generalized_forces_grid.csv");
    let forces = std::fs::read_to_string(&grid_forces).unwrap();
    let original = grid_forces.display().to_string();
    let set_forces = |name: &'static str| {
        let original = original.clone();
        move |text: String| text.replace(&original, name)
    };
    // A time window outside the data.
    refused(
        &|t| t.replace("final_time = 1.61", "final_time = 2.5"),
        &[],
        &["mocoinverse_coordinates.sto", "2.5"],
    );
    // A coordinate missing from the forces table.
    let without_knee = forces.replace("knee_angle_r,", "knee_angle_x,");
    refused(
        &set_forces("forces.csv"),
        &[("forces.csv", without_knee)],
        &["forces.csv", "knee_angle_r"],
    );
    // NaN in a table.
    let mut lines: Vec<String> = forces.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[5].split(',').map(String::from).collect();
    cells[3] = "nan".into();
    lines[5] = cells.join(",");
    refused(
        &set_forces("nan.csv"),
        &[("nan.csv", lines.join("\n"))],
        &["nan.csv", "line 6"],
    );
    // A muscle without a path.
    let paths_file =
        root().join("datasets/opensim-walking/subject_walk_scaled_FunctionBasedPathSet.xml");
    let paths = std::fs::read_to_string(&paths_file).unwrap();
    let start = paths
        .find("<FunctionBasedPath name=\"/forceset/soleus_r\"")
        .unwrap();
    let end =
        start + paths[start..].find("</FunctionBasedPath>").unwrap() + "</FunctionBasedPath>".len();
    let without_soleus = format!("{}{}", &paths[..start], &paths[end..]);
    refused(
        &|t| t.replace(&paths_file.display().to_string(), "paths.xml"),
        &[("paths.xml", without_soleus)],
        &["soleus_r"],
    );
    // No paths at all, and both kinds at once.
    refused(
        &|t| {
            t.lines()
                .filter(|l| !l.starts_with("function_based_paths"))
                .collect::<Vec<_>>()
                .join("\n")
        },
        &[],
        &["function_based_paths", "muscle_analysis"],
    );
    // One joint's keys do not belong with a model.
    refused(
        &|t| format!("{t}\n[reserve]\noptimal_moment = 1.0\nweight = 1.0\n"),
        &[],
        &["reserve", "opensim.reserves"],
    );
    // A model file that does not exist is named on its key's line.
    refused(
        &|t| t.replace("subject_walk_scaled.osim", "missing.osim"),
        &[],
        &["opensim.model", "missing.osim"],
    );
}

/// MocoInverse's De Groote problem on a quarter of the bundled mesh interval (0.005 s: 227
/// intervals, as `--set mesh.interval=0.005` gives them) is solved by the interior point
/// alone. Its first attempt lets μ fall to 2.7e-13 while the KKT error stays at 3.3e-4:
/// until 2026-12-25 it crawled there to the 200-iteration limit before it started again from
/// its iterate (224 iterations in all); now a monotone phase that cannot finish ends the
/// attempt after ten iterations without progress.
#[test]
fn the_de_groote_walking_problem_on_a_fine_mesh_is_solved_by_the_interior_point() {
    let mut problem = musco::ocp::load(&root().join("problems/walking-mocoinverse.toml")).unwrap();
    assert!(problem.is_nonlinear());
    problem.intervals = 227;
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Solved);
    let (all, interior_point) = (
        solution.scp_iterations().unwrap(),
        solution.interior_point_iterations().unwrap(),
    );
    assert_eq!(all, interior_point, "the trust region took over");
    assert!(interior_point < 150, "{interior_point} iterations");
    let kkt = solution.kkt_residual.unwrap();
    assert!(kkt <= 1e-9, "KKT residual {kkt:e}");
    println!(
        "227 intervals: J = {}, {interior_point} iterations, KKT {kkt:e}",
        solution.objective
    );
}

#[test]
fn mesh_refinement_of_the_walking_problem_converges() {
    // Halving the mesh interval twice: the objective's change must shrink by more than 2.5
    // each time (Hermite–Simpson's order shows as about 4 here), every solve solved.
    let path = root().join("problems/walking-mocoinverse-convex.toml");
    let objectives: Vec<f64> = [57, 114, 228]
        .iter()
        .map(|&intervals| {
            let mut problem = musco::ocp::load(&path).unwrap();
            problem.intervals = intervals;
            let solution = musco::ocp::solve(&problem).unwrap();
            assert_eq!(
                solution.status,
                SolveStatus::Solved,
                "{intervals} intervals"
            );
            solution.objective
        })
        .collect();
    let (first, second) = (
        (objectives[0] - objectives[1]).abs(),
        (objectives[1] - objectives[2]).abs(),
    );
    assert!(
        first > 2.5 * second,
        "J = {objectives:?}: changes {first:e} then {second:e}"
    );
    println!(
        "J at 57, 114, 228 intervals: {objectives:?} (ratio {})",
        first / second
    );
}

#[test]
fn the_sto_has_mocoinverses_own_labels_and_kinematics() {
    // MocoInverse's own solution of this problem (OpenSim 4.6, checked in): musco's `.sto`
    // must carry the same states (31 coordinates' value and speed, the knees' coupled β
    // included, and 80 activations) and controls (80 excitations, 29 actuators), and the same
    // prescribed kinematics at the same times.
    let problem = musco::ocp::load(&data().join("walking_grid_convex.toml")).unwrap();
    let solution = musco::ocp::solve(&problem).unwrap();
    let table = musco::ocp::report::sto_table(&solution);
    let moco = musco::io::sto::read(&data().join("mocoinverse_solution.sto")).unwrap();
    let header = |key: &str| -> usize {
        table
            .header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.parse().unwrap())
            .unwrap()
    };
    assert_eq!(header("num_states"), 142);
    assert_eq!(header("num_controls"), 109);
    let mut ours: Vec<&str> = table.labels.iter().map(String::as_str).collect();
    let mut theirs: Vec<&str> = moco
        .labels
        .iter()
        .map(String::as_str)
        .filter(|l| !l.starts_with("lambda_"))
        .collect();
    ours.sort_unstable();
    theirs.sort_unstable();
    assert_eq!(
        ours, theirs,
        "the .sto's labels are Moco's (its multipliers aside)"
    );
    // The kinematics: OpenSim's own values and speeds of MocoInverse's position motion on this
    // grid (`opensim_kinematics_grid.csv`, every coordinate, the coupled β included).
    let grid = musco::io::sto::read(&data().join("opensim_kinematics_grid.csv")).unwrap();
    let mut worst = [0.0_f64; 2];
    for (k, label) in table.labels.iter().enumerate() {
        let (path, kind) = match label.rsplit_once('/') {
            Some((path, kind @ ("value" | "speed"))) => (path, kind),
            _ => continue,
        };
        let name = path.rsplit('/').next().unwrap();
        let column = format!("{name}/{kind}");
        let g = grid.labels.iter().position(|l| *l == column).unwrap();
        for (j, row) in table.rows.iter().enumerate() {
            assert!((table.times[j] - grid.times[j]).abs() < 1e-12);
            let difference = (row[k] - grid.rows[j][g]).abs();
            // MocoInverse's position motion splines its own assembly of the coordinates, which
            // differs from `mocoinverse_coordinates.sto` by OpenSim's assembly accuracy (about
            // 1e-9 rad); the 1 ms knots turn that into about 1e-6 in q̇ (tests/data/README.md).
            let (tolerance, slot) = if kind == "value" {
                (1e-8, 0)
            } else {
                (1e-5, 1)
            };
            assert!(
                difference < tolerance,
                "{label} at t = {}: musco {} vs OpenSim {}",
                table.times[j],
                row[k],
                grid.rows[j][g]
            );
            worst[slot] = worst[slot].max(difference);
        }
    }
    println!(
        "largest differences from OpenSim's kinematics: values {:e}, speeds {:e}",
        worst[0], worst[1]
    );
}

#[test]
fn muscle_analysis_tables_are_read_from_the_problem_file_and_checked_against_the_model() {
    // The checked-in MuscleAnalysis tables cover seven coordinates: a problem of the whole
    // model must name the first free coordinate without a table and the way out, and a
    // coordinate named uncrossed must be a free one.
    let tables = data().join("walk_MuscleAnalysis_Length.sto");
    let with_tables = |extra: &'static str| {
        let tables = tables.display().to_string();
        move |text: String| {
            let paths = text
                .lines()
                .find(|l| l.starts_with("function_based_paths"))
                .unwrap()
                .to_string();
            text.replace(&paths, &format!("muscle_analysis = \"{tables}\"\n{extra}"))
        }
    };
    refused(
        &with_tables(""),
        &[],
        &["walk_MuscleAnalysis_MomentArm_pelvis_tilt.sto", "uncrossed"],
    );
    refused(
        &with_tables("uncrossed_coordinates = [\"knee_angle_x\"]"),
        &[],
        &["opensim.uncrossed_coordinates", "knee_angle_x"],
    );
}

/// The walking model's conic program falls into three independent parts — the legs (no
/// muscle spans a coordinate of both; the same number of variables each, the model being
/// symmetric in its muscles) and the pelvis, lumbar and arm coordinates' actuators — which
/// musco solves side by side to the optimum Clarabel reaches on the program as one (to 1e-8;
/// the interior point likewise factorises its KKT system's blocks apart), and
/// `musco solve` writes the same files bit for bit with one thread and with two, on both the
/// convex and MocoInverse's De Groote problem.
#[test]
fn the_legs_are_independent_parts_and_the_output_does_not_depend_on_the_thread_count() {
    let convex = root().join("problems/walking-mocoinverse-convex.toml");
    let problem = musco::ocp::load(&convex).unwrap();
    let data = musco::ocp::transcription::convex::MeshData::new(&problem).unwrap();
    let (program, _) = musco::ocp::transcription::convex::transcribe(&problem, &data);
    let parts = program.independent_parts();
    assert_eq!(parts.len(), 3);
    assert_eq!(parts[0].variables.len(), parts[1].variables.len());
    let covered: usize = parts.iter().map(|p| p.variables.len()).sum();
    assert_eq!(covered, program.a.ncols);
    // The parts' optimum is the whole program's: Clarabel on the program as one, here.
    let in_parts = musco::ocp::backend::clarabel::solve(&program, &problem.solver).unwrap();
    let whole = solve_whole(&program, problem.solver.tolerance);
    let relative = (in_parts.objective - whole).abs() / whole.abs();
    assert!(
        relative < 1e-8,
        "in parts {} whole {whole}",
        in_parts.objective
    );

    for file in [
        "walking-mocoinverse-convex.toml",
        "walking-mocoinverse.toml",
    ] {
        let outputs: Vec<Vec<Vec<u8>>> = [1, 2]
            .iter()
            .map(|threads| {
                let out = tempfile::tempdir().unwrap();
                let status = std::process::Command::new(env!("CARGO_BIN_EXE_musco"))
                    .env("RAYON_NUM_THREADS", threads.to_string())
                    .arg("solve")
                    .arg(root().join("problems").join(file))
                    .args(["--set", "mesh.final_time=0.8", "--out"])
                    .arg(out.path())
                    .output()
                    .unwrap();
                assert!(status.status.success(), "{file}: {status:?}");
                let mut names: Vec<PathBuf> = std::fs::read_dir(out.path())
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .filter(|p| p.extension().is_some_and(|e| e == "csv" || e == "sto"))
                    .collect();
                names.sort();
                assert_eq!(names.len(), 2, "{file}: {names:?}");
                names.iter().map(|p| std::fs::read(p).unwrap()).collect()
            })
            .collect();
        assert!(outputs[0] == outputs[1], "{file}: outputs differ");
    }
}

/// The objective Clarabel reaches on `program` solved as one (the adapter would split it).
fn solve_whole(program: &musco::ocp::transcription::program::ConicProgram, tolerance: f64) -> f64 {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
    use musco::ocp::transcription::program::{Cone, SparseColumns};
    let csc = |m: &SparseColumns| {
        CscMatrix::new(
            m.nrows,
            m.ncols,
            m.colptr.clone(),
            m.rowval.clone(),
            m.nzval.clone(),
        )
    };
    let cones: Vec<SupportedConeT<f64>> = program
        .cones
        .iter()
        .map(|c| match *c {
            Cone::Zero(n) => SupportedConeT::ZeroConeT(n),
            Cone::Nonnegative(n) => SupportedConeT::NonnegativeConeT(n),
            Cone::Power(alpha) => SupportedConeT::PowerConeT(alpha),
        })
        .collect();
    let settings = DefaultSettings {
        verbose: false,
        tol_feas: tolerance,
        tol_gap_abs: tolerance,
        tol_gap_rel: tolerance,
        ..DefaultSettings::default()
    };
    let (p, a) = (csc(&program.p), csc(&program.a));
    let mut solver = DefaultSolver::new(&p, &program.q, &a, &program.b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(
        solver.solution.status,
        clarabel::solver::SolverStatus::Solved
    );
    solver.solution.obj_val
}
