//! Muscle geometry from OpenSim's function-based paths against OpenSim 4.6 itself
//! (`tests/data/opensim-walking/opensim_muscles.csv`: `getLength`, `getLengtheningSpeed`,
//! `computeMomentArm` of all 80 muscles about the 29 free coordinates at 227 times; provenance
//! in `tests/data/README.md`), against central finite differences, and the coefficient order
//! of `MultivariatePolynomialFunction` against terms written out by hand.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use musco::opensim::model::Model;
use musco::opensim::paths::{FunctionBasedPathSet, MuscleGeometry};
use musco::opensim::polynomial::{coefficient_count, exponents, MultivariatePolynomial};

/// Relative tolerance of the comparison with OpenSim.
const RELATIVE: f64 = 1e-9;
/// The scale below which values count as zero: 1e-9 m for lengths and moment arms, 1e-9 m/s
/// for lengthening speeds.
const ZERO_SCALE: f64 = 1e-9;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn walking(file: &str) -> PathBuf {
    root().join("datasets/opensim-walking").join(file)
}

fn vectors(file: &str) -> PathBuf {
    root().join("tests/data/opensim-walking").join(file)
}

/// exampleMocoInverse's model: mtp joints welded.
fn model() -> Model {
    let mut model = Model::read(&walking("subject_walk_scaled.osim")).unwrap();
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    model
}

fn path_set() -> FunctionBasedPathSet {
    FunctionBasedPathSet::read(&walking("subject_walk_scaled_FunctionBasedPathSet.xml")).unwrap()
}

/// A CSV file as its header and rows of text.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// time → (values, speeds) of every coordinate by name, from a kinematics file of OpenSim's
/// (`opensim_kinematics.csv` or its grid version).
fn kinematics(file: &str) -> HashMap<String, HashMap<String, (f64, f64)>> {
    let (header, rows) = read_csv(&vectors(file));
    let mut result = HashMap::new();
    for row in rows {
        let mut coordinates = HashMap::new();
        for (k, label) in header.iter().enumerate() {
            if let Some(name) = label.strip_suffix("/value") {
                let speed_column = header
                    .iter()
                    .position(|h| h == &format!("{name}/speed"))
                    .unwrap();
                coordinates.insert(
                    name.to_string(),
                    (row[k].parse().unwrap(), row[speed_column].parse().unwrap()),
                );
            }
        }
        result.insert(row[0].clone(), coordinates);
    }
    result
}

fn close(actual: f64, expected: f64) -> bool {
    (actual - expected).abs() <= RELATIVE * expected.abs().max(ZERO_SCALE)
}

#[test]
fn coefficients_are_in_ascending_powers_from_the_last_variable() {
    // OpenSim's order for two variables, order 2: 1, y, y², x, xy, x².
    assert_eq!(
        exponents(2, 2),
        [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [2, 0]]
    );
    assert_eq!(coefficient_count(2, 2), 6);
    assert_eq!(coefficient_count(3, 5), 56);
    assert_eq!(coefficient_count(4, 5), 126);
    assert_eq!(exponents(4, 5).len(), 126);
    let c = [0.3, -1.1, 0.7, 2.0, -0.4, 0.25];
    let p = MultivariatePolynomial::new(2, 2, &c).unwrap();
    let (x, y) = (0.8, -1.3);
    let by_hand = c[0] + c[1] * y + c[2] * y * y + c[3] * x + c[4] * x * y + c[5] * x * x;
    let mut gradient = [0.0; 2];
    let value = p.value_and_gradient(&[x, y], &mut gradient);
    assert!((value - by_hand).abs() < 1e-15, "{value} vs {by_hand}");
    assert!((gradient[0] - (c[3] + c[4] * y + 2.0 * c[5] * x)).abs() < 1e-15);
    assert!((gradient[1] - (c[1] + 2.0 * c[2] * y + c[4] * x)).abs() < 1e-15);
    assert!(MultivariatePolynomial::new(2, 2, &c[..5]).is_err());
}

#[test]
fn lengths_speeds_and_moment_arms_equal_opensims_for_all_muscles_and_times() {
    compare_with_opensim("opensim_kinematics.csv", "opensim_muscles.csv", 227);
}

#[test]
fn the_geometry_on_mocoinverses_own_grid_equals_opensims() {
    // The 115 Hermite–Simpson points of MocoInverse's mesh (57 intervals over 0.48–1.61 s).
    compare_with_opensim(
        "opensim_kinematics_grid.csv",
        "opensim_muscles_grid.csv",
        115,
    );
}

