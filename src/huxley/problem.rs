//! A cross-bridge problem file (`musco huxley PROBLEM.toml`): the model, its grid, the steady
//! force-velocity curve to sample and an optional transient run, and the report they give,
//! including the Hill constants (eq. 3.1) that the rates imply, fitted by the project's fitter
//! [`crate::fit::fit_hill`] exactly as `musco fit` fits the written `force_velocity.csv`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::number;
use crate::error::{Error, Result};
use crate::fit::{fit_hill, FitOptions, HillFit, Points};
use crate::limits::Limits;
use crate::muscle::crossbridge::distribution::{CrossBridgeModel, Distribution, GridSpec};
use crate::muscle::crossbridge::rates::RateFunctions;
use crate::muscle::crossbridge::steady::{
    force_velocity_curve, steady_distribution, SteadyCurve, SteadyCurveSpec,
};
use crate::muscle::crossbridge::transient::{simulate, Transient, TransientSpec};
use crate::muscle::crossbridge::zahalak::{self, steady_moments, DistributionMoments};

/// The problem file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HuxleyProblem {
    /// f(x) and g(x).
    pub rates: RateFunctions,
    /// k of eq. 3.8 (with N and the bridge density absorbed; default 1).
    #[serde(default = "HuxleyProblem::default_stiffness")]
    pub stiffness: f64,
    /// The x-grid.
    pub grid: GridSpec,
    /// The steady force-velocity curve (default: 100 shortening points).
    #[serde(default)]
    pub steady: SteadyCurveSpec,
    /// Normalised velocities v_s/v_max at which the steady n(x) is reported (default 0, 0.25,
    /// 0.5, 1).
    #[serde(default = "HuxleyProblem::default_snapshot_velocities")]
    pub snapshot_velocities: Vec<f64>,
    /// An optional transient run.
    #[serde(default)]
    pub transient: Option<TransientSpec>,
    /// The work budget the run is checked against (not a file key: `--max-work`).
    #[serde(skip)]
    pub limits: Limits,
}

impl HuxleyProblem {
    fn default_stiffness() -> f64 {
        1.0
    }
    fn default_snapshot_velocities() -> Vec<f64> {
        vec![0.0, 0.25, 0.5, 1.0]
    }
}

/// The steady n(x) at one velocity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadySnapshot {
    /// v_s / v_max.
    pub normalized_velocity: f64,
    /// Cell centres.
    pub stretch: Vec<f64>,
    /// n/N (cell averages).
    pub attached: Vec<f64>,
    /// Huxley's closed-form n/N at the centres, where it exists.
    pub closed_form: Option<Vec<f64>>,
}

/// What a problem gives.
#[derive(Debug, Clone, PartialEq)]
pub struct HuxleyReport {
    /// The numerical steady force-velocity curve.
    pub curve: SteadyCurve,
    /// Huxley's closed-form v_max (Huxley rates only).
    pub closed_form_max_velocity: Option<f64>,
    /// Closed-form F/F0 at each curve point, where it exists.
    pub closed_form_force: Vec<Option<f64>>,
    /// Hill's eq. 3.1 fitted to the shortening points (v_s/v_max, F/F0) with the default
    /// [`FitOptions`] (force residuals, a, b, F0 free): what `musco fit force_velocity.csv`
    /// gives.
    pub hill_fit: HillFit,
    /// Steady n(x) at the requested velocities.
    pub steady_snapshots: Vec<SteadySnapshot>,
    /// Zahalak's distribution-moment steady F/F0 at each curve point (F0 of the full model).
    pub zahalak_force: Vec<f64>,
    /// The transient run, if one was asked for.
    pub transient: Option<Transient>,
    /// The same run with Zahalak's moment model: F/F0 (its own F0) at each sample time.
    pub zahalak_transient_force: Vec<f64>,
}

impl HuxleyReport {
    /// Largest |F_Hill(v) − F| over the fitted (shortening) points, in F0: how far Huxley's
    /// curve is from a hyperbola.
    pub fn hill_fit_max_residual(&self) -> f64 {
        self.curve
            .points
            .iter()
            .filter(|p| p.normalized_velocity >= 0.0)
            .map(|p| {
                (self.hill_fit.constants.force(p.normalized_velocity) - p.normalized_force).abs()
            })
            .fold(0.0, f64::max)
    }
}

/// Checks the steady curve's points and the transient's time steps against the problem's
/// work budget, naming the key and how to raise it.
fn check_budget(problem: &HuxleyProblem) -> Result<()> {
    let limits = &problem.limits;
    let steady = &problem.steady;
    for (key, count) in [
        ("points", steady.points),
        ("lengthening_points", steady.lengthening_points),
    ] {
        if count > limits.steady_points {
            return Err(crate::Error::invalid(
                format!("steady.{key}"),
                format!(
                    "{count} exceeds the limit of {} steady points (each is a steady solve \
                     over the whole grid); {}",
                    limits.steady_points,
                    Limits::how_to_raise()
                ),
            ));
        }
    }
    if let Some(transient) = &problem.transient {
        transient.validate("transient")?;
        let steps = transient.duration / transient.time_step;
        if steps > limits.transient_steps {
            return Err(crate::Error::invalid(
                "transient.time_step",
                format!(
                    "{} s gives duration / time_step = {steps:.3e} steps (duration = {} s), \
                     above the limit of {:e}; {}",
                    number(transient.time_step),
                    number(transient.duration),
                    limits.transient_steps,
                    Limits::how_to_raise()
                ),
            ));
        }
    }
    Ok(())
}

