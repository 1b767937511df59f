//! Muscle paths from OpenSim's MuscleAnalysis tables (`musco::opensim::path_tables`) against
//! the tables OpenSim 4.6 itself wrote for the walking model's wrapping `GeometryPath`s
//! (`tests/data/opensim-walking/walk_MuscleAnalysis_*.sto`, eight muscles of the right leg,
//! 1131 times; `export_muscle_analysis.py`, provenance in `tests/data/README.md`), over the
//! motion MocoInverse prescribes (`mocoinverse_coordinates.sto` through
//! `musco::opensim::motion`), and the errors of bad tables.

use std::path::{Path, PathBuf};

use musco::opensim::model::Model;
use musco::opensim::motion::{Motion, TimeWindow};
use musco::opensim::muscle_paths::MusclePaths;
use musco::opensim::path_tables::{MuscleAnalysisTables, TableGeometry};
use musco::opensim::paths::{FunctionBasedPathSet, MuscleGeometry};

const WINDOW: TimeWindow = TimeWindow {
    start: 0.48,
    end: 1.61,
};

/// The muscles of the tables.
const MUSCLES: [&str; 8] = [
    "soleus_r",
    "tibant_r",
    "vasint_r",
    "bfsh_r",
    "glmax1_r",
    "gasmed_r",
    "recfem_r",
    "semiten_r",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn vectors(file: &str) -> PathBuf {
    root().join("tests/data/opensim-walking").join(file)
}

const LENGTH: &str = "walk_MuscleAnalysis_Length.sto";

/// The moment-arm files OpenSim wrote, by coordinate.
const COORDINATES: [&str; 7] = [
    "ankle_angle_r",
    "hip_adduction_r",
    "hip_flexion_l",
    "hip_flexion_r",
    "hip_rotation_r",
    "knee_angle_r",
    "knee_angle_r_beta",
];

fn moment_arm_file(coordinate: &str) -> String {
    format!("walk_MuscleAnalysis_MomentArm_{coordinate}.sto")
}

/// exampleMocoInverse's model, mtp joints welded; with `only_tabled`, just the tables' muscles.
fn model(only_tabled: bool) -> Model {
    let mut model =
        Model::read(&root().join("datasets/opensim-walking/subject_walk_scaled.osim")).unwrap();
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    if only_tabled {
        model.muscles.retain(|m| MUSCLES.contains(&m.name.as_str()));
    }
    model
}

fn free_names(model: &Model) -> Vec<String> {
    model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect()
}

/// The motion MocoInverse prescribes (the table the MuscleAnalysis states were set from).
fn motion(model: &Model) -> Motion {
    let names = free_names(model);
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let is_rotational = |name: &str| !matches!(name, "pelvis_tx" | "pelvis_ty" | "pelvis_tz");
    Motion::read(
        &vectors("mocoinverse_coordinates.sto"),
        &refs,
        &is_rotational,
        WINDOW,
    )
    .unwrap()
}

/// The free coordinates with a table (the five the muscles cross, and hip_flexion_l).
const TABLED: [&str; 6] = [
    "hip_flexion_r",
    "hip_adduction_r",
    "hip_rotation_r",
    "knee_angle_r",
    "ankle_angle_r",
    "hip_flexion_l",
];

/// The tables' geometry, the free coordinates without a table but those in `tabled` named
/// uncrossed.
fn geometry_with(folder: &Path, tabled: &[&str]) -> musco::Result<TableGeometry> {
    let model = model(true);
    let names = free_names(&model);
    let uncrossed: Vec<&str> = names
        .iter()
        .map(String::as_str)
        .filter(|c| !tabled.contains(c))
        .collect();
    let tables = MuscleAnalysisTables::read(&folder.join(LENGTH))?;
    TableGeometry::new(&model, &tables, WINDOW, &uncrossed)
}

fn geometry_from(folder: &Path) -> musco::Result<TableGeometry> {
    geometry_with(folder, &TABLED)
}

/// A table parsed independently of musco: labels after `time`, and rows (time first).
fn parse(file: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let labels = lines
        .next()
        .unwrap()
        .split('\t')
        .skip(1)
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    (labels, rows)
}

/// A copy of the tables in a fresh folder, without the files `leave_out`, each file's text
/// passed through `edit(file name, text)`.
fn copy(leave_out: &[&str], edit: &dyn Fn(&str, String) -> String) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let files =
        std::iter::once(LENGTH.to_string()).chain(COORDINATES.iter().map(|c| moment_arm_file(c)));
    for file in files.filter(|f| !leave_out.contains(&f.as_str())) {
        let text = std::fs::read_to_string(vectors(&file)).unwrap();
        std::fs::write(dir.path().join(&file), edit(&file, text)).unwrap();
    }
    dir
}

