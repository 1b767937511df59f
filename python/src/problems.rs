//! `musco.solve`, `musco.simulate` and `musco.huxley`: problem files (a path, a TOML string or
//! a dict) loaded, run and reported by the musco library as `musco solve|simulate|huxley`
//! would, with the trajectories moved into NumPy arrays and the outputs written by the
//! library's writers.

use std::path::{Path, PathBuf};

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use musco::huxley::{locate_text, run as run_huxley, HuxleyProblem, HuxleyReport};
use musco::io::output::OutputSet;
use musco::io::problem_file;
use musco::limits::Limits;
use musco::ocp::problem::{load_text, load_with_limits, Override};
use musco::ocp::report::{self, Owner};
use musco::ocp::{self, SolveStatus};
use musco::sim::problem::Run;
use musco::sim::summary::run_summaries;
use musco::sim::{output as sim_output, SimulationProblem, SimulationResult};

use crate::convert::{toml_table, toml_value};
use crate::{json_to_py, py_error};

/// Where a problem comes from.
enum Source {
    /// A problem file.
    File(PathBuf),
    /// A problem file's text; `path` is what messages name and what relative data paths are
    /// resolved against (`<string>` or `<dict>` in the working directory).
    Text { text: String, path: PathBuf },
}

impl Source {
    /// A path (str or `os.PathLike`), a TOML string (a str with a newline, or with `=` that
    /// names no file), or a dict (written as TOML).
    fn of(problem: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(dict) = problem.downcast::<PyDict>() {
            let table = toml_table(dict, "")?;
            let text = toml::to_string(&table).map_err(|e| {
                PyValueError::new_err(format!("the problem dict is not a problem file: {e}"))
            })?;
            return Ok(Source::Text {
                text,
                path: PathBuf::from("<dict>"),
            });
        }
        if let Ok(text) = problem.downcast::<PyString>() {
            let text: String = text.extract()?;
            if text.contains('\n') || (text.contains('=') && !Path::new(&text).exists()) {
                return Ok(Source::Text {
                    text,
                    path: PathBuf::from("<string>"),
                });
            }
        }
        problem.extract::<PathBuf>().map(Source::File).map_err(|_| {
            PyValueError::new_err(format!(
                "a problem is a path, a TOML string or a dict, not a {}",
                problem
                    .get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })
    }

    /// The text and the path it is named by.
    fn text(self) -> musco::Result<(String, PathBuf)> {
        match self {
            Source::File(path) => Ok((problem_file::read_text(&path)?, path)),
            Source::Text { text, path } => Ok((text, path)),
        }
    }
}

/// `max_work` as the command line's `--max-work`.
fn limits(max_work: f64) -> PyResult<Limits> {
    Limits::scaled(max_work).map_err(py_error)
}

/// Commits the files `stage` puts into an output set in `directory` (musco's manifest kept;
/// an existing file that is not musco's unchanged output refused unless `force`); the paths
/// written.
fn write_set(
    py: Python<'_>,
    directory: PathBuf,
    force: bool,
    stage: impl FnOnce(&mut OutputSet) -> musco::Result<()> + Send,
) -> PyResult<Vec<String>> {
    py.allow_threads(|| {
        let mut outputs = OutputSet::new(&directory, force)?;
        stage(&mut outputs)?;
        outputs.commit()
    })
    .map(|paths| paths.iter().map(|p| p.display().to_string()).collect())
    .map_err(py_error)
}

/// A solved (or not solved: see `status`) optimal-control problem: the trajectories as NumPy
/// arrays, the summary `musco solve --json` prints, and the files `musco solve --out` writes.
#[pyclass(module = "musco", frozen)]
pub struct Solution {
    solution: ocp::Solution,
    columns: Py<PyDict>,
    muscles: Py<PyDict>,
    coordinates: Py<PyDict>,
}

#[pymethods]
impl Solution {
    /// The problem's name.
    #[getter]
    fn name(&self) -> &str {
        &self.solution.name
    }

    /// How the solve ended: "solved", "solved-inaccurate", "infeasible", "max-iterations",
    /// "numerical-error" or "stalled".
    #[getter]
    fn status(&self) -> &'static str {
        self.solution.status.name()
    }

    /// Whether the status is "solved".
    #[getter]
    fn solved(&self) -> bool {
        self.solution.status == SolveStatus::Solved
    }

    /// The objective (musco's evaluation).
    #[getter]
    fn objective(&self) -> f64 {
        self.solution.objective
    }

    /// Why an infeasible problem is infeasible (`None` otherwise).
    #[getter]
    fn diagnosis(&self) -> Option<String> {
        self.solution.diagnosis.clone()
    }

    /// The solver's warnings.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.solution.warnings.clone()
    }

