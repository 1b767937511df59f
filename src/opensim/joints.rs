//! Joints of an `.osim` file: their coordinates in OpenSim's order, each with its motion
//! type, and whether the joint's parent frame is ground (opensim-core 4.6: `CustomJoint.cpp`,
//! each joint class's `constructCoordinate` calls, `Frame::findBaseFrame`).

use roxmltree::Node;

use super::model::{Coordinate, Joint, Model, MotionType};
use super::xml::{child, describe, elements, Source};
use crate::error::Result;

/// Joint classes whose coordinates all have one motion type, in OpenSim's order
/// (`<Class>.h`'s `constructCoordinate` calls).
const JOINT_MOTIONS: &[(&str, &[MotionType])] = {
    use MotionType::{Rotational as R, Translational as T};
    &[
        ("WeldJoint", &[]),
        ("PinJoint", &[R]),
        ("SliderJoint", &[T]),
        ("UniversalJoint", &[R, R]),
        ("BallJoint", &[R, R, R]),
        ("GimbalJoint", &[R, R, R]),
        ("EllipsoidJoint", &[R, R, R]),
        ("PlanarJoint", &[R, T, T]),
        ("FreeJoint", &[R, R, R, T, T, T]),
        ("ScapulothoracicJoint", &[R, R, R, R]),
    ]
};

