//! Direct collocation of the muscle-redundancy problem into one conic program
//! (`docs/transcription.md` has the derivations).
//!
//! With prescribed kinematics and rigid tendons, each muscle's force is affine in its
//! activation, `F_i = a_i(t)·q_i + p_i(t)` (eq. 3.5 with l and v known), and linear activation
//! dynamics (a chain of stages `τ_s·dx_s/dt = x_{s−1} − x_s`, x_0 = u, eq. 3.6 with τ_a = τ_d)
//! make every constraint affine.
//!
//! * **Trapezoidal** (one excitation per mesh interval): the first stage's trapezoidal defect
//!   `x_{k+1} − x_k = h/(2τ)·(2u_k − x_k − x_{k+1})` is solved for the excitation,
//!   `u_k = τ(x_{k+1} − x_k)/h + (x_k + x_{k+1})/2`, which is eliminated. The variables are the
//!   states at the nodes; a piecewise-constant excitation has no alternating null mode (the
//!   node-wise trapezoidal transcription only sees `u_k + u_{k+1}` and zig-zags). With
//!   τ/h ≥ ½ each state is a convex combination of its predecessor and its input, so bounds on
//!   the excitation imply the state bounds, which are dropped.
//! * **Hermite–Simpson** (separated form, Moco's `CasOCHermiteSimpson`): each stage is the C¹
//!   piecewise cubic with node values x_k and slopes x'_k; the midpoint defect
//!   `x_m = (x_k + x_{k+1})/2 + h/8·(x'_k − x'_{k+1})` defines x_m and the Simpson defect defines
//!   the midpoint slope `x'_m = 3(x_{k+1} − x_k)/(2h) − (x'_k + x'_{k+1})/4`. The first stage's
//!   node slopes are variables, so `u = x + τ·x'` at nodes and midpoints is eliminated; later
//!   stages' node slopes follow from their inputs and their midpoint equations are
//!   constraints.

use crate::error::{Error, Result};
use crate::ocp::problem::{
    Actuator, Boundary, Motion, Objective, PeakQuantity, PrescribedPoint, Problem,
};
use crate::ocp::transcription::hermite_simpson::{self, MIDPOINT, MIDPOINT_DEFECT, SIMPSON_DEFECT};
use crate::ocp::transcription::program::{ConicProgram, LinExpr, ProgramBuilder, Slot};
use crate::ocp::transcription::{solve_for, trapezoidal, Quantity, Scheme, Term};

/// Known quantities at the collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// Collocation times \[s\]: the N+1 nodes (trapezoidal) or the 2N+1 nodes and midpoints.
    pub times: Vec<f64>,
    /// Mesh interval h \[s\].
    pub interval: f64,
    /// Per coordinate of the balance.
    pub coordinates: Vec<CoordinateMesh>,
    /// Per muscle.
    pub muscles: Vec<MuscleMesh>,
    /// The coordinate actuators ([`Problem::actuators`]).
    pub actuators: Vec<Actuator>,
}

/// One coordinate's known quantities at the collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateMesh {
    /// OpenSim's path of the coordinate.
    pub label: String,
    /// An angle (true) or a translation.
    pub rotational: bool,
    /// q.
    pub value: Vec<f64>,
    /// q̇.
    pub speed: Vec<f64>,
    /// The generalized force the motion requires \[N·m or N\].
    pub required: Vec<f64>,
    /// Passive joint force \[N·m or N\].
    pub passive: Vec<f64>,
    /// Names of the muscle groups turning the coordinate towards larger and smaller values
    /// (from `[joint]`, or named after the coordinate), for diagnoses.
    pub groups: [String; 2],
}

/// One muscle's known quantities at the collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleMesh {
    /// (coordinate, r per point \[m or m/m\]) for every coordinate the muscle spans.
    pub moment_arms: Vec<(usize, Vec<f64>)>,
    /// l_MT \[m\].
    pub length: Vec<f64>,
    /// dl_MT/dt \[m/s\].
    pub velocity: Vec<f64>,
    /// Force at the unit's ends per unit activation, a_i \[N\].
    pub active_force: Vec<f64>,
    /// Force at zero activation (passive element, damping), p_i \[N\].
    pub passive_force: Vec<f64>,
}

