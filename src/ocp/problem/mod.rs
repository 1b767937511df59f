//! The optimal-control problem: its TOML form (see `docs/problem-format.md`) and the resolved,
//! validated [`Problem`] that the transcription reads (SI units, angles in radians).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::io::problem_file;
use crate::muscle::{
    ActivationDynamics, ActiveStateRelation, HillTypeMuscle, MusclePath, TendonCompliance,
};
use crate::ocp::problem::kinematics::{read_table, AngleSample, CubicSpline, Trajectory};
use crate::ocp::transcription::Scheme;

/// Unit of every angle written in a problem file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AngleUnit {
    /// Radians.
    #[default]
    Rad,
    /// Degrees.
    Deg,
}

impl AngleUnit {
    /// Radians per unit.
    pub fn to_radians(self) -> f64 {
        match self {
            Self::Rad => 1.0,
            Self::Deg => std::f64::consts::PI / 180.0,
        }
    }
}

/// The problem file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// Name used for output files (default: the file's stem).
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Unit of every angle in the file (default `rad`).
    #[serde(default)]
    pub angle_unit: AngleUnit,
    /// The joint.
    #[serde(default)]
    pub joint: JointSpec,
    /// The prescribed θ(t).
    pub kinematics: KinematicsSpec,
    /// The joint moment the muscles must produce.
    pub moment: MomentSpec,
    /// Time grid and scheme.
    pub mesh: MeshSpec,
    /// What to minimise.
    #[serde(default)]
    pub objective: Objective,
    /// Boundary conditions on the activation states.
    #[serde(default)]
    pub boundary: Boundary,
    /// Optional reserve actuator.
    pub reserve: Option<Reserve>,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverOptions,
    /// The muscles.
    pub muscles: Vec<MuscleSpec>,
}

/// The joint's passive torque and names of its muscle groups.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Name of the muscles turning the joint towards larger θ (used in diagnoses).
    #[serde(default = "JointSpec::default_positive")]
    pub positive_group: String,
    /// Name of the muscles turning it towards smaller θ.
    #[serde(default = "JointSpec::default_negative")]
    pub negative_group: String,
    /// Passive joint torque (ligaments, capsule), if any.
    pub passive_torque: Option<PassiveTorqueSpec>,
}

impl JointSpec {
    fn default_positive() -> String {
        "flexors".into()
    }
    fn default_negative() -> String {
        "extensors".into()
    }
}

impl Default for JointSpec {
    fn default() -> Self {
        Self {
            positive_group: Self::default_positive(),
            negative_group: Self::default_negative(),
            passive_torque: None,
        }
    }
}

/// A linear spring-damper at the joint: `τ = −k(θ − θ_rest) − b·θ̇`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveTorqueSpec {
    /// k \[N·m/rad\].
    pub stiffness: f64,
    /// θ_rest \[angle unit\].
    pub rest_angle: f64,
    /// b \[N·m·s/rad\].
    #[serde(default)]
    pub damping: f64,
}

/// The prescribed kinematics, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum KinematicsSpec {
    /// `θ = mean + Σ cosine_n cos(2πnt/period) + sine_n sin(2πnt/period)`.
    Fourier {
        /// Period \[s\].
        period: f64,
        /// Mean \[angle unit\].
        mean: f64,
        /// Cosine coefficients \[angle unit\].
        #[serde(default)]
        cosine: Vec<f64>,
        /// Sine coefficients \[angle unit\].
        #[serde(default)]
        sine: Vec<f64>,
    },
    /// `θ = Σ a_n tⁿ` \[angle unit/sⁿ\].
    Polynomial {
        /// a_0, a_1, ….
        coefficients: Vec<f64>,
    },
    /// A column of a CSV or `.sto`/`.mot` file, fitted by a cubic smoothing spline.
    Table {
        /// The file, relative to the problem file.
        file: PathBuf,
        /// The angle column.
        column: String,
        /// The time column.
        #[serde(default = "default_time_column")]
        time_column: String,
        /// Smoothing parameter λ of the spline (0 interpolates).
        #[serde(default)]
        smoothing: f64,
    },
}

