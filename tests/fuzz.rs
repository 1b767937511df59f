//! Issue 14's property/fuzz suite: the bundled problems, data sets and tables, mutated (see
//! `fuzz_support::mutate`), through every parser and library entry point the subcommands call.
//! Every case must end in a checked result or an error with a message, without a panic, within
//! `CASE_LIMIT`, under the memory limit. CI runs a few seconds per target with a fixed seed;
//! `MUSCO_FUZZ_SECONDS=3600 cargo test --release --test fuzz -- --nocapture` runs each target
//! for an hour (`docs/fuzzing.md`).

mod fuzz_support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use fuzz_support::harness::{fuzz, replay_found, Case, KnownPanic, Outcome, Target};
use fuzz_support::mutate::{element_block, mutate_bytes, mutate_table, mutate_toml, mutate_xml};
use fuzz_support::rng::Rng;

use musco::fit::series::{fit_table, SeriesOptions};
use musco::fit::ResidualKind;
use musco::huxley::HuxleyProblem;
use musco::io::dataset::{parse_force_velocity, ColumnSelection, ForceVelocityTable};
use musco::io::table::read_columns;
use musco::ocp::problem::kinematics::read_table;
use musco::ocp::problem::{load, load_with_overrides, Override};
use musco::ocp::transcription::convex::MeshData;
use musco::ocp::{Solution, SolveStatus};
use musco::sim::SimulationProblem;

/// Panics found in areas other engineers are changing (`src/cli`, `src/io/output.rs`,
/// `src/ocp/problem/*`, `src/ocp/study/*`), reported with their reproducer and counted rather
/// than failed on, until they are fixed there. Empty: none is known.
const KNOWN_PANICS: &[KnownPanic] = &[];

/// Loaded problems larger than this (mesh intervals × muscles) are skipped before solving, so
/// that a solve stays well within `CASE_LIMIT`.
const MAX_SOLVE_SIZE: usize = 2_000;
/// The same for nonlinear problems (sequential convex programming solves one conic program per
/// subproblem): the bundled compliant elbow is 300; a mutation of it at 253 intervals × 6
/// muscles used more than `CASE_LIMIT` of CPU time in its 15 subproblems.
const MAX_NONLINEAR_SOLVE_SIZE: usize = 600;
/// Sequential convex programming is capped at this many subproblems before solving (the
/// bundled compliant elbow needs 13 of about 0.3 s each; an infeasible mutation of it needs up
/// to 2 s each, at the conic iteration limit); a problem needing more ends with status
/// max-iterations, which is a checked outcome.
const MAX_SCP_ITERATIONS: usize = 15;
/// The conic programs' interior-point iterations are capped at this (the default limit).
const MAX_CONIC_ITERATIONS: u32 = 200;
/// Simulations needing more integration steps than this (duration / step, over all runs of a
/// sweep) are skipped before running.
const MAX_SIMULATION_STEPS: f64 = 2e6;
/// Cross-bridge problems with more grid-cell updates than this (cells × (transient steps +
/// 100 per steady point and snapshot)) are skipped before running.
const MAX_CROSSBRIDGE_WORK: f64 = 5e7;

/// Cross-bridge problems with a number of magnitude below this (other than 0) are skipped
/// before running: rates of 1e-300 s⁻¹ make the distribution subnormal, and the run ~100×
/// slower (1e-100: 1.1 s, 1e-300: over 16 s of CPU for `huxley_isotonic.toml`; reported in
/// `docs/fuzzing.md`, not fixed).
const MIN_CROSSBRIDGE_MAGNITUDE: f64 = 1e-100;

/// The bundled inputs, read once: (file name, text).
struct Bundled {
    solve: Vec<(String, String)>,
    simulate: Vec<(String, String)>,
    huxley: Vec<(String, String)>,
    datasets: Vec<(String, String)>,
}

fn bundled() -> &'static Bundled {
    static BUNDLED: OnceLock<Bundled> = OnceLock::new();
    BUNDLED.get_or_init(|| {
        let read = |dir: &str, ext: &str| -> Vec<(String, String)> {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
            let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == ext))
                .collect();
            files.sort();
            files
                .iter()
                .map(|p| {
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    (name, std::fs::read_to_string(p).unwrap())
                })
                .collect()
        };
        let problems = read("problems", "toml");
        let of_kind = |marker: &str| -> Vec<(String, String)> {
            problems
                .iter()
                .filter(|(_, text)| text.lines().any(|l| l.trim() == marker))
                .cloned()
                .collect()
        };
        let bundled = Bundled {
            solve: of_kind("[mesh]"),
            simulate: of_kind("[simulation]"),
            huxley: of_kind("[rates]"),
            datasets: read("datasets", "csv"),
        };
        let sorted = bundled.solve.len() + bundled.simulate.len() + bundled.huxley.len();
        assert_eq!(
            sorted,
            problems.len(),
            "every bundled problem is of one kind"
        );
        bundled
    })
}

