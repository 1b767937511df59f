//! `musco.fit`, `musco.fit_file` and the compiled half of `musco.fit_groups`: Hill's
//! constants from force-velocity points by `musco::fit::series` (the code `musco fit` runs),
//! with the result as a [`FitResult`] whose `to_dict()` is `musco fit --json`'s object.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use musco::error::require_positive;
use musco::fit::report::series_json;
use musco::fit::series::{fit_series, fit_table, SeriesOptions, SeriesReport};
use musco::fit::{Estimate, FitOptions, HillFit, OrthogonalScales, ResidualKind};
use musco::io::dataset::SeriesData;
use musco::io::dataset::{read_force_velocity, Column, ColumnSelection, ForceVelocityTable};

use crate::convert::floats;
use crate::{json_to_py, py_error};

/// What the `musco fit` options become, with the keyword arguments' names in messages.
#[allow(clippy::too_many_arguments)]
fn series_options(
    f0: Option<f64>,
    residuals: &str,
    velocity_scale: Option<f64>,
    force_scale: Option<f64>,
    eccentric: bool,
    bootstrap: usize,
    seed: u64,
    shortening_negative: bool,
    max_iterations: u64,
) -> PyResult<SeriesOptions> {
    let invalid = |key: &str, reason: String| py_error(musco::Error::invalid(key, reason));
    let residuals = match residuals {
        "force" => ResidualKind::Force,
        "velocity" => ResidualKind::Velocity,
        "orthogonal" => ResidualKind::Orthogonal,
        other => {
            return Err(invalid(
                "residuals",
                format!("`{other}` is not one of force, velocity, orthogonal"),
            ))
        }
    };
    let orthogonal_scales = match (velocity_scale, force_scale) {
        (None, None) => None,
        (Some(velocity), Some(force)) => {
            require_positive("velocity_scale", velocity).map_err(py_error)?;
            require_positive("force_scale", force).map_err(py_error)?;
            Some(OrthogonalScales { velocity, force })
        }
        _ => {
            return Err(invalid(
                "velocity_scale/force_scale",
                "give both scales or neither".into(),
            ))
        }
    };
    if let Some(f0) = f0 {
        require_positive("f0", f0).map_err(py_error)?;
    }
    if max_iterations == 0 {
        return Err(invalid(
            "max_iterations",
            "must be at least 1, got 0".into(),
        ));
    }
    Ok(SeriesOptions {
        fit: FitOptions {
            residuals,
            fixed_f0: f0,
            start: None,
            orthogonal_scales,
            max_iterations,
        },
        shortening_negative,
        eccentric,
        bootstrap: (bootstrap > 0).then_some((bootstrap, seed)),
    })
}

/// A table of series from arrays: the columns are named `velocity` and `force` (no units),
/// messages name `name`, and a point's "line" is its 1-based position in the arrays.
fn array_table(name: &str, weighted: bool) -> ForceVelocityTable {
    let column = |name: &str| Column {
        name: name.into(),
        unit: None,
    };
    ForceVelocityTable {
        path: PathBuf::from(name),
        provenance: Vec::new(),
        velocity: column("velocity"),
        force: column("force"),
        weights: weighted.then(|| column("weights")),
        series_column: None,
        series: Vec::new(),
    }
}

/// The result of one fitted series: Hill's constants with their standard errors, 95 %
/// intervals and correlations, the identifiability verdict and its reasons, warnings, and the
/// bootstrap and eccentric fits when asked for. `to_dict()` is `musco fit --json`'s object.
#[pyclass(module = "musco", frozen)]
pub struct FitResult {
    report: SeriesReport,
}

impl FitResult {
    fn hill(&self) -> Option<&HillFit> {
        self.report.fit.as_ref().ok()
    }

    fn value(&self, get: impl Fn(&HillFit) -> f64) -> f64 {
        self.hill().map_or(f64::NAN, get)
    }
}

/// `{"a": …, "b": …, "f0": …, "c": …, "v0": …, "a_over_f0": …}` from the constants' values and
/// the derived estimates' values.
fn named<'py, T: IntoPyObject<'py> + Copy>(
    py: Python<'py>,
    constants: [T; 3],
    derived: [T; 3],
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (key, value) in ["a", "b", "f0"].into_iter().zip(constants) {
        dict.set_item(key, value)?;
    }
    for (key, value) in ["c", "v0", "a_over_f0"].into_iter().zip(derived) {
        dict.set_item(key, value)?;
    }
    Ok(dict)
}

