//! The optimal-control problem: one description for every kind — prescribed kinematics
//! (muscle redundancy) or a skeleton whose motion is unknown (predictive) — read from the one
//! TOML schema of [`mod@file`] (`docs/problem-format.md`), resolved to SI units and radians, and
//! validated.

use crate::error::{number, require_positive, Error, Result};
use crate::limits::Limits;
use crate::muscle::{
    ActivationDynamics, ActiveStateRelation, HillTypeMuscle, MusclePath, TendonCompliance,
};
use crate::numerics::spline::CubicSpline;
use crate::ocp::problem::kinematics::{AngleSample, Trajectory};

pub mod equilibrium;
pub mod file;
pub mod kinematics;
pub mod magnitudes;
pub mod model_motion;
pub mod opensim_file;
pub mod overrides;
pub mod prescribed;
mod resolve;
pub mod skeleton;
pub mod tracking;

pub use file::{
    AngleUnit, Boundary, FreeFinalTime, InitialActivation, InitialGuess, NonlinearMethod,
    Objective, PeakQuantity, Reserve, Scheme, ScpSettings, SolverOptions,
};
pub use model_motion::ModelMotion;
pub use overrides::{parse_with_overrides, Override};
pub use prescribed::{Actuator, CoordinateInfo, CoordinatePoint, PathPoint, PrescribedPoint};
pub use resolve::{load, load_text, load_with_limits, load_with_overrides, resolve};
pub use skeleton::{Bounds, Skeleton};
pub use tracking::{ControlTracking, TrackedControl};

/// A muscle of the resolved problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Name.
    pub name: String,
    /// Weight in the objective.
    pub weight: f64,
    /// Excitation bounds \[lower, upper\] ⊂ \[0, 1\].
    pub excitation_bounds: [f64; 2],
    /// Bounds of every activation state, \[0, 1\] or (an OpenSim model's muscles, Moco's
    /// `bound_activation_from_excitation`) the excitation bounds.
    pub activation_bounds: [f64; 2],
    /// The Hill-type unit.
    pub model: HillTypeMuscle,
    /// Its path about the joint or skeleton coordinate, angles in radians; `None` for a
    /// muscle of an OpenSim model, whose paths the [`ModelMotion`] holds.
    pub path: Option<MusclePath>,
    /// The activation dynamics as written.
    pub activation: ActivationDynamics,
    /// The activation dynamics as a chain of linear first-order stages
    /// `τ_s·dx_s/dt = x_{s−1} − x_s`, x_0 = u, the last stage the activation q; empty when
    /// the dynamics are nonlinear.
    pub stage_time_constants: Vec<f64>,
    /// Names of the states (as in [`ActivationDynamics::state_names`]).
    pub state_names: Vec<String>,
    /// Activation at t = 0, if fixed (a skeleton: every activation state starts there).
    pub initial_activation: Option<f64>,
    /// Normalised tendon force at t = 0, if fixed (a skeleton, elastic tendon).
    pub initial_tendon_force: Option<f64>,
}

impl Muscle {
    /// A muscle with first-order activation `τ·dq/dt = u − q`, weight 1 and bounds \[0, 1\].
    pub fn first_order(name: &str, model: HillTypeMuscle, path: MusclePath, tau: f64) -> Self {
        Self {
            name: name.into(),
            weight: 1.0,
            excitation_bounds: [0.0, 1.0],
            activation_bounds: [0.0, 1.0],
            model,
            path: Some(path),
            activation: ActivationDynamics::FirstOrder(crate::muscle::FirstOrderActivation {
                time_constant: tau,
            }),
            stage_time_constants: vec![tau],
            state_names: vec!["activation".into()],
            initial_activation: None,
            initial_tendon_force: None,
        }
    }

    /// Its path about the joint or skeleton coordinate (validated to exist for those
    /// problems), or an error naming the muscle.
    pub fn joint_path(&self) -> Result<&MusclePath> {
        self.path.as_ref().ok_or_else(|| {
            Error::invalid(
                format!("muscle `{}`", self.name),
                "has no path about a joint; its problem needs one",
            )
        })
    }

