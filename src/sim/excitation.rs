//! Neural excitation u(t) for forward simulation: constant, step, a single pulse (twitch), a
//! pulse train (frequency, pulse width, duration), or a time series read from CSV.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{require_in_range, require_non_negative, require_positive, Error, Result};

/// An excitation history, chosen in the problem file by `kind`. Values lie in [0, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Excitation {
    /// u(t) = value.
    Constant {
        /// The excitation.
        value: f64,
    },
    /// u = `initial` before `time`, `final` from then on.
    Step {
        /// Excitation before the step.
        #[serde(default)]
        initial: f64,
        /// Excitation after the step.
        #[serde(rename = "final")]
        final_value: f64,
        /// Time of the step \[s\].
        time: f64,
    },
    /// One rectangular pulse of height `amplitude` on [start, start + width): a twitch.
    Pulse {
        /// Pulse onset \[s\].
        #[serde(default)]
        start: f64,
        /// Pulse width \[s\].
        width: f64,
        /// Pulse height.
        #[serde(default = "one")]
        amplitude: f64,
    },
    /// Rectangular pulses of height `amplitude` and width `pulse_width` every 1/`frequency`
    /// seconds from `start` for `duration` seconds (until the end when omitted).
    PulseTrain {
        /// Stimulation frequency \[Hz\].
        frequency: f64,
        /// Width of each pulse \[s\]; less than the period.
        pulse_width: f64,
        /// Pulse height.
        #[serde(default = "one")]
        amplitude: f64,
        /// First pulse onset \[s\].
        #[serde(default)]
        start: f64,
        /// Length of the train \[s\].
        #[serde(default)]
        duration: Option<f64>,
    },
    /// A time series from a CSV file, interpolated linearly, held constant outside its range.
    Table {
        /// CSV file, relative to the problem file.
        file: PathBuf,
        /// Name of the time column \[s\].
        #[serde(default = "time_column")]
        time_column: String,
        /// Name of the excitation column.
        #[serde(default = "excitation_column")]
        excitation_column: String,
        /// Times, filled from the file by [`Excitation::load_table`].
        #[serde(skip)]
        times: Vec<f64>,
        /// Values, filled from the file by [`Excitation::load_table`].
        #[serde(skip)]
        values: Vec<f64>,
    },
}

fn one() -> f64 {
    1.0
}
fn time_column() -> String {
    "time".into()
}
fn excitation_column() -> String {
    "excitation".into()
}