fn derived(fit: &HillFit) -> [Estimate; 3] {
    [fit.c, fit.v0, fit.curvature]
}

#[pymethods]
impl FitResult {
    /// `musco fit --json`'s object for this series (the same keys and, bit for bit, the same
    /// numbers; JSON's null where the CLI prints null, e.g. for a NaN).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &series_json(&self.report))
    }

    /// The file (or the `name` given to `musco.fit`) the points came from.
    #[getter]
    fn file(&self) -> String {
        self.report.file.display().to_string()
    }

    /// The series' label (`None` without a series column).
    #[getter]
    fn series(&self) -> Option<String> {
        self.report.series.clone()
    }

    /// Why there is no concentric fit (`None` when there is one).
    #[getter]
    fn error(&self) -> Option<String> {
        self.report.fit.as_ref().err().cloned()
    }

    /// Hill's a (force units).
    #[getter]
    fn a(&self) -> f64 {
        self.value(|f| f.constants.a)
    }

    /// Hill's b (velocity units).
    #[getter]
    fn b(&self) -> f64 {
        self.value(|f| f.constants.b)
    }

    /// The isometric force F0.
    #[getter]
    fn f0(&self) -> f64 {
        self.value(|f| f.constants.f0)
    }

    /// The shape factor c = F0/a.
    #[getter]
    fn c(&self) -> f64 {
        self.value(|f| f.c.value)
    }

    /// The maximal shortening velocity v0 = b·F0/a.
    #[getter]
    fn v0(&self) -> f64 {
        self.value(|f| f.v0.value)
    }

    /// The curvature a/F0.
    #[getter]
    fn a_over_f0(&self) -> f64 {
        self.value(|f| f.curvature.value)
    }

    /// Standard errors: a dict with keys a, b, f0, c, v0, a_over_f0 (`None` without a fit).
    #[getter]
    fn stderr<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.hill()
            .map(|f| named(py, f.standard_errors, derived(f).map(|e| e.standard_error)))
            .transpose()
    }

    /// 95 % confidence intervals `(low, high)`, keyed like `stderr`.
    #[getter]
    fn ci95<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let pair = |x: [f64; 2]| (x[0], x[1]);
        self.hill()
            .map(|f| named(py, f.ci95.map(pair), derived(f).map(|e| pair(e.ci95))))
            .transpose()
    }

    /// The 3×3 correlation matrix of (a, b, F0) as a NumPy array.
    #[getter]
    fn correlation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.hill()
            .map(|f| {
                let rows: Vec<Vec<f64>> = f.correlation.iter().map(|r| r.to_vec()).collect();
                PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
            })
            .transpose()
    }

    /// The 3×3 covariance matrix of (a, b, F0) as a NumPy array (`curve_fit`'s `pcov`).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.hill()
            .map(|f| {
                let rows: Vec<Vec<f64>> = f.covariance.iter().map(|r| r.to_vec()).collect();
                PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
            })
            .transpose()
    }

    /// Whether the data determine a, b and F0 (False without a fit).
    #[getter]
    fn identifiable(&self) -> bool {
        self.hill()
            .is_some_and(|f| f.identifiability.identifiable())
    }

    /// Plain-words reasons why the constants are not identifiable (empty when they are).
    #[getter]
    fn reasons(&self) -> Vec<String> {
        self.hill()
            .map(|f| f.identifiability.reasons())
            .unwrap_or_default()
    }

    /// The residuals minimised: "force", "velocity" or "orthogonal".
    #[getter]
    fn residuals(&self) -> Option<&'static str> {
        self.hill().map(|f| f.residuals.name())
    }

    /// Whether F0 was held at the given `f0`.
    #[getter]
    fn fixed_f0(&self) -> bool {
        self.hill().is_some_and(|f| f.fixed_f0)
    }

    /// Number of shortening points fitted.
    #[getter]
    fn n(&self) -> usize {
        self.report.velocity.len()
    }

    /// sqrt(Σ wᵢ rᵢ² / n).
    #[getter]
    fn rmse(&self) -> f64 {
        self.value(|f| f.rmse)
    }

    /// Coefficient of determination of the measured variable.
    #[getter]
    fn r2(&self) -> f64 {
        self.value(|f| f.r2)
    }

    /// Σ wᵢ rᵢ² of the minimised residuals.
    #[getter]
    fn ssr(&self) -> f64 {
        self.value(|f| f.ssr)
    }

    /// Levenberg–Marquardt iterations.
    #[getter]
    fn iterations(&self) -> u64 {
        self.hill().map_or(0, |f| f.iterations)
    }

    /// Why the iteration stopped, in words.
    #[getter]
    fn termination(&self) -> Option<&'static str> {
        self.hill().map(|f| f.termination.describe())
    }

    /// Whether Levenberg–Marquardt converged.
    #[getter]
    fn converged(&self) -> bool {
        self.hill().is_some_and(|f| f.termination.converged())
    }

    /// Things the user should know (negative forces, lengthening points left out, a verdict).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.report.warnings.clone()
    }

    /// The shortening velocities fitted (positive), as a NumPy array.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.report.velocity)
    }

    /// The forces fitted, as a NumPy array.
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.report.force)
    }

    /// The bootstrap intervals (as in `to_dict()["bootstrap"]`), or `None`.
    #[getter]
    fn bootstrap<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        Ok(self.to_dict(py)?.get_item("bootstrap").ok())
    }

    /// The eccentric fit (as in `to_dict()["eccentric"]`), or `None`.
    #[getter]
    fn eccentric<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        Ok(self.to_dict(py)?.get_item("eccentric").ok())
    }

    /// The fitted force at shortening velocities `v` (Hill's eq. 3.1), as a NumPy array.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = floats(py, v, "v")?;
        let hill = self
            .hill()
            .map(|f| f.constants)
            .ok_or_else(|| PyValueError::new_err("no concentric fit to evaluate"))?;
        Ok(PyArray1::from_vec(
            py,
            v.into_iter().map(|v| hill.force(v)).collect(),
        ))
    }

    fn __repr__(&self) -> String {
        match &self.report.fit {
            Ok(f) => format!(
                "FitResult(a={}, b={}, f0={}, n={}, identifiable={})",
                f.constants.a,
                f.constants.b,
                f.constants.f0,
                f.n,
                if f.identifiability.identifiable() {
                    "True"
                } else {
                    "False"
                }
            ),
            Err(e) => format!("FitResult(error={e:?})"),
        }
    }
}