/// Reads one joint's coordinates into `model`.
pub(super) fn read_joint(source: &Source, joint: Node, model: &mut Model) -> Result<()> {
    let class_name = joint.tag_name().name();
    let name = joint
        .attribute("name")
        .ok_or_else(|| source.error(joint, format!("<{class_name}> has no name")))?;
    let listed: Vec<Node> = child(joint, "coordinates")
        .into_iter()
        .flat_map(elements)
        .filter(|c| c.tag_name().name() == "Coordinate")
        .collect();
    let motions: Vec<(Node, MotionType)> = if class_name == "CustomJoint" {
        custom_joint_motions(source, joint, &listed)?
    } else if let Some((_, motions)) = JOINT_MOTIONS.iter().find(|(c, _)| *c == class_name) {
        if listed.len() != motions.len() {
            return Err(source.error(
                joint,
                format!(
                    "{} lists {} coordinates; a {class_name} has {}",
                    describe(joint),
                    listed.len(),
                    motions.len()
                ),
            ));
        }
        listed
            .iter()
            .copied()
            .zip(motions.iter().copied())
            .collect()
    } else {
        return Err(source.error(
            joint,
            format!(
                "{}: musco does not read joints of class {class_name}; it reads CustomJoint \
                 and {}",
                describe(joint),
                JOINT_MOTIONS
                    .iter()
                    .map(|(c, _)| *c)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    let parent_is_ground = parent_is_ground(source, joint)?;
    for (element, motion) in motions {
        let coordinate_name = element
            .attribute("name")
            .ok_or_else(|| source.error(element, "<Coordinate> has no name"))?;
        let range = source.numbers(element, "range")?;
        let range = match range.as_slice() {
            [] => [-10.0, 10.0],
            [low, high] => [*low, *high],
            _ => {
                return Err(source.error(
                    element,
                    format!(
                        "<range> of {} must be two numbers, got {}",
                        describe(element),
                        range.len()
                    ),
                ))
            }
        };
        let has_function =
            child(element, "prescribed_function").is_some_and(|f| elements(f).next().is_some());
        model.coordinates.push(Coordinate {
            name: coordinate_name.to_string(),
            joint: name.to_string(),
            path: format!("/jointset/{name}/{coordinate_name}"),
            motion,
            default_value: source.number(element, "default_value", 0.0)?,
            range,
            clamped: source.flag(element, "clamped", false)?,
            locked: source.flag(element, "locked", false)?,
            prescribed: source.flag(element, "prescribed", false)? && has_function,
            free_to_satisfy_constraints: source.flag(
                element,
                "is_free_to_satisfy_constraints",
                false,
            )?,
            parent_is_ground,
            line: source.line(element),
        });
    }
    model.joints.push(Joint {
        name: name.to_string(),
        class_name: class_name.to_string(),
        line: source.line(joint),
    });
    Ok(())
}

/// A `CustomJoint`'s coordinates in the order of its `SpatialTransform` (OpenSim reorders
/// them so), each with the motion type `CustomJoint::constructCoordinates` gives it: the
/// last of its axes on which it acts through a `LinearFunction` of slope ±1 decides
/// (rotation1–3: rotational, translation1–3: translational); acting only through other
/// functions makes it coupled.
fn custom_joint_motions<'n, 'a>(
    source: &Source,
    joint: Node<'n, 'a>,
    listed: &[Node<'n, 'a>],
) -> Result<Vec<(Node<'n, 'a>, MotionType)>> {
    const AXES: [&str; 6] = [
        "rotation1",
        "rotation2",
        "rotation3",
        "translation1",
        "translation2",
        "translation3",
    ];
    let transform = child(joint, "SpatialTransform").ok_or_else(|| {
        source.error(
            joint,
            format!("{} has no <SpatialTransform>", describe(joint)),
        )
    })?;
    let mut axes: Vec<(Vec<String>, Option<Node>)> = vec![(Vec::new(), None); 6];
    for axis in elements(transform).filter(|a| a.tag_name().name() == "TransformAxis") {
        let Some(k) = AXES.iter().position(|n| Some(*n) == axis.attribute("name")) else {
            return Err(source.error(
                axis,
                format!(
                    "{}: a TransformAxis is named rotation1–3 or translation1–3",
                    describe(axis)
                ),
            ));
        };
        let names = source
            .text(axis, "coordinates")
            .map(|(t, _)| t.split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let function =
            elements(axis).find(|e| !matches!(e.tag_name().name(), "coordinates" | "axis"));
        axes[k] = (names, function);
    }
    let mut order: Vec<String> = Vec::new();
    for (names, _) in &axes {
        for n in names {
            if !order.contains(n) {
                order.push(n.clone());
            }
        }
    }
    let mut result = Vec::new();
    for name in &order {
        let element = listed
            .iter()
            .find(|c| c.attribute("name") == Some(name.as_str()))
            .ok_or_else(|| {
                source.error(
                    transform,
                    format!(
                        "the SpatialTransform of {} uses coordinate '{name}', which its \
                         <coordinates> does not list",
                        describe(joint)
                    ),
                )
            })?;
        let mut motion = None;
        for (k, (names, function)) in axes.iter().enumerate() {
            let Some(function) = function.filter(|_| names.contains(name)) else {
                continue;
            };
            let unit_slope = function.tag_name().name() == "LinearFunction"
                && matches!(source.numbers(function, "coefficients")?.first(), Some(s) if s.abs() == 1.0);
            if unit_slope {
                motion = Some(if k < 3 {
                    MotionType::Rotational
                } else {
                    MotionType::Translational
                });
            } else if motion.is_none() {
                motion = Some(MotionType::Coupled);
            }
        }
        let motion = motion.ok_or_else(|| {
            source.error(
                *element,
                format!(
                    "coordinate '{name}' of {} moves no axis of its SpatialTransform through \
                     a function",
                    describe(joint)
                ),
            )
        })?;
        result.push((*element, motion));
    }
    if let Some(extra) = listed.iter().find(|c| {
        !order
            .iter()
            .any(|n| Some(n.as_str()) == c.attribute("name"))
    }) {
        return Err(source.error(
            *extra,
            format!(
                "coordinate {} of {} moves no axis of its SpatialTransform",
                describe(*extra),
                describe(joint)
            ),
        ));
    }
    Ok(result)
}

/// Whether the joint's parent frame resolves to ground (`Frame::findBaseFrame` is
/// `Ground`): the frame named by `socket_parent_frame`, followed through the joint's own
/// offset frames (`<frames>`).
fn parent_is_ground(source: &Source, joint: Node) -> Result<bool> {
    let (mut frame, _) = source.text(joint, "socket_parent_frame").ok_or_else(|| {
        source.error(
            joint,
            format!(
                "{} has no <socket_parent_frame> (an OpenSim 4 joint names its parent frame)",
                describe(joint)
            ),
        )
    })?;
    let offsets: Vec<Node> = child(joint, "frames")
        .into_iter()
        .flat_map(elements)
        .collect();
    for _ in 0..=offsets.len() {
        let local = frame.trim_start_matches("./");
        match offsets.iter().find(|f| f.attribute("name") == Some(local)) {
            Some(offset) => {
                frame = source.text(*offset, "socket_parent").map_or("", |(t, _)| t);
            }
            None => return Ok(frame.rsplit('/').next() == Some("ground")),
        }
    }
    Err(source.error(
        joint,
        format!(
            "the offset frames of {} name each other in a loop",
            describe(joint)
        ),
    ))
}