fn default_time_column() -> String {
    "time".into()
}

/// The required joint moment, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MomentSpec {
    /// Inverse dynamics of one segment: `M = I·θ̈ + g·(Σ m·d)·cos(θ − θ_h)`.
    Segment {
        /// Moment of inertia of the segment about the joint \[kg·m²\].
        inertia: f64,
        /// Segment mass \[kg\].
        mass: f64,
        /// Distance of its centre of mass from the joint \[m\].
        center_of_mass_distance: f64,
        /// Joint angle at which the segment is horizontal \[angle unit\].
        #[serde(default)]
        horizontal_angle: f64,
        /// Gravitational acceleration \[m/s²\].
        #[serde(default = "default_gravity")]
        gravity: f64,
        /// Point masses carried by the segment (e.g. a hand-held load).
        #[serde(default)]
        point_masses: Vec<PointMass>,
    },
    /// A column of a CSV or `.sto` file \[N·m\], interpolated by a cubic spline.
    Table {
        /// The file, relative to the problem file.
        file: PathBuf,
        /// The moment column.
        column: String,
        /// The time column.
        #[serde(default = "default_time_column")]
        time_column: String,
    },
}

fn default_gravity() -> f64 {
    9.81
}

/// A point mass on the segment.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMass {
    /// Mass \[kg\].
    pub mass: f64,
    /// Distance from the joint \[m\].
    pub distance: f64,
}

/// The time grid, as written.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Start time \[s\].
    #[serde(default)]
    pub initial_time: f64,
    /// End time \[s\].
    pub final_time: f64,
    /// Number of mesh intervals N.
    pub intervals: usize,
    /// Collocation scheme (default trapezoidal, with one excitation per mesh interval;
    /// Hermite–Simpson has excitations at nodes and midpoints).
    #[serde(default = "default_scheme")]
    pub scheme: Scheme,
}

/// The scheme of a muscle-redundancy file that names none.
fn default_scheme() -> Scheme {
    Scheme::Trapezoidal
}

/// Which quantity a min–max objective bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PeakQuantity {
    /// The activations q.
    #[default]
    Activation,
    /// The excitations u.
    Excitation,
}

/// What to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Objective {
    /// `∫ Σ w_i u_i^p dt` (p = 2: a QP; p = 1: an LP; otherwise power cones).
    Effort {
        /// p ≥ 1.
        #[serde(default = "default_exponent")]
        exponent: f64,
    },
    /// `∫ Σ w_i q_i² dt`.
    ActivationSquared,
    /// `max_{i,t} w_i·x_i(t)` with x the activation or the excitation (an LP).
    MinMax {
        /// Activation or excitation.
        #[serde(default)]
        quantity: PeakQuantity,
    },
}

fn default_exponent() -> f64 {
    2.0
}

impl Default for Objective {
    fn default() -> Self {
        Self::Effort { exponent: 2.0 }
    }
}

/// Boundary conditions on the activation states.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Boundary {
    /// No condition.
    #[default]
    Free,
    /// Every state starts in equilibrium with the given activation.
    Fixed {
        /// Initial activation in \[0, 1\].
        activation: f64,
    },
    /// Every activation state ends where it started.
    Periodic,
}

/// A reserve actuator: an ideal joint torque `R·a` with a dimensionless control a, penalised by
/// `w·∫ a² dt` (as OpenSim's `CoordinateActuator` with optimal force R).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reserve {
    /// R \[N·m\].
    pub optimal_moment: f64,
    /// w > 0.
    pub weight: f64,
}

/// Settings passed to the conic solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverOptions {
    /// Iteration limit.
    #[serde(default = "SolverOptions::default_max_iterations")]
    pub max_iterations: u32,
    /// Feasibility and duality-gap tolerance.
    #[serde(default = "SolverOptions::default_tolerance")]
    pub tolerance: f64,
    /// Print the solver's progress.
    #[serde(default)]
    pub verbose: bool,
}

impl SolverOptions {
    fn default_max_iterations() -> u32 {
        200
    }
    fn default_tolerance() -> f64 {
        1e-9
    }
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            max_iterations: Self::default_max_iterations(),
            tolerance: Self::default_tolerance(),
            verbose: false,
        }
    }
}