fn message(error: musco::Error) -> Outcome {
    Outcome::Refused(error.to_string())
}

fn case(files: Vec<(String, Vec<u8>)>, what: Vec<String>) -> Case {
    Case {
        files,
        options: (),
        what,
    }
}

/// A bundled problem, mutated harshly (most cases) or mildly.
fn mutated_problem(rng: &mut Rng, pool: &[(String, String)], harsh: f64) -> Case {
    let (name, text) = rng.pick(pool);
    let harsh = rng.chance(harsh);
    let (bytes, mut what) = mutate_toml(rng, text, harsh);
    what.insert(0, name.clone());
    case(vec![("problem.toml".into(), bytes)], what)
}

// ---------------------------------------------------------------------------------------
// The problem loaders and `--set`.

/// A loaded problem must pass its own validation again.
fn revalidated(problem: &musco::ocp::problem::Problem) -> Result<Outcome, String> {
    problem
        .validate()
        .map(|()| Outcome::Accepted)
        .map_err(|e| format!("a loaded problem fails its own validation: {e}"))
}

fn generate_problem(rng: &mut Rng) -> Case {
    let all = bundled();
    // One case in ten is a simulate or huxley file given to the solve loader.
    let pool = match rng.below(10) {
        0 => &all.simulate,
        1 => &all.huxley,
        _ => &all.solve,
    };
    mutated_problem(rng, pool, 1.0)
}

fn execute_problem(dir: &Path, _: &Case) -> Result<Outcome, String> {
    match load(&dir.join("problem.toml")) {
        Ok(problem) => revalidated(&problem),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn ocp_problem_loader() {
    fuzz(
        Target {
            name: "ocp_problem_loader",
            generate: generate_problem,
            execute: execute_problem,
        },
        KNOWN_PANICS,
    );
}

/// Dotted keys of a document as `--set` spells them (`mesh.intervals`, `muscles[2].weight`).
fn dotted_keys(value: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    match value {
        toml::Value::Table(table) => {
            for (key, child) in table {
                let path = if prefix.is_empty() {
                    key.clone()
                } else {
                    format!("{prefix}.{key}")
                };
                out.push(path.clone());
                dotted_keys(child, &path, out);
            }
        }
        toml::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                let path = format!("{prefix}[{i}]");
                if child.is_table() {
                    dotted_keys(child, &path, out);
                } else {
                    out.push(path);
                }
            }
        }
        _ => {}
    }
}

fn generate_override(rng: &mut Rng) -> Case {
    let (name, text) = rng.pick(&bundled().solve);
    let root = toml::Value::Table(text.parse::<toml::Table>().unwrap());
    let mut keys = Vec::new();
    dotted_keys(&root, "", &mut keys);
    keys.extend(
        [
            "",
            ".",
            "a..b",
            "muscles[99].weight",
            "muscles[-1].weight",
            "mesh.intervals.x",
        ]
        .map(String::from),
    );
    if let Some(muscle) = text.lines().find_map(|l| l.strip_prefix("name = \"")) {
        let muscle = muscle.trim_end_matches('"');
        keys.push(format!("muscles.{muscle}.model.max_isometric_force"));
        keys.push(format!("muscles.{muscle}.activation.time_constant"));
    }
    let key = rng.pick(&keys).clone();
    let value = rng
        .pick(&[
            "nan",
            "inf",
            "-inf",
            "0",
            "-1",
            "1e308",
            "1e-308",
            "5e-324",
            "9223372036854775807",
            "99999999999999999999",
            "\"x\"",
            "\"\"",
            "true",
            "[]",
            "[1, 2]",
            "[nan]",
            "{}",
            "{ kind = \"x\" }",
            "1.5",
            "3",
            "\"hermite-simpson\"",
            "'",
            "\"unterminated",
            "=",
            "1e6",
            "1e9",
            "",
        ])
        .to_string();
    let mut text = format!("{key}={value}");
    let mut what = vec![name.clone()];
    if rng.chance(0.2) {
        let mut bytes = text.into_bytes();
        what.push(mutate_bytes(rng, &mut bytes));
        text = String::from_utf8_lossy(&bytes).into_owned();
    }
    what.push(format!("--set {text}"));
    case(
        vec![
            ("set.txt".into(), text.into_bytes()),
            ("problem.toml".into(), bundled_text(&bundled().solve, name)),
        ],
        what,
    )
}

