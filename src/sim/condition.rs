//! Mechanical loading conditions for forward simulation: isometric (fixed muscle-tendon
//! length), isotonic (constant load after a quick release), or a prescribed muscle-tendon length.

use serde::{Deserialize, Serialize};

use crate::error::{require_non_negative, require_positive, Error, Result};

/// A prescribed muscle-tendon length history l_MT(t) \[m\], with its exact rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LengthHistory {
    /// l_MT(t) = mean + amplitude·sin(2π·frequency·t + phase).
    Sine {
        /// Mean length \[m\].
        mean: f64,
        /// Amplitude \[m\].
        amplitude: f64,
        /// Frequency \[Hz\].
        frequency: f64,
        /// Phase \[rad\].
        #[serde(default)]
        phase: f64,
    },
    /// l_MT = initial until `start`, then changing at `velocity` [m/s] (lengthening positive)
    /// for `duration` seconds, then constant.
    Ramp {
        /// Length before the ramp \[m\].
        initial: f64,
        /// Rate of change during the ramp [m/s] (positive: stretch).
        velocity: f64,
        /// Ramp onset \[s\].
        #[serde(default)]
        start: f64,
        /// Ramp duration \[s\].
        duration: f64,
    },
}

impl LengthHistory {
    /// (l_MT, dl_MT/dt) at time t.
    pub fn length_and_velocity(&self, t: f64) -> (f64, f64) {
        match *self {
            Self::Sine {
                mean,
                amplitude,
                frequency,
                phase,
            } => {
                let omega = 2.0 * std::f64::consts::PI * frequency;
                let angle = omega * t + phase;
                (
                    mean + amplitude * angle.sin(),
                    amplitude * omega * angle.cos(),
                )
            }
            Self::Ramp {
                initial,
                velocity,
                start,
                duration,
            } => {
                let elapsed = (t - start).clamp(0.0, duration);
                let moving = t >= start && t < start + duration;
                (
                    initial + velocity * elapsed,
                    if moving { velocity } else { 0.0 },
                )
            }
        }
    }

    /// Times in (t0, t1) where the rate jumps.
    pub fn breakpoints(&self, t0: f64, t1: f64) -> Vec<f64> {
        match *self {
            Self::Sine { .. } => Vec::new(),
            Self::Ramp {
                start, duration, ..
            } => [start, start + duration]
                .into_iter()
                .filter(|t| *t > t0 && *t < t1)
                .collect(),
        }
    }

    fn validate(&self, prefix: &str) -> Result<()> {
        match *self {
            Self::Sine {
                mean,
                amplitude,
                frequency,
                phase,
            } => {
                require_positive(&format!("{prefix}.mean"), mean)?;
                require_non_negative(&format!("{prefix}.frequency"), frequency)?;
                if !(amplitude.is_finite() && phase.is_finite()) || amplitude.abs() >= mean {
                    return Err(Error::invalid(
                        format!("{prefix}.amplitude"),
                        format!(
                            "must be finite and smaller than the mean length, got {}",
                            crate::error::number(amplitude)
                        ),
                    ));
                }
                Ok(())
            }
            Self::Ramp {
                initial,
                velocity,
                start,
                duration,
            } => {
                require_positive(&format!("{prefix}.initial"), initial)?;
                require_non_negative(&format!("{prefix}.start"), start)?;
                require_positive(&format!("{prefix}.duration"), duration)?;
                if !velocity.is_finite() || initial + velocity * duration <= 0.0 {
                    return Err(Error::invalid(
                        format!("{prefix}.velocity"),
                        format!(
                            "the ramp would end at a non-positive length ({} m/s)",
                            crate::error::number(velocity)
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// How the muscle-tendon unit is loaded, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoadingCondition {
    /// Both ends fixed: l_MT constant (the slack length l_opt·cos α_opt + l_ts when omitted).
    Isometric {
        /// l_MT \[m\].
        #[serde(default)]
        muscle_tendon_length: Option<f64>,
    },
    /// Held isometric at `muscle_tendon_length` until `release_time`, then the unit carries a
    /// constant `load` \[N\] and shortens (or lengthens) freely: a quick release to an isotonic
    /// contraction.
    Isotonic {
        /// l_MT before the release \[m\] (the slack length when omitted).
        #[serde(default)]
        muscle_tendon_length: Option<f64>,
        /// The load after the release \[N\].
        load: f64,
        /// Time of the release \[s\].
        release_time: f64,
        /// Delay after the release at which the shortening velocity is reported \[s\].
        #[serde(default = "default_measure_delay")]
        measure_delay: f64,
    },
    /// l_MT(t) prescribed.
    PrescribedLength {
        /// The length history.
        length: LengthHistory,
    },
}

fn default_measure_delay() -> f64 {
    0.01
}

impl LoadingCondition {
    /// Checks lengths, loads and times, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::Isometric {
                muscle_tendon_length,
            } => match muscle_tendon_length {
                Some(l) => require_positive(&format!("{prefix}.muscle_tendon_length"), *l),
                None => Ok(()),
            },
            Self::Isotonic {
                muscle_tendon_length,
                load,
                release_time,
                measure_delay,
            } => {
                if let Some(l) = muscle_tendon_length {
                    require_positive(&format!("{prefix}.muscle_tendon_length"), *l)?;
                }
                require_non_negative(&format!("{prefix}.load"), *load)?;
                require_non_negative(&format!("{prefix}.release_time"), *release_time)?;
                require_non_negative(&format!("{prefix}.measure_delay"), *measure_delay)
            }
            Self::PrescribedLength { length } => length.validate(&format!("{prefix}.length")),
        }
    }
}
