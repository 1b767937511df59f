//! The `.osim` reader and the De Groote–Fregly conversion against OpenSim 4.6 itself: the
//! processed walking model of exampleMocoInverse (`tests/data/opensim-walking/
//! opensim_actuators.csv`: every muscle as OpenSim's `DeGrooteFregly2016Muscle`, every
//! coordinate actuator with the residuals and reserves of `ModOpAddResiduals(250, 50, 1)` and
//! `ModOpAddReserves(1)`), its free coordinates (the columns of
//! `opensim_generalized_forces.csv`), the class defaults of Thelen and De Groote–Fregly
//! muscles (opensim-core's `constructProperties`), and bad input.

use std::path::{Path, PathBuf};

use musco::opensim::conversion::{replace_muscles, ConversionOptions};
use musco::opensim::model::{Model, MotionType};
use musco::opensim::muscles::MuscleClass;
use musco::opensim::paths::{FunctionBasedPathSet, MuscleGeometry};
use musco::opensim::reserves::{add_reserves, add_residuals};
use musco::Error;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn walking(file: &str) -> PathBuf {
    root().join("datasets/opensim-walking").join(file)
}

fn vectors(file: &str) -> PathBuf {
    root().join("tests/data/opensim-walking").join(file)
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// The model as exampleMocoInverse's processor leaves it, in the processor's order:
/// welds, residuals, (muscle conversion), reserves.
fn processed() -> Model {
    let mut model = Model::read(&walking("subject_walk_scaled.osim")).unwrap();
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    add_residuals(&mut model, 250.0, 50.0, Some(1.0)).unwrap();
    add_reserves(&mut model, 1.0, None, false).unwrap();
    model
}

#[test]
fn coordinates_joints_and_couplers_are_read() {
    let mut model = Model::read(&walking("subject_walk_scaled.osim")).unwrap();
    assert_eq!(model.coordinates.len(), 33);
    assert_eq!(model.muscles.len(), 80);
    assert_eq!(model.coordinate_actuators.len(), 13);
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    assert_eq!(model.coordinates.len(), 31);
    assert!(model.coordinate("mtp_angle_r").is_none());
    let knee = &model.coordinates[model
        .coordinate("/jointset/walker_knee_r/knee_angle_r")
        .unwrap()];
    assert_eq!(knee.joint, "walker_knee_r");
    assert_eq!(knee.motion, MotionType::Rotational);
    assert!(knee.clamped && !knee.locked && !knee.parent_is_ground);
    let tx = &model.coordinates[model.coordinate("pelvis_tx").unwrap()];
    assert_eq!(tx.motion, MotionType::Translational);
    assert!(tx.parent_is_ground);
    let grounded: Vec<&str> = model
        .coordinates
        .iter()
        .filter(|c| c.parent_is_ground)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        grounded,
        [
            "pelvis_tilt",
            "pelvis_list",
            "pelvis_rotation",
            "pelvis_tx",
            "pelvis_ty",
            "pelvis_tz"
        ]
    );
    assert_eq!(model.couplers.len(), 2);
    let beta = model.coupler_of("knee_angle_r_beta").unwrap();
    assert_eq!(beta.independent, "knee_angle_r");
    assert_eq!(
        (beta.slope, beta.intercept, beta.scale_factor),
        (1.0, 0.0, 1.0)
    );
    assert!(model.is_constrained(model.coordinate("knee_angle_l_beta").unwrap()));
    // The free coordinates are the 29 columns of OpenSim's generalized forces, in order.
    let (header, _) = read_csv(&vectors("opensim_generalized_forces.csv"));
    let free: Vec<&str> = model
        .free_coordinates()
        .iter()
        .map(|&i| model.coordinates[i].name.as_str())
        .collect();
    assert_eq!(free, header[1..]);
    // And every coordinate is a column of OpenSim's kinematics, in order.
    let (header, _) = read_csv(&vectors("opensim_kinematics.csv"));
    let columns: Vec<&str> = header[1..]
        .iter()
        .filter_map(|h| h.strip_suffix("/value"))
        .collect();
    let all: Vec<&str> = model.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(all, columns);
}

fn number(text: &str) -> f64 {
    text.parse().unwrap()
}

