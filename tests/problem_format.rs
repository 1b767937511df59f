//! The one problem-file schema (format 2): files in the older dialects are refused with the
//! renames that bring them to it, and a file poses prescribed kinematics or a skeleton.

use std::path::Path;

fn bundled(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(name),
    )
    .unwrap()
}

fn load_text(text: &str) -> Result<musco::ocp::Problem, String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, text).unwrap();
    musco::ocp::problem::load(&path).map_err(|e| e.to_string())
}

#[test]
fn old_muscle_redundancy_dialect_says_what_to_add() {
    let old = bundled("elbow_effort.toml").replace("format = 2\n", "");
    let message = load_text(&old).unwrap_err();
    assert!(message.contains("no `format` key"), "{message}");
    assert!(message.contains("write `format = 2`"), "{message}");
    // The old default scheme is named only where the file relied on it.
    assert!(!message.contains("scheme"), "{message}");
    let relied = old.replace("scheme = \"trapezoidal\"\n", "");
    let message = load_text(&relied).unwrap_err();
    assert!(message.contains("scheme = \"trapezoidal\""), "{message}");
}

#[test]
fn old_predictive_dialect_names_every_rename() {
    let old = bundled("hanging-mass.toml").replace("format = 2", "format = 1");
    let message = load_text(&old).unwrap_err();
    for expected in [
        "format 1",
        "[mesh]",
        "mesh_intervals",
        "attachment",
        "length_at_reference",
    ] {
        assert!(message.contains(expected), "missing {expected}: {message}");
    }
    // The message points at the line of the `format` key.
    let line = old.lines().position(|l| l.starts_with("format")).unwrap() + 1;
    assert!(message.contains(&format!("line {line}:")), "{message}");
}

#[test]
fn a_problem_is_prescribed_or_predictive_not_both() {
    let both = bundled("hanging-mass.toml")
        + "\n[kinematics]\nkind = \"polynomial\"\ncoefficients = [0.0]\n\
           [moment]\nkind = \"segment\"\ninertia = 0.1\nmass = 1.0\ncenter_of_mass_distance = 0.1\n";
    let message = load_text(&both).unwrap_err();
    assert!(message.contains("not both"), "{message}");
    let hanging = bundled("hanging-mass.toml");
    let start = hanging.find("[skeleton]").unwrap();
    let end = start + hanging[start..].find("\n\n").unwrap();
    let neither = format!("{}{}", &hanging[..start], &hanging[end..]);
    let message = load_text(&neither).unwrap_err();
    assert!(message.contains("kinematics"), "{message}");
}

#[test]
fn the_same_vocabulary_reads_both_kinds() {
    // One mesh table, one muscle spec and one path type: the hanging mass with its path
    // written as a constant moment arm (r = −1 about the slider) is the same problem (with a
    // typed start: the longer unit has no static equilibrium at x = 0.15 m).
    let written = "path = { kind = \"linear\", offset = 0.0, direction = 1.0 }";
    let hanging =
        bundled("hanging-mass.toml").replace("\"static-equilibrium\"", "0.14527117617992852");
    let linear = load_text(&hanging.replace(
        written,
        "path = { kind = \"linear\", offset = 0.05, direction = 1.0 }",
    ))
    .unwrap();
    let text = hanging.replace(
        written,
        "path = { kind = \"constant-moment-arm\", moment_arm = -1.0, length_at_reference = 0.05 }",
    );
    let arm = load_text(&text).unwrap();
    let (a, b) = (
        linear.muscles[0].path.as_ref().unwrap(),
        arm.muscles[0].path.as_ref().unwrap(),
    );
    assert_ne!(a, b);
    for x in [0.1, 0.13, 0.2] {
        assert_eq!(a.length(x), b.length(x));
        assert_eq!(a.moment_arm(x), b.moment_arm(x));
    }
    // A skeleton refuses what only prescribed kinematics have.
    let text = bundled("hanging-mass.toml") + "\n[reserve]\noptimal_moment = 1.0\nweight = 1.0\n";
    let message = load_text(&text).unwrap_err();
    assert!(message.contains("reserve"), "{message}");
}

#[test]
fn files_of_other_subcommands_are_named_as_such() {
    for (file, command) in [("twitch.toml", "simulate"), ("huxley_1957.toml", "huxley")] {
        let message = load_text(&bundled(file)).unwrap_err();
        assert!(
            message.contains(&format!("`musco {command}` problem file")),
            "{file}: {message}"
        );
        assert!(!message.contains("[mesh]"), "{file}: {message}");
    }
}

#[test]
fn prescribed_nonlinear_problems_read_their_scp_settings() {
    // The SCP iteration limit of the file reaches the nonlinear prescribed solve: one
    // interior-point iteration on held branches, then one trust-region subproblem from the
    // guess.
    let text =
        bundled("elbow_winters_stark_asymmetric.toml") + "\n[solver.scp]\nmax_iterations = 1\n";
    let problem = load_text(&text).unwrap();
    let solution = musco::ocp::solve(&problem).unwrap();
    assert_eq!(solution.scp_iterations(), Some(2));
    assert_eq!(solution.interior_point_iterations(), Some(1));
    assert_ne!(solution.status, musco::ocp::SolveStatus::Solved);
}

#[test]
fn a_static_equilibrium_start_is_refused_where_it_is_not_unique_or_conflicts() {
    // Three muscles hold the elbow: many activations balance it.
    let elbow = bundled("elbow-point-to-point.toml").replacen(
        "initial_activation = 0.05",
        "initial_activation = \"static-equilibrium\"",
        1,
    );
    let message = load_text(&elbow).unwrap_err();
    assert!(
        message.contains("muscles[0].initial_activation"),
        "{message}"
    );
    assert!(message.contains("one muscle"), "{message}");
    // The equilibrium fixes the tendon force, so a typed one conflicts.
    let compliant = bundled("hanging-mass-compliant.toml").replace(
        "initial_activation = \"static-equilibrium\"",
        "initial_activation = \"static-equilibrium\"\ninitial_tendon_force = 0.2",
    );
    let message = load_text(&compliant).unwrap_err();
    assert!(
        message.contains("muscles[0].initial_tendon_force"),
        "{message}"
    );
    // Not at rest: no static equilibrium.
    let moving = bundled("hanging-mass.toml").replace(
        "velocity = { lower = -1.0, upper = 1.0, initial = 0.0,",
        "velocity = { lower = -1.0, upper = 1.0, initial = 0.5,",
    );
    let message = load_text(&moving).unwrap_err();
    assert!(message.contains("at rest"), "{message}");
    // A mass too heavy for the muscle: the activation would exceed 1.
    let heavy = bundled("hanging-mass.toml").replace("mass = 0.5 ", "mass = 50.0 ");
    let message = load_text(&heavy).unwrap_err();
    assert!(message.contains("outside [0, 1]"), "{message}");
    // Any other string names what is accepted.
    let typo = bundled("hanging-mass.toml").replace("\"static-equilibrium\"", "\"equilibrium\"");
    let message = load_text(&typo).unwrap_err();
    assert!(message.contains("static-equilibrium"), "{message}");
}
