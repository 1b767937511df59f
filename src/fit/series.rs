//! From a data file to fits: sign convention, the split into shortening (concentric) and
//! lengthening (eccentric) points, sanity checks on forces, the fits themselves and the
//! warnings a user should read. Series of a file are fitted in parallel and returned in file
//! order.

use std::path::PathBuf;

use rayon::prelude::*;

use crate::io::dataset::{ForceVelocityTable, SeriesData};

use super::eccentric::{fit_eccentric, EccentricFit};
use super::{bootstrap, fit_hill, BootstrapIntervals, FitOptions, HillFit, Points};

/// Negative forces are fitted like any other point (noise around F = 0 near v0, with a
/// warning); only forces below −this fraction of the largest force are refused as not noise.
pub const GROSS_NEGATIVE_FORCE: f64 = 0.25;

/// Pearson correlation of force with shortening velocity above this, over the shortening
/// points: force rises with shortening velocity, the sign convention is reversed.
pub const REVERSED_CORRELATION: f64 = 0.5;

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
    /// Whether a failed `fit` is the data's fault (bad input, exit status 1: reversed sign
    /// convention, grossly negative forces, bad weights, too few points) rather than a fit
    /// that ran without a usable answer (exit status 2: degenerate or non-finite constants).
    pub bad_input: bool,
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

/// Evidence that the file's sign convention is the reverse of the one musco read it with,
/// after the sign flip: (without `eccentric`) fewer than 3 shortening points but more
/// lengthening ones, lengthening points pulling
/// less on average than shortening ones (a muscle pulls harder while lengthened), or force
/// rising with shortening velocity (corr > [`REVERSED_CORRELATION`]).
fn reversed_convention(report: &SeriesReport, eccentric: bool) -> Option<String> {
    let (nc, ne) = (report.velocity.len(), report.eccentric_velocity.len());
    // An all-lengthening file is what `--eccentric` fits.
    if !eccentric && nc < 3 && ne > nc {
        return Some(format!(
            "{ne} of {} velocities are lengthening (v < 0) and only {nc} shortening",
            nc + ne
        ));
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    if nc > 0 && ne > 0 {
        let (fc, fe) = (mean(&report.force), mean(&report.eccentric_force));
        if fe < fc {
            return Some(format!(
                "the lengthening points' mean force {fe:.6} is below the shortening points' \
                 {fc:.6} (a muscle pulls harder while lengthened)"
            ));
        }
    }
    if nc >= 3 {
        let (vm, fm) = (mean(&report.velocity), mean(&report.force));
        let (mut svv, mut sff, mut svf) = (0.0, 0.0, 0.0);
        for (&v, &f) in report.velocity.iter().zip(&report.force) {
            svv += (v - vm) * (v - vm);
            sff += (f - fm) * (f - fm);
            svf += (v - vm) * (f - fm);
        }
        let r = svf / (svv * sff).sqrt();
        if r > REVERSED_CORRELATION {
            return Some(format!(
                "force rises with shortening velocity (correlation {r:.3}); a Hill curve falls"
            ));
        }
    }
    None
}

/// The convention musco assumed, what the file's comments say about it, and the flag to change
/// it.
fn convention_hint(table: &ForceVelocityTable, shortening_negative: bool) -> String {
    let column = &table.velocity.name;
    let mut hint = if shortening_negative {
        format!(
            "Column `{column}` was read with shortening negative (--shortening-negative); \
             drop --shortening-negative if the file has shortening positive"
        )
    } else {
        format!(
            "Column `{column}` was read with shortening positive; pass --shortening-negative \
             if the file has shortening < 0"
        )
    };
    let stated = table.provenance.iter().find(|line| {
        let l = line.to_lowercase();
        l.contains("convention") || l.contains("shortening")
    });
    if let Some(line) = stated {
        hint.push_str(&format!(" (the file's header states: \"{}\")", line.trim()));
    }
    hint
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
        bad_input: false,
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
    let mut negative = Vec::new();
    for i in 0..data.velocity.len() {
        let (v, f, line) = (sign * data.velocity[i], data.force[i], data.lines[i]);
        if f < 0.0 {
            if f < -GROSS_NEGATIVE_FORCE * f_max.abs() || f_max <= 0.0 {
                report.fit = Err(format!(
                    "{}, line {line}: force {f} is negative far beyond noise (a muscle pulls; \
                     forces down to −{} % of the largest force are fitted)",
                    table.path.display(),
                    GROSS_NEGATIVE_FORCE * 100.0
                ));
                report.bad_input = true;
                return report;
            }
            negative.push(line);
        }
        if let Some(w) = &data.weights {
            if !(w[i] > 0.0) {
                report.fit = Err(format!(
                    "{}, line {line}: weight {} must be > 0",
                    table.path.display(),
                    w[i]
                ));
                report.bad_input = true;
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
    if let Some(evidence) = reversed_convention(&report, options.eccentric) {
        report.fit = Err(format!(
            "{}: the sign convention looks reversed: {evidence}. {}",
            where_(),
            convention_hint(table, options.shortening_negative)
        ));
        report.bad_input = true;
        return report;
    }
    if !negative.is_empty() {
        report.warnings.push(format!(
            "{} negative force(s) (lines {}) fitted as noise around F = 0",
            negative.len(),
            line_list(&negative)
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
    report.fit = fit_hill(&points, &options.fit).map_err(|e| {
        report.bad_input = e.is_bad_input();
        if e.is_bad_input() {
            format!("{}: {e}", where_())
        } else {
            format!(
                "{}: {e}. {}",
                where_(),
                convention_hint(table, options.shortening_negative)
            )
        }
    });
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