fn flag(text: &str) -> bool {
    match text {
        "True" => true,
        "False" => false,
        other => panic!("not a flag: {other}"),
    }
}

#[test]
fn converted_muscles_and_coordinate_actuators_equal_opensims() {
    let model = processed();
    let muscles = replace_muscles(&model, &ConversionOptions::moco_inverse_example()).unwrap();
    let (header, rows) = read_csv(&vectors("opensim_actuators.csv"));
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let muscle_rows: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[1] == "DeGrooteFregly2016Muscle")
        .collect();
    assert_eq!(muscle_rows.len(), 80);
    assert_eq!(muscles.len(), 80);
    for (muscle, row) in muscles.iter().zip(&muscle_rows) {
        let expected = |name: &str| number(&row[column(name)]);
        let p = &muscle.properties;
        let b = &muscle.base;
        assert_eq!(muscle.name, row[0], "muscles in OpenSim's order");
        let pairs = [
            ("max_isometric_force", b.max_isometric_force),
            ("optimal_fiber_length", b.optimal_fiber_length),
            ("tendon_slack_length", b.tendon_slack_length),
            ("pennation_angle_at_optimal", b.pennation_angle_at_optimal),
            ("max_contraction_velocity", b.max_contraction_velocity),
            ("active_force_width_scale", p.active_force_width_scale),
            ("fiber_damping", p.fiber_damping),
            ("activation_time_constant", p.activation_time_constant),
            ("deactivation_time_constant", p.deactivation_time_constant),
            (
                "activation_dynamics_smoothing",
                p.activation_dynamics_smoothing,
            ),
            ("min_control", b.min_control),
            ("max_control", b.max_control),
        ];
        for (name, actual) in pairs {
            assert_eq!(actual, expected(name), "{}: {name}", muscle.name);
        }
        assert_eq!(
            p.ignore_passive_fiber_force,
            flag(&row[column("ignore_passive_fiber_force")])
        );
        assert_eq!(
            b.ignore_tendon_compliance,
            flag(&row[column("ignore_tendon_compliance")])
        );
        assert!(b.applies_force);
    }
    let actuator_rows: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[1] == "CoordinateActuator")
        .collect();
    assert_eq!(actuator_rows.len(), 13 + 6 + 10);
    assert_eq!(model.coordinate_actuators.len(), actuator_rows.len());
    for (actuator, row) in model.coordinate_actuators.iter().zip(&actuator_rows) {
        assert_eq!(actuator.name, row[0], "actuators in OpenSim's order");
        assert_eq!(actuator.coordinate, row[column("coordinate")]);
        assert_eq!(
            actuator.optimal_force,
            number(&row[column("optimal_force")])
        );
        assert_eq!(actuator.min_control, number(&row[column("min_control")]));
        assert_eq!(actuator.max_control, number(&row[column("max_control")]));
    }
}

#[test]
fn the_millard_muscles_keep_their_curves_strains_in_the_conversion() {
    let model = processed();
    let muscles = replace_muscles(&model, &ConversionOptions::default()).unwrap();
    let MuscleClass::Millard2012Equilibrium {
        fiber_strain_at_one_norm_force,
        default_activation,
        ..
    } = model.muscles[0].class
    else {
        panic!("a Millard muscle")
    };
    // The file gives 0.69999999999999996 (= 0.7) and leaves the tendon curve at its
    // default, 0.049.
    assert_eq!(fiber_strain_at_one_norm_force, 0.7);
    let p = &muscles[0].properties;
    assert_eq!(p.passive_fiber_strain_at_one_norm_force, 0.7);
    assert_eq!(p.tendon_strain_at_one_norm_force, 0.049);
    assert_eq!(p.default_activation, default_activation);
    // Without the processor's options the muscles are as replaceMuscles alone leaves them.
    assert_eq!(p.active_force_width_scale, 1.0);
    assert!(!p.ignore_passive_fiber_force);
    assert!(!muscles[0].base.ignore_tendon_compliance);
}

