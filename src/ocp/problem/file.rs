//! The one TOML schema of optimal-control problem files (`format = 2`, `docs/problem-format.md`):
//! a mesh, muscles, an objective, boundary conditions and solver settings, and the motion —
//! prescribed (`[kinematics]` with the `[moment]` to produce: muscle redundancy) or a
//! `[skeleton]` whose motion is unknown (predictive). Files in the two older dialects are
//! refused with the exact renames that bring them to this one ([`old_dialect`]).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::limits::Limits;
use crate::muscle::{ActivationDynamics, FirstOrderActivation, HillTypeMuscle, MusclePath};
use crate::ocp::problem::opensim_file::OpenSimSpec;
use crate::ocp::problem::skeleton::Skeleton;
use crate::ocp::problem::tracking::TrackingSpec;

/// The format version this schema reads.
pub const FORMAT: u32 = 2;

/// The problem file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// File format version ([`FORMAT`]).
    pub format: u32,
    /// Name used for output files (default: the file's stem).
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Unit of every angle in the file (default `rad`).
    #[serde(default)]
    pub angle_unit: AngleUnit,
    /// OpenSim's path of the coordinate (`/jointset/<joint>/<coordinate>`), for the `.sto`
    /// labels (default: [`super::default_coordinate`]).
    pub coordinate: Option<String>,
    /// Time grid and scheme.
    pub mesh: MeshSpec,
    /// The prescribed θ(t) (muscle redundancy).
    pub kinematics: Option<KinematicsSpec>,
    /// The joint moment the muscles must produce (with `kinematics`).
    pub moment: Option<MomentSpec>,
    /// The joint's passive torque and muscle-group names (with `kinematics`).
    pub joint: Option<JointSpec>,
    /// The skeleton whose motion is unknown (predictive).
    pub skeleton: Option<Skeleton>,
    /// An OpenSim model moving as prescribed (MocoInverse's problem); its muscles replace
    /// `[[muscles]]`.
    pub opensim: Option<OpenSimSpec>,
    /// Makes the final time free within bounds (predictive).
    pub free_final_time: Option<FreeFinalTime>,
    /// What to minimise.
    #[serde(default)]
    pub objective: Objective,
    /// Boundary conditions on the muscles' states.
    #[serde(default)]
    pub boundary: Boundary,
    /// Optional reserve actuator (with `kinematics`).
    pub reserve: Option<Reserve>,
    /// Control tracking, a goal beside the effort.
    pub tracking: Option<TrackingSpec>,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverOptions,
    /// The muscles (none with `[opensim]`, whose model has them).
    #[serde(default)]
    pub muscles: Vec<MuscleSpec>,
}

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

/// The collocation scheme, named as in Moco; its grid, weights and defects are in
/// `ocp::transcription`. It has no `Default`: the problem file's `[mesh]` table supplies it
/// (Hermite–Simpson where the file names none, as in Moco).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Trapezoidal rule on the mesh points (`ocp::transcription::trapezoidal`).
    Trapezoidal,
    /// Separated Hermite–Simpson on the mesh points and interval midpoints
    /// (`ocp::transcription::hermite_simpson`).
    HermiteSimpson,
}

/// The time grid, as written.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Start time \[s\] (prescribed kinematics; a predictive motion starts at 0).
    #[serde(default)]
    pub initial_time: f64,
    /// End time \[s\]; with `free_final_time`, the first T solved.
    pub final_time: f64,
    /// Number of mesh intervals N.
    pub intervals: Option<usize>,
    /// Or the longest mesh interval \[s\]: N = ⌈(final_time − initial_time)/interval⌉, as
    /// Moco's `mesh_interval`.
    pub interval: Option<f64>,
    /// Collocation scheme (default Hermite–Simpson, as in Moco).
    #[serde(default = "default_scheme")]
    pub scheme: Scheme,
}

fn default_scheme() -> Scheme {
    Scheme::HermiteSimpson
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

/// A free final time: T is chosen in [lower, upper] to minimise ∫ Σ w e² dt + weight·T, by a
/// search over T on the slope dV/dT (docs/scp.md) with the SCP solving the problem at each
/// trial T from the best solution so far (a nested, not simultaneous, treatment: the same
/// optimum where the outer function is unimodal on the interval).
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

/// Boundary conditions on the muscles' activation states.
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
    /// Every activation state starts in equilibrium with the initial excitation,
    /// x(0) = u(0) (MocoInverse's `MocoInitialActivationGoal`: a(0) = e(0)).
    ExcitationEquilibrium,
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

/// Where sequential convex programming starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialGuess {
    /// The midpoint of every variable's bounds, boundary values at the ends (Moco's default;
    /// musco's default for a skeleton).
    BoundsMidpoint,
    /// Straight lines between initial and final values where both are given, else midpoints
    /// (a skeleton).
    Linear,
    /// A forward simulation from the initial state under the constant controls that best hold
    /// it at rest (a skeleton; see `ocp::backend::scp::guess`).
    ForwardSimulation,
    /// The solution of the nearest convex problem (prescribed kinematics; the default there).
    Convex,
}