/// Fits Hill's eq. 3.1, `(v + b)(F + a) = b(F0 + a)`, to force-velocity points.
///
/// `velocity` and `force` are one-dimensional sequences (NumPy arrays, pandas Series,
/// lists), shortening positive (`shortening_negative=True` flips a file's sign); lengthening
/// points are left out of the concentric fit (and fitted to the eccentric branch with
/// `eccentric=True`). `weights` are inverse variances. The options are `musco fit`'s.
/// Bad input raises `ValueError` with the command line's message (a point's "line" is its
/// 1-based position in the arrays, `name` is the file name messages give); a fit without a
/// usable answer returns a result whose `error` says why.
#[pyfunction]
#[pyo3(signature = (velocity, force, *, f0=None, weights=None, residuals="force", eccentric=false,
    bootstrap=0, seed=1, shortening_negative=false, velocity_scale=None, force_scale=None,
    max_iterations=500, name="<arrays>"))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    velocity: &Bound<'_, PyAny>,
    force: &Bound<'_, PyAny>,
    f0: Option<f64>,
    weights: Option<&Bound<'_, PyAny>>,
    residuals: &str,
    eccentric: bool,
    bootstrap: usize,
    seed: u64,
    shortening_negative: bool,
    velocity_scale: Option<f64>,
    force_scale: Option<f64>,
    max_iterations: u64,
    name: &str,
) -> PyResult<FitResult> {
    let options = series_options(
        f0,
        residuals,
        velocity_scale,
        force_scale,
        eccentric,
        bootstrap,
        seed,
        shortening_negative,
        max_iterations,
    )?;
    let velocity = floats(py, velocity, "velocity")?;
    let force = floats(py, force, "force")?;
    let weights = weights.map(|w| floats(py, w, "weights")).transpose()?;
    for (what, len) in [
        ("force", Some(force.len())),
        ("weights", weights.as_ref().map(Vec::len)),
    ] {
        if let Some(len) = len.filter(|&len| len != velocity.len()) {
            return Err(PyValueError::new_err(format!(
                "`velocity` has {} values and `{what}` {len}: give one per point",
                velocity.len()
            )));
        }
    }
    let table = array_table(name, weights.is_some());
    let data = SeriesData {
        label: None,
        lines: (1..=velocity.len()).collect(),
        velocity,
        force,
        weights,
    };
    let report = py.allow_threads(|| fit_series(&table, &data, &options));
    if report.failed() && report.bad_input {
        return Err(PyValueError::new_err(report.fit.err().unwrap_or_default()));
    }
    Ok(FitResult { report })
}

