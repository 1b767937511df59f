//! Predictive problem files (TOML): a skeleton with one degree of freedom, its muscles, a final
//! time, and the solver settings. Documented in `docs/scp.md`.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::io::problem_file;
use crate::ocp::backend::scp::guess;
use crate::ocp::backend::scp::{solve_observed, ScpIteration, ScpSettings, ScpStatus};
use crate::ocp::model::predictive::{PredictiveModel, PredictiveMuscle, Skeleton};
use crate::ocp::model::ContinuousModel;
use crate::ocp::observer::{NullObserver, Observer};
use crate::ocp::problem::{parse_with_overrides, Override};
use crate::ocp::transcription::collocation::{CollocationScheme, Transcription};

/// The initial guess of the SCP iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialGuess {
    /// The midpoint of every variable's bounds, boundary values at the ends (Moco's default).
    #[default]
    BoundsMidpoint,
    /// Straight lines between initial and final values where both are given, else midpoints.
    Linear,
    /// The bounds-midpoint controls applied in a forward simulation from the initial state
    /// (see `ocp::backend::scp::guess`).
    ForwardSimulation,
}

/// A free final time: T is chosen in [lower, upper] to minimise ∫ Σ w e² dt + weight·T, by
/// Brent's method over T with the SCP solving the problem at each trial T from the best
/// solution so far (a nested, not simultaneous, treatment: the same optimum where the
/// outer function is unimodal on the interval).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeFinalTime {
    /// Shortest final time \[s\].
    pub lower: f64,
    /// Longest final time \[s\].
    pub upper: f64,
    /// Cost per second of movement time, added to the effort (default 0: the effort alone,
    /// which usually falls with T, so that T ends at its upper bound).
    #[serde(default)]
    pub weight: f64,
    /// Tolerance on T \[s\] (default 1e-6).
    #[serde(default = "default_time_tolerance")]
    pub tolerance: f64,
}

fn default_time_tolerance() -> f64 {
    1e-6
}

/// Trial final times allowed in the search for a free final time.
const MAX_FINAL_TIME_EVALUATIONS: usize = 60;

/// Transcription and solver settings of a predictive problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictiveSolverSettings {
    /// Collocation scheme (default Hermite–Simpson).
    #[serde(default)]
    pub scheme: CollocationScheme,
    /// Number of mesh intervals N.
    #[serde(default = "default_intervals")]
    pub mesh_intervals: usize,
    /// Initial guess.
    #[serde(default)]
    pub initial_guess: InitialGuess,
    /// SCP settings.
    #[serde(default)]
    pub scp: ScpSettings,
}

fn default_intervals() -> usize {
    50
}

impl Default for PredictiveSolverSettings {
    fn default() -> Self {
        Self {
            scheme: CollocationScheme::default(),
            mesh_intervals: default_intervals(),
            initial_guess: InitialGuess::default(),
            scp: ScpSettings::default(),
        }
    }
}

/// A predictive optimal control problem: find excitations (and the motion they produce) that
/// move the skeleton between its boundary values with least ∫ Σ w e² dt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictiveProblem {
    /// File format version (1).
    #[serde(default = "format_version")]
    pub format: u32,
    /// Name, used in output file names.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Final time T \[s\] (the motion starts at t = 0); with `free_final_time`, the first T
    /// solved, whose solution starts the search.
    pub final_time: f64,
    /// Makes the final time free within bounds.
    #[serde(default)]
    pub free_final_time: Option<FreeFinalTime>,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// The muscles.
    pub muscles: Vec<PredictiveMuscle>,
    /// Transcription and solver settings.
    #[serde(default)]
    pub solver: PredictiveSolverSettings,
}

fn format_version() -> u32 {
    1
}

/// The solution of a predictive problem, on the collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveSolution {
    /// Why the solver stopped.
    pub status: ScpStatus,
    /// ∫ Σ w e² dt.
    pub objective: f64,
    /// Collocation times \[s\].
    pub times: Vec<f64>,
    /// State names (Moco labels).
    pub state_names: Vec<String>,
    /// Control names (Moco labels).
    pub control_names: Vec<String>,
    /// `states[j]\[s\]` at point j.
    pub states: Vec<Vec<f64>>,
    /// `controls[j][c]` at point j.
    pub controls: Vec<Vec<f64>>,
    /// Largest scaled constraint violation.
    pub max_defect: f64,
    /// Scaled KKT stationarity residual.
    pub kkt_residual: f64,
    /// SCP iterations.
    pub history: Vec<ScpIteration>,
    /// Wall time of the solve \[s\].
    pub solve_time: f64,
    /// The final time T of this solution \[s\].
    pub final_time: f64,
    /// Problems solved to find T (1 for a fixed final time).
    pub final_time_evaluations: usize,
    /// The objective the final time was chosen by: ∫ Σ w e² dt + weight·T.
    pub total_objective: f64,
}

impl PredictiveProblem {
    /// Reads and validates a problem file.
    pub fn load(path: &Path) -> Result<Self> {
        problem_file::load_validated(path, |problem: &mut Self| problem.validate())
    }