/// Every length, lengthening speed and moment arm of `muscles_file` against musco's, with the
/// coordinates of `kinematics_file`, at its `time_count` times.
fn compare_with_opensim(kinematics_file: &str, muscles_file: &str, time_count: usize) {
    let model = model();
    let geometry = MuscleGeometry::new(&model, &path_set()).unwrap();
    let free: Vec<String> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect();
    let (header, rows) = read_csv(&vectors(muscles_file));
    let csv_free: Vec<&str> = header[4..]
        .iter()
        .map(|h| h.strip_prefix("moment_arm_").unwrap())
        .collect();
    assert_eq!(free, csv_free, "free coordinates in OpenSim's order");
    let kinematics = kinematics(kinematics_file);
    let mut q = vec![0.0; free.len()];
    let mut speeds = vec![0.0; free.len()];
    let mut compared = 0;
    let mut worst = 0.0_f64;
    let mut times = std::collections::BTreeSet::new();
    for row in &rows {
        let state = &kinematics[&row[0]];
        for (j, name) in free.iter().enumerate() {
            (q[j], speeds[j]) = state[name];
        }
        let muscle = geometry
            .muscle_names()
            .iter()
            .position(|m| m == &row[1])
            .unwrap();
        let path = geometry.evaluate(muscle, &q, &speeds);
        let mut check = |what: &str, actual: f64, text: &str| {
            let expected: f64 = text.parse().unwrap();
            assert!(
                close(actual, expected),
                "t = {} s, {}: {what} {actual} vs OpenSim's {expected}",
                row[0],
                row[1]
            );
            worst = worst.max((actual - expected).abs() / expected.abs().max(ZERO_SCALE));
            compared += 1;
        };
        check("length", path.length, &row[2]);
        check("lengthening speed", path.lengthening_speed, &row[3]);
        for (j, name) in free.iter().enumerate() {
            let arm = geometry.moment_arm(muscle, &path, j);
            check(&format!("moment arm about {name}"), arm, &row[4 + j]);
        }
        times.insert(row[0].clone());
    }
    assert_eq!(rows.len(), 80 * time_count);
    assert_eq!(times.len(), time_count);
    assert_eq!(compared, rows.len() * 31);
    println!("{compared} values, worst relative difference {worst:.2e}");
}