impl MeshData {
    /// Evaluates kinematics, required forces and muscle coefficients on the problem's grid.
    pub fn new(problem: &Problem) -> Result<Self> {
        let n = problem.intervals;
        let duration = problem.final_time - problem.initial_time;
        let interval = duration / n as f64;
        let points = problem.scheme.point_count(n);
        let times = problem.scheme.times(n, problem.initial_time, duration);
        let groups = match &problem.motion {
            Motion::Prescribed(motion) => vec![motion.groups.clone()],
            _ => Vec::new(),
        };
        let mut coordinates: Vec<CoordinateMesh> = problem
            .coordinate_infos()
            .into_iter()
            .enumerate()
            .map(|(c, info)| {
                let name = info
                    .label
                    .rsplit('/')
                    .next()
                    .unwrap_or_default()
                    .to_string();
                CoordinateMesh {
                    groups: groups.get(c).cloned().unwrap_or_else(|| {
                        [
                            format!("muscles increasing {name}"),
                            format!("muscles decreasing {name}"),
                        ]
                    }),
                    label: info.label,
                    rotational: info.rotational,
                    value: Vec::with_capacity(points),
                    speed: Vec::with_capacity(points),
                    required: Vec::with_capacity(points),
                    passive: Vec::with_capacity(points),
                }
            })
            .collect();
        let mut muscles: Vec<MuscleMesh> = (0..problem.muscles.len())
            .map(|_| MuscleMesh {
                moment_arms: Vec::new(),
                length: Vec::with_capacity(points),
                velocity: Vec::with_capacity(points),
                active_force: Vec::with_capacity(points),
                passive_force: Vec::with_capacity(points),
            })
            .collect();
        let mut point = PrescribedPoint::default();
        for (j, &t) in times.iter().enumerate() {
            problem.prescribed_point_into(t, &mut point)?;
            for (mesh, c) in coordinates.iter_mut().zip(&point.coordinates) {
                mesh.value.push(c.value);
                mesh.speed.push(c.speed);
                mesh.required.push(c.required);
                mesh.passive.push(c.passive);
            }
            for (i, ((muscle, mesh), path)) in problem
                .muscles
                .iter()
                .zip(&mut muscles)
                .zip(&point.muscles)
                .enumerate()
            {
                let (length, velocity) = (path.length, path.velocity);
                let state = |q: f64| {
                    muscle
                        .model
                        .rigid_tendon_state(q, length, velocity)
                        .map_err(|e| {
                            let n = crate::error::number;
                            let (key, change) = match muscle.path {
                                Some(_) => (
                                    format!("muscles[{i}].path"),
                                    format!(
                                        "change muscles[{i}].path or \
                                         muscles[{i}].model.tendon_slack_length"
                                    ),
                                ),
                                None => (
                                    "opensim.model".to_string(),
                                    "check the muscle's tendon_slack_length and path in the \
                                     model against the motion"
                                        .to_string(),
                                ),
                            };
                            Error::invalid(
                                key,
                                format!(
                                    "muscle `{}` at t = {} s (muscle-tendon length {} m, tendon \
                                     slack length {} m): {e}; {change}",
                                    muscle.name,
                                    n(t),
                                    n(length),
                                    n(muscle.model.tendon_slack_length)
                                ),
                            )
                        })
                };
                let passive = state(0.0)?.forces.muscle_tendon_force;
                let full = state(1.0)?.forces.muscle_tendon_force;
                let active = full - passive;
                if !(active.is_finite() && passive.is_finite()) {
                    return Err(Error::NonFinite {
                        what: format!("the force of muscle `{}`", muscle.name),
                        time: t,
                    });
                }
                if j == 0 {
                    mesh.moment_arms = path
                        .moment_arms
                        .iter()
                        .map(|&(c, _)| (c, Vec::with_capacity(points)))
                        .collect();
                }
                for ((_, values), &(_, r)) in mesh.moment_arms.iter_mut().zip(&path.moment_arms) {
                    values.push(r);
                }
                mesh.length.push(length);
                mesh.velocity.push(velocity);
                mesh.active_force.push(active);
                mesh.passive_force.push(passive);
            }
        }
        Ok(Self {
            times,
            interval,
            coordinates,
            muscles,
            actuators: problem.actuators(),
        })
    }
}