/// A one-joint model with one muscle of `class` whose body is `properties`.
fn tiny_model(class: &str, properties: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <Model name="tiny">
    <JointSet>
      <objects>
        <PinJoint name="elbow">
          <socket_parent_frame>/ground</socket_parent_frame>
          <coordinates>
            <Coordinate name="flexion"/>
          </coordinates>
        </PinJoint>
      </objects>
    </JointSet>
    <ForceSet>
      <objects>
        <{class} name="biceps">
          <GeometryPath name="path"/>
{properties}
        </{class}>
      </objects>
    </ForceSet>
  </Model>
</OpenSimDocument>
"#
    )
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn thelen_and_degroote_fregly_muscles_convert_with_their_class_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let thelen = write(
        &dir,
        "thelen.osim",
        &tiny_model(
            "Thelen2003Muscle",
            "<max_isometric_force>300</max_isometric_force><FmaxTendonStrain>0.033</FmaxTendonStrain>",
        ),
    );
    let model = Model::read(&thelen).unwrap();
    let m = &replace_muscles(&model, &ConversionOptions::default()).unwrap()[0];
    // Thelen2003Muscle::constructProperties: 0.015 s, 0.050 s, FmaxMuscleStrain 0.6,
    // minimum_activation (so min_control) 0.01; no fibre damping in Thelen's model.
    assert_eq!(m.base.max_isometric_force, 300.0);
    assert_eq!(m.properties.activation_time_constant, 0.015);
    assert_eq!(m.properties.deactivation_time_constant, 0.050);
    assert_eq!(m.properties.passive_fiber_strain_at_one_norm_force, 0.6);
    assert_eq!(m.properties.tendon_strain_at_one_norm_force, 0.033);
    assert_eq!(m.properties.fiber_damping, 0.0);
    assert_eq!(m.base.min_control, 0.01);
    assert_eq!(m.base.max_contraction_velocity, 10.0);
    assert_eq!(m.base.optimal_fiber_length, 0.1);
    assert_eq!(m.base.tendon_slack_length, 0.2);

    let dgf = write(
        &dir,
        "dgf.osim",
        &tiny_model(
            "DeGrooteFregly2016Muscle",
            "<active_force_width_scale>1.2</active_force_width_scale><fiber_damping>0.3</fiber_damping>",
        ),
    );
    let model = Model::read(&dgf).unwrap();
    let options = ConversionOptions {
        fiber_damping: Some(0.05),
        ignore_tendon_compliance: true,
        ..ConversionOptions::default()
    };
    let m = &replace_muscles(&model, &options).unwrap()[0];
    // DeGrooteFregly2016Muscle::constructProperties; Muscle's min_control 0.
    assert_eq!(m.properties.activation_time_constant, 0.015);
    assert_eq!(m.properties.deactivation_time_constant, 0.060);
    assert_eq!(m.properties.active_force_width_scale, 1.2);
    assert_eq!(
        m.properties.fiber_damping, 0.05,
        "the option overrides the file"
    );
    assert_eq!(m.base.min_control, 0.0);
    assert_eq!(m.base.max_isometric_force, 1000.0);
    assert!(m.base.ignore_tendon_compliance);
    let bad = ConversionOptions {
        active_force_width_scale: Some(0.5),
        ..ConversionOptions::default()
    };
    assert!(replace_muscles(&model, &bad).is_err());
}

/// The error's file, line and message.
fn fault(error: Error) -> (PathBuf, usize, String) {
    match error {
        Error::DataFile {
            path,
            line: Some(line),
            message,
        } => (path, line, message),
        other => panic!("expected a data-file error with a line, got {other:?}"),
    }
}

/// The 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

#[test]
fn an_unsupported_muscle_names_the_muscle_the_element_and_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_model("RigidTendonMuscle", "");
    let path = write(&dir, "rigid.osim", &text);
    let error = Model::read(&path).unwrap_err();
    assert!(error.is_bad_input());
    let (file, line, message) = fault(error);
    assert_eq!(file, path);
    assert_eq!(line, line_of(&text, "<RigidTendonMuscle"));
    assert!(
        message.contains("biceps") && message.contains("RigidTendonMuscle"),
        "{message}"
    );
    assert!(
        message.contains("Millard2012EquilibriumMuscle"),
        "{message}"
    );
}