/// One muscle, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Name (unique; `.sto` labels are `/forceset/<name>`).
    pub name: String,
    /// Weight w_i of the objective.
    #[serde(default = "default_weight")]
    pub weight: f64,
    /// Bounds on the excitation, within \[0, 1\].
    #[serde(default = "default_bounds")]
    pub excitation_bounds: [f64; 2],
    /// The Hill-type unit.
    pub model: HillTypeMuscle,
    /// Its path across the joint (angles in the file's unit; moment arms in m).
    pub path: MusclePath,
    /// Activation dynamics (linear ones give a convex program; the others are solved by
    /// sequential convex programming).
    #[serde(default = "default_activation")]
    pub activation: ActivationDynamics,
}

fn default_weight() -> f64 {
    1.0
}
fn default_bounds() -> [f64; 2] {
    [0.0, 1.0]
}
fn default_activation() -> ActivationDynamics {
    ActivationDynamics::FirstOrder(crate::muscle::FirstOrderActivation::default())
}

/// A muscle of the resolved problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Name.
    pub name: String,
    /// Weight in the objective.
    pub weight: f64,
    /// Excitation bounds \[lower, upper\] ⊂ \[0, 1\].
    pub excitation_bounds: [f64; 2],
    /// The Hill-type unit.
    pub model: HillTypeMuscle,
    /// Its path, angles in radians.
    pub path: MusclePath,
    /// The activation dynamics as written.
    pub activation: ActivationDynamics,
    /// The activation dynamics as a chain of linear first-order stages
    /// `τ_s·dx_s/dt = x_{s−1} − x_s`, x_0 = u, the last stage the activation q; empty when
    /// the dynamics are nonlinear.
    pub stage_time_constants: Vec<f64>,
    /// Names of the states (as in [`ActivationDynamics::state_names`]).
    pub state_names: Vec<String>,
}

impl Muscle {
    /// A muscle with first-order activation `τ·dq/dt = u − q`, weight 1 and bounds \[0, 1\].
    pub fn first_order(name: &str, model: HillTypeMuscle, path: MusclePath, tau: f64) -> Self {
        Self {
            name: name.into(),
            weight: 1.0,
            excitation_bounds: [0.0, 1.0],
            model,
            path,
            activation: ActivationDynamics::FirstOrder(crate::muscle::FirstOrderActivation {
                time_constant: tau,
            }),
            stage_time_constants: vec![tau],
            state_names: vec!["activation".into()],
        }
    }

    /// Whether the muscle keeps the problem convex: a rigid tendon and linear activation
    /// dynamics (a chain of linear stages).
    pub fn is_convex(&self) -> bool {
        self.model.tendon == TendonCompliance::Rigid
            && linear_stages(&self.activation, "activation").is_ok()
    }
}

/// The required joint moment of the resolved problem.
#[derive(Debug, Clone, PartialEq)]
pub enum RequiredMoment {
    /// `M = I·θ̈ + G·cos(θ − θ_h)` with `I` the total inertia \[kg·m²\], `G = g·Σ m·d` \[N·m\].
    Segment {
        /// I \[kg·m²\].
        inertia: f64,
        /// G \[N·m\].
        gravity_moment: f64,
        /// θ_h \[rad\].
        horizontal_angle: f64,
    },
    /// A spline through tabulated values \[N·m\].
    Table(CubicSpline),
}

/// The resolved, validated problem (SI units, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Name used for output files.
    pub name: String,
    /// The muscles.
    pub muscles: Vec<Muscle>,
    /// θ(t).
    pub trajectory: Trajectory,
    /// The moment to produce.
    pub required_moment: RequiredMoment,
    /// Passive joint torque `τ = −k(θ − θ_rest) − b·θ̇`: (k, θ_rest \[rad\], b).
    pub passive_torque: Option<(f64, f64, f64)>,
    /// Start time \[s\].
    pub initial_time: f64,
    /// End time \[s\].
    pub final_time: f64,
    /// Number of mesh intervals.
    pub intervals: usize,
    /// Scheme.
    pub scheme: Scheme,
    /// Objective.
    pub objective: Objective,
    /// Boundary conditions.
    pub boundary: Boundary,
    /// Reserve actuator.
    pub reserve: Option<Reserve>,
    /// Names of the positive and negative muscle groups.
    pub groups: [String; 2],
    /// Solver settings.
    pub solver: SolverOptions,
}

