//! The walking case end to end through musco's own models: with the independent CasADi +
//! IPOPT optimum of the exact MocoInverse discrete problem
//! (`tests/data/opensim-walking/walking_casadi_solution.csv`), musco's OpenSim reader,
//! De Groote–Fregly conversion, function-based paths and rigid-tendon muscle force must
//! balance OpenSim's required generalized forces at every one of MocoInverse's 115 grid points:
//! Σᵢ rᵢⱼ(q)·Fᵢ(aᵢ, l_MT, v_MT) + Σₖ F_opt,ₖ·uₖ = τⱼ for all 29 free coordinates.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use musco::muscle::{
    ActiveForceLengthCurve, DeGrooteForceLength, DeGrooteForceVelocity, ForceVelocityCurve,
    HillTypeMuscle, PassiveForceLengthCurve, TendonCompliance,
};
use musco::opensim::conversion::{replace_muscles, ConversionOptions};
use musco::opensim::model::Model;
use musco::opensim::paths::{FunctionBasedPathSet, MuscleGeometry};
use musco::opensim::reserves::{add_reserves, add_residuals};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// A CSV file (comment lines `#` skipped) as its header and numeric rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn the_casadi_optimum_balances_opensims_generalized_forces_through_muscos_models() {
    let data = root().join("datasets/opensim-walking");
    let vectors = root().join("tests/data/opensim-walking");
    let mut model = Model::read(&data.join("subject_walk_scaled.osim")).unwrap();
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    add_residuals(&mut model, 250.0, 50.0, Some(1.0)).unwrap();
    add_reserves(&mut model, 1.0, None, false).unwrap();
    let paths =
        FunctionBasedPathSet::read(&data.join("subject_walk_scaled_FunctionBasedPathSet.xml"))
            .unwrap();
    let geometry = MuscleGeometry::new(&model, &paths).unwrap();
    let converted = replace_muscles(&model, &ConversionOptions::moco_inverse_example()).unwrap();
    let free: Vec<String> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.clone())
        .collect();
    assert_eq!(free.len(), 29);
    // musco's Hill-type unit for each converted muscle: De Groote–Fregly curves, the
    // active force-length width × 1.5, no passive force, rigid tendon.
    let muscles: Vec<HillTypeMuscle> = converted
        .iter()
        .map(|m| HillTypeMuscle {
            pennation_angle_at_optimal: m.base.pennation_angle_at_optimal,
            max_contraction_velocity: m.base.max_contraction_velocity,
            fiber_damping: m.properties.fiber_damping,
            force_length: ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength {
                width_scale: m.properties.active_force_width_scale,
            }),
            force_velocity: ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity {}),
            passive: PassiveForceLengthCurve::None,
            tendon: TendonCompliance::Rigid,
            ..HillTypeMuscle::new(
                m.base.max_isometric_force,
                m.base.optimal_fiber_length,
                m.base.tendon_slack_length,
            )
        })
        .collect();

    let (k_header, kinematics) = read_csv(&vectors.join("opensim_kinematics_grid.csv"));
    let (t_header, forces) = read_csv(&vectors.join("opensim_generalized_forces_grid.csv"));
    let (s_header, solution) = read_csv(&vectors.join("walking_casadi_solution.csv"));
    assert_eq!(kinematics.len(), 115);
    assert_eq!(solution.len(), 115);
    let actuators: HashMap<&str, usize> = free
        .iter()
        .enumerate()
        .map(|(j, name)| (name.as_str(), j))
        .collect();
    let mut q = vec![0.0; free.len()];
    let mut speeds = vec![0.0; free.len()];
    let mut worst = 0.0_f64;
    let mut largest_force = 0.0_f64;
    for (point, row) in kinematics.iter().enumerate() {
        assert!(
            (row[0] - solution[point][0]).abs() < 1e-12,
            "the grids' times differ"
        );
        for (j, name) in free.iter().enumerate() {
            q[j] = row[column(&k_header, &format!("{name}/value"))];
            speeds[j] = row[column(&k_header, &format!("{name}/speed"))];
        }
        let mut balance: Vec<f64> = free
            .iter()
            .map(|name| -forces[point][column(&t_header, name)])
            .collect();
        for (i, (muscle, converted)) in muscles.iter().zip(&converted).enumerate() {
            let activation =
                solution[point][column(&s_header, &format!("{}/activation", converted.name))];
            let path = geometry.evaluate(i, &q, &speeds);
            let force = muscle
                .rigid_tendon_force(activation, path.length, path.lengthening_speed)
                .unwrap()
                .force;
            largest_force = largest_force.max(force);
            for (j, b) in balance.iter_mut().enumerate() {
                *b += geometry.moment_arm(i, &path, j) * force;
            }
        }
        for actuator in &model.coordinate_actuators {
            let control = solution[point][column(&s_header, &actuator.name)];
            balance[actuators[actuator.coordinate.as_str()]] += actuator.optimal_force * control;
        }
        for (j, residual) in balance.iter().enumerate() {
            assert!(
                residual.abs() < 1e-6,
                "t = {} s, {}: Σ r·F + actuators − τ = {residual:e} N·m",
                row[0],
                free[j]
            );
            worst = worst.max(residual.abs());
        }
    }
    assert!(
        largest_force > 100.0,
        "the muscles carry the motion ({largest_force} N)"
    );
    // MocoInverse's objective on this grid: Simpson's rule (h/6, 4h/6, h/6 per interval of
    // 57 over 0.48–1.61 s) on Σ u² over the 80 excitations and 29 actuator controls.
    let text = std::fs::read_to_string(vectors.join("walking_casadi_solution.csv")).unwrap();
    let objective: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("# objective = "))
        .unwrap()
        .parse()
        .unwrap();
    let controls: Vec<usize> = s_header
        .iter()
        .enumerate()
        .filter(|(_, h)| {
            h.ends_with("/excitation") || model.coordinate_actuators.iter().any(|a| &a.name == *h)
        })
        .map(|(k, _)| k)
        .collect();
    assert_eq!(controls.len(), 80 + 29);
    let h = (1.61 - 0.48) / 57.0;
    let recomputed: f64 = solution
        .iter()
        .enumerate()
        .map(|(p, row)| {
            let weight = match p {
                0 | 114 => h / 6.0,
                p if p % 2 == 1 => 4.0 * h / 6.0,
                _ => 2.0 * h / 6.0,
            };
            weight * controls.iter().map(|&k| row[k] * row[k]).sum::<f64>()
        })
        .sum();
    assert!(
        (recomputed - objective).abs() < 1e-12 * objective,
        "J recomputed {recomputed} vs the file's {objective}"
    );
    // Initial activation = initial excitation (MocoInverse's initial condition).
    for m in &converted {
        let a = solution[0][column(&s_header, &format!("{}/activation", m.name))];
        let e = solution[0][column(&s_header, &format!("{}/excitation", m.name))];
        assert!((a - e).abs() < 1e-9, "{}: a(0) = {a}, e(0) = {e}", m.name);
    }
    println!(
        "largest moment-balance residual {worst:e} N·m (largest muscle force {largest_force} N)"
    );
}