/// Solves a problem.
pub fn run(problem: &HuxleyProblem) -> Result<HuxleyReport> {
    check_budget(problem)?;
    let model = CrossBridgeModel::new(problem.rates.clone(), problem.stiffness)?;
    let grid = model.grid(&problem.grid)?;
    for (i, &nu) in problem.snapshot_velocities.iter().enumerate() {
        if !nu.is_finite() {
            return Err(crate::Error::invalid(
                format!("snapshot_velocities[{i}]"),
                format!("must be finite, got {nu}"),
            ));
        }
    }
    let curve = force_velocity_curve(&model, &grid, &problem.steady)?;
    let huxley = match &problem.rates {
        RateFunctions::Huxley1957(rates) => Some(*rates),
        RateFunctions::PiecewiseLinear(_) => None,
    };
    let closed_form_max_velocity = huxley.map(|r| r.max_shortening_velocity()).transpose()?;
    let closed_form_force = curve
        .points
        .iter()
        .map(|p| huxley.and_then(|r| r.steady_normalized_force(p.shortening_velocity)))
        .collect();
    let (velocity, force): (Vec<f64>, Vec<f64>) = curve
        .points
        .iter()
        .filter(|p| p.normalized_velocity >= 0.0)
        .map(|p| (p.normalized_velocity, p.normalized_force))
        .unzip();
    let points = Points {
        velocity: &velocity,
        force: &force,
        weights: None,
    };
    // The fitter names its own inputs (`points`, `force`); say which curve they were.
    let hill_fit = fit_hill(&points, &FitOptions::default()).map_err(|error| match error {
        crate::Error::InvalidParameter { field, reason } => crate::Error::invalid(
            format!("hill_fit.{field}"),
            format!("the steady shortening curve cannot be fitted: {reason}"),
        ),
        other => other,
    })?;
    // The distribution-moment model, started from the full model's isometric moments.
    let isometric = Distribution::isometric(&model, &grid, 1.0);
    let start = DistributionMoments {
        amount: isometric.attached_amount(),
        first: isometric.stretch_moment(),
        second: isometric.integral_of_square_stretch(),
    };
    let velocities: Vec<f64> = curve.points.iter().map(|p| p.shortening_velocity).collect();
    let isometric_moment = isometric.stretch_moment();
    let zahalak_force = steady_moments(&model, &velocities, start)?
        .iter()
        .map(|m| m.first / isometric_moment)
        .collect();
    let steady_snapshots = problem
        .snapshot_velocities
        .iter()
        .map(|&nu| {
            let u = nu * curve.max_shortening_velocity;
            let state = steady_distribution(&model, &grid, u, 1.0)?;
            let stretch: Vec<f64> = (0..grid.cells()).map(|j| state.centre(j)).collect();
            let closed_form = huxley.and_then(|r| {
                stretch
                    .iter()
                    .map(|&x| r.steady_attached(x, u))
                    .collect::<Option<Vec<f64>>>()
            });
            Ok(SteadySnapshot {
                normalized_velocity: nu,
                stretch,
                attached: state.attached().to_vec(),
                closed_form,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let transient = problem
        .transient
        .as_ref()
        .map(|spec| simulate(&model, &grid, spec))
        .transpose()?;
    let zahalak_transient_force = match &problem.transient {
        Some(spec) => zahalak::simulate(&model, spec)?
            .iter()
            .map(|s| s.normalized_force)
            .collect(),
        None => Vec::new(),
    };
    Ok(HuxleyReport {
        curve,
        closed_form_max_velocity,
        closed_form_force,
        hill_fit,
        steady_snapshots,
        zahalak_force,
        transient,
        zahalak_transient_force,
    })
}

/// Names the problem file `path`, and the line of the key where it can be found, in a
/// parameter error of [`run`]; other errors are returned as they are.
pub fn locate(error: Error, path: &Path) -> Error {
    match error {
        Error::InvalidParameter { .. } => {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            locate_text(error, &text, path)
        }
        other => other,
    }
}

/// [`locate`] in the problem file's `text` (one not read from a file: `path` is what the
/// message names).
pub fn locate_text(error: Error, text: &str, path: &Path) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            let key = field
                .rsplit('.')
                .next()
                .unwrap_or(&field)
                .split(['[', ' '])
                .next()
                .unwrap_or_default()
                .to_string();
            let lines: Vec<usize> = text
                .lines()
                .enumerate()
                .filter(|(_, line)| {
                    let line = line.trim_start().trim_start_matches('{').trim_start();
                    line.strip_prefix(key.as_str())
                        .is_some_and(|rest| rest.trim_start().starts_with('='))
                })
                .map(|(i, _)| i + 1)
                .collect();
            let location = match lines.as_slice() {
                [line] => format!("line {line} (key `{key}`): "),
                _ => String::new(),
            };
            Error::ProblemFile {
                path: path.to_path_buf(),
                message: format!("{location}`{field}`: {reason}"),
            }
        }
        other => other,
    }
}