    /// The summary, equal to the object `musco solve --json` prints (and
    /// `<name>_summary.json` holds).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(self.solution.summary())
            .map_err(|e| PyValueError::new_err(format!("could not write the summary: {e}")))?;
        json_to_py(py, &value)
    }

    /// The collocation times [s] (the `time_s` column).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.columns.bind(py).as_any().get_item("time_s")
    }

    /// Every column of `<name>_solution.csv` by its header, as NumPy arrays (one value per
    /// collocation point).
    #[getter]
    fn columns<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.columns.bind(py).clone()
    }

    /// Per muscle, its trajectories by quantity: "excitation", "activation", its states by
    /// name, "fiber_length" [m], "fiber_velocity" [m/s], "force" [N], and with an elastic
    /// tendon "normalized_tendon_force" and "normalized_tendon_force_rate" [1/s] (the same
    /// arrays as `columns`).
    #[getter]
    fn muscles<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.muscles.bind(py).clone()
    }

    /// Per coordinate (by its label, `/jointset/...` for OpenSim models), its trajectories:
    /// "value", "speed" and, for a balanced coordinate, "required", "produced", "passive" and
    /// "actuated" (N·m or N; the same arrays as `columns`).
    #[getter]
    fn coordinates<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.coordinates.bind(py).clone()
    }

    /// The columns as a pandas DataFrame (the table of `<name>_solution.csv`).
    fn to_dataframe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let kwargs = PyDict::new(py);
        kwargs.set_item("copy", false)?;
        py.import("pandas")?
            .getattr("DataFrame")?
            .call((self.columns.bind(py),), Some(&kwargs))
    }

    /// Writes the files `musco solve PROBLEM --out directory` writes (`<name>_solution.csv`,
    /// `<name>_solution.sto` when solved, `<name>_summary.json`), all or none; an existing
    /// file that is not musco's unchanged output is refused unless `force`. Returns the paths.
    #[pyo3(signature = (directory, *, force=false))]
    fn write(&self, py: Python<'_>, directory: PathBuf, force: bool) -> PyResult<Vec<String>> {
        write_set(py, directory, force, |outputs| {
            report::stage(&self.solution, outputs)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Solution(name={:?}, status={:?}, objective={})",
            self.solution.name,
            self.solution.status.name(),
            self.solution.objective
        )
    }
}

impl Solution {
    /// Moves the solution's columns into NumPy arrays (one copy, from the solution into each
    /// column; the arrays own the columns' buffers) and groups them by owner.
    fn new(py: Python<'_>, solution: ocp::Solution) -> PyResult<Self> {
        let columns = PyDict::new(py);
        let muscles = PyDict::new(py);
        let coordinates = PyDict::new(py);
        for m in &solution.muscles {
            muscles.set_item(&m.name, PyDict::new(py))?;
        }
        for c in &solution.coordinates {
            coordinates.set_item(&c.label, PyDict::new(py))?;
        }
        for column in report::columns(&solution) {
            let array = PyArray1::from_vec(py, column.values);
            columns.set_item(&column.name, &array)?;
            let group = match column.owner {
                Owner::Time => continue,
                Owner::Muscle(i) => muscles.get_item(&solution.muscles[i].name)?,
                Owner::Coordinate(i) => coordinates.get_item(&solution.coordinates[i].label)?,
            };
            if let Some(group) = group {
                group.set_item(&column.quantity, &array)?;
            }
        }
        Ok(Self {
            solution,
            columns: columns.unbind(),
            muscles: muscles.unbind(),
            coordinates: coordinates.unbind(),
        })
    }
}