#[test]
fn a_force_given_twice_names_both_lines() {
    let dir = tempfile::tempdir().unwrap();
    let single = tiny_model("Thelen2003Muscle", "");
    let start = single.find("        <Thelen2003Muscle").unwrap();
    let end = single.find("</Thelen2003Muscle>").unwrap() + "</Thelen2003Muscle>\n".len();
    let mut text = single.clone();
    text.insert_str(end, &single[start..end]);
    let path = write(&dir, "twice.osim", &text);
    let (file, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(file, path);
    let first = line_of(&text, "<Thelen2003Muscle");
    let second = text[..text.rfind("<Thelen2003Muscle").unwrap()]
        .matches('\n')
        .count()
        + 1;
    assert!(second > first);
    assert_eq!(line, second);
    assert!(
        message.contains(&format!(
            "second force named 'biceps' (the first is at line {first})"
        )),
        "{message}"
    );
}

/// The walking files in a temporary directory, with `edit` applied to the path set's text.
fn edited_paths(edit: impl Fn(&str) -> String) -> (tempfile::TempDir, PathBuf, String) {
    let dir = tempfile::tempdir().unwrap();
    let original =
        std::fs::read_to_string(walking("subject_walk_scaled_FunctionBasedPathSet.xml")).unwrap();
    let text = edit(&original);
    assert_ne!(text, original, "the edit changed nothing");
    let path = write(&dir, "paths.xml", &text);
    (dir, path, text)
}

fn walking_model() -> Model {
    let mut model = Model::read(&walking("subject_walk_scaled.osim")).unwrap();
    model.weld_joints(&["mtp_r", "mtp_l"]).unwrap();
    model
}

#[test]
fn a_polynomial_whose_dimension_does_not_match_its_coordinates_is_refused() {
    // addbrev_r: three coordinates; claim dimension 2.
    let (_dir, path, text) =
        edited_paths(|t| t.replacen("<dimension>3</dimension>", "<dimension>2</dimension>", 1));
    let (file, line, message) = fault(FunctionBasedPathSet::read(&path).unwrap_err());
    assert_eq!(file, path);
    assert_eq!(line, line_of(&text, "<dimension>2</dimension>"));
    assert!(
        message.contains("/forceset/addbrev_r") && message.contains("dimension 2"),
        "{message}"
    );
    assert!(message.contains("3 coordinates"), "{message}");
}

#[test]
fn a_coefficient_count_that_does_not_match_dimension_and_order_is_refused() {
    let (_dir, path, text) =
        edited_paths(|t| t.replacen("<coefficients>0.14245710812942461 ", "<coefficients>", 1));
    let (_, line, message) = fault(FunctionBasedPathSet::read(&path).unwrap_err());
    assert_eq!(line, line_of(&text, "<coefficients>-0.0047546446324692564"));
    assert!(
        message.contains("56 coefficients, got 55") && message.contains("addbrev_r"),
        "{message}"
    );
}

#[test]
fn a_polynomial_naming_an_unknown_coordinate_is_refused() {
    let (_dir, path, text) = edited_paths(|t| {
        t.replacen(
            "/jointset/hip_r/hip_flexion_r /jointset/hip_r/hip_adduction_r",
            "/jointset/hip_r/hip_flexion /jointset/hip_r/hip_adduction_r",
            1,
        )
    });
    let set = FunctionBasedPathSet::read(&path).unwrap();
    let (file, line, message) = fault(MuscleGeometry::new(&walking_model(), &set).unwrap_err());
    assert_eq!(file, path);
    assert_eq!(
        line,
        line_of(&text, "<coordinate_paths>/jointset/hip_r/hip_flexion ")
    );
    assert!(
        message.contains("addbrev_r") && message.contains("'/jointset/hip_r/hip_flexion'"),
        "{message}"
    );
}

#[test]
fn a_muscle_without_a_path_names_its_geometry_path_and_the_exports_that_work() {
    let (_dir, path, _) = edited_paths(|t| {
        let start = t
            .find("<FunctionBasedPath name=\"/forceset/bflh_r\"")
            .unwrap();
        let end =
            start + t[start..].find("</FunctionBasedPath>").unwrap() + "</FunctionBasedPath>".len();
        format!("{}{}", &t[..start], &t[end..])
    });
    let set = FunctionBasedPathSet::read(&path).unwrap();
    let model_path = walking("subject_walk_scaled.osim");
    let osim = std::fs::read_to_string(&model_path).unwrap();
    let (file, line, message) = fault(MuscleGeometry::new(&walking_model(), &set).unwrap_err());
    assert_eq!(file, model_path);
    let muscle_line = line_of(&osim, "<Millard2012EquilibriumMuscle name=\"bflh_r\"");
    assert_eq!(line, muscle_line + 2, "the line of its <GeometryPath>");
    assert!(
        message.contains("'bflh_r'") && message.contains("GeometryPath"),
        "{message}"
    );
    assert!(
        message.contains("FunctionBasedPathSet") && message.contains("_MomentArm_"),
        "{message}"
    );
}

#[test]
fn a_path_for_no_muscle_is_refused() {
    let (_dir, path, text) =
        edited_paths(|t| t.replacen("/forceset/addbrev_r", "/forceset/addbrev_x", 1));
    let set = FunctionBasedPathSet::read(&path).unwrap();
    let (_, line, message) = fault(MuscleGeometry::new(&walking_model(), &set).unwrap_err());
    assert_eq!(line, line_of(&text, "/forceset/addbrev_x"));
    assert!(
        message.contains("'addbrev_x'") && message.contains("no muscle"),
        "{message}"
    );
}

#[test]
fn a_coupler_with_a_function_musco_does_not_read_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let original = std::fs::read_to_string(walking("subject_walk_scaled.osim")).unwrap();
    let needle = "<coupled_coordinates_function>\n\t\t\t\t\t\t<LinearFunction>";
    assert!(original.contains(needle));
    let text = original
        .replacen(
            needle,
            "<coupled_coordinates_function>\n\t\t\t\t\t\t<SimmSpline>",
            1,
        )
        .replacen(
            "</LinearFunction>\n\t\t\t\t\t</coupled_coordinates_function>",
            "</SimmSpline>\n\t\t\t\t\t</coupled_coordinates_function>",
            1,
        );
    let path = write(&dir, "spline.osim", &text);
    let (_, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(line, line_of(&text, "<SimmSpline>"));
    assert!(
        message.contains("patellofemoral_knee_angle_r_con") && message.contains("SimmSpline"),
        "{message}"
    );
}

#[test]
fn welding_an_unknown_joint_changes_nothing() {
    let mut model = walking_model();
    let before = model.coordinates.len();
    let error = model
        .weld_joints(&["subtalar_r", "no_such_joint"])
        .unwrap_err();
    assert!(error.to_string().contains("no_such_joint"), "{error}");
    assert_eq!(model.coordinates.len(), before);
}

/// A model whose only joint is a `CustomJoint` to ground with these transform axes.
fn custom_joint_model(axes: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40600">
  <Model name="custom">
    <JointSet>
      <objects>
        <CustomJoint name="slide">
          <socket_parent_frame>ground_offset</socket_parent_frame>
          <coordinates>
            <Coordinate name="x"/>
            <Coordinate name="angle"><locked>true</locked><default_value>0.3</default_value></Coordinate>
          </coordinates>
          <frames>
            <PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent></PhysicalOffsetFrame>
          </frames>
          <SpatialTransform>
{axes}
          </SpatialTransform>
        </CustomJoint>
      </objects>
    </JointSet>
  </Model>
</OpenSimDocument>
"#
    )
}

