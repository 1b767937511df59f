//! Muscle paths across one hinge joint (fig. 3.11 of the reference chapter): the muscle-tendon
//! length l_MT(θ) and the moment arm r(θ) = −dl_MT/dθ (the principle of virtual work; An et al.
//! 1984), so a muscle with r > 0 shortens as θ grows and its force F gives the moment r·F.
//!
//! * [`MusclePath::ConstantMomentArm`]: `l_MT = l_ref − r·(θ − θ_ref)`.
//! * [`MusclePath::StraightLine`]: origin O fixed on the proximal segment and insertion P on the
//!   distal one, both in the joint's plane with the joint centre at the origin; P rotates with θ,
//!   `P(θ) = R(θ)·P₀`, `l_MT = |P(θ) − O|`, and `r = (P(θ) × O)/l_MT` (the perpendicular distance of
//!   the joint centre from the line of action).
//! * [`MusclePath::Polynomial`]: `l_MT = Σ a_n θⁿ`, `r = −Σ n·a_n θⁿ⁻¹`.
//! * [`MusclePath::Linear`]: a translational coordinate x (a slider), `l_MT = offset + d·x`,
//!   `r = −d` (OpenSim's generalised moment arm −∂l_MT/∂q about a translational coordinate).
//!
//! The joint moment of several muscles is `M = Σ r_i F_i + τ_passive` ([`joint_moment`]).

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};

/// The path of a muscle across the joint, chosen in the problem file by `kind`.
/// Angles in radians, lengths in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MusclePath {
    /// Constant moment arm r: `l_MT(θ) = length_at_reference − r·(θ − reference_angle)`.
    ConstantMomentArm {
        /// r \[m\]; positive when the muscle's force turns the joint towards larger θ.
        moment_arm: f64,
        /// l_MT at the reference angle \[m\].
        length_at_reference: f64,
        /// The reference angle \[rad\].
        #[serde(default)]
        reference_angle: f64,
    },
    /// A straight line from an origin fixed on the proximal segment to an insertion on the
    /// distal segment (rotating with θ), in the joint's plane, joint centre at (0, 0) \[m\].
    StraightLine {
        /// Origin (x, y) \[m\], fixed.
        origin: [f64; 2],
        /// Insertion (x, y) \[m\] at θ = 0; it rotates about the joint centre with θ.
        insertion: [f64; 2],
    },
    /// A polynomial `l_MT(θ) = Σ a_n θⁿ` \[m, θ in rad\], coefficients from a_0 upwards.
    Polynomial {
        /// a_0, a_1, … \[m/radⁿ\].
        coefficients: Vec<f64>,
    },
    /// A translational coordinate x \[m\] (a slider): `l_MT(x) = offset + direction·x`.
    Linear {
        /// l_MT at x = 0 \[m\].
        #[serde(default)]
        offset: f64,
        /// dl_MT/dx: +1 when the unit lengthens as x grows, −1 when it shortens.
        #[serde(default = "unit_direction")]
        direction: f64,
    },
}

fn unit_direction() -> f64 {
    1.0
}

impl MusclePath {
    /// l_MT(θ) \[m\].
    pub fn length(&self, angle: f64) -> f64 {
        match self {
            Self::ConstantMomentArm {
                moment_arm,
                length_at_reference,
                reference_angle,
            } => length_at_reference - moment_arm * (angle - reference_angle),
            Self::StraightLine { origin, insertion } => {
                let p = rotate(*insertion, angle);
                (p[0] - origin[0]).hypot(p[1] - origin[1])
            }
            Self::Polynomial { coefficients } => coefficients
                .iter()
                .rev()
                .fold(0.0, |acc, &a| acc * angle + a),
            Self::Linear { offset, direction } => offset + direction * angle,
        }
    }

    /// Whether r does not depend on the coordinate (so that d²l_MT/dq² = 0).
    pub fn has_constant_moment_arm(&self) -> bool {
        matches!(self, Self::ConstantMomentArm { .. } | Self::Linear { .. })
    }