    /// Whether the muscle keeps a prescribed-kinematics problem convex: a rigid tendon and
    /// linear activation dynamics (a chain of linear stages).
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

/// A prescribed motion: the joint angle θ(t) is known and the muscles must produce the moment
/// it requires (muscle redundancy).
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedMotion {
    /// θ(t).
    pub trajectory: Trajectory,
    /// The moment to produce.
    pub required_moment: RequiredMoment,
    /// Passive joint torque `τ = −k(θ − θ_rest) − b·θ̇`: (k, θ_rest \[rad\], b).
    pub passive_torque: Option<(f64, f64, f64)>,
    /// Names of the positive and negative muscle groups.
    pub groups: [String; 2],
}

impl PrescribedMotion {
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
            RequiredMoment::Table(spline) => spline.sample(t).value,
        }
    }

    /// Warnings for the tables whose first or last interval the mesh `[initial_time,
    /// final_time]` reaches: there the spline's end conditions (not-a-knot, de Boor 1978,
    /// "A Practical Guide to Splines", ch. IV), not data on both sides, set θ̇ and θ̈. The
    /// spline is exact for a cubic there, but a table that extends a few samples beyond the
    /// mesh leaves the end effects outside it. One line per table (`kinematics.file`,
    /// `moment.file`); empty for formula motions.
    pub fn table_end_warnings(&self, initial_time: f64, final_time: f64) -> Vec<String> {
        let mut warnings = Vec::new();
        let mut check = |spline: &CubicSpline, key: &str| {
            let knots = spline.knots();
            let n = knots.len();
            if n < 2 {
                return;
            }
            let start = initial_time < knots[1];
            let end = final_time > knots[n - 2];
            let which = match (start, end) {
                (true, true) => "both ends",
                (true, false) => "its start",
                (false, true) => "its end",
                (false, false) => return,
            };
            warnings.push(format!(
                "{key}: the mesh ({} s to {} s) reaches {which} of the table ({} s to {} s), \
                 where θ̇ and θ̈ come from the spline's end conditions rather than from data on \
                 both sides; a table a few samples longer than the mesh avoids the end effects",
                number(initial_time),
                number(final_time),
                number(knots[0]),
                number(knots[n - 1])
            ));
        };
        if let Trajectory::Spline(spline) = &self.trajectory {
            check(spline, "kinematics.file");
        }
        if let RequiredMoment::Table(spline) = &self.required_moment {
            check(spline, "moment.file");
        }
        warnings
    }

    /// Passive joint torque at (θ, θ̇) \[N·m\].
    pub fn passive_joint_torque(&self, angle: f64, velocity: f64) -> f64 {
        match self.passive_torque {
            Some((k, rest, b)) => -k * (angle - rest) - b * velocity,
            None => 0.0,
        }
    }
}

/// How the body moves: prescribed, or predicted with the muscles' excitations.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// Prescribed kinematics of one joint (muscle redundancy).
    Prescribed(PrescribedMotion),
    /// Prescribed kinematics of an OpenSim model's coordinates (MocoInverse's problem).
    Model(ModelMotion),
    /// A skeleton whose motion is unknown (predictive), with an optional free final time.
    Skeleton {
        /// The skeleton.
        skeleton: Skeleton,
        /// Makes the final time free within bounds.
        free_final_time: Option<FreeFinalTime>,
    },
}

/// The coordinate's path when a problem file does not name it: the skeletons' joints as
/// their `.sto` files always called them, and a generic joint for prescribed kinematics.
pub fn default_coordinate(motion: &Motion) -> &'static str {
    match motion {
        Motion::Prescribed(_) | Motion::Model(_) => "/jointset/joint/angle",
        Motion::Skeleton {
            skeleton: Skeleton::Slider { .. },
            ..
        } => "/jointset/slider/position",
        Motion::Skeleton {
            skeleton: Skeleton::Hinge { .. },
            ..
        } => "/jointset/hinge/angle",
    }
}

