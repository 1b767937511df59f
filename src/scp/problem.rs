//! Predictive problem files (TOML): a skeleton with one degree of freedom, its muscles, a final
//! time, and the solver settings. Documented in `docs/scp.md`.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::io::problem_file;
use crate::ocp::problem::Override;
use crate::scp::guess;
use crate::scp::predictive::{PredictiveModel, PredictiveMuscle, Skeleton};
use crate::scp::{
    solve, CollocationScheme, ContinuousModel, ScpIteration, ScpSettings, ScpStatus, Transcription,
};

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
    /// (see `scp::guess`).
    ForwardSimulation,
}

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
    /// Final time T [s] (fixed; the motion starts at t = 0).
    pub final_time: f64,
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
    /// Collocation times [s].
    pub times: Vec<f64>,
    /// State names (Moco labels).
    pub state_names: Vec<String>,
    /// Control names (Moco labels).
    pub control_names: Vec<String>,
    /// `states[j][s]` at point j.
    pub states: Vec<Vec<f64>>,
    /// `controls[j][c]` at point j.
    pub controls: Vec<Vec<f64>>,
    /// Largest scaled constraint violation.
    pub max_defect: f64,
    /// Scaled KKT stationarity residual.
    pub kkt_residual: f64,
    /// SCP iterations.
    pub history: Vec<ScpIteration>,
    /// Wall time of the solve [s].
    pub solve_time: f64,
}

impl PredictiveProblem {
    /// Reads and validates a problem file.
    pub fn load(path: &Path) -> Result<Self> {
        problem_file::load_validated(path, |problem: &mut Self| problem.validate())
    }

    /// Reads a problem file, applies `--set key=value` overrides to it, and validates it.
    pub fn load_with_overrides(path: &Path, overrides: &[Override]) -> Result<Self> {
        if overrides.is_empty() {
            return Self::load(path);
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut table: toml::Table = problem_file::parse(&text, path)?;
        for item in overrides {
            item.apply(&mut table).map_err(|error| Error::ProblemFile {
                path: path.to_path_buf(),
                message: error.to_string(),
            })?;
        }
        let problem: Self =
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| Error::ProblemFile {
                    path: path.to_path_buf(),
                    message: format!("with the --set overrides: {}", e.message().trim()),
                })?;
        problem
            .validate()
            .map_err(|e| problem_file::locate_error(e, &text, path))?;
        Ok(problem)
    }

    /// Checks every part.
    pub fn validate(&self) -> Result<()> {
        problem_file::check_format_and_name(self.format, &self.name)?;
        require_positive("final_time", self.final_time)?;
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

    /// Transcribes and solves the problem.
    pub fn solve(&self) -> Result<PredictiveSolution> {
        let start = Instant::now();
        let model = self.model()?;
        let transcription = Transcription::new(
            &model,
            self.solver.scheme,
            self.solver.mesh_intervals,
            self.final_time,
        )?;
        let guess = match self.solver.initial_guess {
            InitialGuess::BoundsMidpoint => transcription.initial_guess(false),
            InitialGuess::Linear => transcription.initial_guess(true),
            InitialGuess::ForwardSimulation => guess::forward_simulation(&transcription)?,
        };
        let result = solve(&transcription, guess, &self.solver.scp)?;
        let (nx, nu) = (model.state_names().len(), model.control_names().len());
        let width = nx + nu;
        let points = transcription.point_count();
        Ok(PredictiveSolution {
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
            solve_time: start.elapsed().as_secs_f64(),
        })
    }
}
