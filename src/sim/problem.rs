//! `musco simulate` problem files (TOML): one muscle, its activation, an excitation, a loading
//! condition, integration settings, and optionally a sweep of one parameter over several values
//! (pulse-train frequencies, isotonic loads, muscle-tendon lengths). Documented in
//! `docs/simulation.md`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{number, Error, Result};
use crate::io::problem_file;
use crate::limits::Limits;
use crate::muscle::{ActivationDynamics, HillTypeMuscle};
use crate::sim::{Excitation, LoadingCondition, Simulation, SimulationSettings};

/// A simulation problem as written in a problem file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationProblem {
    /// File format version (1).
    #[serde(default = "format_version")]
    pub format: u32,
    /// Name, used in output file names (letters, digits, `-`, `_`).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The muscle-tendon unit.
    pub muscle: HillTypeMuscle,
    /// Activation dynamics (Winters–Stark with the chapter's time constants when omitted).
    #[serde(default)]
    pub activation: ActivationDynamics,
    /// The excitation u(t).
    pub excitation: Excitation,
    /// The loading condition.
    pub condition: LoadingCondition,
    /// Integration settings.
    pub simulation: SimulationSettings,
    /// Optional sweep of one parameter.
    #[serde(default)]
    pub sweep: Option<Sweep>,
}

fn format_version() -> u32 {
    1
}

/// Runs of the same problem with one parameter set to each of `values`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// The swept parameter.
    pub parameter: SweepParameter,
    /// Its values, one run each.
    pub values: Vec<f64>,
}

/// Parameters that can be swept, named by their place in the problem file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SweepParameter {
    /// `excitation.frequency` of a pulse train \[Hz\].
    #[serde(rename = "excitation.frequency")]
    ExcitationFrequency,
    /// `excitation.amplitude` (pulse, pulse train) or `excitation.value` (constant).
    #[serde(rename = "excitation.amplitude")]
    ExcitationAmplitude,
    /// `condition.load` of an isotonic condition \[N\].
    #[serde(rename = "condition.load")]
    Load,
    /// `condition.muscle_tendon_length` of an isometric or isotonic condition \[m\].
    #[serde(rename = "condition.muscle_tendon_length")]
    MuscleTendonLength,
}

impl SweepParameter {
    /// The dotted name as written in the problem file.
    pub fn key(&self) -> &'static str {
        match self {
            Self::ExcitationFrequency => "excitation.frequency",
            Self::ExcitationAmplitude => "excitation.amplitude",
            Self::Load => "condition.load",
            Self::MuscleTendonLength => "condition.muscle_tendon_length",
        }
    }

    /// Short label used in output file names.
    pub fn label(&self) -> &'static str {
        match self {
            Self::ExcitationFrequency => "frequency",
            Self::ExcitationAmplitude => "amplitude",
            Self::Load => "load",
            Self::MuscleTendonLength => "length",
        }
    }
}

/// One run of a (possibly swept) problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Output file stem: the problem name, plus the swept parameter and value.
    pub label: String,
    /// The swept value, if any.
    pub value: Option<f64>,
    /// The simulation.
    pub simulation: Simulation,
}

impl SimulationProblem {
    /// Reads, completes (excitation tables) and validates a problem file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with_limits(path, Limits::default())
    }

    /// [`SimulationProblem::load`] checked against the work budget `limits` (`--max-work`)
    /// instead of the default one.
    pub fn load_with_limits(path: &Path, limits: Limits) -> Result<Self> {
        Self::load_text(&problem_file::read_text(path)?, path, limits)
    }

    /// [`SimulationProblem::load_with_limits`] for a problem file's `text` that was not read
    /// from a file: `path` is what messages name and what an excitation table's relative path
    /// is resolved against.
    pub fn load_text(text: &str, path: &Path, limits: Limits) -> Result<Self> {
        problem_file::parse_validated(text, path, |problem: &mut Self| {
            problem.simulation.limits = limits;
            problem.excitation.load_table(path)?;
            problem.validate()
        })
    }

    /// Checks the name, the format and every run.
    pub fn validate(&self) -> Result<()> {
        problem_file::check_format_and_name(self.format, &self.name)?;
        if let Some(sweep) = &self.sweep {
            if sweep.values.is_empty() {
                return Err(Error::invalid("sweep.values", "needs at least one value"));
            }
        }
        let runs = self.runs()?;
        for run in &runs {
            run.simulation.validate()?;
        }
        // Each run writes `<label>.csv`: a repeated value would write one file twice.
        for (index, run) in runs.iter().enumerate() {
            if let Some(first) = runs[..index].iter().position(|r| r.label == run.label) {
                return Err(Error::invalid(
                    "sweep.values",
                    format!(
                        "values {} and {} are both {}, and both runs would write {}.csv; \
                         remove the repeated value",
                        first + 1,
                        index + 1,
                        run.value.unwrap_or_default(),
                        run.label
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The runs: one, or one per swept value.
    pub fn runs(&self) -> Result<Vec<Run>> {
        let base = Simulation {
            muscle: self.muscle.clone(),
            activation: self.activation,
            excitation: self.excitation.clone(),
            condition: self.condition,
            settings: self.simulation,
        };
        let Some(sweep) = &self.sweep else {
            return Ok(vec![Run {
                label: self.name.clone(),
                value: None,
                simulation: base,
            }]);
        };
        sweep
            .values
            .iter()
            .map(|&value| {
                let mut simulation = base.clone();
                set_parameter(&mut simulation, sweep.parameter, value)?;
                Ok(Run {
                    label: format!(
                        "{}_{}_{}",
                        self.name,
                        sweep.parameter.label(),
                        number(value)
                    ),
                    value: Some(value),
                    simulation,
                })
            })
            .collect()
    }
}

/// Sets the swept parameter of `simulation` to `value`.
fn set_parameter(simulation: &mut Simulation, parameter: SweepParameter, value: f64) -> Result<()> {
    let mismatch = |what: &str| {
        Error::invalid(
            "sweep.parameter",
            format!("`{}` needs {what}", parameter.key()),
        )
    };
    match parameter {
        SweepParameter::ExcitationFrequency => match &mut simulation.excitation {
            Excitation::PulseTrain { frequency, .. } => *frequency = value,
            _ => return Err(mismatch("a pulse-train excitation")),
        },
        SweepParameter::ExcitationAmplitude => match &mut simulation.excitation {
            Excitation::PulseTrain { amplitude, .. } | Excitation::Pulse { amplitude, .. } => {
                *amplitude = value
            }
            Excitation::Constant { value: v } => *v = value,
            _ => return Err(mismatch("a constant, pulse or pulse-train excitation")),
        },
        SweepParameter::Load => match &mut simulation.condition {
            LoadingCondition::Isotonic { load, .. } => *load = value,
            _ => return Err(mismatch("an isotonic condition")),
        },
        SweepParameter::MuscleTendonLength => match &mut simulation.condition {
            LoadingCondition::Isometric {
                muscle_tendon_length,
            }
            | LoadingCondition::Isotonic {
                muscle_tendon_length,
                ..
            } => *muscle_tendon_length = Some(value),
            _ => return Err(mismatch("an isometric or isotonic condition")),
        },
    }
    Ok(())
}