/// Checks a coordinate path for the `.sto` labels: `/jointset/<joint>/<coordinate>`.
fn validate_coordinate(path: &str) -> Result<()> {
    let parts: Vec<&str> = path.split('/').collect();
    let well_formed = matches!(parts.as_slice(), ["", "jointset", joint, coordinate]
        if !joint.is_empty() && !coordinate.is_empty())
        && !path.contains(|c: char| c.is_whitespace() || c == ',' || c == '"');
    if well_formed {
        Ok(())
    } else {
        Err(Error::invalid(
            "coordinate",
            format!(
                "`{path}` is not an OpenSim coordinate path: write /jointset/<joint>/<coordinate> \
                 (no spaces), e.g. /jointset/elbow/elbow_flexion"
            ),
        ))
    }
}

/// The resolved, validated problem (SI units, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Name used for output files.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The muscles.
    pub muscles: Vec<Muscle>,
    /// Prescribed kinematics or a skeleton.
    pub motion: Motion,
    /// OpenSim's path of the coordinate, `/jointset/<joint>/<coordinate>`: the `.sto` labels
    /// its value and speed `<path>/value` and `<path>/speed`, and a reserve actuator
    /// `/forceset/reserve_jointset_<joint>_<coordinate>`, as Moco does.
    pub coordinate: String,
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
    /// Control tracking (`[tracking]`), a goal beside the effort.
    pub tracking: Option<ControlTracking>,
    /// Solver settings.
    pub solver: SolverOptions,
}

/// The largest `initial_tendon_force` (normalised by F0) a muscle of a predictive problem may
/// start from; `initial_activation` lies in [0, 1].
pub const MAX_INITIAL_TENDON_FORCE: f64 = 5.0;