/// Solves an optimal-control problem as `musco solve` does.
///
/// `problem` is a path to a problem file, the text of one, or a dict of its tables; `set`
/// overrides values as `--set KEY=VALUE` does (`{"mesh.intervals": 400}`); `max_work` is
/// `--max-work`. Bad input raises `ValueError` with the command line's message (file, line,
/// key); a problem that ran but was not solved returns its `Solution` with the `status`
/// saying so.
#[pyfunction]
#[pyo3(signature = (problem, *, set=None, max_work=1.0))]
pub fn solve(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyDict>>,
    max_work: f64,
) -> PyResult<Solution> {
    let source = Source::of(problem)?;
    let overrides = match set {
        Some(set) => set
            .iter()
            .map(|(key, value)| {
                let key: String = key.extract()?;
                let value = toml_value(&value, &format!("--set {key}"))?;
                Ok(Override { key, value })
            })
            .collect::<PyResult<Vec<_>>>()?,
        None => Vec::new(),
    };
    let limits = limits(max_work)?;
    let solution = py
        .allow_threads(|| {
            let problem = match source {
                Source::File(path) => load_with_limits(&path, &overrides, limits)?,
                Source::Text { text, path } => load_text(&text, &path, &overrides, limits)?,
            };
            ocp::solve(&problem)
        })
        .map_err(py_error)?;
    Solution::new(py, solution)
}

/// The runs of a forward simulation: each run's trajectory as NumPy arrays, the summary lines
/// `musco simulate --json` prints, and the files `musco simulate --out` writes.
#[pyclass(module = "musco", frozen)]
pub struct Simulation {
    problem: SimulationProblem,
    runs: Vec<Run>,
    results: Vec<SimulationResult>,
    trajectories: Py<PyDict>,
}

#[pymethods]
impl Simulation {
    /// The problem's name.
    #[getter]
    fn name(&self) -> &str {
        &self.problem.name
    }

    /// The runs' labels (one, or one per swept value), which name their CSV files.
    #[getter]
    fn runs(&self) -> Vec<String> {
        self.runs.iter().map(|r| r.label.clone()).collect()
    }

    /// One dict per run, equal to the lines `musco simulate --json` prints (and
    /// `<name>_summary.json` holds).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let lines = run_summaries(&self.problem, &self.runs, &self.results);
        let value = serde_json::to_value(&lines)
            .map_err(|e| PyValueError::new_err(format!("could not write the summary: {e}")))?;
        json_to_py(py, &value)
    }

    /// Per run label, its trajectory: every column of `<run>.csv` by its header, as NumPy
    /// arrays.
    #[getter]
    fn trajectories<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.trajectories.bind(py).clone()
    }

    /// One run's trajectory as a pandas DataFrame (the table of `<run>.csv`); the first run
    /// without `run`.
    #[pyo3(signature = (run=None))]
    fn to_dataframe<'py>(&self, py: Python<'py>, run: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
        let label = match run {
            Some(label) => label.to_string(),
            None => self
                .runs
                .first()
                .map(|r| r.label.clone())
                .unwrap_or_default(),
        };
        let columns = self
            .trajectories
            .bind(py)
            .get_item(&label)?
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "no run `{label}`; the runs are {}",
                    self.runs().join(", ")
                ))
            })?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("copy", false)?;
        py.import("pandas")?
            .getattr("DataFrame")?
            .call((columns,), Some(&kwargs))
    }

    /// Writes the files `musco simulate PROBLEM --out directory` writes (`<run>.csv` per run,
    /// `<name>_sweep.csv` for a sweep, `<name>_summary.json`), all or none. Returns the paths.
    #[pyo3(signature = (directory, *, force=false))]
    fn write(&self, py: Python<'_>, directory: PathBuf, force: bool) -> PyResult<Vec<String>> {
        write_set(py, directory, force, |outputs| {
            sim_output::stage(&self.problem, &self.runs, &self.results, outputs)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(name={:?}, runs={:?})",
            self.problem.name,
            self.runs()
        )
    }
}