#[test]
fn the_coupler_gives_the_dependent_coordinates_of_opensims_kinematics() {
    let model = model();
    let kinematics = kinematics("opensim_kinematics.csv");
    let mut checked = 0;
    for coupler in model.couplers.iter().filter(|k| k.enforced) {
        for state in kinematics.values() {
            let (independent, independent_speed) = state[&coupler.independent];
            let (dependent, dependent_speed) = state[&coupler.dependent];
            assert!((coupler.value(independent) - dependent).abs() <= 1e-12);
            assert!((coupler.derivative() * independent_speed - dependent_speed).abs() <= 1e-12);
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * 227);
}

/// At a state of the walking data, ∂l/∂q_j by central differences equals −r_j, and
/// d/dt l(q + t·q̇) the lengthening speed, for every muscle and free coordinate.
#[test]
fn moment_arms_and_speeds_are_the_derivatives_of_the_length() {
    let model = model();
    let geometry = MuscleGeometry::new(&model, &path_set()).unwrap();
    let kinematics = kinematics("opensim_kinematics.csv");
    let free: Vec<String> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect();
    let h = 1e-5;
    for time in ["0.48", "1.005", "1.61"] {
        let q: Vec<f64> = free.iter().map(|n| kinematics[time][n].0).collect();
        let speeds: Vec<f64> = free.iter().map(|n| kinematics[time][n].1).collect();
        for muscle in 0..geometry.muscle_names().len() {
            let path = geometry.evaluate(muscle, &q, &speeds);
            let length_at = |dq: &[f64]| {
                let shifted: Vec<f64> = q.iter().zip(dq).map(|(a, b)| a + b).collect();
                geometry.evaluate(muscle, &shifted, &speeds).length
            };
            for j in 0..free.len() {
                let mut dq = vec![0.0; free.len()];
                dq[j] = h;
                let plus = length_at(&dq);
                dq[j] = -h;
                let minus = length_at(&dq);
                let slope = (plus - minus) / (2.0 * h);
                let arm = geometry.moment_arm(muscle, &path, j);
                assert!(
                    (slope + arm).abs() <= 1e-8,
                    "{}: −∂l/∂{} = {} by differences, {arm} exact",
                    geometry.muscle_names()[muscle],
                    free[j],
                    -slope
                );
            }
            let along: Vec<f64> = speeds.iter().map(|v| v * h).collect();
            let back: Vec<f64> = along.iter().map(|v| -v).collect();
            let rate = (length_at(&along) - length_at(&back)) / (2.0 * h);
            assert!(
                (rate - path.lengthening_speed).abs() <= 1e-8,
                "{}: dl/dt {rate} by differences, {} exact",
                geometry.muscle_names()[muscle],
                path.lengthening_speed
            );
        }
    }
}

/// A path on a coupled coordinate: its moment arm about the independent coordinate goes
/// through the coupler (chain rule), checked against l(q_d(q_j)) differentiated by hand for a
/// coupler q_d = s·(a·q_j + b) with a, b, s not 1, 0, 1. (No path of the walking model names
/// a coupled coordinate, so OpenSim's table cannot check this.)
#[test]
fn a_path_on_a_coupled_coordinate_has_its_moment_arm_through_the_coupler() {
    let mut model = model();
    let coupler = model
        .couplers
        .iter_mut()
        .find(|k| k.dependent == "knee_angle_r_beta")
        .unwrap();
    (coupler.slope, coupler.intercept, coupler.scale_factor) = (0.8, 0.05, 1.25);
    let (a, b, s) = (0.8, 0.05, 1.25);
    let mut set = path_set();
    let coefficients = [0.31, -0.02, 0.013, 0.004];
    let path = set
        .paths
        .iter_mut()
        .find(|p| p.muscle == "recfem_r")
        .unwrap();
    path.coordinate_paths = vec![
        "/jointset/hip_r/hip_flexion_r".into(),
        "/jointset/patellofemoral_r/knee_angle_r_beta".into(),
    ];
    // l = 0.31 − 0.02 β + 0.013 β² + 0.004 q_hip (dimension 2, order 2 has 6 terms).
    path.length = MultivariatePolynomial::new(
        2,
        2,
        &[
            coefficients[0],
            coefficients[1],
            coefficients[2],
            coefficients[3],
            0.0,
            0.0,
        ],
    )
    .unwrap();
    let geometry = MuscleGeometry::new(&model, &set).unwrap();
    let free: Vec<String> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect();
    let knee = free.iter().position(|n| n == "knee_angle_r").unwrap();
    let hip = free.iter().position(|n| n == "hip_flexion_r").unwrap();
    let muscle = geometry
        .muscle_names()
        .iter()
        .position(|m| m == "recfem_r")
        .unwrap();
    assert_eq!(geometry.spanned(muscle), [hip.min(knee), hip.max(knee)]);
    let mut q = vec![0.0; free.len()];
    let mut speeds = vec![0.0; free.len()];
    (q[knee], q[hip], speeds[knee], speeds[hip]) = (-0.9, 0.4, 2.0, -1.5);
    let state = geometry.evaluate(muscle, &q, &speeds);
    let beta = s * (a * q[knee] + b);
    let length = coefficients[0]
        + coefficients[1] * beta
        + coefficients[2] * beta * beta
        + coefficients[3] * q[hip];
    assert!((state.length - length).abs() < 1e-15);
    let dl_dbeta = coefficients[1] + 2.0 * coefficients[2] * beta;
    let knee_arm = geometry.moment_arm(muscle, &state, knee);
    assert!((knee_arm + dl_dbeta * s * a).abs() < 1e-15, "{knee_arm}");
    assert!((geometry.moment_arm(muscle, &state, hip) + coefficients[3]).abs() < 1e-15);
    let speed = dl_dbeta * s * a * speeds[knee] + coefficients[3] * speeds[hip];
    assert!((state.lengthening_speed - speed).abs() < 1e-15);
}

/// A model that holds the function-based paths itself (as OpenSim saves a processed model)
/// gives the same geometry as the model with the path set file.
#[test]
fn paths_held_by_the_model_itself_give_the_same_geometry() {
    let osim = std::fs::read_to_string(walking("subject_walk_scaled.osim")).unwrap();
    let set_text =
        std::fs::read_to_string(walking("subject_walk_scaled_FunctionBasedPathSet.xml")).unwrap();
    let mut text = osim.clone();
    let model = model();
    for muscle in &model.muscles {
        let opening = format!("<FunctionBasedPath name=\"/forceset/{}\">", muscle.name);
        let start = set_text.find(&opening).unwrap();
        let end = start + set_text[start..].find("</FunctionBasedPath>").unwrap();
        let inline = format!(
            "<FunctionBasedPath name=\"path\">{}</FunctionBasedPath>",
            &set_text[start + opening.len()..end]
        );
        let at = text
            .find(&format!(
                "<Millard2012EquilibriumMuscle name=\"{}\">",
                muscle.name
            ))
            .unwrap();
        let path_start = at + text[at..].find("<GeometryPath name=\"path\">").unwrap();
        let path_end = path_start
            + text[path_start..].find("</GeometryPath>").unwrap()
            + "</GeometryPath>".len();
        text.replace_range(path_start..path_end, &inline);
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("inline.osim");
    std::fs::write(&file, &text).unwrap();
    let mut inline_model = Model::read(&file).unwrap();
    inline_model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    let own = FunctionBasedPathSet::read_from_model(&file).unwrap();
    assert_eq!(own.paths.len(), 80);
    let from_model = MuscleGeometry::new(&inline_model, &own).unwrap();
    let from_file = MuscleGeometry::new(&model, &path_set()).unwrap();
    let kinematics = kinematics("opensim_kinematics.csv");
    let free: Vec<String> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect();
    let q: Vec<f64> = free.iter().map(|n| kinematics["0.8"][n].0).collect();
    let speeds: Vec<f64> = free.iter().map(|n| kinematics["0.8"][n].1).collect();
    for muscle in 0..80 {
        assert_eq!(
            from_model.evaluate(muscle, &q, &speeds),
            from_file.evaluate(muscle, &q, &speeds)
        );
    }
    // Paths from a set file that lacks a muscle the model holds a path for: say so.
    let mut partial = path_set();
    partial.paths.retain(|p| p.muscle != "soleus_r");
    let error = MuscleGeometry::new(&inline_model, &partial).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("'soleus_r' has its own FunctionBasedPath"),
        "{error}"
    );
}
