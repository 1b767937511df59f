//! The motion side of OpenSim's walking case (`datasets/opensim-walking/` and
//! `tests/data/opensim-walking/`, copied unchanged from OpenSim's exampleMocoInverse,
//! Apache-2.0; see docs/opensim-motion.md): coordinates
//! from `coordinates.sto` as MocoInverse sees them, against `opensim_kinematics.csv` (OpenSim
//! 4.6's own GCV quintic splines, exported by `export_from_opensim.py`), and the required
//! generalized forces from `id_walk.sto` and `opensim_generalized_forces.csv`.

use std::path::{Path, PathBuf};

use musco::opensim::generalized_forces::{Coupling, GeneralizedForces};
use musco::opensim::motion::{Motion, TimeWindow};

/// A file of the walking case: the bundled inputs under `datasets/opensim-walking/`, OpenSim's
/// own outputs (the test vectors) under `tests/data/opensim-walking/`.
fn data(name: &str) -> PathBuf {
    let folder = match name {
        "coordinates.sto" | "id_walk.sto" => "datasets/opensim-walking",
        _ => "tests/data/opensim-walking",
    };
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(folder)
        .join(name)
}

/// A CSV table parsed independently of musco: labels and rows.
fn csv(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(data(name)).unwrap();
    let mut lines = text.lines();
    let labels = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (labels, rows)
}

/// The walking model's translational coordinates (the pelvis's; every other one is a hinge
/// angle in `subject_walk_scaled.osim`).
fn is_rotational(name: &str) -> bool {
    !matches!(name, "pelvis_tx" | "pelvis_ty" | "pelvis_tz")
}

/// The dependent (coupled) coordinates: the patellae, β = knee angle.
fn is_dependent(name: &str) -> bool {
    name.ends_with("_beta")
}

/// The independent coordinates of `opensim_kinematics.csv`, in its order (its dependent ones,
/// `knee_angle_r_beta` and `knee_angle_l_beta`, follow from the knees through the coupler).
fn independent_coordinates(labels: &[String]) -> Vec<String> {
    labels
        .iter()
        .filter_map(|l| l.strip_suffix("/value"))
        .filter(|c| !is_dependent(c))
        .map(String::from)
        .collect()
}

const WINDOW: TimeWindow = TimeWindow {
    start: 0.48,
    end: 1.61,
};

/// The rows of coordinates.sto are 1 ms apart.
const KNOT_STEP: f64 = 1e-3;

/// Compares `motion`'s coordinates `names` with a table of OpenSim's `<name>/value`,
/// `/speed`, `/acceleration` columns. Returns, for value, speed and acceleration, the worst
/// relative error |musco − OpenSim| / max(|OpenSim|, 10⁻³ · the column's peak) (values near
/// a zero crossing measured against the column's scale), and the worst ratio of
/// |musco − OpenSim| to the tolerance 10⁻⁹ · that denominator + OpenSim's own rounding floor.
///
/// The floor: OpenSim evaluates its spline from B-spline coefficients of the size of the
/// coordinate, so its k-th derivative carries a rounding error of about 20 ε |q| / hᵏ (20 the
/// largest weight of a quintic B-spline's second difference; 4·10⁻⁹ |q| rad/s² at h = 1 ms),
/// proportional to |q| and not to q⁽ᵏ⁾ — a coordinate near 1 rad that hardly accelerates
/// (the forearms' pro_sup) shows it. musco's spline works with differences of the data and
/// has no such floor.
fn compare(motion: &Motion, names: &[String], table: &str) -> [(f64, f64, String); 3] {
    let (labels, rows) = csv(table);
    let peak_of = |column: usize| rows.iter().map(|r| r[column].abs()).fold(0.0, f64::max);
    let mut worst: [(f64, f64, String); 3] = Default::default();
    for (c, name) in names.iter().enumerate() {
        let column_of = |quantity: &str| {
            labels
                .iter()
                .position(|l| *l == format!("{name}/{quantity}"))
                .unwrap()
        };
        let value_peak = peak_of(column_of("value"));
        for (k, quantity) in ["value", "speed", "acceleration"].iter().enumerate() {
            let column = column_of(quantity);
            let peak = peak_of(column);
            let rounding = 20.0 * f64::EPSILON * value_peak / KNOT_STEP.powi(k as i32);
            for row in &rows {
                let s = motion.sample(c, row[0]);
                let ours = [s.value, s.speed, s.acceleration][k];
                let theirs = row[column];
                let scale = theirs.abs().max(1e-3 * peak);
                let relative = (ours - theirs).abs() / scale;
                let ratio = (ours - theirs).abs() / (1e-9 * scale + rounding);
                if ratio > worst[k].1 {
                    worst[k].1 = ratio;
                    worst[k].2 = format!("{name} at t = {}", row[0]);
                }
                worst[k].0 = worst[k].0.max(relative);
            }
        }
    }
    println!("{table}: worst (relative error, error / tolerance) of value, speed, acceleration: {worst:?}");
    worst
}