/// Where each unknown of the transcription lives in the program's variable vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Scheme.
    pub scheme: Scheme,
    /// N.
    pub intervals: usize,
    /// h \[s\].
    pub interval: f64,
    /// `[muscle][stage][node]`.
    pub values: Vec<Vec<Vec<Slot>>>,
    /// Hermite–Simpson: the first stage's node slopes `[muscle][node]`.
    pub slopes: Vec<Vec<Slot>>,
    /// Stage time constants `[muscle][stage]`.
    pub time_constants: Vec<Vec<f64>>,
    /// Each actuator's control at each collocation point, `[actuator][point]`.
    pub actuators: Vec<Vec<usize>>,
    /// The peak of a min–max objective.
    pub peak: Option<usize>,
    /// Number of variables.
    pub variable_count: usize,
}

impl Layout {
    /// Number of collocation points.
    pub fn point_count(&self) -> usize {
        self.scheme.point_count(self.intervals)
    }

    /// Number of excitation values: one per interval (trapezoidal) or per point.
    pub fn excitation_count(&self) -> usize {
        match self.scheme {
            Scheme::Trapezoidal => self.intervals,
            Scheme::HermiteSimpson => 2 * self.intervals + 1,
        }
    }

    fn node(&self, muscle: usize, stage: usize, node: usize) -> LinExpr {
        LinExpr::slot(self.values[muscle][stage][node], 1.0)
    }

    /// Hermite–Simpson node slope of a stage.
    fn node_slope(&self, muscle: usize, stage: usize, node: usize) -> LinExpr {
        if stage == 0 {
            LinExpr::slot(self.slopes[muscle][node], 1.0)
        } else {
            let tau = self.time_constants[muscle][stage];
            LinExpr::combine(
                1.0 / tau,
                &self.node(muscle, stage - 1, node),
                -1.0 / tau,
                &self.node(muscle, stage, node),
            )
        }
    }

    /// Hermite–Simpson: a defect of interval `k` solved for its midpoint term `quantity`, as
    /// an expression in the node values and node slopes (the terms it leaves are at nodes).
    fn midpoint_from(
        &self,
        muscle: usize,
        stage: usize,
        k: usize,
        defect: usize,
        quantity: Quantity,
    ) -> LinExpr {
        let defects = hermite_simpson::defects(self.interval);
        let mut e = LinExpr::default();
        for term in solve_for(&defects[defect], quantity, MIDPOINT) {
            let node = k + term.point / hermite_simpson::STRIDE;
            let value = match term.quantity {
                Quantity::State => self.node(muscle, stage, node),
                Quantity::Rate => self.node_slope(muscle, stage, node),
            };
            e.add(&value, term.coefficient);
        }
        e
    }

    /// Hermite–Simpson midpoint slope of interval `k`, the Simpson defect solved for it:
    /// `3(x_{k+1} − x_k)/(2h) − (x'_k + x'_{k+1})/4`.
    fn midpoint_slope(&self, muscle: usize, stage: usize, k: usize) -> LinExpr {
        self.midpoint_from(muscle, stage, k, SIMPSON_DEFECT, Quantity::Rate)
    }

    /// A state at collocation point `point`; at a Hermite–Simpson midpoint, the midpoint defect
    /// solved for it: `(x_k + x_{k+1})/2 + h/8·(x'_k − x'_{k+1})`.
    pub fn state(&self, muscle: usize, stage: usize, point: usize) -> LinExpr {
        match self.scheme {
            Scheme::Trapezoidal => self.node(muscle, stage, point),
            Scheme::HermiteSimpson if point.is_multiple_of(2) => {
                self.node(muscle, stage, point / 2)
            }
            Scheme::HermiteSimpson => {
                self.midpoint_from(muscle, stage, point / 2, MIDPOINT_DEFECT, Quantity::State)
            }
        }
    }