impl Problem {
    /// Checks every value, naming fields as dotted keys of the problem file.
    pub fn validate(&self) -> Result<()> {
        if self.muscles.is_empty() {
            return Err(Error::invalid("muscles", "at least one muscle is needed"));
        }
        for (i, muscle) in self.muscles.iter().enumerate() {
            let prefix = format!("muscles[{i}]");
            if muscle.name.is_empty() {
                return Err(Error::invalid(
                    format!("{prefix}.name"),
                    "must not be empty",
                ));
            }
            if let Some(j) = self.muscles[..i].iter().position(|m| m.name == muscle.name) {
                return Err(Error::invalid(
                    format!("{prefix}.name"),
                    format!("`{}` is also the name of muscles[{j}]", muscle.name),
                ));
            }
            require_positive(&format!("{prefix}.weight"), muscle.weight)?;
            let [lower, upper] = muscle.excitation_bounds;
            if !(lower.is_finite() && upper.is_finite() && 0.0 <= lower && upper <= 1.0) {
                return Err(Error::invalid(
                    format!("{prefix}.excitation_bounds"),
                    format!("must lie within [0, 1], got [{lower}, {upper}]"),
                ));
            }
            if lower > upper {
                return Err(Error::invalid(
                    format!("{prefix}.excitation_bounds"),
                    format!("lower bound {lower} is above upper bound {upper}"),
                ));
            }
            muscle.model.validate(&format!("{prefix}.model"))?;
            muscle.path.validate(&format!("{prefix}.path"))?;
            muscle
                .activation
                .validate(&format!("{prefix}.activation"))?;
            for (s, &tau) in muscle.stage_time_constants.iter().enumerate() {
                require_positive(&format!("{prefix}.activation.time_constant[{s}]"), tau)?;
            }
        }
        if let Some(i) = self.muscles.iter().position(|m| !m.is_convex()) {
            self.validate_nonlinear(i)?;
        }
        if !(self.initial_time.is_finite() && self.final_time.is_finite())
            || self.final_time <= self.initial_time
        {
            return Err(Error::invalid(
                "mesh.final_time",
                format!(
                    "must be after mesh.initial_time = {} s, got {} s",
                    self.initial_time, self.final_time
                ),
            ));
        }
        if self.intervals == 0 {
            return Err(Error::invalid(
                "mesh.intervals",
                "must be at least 1, got 0",
            ));
        }
        match self.objective {
            Objective::Effort { exponent } => {
                if !(exponent.is_finite() && exponent >= 1.0) {
                    return Err(Error::invalid(
                        "objective.exponent",
                        format!("must be ≥ 1 (the problem is convex only then), got {exponent}"),
                    ));
                }
            }
            Objective::ActivationSquared | Objective::MinMax { .. } => {}
        }
        if let Boundary::Fixed { activation } = self.boundary {
            crate::error::require_in_range("boundary.activation", activation, 0.0, 1.0)?;
        }
        if let Some(reserve) = self.reserve {
            require_positive("reserve.optimal_moment", reserve.optimal_moment)?;
            require_positive("reserve.weight", reserve.weight)?;
        }
        if let Some((k, rest, b)) = self.passive_torque {
            for (key, v) in [("stiffness", k), ("rest_angle", rest), ("damping", b)] {
                if !v.is_finite() {
                    return Err(Error::invalid(
                        format!("joint.passive_torque.{key}"),
                        format!("must be finite, got {v}"),
                    ));
                }
            }
        }
        if let RequiredMoment::Segment {
            inertia,
            gravity_moment,
            horizontal_angle,
        } = self.required_moment
        {
            crate::error::require_non_negative("moment.inertia", inertia)?;
            if !(gravity_moment.is_finite() && horizontal_angle.is_finite()) {
                return Err(Error::invalid("moment", "gravity terms must be finite"));
            }
        }
        if let Trajectory::Spline(spline) = &self.trajectory {
            check_covers(spline, self, "kinematics.file")?;
        }
        if let RequiredMoment::Table(spline) = &self.required_moment {
            check_covers(spline, self, "moment.file")?;
        }
        require_positive("solver.tolerance", self.solver.tolerance)?;
        if self.solver.max_iterations == 0 {
            return Err(Error::invalid(
                "solver.max_iterations",
                "must be at least 1",
            ));
        }
        Ok(())
    }