fn read_motion(file: &str, names: &[String]) -> Motion {
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    Motion::read(&data(file), &refs, &is_rotational, WINDOW).unwrap()
}

#[test]
fn the_spline_is_opensims_gcv_quintic_spline() {
    // OpenSim's GCVSplineSet over coordinates.sto itself, between and on the knots.
    let (labels, _) = csv("opensim_gcvspline.csv");
    let names: Vec<String> = labels
        .iter()
        .filter_map(|l| l.strip_suffix("/value"))
        .map(String::from)
        .collect();
    assert_eq!(names.len(), 31);
    let motion = read_motion("coordinates.sto", &names);
    for (_, ratio, at) in compare(&motion, &names, "opensim_gcvspline.csv") {
        assert!(ratio < 1.0, "{ratio} × the tolerance at {at}");
    }
}

#[test]
fn coordinates_are_what_mocoinverse_prescribes() {
    // opensim_kinematics.csv: the PositionMotion MocoInverse builds, fitted to its assembled
    // coordinates (mocoinverse_coordinates.sto).
    let (labels, _) = csv("opensim_kinematics.csv");
    let names = independent_coordinates(&labels);
    assert_eq!(names.len(), 29);
    let motion = read_motion("mocoinverse_coordinates.sto", &names);
    for (_, ratio, at) in compare(&motion, &names, "opensim_kinematics.csv") {
        assert!(ratio < 1.0, "{ratio} × the tolerance at {at}");
    }
}

#[test]
fn assembly_moves_the_coordinates_by_nanoradians() {
    // MocoInverse assembles the model at every row (Model::assemble, accuracy 1e-9) before it
    // fits its splines: the coordinates it prescribes differ from coordinates.sto by the
    // assembler's tolerance, which the second derivative amplifies by about 1/h².
    let (labels, _) = csv("opensim_kinematics.csv");
    let names = independent_coordinates(&labels);
    let raw = read_motion("coordinates.sto", &names);
    let assembled = read_motion("mocoinverse_coordinates.sto", &names);
    let mut largest = [0.0f64; 3];
    for (c, _) in names.iter().enumerate() {
        for k in 0..=1130 {
            let t = 0.48 + 0.001 * k as f64;
            let (a, b) = (raw.sample(c, t), assembled.sample(c, t));
            let differences = [
                a.value - b.value,
                a.speed - b.speed,
                a.acceleration - b.acceleration,
            ];
            for (l, d) in largest.iter_mut().zip(differences) {
                *l = l.max(d.abs());
            }
        }
    }
    println!("coordinates.sto − assembled: largest |Δq|, |Δq̇|, |Δq̈| = {largest:?}");
    assert!(largest[0] < 1e-8, "{largest:?}");
    assert!(largest[0] > 0.0);
}

/// coordinates.sto's times and the columns of `names`, parsed independently of musco.
fn coordinates_sto(names: &[String]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(data("coordinates.sto")).unwrap();
    let mut lines = text.lines().skip_while(|l| *l != "endheader").skip(1);
    let labels: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let indices: Vec<usize> = names
        .iter()
        .map(|n| {
            labels
                .iter()
                .position(|l| l.ends_with(&format!("/{n}/value")))
                .unwrap()
        })
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split('\t').map(|v| v.parse().unwrap()).collect())
        .collect();
    let times = rows.iter().map(|r| r[0]).collect();
    let columns = indices
        .iter()
        .map(|&i| rows.iter().map(|r| r[i]).collect())
        .collect();
    (times, columns)
}