    /// `defect` of interval `k` (on the mesh points, trapezoidal) for a later stage, with its
    /// linear dynamics `f = (x⁻ − x)/τ` substituted: `Σ (c_x − c_f/τ)·x + Σ (c_f/τ)·x⁻`.
    fn stage_defect(&self, muscle: usize, stage: usize, k: usize, defect: &[Term]) -> LinExpr {
        let tau = self.time_constants[muscle][stage];
        // The coefficient of the stage's own value at each point, in order of appearance.
        let mut own: Vec<(usize, f64)> = Vec::with_capacity(defect.len());
        for term in defect {
            let c = match term.quantity {
                Quantity::State => term.coefficient,
                Quantity::Rate => -term.coefficient / tau,
            };
            match own.iter_mut().find(|(point, _)| *point == term.point) {
                Some((_, total)) => *total += c,
                None => own.push((term.point, c)),
            }
        }
        let mut e = LinExpr::default();
        for (point, c) in own {
            e.add(&self.node(muscle, stage, k + point), c);
        }
        for term in defect.iter().filter(|t| t.quantity == Quantity::Rate) {
            e.add(
                &self.node(muscle, stage - 1, k + term.point),
                term.coefficient / tau,
            );
        }
        e
    }

    /// The activation (last stage) at a collocation point.
    pub fn activation(&self, muscle: usize, point: usize) -> LinExpr {
        self.state(muscle, self.time_constants[muscle].len() - 1, point)
    }

    /// Excitation number `index` (an interval, or a collocation point).
    pub fn excitation(&self, muscle: usize, index: usize) -> LinExpr {
        let tau = self.time_constants[muscle][0];
        match self.scheme {
            Scheme::Trapezoidal => {
                let h = self.interval;
                LinExpr::combine(
                    0.5 + tau / h,
                    &self.node(muscle, 0, index + 1),
                    0.5 - tau / h,
                    &self.node(muscle, 0, index),
                )
            }
            Scheme::HermiteSimpson => {
                let slope = if index.is_multiple_of(2) {
                    self.node_slope(muscle, 0, index / 2)
                } else {
                    self.midpoint_slope(muscle, 0, index / 2)
                };
                let mut e = self.state(muscle, 0, index);
                e.add(&slope, tau);
                e
            }
        }
    }

    /// Quadrature weights of the collocation points: trapezoid or Simpson.
    pub fn point_weights(&self) -> Vec<f64> {
        self.scheme
            .quadrature_weights(self.intervals, self.interval)
    }

    /// Times of the excitation values: the interval midpoints (trapezoidal) or the
    /// collocation points `times`.
    pub fn excitation_times(&self, times: &[f64]) -> Vec<f64> {
        match self.scheme {
            Scheme::Trapezoidal => times.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect(),
            Scheme::HermiteSimpson => times.to_vec(),
        }
    }

    /// Quadrature weights of the excitation values: h per interval (exact for a
    /// piecewise-constant excitation), or Simpson's.
    pub fn excitation_weights(&self) -> Vec<f64> {
        match self.scheme {
            Scheme::Trapezoidal => vec![self.interval; self.intervals],
            Scheme::HermiteSimpson => self.point_weights(),
        }
    }
}