/// Solver settings, as written and as the solve uses them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverOptions {
    /// Interior-point iteration limit of a conic program (default 200).
    #[serde(default = "SolverOptions::default_max_iterations")]
    pub max_iterations: u32,
    /// Feasibility and duality-gap tolerance of a conic program (default 1e-9).
    #[serde(default = "SolverOptions::default_tolerance")]
    pub tolerance: f64,
    /// Print Clarabel's own progress.
    #[serde(default)]
    pub verbose: bool,
    /// Where sequential convex programming starts (default: `convex` for prescribed
    /// kinematics, `bounds-midpoint` for a skeleton).
    #[serde(default)]
    pub initial_guess: Option<InitialGuess>,
    /// Sequential convex programming (nonlinear problems).
    #[serde(default)]
    pub scp: ScpSettings,
    /// The work budget the problem is checked against (not a key of the file: the command
    /// line's `--max-work` raises it).
    #[serde(skip)]
    pub limits: Limits,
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
            initial_guess: None,
            scp: ScpSettings::default(),
            limits: Limits::default(),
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
    /// Activation dynamics (linear ones keep a prescribed-kinematics problem convex).
    #[serde(default = "default_activation")]
    pub activation: ActivationDynamics,
    /// Activation at t = 0, if fixed for this muscle (a skeleton; every activation state
    /// starts there, at rest): a number, or `"static-equilibrium"` to compute it.
    #[serde(default)]
    pub initial_activation: Option<InitialActivation>,
    /// Normalised tendon force at t = 0, if fixed (a skeleton, elastic tendon).
    #[serde(default)]
    pub initial_tendon_force: Option<f64>,
}

/// A muscle's `initial_activation`: a number, or the activation that holds the skeleton at rest
/// at its start (`"static-equilibrium"`, see `ocp::problem::equilibrium`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum InitialActivation {
    /// This activation.
    Value(f64),
    /// The static equilibrium at the skeleton's initial coordinate (with an elastic tendon,
    /// the tendon force too).
    #[serde(serialize_with = "static_equilibrium_name")]
    StaticEquilibrium,
}

const STATIC_EQUILIBRIUM: &str = "static-equilibrium";

fn static_equilibrium_name<S: serde::Serializer>(
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    serializer.serialize_str(STATIC_EQUILIBRIUM)
}