    /// Whether some muscle makes the problem nonlinear (elastic tendon, asymmetric or
    /// De Groote activation, curvilinear h(ψ)): it is then solved by sequential convex
    /// programming (`docs/scp.md`).
    pub fn is_nonlinear(&self) -> bool {
        self.muscles.iter().any(|m| !m.is_convex())
    }

    /// What the sequential-convex-programming path supports; `first` is a nonlinear muscle.
    fn validate_nonlinear(&self, first: usize) -> Result<()> {
        let why = {
            let muscle = &self.muscles[first];
            if muscle.model.tendon != TendonCompliance::Rigid {
                format!("muscle `{}` has an elastic tendon", muscle.name)
            } else {
                format!("muscle `{}` has nonlinear activation dynamics", muscle.name)
            }
        };
        if self.scheme != Scheme::HermiteSimpson {
            return Err(Error::invalid(
                "mesh.scheme",
                format!(
                    "{why}, which musco solves by sequential convex programming with \
                     scheme = \"hermite-simpson\" only (the trapezoidal rule would need an \
                     excitation per node, which zig-zags)"
                ),
            ));
        }
        if self.objective != (Objective::Effort { exponent: 2.0 }) {
            return Err(Error::invalid(
                "objective.kind",
                format!(
                    "{why}; nonlinear problems are solved with the quadratic effort objective \
                     only (kind = \"effort\", exponent = 2)"
                ),
            ));
        }
        Ok(())
    }

    /// The required joint moment at time t with the kinematics `sample` there \[N·m\]:
    /// inverse dynamics of the segment, or the table's spline.
    pub fn required_moment_at(&self, t: f64, sample: &AngleSample) -> f64 {
        match &self.required_moment {
            RequiredMoment::Segment {
                inertia,
                gravity_moment,
                horizontal_angle,
            } => {
                inertia * sample.acceleration
                    + gravity_moment * (sample.angle - horizontal_angle).cos()
            }
            // A moment table is a spline too: its value is in the `angle` field.
            RequiredMoment::Table(spline) => spline.sample(t).angle,
        }
    }

    /// Passive joint torque at (θ, θ̇) \[N·m\].
    pub fn passive_joint_torque(&self, angle: f64, velocity: f64) -> f64 {
        match self.passive_torque {
            Some((k, rest, b)) => -k * (angle - rest) - b * velocity,
            None => 0.0,
        }
    }
}

fn check_covers(spline: &CubicSpline, problem: &Problem, key: &str) -> Result<()> {
    let (first, last) = spline.range();
    if problem.initial_time < first - 1e-12 || problem.final_time > last + 1e-12 {
        return Err(Error::invalid(
            key,
            format!(
                "the table covers t = {first} s to {last} s but the mesh runs from {} s to {} s",
                problem.initial_time, problem.final_time
            ),
        ));
    }
    Ok(())
}