/// Transcribes the problem into a conic program.
pub fn transcribe(problem: &Problem, data: &MeshData) -> (ConicProgram, Layout) {
    let n = problem.intervals;
    let h = data.interval;
    let duration = problem.final_time - problem.initial_time;
    let mut builder = ProgramBuilder::new(1.0 / duration);
    let muscle_count = problem.muscles.len();

    // Variables: states at the nodes (node N shared with node 0 when periodic, node 0 fixed
    // for a fixed start), first-stage slopes (Hermite–Simpson), reserve, peak.
    // Time-major numbering (node by node) keeps coupled variables close together.
    let hermite_simpson = problem.scheme == Scheme::HermiteSimpson;
    let mut values: Vec<Vec<Vec<Slot>>> = problem
        .muscles
        .iter()
        .map(|m| vec![Vec::with_capacity(n + 1); m.stage_time_constants.len()])
        .collect();
    let mut slopes: Vec<Vec<Slot>> = vec![Vec::new(); muscle_count];
    for k in 0..=n {
        for i in 0..muscle_count {
            for s in 0..values[i].len() {
                let slot = match (problem.boundary, k) {
                    (Boundary::Fixed { activation }, 0) => Slot::Fixed(activation),
                    (Boundary::Periodic, k) if k == n => values[i][s][0],
                    _ => Slot::Var(builder.variable()),
                };
                values[i][s].push(slot);
            }
            // Periodicity binds the states only: with the moment balance forcing the
            // activations at every point, a periodic excitation as well would over-determine
            // the node slopes.
            if hermite_simpson {
                slopes[i].push(Slot::Var(builder.variable()));
            }
        }
    }
    let points = data.times.len();
    let actuators: Vec<Vec<usize>> = data
        .actuators
        .iter()
        .map(|_| (0..points).map(|_| builder.variable()).collect())
        .collect();
    let peak = match problem.objective {
        Objective::MinMax { .. } => Some(builder.variable()),
        _ => None,
    };
    let layout = Layout {
        scheme: problem.scheme,
        intervals: n,
        interval: h,
        values,
        slopes,
        time_constants: problem
            .muscles
            .iter()
            .map(|m| m.stage_time_constants.clone())
            .collect(),
        actuators,
        peak,
        variable_count: builder.variable_count(),
    };

    // The balance of every coordinate c at every collocation point:
    // Σ_i r_ic·(a_i·q_i + p_i) + τ_passive,c + Σ_k F_opt,k·u_k = τ_c.
    for j in 0..points {
        let mut rows: Vec<LinExpr> = data
            .coordinates
            .iter()
            .map(|c| LinExpr::constant(c.passive[j] - c.required[j]))
            .collect();
        for (i, mesh) in data.muscles.iter().enumerate() {
            let activation = layout.activation(i, j);
            for (c, r) in &mesh.moment_arms {
                rows[*c].add(&activation, r[j] * mesh.active_force[j]);
                rows[*c].constant += r[j] * mesh.passive_force[j];
            }
        }
        for (actuator, controls) in data.actuators.iter().zip(&layout.actuators) {
            rows[actuator.coordinate].add_slot(Slot::Var(controls[j]), actuator.optimal_force);
        }
        for e in rows {
            builder.equal_zero(e);
        }
    }

    // Dynamics of the later stages.
    let trapezoidal_defect = trapezoidal::defect(h);
    for (i, taus) in layout.time_constants.iter().enumerate() {
        for (s, &tau) in taus.iter().enumerate().skip(1) {
            for k in 0..n {
                let e = match problem.scheme {
                    Scheme::Trapezoidal => {
                        // x_{k+1} − x_k − h/(2τ)·(x⁻_k + x⁻_{k+1} − x_k − x_{k+1}) = 0
                        layout.stage_defect(i, s, k, &trapezoidal_defect)
                    }
                    Scheme::HermiteSimpson => {
                        // x⁻_m − x_m − τ·x'_m = 0
                        let m = 2 * k + 1;
                        let mut e = layout.state(i, s - 1, m);
                        e.add(&layout.state(i, s, m), -1.0);
                        e.add(&layout.midpoint_slope(i, s, k), -tau);
                        e
                    }
                };
                builder.equal_zero(e);
            }
        }
    }

    // Every state starts in equilibrium with the first excitation: x_s(0) = u(0).
    if problem.boundary == Boundary::ExcitationEquilibrium {
        for (i, taus) in layout.time_constants.iter().enumerate() {
            let first = layout.excitation(i, 0);
            for s in 0..taus.len() {
                let mut e = layout.state(i, s, 0);
                e.add(&first, -1.0);
                builder.equal_zero(e);
            }
        }
    }

    // Bounds.
    for (i, muscle) in problem.muscles.iter().enumerate() {
        let [lower, upper] = muscle.excitation_bounds;
        for e in 0..layout.excitation_count() {
            builder.between(&layout.excitation(i, e), lower, upper);
        }
        for (s, &tau) in muscle.stage_time_constants.iter().enumerate() {
            match problem.scheme {
                Scheme::Trapezoidal if tau / h >= 0.5 => {
                    // Implied by the excitation bounds except for a free start.
                    if problem.boundary == Boundary::Free {
                        let [lower, upper] = muscle.activation_bounds;
                        builder.between(&layout.node(i, s, 0), lower, upper);
                    }
                }
                _ => {
                    for j in 0..points {
                        let [lower, upper] = muscle.activation_bounds;
                        builder.between(&layout.state(i, s, j), lower, upper);
                    }
                }
            }
        }
    }

    // Objective.
    let point_weights = layout.point_weights();
    let excitation_weights = layout.excitation_weights();
    match problem.objective {
        Objective::Effort { exponent } => {
            for (i, muscle) in problem.muscles.iter().enumerate() {
                for (e, &w) in excitation_weights.iter().enumerate() {
                    let u = layout.excitation(i, e);
                    let weight = muscle.weight * w;
                    if exponent == 2.0 {
                        builder.add_square(u, weight);
                    } else if exponent == 1.0 {
                        builder.add_linear(&u, weight);
                    } else {
                        // t ≥ u^p ⇔ (t, 1, u) in the power cone with α = 1/p.
                        let t = builder.variable();
                        let epigraph = LinExpr::slot(Slot::Var(t), 1.0);
                        builder.add_linear(&epigraph, weight);
                        builder.power_cone(1.0 / exponent, [epigraph, LinExpr::constant(1.0), u]);
                    }
                }
            }
        }
        Objective::ActivationSquared => {
            for (i, muscle) in problem.muscles.iter().enumerate() {
                for (j, &w) in point_weights.iter().enumerate() {
                    builder.add_square(layout.activation(i, j), muscle.weight * w);
                }
            }
        }
        Objective::MinMax { quantity } => {
            let peak = Slot::Var(layout.peak.unwrap_or_default());
            for (i, muscle) in problem.muscles.iter().enumerate() {
                let count = match quantity {
                    PeakQuantity::Activation => points,
                    PeakQuantity::Excitation => layout.excitation_count(),
                };
                for j in 0..count {
                    let x = match quantity {
                        PeakQuantity::Activation => layout.activation(i, j),
                        PeakQuantity::Excitation => layout.excitation(i, j),
                    };
                    let mut e = LinExpr::default();
                    e.add(&x, muscle.weight);
                    e.add_slot(peak, -1.0);
                    builder.at_most_zero(e);
                }
            }
            builder.add_linear(&LinExpr::slot(peak, 1.0), 1.0);
        }
    }
    // Control tracking: w·Σ_e w_e (u_e − s·r(t_e))² over the tracked excitations.
    if let Some(tracking) = &problem.tracking {
        let times = layout.excitation_times(&data.times);
        for control in &tracking.controls {
            for (e, &w) in excitation_weights.iter().enumerate() {
                let mut u = layout.excitation(control.muscle, e);
                u.constant -= control.target(times[e]);
                builder.add_square(u, tracking.weight * w);
            }
        }
    }
    for (actuator, controls) in data.actuators.iter().zip(&layout.actuators) {
        for (&u, &w) in controls.iter().zip(&point_weights) {
            let control = LinExpr::slot(Slot::Var(u), 1.0);
            if let Some([lower, upper]) = actuator.bounds {
                builder.between(&control, lower, upper);
            }
            builder.add_square(control, actuator.weight * w);
        }
    }
    let layout = Layout {
        variable_count: builder.variable_count(),
        ..layout
    };
    (builder.build(), layout)
}