fn error_of(folder: &Path) -> String {
    geometry_from(folder).unwrap_err().to_string()
}

#[test]
fn the_splines_reproduce_the_tables_at_their_own_times() {
    let model = model(true);
    let paths = MusclePaths::Tables(geometry_from(&vectors("")).unwrap());
    let free = free_names(&model);
    let names = paths.muscle_names().to_vec();
    let speeds = vec![0.0; paths.free_coordinate_count()];
    let mut worst = 0.0f64;
    let mut compared = 0;
    let mut check =
        |file: &str, value_of: &dyn Fn(usize, &musco::opensim::paths::PathState) -> f64| {
            let (labels, rows) = parse(&vectors(file));
            for (m, name) in names.iter().enumerate() {
                let column = labels.iter().position(|l| l == name).unwrap();
                let peak = rows.iter().map(|r| r[column + 1].abs()).fold(0.0, f64::max);
                for row in &rows {
                    let state = paths.evaluate(m, row[0], &[], &speeds);
                    let ours = value_of(m, &state);
                    let theirs = row[column + 1];
                    let error = (ours - theirs).abs();
                    // At a knot the spline's value is its table value, or (the knot ending the
                    // interval it was evaluated on) the sum of that interval's six coefficients:
                    // rounding of the column's size.
                    assert!(
                        error <= 4.0 * f64::EPSILON * peak,
                        "{file}, t = {}, {name}: {ours} vs {theirs}",
                        row[0]
                    );
                    worst = worst.max(error);
                    compared += 1;
                }
            }
        };
    check(LENGTH, &|_, s| s.length);
    for coordinate in COORDINATES {
        // Only free coordinates' tables are used: knee_angle_r_beta follows the knee.
        let Some(j) = free.iter().position(|c| c == coordinate) else {
            assert_eq!(coordinate, "knee_angle_r_beta");
            continue;
        };
        check(&moment_arm_file(coordinate), &|m, s| {
            paths.moment_arm(m, s, j)
        });
    }
    println!("{compared} table values reproduced; worst difference {worst:e}");
    assert_eq!(compared, 1131 * 8 * 7);
    let spans = |name: &str| {
        let m = names.iter().position(|n| n == name).unwrap();
        paths
            .spanned(m)
            .iter()
            .map(|&j| free[j].as_str())
            .collect::<Vec<_>>()
    };
    assert_eq!(spans("soleus_r"), ["ankle_angle_r"]);
    assert_eq!(spans("vasint_r"), ["knee_angle_r"]);
    assert_eq!(
        spans("glmax1_r"),
        ["hip_flexion_r", "hip_adduction_r", "hip_rotation_r"]
    );
    assert_eq!(spans("gasmed_r"), ["knee_angle_r", "ankle_angle_r"]);
    assert_eq!(
        spans("semiten_r"),
        [
            "hip_flexion_r",
            "hip_adduction_r",
            "hip_rotation_r",
            "knee_angle_r"
        ]
    );
}

/// Per muscle, the worst |l̇ − (−Σ r q̇)| \[m/s\] over `times` and where.
fn speed_identity(times: &[f64]) -> Vec<(String, f64, f64)> {
    let model = model(true);
    let motion = motion(&model);
    let geometry = geometry_from(&vectors("")).unwrap();
    let mut samples = vec![Default::default(); motion.names().len()];
    let mut speeds = vec![0.0; motion.names().len()];
    let mut worst = Vec::new();
    for (m, name) in geometry.muscle_names().iter().enumerate() {
        let mut muscle = (name.clone(), 0.0f64, 0.0);
        for &t in times {
            motion.sample_all(t, &mut samples);
            for (speed, sample) in speeds.iter_mut().zip(&samples) {
                *speed = sample.speed;
            }
            let from_arms = geometry.evaluate(m, t, &speeds).lengthening_speed;
            let error = (geometry.length_rate(m, t) - from_arms).abs();
            if error > muscle.1 {
                muscle = (name.clone(), error, t);
            }
        }
        worst.push(muscle);
    }
    worst
}

