//! Prescribed kinematics θ(t) and its derivatives: closed-form families (derivatives by formula)
//! or a table (CSV or OpenSim `.sto`/`.mot`) fitted by a cubic smoothing spline (Reinsch 1967;
//! Green & Silverman 1994, ch. 2), whose first and second derivatives give θ̇ and θ̈.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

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
            Self::Spline(spline) => spline.sample(time),
        }
    }
}

/// A natural cubic spline given by its knot values and second derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    knots: Vec<f64>,
    values: Vec<f64>,
    second_derivatives: Vec<f64>,
}

impl CubicSpline {
    /// The cubic smoothing spline of `(times, values)` with smoothing parameter λ ≥ 0: it
    /// minimises `Σ (y_i − g(t_i))² + λ ∫ g''² dt` (λ = 0 interpolates). Reinsch's algorithm:
    /// `(R + λ QᵀQ) γ = Qᵀ y`, `g = y − λ Q γ` (Green & Silverman 1994, eqs. 2.4 and 2.23).
    /// `times` must be strictly increasing with at least 3 points.
    pub fn smoothing(times: &[f64], values: &[f64], smoothing: f64) -> Self {
        let n = times.len();
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let interior = n - 2;
        // Q is n × (n−2): column j (knot j+1) has 1/h_j, −1/h_j − 1/h_{j+1}, 1/h_{j+1}.
        let q_column = |j: usize| -> [(usize, f64); 3] {
            [
                (j, 1.0 / h[j]),
                (j + 1, -1.0 / h[j] - 1.0 / h[j + 1]),
                (j + 2, 1.0 / h[j + 1]),
            ]
        };
        // The symmetric pentadiagonal matrix R + λQᵀQ: bands 0, 1, 2.
        let mut band = vec![[0.0; 3]; interior];
        let mut rhs = vec![0.0; interior];
        for j in 0..interior {
            band[j][0] += (h[j] + h[j + 1]) / 3.0;
            if j + 1 < interior {
                band[j][1] += h[j + 1] / 6.0;
            }
            let cj = q_column(j);
            rhs[j] = cj.iter().map(|&(i, q)| q * values[i]).sum();
            for (offset, entry) in band[j].iter_mut().enumerate() {
                if j + offset >= interior {
                    break;
                }
                let ck = q_column(j + offset);
                let dot: f64 = cj
                    .iter()
                    .map(|&(i, a)| {
                        ck.iter()
                            .filter(|&&(k, _)| k == i)
                            .map(|&(_, b)| a * b)
                            .sum::<f64>()
                    })
                    .sum();
                *entry += smoothing * dot;
            }
        }
        let gamma_interior = solve_pentadiagonal(&band, &rhs);
        let mut smoothed = values.to_vec();
        for (j, g) in gamma_interior.iter().enumerate() {
            for (i, q) in q_column(j) {
                smoothed[i] -= smoothing * q * g;
            }
        }
        let mut second_derivatives = vec![0.0; n];
        second_derivatives[1..n - 1].copy_from_slice(&gamma_interior);
        Self {
            knots: times.to_vec(),
            values: smoothed,
            second_derivatives,
        }
    }

    /// First and last knot.
    pub fn range(&self) -> (f64, f64) {
        (self.knots[0], self.knots[self.knots.len() - 1])
    }

    /// g, g', g'' at `time` (clamped to the knot range's end pieces).
    pub fn sample(&self, time: f64) -> AngleSample {
        let n = self.knots.len();
        let i = match self.knots.partition_point(|&k| k <= time) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let h = self.knots[i + 1] - self.knots[i];
        let a = (self.knots[i + 1] - time) / h;
        let b = 1.0 - a;
        let (y0, y1) = (self.values[i], self.values[i + 1]);
        let (g0, g1) = (self.second_derivatives[i], self.second_derivatives[i + 1]);
        AngleSample {
            angle: a * y0 + b * y1 + ((a * a * a - a) * g0 + (b * b * b - b) * g1) * h * h / 6.0,
            velocity: (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * g0
                + (3.0 * b * b - 1.0) / 6.0 * h * g1,
            acceleration: a * g0 + b * g1,
        }
    }
}

/// Solves a symmetric positive definite pentadiagonal system given by its bands
/// (`band[j] = [A_jj, A_j,j+1, A_j,j+2]`) by banded LDLᵀ.
fn solve_pentadiagonal(band: &[[f64; 3]], rhs: &[f64]) -> Vec<f64> {
    let n = band.len();
    // L has unit diagonal and two sub-diagonals; d the pivots.
    let mut d = vec![0.0; n];
    let mut l1 = vec![0.0; n];
    let mut l2 = vec![0.0; n];
    for j in 0..n {
        let mut djj = band[j][0];
        if j >= 1 {
            djj -= l1[j - 1] * l1[j - 1] * d[j - 1];
        }
        if j >= 2 {
            djj -= l2[j - 2] * l2[j - 2] * d[j - 2];
        }
        d[j] = djj;
        if j + 1 < n {
            let mut a = band[j][1];
            if j >= 1 {
                a -= l1[j - 1] * d[j - 1] * l2[j - 1];
            }
            l1[j] = a / djj;
        }
        if j + 2 < n {
            l2[j] = band[j][2] / djj;
        }
    }
    let mut x = rhs.to_vec();
    for j in 0..n {
        if j >= 1 {
            x[j] -= l1[j - 1] * x[j - 1];
        }
        if j >= 2 {
            x[j] -= l2[j - 2] * x[j - 2];
        }
    }
    for j in 0..n {
        x[j] /= d[j];
    }
    for j in (0..n).rev() {
        if j + 1 < n {
            x[j] -= l1[j] * x[j + 1];
        }
        if j + 2 < n {
            x[j] -= l2[j] * x[j + 2];
        }
    }
    x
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
                        "column `{time_column}`: time {time} s does not increase (previous row: {previous} s)"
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
    fn interpolating_spline_converges_at_fourth_order() {
        let errors: Vec<f64> = [20usize, 40, 80]
            .iter()
            .map(|&n| {
                let times: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
                let values: Vec<f64> = times.iter().map(|t| (3.0 * t).sin()).collect();
                let spline = CubicSpline::smoothing(&times, &values, 0.0);
                (0..200)
                    .map(|i| 0.2 + 0.6 * i as f64 / 199.0)
                    .map(|t| (spline.sample(t).angle - (3.0 * t).sin()).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        let order = (errors[1] / errors[2]).log2();
        assert!(
            order > 3.5 && order < 4.5,
            "order {order}, errors {errors:?}"
        );
    }

    #[test]
    fn smoothing_spline_tends_to_the_least_squares_line() {
        // λ → ∞ leaves only the straight line with ∫g''² = 0: the least-squares line.
        let times: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        let values: Vec<f64> = times
            .iter()
            .map(|t| 2.0 * t + 0.3 * (7.0 * t).sin())
            .collect();
        let spline = CubicSpline::smoothing(&times, &values, 1e9);
        let n = times.len() as f64;
        let (mt, mv) = (
            times.iter().sum::<f64>() / n,
            values.iter().sum::<f64>() / n,
        );
        let slope = times
            .iter()
            .zip(&values)
            .map(|(t, v)| (t - mt) * (v - mv))
            .sum::<f64>()
            / times.iter().map(|t| (t - mt) * (t - mt)).sum::<f64>();
        let at = |t: f64| mv + slope * (t - mt);
        for t in [0.05, 0.5, 0.93] {
            assert!((spline.sample(t).angle - at(t)).abs() < 1e-6);
        }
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
