//! The `.sto` a solve writes carries OpenSim's labels: the coordinate's value and speed under
//! its `/jointset/<joint>/<coordinate>` path (named by the problem file's `coordinate` key), a
//! reserve actuator's control as Moco's `CoordinateActuator` has it (moment over optimal
//! moment, labelled as `ModOpAddReserves` names it), and Moco's counts of states, controls and
//! derivatives.

use std::path::Path;

use musco::ocp::problem::{load_with_overrides, Override};
use musco::ocp::report::sto_table;

fn problem(name: &str, overrides: &[&str]) -> musco::ocp::Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    let overrides: Vec<Override> = overrides
        .iter()
        .map(|o| Override::parse(o).unwrap())
        .collect();
    load_with_overrides(&path, &overrides).unwrap()
}

fn header(table: &musco::io::sto::StoTable, key: &str) -> usize {
    table
        .header
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.parse().unwrap())
        .unwrap()
}

fn column(table: &musco::io::sto::StoTable, label: &str) -> Vec<f64> {
    let index = table
        .labels
        .iter()
        .position(|l| l == label)
        .unwrap_or_else(|| {
            panic!("no column {label} in {:?}", table.labels);
        });
    table.rows.iter().map(|row| row[index]).collect()
}

#[test]
fn prescribed_kinematics_write_the_coordinate_and_the_reserve_control() {
    let p = problem(
        "elbow_reserve.toml",
        &["coordinate=/jointset/elbow/elbow_flexion"],
    );
    let optimal_moment = p.reserve.unwrap().optimal_moment;
    let solution = musco::solve(&p).unwrap();
    let table = sto_table(&solution);
    let value = column(&table, "/jointset/elbow/elbow_flexion/value");
    let speed = column(&table, "/jointset/elbow/elbow_flexion/speed");
    assert_eq!(value, solution.coordinates[0].value);
    assert_eq!(speed, solution.coordinates[0].speed);
    // The speed is the derivative of the value (the prescribed motion is smooth).
    let t = &table.times;
    let j = t.len() / 2;
    let slope = (value[j + 1] - value[j - 1]) / (t[j + 1] - t[j - 1]);
    assert!(
        (slope - speed[j]).abs() < 1e-3 * speed[j].abs().max(1.0),
        "{slope} vs {}",
        speed[j]
    );
    // The reserve's control times its optimal moment is the reserve moment in N·m.
    let control = column(&table, "/forceset/reserve_jointset_elbow_elbow_flexion");
    let reserve_moment = &solution.coordinates[0].actuated;
    assert!(reserve_moment.iter().any(|m| m.abs() > 1e-3));
    for (c, m) in control.iter().zip(reserve_moment) {
        assert!((c * optimal_moment - m).abs() <= 1e-12 * m.abs().max(1.0));
    }
    // Counts: coordinate value and speed plus one activation per muscle; excitations and the
    // reserve; no derivatives.
    let muscles = solution.muscles.len();
    assert_eq!(header(&table, "num_states"), 2 + muscles);
    assert_eq!(header(&table, "num_controls"), muscles + 1);
    assert_eq!(header(&table, "num_derivatives"), 0);
    assert_eq!(table.labels.len(), 2 + 2 * muscles + 1);
}

#[test]
fn the_default_coordinate_path_and_the_compliant_hanging_mass_counts() {
    let solution = musco::solve(&problem("elbow_effort.toml", &[])).unwrap();
    let table = sto_table(&solution);
    assert_eq!(
        column(&table, "/jointset/joint/angle/value"),
        solution.coordinates[0].value
    );
    // The compliant hanging mass: Moco counts f̃_T as a state, the excitation as the one
    // control and the tendon-force rate as the one derivative.
    let solution = musco::solve(&problem("hanging-mass-compliant.toml", &[])).unwrap();
    let table = sto_table(&solution);
    assert_eq!(header(&table, "num_states"), 4);
    assert_eq!(header(&table, "num_controls"), 1);
    assert_eq!(header(&table, "num_derivatives"), 1);
    assert_eq!(
        column(&table, "/forceset/muscle/normalized_tendon_force"),
        solution.muscles[0].normalized_tendon_force
    );
}

#[test]
fn a_coordinate_that_is_not_an_opensim_path_is_refused() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/elbow_effort.toml");
    for bad in [
        "elbow_flexion",
        "/jointset/elbow",
        "/jointset/elbow/elbow flexion",
        "/bodyset/a/b",
    ] {
        let overrides = [Override::parse(&format!("coordinate={bad}")).unwrap()];
        let message = load_with_overrides(&path, &overrides)
            .unwrap_err()
            .to_string();
        assert!(message.contains("coordinate"), "{message}");
        assert!(
            message.contains("/jointset/<joint>/<coordinate>"),
            "{message}"
        );
    }
}