fn axis(name: &str, coordinate: &str, function: &str) -> String {
    format!(
        "<TransformAxis name=\"{name}\"><coordinates>{coordinate}</coordinates><axis>1 0 0</axis>{function}</TransformAxis>"
    )
}

#[test]
fn custom_joint_motion_types_follow_opensims_rule_and_residuals_refuse_coupled_ones() {
    let dir = tempfile::tempdir().unwrap();
    let linear = |slope: f64| {
        format!("<LinearFunction><coefficients>{slope} 0</coefficients></LinearFunction>")
    };
    let spline = "<SimmSpline><x>0 1</x><y>0 1</y></SimmSpline>";
    // `angle` listed second but first on the transform: OpenSim's order follows the
    // transform. `x` moves a translation with slope −1 (translational) and a rotation through
    // a spline, which does not make it coupled once a unit-slope axis claims it.
    let axes = [
        axis("rotation1", "angle", &linear(1.0)),
        axis("rotation2", "x", spline),
        axis("translation1", "x", &linear(-1.0)),
    ]
    .join("\n");
    let path = write(&dir, "slide.osim", &custom_joint_model(&axes));
    let mut model = Model::read(&path).unwrap();
    let names: Vec<&str> = model.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["angle", "x"]);
    assert_eq!(model.coordinates[0].motion, MotionType::Rotational);
    assert_eq!(model.coordinates[1].motion, MotionType::Translational);
    assert!(model.coordinates.iter().all(|c| c.parent_is_ground));
    // The locked angle gets no residual and no reserve.
    add_residuals(&mut model, 100.0, 10.0, None).unwrap();
    add_reserves(&mut model, 1.0, Some(2.0), false).unwrap();
    assert_eq!(
        model.coordinate_actuators.len(),
        1,
        "x has its residual, so no reserve"
    );
    let residual = &model.coordinate_actuators[0];
    assert_eq!(residual.name, "residual_jointset_slide_x");
    assert_eq!(residual.optimal_force, 10.0);
    assert_eq!(
        (residual.min_control, residual.max_control),
        (f64::NEG_INFINITY, f64::INFINITY)
    );

    // A slope of 2 is not a pure translation: x is coupled, and a residual cannot be sized.
    let axes = [
        axis("rotation1", "angle", &linear(1.0)),
        axis("translation1", "x", &linear(2.0)),
    ]
    .join("\n");
    let text = custom_joint_model(&axes);
    let path = write(&dir, "coupled.osim", &text);
    let mut model = Model::read(&path).unwrap();
    assert_eq!(model.coordinates[1].motion, MotionType::Coupled);
    let (file, line, message) = fault(add_residuals(&mut model, 100.0, 10.0, None).unwrap_err());
    assert_eq!(file, path);
    assert_eq!(line, line_of(&text, "<Coordinate name=\"x\""));
    assert!(
        message.contains("/jointset/slide/x")
            && message.contains("neither rotational nor translational"),
        "{message}"
    );
    assert!(
        model.coordinate_actuators.is_empty(),
        "a refused call adds nothing"
    );
    // Reserves skip ground joints on request, and take the bound.
    add_reserves(&mut model, 1.0, Some(2.0), true).unwrap();
    assert!(model.coordinate_actuators.is_empty());
    add_reserves(&mut model, 1.0, Some(2.0), false).unwrap();
    let reserve = &model.coordinate_actuators[0];
    assert_eq!(reserve.name, "reserve_jointset_slide_x");
    assert_eq!((reserve.min_control, reserve.max_control), (-2.0, 2.0));
}