/// Runs a forward simulation problem (twitch, pulse train, tetanus, isotonic release, length
/// sweep) as `musco simulate` does. `problem` is a path, a TOML string or a dict; `max_work`
/// is `--max-work`. Bad input raises `ValueError` with the command line's message.
#[pyfunction]
#[pyo3(signature = (problem, *, max_work=1.0))]
pub fn simulate(py: Python<'_>, problem: &Bound<'_, PyAny>, max_work: f64) -> PyResult<Simulation> {
    let source = Source::of(problem)?;
    let limits = limits(max_work)?;
    let (problem, runs, results) = py
        .allow_threads(|| {
            let (text, path) = source.text()?;
            let problem = SimulationProblem::load_text(&text, &path, limits)?;
            let runs = problem.runs()?;
            let results = runs
                .iter()
                .map(|run| run.simulation.run())
                .collect::<musco::Result<Vec<_>>>()?;
            Ok::<_, musco::Error>((problem, runs, results))
        })
        .map_err(py_error)?;
    let trajectories = PyDict::new(py);
    for (run, result) in runs.iter().zip(&results) {
        let columns = PyDict::new(py);
        for (name, values) in sim_output::trajectory_columns(&result.trajectory) {
            columns.set_item(name, PyArray1::from_vec(py, values))?;
        }
        trajectories.set_item(&run.label, columns)?;
    }
    Ok(Simulation {
        problem,
        runs,
        results,
        trajectories: trajectories.unbind(),
    })
}

/// A Huxley (1957) cross-bridge study: the summary `musco huxley --json` prints, its tables,
/// and the files `musco huxley --out` writes.
#[pyclass(module = "musco", frozen)]
pub struct HuxleyResult {
    report: HuxleyReport,
}

#[pymethods]
impl HuxleyResult {
    /// The summary, equal to the object `musco huxley --json` prints (and `summary.json`
    /// holds).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let files = musco::huxley::output::file_names(self.report.transient.is_some());
        json_to_py(py, &musco::huxley::output::summary(&self.report, &files))
    }

    /// The CSV files by name ("force_velocity.csv", "steady_state.csv",
    /// "steady_distributions.csv", with a transient "transient.csv" and "snapshots.csv"), each
    /// as a pandas DataFrame read from the exact text `musco huxley` writes.
    #[getter]
    fn tables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let files = musco::huxley::output::csv_files(&self.report).map_err(py_error)?;
        let pandas = py.import("pandas")?;
        let bytes_io = py.import("io")?.getattr("BytesIO")?;
        let kwargs = PyDict::new(py);
        // Every number read back exactly: pandas ≥ 3 always does, older ones when asked.
        let version: String = pandas.getattr("__version__")?.extract()?;
        if version
            .split('.')
            .next()
            .and_then(|v| v.parse::<u32>().ok())
            < Some(3)
        {
            kwargs.set_item("float_precision", "round_trip")?;
        }
        let tables = PyDict::new(py);
        for (name, bytes) in files {
            let buffer = bytes_io.call1((PyBytes::new(py, &bytes),))?;
            tables.set_item(
                name,
                pandas.getattr("read_csv")?.call((buffer,), Some(&kwargs))?,
            )?;
        }
        Ok(tables)
    }

    /// Writes the files `musco huxley PROBLEM --out directory` writes, all or none. Returns
    /// the paths.
    #[pyo3(signature = (directory, *, force=false))]
    fn write(&self, py: Python<'_>, directory: PathBuf, force: bool) -> PyResult<Vec<String>> {
        write_set(py, directory, force, |outputs| {
            musco::huxley::output::stage(&self.report, outputs)
        })
    }
}

/// Runs a Huxley cross-bridge problem as `musco huxley` does: the steady force-velocity
/// curve, n(x) snapshots, energy rates, an optional transient and the Hill constants the
/// rates imply. `problem` is a path, a TOML string or a dict; `max_work` is `--max-work`. Bad
/// input raises `ValueError` with the command line's message.
#[pyfunction]
#[pyo3(signature = (problem, *, max_work=1.0))]
pub fn huxley(py: Python<'_>, problem: &Bound<'_, PyAny>, max_work: f64) -> PyResult<HuxleyResult> {
    let source = Source::of(problem)?;
    let limits = limits(max_work)?;
    let report = py
        .allow_threads(|| {
            let (text, path) = source.text()?;
            let mut problem: HuxleyProblem = problem_file::parse(&text, &path)?;
            problem.limits = limits;
            run_huxley(&problem).map_err(|e| locate_text(e, &text, &path))
        })
        .map_err(py_error)?;
    Ok(HuxleyResult { report })
}