#[test]
fn the_spline_interpolates_the_data_and_its_derivatives_are_its_slopes() {
    let (labels, _) = csv("opensim_kinematics.csv");
    let names = independent_coordinates(&labels);
    let motion = read_motion("coordinates.sto", &names);
    let (times, columns) = coordinates_sto(&names);
    for (c, column) in columns.iter().enumerate() {
        let peak = column.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for (t, v) in times.iter().zip(column) {
            let error = (motion.sample(c, *t).value - v).abs();
            assert!(error <= 1e-14 * peak, "{} at {t}: {error:e}", names[c]);
        }
        // Central differences, step δ: error δ²/6 · q⁽⁴⁾ for q̇ from q, δ²/6 · q⁽⁵⁾ for q̈
        // from q̇; bounded by comparing with the step halved (Richardson).
        let delta = 2e-5;
        for k in 0..200 {
            let t = 0.5 + 1.1 * k as f64 / 199.0 + 3.7e-4;
            let at = |t: f64| motion.sample(c, t);
            let slope = |f: &dyn Fn(f64) -> f64, d: f64| (f(t + d) - f(t - d)) / (2.0 * d);
            let value = |t: f64| at(t).value;
            let speed = |t: f64| at(t).speed;
            let s = at(t);
            for (analytic, f, what) in [
                (s.speed, &value as &dyn Fn(f64) -> f64, "speed"),
                (s.acceleration, &speed, "acceleration"),
            ] {
                let (coarse, fine) = (slope(f, delta), slope(f, delta / 2.0));
                let extrapolated = (4.0 * fine - coarse) / 3.0;
                let scale = analytic.abs().max(1.0);
                assert!(
                    (extrapolated - analytic).abs() < 1e-6 * scale,
                    "{} {what} at {t}: {analytic} vs {extrapolated}",
                    names[c]
                );
            }
        }
    }
}

/// A temporary storage file with `text`.
fn temporary(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn degrees_and_bare_labels_give_radians_and_a_quadratic_is_exact() {
    // An IK .mot file: bare labels, degrees, a speed column to ignore, a translation in
    // metres. A natural quintic spline reproduces a quadratic, ends and all.
    let knee = |t: f64| (10.0 + 40.0 * t - 25.0 * t * t, 40.0 - 50.0 * t, -50.0);
    let tx = |t: f64| 0.2 + 1.3 * t + 0.4 * t * t;
    let mut text = String::from("ik\nversion=1\nnRows=41\nnColumns=4\ninDegrees=yes\nendheader\n");
    text.push_str("time\tknee_angle_r\t/jointset/walker_knee_r/knee_angle_r/speed\tpelvis_tx\n");
    for k in 0..=40 {
        let t = 0.1 + 0.025 * k as f64;
        text.push_str(&format!("{t}\t{}\t999\t{}\n", knee(t).0, tx(t)));
    }
    let dir = tempfile::tempdir().unwrap();
    let path = temporary(&dir, "ik.mot", &text);
    let window = TimeWindow {
        start: 0.1,
        end: 1.1,
    };
    let motion = Motion::read(
        &path,
        &["pelvis_tx", "knee_angle_r"],
        &is_rotational,
        window,
    )
    .unwrap();
    assert_eq!(motion.names(), ["pelvis_tx", "knee_angle_r"]);
    for t in [0.1, 0.1234, 0.6, 1.0999, 1.1] {
        let (q, u, a) = knee(t);
        let s = motion.sample(1, t);
        let deg = std::f64::consts::PI / 180.0;
        assert!((s.value - q * deg).abs() < 1e-12, "t {t}");
        assert!((s.speed - u * deg).abs() < 1e-9, "t {t}");
        assert!(
            (s.acceleration - a * deg).abs() < 1e-6,
            "t {t}: {}",
            s.acceleration
        );
        assert!((motion.sample(0, t).value - tx(t)).abs() < 1e-12);
        assert!((motion.sample(0, t).acceleration - 0.8).abs() < 1e-6);
    }
    let mut all = [Default::default(); 2];
    motion.sample_all(0.6, &mut all);
    assert_eq!(all, [motion.sample(0, 0.6), motion.sample(1, 0.6)]);
}

/// The message of reading `text` as a motion of pelvis_tx over `window`.
fn motion_error(text: &str, window: TimeWindow) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = temporary(&dir, "bad.sto", text);
    let error = Motion::read(&path, &["pelvis_tx"], &is_rotational, window).unwrap_err();
    assert!(error.is_bad_input());
    error.to_string()
}

