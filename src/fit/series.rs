//! From a data file to fits: sign convention, the split into shortening (concentric) and
//! lengthening (eccentric) points, sanity checks on forces, the fits themselves and the
//! warnings a user should read. Series of a file are fitted in parallel and returned in file
//! order.

use std::path::PathBuf;

use rayon::prelude::*;

use crate::io::dataset::{ForceVelocityTable, SeriesData};

use super::eccentric::{fit_eccentric, EccentricFit};
use super::{bootstrap, fit_hill, BootstrapIntervals, FitOptions, HillFit, Points};

/// Negative forces down to this fraction of the largest force are kept as digitising noise.
pub const NEGATIVE_FORCE_TOLERANCE: f64 = 0.01;

/// What to do with each series.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeriesOptions {
    /// The concentric fit.
    pub fit: FitOptions,
    /// The file has shortening < 0 (flip the sign on reading).
    pub shortening_negative: bool,
    /// Also fit the eccentric branch to the lengthening points.
    pub eccentric: bool,
    /// Bootstrap replicates and seed.
    pub bootstrap: Option<(usize, u64)>,
}

/// Everything known about one fitted series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesReport {
    /// The file.
    pub file: PathBuf,
    /// The series label (`None` for a file without a series column).
    pub series: Option<String>,
    /// Velocity unit from the header.
    pub velocity_unit: Option<String>,
    /// Force unit from the header.
    pub force_unit: Option<String>,
    /// Shortening velocities (positive) of the concentric points.
    pub velocity: Vec<f64>,
    /// Forces of the concentric points.
    pub force: Vec<f64>,
    /// Lengthening velocities (negative) of the eccentric points.
    pub eccentric_velocity: Vec<f64>,
    /// Forces of the eccentric points.
    pub eccentric_force: Vec<f64>,
    /// The concentric fit, or why there is none.
    pub fit: Result<HillFit, String>,
    /// The eccentric fit when asked for.
    pub eccentric: Option<Result<EccentricFit, String>>,
    /// Bootstrap intervals when asked for.
    pub bootstrap: Option<BootstrapIntervals>,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

impl SeriesReport {
    /// Whether nothing could be fitted.
    pub fn failed(&self) -> bool {
        self.fit.is_err() && !matches!(self.eccentric, Some(Ok(_)))
    }

    /// `file` or `file [series]` for messages.
    pub fn label(&self) -> String {
        match &self.series {
            Some(s) => format!("{} [series {s}]", self.file.display()),
            None => self.file.display().to_string(),
        }
    }
}

fn line_list(lines: &[usize]) -> String {
    const SHOWN: usize = 8;
    let mut s: Vec<String> = lines.iter().take(SHOWN).map(usize::to_string).collect();
    if lines.len() > SHOWN {
        s.push("…".into());
    }
    s.join(", ")
}

