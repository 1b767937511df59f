//! The skeleton of a predictive problem, as written in a problem file: one degree of freedom,
//! a slider (a point mass on a line) or a hinge (a segment about a joint), with the bounds and
//! boundary values of its coordinate and speed. Its dynamics are in
//! `ocp::model::predictive`.

use serde::{Deserialize, Serialize};

use crate::error::{number, require_positive, Error, Result};

/// Bounds and boundary values of one variable, as written in a problem file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Value at t = 0, if fixed.
    #[serde(default)]
    pub initial: Option<f64>,
    /// Value at t = T, if fixed.
    #[serde(default, rename = "final")]
    pub final_value: Option<f64>,
}

impl Bounds {
    pub(crate) fn validate(&self, field: &str) -> Result<()> {
        let ok = |v: f64| (self.lower..=self.upper).contains(&v);
        if self.lower.is_nan() || self.upper.is_nan() || self.lower > self.upper {
            return Err(Error::invalid(
                format!("{field}.lower"),
                format!(
                    "lower bound {} is above the upper bound {}",
                    number(self.lower),
                    number(self.upper)
                ),
            ));
        }
        for (name, value) in [("initial", self.initial), ("final", self.final_value)] {
            if let Some(v) = value {
                if !ok(v) {
                    return Err(Error::invalid(
                        format!("{field}.{name}"),
                        format!(
                            "{} is outside the bounds [{}, {}]",
                            number(v),
                            number(self.lower),
                            number(self.upper)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The skeletal degree of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Skeleton {
    /// A point mass on a line.
    Slider {
        /// m \[kg\].
        mass: f64,
        /// Gravity along +x [m/s²] (9.81 for a vertical slider with x downward).
        #[serde(default)]
        gravity: f64,
        /// Position x \[m\].
        position: Bounds,
        /// Velocity ẋ [m/s].
        velocity: Bounds,
    },
    /// A segment rotating about a joint.
    Hinge {
        /// I about the joint [kg·m²].
        inertia: f64,
        /// m·g·d, the gravity moment at θ = 0 [N·m] (the segment horizontal at θ = 0).
        #[serde(default)]
        gravity_moment: f64,
        /// Viscous joint damping k [N·m·s/rad].
        #[serde(default)]
        damping: f64,
        /// Angle θ \[rad\].
        angle: Bounds,
        /// Angular velocity θ̇ [rad/s].
        angular_velocity: Bounds,
    },
}

impl Skeleton {
    /// Checks the skeleton's values, naming fields `skeleton.…`.
    pub fn validate(&self) -> Result<()> {
        match self {
            Skeleton::Slider {
                mass,
                position,
                velocity,
                ..
            } => {
                require_positive("skeleton.mass", *mass)?;
                position.validate("skeleton.position")?;
                velocity.validate("skeleton.velocity")?;
            }
            Skeleton::Hinge {
                inertia,
                angle,
                angular_velocity,
                damping,
                ..
            } => {
                require_positive("skeleton.inertia", *inertia)?;
                crate::error::require_non_negative("skeleton.damping", *damping)?;
                angle.validate("skeleton.angle")?;
                angular_velocity.validate("skeleton.angular_velocity")?;
            }
        }
        Ok(())
    }

    /// The coordinate's and the speed's values at t = 0, where fixed.
    pub fn initial_state(&self) -> (Option<f64>, Option<f64>) {
        match self {
            Skeleton::Slider {
                position, velocity, ..
            } => (position.initial, velocity.initial),
            Skeleton::Hinge {
                angle,
                angular_velocity,
                ..
            } => (angle.initial, angular_velocity.initial),
        }
    }

    /// The generalized force of everything but the muscles at coordinate q and speed q̇, and
    /// its partials (value, ∂/∂q, ∂/∂q̇): gravity m·g along the slider; for the hinge the
    /// gravity moment −m·g·d·cos θ (the segment horizontal at θ = 0) and damping −k·θ̇.
    pub fn passive_generalized_force(&self, q: f64, v: f64) -> (f64, f64, f64) {
        match *self {
            Skeleton::Slider { mass, gravity, .. } => (mass * gravity, 0.0, 0.0),
            Skeleton::Hinge {
                gravity_moment,
                damping,
                ..
            } => (
                -gravity_moment * q.cos() - damping * v,
                gravity_moment * q.sin(),
                -damping,
            ),
        }
    }

    /// ∂²/∂q² of [`Skeleton::passive_generalized_force`]: m·g·d·cos θ for the hinge's gravity
    /// moment, zero for the slider (its other second partials are zero).
    pub fn passive_generalized_force_curvature(&self, q: f64) -> f64 {
        match *self {
            Skeleton::Slider { .. } => 0.0,
            Skeleton::Hinge { gravity_moment, .. } => gravity_moment * q.cos(),
        }
    }

    /// The same skeleton with a hinge's angles and angular velocities given in the file's unit
    /// converted to radians (`scale` = π/180 for degrees, 1 for radians).
    pub fn with_angle_scale(&self, scale: f64) -> Self {
        let scaled = |b: Bounds| Bounds {
            lower: b.lower * scale,
            upper: b.upper * scale,
            initial: b.initial.map(|v| v * scale),
            final_value: b.final_value.map(|v| v * scale),
        };
        match *self {
            Self::Hinge {
                inertia,
                gravity_moment,
                damping,
                angle,
                angular_velocity,
            } if scale != 1.0 => Self::Hinge {
                inertia,
                gravity_moment,
                damping,
                angle: scaled(angle),
                angular_velocity: scaled(angular_velocity),
            },
            other => other,
        }
    }
}