#[test]
fn bad_motions_name_the_file_line_and_column() {
    let head = "inDegrees=no\nendheader\ntime\t/jointset/ground_pelvis/pelvis_tx/value\tknee\n";
    let rows = "0\t1\t2\n0.1\t1\t2\n0.2\t1\t2\n0.3\t1\t2\n";
    let window = TimeWindow {
        start: 0.0,
        end: 0.3,
    };
    let outside = motion_error(
        &format!("{head}{rows}"),
        TimeWindow {
            start: 0.05,
            end: 0.5,
        },
    );
    assert!(
        outside.contains("bad.sto")
            && outside.contains("[0.05, 0.5] s")
            && outside.contains("[0, 0.3] s"),
        "{outside}"
    );
    let nan = motion_error(&format!("{head}{rows}0.4\tNaN\t2\n"), window);
    assert!(
        nan.contains("bad.sto, line 8: column `/jointset/ground_pelvis/pelvis_tx/value`"),
        "{nan}"
    );
    let back = motion_error(&format!("{head}0\t1\t2\n0.1\t1\t2\n0.05\t1\t2\n"), window);
    assert!(back.contains("bad.sto, line 6: column `time`"), "{back}");
    let missing = motion_error(
        &format!("inDegrees=no\nendheader\ntime\tknee\tspeed/speed\n{rows}"),
        window,
    );
    assert!(
        missing.contains("bad.sto, line 3: no column for coordinate `pelvis_tx`")
            && missing.contains("are: knee"),
        "{missing}"
    );
    let degrees = motion_error(&format!("endheader\ntime\tpelvis_tx\tknee\n{rows}"), window);
    assert!(degrees.contains("inDegrees=yes"), "{degrees}");
    let twice = motion_error(
        &format!("inDegrees=no\nendheader\ntime\tpelvis_tx\t/jointset/ground_pelvis/pelvis_tx/value\n{rows}"),
        window,
    );
    assert!(twice.contains("two columns"), "{twice}");
}

/// The 29 free coordinates, in the order of `opensim_generalized_forces.csv`.
fn free_coordinates() -> Vec<String> {
    let (labels, _) = csv("opensim_generalized_forces.csv");
    labels[1..].to_vec()
}

#[test]
fn generalized_forces_from_csv_are_the_table_at_its_times() {
    let names = free_coordinates();
    assert_eq!(names.len(), 29);
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let forces =
        GeneralizedForces::read(&data("opensim_generalized_forces.csv"), &refs, &[], WINDOW)
            .unwrap();
    let (_, rows) = csv("opensim_generalized_forces.csv");
    let mut out = vec![0.0; names.len()];
    for row in &rows {
        forces.values_into(row[0], &mut out);
        for (c, (ours, theirs)) in out.iter().zip(&row[1..]).enumerate() {
            assert!(
                (ours - theirs).abs() <= 1e-13 * theirs.abs().max(1.0),
                "{} at {}",
                names[c],
                row[0]
            );
        }
    }
}

