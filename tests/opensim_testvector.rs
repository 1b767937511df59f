//! Reproduces OpenSim 4.6's own `DeGrooteFregly2016Muscle` outputs, row by row
//! (`tests/data/opensim-degroote2016-testvector.csv`, provenance in `tests/data/README.md`).
//!
//! Curves, inverses, derivatives and da/dt must agree to 1e-12 absolute, whole-muscle
//! rigid-tendon forces to 1e-9 N. A row kind this file does not know fails the test, and so
//! does a known kind that has no rows.

use std::collections::BTreeMap;
use std::path::Path;

use musco::muscle::{
    ActiveForceLengthCurve, DeGrooteActivation, DeGrooteForceLength, DeGrooteForceVelocity,
    DeGrootePassive, DeGrooteTendon, ForceVelocityCurve, HillTypeMuscle, PassiveForceLengthCurve,
    TendonCompliance, TendonForceLengthCurve,
};
use serde::Deserialize;

const CURVE_TOLERANCE: f64 = 1e-12;
const FORCE_TOLERANCE_N: f64 = 1e-9;

/// The row kinds of the file; every one must be present.
const KINDS: [&str; 9] = [
    "active_force_length",
    "active_force_length_derivative",
    "force_velocity",
    "force_velocity_inverse",
    "passive_force_length",
    "tendon_force_length",
    "tendon_force_length_inverse",
    "activation_dynamics_dadt",
    "rigid_tendon_force_N",
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    curve: String,
    parameters: String,
    x1: f64,
    x2: Option<f64>,
    opensim_output: f64,
    #[allow(dead_code)]
    python_reimplementation: f64,
    #[allow(dead_code)]
    abs_diff: f64,
}

/// `key=value` pairs of a `parameters` cell, separated by `,` or `;`. A value may carry a unit
/// after a space (`0.2 rad`); tokens without `=` are skipped; `as above` starts from `previous`.
fn parse_parameters(cell: &str, previous: &BTreeMap<String, String>) -> BTreeMap<String, String> {
    let mut map = if cell.trim_start().starts_with("as above") {
        previous.clone()
    } else {
        BTreeMap::new()
    };
    for token in cell.split([',', ';']) {
        let token = token.trim().trim_start_matches("as above + ");
        if let Some((key, value)) = token.split_once('=') {
            let value = value.split_whitespace().next().unwrap_or("");
            map.insert(key.trim().to_string(), value.to_string());
        }
    }
    map
}

fn number(map: &BTreeMap<String, String>, key: &str, line: usize) -> f64 {
    let text = map
        .get(key)
        .unwrap_or_else(|| panic!("line {line}: parameter `{key}` missing in {map:?}"));
    text.parse()
        .unwrap_or_else(|e| panic!("line {line}: parameter `{key}` = `{text}`: {e}"))
}

fn rigid_muscle(map: &BTreeMap<String, String>, line: usize) -> HillTypeMuscle {
    let passive = match map.get("passive").map(String::as_str) {
        Some("on") => PassiveForceLengthCurve::DeGroote2016(DeGrootePassive::default()),
        Some("off") => PassiveForceLengthCurve::None,
        other => panic!("line {line}: passive = {other:?}"),
    };
    let mut muscle = HillTypeMuscle::new(
        number(map, "Fmax", line),
        number(map, "lopt", line),
        number(map, "lts", line),
    );
    muscle.max_contraction_velocity = number(map, "vmax", line);
    muscle.fiber_damping = number(map, "damping", line);
    muscle.pennation_angle_at_optimal = map
        .get("pennation_angle_at_optimal")
        .map_or(0.0, |_| number(map, "pennation_angle_at_optimal", line));
    muscle.force_length = ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength::default());
    muscle.force_velocity = ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity::default());
    muscle.passive = passive;
    muscle.tendon_curve = TendonForceLengthCurve::DeGroote2016(DeGrooteTendon::default());
    muscle.tendon = TendonCompliance::Rigid;
    muscle
        .validate("muscle")
        .expect("test-vector muscle is valid");
    muscle
}