impl<'de> Deserialize<'de> for InitialActivation {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = InitialActivation;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an activation in [0, 1] or \"{STATIC_EQUILIBRIUM}\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Self::Value, E> {
                Ok(InitialActivation::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Self::Value, E> {
                Ok(InitialActivation::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Self::Value, E> {
                Ok(InitialActivation::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(
                self,
                v: &str,
            ) -> std::result::Result<Self::Value, E> {
                if v == STATIC_EQUILIBRIUM {
                    Ok(InitialActivation::StaticEquilibrium)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

fn default_weight() -> f64 {
    1.0
}
fn default_bounds() -> [f64; 2] {
    [0.0, 1.0]
}
fn default_activation() -> ActivationDynamics {
    ActivationDynamics::FirstOrder(FirstOrderActivation::default())
}

/// If `table` (a parsed problem file) is in one of the older dialects, what to change.
pub fn old_dialect(table: &toml::Table) -> Option<String> {
    let format = table.get("format").and_then(toml::Value::as_integer);
    if format == Some(i64::from(FORMAT)) {
        return None;
    }
    // Files of the other subcommands are named as such, not told to migrate.
    for (key, command) in [
        ("muscle", "simulate"),
        ("simulation", "simulate"),
        ("rates", "huxley"),
        ("steady", "huxley"),
        ("transient", "huxley"),
    ] {
        if table.contains_key(key) && !table.contains_key("muscles") {
            return Some(format!(
                "this is a `musco {command}` problem file (it has [{key}]), not an \
                 optimal-control problem for `musco solve`; run `musco {command}` on it"
            ));
        }
    }
    let mut steps = vec![format!("write `format = {FORMAT}` at the top")];
    if table.contains_key("skeleton") || format == Some(1) {
        steps.push(
            "move `final_time` and `[solver] mesh_intervals` / `scheme` into a `[mesh]` table \
             as `final_time`, `intervals`, `scheme`"
                .into(),
        );
        steps.push(
            "rename each muscle's `attachment` to `path`: `kind = \"moment-arm\"` becomes \
             `kind = \"constant-moment-arm\"` with `reference_length` renamed \
             `length_at_reference`; `kind = \"linear\"` keeps its keys"
                .into(),
        );
    } else {
        let scheme = table.get("mesh").and_then(|m| m.get("scheme")).is_none();
        if scheme {
            steps.push(
                "the default `[mesh] scheme` is now \"hermite-simpson\": write \
                 `scheme = \"trapezoidal\"` in `[mesh]` to keep the old default"
                    .into(),
            );
        }
    }
    let found = match format {
        Some(v) => format!("format {v}"),
        None => "no `format` key".into(),
    };
    Some(format!(
        "this problem file is in an older dialect ({found}); to read it as format {FORMAT}: {} \
         (docs/problem-format.md)",
        steps.join("; ")
    ))
}

/// How a smooth nonlinear problem is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NonlinearMethod {
    /// A primal-dual interior-point method with the exact Lagrangian Hessian (Wächter &
    /// Biegler 2006), one KKT factorisation per iteration — for switching dynamics on held
    /// branches, round by round; the trust region takes over if it fails.
    InteriorPoint,
    /// Sequential convex programming in a trust region, one Clarabel subproblem per iteration.
    TrustRegion,
}

/// Settings of sequential convex programming, the `[solver.scp]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScpSettings {
    /// Largest number of subproblems (default 200).
    pub max_iterations: usize,
    /// Largest scaled constraint violation at a solution (default 1e-8).
    pub feasibility_tolerance: f64,
    /// Largest scaled stationarity residual at a solution (default 1e-8).
    pub optimality_tolerance: f64,
    /// Initial trust radius, in units of each variable's range (default 0.5).
    pub initial_trust_radius: f64,
    /// Initial penalty weight λ of the merit function and the virtual controls (default 1; raised
    /// to four times the largest multiplier whenever a multiplier exceeds λ/2).
    pub penalty: f64,
    /// Add the (convexified) curvature of the constraints to the subproblems: an SQP step
    /// instead of a first-order one (default true).
    pub second_order: bool,
    /// The method for smooth nonlinear problems (default `interior-point`; problems with
    /// switching dynamics always use the trust region).
    pub method: NonlinearMethod,
    /// The interior-point method's initial barrier parameter μ₀ (default 1e-4; IPOPT's
    /// `mu_init`, 0.1 there: musco's guesses — the convex problem's optimum, a simulation — are
    /// close to a solution, and a small μ₀ keeps them; if that attempt fails, a second one
    /// starts at 0.1).
    pub initial_barrier: f64,
    /// Solve the first barrier problem at `initial_barrier` before the adaptive barrier
    /// updates begin (default false). On a nonconvex problem the path then leaves the guess
    /// along μ₀'s central path, which can end in another local optimum:
    /// `elbow_compliant_tendon.toml` reaches 0.035078 with it, 0.035798 without.
    pub hold_initial_barrier: bool,
    /// Let Clarabel print its own progress of every subproblem to stdout (default false;
    /// musco's progress reports go to an
    /// observer instead).
    pub verbose: bool,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            feasibility_tolerance: 1e-8,
            optimality_tolerance: 1e-8,
            initial_trust_radius: 0.5,
            penalty: 1.0,
            second_order: true,
            method: NonlinearMethod::InteriorPoint,
            initial_barrier: 1e-4,
            hold_initial_barrier: false,
            verbose: false,
        }
    }
}

impl ScpSettings {
    /// Checks every setting, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(
            &format!("{prefix}.feasibility_tolerance"),
            self.feasibility_tolerance,
        )?;
        require_positive(
            &format!("{prefix}.optimality_tolerance"),
            self.optimality_tolerance,
        )?;
        require_positive(
            &format!("{prefix}.initial_trust_radius"),
            self.initial_trust_radius,
        )?;
        require_positive(&format!("{prefix}.penalty"), self.penalty)?;
        require_positive(&format!("{prefix}.initial_barrier"), self.initial_barrier)?;
        if self.max_iterations == 0 {
            return Err(Error::invalid(
                format!("{prefix}.max_iterations"),
                "must be at least 1",
            ));
        }
        Ok(())
    }
}