#[test]
fn the_length_changes_at_minus_the_moment_arms_times_the_speeds() {
    // At the tables' times and halfway between them, q̇ from musco's motion. Where OpenSim's
    // moment arms are −∂l/∂q (to 1.6e-5 m/s for gasmed_r, 3e-10 for the others) the identity
    // holds to the tables' 8 decimals (1e-8 m over 1 ms) and the spline's natural ends:
    // 5e-5 m/s; glmax1_r and semiten_r wrap, and there OpenSim's own moment arms, and its
    // lengthening speed with them, differ from the derivative of its length by up to 1.1e-3
    // and 2e-4 m/s (measured in OpenSim itself, docs/opensim.md).
    let knots: Vec<f64> = (0..=1130).map(|k| 0.48 + k as f64 * 1e-3).collect();
    let midpoints: Vec<f64> = knots.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    for (what, times) in [("knots", &knots), ("midpoints", &midpoints)] {
        for (name, error, t) in speed_identity(times) {
            println!("{what}: {name}: worst |dl/dt + Σ r q̇| = {error:e} m/s at t = {t} s");
            let tolerance = match name.as_str() {
                "glmax1_r" => 1.1e-3,
                "semiten_r" => 2e-4,
                _ => 5e-5,
            };
            assert!(
                error < tolerance,
                "{what}: {name}: {error} m/s at t = {t} s"
            );
        }
    }
}

#[test]
fn an_uncrossed_coordinates_table_may_be_absent() {
    // OpenSim wrote hip_flexion_l's table as zeros: without it, nothing changes.
    let without = copy(&[&moment_arm_file("hip_flexion_l")], &|_, text| text);
    let (a, b) = (
        geometry_from(&vectors("")).unwrap(),
        geometry_with(without.path(), &TABLED[..5]).unwrap(),
    );
    // Without naming it uncrossed, its missing table is an error.
    let message = geometry_from(without.path()).unwrap_err().to_string();
    assert!(
        message.contains("no moment-arm table for free coordinate 'hip_flexion_l'"),
        "{message}"
    );
    let speeds: Vec<f64> = (0..a.free_coordinate_count())
        .map(|j| 0.1 * j as f64)
        .collect();
    for m in 0..MUSCLES.len() {
        assert_eq!(a.spanned(m), b.spanned(m));
        for t in [0.48, 0.9005, 1.61] {
            assert_eq!(a.evaluate(m, t, &speeds), b.evaluate(m, t, &speeds));
        }
    }
}