/// `musco fit FILE` from Python: reads a force-velocity CSV file (header row, `#` comments)
/// as the command line does, fits every series (in parallel) and returns one `FitResult` per
/// series in file order, each with `to_dict()` equal to the line `musco fit --json` prints.
/// A file that cannot be read raises `ValueError`; a series that cannot be fitted has its
/// `error` set.
#[pyfunction]
#[pyo3(signature = (path, *, velocity_column=None, force_column=None, series_column=None,
    weights_column=None, filters=None, shortening_negative=false, f0=None, residuals="force",
    velocity_scale=None, force_scale=None, eccentric=false, bootstrap=0, seed=1,
    max_iterations=500))]
#[allow(clippy::too_many_arguments)]
pub fn fit_file(
    py: Python<'_>,
    path: PathBuf,
    velocity_column: Option<String>,
    force_column: Option<String>,
    series_column: Option<String>,
    weights_column: Option<String>,
    filters: Option<Vec<(String, String)>>,
    shortening_negative: bool,
    f0: Option<f64>,
    residuals: &str,
    velocity_scale: Option<f64>,
    force_scale: Option<f64>,
    eccentric: bool,
    bootstrap: usize,
    seed: u64,
    max_iterations: u64,
) -> PyResult<Vec<FitResult>> {
    let options = series_options(
        f0,
        residuals,
        velocity_scale,
        force_scale,
        eccentric,
        bootstrap,
        seed,
        shortening_negative,
        max_iterations,
    )?;
    let selection = ColumnSelection {
        velocity: velocity_column,
        force: force_column,
        weights: weights_column,
        series: series_column,
        filters: filters.unwrap_or_default(),
    };
    let reports = py
        .allow_threads(|| {
            read_force_velocity(&path, &selection).map(|table| fit_table(&table, &options))
        })
        .map_err(py_error)?;
    Ok(reports
        .into_iter()
        .map(|report| FitResult { report })
        .collect())
}

/// The compiled half of `musco.fit_groups`: the rows of `velocity`, `force` (and `weights`)
/// split by `codes` (0..len(labels), the group of each row) into series labelled `labels`,
/// fitted in parallel by `musco::fit::series::fit_table` (what `musco fit --series-column`
/// runs), returned in label order as a dict of columns (NumPy arrays and lists).
#[pyfunction]
#[pyo3(signature = (codes, labels, velocity, force, weights, *, f0=None, residuals="force",
    velocity_scale=None, force_scale=None, eccentric=false, bootstrap=0, seed=1,
    shortening_negative=false, max_iterations=500, name="<groups>"))]
#[allow(clippy::too_many_arguments)]
pub fn fit_codes<'py>(
    py: Python<'py>,
    codes: PyReadonlyArray1<'py, i64>,
    labels: Vec<String>,
    velocity: &Bound<'py, PyAny>,
    force: &Bound<'py, PyAny>,
    weights: Option<&Bound<'py, PyAny>>,
    f0: Option<f64>,
    residuals: &str,
    velocity_scale: Option<f64>,
    force_scale: Option<f64>,
    eccentric: bool,
    bootstrap: usize,
    seed: u64,
    shortening_negative: bool,
    max_iterations: u64,
    name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let options = series_options(
        f0,
        residuals,
        velocity_scale,
        force_scale,
        eccentric,
        bootstrap,
        seed,
        shortening_negative,
        max_iterations,
    )?;
    let velocity = floats(py, velocity, "velocity")?;
    let force = floats(py, force, "force")?;
    let weights = weights.map(|w| floats(py, w, "weights")).transpose()?;
    let codes = codes.as_slice()?;
    let rows = codes.len();
    if velocity.len() != rows
        || force.len() != rows
        || weights.as_ref().is_some_and(|w| w.len() != rows)
    {
        return Err(PyValueError::new_err(
            "the group codes, velocity, force and weights columns differ in length",
        ));
    }
    let mut table = array_table(name, weights.is_some());
    table.series_column = Some("series".into());
    table.series = labels
        .into_iter()
        .map(|label| SeriesData {
            label: Some(label),
            weights: weights.as_ref().map(|_| Vec::new()),
            ..SeriesData::default()
        })
        .collect();
    for (row, &code) in codes.iter().enumerate() {
        let series = usize::try_from(code)
            .ok()
            .and_then(|c| table.series.get_mut(c))
            .ok_or_else(|| {
                PyValueError::new_err(format!("group code {code} of row {row} is out of range"))
            })?;
        series.velocity.push(velocity[row]);
        series.force.push(force[row]);
        if let (Some(ws), Some(w)) = (series.weights.as_mut(), &weights) {
            ws.push(w[row]);
        }
        series.lines.push(row + 1);
    }
    let reports = py.allow_threads(|| fit_table(&table, &options));
    group_columns(py, &reports)
}