    /// r(θ) = −dl_MT/dθ \[m\].
    pub fn moment_arm(&self, angle: f64) -> f64 {
        match self {
            Self::ConstantMomentArm { moment_arm, .. } => *moment_arm,
            Self::StraightLine { origin, insertion } => {
                let p = rotate(*insertion, angle);
                let length = (p[0] - origin[0]).hypot(p[1] - origin[1]);
                (p[0] * origin[1] - p[1] * origin[0]) / length
            }
            Self::Polynomial { coefficients } => {
                let derivative = coefficients
                    .iter()
                    .enumerate()
                    .skip(1)
                    .rev()
                    .fold(0.0, |acc, (n, &a)| acc * angle + n as f64 * a);
                -derivative
            }
            Self::Linear { direction, .. } => -direction,
        }
    }

    /// dl_MT/dt = −r(θ)·dθ/dt \[m/s\], positive when the unit lengthens.
    pub fn lengthening_velocity(&self, angle: f64, angular_velocity: f64) -> f64 {
        -self.moment_arm(angle) * angular_velocity
    }

    /// Checks the parameters, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::ConstantMomentArm {
                moment_arm,
                length_at_reference,
                reference_angle,
            } => {
                if !moment_arm.is_finite() {
                    return Err(Error::invalid(
                        format!("{prefix}.moment_arm"),
                        format!("must be finite, got {moment_arm}"),
                    ));
                }
                if !reference_angle.is_finite() {
                    return Err(Error::invalid(
                        format!("{prefix}.reference_angle"),
                        format!("must be finite, got {reference_angle}"),
                    ));
                }
                require_positive(
                    &format!("{prefix}.length_at_reference"),
                    *length_at_reference,
                )
            }
            Self::StraightLine { origin, insertion } => {
                for (key, point) in [("origin", origin), ("insertion", insertion)] {
                    if !point.iter().all(|c| c.is_finite()) || point[0].hypot(point[1]) == 0.0 {
                        return Err(Error::invalid(
                            format!("{prefix}.{key}"),
                            format!("must be finite and away from the joint centre, got {point:?}"),
                        ));
                    }
                }
                Ok(())
            }
            Self::Polynomial { coefficients } => {
                if coefficients.is_empty() || !coefficients.iter().all(|c| c.is_finite()) {
                    return Err(Error::invalid(
                        format!("{prefix}.coefficients"),
                        format!("must be a non-empty list of finite numbers, got {coefficients:?}"),
                    ));
                }
                Ok(())
            }
            Self::Linear { offset, direction } => {
                if !(offset.is_finite() && direction.is_finite() && *direction != 0.0) {
                    return Err(Error::invalid(
                        format!("{prefix}.direction"),
                        format!(
                            "offset and direction must be finite and direction ≠ 0, got \
                             offset = {offset}, direction = {direction}"
                        ),
                    ));
                }
                Ok(())
            }
        }
    }

    /// The same path with every angle given in degrees converted to radians (`scale` = π/180
    /// for degrees, 1 for radians); lengths are unchanged.
    pub fn with_angle_scale(&self, scale: f64) -> Self {
        match self {
            Self::ConstantMomentArm {
                moment_arm,
                length_at_reference,
                reference_angle,
            } => Self::ConstantMomentArm {
                // r is per radian: −dl/dθ; the file gives m/rad whatever the angle unit.
                moment_arm: *moment_arm,
                length_at_reference: *length_at_reference,
                reference_angle: reference_angle * scale,
            },
            // A translational coordinate has no angle.
            Self::StraightLine { .. } | Self::Linear { .. } => self.clone(),
            // l = Σ a_n θ_fileⁿ with θ_file = θ/scale, so a_n(rad) = a_n/scaleⁿ.
            Self::Polynomial { coefficients } => Self::Polynomial {
                coefficients: coefficients
                    .iter()
                    .enumerate()
                    .map(|(n, a)| a / scale.powi(n as i32))
                    .collect(),
            },
        }
    }
}

/// P rotated by `angle` about the origin.
fn rotate(point: [f64; 2], angle: f64) -> [f64; 2] {
    let (sin, cos) = angle.sin_cos();
    [
        cos * point[0] - sin * point[1],
        sin * point[0] + cos * point[1],
    ]
}

