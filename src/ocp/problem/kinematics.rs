//! Prescribed kinematics θ(t) and its derivatives: closed-form families (derivatives by formula)
//! or a table (CSV or OpenSim `.sto`/`.mot`) fitted by a cubic smoothing spline
//! ([`crate::numerics::spline`]), whose first and second derivatives give θ̇ and θ̈.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::numerics::spline::{CubicSpline, SplineSample};

/// θ, θ̇, θ̈ at one instant \[rad, rad/s, rad/s²\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleSample {
    /// θ \[rad\].
    pub angle: f64,
    /// dθ/dt \[rad/s\].
    pub velocity: f64,
    /// d²θ/dt² \[rad/s²\].
    pub acceleration: f64,
}

/// A spline of θ gives θ, θ̇, θ̈.
impl From<SplineSample> for AngleSample {
    fn from(sample: SplineSample) -> Self {
        Self {
            angle: sample.value,
            velocity: sample.first_derivative,
            acceleration: sample.second_derivative,
        }
    }
}

/// A prescribed joint angle, in radians.
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    /// `θ = mean + Σ_n (cosine_n cos(nωt) + sine_n sin(nωt))`, ω = 2π/period.
    Fourier {
        /// Period \[s\].
        period: f64,
        /// Mean \[rad\].
        mean: f64,
        /// Cosine coefficients for n = 1, 2, … \[rad\].
        cosine: Vec<f64>,
        /// Sine coefficients for n = 1, 2, … \[rad\].
        sine: Vec<f64>,
    },
    /// `θ = Σ_n a_n tⁿ` \[rad/sⁿ\].
    Polynomial {
        /// a_0, a_1, ….
        coefficients: Vec<f64>,
    },
    /// A cubic spline through (or smoothing) tabulated values.
    Spline(CubicSpline),
}

impl Trajectory {
    /// θ and its derivatives at `time`.
    pub fn sample(&self, time: f64) -> AngleSample {
        match self {
            Self::Fourier {
                period,
                mean,
                cosine,
                sine,
            } => {
                let omega = 2.0 * std::f64::consts::PI / period;
                let mut sample = AngleSample {
                    angle: *mean,
                    velocity: 0.0,
                    acceleration: 0.0,
                };
                let harmonics = cosine.len().max(sine.len());
                for n in 1..=harmonics {
                    let a = cosine.get(n - 1).copied().unwrap_or(0.0);
                    let b = sine.get(n - 1).copied().unwrap_or(0.0);
                    let w = n as f64 * omega;
                    let (s, c) = (w * time).sin_cos();
                    sample.angle += a * c + b * s;
                    sample.velocity += w * (-a * s + b * c);
                    sample.acceleration += -w * w * (a * c + b * s);
                }
                sample
            }
            Self::Polynomial { coefficients } => {
                let mut sample = AngleSample {
                    angle: 0.0,
                    velocity: 0.0,
                    acceleration: 0.0,
                };
                for (n, &a) in coefficients.iter().enumerate() {
                    let nf = n as f64;
                    sample.angle += a * time.powi(n as i32);
                    if n >= 1 {
                        sample.velocity += nf * a * time.powi(n as i32 - 1);
                    }
                    if n >= 2 {
                        sample.acceleration += nf * (nf - 1.0) * a * time.powi(n as i32 - 2);
                    }
                }
                sample
            }
            Self::Spline(spline) => spline.sample(time).into(),
        }
    }
}

/// Columns read from a data table.
#[derive(Debug, Clone)]
pub struct TableColumns {
    /// The time column \[s\], strictly increasing.
    pub times: Vec<f64>,
    /// The requested column.
    pub values: Vec<f64>,
    /// `Some(true)` if an OpenSim header said `inDegrees=yes`.
    pub in_degrees: Option<bool>,
}