/// A number of a fit.
type Getter = fn(&HillFit) -> f64;

/// One column per quantity, one entry per series: the `musco fit --summary` columns and the
/// intervals, the verdict and the error.
fn group_columns<'py>(py: Python<'py>, reports: &[SeriesReport]) -> PyResult<Bound<'py, PyDict>> {
    let fits: Vec<Option<&HillFit>> = reports.iter().map(|r| r.fit.as_ref().ok()).collect();
    let column =
        |get: Getter| -> Vec<f64> { fits.iter().map(|f| f.map_or(f64::NAN, get)).collect() };
    let out = PyDict::new(py);
    let numbers: [(&str, Getter); 24] = [
        ("a", |f| f.constants.a),
        ("b", |f| f.constants.b),
        ("f0", |f| f.constants.f0),
        ("se_a", |f| f.standard_errors[0]),
        ("se_b", |f| f.standard_errors[1]),
        ("se_f0", |f| f.standard_errors[2]),
        ("ci95_a_low", |f| f.ci95[0][0]),
        ("ci95_a_high", |f| f.ci95[0][1]),
        ("ci95_b_low", |f| f.ci95[1][0]),
        ("ci95_b_high", |f| f.ci95[1][1]),
        ("ci95_f0_low", |f| f.ci95[2][0]),
        ("ci95_f0_high", |f| f.ci95[2][1]),
        ("c", |f| f.c.value),
        ("se_c", |f| f.c.standard_error),
        ("v0", |f| f.v0.value),
        ("se_v0", |f| f.v0.standard_error),
        ("ci95_v0_low", |f| f.v0.ci95[0]),
        ("ci95_v0_high", |f| f.v0.ci95[1]),
        ("a_over_f0", |f| f.curvature.value),
        ("se_a_over_f0", |f| f.curvature.standard_error),
        ("corr_ab", |f| f.correlation[0][1]),
        ("rmse", |f| f.rmse),
        ("r2", |f| f.r2),
        ("ssr", |f| f.ssr),
    ];
    let n: Vec<u64> = reports.iter().map(|r| r.velocity.len() as u64).collect();
    out.set_item("n", PyArray1::from_vec(py, n))?;
    for (name, get) in numbers {
        out.set_item(name, PyArray1::from_vec(py, column(get)))?;
    }
    let iterations: Vec<u64> = fits.iter().map(|f| f.map_or(0, |f| f.iterations)).collect();
    out.set_item("iterations", PyArray1::from_vec(py, iterations))?;
    let flags = |get: &dyn Fn(&HillFit) -> bool| -> Vec<bool> {
        fits.iter().map(|f| f.is_some_and(get)).collect()
    };
    out.set_item(
        "converged",
        PyArray1::from_vec(py, flags(&|f| f.termination.converged())),
    )?;
    out.set_item(
        "identifiable",
        PyArray1::from_vec(py, flags(&|f| f.identifiability.identifiable())),
    )?;
    let errors = PyList::new(py, reports.iter().map(|r| r.fit.as_ref().err()))?;
    out.set_item("error", errors)?;
    let warnings = PyList::new(py, reports.iter().map(|r| r.warnings.join("; ")))?;
    out.set_item("warnings", warnings)?;
    Ok(out)
}