impl Problem {
    /// Checks every value, naming fields as dotted keys of the problem file.
    pub fn validate(&self) -> Result<()> {
        validate_coordinate(&self.coordinate)?;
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
                    format!(
                        "must lie within [0, 1], got [{}, {}]",
                        number(lower),
                        number(upper)
                    ),
                ));
            }
            if lower > upper {
                return Err(Error::invalid(
                    format!("{prefix}.excitation_bounds"),
                    format!(
                        "lower bound {} is above upper bound {}",
                        number(lower),
                        number(upper)
                    ),
                ));
            }
            muscle.model.validate(&format!("{prefix}.model"))?;
            match (&muscle.path, &self.motion) {
                (Some(path), Motion::Prescribed(_) | Motion::Skeleton { .. }) => {
                    path.validate(&format!("{prefix}.path"))?
                }
                (None, Motion::Model(_)) => {}
                (None, _) => return Err(Error::invalid(format!("{prefix}.path"), "is missing")),
                (Some(_), Motion::Model(_)) => {
                    return Err(Error::invalid(
                        format!("{prefix}.path"),
                        "an OpenSim model's muscles take their paths from the model",
                    ))
                }
            }
            muscle
                .activation
                .validate(&format!("{prefix}.activation"))?;
            for (s, &tau) in muscle.stage_time_constants.iter().enumerate() {
                require_positive(&format!("{prefix}.activation.time_constant[{s}]"), tau)?;
            }
        }
        if !(self.initial_time.is_finite() && self.final_time.is_finite())
            || self.final_time <= self.initial_time
        {
            return Err(Error::invalid(
                "mesh.final_time",
                format!(
                    "must be after mesh.initial_time = {} s, got {} s",
                    number(self.initial_time),
                    number(self.final_time)
                ),
            ));
        }
        magnitudes::check(self)?;
        if self.intervals == 0 {
            return Err(Error::invalid(
                "mesh.intervals",
                "must be at least 1, got 0",
            ));
        }
        let limit = self.solver.limits.mesh_intervals;
        if self.intervals > limit {
            return Err(Error::invalid(
                "mesh.intervals",
                format!(
                    "{} exceeds the limit of {limit} mesh intervals (the memory and time a \
                     solve needs grow with the mesh: `Limits::mesh_intervals`); {}",
                    self.intervals,
                    Limits::how_to_raise()
                ),
            ));
        }
        match self.objective {
            Objective::Effort { exponent } => {
                if !(exponent.is_finite() && exponent >= 1.0) {
                    return Err(Error::invalid(
                        "objective.exponent",
                        format!(
                            "must be ≥ 1 (the problem is convex only then), got {}",
                            number(exponent)
                        ),
                    ));
                }
            }
            Objective::ActivationSquared | Objective::MinMax { .. } => {}
        }
        if let Boundary::Fixed { activation } = self.boundary {
            crate::error::require_in_range("boundary.activation", activation, 0.0, 1.0)?;
        }
        if let Some(tracking) = &self.tracking {
            require_positive("tracking.weight", tracking.weight)?;
            if let Some(k) = tracking
                .controls
                .iter()
                .position(|c| c.muscle >= self.muscles.len())
            {
                return Err(Error::invalid(
                    format!("tracking.controls[{k}].muscle"),
                    "is not a muscle of the problem",
                ));
            }
            if matches!(self.motion, Motion::Skeleton { .. }) {
                return Err(Error::invalid(
                    "tracking",
                    "control tracking is for prescribed kinematics; a [skeleton] has none yet",
                ));
            }
        }
        match &self.motion {
            Motion::Prescribed(motion) => self.validate_prescribed(Some(motion))?,
            Motion::Model(_) => self.validate_prescribed(None)?,
            Motion::Skeleton {
                skeleton,
                free_final_time,
            } => self.validate_skeleton(skeleton, free_final_time.as_ref())?,
        }
        require_positive("solver.tolerance", self.solver.tolerance)?;
        if self.solver.max_iterations == 0 {
            return Err(Error::invalid(
                "solver.max_iterations",
                "must be at least 1",
            ));
        }
        self.solver.scp.validate("solver.scp")
    }

    /// What only prescribed kinematics need: of one joint (`joint`), or of an OpenSim model
    /// (`None`).
    fn validate_prescribed(&self, joint: Option<&PrescribedMotion>) -> Result<()> {
        for (i, muscle) in self.muscles.iter().enumerate() {
            for (key, value) in [
                ("initial_activation", muscle.initial_activation),
                ("initial_tendon_force", muscle.initial_tendon_force),
            ] {
                if value.is_some() {
                    return Err(Error::invalid(
                        format!("muscles[{i}].{key}"),
                        "per-muscle initial values belong to problems with a [skeleton]; with \
                         prescribed kinematics use [boundary] kind = \"fixed\", activation = …",
                    ));
                }
            }
        }
        if let Some(i) = self.muscles.iter().position(|m| !m.is_convex()) {
            self.validate_nonlinear(i)?;
        }
        if matches!(
            self.solver.initial_guess,
            Some(InitialGuess::Linear | InitialGuess::ForwardSimulation)
        ) {
            return Err(Error::invalid(
                "solver.initial_guess",
                "with prescribed kinematics the initial guess is \"convex\" (the default) or \
                 \"bounds-midpoint\"",
            ));
        }
        if let Some(reserve) = self.reserve {
            require_positive("reserve.optimal_moment", reserve.optimal_moment)?;
            require_positive("reserve.weight", reserve.weight)?;
        }
        let Some(motion) = joint else {
            return self.validate_model();
        };
        if let Some((k, rest, b)) = motion.passive_torque {
            for (key, v) in [("stiffness", k), ("rest_angle", rest), ("damping", b)] {
                if !v.is_finite() {
                    return Err(Error::invalid(
                        format!("joint.passive_torque.{key}"),
                        format!("must be finite, got {}", number(v)),
                    ));
                }
            }
        }
        if let RequiredMoment::Segment {
            inertia,
            gravity_moment,
            horizontal_angle,
        } = motion.required_moment
        {
            crate::error::require_non_negative("moment.inertia", inertia)?;
            if !(gravity_moment.is_finite() && horizontal_angle.is_finite()) {
                return Err(Error::invalid("moment", "gravity terms must be finite"));
            }
        }
        if let Trajectory::Spline(spline) = &motion.trajectory {
            check_covers(spline, self, "kinematics.file")?;
        }
        if let RequiredMoment::Table(spline) = &motion.required_moment {
            check_covers(spline, self, "moment.file")?;
        }
        Ok(())
    }

    /// What only an OpenSim model's motion needs: no joint-level reserve (the model's
    /// actuators play its part), muscles without joint paths, and actuators on the model's
    /// coordinates with positive forces and weights.
    fn validate_model(&self) -> Result<()> {
        let Motion::Model(model) = &self.motion else {
            return Ok(());
        };
        if self.reserve.is_some() {
            return Err(Error::invalid(
                "reserve",
                "an OpenSim model's reserves are set in [opensim] (reserves, residuals)",
            ));
        }
        if model.paths.muscle_names().len() != self.muscles.len() {
            return Err(Error::invalid(
                "opensim",
                format!(
                    "{} muscle paths for {} muscles",
                    model.paths.muscle_names().len(),
                    self.muscles.len()
                ),
            ));
        }
        for (k, actuator) in model.actuators.iter().enumerate() {
            let key = format!("opensim.actuators[{k}] ({})", actuator.label);
            if actuator.coordinate >= model.coordinates.len() {
                return Err(Error::invalid(
                    key,
                    "drives no free coordinate of the model",
                ));
            }
            require_positive(&format!("{key}.optimal_force"), actuator.optimal_force)?;
            require_positive(&format!("{key}.weight"), actuator.weight)?;
            if let Some([lower, upper]) = actuator.bounds {
                if lower.is_nan() || upper.is_nan() || lower > upper {
                    return Err(Error::invalid(
                        format!("{key}.bounds"),
                        format!("[{}, {}] is empty", number(lower), number(upper)),
                    ));
                }
            }
        }
        Ok(())
    }

    /// What only a skeleton needs (the skeleton's own values are checked by its model).
    fn validate_skeleton(&self, skeleton: &Skeleton, free: Option<&FreeFinalTime>) -> Result<()> {
        let unsupported = |key: &str, what: &str| {
            Err(Error::invalid(
                key,
                format!("{what} is not available for a problem with a [skeleton]"),
            ))
        };
        if self.initial_time != 0.0 {
            return unsupported("mesh.initial_time", "a start other than t = 0");
        }
        if self.reserve.is_some() {
            return unsupported("reserve", "a reserve actuator");
        }
        if self.boundary == Boundary::Periodic {
            return unsupported("boundary.kind", "a periodic boundary");
        }
        if self.boundary == Boundary::ExcitationEquilibrium {
            return unsupported(
                "boundary.kind",
                "\"excitation-equilibrium\" (give each muscle's initial_activation)",
            );
        }
        if self.objective != (Objective::Effort { exponent: 2.0 }) {
            return unsupported(
                "objective.kind",
                "an objective other than kind = \"effort\" with exponent = 2",
            );
        }
        if self.solver.initial_guess == Some(InitialGuess::Convex) {
            return unsupported("solver.initial_guess", "the convex initial guess");
        }
        for (i, muscle) in self.muscles.iter().enumerate() {
            if let Some(a) = muscle.initial_activation {
                crate::error::require_in_range(
                    &format!("muscles[{i}].initial_activation"),
                    a,
                    0.0,
                    1.0,
                )?;
            }
            if let Some(f) = muscle.initial_tendon_force {
                crate::error::require_in_range(
                    &format!("muscles[{i}].initial_tendon_force"),
                    f,
                    0.0,
                    MAX_INITIAL_TENDON_FORCE,
                )?;
            }
            if !muscle.joint_path()?.has_constant_moment_arm() {
                return Err(Error::invalid(
                    format!("muscles[{i}].path.kind"),
                    "a problem with a [skeleton] needs a path with a constant moment arm \
                     (kind = \"constant-moment-arm\" or \"linear\")",
                ));
            }
            check_longer_than_tendon(i, muscle, skeleton)?;
        }
        if let Some(free) = free {
            require_positive("free_final_time.lower", free.lower)?;
            require_positive("free_final_time.tolerance", free.tolerance)?;
            if !(free.upper > free.lower && free.upper.is_finite()) {
                return Err(Error::invalid(
                    "free_final_time.upper",
                    format!("must be finite and above lower = {}", number(free.lower)),
                ));
            }
            if !(free.weight >= 0.0 && free.weight.is_finite()) {
                return Err(Error::invalid(
                    "free_final_time.weight",
                    format!("must be finite and ≥ 0, not {}", number(free.weight)),
                ));
            }
            if !(free.lower..=free.upper).contains(&self.final_time) {
                return Err(Error::invalid(
                    "mesh.final_time",
                    format!(
                        "{} s lies outside free_final_time [{}, {}] s",
                        number(self.final_time),
                        number(free.lower),
                        number(free.upper)
                    ),
                ));
            }
        }
        skeleton.validate()
    }

    /// The prescribed motion, or an error naming what is missing.
    pub fn prescribed(&self) -> Result<&PrescribedMotion> {
        match &self.motion {
            Motion::Prescribed(motion) => Ok(motion),
            Motion::Model(_) => Err(Error::invalid(
                "opensim",
                "this problem moves an OpenSim model, not one joint",
            )),
            Motion::Skeleton { .. } => Err(Error::invalid(
                "kinematics",
                "this problem has a [skeleton], not prescribed kinematics",
            )),
        }
    }

    /// Whether some muscle makes the problem nonlinear (elastic tendon, asymmetric or
    /// De Groote activation, curvilinear h(ψ)): it is then solved by sequential convex
    /// programming (`docs/scp.md`).
    pub fn is_nonlinear(&self) -> bool {
        matches!(self.motion, Motion::Skeleton { .. })
            || self.muscles.iter().any(|m| !m.is_convex())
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
        // The trust region's branch handling is built on Hermite–Simpson's midpoints; smooth
        // nonlinear problems take either scheme.
        let switching = self.muscles.iter().find(|m| m.activation.has_switch());
        if let (Some(muscle), true) = (switching, self.scheme != Scheme::HermiteSimpson) {
            return Err(Error::invalid(
                "mesh.scheme",
                format!(
                    "muscle `{}` has switching (asymmetric Winters–Stark) activation, which \
                     musco solves with scheme = \"hermite-simpson\" only",
                    muscle.name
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
}

/// A skeleton's muscle must be longer than its tendon's slack length over the whole range of
/// the coordinate the solver may explore (its bounds): the fibre's projection
/// `l_MT − l_T ≤ l_MT − l_ts` is positive only there (the fibre geometry of eq. 3.5). The path
/// is linear in the coordinate (a constant moment arm, validated), so both bounds suffice.
fn check_longer_than_tendon(i: usize, muscle: &Muscle, skeleton: &Skeleton) -> Result<()> {
    let (key, bounds, unit) = match skeleton {
        Skeleton::Slider { position, .. } => ("skeleton.position", position, "m"),
        Skeleton::Hinge { angle, .. } => ("skeleton.angle", angle, "rad"),
    };
    let slack = muscle.model.tendon_slack_length;
    for (which, q) in [("lower", bounds.lower), ("upper", bounds.upper)] {
        let length = muscle.joint_path()?.length(q);
        if length.is_nan() || length <= slack {
            let n = number;
            return Err(Error::invalid(
                format!("muscles[{i}].model.tendon_slack_length"),
                format!(
                    "muscle `{}` at the {which} bound of {key} ({} {unit}) is {} m long \
                     (muscle-tendon length), not longer than its tendon slack length {} m, so \
                     it has no fibre there; shorten muscles[{i}].model.tendon_slack_length, \
                     lengthen muscles[{i}].path, or narrow {key}",
                    muscle.name,
                    n(q),
                    n(length),
                    n(slack)
                ),
            ));
        }
    }
    Ok(())
}

fn check_covers(spline: &CubicSpline, problem: &Problem, key: &str) -> Result<()> {
    let (first, last) = spline.range();
    if problem.initial_time < first - 1e-12 || problem.final_time > last + 1e-12 {
        return Err(Error::invalid(
            key,
            format!(
                "the table covers t = {} s to {} s but the mesh runs from {} s to {} s",
                number(first),
                number(last),
                number(problem.initial_time),
                number(problem.final_time)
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
                        number(ws.activation_time_constant),
                        number(ws.deactivation_time_constant)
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