#[test]
fn inverse_dynamics_columns_fold_the_patellae_into_the_knees() {
    let names = free_coordinates();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    // subject_walk_scaled.osim: CoordinateCouplerConstraint β = 1 · knee angle + 0.
    let couplings = [
        Coupling {
            dependent: "knee_angle_r_beta",
            independent: "knee_angle_r",
            slope: 1.0,
        },
        Coupling {
            dependent: "knee_angle_l_beta",
            independent: "knee_angle_l",
            slope: 1.0,
        },
    ];
    let id = data("id_walk.sto");
    let folded = GeneralizedForces::read(&id, &refs, &couplings, WINDOW).unwrap();
    // Independently: the ID file's own numbers at its own times.
    let text = std::fs::read_to_string(&id).unwrap();
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let labels: Vec<&str> = lines.next().unwrap().split('\t').map(str::trim).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let column = |label: &str| labels.iter().position(|l| *l == label).unwrap();
    for row in rows
        .iter()
        .filter(|r| r[0] >= WINDOW.start && r[0] <= WINDOW.end)
    {
        for (c, name) in names.iter().enumerate() {
            let own = [format!("{name}_moment"), format!("{name}_force")]
                .iter()
                .find_map(|l| labels.contains(&l.as_str()).then(|| row[column(l)]))
                .unwrap();
            let expected = match name.as_str() {
                "knee_angle_r" | "knee_angle_l" => own + row[column(&format!("{name}_beta_force"))],
                _ => own,
            };
            let ours = folded.value(c, row[0]);
            assert!(
                (ours - expected).abs() <= 1e-12 * expected.abs().max(1.0),
                "{name} at {}",
                row[0]
            );
        }
    }
    // The same motion's inverse dynamics as MocoInverse computes it (the two differ by the
    // smoothing of the accelerations: up to about 10 N·m at the hips, more than the size of
    // the pelvis residuals): every joint's column is mapped to the right coordinate, its
    // moment closer to that coordinate's than to any other's.
    let (_, reference) = csv("opensim_generalized_forces.csv");
    let rms_difference = |c: usize, d: usize| {
        let sum: f64 = reference
            .iter()
            .map(|row| (folded.value(c, row[0]) - row[d + 1]).powi(2))
            .sum();
        (sum / reference.len() as f64).sqrt()
    };
    for (c, name) in names
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.starts_with("pelvis"))
    {
        let own = rms_difference(c, c);
        let (nearest_other, other) = (0..names.len())
            .filter(|&d| d != c)
            .map(|d| (rms_difference(c, d), d))
            .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
        println!(
            "{name}: RMS difference {own:.3} N·m, nearest other column {} at {nearest_other:.3}",
            names[other]
        );
        assert!(
            own < nearest_other,
            "{name}: {own} vs {} {nearest_other}",
            names[other]
        );
    }
}

#[test]
fn bad_generalized_forces_name_the_file_and_columns() {
    let dir = tempfile::tempdir().unwrap();
    let window = TimeWindow {
        start: 0.0,
        end: 0.2,
    };
    let head = "inDegrees=no\nendheader\ntime\tknee_angle_r_moment\tknee_angle_r_beta_force\n";
    let rows = "0\t1\t2\n0.1\t1\t2\n0.2\t1\t2\n";
    let read = |text: &str, coordinates: &[&str], couplings: &[Coupling]| {
        let path = temporary(&dir, "id.sto", text);
        GeneralizedForces::read(&path, coordinates, couplings, window)
            .unwrap_err()
            .to_string()
    };
    let missing = read(&format!("{head}{rows}"), &["hip_flexion_r"], &[]);
    assert!(
        missing.contains("id.sto, line 3: no column for coordinate `hip_flexion_r`")
            && missing.contains("columns are: knee_angle_r_moment, knee_angle_r_beta_force"),
        "{missing}"
    );
    let nan = read(
        &format!("{head}{rows}0.3\t1\tnan\n"),
        &["knee_angle_r"],
        &[],
    );
    assert!(
        nan.contains("id.sto, line 7: column `knee_angle_r_beta_force`"),
        "{nan}"
    );
    // Finite, but too large for the spline through the column (found by the fuzz suite).
    let huge = read(
        "inDegrees=no\nendheader\ntime\tknee_angle_r_moment\n0\t1\n0.1\t-1e308\n0.2\t1e308\n",
        &["knee_angle_r"],
        &[],
    );
    assert!(
        huge.contains(
            "id.sto: column `knee_angle_r_moment`: the spline through these values \
                       overflows (the largest is 1e308 in magnitude)"
        ),
        "{huge}"
    );
    let csv_path = temporary(&dir, "g.csv", "time,knee_angle_r\n0,1\n0.1,2\n0.2,3\n");
    let beta = [Coupling {
        dependent: "knee_angle_r_beta",
        independent: "knee_angle_r",
        slope: 1.0,
    }];
    let no_beta = GeneralizedForces::read(&csv_path, &["knee_angle_r"], &beta, window)
        .unwrap_err()
        .to_string();
    assert!(
        no_beta.contains("g.csv, line 1: no column for coordinate `knee_angle_r_beta`"),
        "{no_beta}"
    );
    let outside = GeneralizedForces::read(
        &csv_path,
        &["knee_angle_r"],
        &[],
        TimeWindow {
            start: 0.0,
            end: 0.3,
        },
    );
    assert!(outside.unwrap_err().to_string().contains("[0, 0.2] s"));
}