/// The linear stages of an activation model: Winters–Stark with τ_a = τ_d and a linear
/// h(ψ) is two linear stages (τ1, τ_a) (eq. 3.6); first-order is one.
pub fn linear_stages(activation: &ActivationDynamics, prefix: &str) -> Result<Vec<f64>> {
    match activation {
        ActivationDynamics::FirstOrder(first) => Ok(vec![first.time_constant]),
        ActivationDynamics::WintersStark(ws) => {
            if ws.activation_time_constant != ws.deactivation_time_constant {
                return Err(Error::invalid(
                    format!("{prefix}.deactivation_time_constant"),
                    format!(
                        "Winters–Stark activation with τ_a = {} s ≠ τ_d = {} s switches its time \
                         constant with the state, a nonlinear problem that `musco solve` cannot \
                         pose as a convex program; set them equal or use kind = \"first-order\"",
                        ws.activation_time_constant, ws.deactivation_time_constant
                    ),
                ));
            }
            if ws.active_state != ActiveStateRelation::Linear {
                return Err(Error::invalid(
                    format!("{prefix}.active_state"),
                    "a curvilinear h(ψ) makes the problem nonlinear; use kind = \"linear\"",
                ));
            }
            Ok(vec![
                ws.excitation_time_constant,
                ws.activation_time_constant,
            ])
        }
        ActivationDynamics::DeGroote2016(_) => Err(Error::invalid(
            format!("{prefix}.kind"),
            "De Groote (2016) activation is nonlinear; `musco solve` needs kind = \"first-order\" \
             or \"winters-stark\" with equal activation and deactivation time constants",
        )),
    }
}

/// Reads, resolves and validates a problem file. Every error names the file, and where the
/// fault is a key of the file, its line and the key.
pub fn load(path: &Path) -> Result<Problem> {
    load_with_overrides(path, &[])
}

/// One `--set key.path=value` override of a problem file's value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key: `mesh.intervals`, `muscles[2].weight`, or a muscle by name,
    /// `muscles.biceps_long.model.max_isometric_force`.
    pub key: String,
    /// The new value.
    pub value: toml::Value,
}

impl Override {
    /// Parses `key=value`; the value is read as TOML (`200`, `1.5`, `"hermite-simpson"`,
    /// `[0, 0.5]`), and as a plain string if it is not valid TOML.
    pub fn parse(text: &str) -> Result<Self> {
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| Error::invalid(format!("--set {text}"), "expected key.path=value"))?;
        let key = key.trim().to_string();
        if key.is_empty() {
            return Err(Error::invalid(format!("--set {text}"), "the key is empty"));
        }
        let value = value.trim();
        let value = toml::from_str::<toml::Table>(&format!("value = {value}"))
            .ok()
            .and_then(|mut table| table.remove("value"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        Ok(Self { key, value })
    }

    /// Sets the value in a parsed problem file.
    fn apply(&self, root: &mut toml::Table) -> Result<()> {
        let fail = |reason: String| Error::invalid(format!("--set {}", self.key), reason);
        let segments: Vec<&str> = self.key.split('.').collect();
        let mut table = root;
        let mut i = 0;
        while i + 1 < segments.len() {
            let (name, index) = split_index(segments[i]);
            let entry = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match (entry, index) {
                (toml::Value::Array(items), Some(index)) => {
                    let count = items.len();
                    match items.get_mut(index).and_then(|v| v.as_table_mut()) {
                        Some(t) => t,
                        None => {
                            return Err(fail(format!(
                                "`{name}` has {count} entries, not {}",
                                index + 1
                            )))
                        }
                    }
                }
                (toml::Value::Array(items), None) => {
                    // `muscles.<name>`: the entry whose `name` is the next segment.
                    i += 1;
                    let wanted = segments[i];
                    let names: Vec<String> = items
                        .iter()
                        .filter_map(|v| v.get("name").and_then(|n| n.as_str()).map(String::from))
                        .collect();
                    match items
                        .iter_mut()
                        .find(|v| v.get("name").and_then(|n| n.as_str()) == Some(wanted))
                        .and_then(|v| v.as_table_mut())
                    {
                        Some(t) => t,
                        None => {
                            return Err(fail(format!(
                                "no entry of `{name}` is named `{wanted}`; the names are {}",
                                names.join(", ")
                            )))
                        }
                    }
                }
                (toml::Value::Table(t), None) => t,
                _ => return Err(fail(format!("`{name}` is not a table"))),
            };
            i += 1;
        }
        let Some(last) = segments.get(i) else {
            return Err(fail("the key names a muscle, not one of its values".into()));
        };
        table.insert(last.to_string(), self.value.clone());
        Ok(())
    }
}

fn split_index(segment: &str) -> (&str, Option<usize>) {
    match segment.split_once('[') {
        Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
        None => (segment, None),
    }
}

/// Parses the problem file `text` (read from `path`) into `T`, with the `--set` overrides
/// applied to its table first.
pub fn parse_with_overrides<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    overrides: &[Override],
) -> Result<T> {
    if overrides.is_empty() {
        return problem_file::parse(text, path);
    }
    let mut table: toml::Table = problem_file::parse(text, path)?;
    for item in overrides {
        item.apply(&mut table).map_err(|error| Error::ProblemFile {
            path: path.to_path_buf(),
            message: error.to_string(),
        })?;
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| Error::ProblemFile {
            path: path.to_path_buf(),
            message: format!("with the --set overrides: {}", e.message().trim()),
        })
}