/// Reads `time_column` and `column` from a CSV file or an OpenSim `.sto`/`.mot` file (header
/// ending in `endheader`, tab-separated). Errors name the file, the line and the column.
pub fn read_table(path: &Path, time_column: &str, column: &str) -> Result<TableColumns> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let data_error = |line: Option<usize>, message: String| Error::DataFile {
        path: PathBuf::from(path),
        line,
        message,
    };
    let lines: Vec<&str> = text.lines().collect();
    let is_storage = lines.iter().any(|l| l.trim() == "endheader");
    let mut in_degrees = None;
    let (header_index, separator): (usize, Option<char>) = if is_storage {
        let end = lines
            .iter()
            .position(|l| l.trim() == "endheader")
            .unwrap_or(0);
        for line in &lines[..end] {
            if let Some(value) = line.trim().strip_prefix("inDegrees=") {
                in_degrees = Some(value.trim().eq_ignore_ascii_case("yes"));
            }
        }
        (end + 1, None)
    } else {
        (0, Some(','))
    };
    let split = |line: &'_ str| -> Vec<String> {
        match separator {
            Some(c) => line.split(c).map(|s| s.trim().to_string()).collect(),
            None => line.split_whitespace().map(|s| s.to_string()).collect(),
        }
    };
    let header = lines
        .get(header_index)
        .ok_or_else(|| data_error(None, "no column labels".into()))?;
    let labels = split(header);
    let find = |name: &str| {
        labels.iter().position(|l| l == name).ok_or_else(|| {
            data_error(
                Some(header_index + 1),
                format!("no column `{name}`; the columns are {}", labels.join(", ")),
            )
        })
    };
    let (time_index, value_index) = (find(time_column)?, find(column)?);
    let mut times = Vec::new();
    let mut values = Vec::new();
    for (offset, line) in lines[header_index + 1..].iter().enumerate() {
        let line_number = header_index + offset + 2;
        if line.trim().is_empty() {
            continue;
        }
        let fields = split(line);
        let parse = |index: usize, name: &str| -> Result<f64> {
            let field = fields.get(index).ok_or_else(|| {
                data_error(Some(line_number), format!("column `{name}` is missing"))
            })?;
            let value: f64 = field.parse().map_err(|_| {
                data_error(
                    Some(line_number),
                    format!("column `{name}`: `{field}` is not a number"),
                )
            })?;
            if !value.is_finite() {
                return Err(data_error(
                    Some(line_number),
                    format!("column `{name}`: {value} is not a finite number"),
                ));
            }
            Ok(value)
        };
        let time = parse(time_index, time_column)?;
        let value = parse(value_index, column)?;
        if let Some(&previous) = times.last() {
            if time <= previous {
                return Err(data_error(
                    Some(line_number),
                    format!(
                        "column `{time_column}`: time {} s does not increase (previous row: {} s)",
                        crate::error::number(time),
                        crate::error::number(previous)
                    ),
                ));
            }
        }
        times.push(time);
        values.push(value);
    }
    if times.len() < 3 {
        return Err(data_error(
            None,
            format!("needs at least 3 rows, has {}", times.len()),
        ));
    }
    Ok(TableColumns {
        times,
        values,
        in_degrees,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourier_derivatives_match_finite_differences() {
        let trajectory = Trajectory::Fourier {
            period: 1.3,
            mean: 1.0,
            cosine: vec![-0.5, 0.1],
            sine: vec![0.2],
        };
        check_derivatives(&trajectory, 0.37, 1e-7);
        let polynomial = Trajectory::Polynomial {
            coefficients: vec![0.3, -1.0, 2.0, 0.5],
        };
        check_derivatives(&polynomial, 0.61, 1e-7);
    }

    fn check_derivatives(trajectory: &Trajectory, time: f64, tolerance: f64) {
        let step = 1e-5;
        let (a, b, c) = (
            trajectory.sample(time - step),
            trajectory.sample(time),
            trajectory.sample(time + step),
        );
        let velocity = (c.angle - a.angle) / (2.0 * step);
        let acceleration = (c.velocity - a.velocity) / (2.0 * step);
        assert!(
            (velocity - b.velocity).abs() < tolerance,
            "{velocity} vs {}",
            b.velocity
        );
        assert!((acceleration - b.acceleration).abs() < tolerance * 10.0);
    }

    #[test]
    fn reads_storage_files_and_reports_bad_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("motion.mot");
        std::fs::write(
            &path,
            "motion\nversion=1\ninDegrees=yes\nendheader\ntime\telbow_flexion\tother\n\
             0.0\t30.0\t1\n0.5\t100.0\t1\n1.0\t30.0\t1\n",
        )
        .unwrap();
        let table = read_table(&path, "time", "elbow_flexion").unwrap();
        assert_eq!(table.times, vec![0.0, 0.5, 1.0]);
        assert_eq!(table.values, vec![30.0, 100.0, 30.0]);
        assert_eq!(table.in_degrees, Some(true));
        let missing = read_table(&path, "time", "shoulder")
            .unwrap_err()
            .to_string();
        assert!(
            missing.contains("line 5") && missing.contains("shoulder"),
            "{missing}"
        );
        std::fs::write(&path, "time,a\n0,1\n1,x\n2,3\n").unwrap();
        let bad = read_table(&path, "time", "a").unwrap_err().to_string();
        assert!(bad.contains("line 3") && bad.contains("`x`"), "{bad}");
    }
}