impl Excitation {
    /// u(t), right-continuous at the discontinuities.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Self::Constant { value } => *value,
            Self::Step {
                initial,
                final_value,
                time,
            } => {
                if t < *time {
                    *initial
                } else {
                    *final_value
                }
            }
            Self::Pulse {
                start,
                width,
                amplitude,
            } => {
                if t >= *start && t < start + width {
                    *amplitude
                } else {
                    0.0
                }
            }
            Self::PulseTrain {
                frequency,
                pulse_width,
                amplitude,
                start,
                duration,
            } => {
                let elapsed = t - start;
                if elapsed < 0.0 || duration.is_some_and(|d| elapsed >= d) {
                    return 0.0;
                }
                let period = 1.0 / frequency;
                let phase = elapsed - (elapsed / period).floor() * period;
                if phase < *pulse_width {
                    *amplitude
                } else {
                    0.0
                }
            }
            Self::Table { times, values, .. } => interpolate(times, values, t),
        }
    }

    /// u just before t = 0, the excitation the activation is in equilibrium with at the start.
    pub fn resting_value(&self) -> f64 {
        match self {
            Self::Constant { value } => *value,
            Self::Step { initial, .. } => *initial,
            Self::Pulse { .. } | Self::PulseTrain { .. } => 0.0,
            Self::Table { values, .. } => values.first().copied().unwrap_or(0.0),
        }
    }

    /// The first time at which u > 0 (the stimulation onset; 0 when active from the start).
    pub fn onset(&self) -> f64 {
        match self {
            Self::Constant { .. } => 0.0,
            Self::Step { initial, time, .. } => {
                if *initial > 0.0 {
                    0.0
                } else {
                    *time
                }
            }
            Self::Pulse { start, .. } | Self::PulseTrain { start, .. } => *start,
            Self::Table { times, values, .. } => times
                .iter()
                .zip(values)
                .find(|(_, &u)| u > 0.0)
                .map_or(0.0, |(&t, _)| t),
        }
    }

    /// u on the open interval (a, b) between two consecutive [`Excitation::breakpoints`],
    /// evaluated at t: piecewise-constant kinds take the interval's own value, so that a
    /// Runge–Kutta stage at an interval's end does not see the next interval's pulse.
    pub fn value_within(&self, t: f64, a: f64, b: f64) -> f64 {
        match self {
            Self::Table { .. } | Self::Constant { .. } => self.value(t),
            _ => self.value(0.5 * (a + b)),
        }
    }

    /// Times in (t0, t1) where u(t) is discontinuous (or has a kink, for tables).
    pub fn breakpoints(&self, t0: f64, t1: f64) -> Vec<f64> {
        let inside = |t: &f64| *t > t0 && *t < t1;
        match self {
            Self::Constant { .. } => Vec::new(),
            Self::Step { time, .. } => [*time].into_iter().filter(inside).collect(),
            Self::Pulse { start, width, .. } => {
                [*start, start + width].into_iter().filter(inside).collect()
            }
            Self::PulseTrain {
                frequency,
                pulse_width,
                start,
                duration,
                ..
            } => {
                let period = 1.0 / frequency;
                let end = duration.map_or(t1, |d| (start + d).min(t1));
                let mut points = Vec::new();
                let mut k = 0u64;
                loop {
                    let onset = start + k as f64 * period;
                    if onset >= end {
                        break;
                    }
                    points.push(onset);
                    points.push((onset + pulse_width).min(end));
                    k += 1;
                }
                if duration.is_some() {
                    points.push(end);
                }
                points.retain(inside);
                points
            }
            Self::Table { times, .. } => times.iter().copied().filter(inside).collect(),
        }
    }

    /// Reads the CSV of a [`Excitation::Table`] (a no-op for the other kinds); `problem_path`
    /// is the problem file, against which the table's path is resolved.
    pub fn load_table(&mut self, problem_path: &Path) -> Result<()> {
        if let Self::Table {
            file,
            time_column,
            excitation_column,
            times,
            values,
        } = self
        {
            let path = crate::io::problem_file::resolve_relative(problem_path, file);
            let columns = crate::io::table::read_columns(&path, &[time_column, excitation_column])
                .map_err(|e| crate::io::problem_file::unreadable_data_file("excitation.file", e))?;
            *times = columns[0].clone();
            *values = columns[1].clone();
            if times.len() < 2 {
                return Err(Error::DataFile {
                    path,
                    line: None,
                    message: "an excitation table needs at least 2 rows".into(),
                });
            }
            for (i, w) in times.windows(2).enumerate() {
                if w[1] <= w[0] {
                    return Err(Error::DataFile {
                        path,
                        line: Some(i + 3),
                        message: format!(
                            "time must increase; {} follows {}",
                            crate::error::number(w[1]),
                            crate::error::number(w[0])
                        ),
                    });
                }
            }
            for (i, &u) in values.iter().enumerate() {
                if !(0.0..=1.0).contains(&u) {
                    return Err(Error::DataFile {
                        path,
                        line: Some(i + 2),
                        message: format!(
                            "excitation {} in column `{excitation_column}` is outside [0, 1]",
                            crate::error::number(u)
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks values and times, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let unit = |name: &str, v: f64| require_in_range(&format!("{prefix}.{name}"), v, 0.0, 1.0);
        match self {
            Self::Constant { value } => unit("value", *value),
            Self::Step {
                initial,
                final_value,
                time,
            } => {
                unit("initial", *initial)?;
                unit("final", *final_value)?;
                require_non_negative(&format!("{prefix}.time"), *time)
            }
            Self::Pulse {
                start,
                width,
                amplitude,
            } => {
                unit("amplitude", *amplitude)?;
                require_non_negative(&format!("{prefix}.start"), *start)?;
                require_positive(&format!("{prefix}.width"), *width)
            }
            Self::PulseTrain {
                frequency,
                pulse_width,
                amplitude,
                start,
                duration,
            } => {
                unit("amplitude", *amplitude)?;
                require_positive(&format!("{prefix}.frequency"), *frequency)?;
                require_positive(&format!("{prefix}.pulse_width"), *pulse_width)?;
                require_non_negative(&format!("{prefix}.start"), *start)?;
                if let Some(d) = duration {
                    require_positive(&format!("{prefix}.duration"), *d)?;
                }
                if *pulse_width >= 1.0 / frequency {
                    return Err(Error::invalid(
                        format!("{prefix}.pulse_width"),
                        format!(
                            "{} s is not shorter than the period 1/{} Hz",
                            crate::error::number(*pulse_width),
                            crate::error::number(*frequency)
                        ),
                    ));
                }
                Ok(())
            }
            Self::Table { .. } => Ok(()),
        }
    }
}

/// Linear interpolation in a table with increasing `times`, constant outside it.
pub fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    match times.iter().position(|&ti| ti > t) {
        Some(0) => values[0],
        Some(i) => {
            let w = (t - times[i - 1]) / (times[i] - times[i - 1]);
            values[i - 1] + w * (values[i] - values[i - 1])
        }
        None => values[values.len() - 1],
    }
}