/// The joint moment `M = Σ r_i F_i + τ_passive` \[N·m\] of muscles with moment arms `r_i` \[m\]
/// and forces `F_i` \[N\] (chapter fig. 3.11).
pub fn joint_moment(moment_arms: &[f64], forces: &[f64], passive_torque: f64) -> f64 {
    moment_arms
        .iter()
        .zip(forces)
        .map(|(r, f)| r * f)
        .sum::<f64>()
        + passive_torque
}

#[cfg(test)]
mod tests {
    use super::*;

    fn central_difference(path: &MusclePath, angle: f64) -> f64 {
        let step = 1e-6;
        -(path.length(angle + step) - path.length(angle - step)) / (2.0 * step)
    }

    #[test]
    fn moment_arms_match_finite_differences() {
        let paths = [
            MusclePath::ConstantMomentArm {
                moment_arm: 0.03,
                length_at_reference: 0.3,
                reference_angle: 1.0,
            },
            MusclePath::StraightLine {
                origin: [0.01, 0.28],
                insertion: [0.005, -0.045],
            },
            MusclePath::Polynomial {
                coefficients: vec![0.35, -0.02, 0.004, -0.001],
            },
            MusclePath::Linear {
                offset: 0.05,
                direction: -1.0,
            },
        ];
        for path in &paths {
            for angle in [0.1, 0.7, 1.3, 2.2] {
                let exact = path.moment_arm(angle);
                let numeric = central_difference(path, angle);
                assert!(
                    (exact - numeric).abs() < 1e-9,
                    "{path:?} at {angle}: {exact} vs {numeric}"
                );
            }
        }
    }

    #[test]
    fn straight_line_matches_law_of_cosines() {
        // Origin on the upper arm at distance a from the joint, insertion on the forearm at
        // distance b; the angle between the segments is π − θ when θ is the flexion angle.
        let (a, b) = (0.28, 0.045);
        let path = MusclePath::StraightLine {
            origin: [0.0, a],
            insertion: [0.0, -b],
        };
        for theta in [0.2, 0.9, 1.6, 2.4] {
            let included = std::f64::consts::PI - theta;
            let length = (a * a + b * b - 2.0 * a * b * included.cos()).sqrt();
            // r = a·b·sin(included)/l: twice the triangle's area over its base.
            let arm = a * b * included.sin() / length;
            assert!((path.length(theta) - length).abs() < 1e-14);
            assert!((path.moment_arm(theta) - arm).abs() < 1e-14, "{theta}");
        }
    }

    #[test]
    fn joint_moment_sums_muscles_and_passive_torque() {
        let m = joint_moment(&[0.03, -0.02], &[100.0, 50.0], 0.5);
        assert!((m - (3.0 - 1.0 + 0.5)).abs() < 1e-15);
    }

    #[test]
    fn angle_scale_converts_degree_paths_to_radians() {
        let scale = std::f64::consts::PI / 180.0;
        let in_degrees = MusclePath::Polynomial {
            coefficients: vec![0.3, -5e-4, 2e-6],
        };
        let in_radians = in_degrees.with_angle_scale(scale);
        for degrees in [10.0, 65.0, 120.0] {
            let radians: f64 = degrees * scale;
            let expected = 0.3 - 5e-4 * degrees + 2e-6 * degrees * degrees;
            assert!((in_radians.length(radians) - expected).abs() < 1e-14);
            // r = −dl/dθ per radian = −(dl/dθ_deg)·(180/π).
            let arm = -(-5e-4 + 4e-6 * degrees) / scale;
            assert!((in_radians.moment_arm(radians) - arm).abs() < 1e-12);
        }
        let constant = MusclePath::ConstantMomentArm {
            moment_arm: 0.04,
            length_at_reference: 0.3,
            reference_angle: 90.0,
        }
        .with_angle_scale(scale);
        assert!((constant.length(std::f64::consts::FRAC_PI_2) - 0.3).abs() < 1e-15);
    }
}