/// Fits one series of `table`.
pub fn fit_series(
    table: &ForceVelocityTable,
    data: &SeriesData,
    options: &SeriesOptions,
) -> SeriesReport {
    let sign = if options.shortening_negative {
        -1.0
    } else {
        1.0
    };
    let mut report = SeriesReport {
        file: table.path.clone(),
        series: data.label.clone(),
        velocity_unit: table.velocity.unit.clone(),
        force_unit: table.force.unit.clone(),
        velocity: Vec::with_capacity(data.velocity.len()),
        force: Vec::with_capacity(data.velocity.len()),
        eccentric_velocity: Vec::new(),
        eccentric_force: Vec::new(),
        fit: Err(String::new()),
        eccentric: None,
        bootstrap: None,
        warnings: Vec::new(),
    };
    // Formatted only for messages (a batch of thousands of series rarely needs it).
    let where_ = || match &data.label {
        Some(label) => format!("{} [series {label}]", table.path.display()),
        None => table.path.display().to_string(),
    };
    let f_max = data.force.iter().copied().fold(f64::MIN, f64::max);
    let mut weights = data
        .weights
        .as_ref()
        .map(|_| Vec::with_capacity(data.velocity.len()));
    let mut eccentric_lines = Vec::new();
    let mut small_negative = Vec::new();
    for i in 0..data.velocity.len() {
        let (v, f, line) = (sign * data.velocity[i], data.force[i], data.lines[i]);
        if f < 0.0 {
            if f < -NEGATIVE_FORCE_TOLERANCE * f_max.abs() || f_max <= 0.0 {
                report.fit = Err(format!(
                    "{}, line {line}: force {f} is negative beyond digitising noise (a muscle \
                     pulls; tolerance {} % of the largest force)",
                    table.path.display(),
                    NEGATIVE_FORCE_TOLERANCE * 100.0
                ));
                return report;
            }
            small_negative.push(line);
        }
        if let Some(w) = &data.weights {
            if !(w[i] > 0.0) {
                report.fit = Err(format!(
                    "{}, line {line}: weight {} must be > 0",
                    table.path.display(),
                    w[i]
                ));
                return report;
            }
        }
        if v < 0.0 {
            report.eccentric_velocity.push(v);
            report.eccentric_force.push(f);
            eccentric_lines.push(line);
        } else {
            report.velocity.push(v);
            report.force.push(f);
            if let (Some(ws), Some(w)) = (weights.as_mut(), &data.weights) {
                ws.push(w[i]);
            }
        }
    }
    if !small_negative.is_empty() {
        report.warnings.push(format!(
            "{} slightly negative force(s) (lines {}) kept as digitising noise",
            small_negative.len(),
            line_list(&small_negative)
        ));
    }
    if !eccentric_lines.is_empty() {
        report.warnings.push(format!(
            "{} lengthening point(s) (v < 0 with shortening positive; lines {}) left out of the \
             concentric fit{}",
            eccentric_lines.len(),
            line_list(&eccentric_lines),
            if options.eccentric {
                "; fitted to the eccentric branch"
            } else {
                "; --eccentric fits the eccentric branch to them"
            }
        ));
    }
    let points = Points {
        velocity: &report.velocity,
        force: &report.force,
        weights: weights.as_deref(),
    };
    report.fit = fit_hill(&points, &options.fit).map_err(|e| format!("{}: {e}", where_()));
    if let Ok(fit) = &report.fit {
        if !fit.termination.converged() {
            report.warnings.push(format!(
                "the fit did not converge ({} after {} iterations)",
                fit.termination.describe(),
                fit.iterations
            ));
        }
        let identifiability = fit.identifiability;
        if !identifiability.identifiable() {
            let mut text = String::from("a and b are not identifiable from these data: ");
            text.push_str(&identifiability.reasons().join("; "));
            if identifiability.degrees_of_freedom > 0 {
                let v0 = if fit.v0.value.is_finite() && fit.v0.standard_error.is_finite() {
                    format!(
                        "v0 = {:.4} ± {:.2} (F = 0 at that velocity), ",
                        fit.v0.value, fit.v0.standard_error
                    )
                } else {
                    String::new()
                };
                text.push_str(&format!(
                    ". What the data do determine: {v0}F0 = {:.4} ± {:.2}, and the straight-line \
                     slope dF/dv = {:.4} ± {:.2}",
                    fit.constants.f0,
                    fit.standard_errors[2],
                    fit.linear_trend.slope.value,
                    fit.linear_trend.slope.standard_error
                ));
            }
            report.warnings.push(text);
        }
        if let Some((replicates, seed)) = options.bootstrap {
            let b = bootstrap(&points, &options.fit, fit, replicates, seed);
            if b.successful < replicates {
                report.warnings.push(format!(
                    "bootstrap: {} of {replicates} resamples could not be fitted and were dropped",
                    replicates - b.successful
                ));
            }
            report.bootstrap = Some(b);
        }
    }
    if options.eccentric {
        let f0 = report
            .fit
            .as_ref()
            .ok()
            .map(|f| f.constants.f0)
            .or(options.fit.fixed_f0);
        report.eccentric = Some(match f0 {
            Some(f0) => fit_eccentric(
                &report.eccentric_velocity,
                &report.eccentric_force,
                f0,
                report.fit.as_ref().ok().map(|f| &f.constants),
            )
            .map_err(|e| format!("{}: {e}", where_())),
            None => Err(format!(
                "{}: the eccentric fit needs F0: from a concentric fit or --f0",
                where_()
            )),
        });
        if report.fit.is_err() {
            if let Some(Ok(_)) = &report.eccentric {
                let reason = report.fit.as_ref().err().cloned().unwrap_or_default();
                report.warnings.push(format!(
                    "no concentric fit ({reason}); eccentric branch only"
                ));
            }
        }
    }
    report
}

/// Fits every series of `table` (in parallel), in file order.
pub fn fit_table(table: &ForceVelocityTable, options: &SeriesOptions) -> Vec<SeriesReport> {
    table
        .series
        .par_iter()
        .map(|data| fit_series(table, data, options))
        .collect()
}