fn bundled_text(pool: &[(String, String)], name: &str) -> Vec<u8> {
    pool.iter()
        .find(|(n, _)| n == name)
        .map(|(_, t)| t.clone().into_bytes())
        .unwrap()
}

fn execute_override(dir: &Path, case: &Case) -> Result<Outcome, String> {
    let text = String::from_utf8_lossy(&case.files[0].1).into_owned();
    let set = match Override::parse(&text) {
        Ok(set) => set,
        Err(e) => return Ok(message(e)),
    };
    match load_with_overrides(&dir.join("problem.toml"), &[set]) {
        Ok(problem) => revalidated(&problem),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn override_parse_and_load() {
    fuzz(
        Target {
            name: "override_parse_and_load",
            generate: generate_override,
            execute: execute_override,
        },
        KNOWN_PANICS,
    );
}

/// `twitch.toml` driven by a (mutated) excitation table instead of its pulse.
fn twitch_with_table(rng: &mut Rng) -> Case {
    let twitch = String::from_utf8(bundled_text(&bundled().simulate, "twitch.toml")).unwrap();
    let pulse = "[excitation]\nkind = \"pulse\"\nstart = 0.01\nwidth = 0.005\n";
    assert!(twitch.contains(pulse));
    let problem = twitch.replace(
        pulse,
        "[excitation]\nkind = \"table\"\nfile = \"excitation.csv\"\n",
    );
    let harsh = rng.chance(0.8);
    let (table, mut what) = mutate_table(rng, &excitation_table(), harsh);
    what.insert(0, "twitch.toml with excitation.csv".into());
    case(
        vec![
            ("problem.toml".into(), problem.into_bytes()),
            ("excitation.csv".into(), table),
        ],
        what,
    )
}

fn generate_simulation_problem(rng: &mut Rng) -> Case {
    if rng.chance(0.2) {
        twitch_with_table(rng)
    } else {
        mutated_problem(rng, &bundled().simulate, 1.0)
    }
}

fn execute_simulation_problem(dir: &Path, _: &Case) -> Result<Outcome, String> {
    match SimulationProblem::load(&dir.join("problem.toml")).and_then(|p| p.runs()) {
        Ok(runs) if runs.is_empty() => Err("a loaded simulation problem has no run".into()),
        Ok(_) => Ok(Outcome::Accepted),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn simulation_problem_loader() {
    fuzz(
        Target {
            name: "simulation_problem_loader",
            generate: generate_simulation_problem,
            execute: execute_simulation_problem,
        },
        KNOWN_PANICS,
    );
}

fn load_huxley(path: &Path) -> musco::Result<HuxleyProblem> {
    musco::io::problem_file::load::<HuxleyProblem>(path)
}

fn execute_huxley_problem(dir: &Path, _: &Case) -> Result<Outcome, String> {
    let problem = match load_huxley(&dir.join("problem.toml")) {
        Ok(p) => p,
        Err(e) => return Ok(message(e)),
    };
    // What `huxley::run` checks before it computes.
    let checked = problem
        .steady
        .validate("steady")
        .and_then(|()| match &problem.transient {
            Some(t) => t.validate("transient"),
            None => Ok(()),
        });
    Ok(match checked {
        Ok(()) => Outcome::Accepted,
        Err(e) => message(e),
    })
}

#[test]
fn huxley_problem_loader() {
    fuzz(
        Target {
            name: "huxley_problem_loader",
            generate: |rng| mutated_problem(rng, &bundled().huxley, 1.0),
            execute: execute_huxley_problem,
        },
        KNOWN_PANICS,
    );
}

// ---------------------------------------------------------------------------------------
// Data sets and tables.

/// How `datasets/README.md` fits each bundled data set: (file prefix, selection, options).
fn recipe(file: &str) -> (ColumnSelection, SeriesOptions) {
    let mut selection = ColumnSelection::default();
    let mut options = SeriesOptions::default();
    let set = |s: &str| Some(s.to_string());
    match file.split('_').next().unwrap_or_default() {
        "baratta" => {
            selection.force = set("load_kg");
            selection.velocity = set("velocity_mid_cm_per_s");
            options.fit.residuals = ResidualKind::Velocity;
        }
        "brown" if file.contains("eccentric") => {
            options.shortening_negative = true;
            options.eccentric = true;
            options.fit.fixed_f0 = Some(1.0);
        }
        "brown" => options.shortening_negative = true,
        "fontana" => selection.series = set("series"),
        "holzer" => {
            selection.velocity = set("gm_fascicle_velocity_mm_per_s");
            selection.series = set("participant");
        }
        "joyce" => {
            selection.series = set("stim_rate_pps");
            options.shortening_negative = true;
            options.eccentric = true;
        }
        "mashima" => {
            selection.series = set("curve");
            selection.filters = vec![("method".into(), "isotonic_shortening".into())];
            options.fit.residuals = ResidualKind::Velocity;
        }
        "scott" => {
            options.shortening_negative = true;
            options.eccentric = true;
        }
        "vanderzee" => {
            selection.force = set("torque_N_m");
            options.fit.fixed_f0 = Some(259.426);
            options.eccentric = true;
        }
        _ => {}
    }
    (selection, options)
}

/// The header cells of a CSV text (its first line that is not a comment).
fn header_cells(text: &str) -> Vec<String> {
    text.lines()
        .find(|l| !l.starts_with('#'))
        .map(|l| l.split(',').map(|c| c.trim().to_string()).collect())
        .unwrap_or_default()
}

/// How a data set is read and fitted.
type FitCall = (ColumnSelection, SeriesOptions);

/// A data set (mutated), its recipe and, sometimes, other options.
fn generate_dataset(rng: &mut Rng, harsh: f64) -> Case<FitCall> {
    let (name, text) = rng.pick(&bundled().datasets);
    let harsh = rng.chance(harsh);
    let (bytes, mut what) = mutate_table(rng, text, harsh);
    let (mut selection, mut options) = recipe(name);
    let columns = header_cells(text);
    if rng.chance(0.3) && !columns.is_empty() {
        let column = rng.pick(&columns).clone();
        match rng.below(5) {
            0 => selection.velocity = Some(column),
            1 => selection.force = Some(column),
            2 => selection.series = Some(column),
            3 => selection.weights = Some(column),
            _ => selection.filters.push((column, "1".into())),
        }
    }
    if rng.chance(0.3) {
        options.shortening_negative = !options.shortening_negative;
    }
    if rng.chance(0.2) {
        options.eccentric = !options.eccentric;
    }
    if rng.chance(0.3) {
        options.fit.residuals = *rng.pick(&[
            ResidualKind::Force,
            ResidualKind::Velocity,
            ResidualKind::Orthogonal,
        ]);
    }
    if rng.chance(0.1) {
        options.fit.fixed_f0 = Some(*rng.pick(&[1.0, 300.0, 1e-9, 1e12]));
    }
    if rng.chance(0.1) {
        options.fit.max_iterations = *rng.pick(&[1, 2, 10]);
    }
    if rng.chance(0.05) {
        options.bootstrap = Some((20, rng.next_u64()));
    }
    what.insert(0, format!("{name}: {selection:?} {options:?}"));
    Case {
        files: vec![("data.csv".into(), bytes)],
        options: (selection, options),
        what,
    }
}

fn read_dataset(dir: &Path, case: &Case<FitCall>) -> musco::Result<ForceVelocityTable> {
    parse_force_velocity(&dir.join("data.csv"), &case.files[0].1, &case.options.0)
}

/// What the reader promises of a table it accepts: equal lengths, finite numbers.
fn check_dataset(table: &ForceVelocityTable) -> Result<(), String> {
    for series in &table.series {
        let n = series.velocity.len();
        let weights = series.weights.as_ref().map_or(n, Vec::len);
        if series.force.len() != n || series.lines.len() != n || weights != n {
            return Err(format!(
                "series {:?}: columns of unequal length",
                series.label
            ));
        }
        let values = series.velocity.iter().chain(&series.force);
        if let Some(x) = values
            .chain(series.weights.iter().flatten())
            .find(|x| !x.is_finite())
        {
            return Err(format!("series {:?}: accepted the value {x}", series.label));
        }
    }
    Ok(())
}

fn execute_dataset(dir: &Path, case: &Case<FitCall>) -> Result<Outcome, String> {
    match read_dataset(dir, case) {
        Ok(table) => check_dataset(&table).map(|()| Outcome::Accepted),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn dataset_reader() {
    fuzz(
        Target {
            name: "dataset_reader",
            generate: |rng| generate_dataset(rng, 1.0),
            execute: execute_dataset,
        },
        KNOWN_PANICS,
    );
}

/// The elbow's motion (θ = 65° − 35°·cos 2πt) sampled over 0–1.2 s, as CSV or `.sto`.
fn motion_table(storage: bool) -> String {
    let rows = 61;
    let mut text = if storage {
        format!(
            "elbow motion\nversion=1\nnRows={rows}\nnColumns=2\ninDegrees=yes\nendheader\n\
             time\telbow_flexion\n"
        )
    } else {
        "# elbow motion [deg]\ntime,elbow_flexion\n".to_string()
    };
    let sep = if storage { '\t' } else { ',' };
    for i in 0..rows {
        let t = 1.2 * i as f64 / (rows - 1) as f64;
        let angle = 65.0 - 35.0 * (2.0 * std::f64::consts::PI * t).cos();
        text.push_str(&format!("{t:.6}{sep}{angle:.6}\n"));
    }
    text
}

/// A twitch-like excitation: a 5 ms pulse at 10 ms, then rest.
fn excitation_table() -> String {
    "time,excitation\n0,0\n0.01,0\n0.0101,1\n0.015,1\n0.0151,0\n0.5,0\n".to_string()
}

/// `elbow_effort.toml` with its kinematics from `motion.csv` or `motion.sto` (mutated).
fn elbow_with_table(rng: &mut Rng, harsh: bool) -> Case {
    let storage = rng.chance(0.5);
    let file = if storage { "motion.sto" } else { "motion.csv" };
    let elbow = String::from_utf8(bundled_text(&bundled().solve, "elbow_effort.toml")).unwrap();
    let formula = "[kinematics]\nkind = \"fourier\"          # θ = 65° − 35°·cos(2πt/1 s)\n\
                   period = 1.0\nmean = 65.0\ncosine = [-35.0]\n";
    assert!(elbow.contains(formula));
    let problem = elbow.replace(
        formula,
        &format!("[kinematics]\nkind = \"table\"\nfile = \"{file}\"\ncolumn = \"elbow_flexion\"\n"),
    );
    let (table, mut what) = mutate_table(rng, &motion_table(storage), harsh);
    what.insert(0, format!("elbow_effort.toml with {file}"));
    case(
        vec![
            (file.into(), table),
            ("problem.toml".into(), problem.into_bytes()),
        ],
        what,
    )
}

fn generate_table(rng: &mut Rng) -> Case {
    if rng.chance(0.25) {
        let (table, what) = mutate_table(rng, &excitation_table(), true);
        case(vec![("excitation.csv".into(), table)], what)
    } else {
        elbow_with_table(rng, true)
    }
}

/// What `read_table` promises: equal lengths, finite values, strictly increasing times.
fn check_table(times: &[f64], values: &[f64]) -> Result<(), String> {
    if times.len() != values.len() {
        return Err(format!("{} times but {} values", times.len(), values.len()));
    }
    if let Some(x) = times.iter().chain(values).find(|x| !x.is_finite()) {
        return Err(format!("accepted the value {x}"));
    }
    if let Some(w) = times.windows(2).find(|w| w[1] <= w[0]) {
        return Err(format!("accepted times {} then {}", w[0], w[1]));
    }
    Ok(())
}

fn execute_table(dir: &Path, case: &Case) -> Result<Outcome, String> {
    let file = dir.join(&case.files[0].0);
    if case.files.len() == 1 {
        let names = ["time".to_string(), "excitation".to_string()];
        return match read_columns(&file, &[&names[0], &names[1]]) {
            Ok(columns) if columns.len() != 2 => {
                Err(format!("{} columns for 2 names", columns.len()))
            }
            Ok(columns) if columns[0].len() != columns[1].len() => {
                Err("columns of unequal length".into())
            }
            Ok(columns) => match columns.iter().flatten().find(|x| !x.is_finite()) {
                Some(x) => Err(format!("accepted the value {x}")),
                None => Ok(Outcome::Accepted),
            },
            Err(e) => Ok(message(e)),
        };
    }
    let columns = match read_table(&file, "time", "elbow_flexion") {
        Ok(columns) => columns,
        Err(e) => return Ok(message(e)),
    };
    check_table(&columns.times, &columns.values)?;
    // The problem that refers to it: the spline fit and the table's coverage of the mesh.
    match load(&dir.join("problem.toml")) {
        Ok(problem) => revalidated(&problem),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn table_readers() {
    fuzz(
        Target {
            name: "table_readers",
            generate: generate_table,
            execute: execute_table,
        },
        KNOWN_PANICS,
    );
}

// ---------------------------------------------------------------------------------------
// The OpenSim readers: a model, its function-based paths, IK coordinates, ID forces.

/// The bundled walking problem's inputs (`problems/walking-mocoinverse-convex.toml` and the
/// four files it names), read once: (name in a case, text), the problem file first.
fn walking_inputs() -> &'static [(String, String)] {
    static INPUTS: OnceLock<Vec<(String, String)>> = OnceLock::new();
    INPUTS.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let read = |path: &str| std::fs::read_to_string(root.join(path)).unwrap();
        let files = [
            ("model.osim", "subject_walk_scaled.osim"),
            ("paths.xml", "subject_walk_scaled_FunctionBasedPathSet.xml"),
            ("coordinates.sto", "coordinates.sto"),
            ("id.sto", "id_walk.sto"),
        ];
        let mut problem = read("problems/walking-mocoinverse-convex.toml");
        let mut inputs = Vec::new();
        for (local, bundled) in files {
            let reference = format!("../datasets/opensim-walking/{bundled}");
            assert!(problem.contains(&reference), "{reference}");
            problem = problem.replace(&reference, local);
            inputs.push((
                local.to_string(),
                read(&format!("datasets/opensim-walking/{bundled}")),
            ));
        }
        inputs.insert(0, ("problem.toml".to_string(), problem));
        inputs
    })
}

/// The walking problem with one of its OpenSim files mutated (the model most often), the
/// mutated file first.
fn generate_opensim(rng: &mut Rng) -> Case {
    let inputs = walking_inputs();
    let target = match rng.below(20) {
        0..=6 => 1,
        7..=12 => 2,
        13..=16 => 3,
        _ => 4,
    };
    let (name, text) = &inputs[target];
    let (bytes, mut what) = if name.ends_with(".sto") {
        let harsh = rng.chance(0.7);
        mutate_table(rng, text, harsh)
    } else {
        mutate_xml(rng, text)
    };
    what.insert(0, name.clone());
    let mut files = vec![(name.clone(), bytes)];
    files.extend(
        inputs
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != target)
            .map(|(_, (n, t))| (n.clone(), t.clone().into_bytes())),
    );
    case(files, what)
}

/// Loads the problem and evaluates its mesh data (path lengths, speeds and moment arms from
/// the polynomials, splines of the coordinates and forces): finite wherever accepted.
fn execute_opensim(dir: &Path, _: &Case) -> Result<Outcome, String> {
    let problem = match load(&dir.join("problem.toml")) {
        Ok(p) => p,
        Err(e) => return Ok(message(e)),
    };
    revalidated(&problem)?;
    let data = match MeshData::new(&problem) {
        Ok(data) => data,
        Err(e) => return Ok(message(e)),
    };
    let mut series: Vec<(&str, &[f64])> = Vec::new();
    for c in &data.coordinates {
        series.extend([
            ("value", &c.value[..]),
            ("speed", &c.speed[..]),
            ("required", &c.required[..]),
            ("passive", &c.passive[..]),
        ]);
    }
    for m in &data.muscles {
        series.extend([
            ("length", &m.length[..]),
            ("velocity", &m.velocity[..]),
            ("active force", &m.active_force[..]),
            ("passive force", &m.passive_force[..]),
        ]);
        series.extend(m.moment_arms.iter().map(|(_, r)| ("moment arm", &r[..])));
    }
    match series
        .iter()
        .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
    {
        Some((name, _)) => Err(format!("accepted, with a non-finite {name} on the mesh")),
        None => Ok(Outcome::Accepted),
    }
}

#[test]
fn xml_element_blocks_end_at_their_own_end_tags() {
    let text = "<a><b x=\"1\">t</b><b/><a>n</a></a>";
    let block = |start: usize| element_block(text, start).map(|(a, b)| &text[a..b]);
    assert_eq!(block(0), Some(text));
    assert_eq!(block(3), Some("<b x=\"1\">t</b>"));
    assert_eq!(block(17), Some("<b/>"));
    assert_eq!(block(21), Some("<a>n</a>"));
    assert_eq!(element_block("<a><a>", 0), None);
}

#[test]
fn opensim_readers() {
    fuzz(
        Target {
            name: "opensim_readers",
            generate: generate_opensim,
            execute: execute_opensim,
        },
        KNOWN_PANICS,
    );
}

// ---------------------------------------------------------------------------------------
// The entry points: solve, simulate, huxley, fit.

/// What a solution must be: finite wherever it says solved.
fn check_solution(solution: &Solution) -> Result<(), String> {
    let solved = matches!(
        solution.status,
        SolveStatus::Solved | SolveStatus::SolvedInaccurate
    );
    if !solved {
        return Ok(());
    }
    let scalars = [
        ("objective", solution.objective),
        ("max_defect", solution.max_defect),
        ("max_moment_error", solution.max_moment_error),
        ("max_bound_violation", solution.max_bound_violation),
        ("final_time", solution.final_time.value),
    ];
    if let Some((name, x)) = scalars.iter().find(|(_, x)| !x.is_finite()) {
        return Err(format!("{}: {name} = {x}", solution.status.name()));
    }
    let mut series: Vec<(&str, &[f64])> = vec![("times", &solution.times)];
    for c in &solution.coordinates {
        series.push(("required", &c.required));
        series.push(("produced", &c.produced));
    }
    for m in &solution.muscles {
        series.push(("excitation", &m.excitation));
        series.push(("force", &m.force));
        series.push(("fiber_length", &m.fiber_length));
        series.extend(m.states.iter().map(|s| ("state", s.as_slice())));
    }
    for (name, values) in series {
        if let Some(x) = values.iter().find(|x| !x.is_finite()) {
            return Err(format!("{}: {name} contains {x}", solution.status.name()));
        }
    }
    Ok(())
}

fn generate_solve(rng: &mut Rng) -> Case {
    match rng.below(10) {
        0 => elbow_with_table(rng, false),
        _ => mutated_problem(rng, &bundled().solve, 0.3),
    }
}

fn execute_solve(dir: &Path, _: &Case) -> Result<Outcome, String> {
    let mut problem = match load(&dir.join("problem.toml")) {
        Ok(p) => p,
        Err(e) => return Ok(message(e)),
    };
    let solver = &mut problem.solver;
    solver.scp.max_iterations = solver.scp.max_iterations.min(MAX_SCP_ITERATIONS);
    solver.max_iterations = solver.max_iterations.min(MAX_CONIC_ITERATIONS);
    let size = problem.intervals * problem.muscles.len();
    let limit = if problem.is_nonlinear() {
        MAX_NONLINEAR_SOLVE_SIZE
    } else {
        MAX_SOLVE_SIZE
    };
    if size > limit {
        return Ok(Outcome::Skipped);
    }
    match musco::solve(&problem) {
        Ok(solution) => check_solution(&solution).map(|()| Outcome::Accepted),
        Err(e) => Ok(message(e)),
    }
}

#[test]
fn solve_entry_point() {
    fuzz(
        Target {
            name: "solve_entry_point",
            generate: generate_solve,
            execute: execute_solve,
        },
        KNOWN_PANICS,
    );
}

fn execute_simulate(dir: &Path, _: &Case) -> Result<Outcome, String> {
    let problem = match SimulationProblem::load(&dir.join("problem.toml")) {
        Ok(p) => p,
        Err(e) => return Ok(message(e)),
    };
    let runs = match problem.runs() {
        Ok(runs) => runs,
        Err(e) => return Ok(message(e)),
    };
    let steps: f64 = runs
        .iter()
        .map(|r| r.simulation.settings.duration / r.simulation.settings.step)
        .sum();
    if steps > MAX_SIMULATION_STEPS {
        return Ok(Outcome::Skipped);
    }
    for run in &runs {
        let result = match run.simulation.run() {
            Ok(result) => result,
            Err(e) => return Ok(message(e)),
        };
        let s = &result.summary;
        let numbers = [
            s.peak_force,
            s.time_to_peak,
            s.final_force,
            s.final_fiber_length,
            result.step_change,
        ];
        if result.trajectory.samples.is_empty() {
            return Err(format!("{}: no samples", run.label));
        }
        if let Some(x) = numbers.iter().find(|x| !x.is_finite()) {
            return Err(format!("{}: the summary has {x}", run.label));
        }
    }
    Ok(Outcome::Accepted)
}

#[test]
fn simulate_entry_point() {
    fuzz(
        Target {
            name: "simulate_entry_point",
            generate: |rng| {
                if rng.chance(0.1) {
                    twitch_with_table(rng)
                } else {
                    mutated_problem(rng, &bundled().simulate, 0.3)
                }
            },
            execute: execute_simulate,
        },
        KNOWN_PANICS,
    );
}

/// Whether a TOML document holds a number x ≠ 0 with |x| < [`MIN_CROSSBRIDGE_MAGNITUDE`].
fn has_tiny_number(bytes: &[u8]) -> bool {
    fn tiny(value: &toml::Value) -> bool {
        match value {
            toml::Value::Float(x) => *x != 0.0 && x.abs() < MIN_CROSSBRIDGE_MAGNITUDE,
            toml::Value::Array(items) => items.iter().any(tiny),
            toml::Value::Table(table) => table.values().any(tiny),
            _ => false,
        }
    }
    let text = String::from_utf8_lossy(bytes);
    text.parse::<toml::Table>()
        .is_ok_and(|table| table.values().any(tiny))
}

fn execute_huxley(dir: &Path, case: &Case) -> Result<Outcome, String> {
    let problem = match load_huxley(&dir.join("problem.toml")) {
        Ok(p) => p,
        Err(e) => return Ok(message(e)),
    };
    let grid = &problem.grid;
    let cells = (grid.x_max - grid.x_min) / grid.cell_width;
    let steady = (problem.steady.points + problem.steady.lengthening_points) as f64
        + problem.snapshot_velocities.len() as f64;
    let steps = problem
        .transient
        .as_ref()
        .map_or(0.0, |t| t.duration / t.time_step);
    let work = cells * (steps + 100.0 * steady);
    if has_tiny_number(&case.files[0].1) {
        return Ok(Outcome::Skipped);
    }
    // NaN work (a NaN width) is left to the model's validation.
    if work > MAX_CROSSBRIDGE_WORK {
        return Ok(Outcome::Skipped);
    }
    let report = match musco::huxley::run(&problem) {
        Ok(report) => report,
        Err(e) => return Ok(message(e)),
    };
    for p in &report.curve.points {
        let numbers = [p.normalized_velocity, p.normalized_force, p.force];
        if let Some(x) = numbers.iter().find(|x| !x.is_finite()) {
            return Err(format!("a steady point has {x}"));
        }
    }
    let c = report.hill_fit.constants;
    if ![c.a, c.b, c.f0].iter().all(|x| x.is_finite()) {
        return Err(format!("the implied Hill constants are {c:?}"));
    }
    Ok(Outcome::Accepted)
}

#[test]
fn huxley_entry_point() {
    fuzz(
        Target {
            name: "huxley_entry_point",
            generate: |rng| mutated_problem(rng, &bundled().huxley, 0.3),
            execute: execute_huxley,
        },
        KNOWN_PANICS,
    );
}

/// What `docs/fitting.md` ("No usable fit") promises of a fit it returns: finite constants
/// and sum of squares, a ≥ 0, b > 0, F0 > 0, and finite standard errors unless a constant sits
/// at its bound or no degree of freedom is left.
fn check_fit(fit: &musco::fit::HillFit) -> Result<(), String> {
    let c = fit.constants;
    let shown = || {
        format!(
            "constants {c:?}, ssr {}, standard errors {:?}",
            fit.ssr, fit.standard_errors
        )
    };
    if ![c.a, c.b, c.f0, fit.ssr].iter().all(|x| x.is_finite())
        || c.a < 0.0
        || c.b <= 0.0
        || c.f0 <= 0.0
    {
        return Err(format!("a fit with {}", shown()));
    }
    let at_bound = fit.identifiability.at_bound.iter().any(|&b| b);
    let free = [true, true, !fit.fixed_f0];
    let unknown = free
        .iter()
        .zip(&fit.standard_errors)
        .any(|(&f, se)| f && !se.is_finite());
    if unknown && !at_bound && fit.identifiability.degrees_of_freedom > 0 {
        return Err(format!(
            "a fit away from its bounds without standard errors: {}",
            shown()
        ));
    }
    Ok(())
}

fn execute_fit(dir: &Path, case: &Case<FitCall>) -> Result<Outcome, String> {
    let table = match read_dataset(dir, case) {
        Ok(table) => table,
        Err(e) => return Ok(message(e)),
    };
    let reports = fit_table(&table, &case.options.1);
    if reports.is_empty() {
        return Err("no report for an accepted table".into());
    }
    let mut failed = Vec::new();
    for report in &reports {
        match &report.fit {
            Ok(fit) => check_fit(fit).map_err(|e| format!("{}: {e}", report.label()))?,
            Err(reason) if reason.trim().is_empty() => {
                return Err(format!("{}: failed without a reason", report.label()))
            }
            Err(reason) => failed.push(reason.clone()),
        }
    }
    Ok(if failed.len() == reports.len() {
        Outcome::Refused(failed.join("; "))
    } else {
        Outcome::Accepted
    })
}

#[test]
fn fit_entry_point() {
    fuzz(
        Target {
            name: "fit_entry_point",
            generate: |rng| generate_dataset(rng, 0.3),
            execute: execute_fit,
        },
        KNOWN_PANICS,
    );
}

// ---------------------------------------------------------------------------------------
// Inputs the fuzzer once failed on, fixed since, kept in `tests/fuzz_support/found/`.

fn found(file: &str, as_name: &str) -> Case {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_support/found")
        .join(file);
    case(
        vec![(as_name.into(), std::fs::read(&path).unwrap())],
        vec![file.into()],
    )
}

#[test]
fn found_cases_stay_fixed() {
    let simulate = || Target {
        name: "simulate_entry_point",
        generate: |_| unreachable!(),
        execute: execute_simulate,
    };
    replay_found(
        simulate(),
        found("simulate-passive-force-overflow.toml", "problem.toml"),
    );
}