    /// Reads a problem file, applies `--set key=value` overrides to it, and validates it.
    pub fn load_with_overrides(path: &Path, overrides: &[Override]) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let problem: Self = parse_with_overrides(&text, path, overrides)?;
        problem
            .validate()
            .map_err(|e| problem_file::locate_error(e, &text, path))?;
        Ok(problem)
    }

    /// Checks every part.
    pub fn validate(&self) -> Result<()> {
        problem_file::check_format_and_name(self.format, &self.name)?;
        require_positive("final_time", self.final_time)?;
        if let Some(free) = &self.free_final_time {
            require_positive("free_final_time.lower", free.lower)?;
            require_positive("free_final_time.tolerance", free.tolerance)?;
            if !(free.upper > free.lower && free.upper.is_finite()) {
                return Err(Error::invalid(
                    "free_final_time.upper",
                    format!("must be finite and above lower = {}", free.lower),
                ));
            }
            if !(free.weight >= 0.0 && free.weight.is_finite()) {
                return Err(Error::invalid(
                    "free_final_time.weight",
                    format!("must be finite and ≥ 0, not {}", free.weight),
                ));
            }
            if !(free.lower..=free.upper).contains(&self.final_time) {
                return Err(Error::invalid(
                    "final_time",
                    format!(
                        "{} s lies outside free_final_time [{}, {}] s",
                        self.final_time, free.lower, free.upper
                    ),
                ));
            }
        }
        if self.solver.mesh_intervals == 0 {
            return Err(Error::invalid(
                "solver.mesh_intervals",
                "must be at least 1",
            ));
        }
        self.solver.scp.validate("solver.scp")?;
        self.model().map(|_| ())
    }

    /// The model.
    pub fn model(&self) -> Result<PredictiveModel> {
        PredictiveModel::new(self.skeleton, self.muscles.clone())
    }

    /// Transcribes and solves the problem (with a free final time, one problem per trial T),
    /// reporting to no observer.
    pub fn solve(&self) -> Result<PredictiveSolution> {
        self.solve_observed(&mut NullObserver)
    }

    /// [`Self::solve`], reporting the SCP iterations of every solve to `observer`.
    pub fn solve_observed(&self, observer: &mut dyn Observer) -> Result<PredictiveSolution> {
        let start = Instant::now();
        let model = self.model()?;
        let first = self.solve_at(&model, self.final_time, None, observer)?;
        let Some(free) = self.free_final_time else {
            let mut solution = first.0;
            solution.solve_time = start.elapsed().as_secs_f64();
            return Ok(solution);
        };
        if first.0.status != ScpStatus::Solved {
            return Err(Error::NoSolution(format!(
                "free final time: the problem at the first T = {} s ended {}",
                self.final_time,
                first.0.status.name()
            )));
        }
        let weight = free.weight;
        let mut best = first;
        best.0.total_objective = best.0.objective + weight * self.final_time;
        let mut evaluations = 1;
        let found = crate::minimize::minimize_on_interval(
            |final_time| {
                let (solution, z) = self.solve_at(&model, final_time, Some(&best.1), observer)?;
                evaluations += 1;
                if solution.status != ScpStatus::Solved {
                    return Err(Error::NoSolution(format!(
                        "free final time: the problem at T = {final_time} s ended {}",
                        solution.status.name()
                    )));
                }
                let total = solution.objective + weight * final_time;
                if total < best.0.total_objective {
                    best = (solution, z);
                    best.0.total_objective = total;
                }
                Ok(total)
            },
            free.lower,
            free.upper,
            free.tolerance,
            MAX_FINAL_TIME_EVALUATIONS,
        )?;
        let mut solution = best.0;
        debug_assert!(solution.total_objective <= found.value);
        solution.final_time_evaluations = evaluations;
        solution.solve_time = start.elapsed().as_secs_f64();
        Ok(solution)
    }

    /// Solves at the final time `final_time`, from `guess` (a solution at another T, reused
    /// point for point on the normalised time) or the configured initial guess; the solution
    /// and its variable vector.
    fn solve_at(
        &self,
        model: &PredictiveModel,
        final_time: f64,
        guess: Option<&[f64]>,
        observer: &mut dyn Observer,
    ) -> Result<(PredictiveSolution, Vec<f64>)> {
        let transcription = Transcription::new(
            model,
            self.solver.scheme,
            self.solver.mesh_intervals,
            final_time,
        )?;
        let guess = match (guess, self.solver.initial_guess) {
            (Some(z), _) => z.to_vec(),
            (None, InitialGuess::BoundsMidpoint) => transcription.initial_guess(false),
            (None, InitialGuess::Linear) => transcription.initial_guess(true),
            (None, InitialGuess::ForwardSimulation) => guess::forward_simulation(&transcription)?,
        };
        let result = solve_observed(&transcription, guess, &self.solver.scp, observer)?;
        let (nx, nu) = (model.state_names().len(), model.control_names().len());
        let width = nx + nu;
        let points = transcription.point_count();
        let solution = PredictiveSolution {
            status: result.status,
            objective: result.objective,
            times: transcription.times(),
            state_names: model.state_names(),
            control_names: model.control_names(),
            states: (0..points)
                .map(|j| result.z[j * width..j * width + nx].to_vec())
                .collect(),
            controls: (0..points)
                .map(|j| result.z[j * width + nx..(j + 1) * width].to_vec())
                .collect(),
            max_defect: result.infeasibility,
            kkt_residual: result.kkt_residual,
            history: result.history,
            solve_time: 0.0,
            final_time,
            final_time_evaluations: 1,
            total_objective: result.objective,
        };
        Ok((solution, result.z))
    }
}