/// [`load`] with `--set` overrides applied before the file is interpreted.
pub fn load_with_overrides(path: &Path, overrides: &[Override]) -> Result<Problem> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: ProblemFile = parse_with_overrides(&text, path, overrides)?;
    resolve(file, path).map_err(|error| {
        let overridden = match &error {
            Error::InvalidParameter { field, .. } => overrides
                .iter()
                .any(|o| field.ends_with(o.key.rsplit('.').next().unwrap_or_default())),
            _ => false,
        };
        let located = locate_error(error, &text, path);
        match located {
            Error::ProblemFile { path, message } if overridden => Error::ProblemFile {
                path,
                message: format!("{message} (a value given by --set)"),
            },
            other => other,
        }
    })
}

/// Turns an [`Error::InvalidParameter`] into an [`Error::ProblemFile`] with the line of its key.
fn locate_error(error: Error, text: &str, path: &Path) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            let place = match locate_key(text, &field) {
                Some((line, column)) => format!("line {line}, column {column} (key `{field}`)"),
                None => format!("key `{field}`"),
            };
            Error::ProblemFile {
                path: path.to_path_buf(),
                message: format!("{place}: {reason}"),
            }
        }
        other => other,
    }
}

/// 1-based line and column of the dotted key `field` (e.g. `muscles[1].model.max_isometric_force`)
/// in TOML `text`; falls back to the deepest enclosing key that exists.
pub fn locate_key(text: &str, field: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let mut found = None;
    for segment in field.split('.') {
        let (key, index) = match segment.split_once('[') {
            Some((key, rest)) => (key, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (segment, None),
        };
        let Some((name, value)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        found = Some(name.span().start);
        let mut value = value;
        if let (Some(i), DeValue::Array(items)) = (index, value.get_ref()) {
            match items.get(i) {
                Some(item) => {
                    found = Some(item.span().start);
                    value = item;
                }
                None => break,
            }
        }
        match value.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => break,
        }
    }
    found.map(|offset| problem_file::line_and_column(text, offset))
}

/// Resolves a parsed file (read from `path`, which anchors relative data paths).
pub fn resolve(file: ProblemFile, path: &Path) -> Result<Problem> {
    let scale = file.angle_unit.to_radians();
    let name = match &file.name {
        Some(name) => name.clone(),
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "problem".into()),
    };
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(Error::invalid(
            "name",
            format!("must be a non-empty file-name stem, got `{name}`"),
        ));
    }
    let trajectory = match &file.kinematics {
        KinematicsSpec::Fourier {
            period,
            mean,
            cosine,
            sine,
        } => {
            require_positive("kinematics.period", *period)?;
            let all_finite = std::iter::once(mean)
                .chain(cosine)
                .chain(sine)
                .all(|v| v.is_finite());
            if !all_finite {
                return Err(Error::invalid(
                    "kinematics",
                    "every coefficient must be finite",
                ));
            }
            Trajectory::Fourier {
                period: *period,
                mean: mean * scale,
                cosine: cosine.iter().map(|c| c * scale).collect(),
                sine: sine.iter().map(|c| c * scale).collect(),
            }
        }
        KinematicsSpec::Polynomial { coefficients } => {
            if coefficients.is_empty() || !coefficients.iter().all(|c| c.is_finite()) {
                return Err(Error::invalid(
                    "kinematics.coefficients",
                    "must be a non-empty list of finite numbers",
                ));
            }
            Trajectory::Polynomial {
                coefficients: coefficients.iter().map(|c| c * scale).collect(),
            }
        }
        KinematicsSpec::Table {
            file: data,
            column,
            time_column,
            smoothing,
        } => {
            crate::error::require_non_negative("kinematics.smoothing", *smoothing)?;
            let data_path = problem_file::resolve_relative(path, data);
            let table = read_table(&data_path, time_column, column)?;
            let unit = match table.in_degrees {
                Some(true) => AngleUnit::Deg.to_radians(),
                Some(false) => 1.0,
                None => scale,
            };
            let values: Vec<f64> = table.values.iter().map(|v| v * unit).collect();
            Trajectory::Spline(CubicSpline::smoothing(&table.times, &values, *smoothing))
        }
    };
    let required_moment = match &file.moment {
        MomentSpec::Segment {
            inertia,
            mass,
            center_of_mass_distance,
            horizontal_angle,
            gravity,
            point_masses,
        } => {
            crate::error::require_non_negative("moment.inertia", *inertia)?;
            crate::error::require_non_negative("moment.mass", *mass)?;
            crate::error::require_non_negative("moment.gravity", *gravity)?;
            if !center_of_mass_distance.is_finite() || !horizontal_angle.is_finite() {
                return Err(Error::invalid(
                    "moment",
                    "distances and angles must be finite",
                ));
            }
            let mut total_inertia = *inertia;
            let mut mass_moment = mass * center_of_mass_distance;
            for (j, point) in point_masses.iter().enumerate() {
                crate::error::require_non_negative(
                    &format!("moment.point_masses[{j}].mass"),
                    point.mass,
                )?;
                if !point.distance.is_finite() {
                    return Err(Error::invalid(
                        format!("moment.point_masses[{j}].distance"),
                        "must be finite",
                    ));
                }
                total_inertia += point.mass * point.distance * point.distance;
                mass_moment += point.mass * point.distance;
            }
            RequiredMoment::Segment {
                inertia: total_inertia,
                gravity_moment: gravity * mass_moment,
                horizontal_angle: horizontal_angle * scale,
            }
        }
        MomentSpec::Table {
            file: data,
            column,
            time_column,
        } => {
            let data_path = problem_file::resolve_relative(path, data);
            let table = read_table(&data_path, time_column, column)?;
            RequiredMoment::Table(CubicSpline::smoothing(&table.times, &table.values, 0.0))
        }
    };
    let mut muscles = Vec::with_capacity(file.muscles.len());
    for (i, spec) in file.muscles.iter().enumerate() {
        let prefix = format!("muscles[{i}]");
        spec.activation.validate(&format!("{prefix}.activation"))?;
        // Nonlinear dynamics have no linear stages; they go to the SCP path.
        let stages =
            linear_stages(&spec.activation, &format!("{prefix}.activation")).unwrap_or_default();
        spec.path.validate(&format!("{prefix}.path"))?;
        muscles.push(Muscle {
            name: spec.name.clone(),
            weight: spec.weight,
            excitation_bounds: spec.excitation_bounds,
            model: spec.model.clone(),
            path: spec.path.with_angle_scale(scale),
            activation: spec.activation,
            stage_time_constants: stages,
            state_names: spec
                .activation
                .state_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
        });
    }
    let problem = Problem {
        name,
        muscles,
        trajectory,
        required_moment,
        passive_torque: file
            .joint
            .passive_torque
            .map(|p| (p.stiffness, p.rest_angle * scale, p.damping)),
        initial_time: file.mesh.initial_time,
        final_time: file.mesh.final_time,
        intervals: file.mesh.intervals,
        scheme: file.mesh.scheme,
        objective: file.objective,
        boundary: file.boundary,
        reserve: file.reserve,
        groups: [file.joint.positive_group, file.joint.negative_group],
        solver: file.solver,
    };
    problem.validate()?;
    Ok(problem)
}

pub mod kinematics;
pub mod predictive;