#[test]
fn malformed_and_old_files_and_bad_properties_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = tiny_model("Thelen2003Muscle", "");
    let old = good.replace("Version=\"40000\"", "Version=\"30000\"");
    let path = write(&dir, "old.osim", &old);
    let (_, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(line, 2);
    assert!(message.contains("OpenSim 4"), "{message}");

    let broken = good.replace("</ForceSet>", "");
    let path = write(&dir, "broken.osim", &broken);
    let (_, _, message) = fault(Model::read(&path).unwrap_err());
    assert!(message.contains("not well-formed XML"), "{message}");

    let text = tiny_model(
        "Thelen2003Muscle",
        "<optimal_fiber_length>0.1m</optimal_fiber_length>",
    );
    let path = write(&dir, "unit.osim", &text);
    let (_, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(line, line_of(&text, "<optimal_fiber_length>"));
    assert!(
        message.contains("<optimal_fiber_length>") && message.contains("'0.1m'"),
        "{message}"
    );

    let text = tiny_model(
        "Thelen2003Muscle",
        "<tendon_slack_length>NaN</tendon_slack_length>",
    );
    let path = write(&dir, "nan.osim", &text);
    let (_, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(line, line_of(&text, "<tendon_slack_length>"));
    assert!(message.contains("must be a number, got 'NaN'"), "{message}");

    // OpenSim refuses a min_control below minimum_activation.
    let text = tiny_model("Thelen2003Muscle", "<min_control>0.001</min_control>");
    let path = write(&dir, "low.osim", &text);
    let (_, line, message) = fault(Model::read(&path).unwrap_err());
    assert_eq!(line, line_of(&text, "<Thelen2003Muscle"));
    assert!(
        message.contains("min_control") && message.contains("biceps"),
        "{message}"
    );
}
