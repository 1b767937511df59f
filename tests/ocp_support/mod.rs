//! Problems with known solutions, shared by the `ocp_*` tests.
#![allow(dead_code)]

use musco::muscle::{HillTypeMuscle, MusclePath};
use musco::numerics::spline::CubicSpline;
use musco::ocp::problem::kinematics::Trajectory;
use musco::ocp::problem::{Motion, PrescribedMotion, RequiredMoment, SolverOptions};
use musco::ocp::{Boundary, Muscle, Objective, Problem, Scheme};

/// Joint angle of the isometric problems [rad].
pub const ANGLE: f64 = 1.1;
/// Activation time constant [s].
pub const TAU: f64 = 0.04;

/// A muscle at its optimal fibre length at [`ANGLE`] with constant moment arm `r` and no
/// passive force there: at rest its force per unit activation is exactly `f_max`.
pub fn isometric_muscle(name: &str, f_max: f64, r: f64) -> Muscle {
    let model = HillTypeMuscle::new(f_max, 0.1, 0.2);
    let path = MusclePath::ConstantMomentArm {
        moment_arm: r,
        length_at_reference: 0.3,
        reference_angle: ANGLE,
    };
    Muscle::first_order(name, model, path, TAU)
}

/// M(t) = 10 + 4 sin 2πt + cos 4πt [N·m] on [0, 1] s, periodic.
pub fn smooth_moment(t: f64) -> f64 {
    10.0 + 4.0 * (2.0 * std::f64::consts::PI * t).sin() + (4.0 * std::f64::consts::PI * t).cos()
}

/// dM/dt.
pub fn smooth_moment_rate(t: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI;
    4.0 * w * (w * t).cos() - 2.0 * w * (2.0 * w * t).sin()
}

/// The required moment as a fine table (its spline error is far below any mesh's).
pub fn moment_table(moment: impl Fn(f64) -> f64) -> RequiredMoment {
    let n = 4000;
    let times: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
    let values: Vec<f64> = times.iter().map(|&t| moment(t)).collect();
    RequiredMoment::Table(CubicSpline::smoothing(&times, &values, 0.0))
}

/// An isometric problem at [`ANGLE`] over [0, 1] s.
pub fn isometric_problem(
    muscles: Vec<Muscle>,
    moment: RequiredMoment,
    intervals: usize,
    scheme: Scheme,
    objective: Objective,
    boundary: Boundary,
) -> Problem {
    Problem {
        name: "isometric".into(),
        description: String::new(),
        muscles,
        motion: Motion::Prescribed(PrescribedMotion {
            trajectory: Trajectory::Polynomial {
                coefficients: vec![ANGLE],
            },
            required_moment: moment,
            passive_torque: None,
            groups: ["flexors".into(), "extensors".into()],
        }),
        coordinate: "/jointset/joint/angle".into(),
        initial_time: 0.0,
        final_time: 1.0,
        intervals,
        scheme,
        objective,
        boundary,
        reserve: None,
        tracking: None,
        solver: SolverOptions::default(),
    }
}

/// The bundled problems' directory.
pub fn problems_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Runs `musco solve` on `text` (written as `problem.toml` to a temporary directory with
/// `files`); returns the exit code, stderr and the number of result files left in the output
/// directory (musco's manifest of its own outputs aside).
pub fn solve_text(text: &str, files: &[(&str, &str)]) -> (i32, String, usize) {
    let dir = tempfile::tempdir().unwrap();
    let problem = dir.path().join("problem.toml");
    std::fs::write(&problem, text).unwrap();
    for (name, contents) in files {
        std::fs::write(dir.path().join(name), contents).unwrap();
    }
    let out = dir.path().join("out");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_musco"))
        .args([
            "solve",
            problem.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let left = if out.exists() {
        std::fs::read_dir(&out)
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                name != musco::io::output::MANIFEST && name != musco::io::output::LOCK
            })
            .count()
    } else {
        0
    };
    (
        output.status.code().unwrap(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
        left,
    )
}