#[test]
fn a_crossed_coordinate_without_its_table_is_an_error() {
    let file = moment_arm_file("knee_angle_r");
    let without = copy(&[&file], &|_, text| text);
    let message = error_of(without.path());
    assert!(message.contains(LENGTH), "{message}");
    assert!(
        message.contains("no moment-arm table for free coordinate 'knee_angle_r'"),
        "{message}"
    );
    assert!(
        message.contains(&without.path().join(&file).display().to_string()),
        "{message}"
    );
    assert!(
        message.contains("moment_arm_coordinate_list all"),
        "{message}"
    );
    // Naming a crossed coordinate uncrossed is refused where its table says otherwise.
    let message = geometry_with(
        &vectors(""),
        &[
            "hip_flexion_r",
            "hip_adduction_r",
            "hip_rotation_r",
            "ankle_angle_r",
            "hip_flexion_l",
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        message.contains(&format!("{file}, line 13: column `bfsh_r`: 0.02304834 m")),
        "{message}"
    );
}

#[test]
fn a_missing_length_table_is_an_error() {
    let without = copy(&[LENGTH], &|_, text| text);
    let message = error_of(without.path());
    assert!(
        message.contains(LENGTH) && message.contains("no such file"),
        "{message}"
    );
    assert!(message.contains("MuscleAnalysis"), "{message}");
}

#[test]
fn a_muscle_missing_from_a_table_is_an_error() {
    // semiten_r is the last column: drop it from the labels and every row.
    let file = moment_arm_file("hip_flexion_r");
    let dir = copy(&[], &|name, text| {
        if name != file {
            return text;
        }
        let mut past_header = false;
        let mut out = String::new();
        for line in text.lines() {
            if past_header {
                let cut = line.trim_end().rfind(char::is_whitespace).unwrap();
                out.push_str(&line[..cut]);
            } else {
                out.push_str(line);
                past_header = line == "endheader";
            }
            out.push('\n');
        }
        out
    });
    let message = error_of(dir.path());
    assert!(
        message.contains(&format!(
            "{file}, line 12: no column for muscle 'semiten_r'"
        )),
        "{message}"
    );
}

#[test]
fn nan_in_a_table_is_an_error() {
    let file = moment_arm_file("ankle_angle_r");
    let dir = copy(&[], &|name, text| {
        if name != file {
            return text;
        }
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines[99] = {
            let mut fields: Vec<&str> = lines[99].split('\t').collect();
            fields[3] = "NaN";
            fields.join("\t")
        };
        lines.join("\n")
    });
    let message = error_of(dir.path());
    assert!(
        message.contains(&format!(
            "{file}, line 100: column `vasint_r`: NaN is not a finite number"
        )),
        "{message}"
    );
}

#[test]
fn tables_that_end_before_the_window_are_an_error() {
    // The length table cut at 1.5 s.
    let dir = copy(&[], &|name, text| {
        if name != LENGTH {
            return text;
        }
        let cut = text.find("\n      1.50100000").unwrap();
        text[..cut + 1].to_string()
    });
    let message = error_of(dir.path());
    assert!(message.contains(LENGTH), "{message}");
    assert!(
        message.contains(
            "the time window [0.48, 1.61] s is not inside the data, which span [0.48, 1.5] s"
        ),
        "{message}"
    );
}

#[test]
fn either_source_through_one_interface() {
    // The function-based paths of the same model (PolynomialPathFitter's fit of these
    // GeometryPaths) and the tables, evaluated through MusclePaths at the same points.
    let full = model(false);
    let set = FunctionBasedPathSet::read(
        &root().join("datasets/opensim-walking/subject_walk_scaled_FunctionBasedPathSet.xml"),
    )
    .unwrap();
    let functions = MusclePaths::Functions(MuscleGeometry::new(&full, &set).unwrap());
    let tables = MusclePaths::Tables(geometry_from(&vectors("")).unwrap());
    let motion = motion(&full);
    let n = motion.names().len();
    assert_eq!(functions.free_coordinate_count(), n);
    assert_eq!(tables.free_coordinate_count(), n);
    let mut samples = vec![Default::default(); n];
    let (mut length, mut arm, mut speed) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..=113 {
        let t = 0.48 + 0.01 * k as f64;
        motion.sample_all(t, &mut samples);
        let q: Vec<f64> = samples.iter().map(|s| s.value).collect();
        let qdot: Vec<f64> = samples.iter().map(|s| s.speed).collect();
        for (m, name) in tables.muscle_names().iter().enumerate() {
            let f = functions
                .muscle_names()
                .iter()
                .position(|x| x == name)
                .unwrap();
            let (a, b) = (
                tables.evaluate(m, t, &q, &qdot),
                functions.evaluate(f, t, &q, &qdot),
            );
            length = length.max((a.length - b.length).abs());
            speed = speed.max((a.lengthening_speed - b.lengthening_speed).abs());
            for j in 0..n {
                arm = arm.max((tables.moment_arm(m, &a, j) - functions.moment_arm(f, &b, j)).abs());
            }
        }
    }
    println!("tables vs function-based paths: worst length {length:e} m, moment arm {arm:e} m, speed {speed:e} m/s");
    // The polynomials are PolynomialPathFitter's fit of these GeometryPaths, so the two sources
    // agree to the fit's accuracy (measured: 7.2e-4 m, 3.6e-3 m, 1.1e-2 m/s), not to rounding.
    assert!(
        length < 1e-3 && arm < 5e-3 && speed < 2e-2,
        "{length} {arm} {speed}"
    );
}