/// Evaluates one row with musco; returns (musco's value, tolerance).
fn evaluate(row: &Row, map: &BTreeMap<String, String>, line: usize) -> (f64, f64) {
    let x = row.x1;
    let fv = DeGrooteForceVelocity::default();
    match row.curve.as_str() {
        "active_force_length" => {
            let curve = DeGrooteForceLength {
                width_scale: number(map, "width_scale", line),
            };
            (curve.value(x), CURVE_TOLERANCE)
        }
        "active_force_length_derivative" => {
            let curve = DeGrooteForceLength {
                width_scale: number(map, "width_scale", line),
            };
            (curve.derivative(x), CURVE_TOLERANCE)
        }
        "force_velocity" => {
            // OpenSim's ṽ is lengthening-positive; musco's ν = −ṽ. Both forms must agree.
            let lengthening = fv.value_lengthening(x);
            let through_enum = ForceVelocityCurve::DeGroote2016(fv).value(-x);
            assert_eq!(lengthening, through_enum, "line {line}: f_V(ṽ) ≠ g(ν = −ṽ)");
            (lengthening, CURVE_TOLERANCE)
        }
        "force_velocity_inverse" => {
            let lengthening = fv.inverse_lengthening(x);
            let through_enum = -ForceVelocityCurve::DeGroote2016(fv).inverse(x);
            assert_eq!(
                lengthening, through_enum,
                "line {line}: inverse conventions differ"
            );
            (lengthening, CURVE_TOLERANCE)
        }
        "passive_force_length" => {
            let curve = DeGrootePassive {
                strain_at_one_norm_force: number(map, "e0", line),
            };
            (curve.value(x), CURVE_TOLERANCE)
        }
        "tendon_force_length" => {
            let curve = DeGrooteTendon {
                strain_at_one_norm_force: number(map, "strain_at_one", line),
            };
            (curve.value(x), CURVE_TOLERANCE)
        }
        "tendon_force_length_inverse" => {
            let curve = DeGrooteTendon {
                strain_at_one_norm_force: number(map, "strain_at_one", line),
            };
            (curve.inverse(x), CURVE_TOLERANCE)
        }
        "activation_dynamics_dadt" => {
            let model = DeGrooteActivation {
                activation_time_constant: number(map, "tau_a", line),
                deactivation_time_constant: number(map, "tau_d", line),
                smoothing: number(map, "b", line),
            };
            let activation = row
                .x2
                .unwrap_or_else(|| panic!("line {line}: x2 (a) missing"));
            (model.derivative(x, activation), CURVE_TOLERANCE)
        }
        "rigid_tendon_force_N" => {
            let muscle = rigid_muscle(map, line);
            let velocity = row
                .x2
                .unwrap_or_else(|| panic!("line {line}: x2 (v_MT) missing"));
            let state = muscle
                .rigid_tendon_state(number(map, "a", line), x, velocity)
                .unwrap_or_else(|e| panic!("line {line}: {e}"));
            // A rigid tendon transmits the fibre force's projection, and nothing else here.
            let cos = state.pennation_angle.cos();
            assert!(
                (state.forces.tendon_force - state.forces.fiber_force * cos).abs() < 1e-12,
                "line {line}: tendon force is not fibre force × cos α"
            );
            (state.forces.tendon_force, FORCE_TOLERANCE_N)
        }
        other => panic!("line {line}: row kind `{other}` is not covered by this test"),
    }
}

#[test]
fn every_row_of_the_opensim_test_vector_is_reproduced() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/opensim-degroote2016-testvector.csv");
    let mut reader = csv::Reader::from_path(&path).expect("test vector readable");
    let mut rows_per_kind: BTreeMap<&str, usize> = KINDS.iter().map(|&k| (k, 0)).collect();
    let mut previous = BTreeMap::new();
    let mut worst: BTreeMap<String, f64> = BTreeMap::new();
    let mut failures = Vec::new();
    for (index, record) in reader.deserialize::<Row>().enumerate() {
        let line = index + 2; // header is line 1
        let row = record.unwrap_or_else(|e| panic!("{}: line {line}: {e}", path.display()));
        let map = parse_parameters(&row.parameters, &previous);
        let (value, tolerance) = evaluate(&row, &map, line);
        let error = (value - row.opensim_output).abs();
        if error.is_nan() || error > tolerance {
            failures.push(format!(
                "line {line} {} ({}) x1={} x2={:?}: musco {value:e}, OpenSim {:e}, |Δ| = {error:e} > {tolerance:e}",
                row.curve, row.parameters, row.x1, row.x2, row.opensim_output
            ));
        }
        let entry = worst.entry(row.curve.clone()).or_insert(0.0);
        *entry = entry.max(error);
        *rows_per_kind
            .get_mut(row.curve.as_str())
            .unwrap_or_else(|| panic!("line {line}: unknown row kind `{}`", row.curve)) += 1;
        previous = map;
    }
    eprintln!("largest |musco − OpenSim| per row kind: {worst:#?}");
    assert!(
        failures.is_empty(),
        "{} rows differ:\n{}",
        failures.len(),
        failures.join("\n")
    );
    let missing: Vec<_> = rows_per_kind.iter().filter(|(_, &n)| n == 0).collect();
    assert!(missing.is_empty(), "row kinds without rows: {missing:?}");
    assert_eq!(
        rows_per_kind.values().sum::<usize>(),
        99,
        "row count changed"
    );
}

#[test]
fn pennated_rows_inherit_the_unpennated_parameters() {
    // The two pennated rows say "as above + pennation_angle_at_optimal=0.2 rad"; make sure the
    // parser really carries Fmax etc. over and adds the angle.
    let base = parse_parameters(
        "Fmax=600,lopt=0.12,lts=0.20,vmax=10,damping=0.01,passive=on; x1=L_MT[m], x2=v_MT[m/s]; a=0.5",
        &BTreeMap::new(),
    );
    let pennated = parse_parameters(
        "as above + pennation_angle_at_optimal=0.2 rad; a=0.7",
        &base,
    );
    assert_eq!(number(&pennated, "Fmax", 0), 600.0);
    assert_eq!(number(&pennated, "lts", 0), 0.20);
    assert_eq!(number(&pennated, "pennation_angle_at_optimal", 0), 0.2);
    assert_eq!(number(&pennated, "a", 0), 0.7);
    assert!(!base.contains_key("pennation_angle_at_optimal"));
}
