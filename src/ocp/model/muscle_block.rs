//! Per-muscle variables and rows shared by the SCP models ([`crate::ocp::model::predictive`],
//! [`crate::ocp::model::prescribed`]): a [`MuscleBlock`] lays out one muscle's activation
//! states, its elastic tendon's normalised force f̃_T, its excitation and tendon-force rate ḟ_T
//! and its tendon-equilibrium path row, and reports their bounds, weights, scales, labels,
//! Jacobian pattern and values. The activation states carry their exact partials — Winters &
//! Stark (1985) (eq. 3.6, with the switch of τ_a ≠ τ_d), De Groote et al. (2016), first order —
//! and the tendon row is the implicit equilibrium of De Groote et al. (2016)
//! ([`crate::muscle::HillTypeMuscle::tendon_equilibrium`]) with ḟ_T a control.

use crate::error::Result;
use crate::muscle::{ActivationDynamics, ActiveStateRelation, TendonCompliance};
use crate::ocp::model::{JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::problem::Muscle;

/// Bound of the tendon-force rate control ḟ_T \[1/s\] (Moco's default).
pub(crate) const TENDON_FORCE_RATE_BOUND: f64 = 1000.0;
/// Bounds of the normalised tendon force f̃_T (Moco's default).
pub(crate) const TENDON_FORCE_BOUNDS: [f64; 2] = [0.0, 5.0];
/// Typical magnitude of ḟ_T \[1/s\]: bounded by ±1000/s, it lives near O(1–10)/s.
const TENDON_FORCE_RATE_SCALE: f64 = 10.0;

/// Indices into a model's states, controls and path rows: where a list of muscles starts, or
/// the next free ones after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Indices {
    /// A state index.
    pub state: usize,
    /// A control index.
    pub control: usize,
    /// A path-row index (0 is the first path row g, not a dynamics row).
    pub path: usize,
}

/// Where one muscle's variables and rows sit: its activation states, then (elastic tendon) f̃_T
/// among the states; its excitation, then (elastic tendon) ḟ_T among the controls; (elastic
/// tendon) its tendon-equilibrium row among the path rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MuscleBlock {
    /// The activation states and the excitation's column.
    pub activation: ActivationBlock,
    /// State index of f̃_T (elastic tendon).
    pub tendon_state: Option<usize>,
    /// Control index of the excitation.
    pub excitation: usize,
    /// Control index of ḟ_T (elastic tendon).
    pub tendon_rate: Option<usize>,
    /// Path-row index of the tendon equilibrium (elastic tendon).
    pub tendon_path: Option<usize>,
    /// The model's number of states (where the controls' columns of `[x; u]` start).
    state_count: usize,
    /// Columns of `[x; u]` the muscle–tendon length or velocity depends on, in the order of
    /// [`MusclePoint::path_partials`].
    path_columns: &'static [usize],
}

/// Lays out `muscles` one after another from the indices `first`, and returns their blocks and
/// the next free indices. The muscles' states end the model's state vector (the controls'
/// columns of `[x; u]` start after them); `path_columns` are the columns of `[x; u]` every
/// muscle's length or velocity depends on (none where they are known functions of time).
pub(crate) fn lay_out(
    muscles: &[Muscle],
    first: Indices,
    path_columns: &'static [usize],
) -> (Vec<MuscleBlock>, Indices) {
    let elastic = |m: &Muscle| m.model.tendon == TendonCompliance::Elastic;
    let state_count = muscles.iter().fold(first.state, |state, m| {
        state + m.activation.state_count() + usize::from(elastic(m))
    });
    let mut next = first;
    let blocks = muscles
        .iter()
        .map(|muscle| {
            let states = muscle.activation.state_count();
            let elastic = elastic(muscle);
            let block = MuscleBlock {
                activation: ActivationBlock {
                    first_state: next.state,
                    states,
                    excitation_column: state_count + next.control,
                },
                tendon_state: elastic.then_some(next.state + states),
                excitation: next.control,
                tendon_rate: elastic.then_some(next.control + 1),
                tendon_path: elastic.then_some(next.path),
                state_count,
                path_columns,
            };
            next.state += states + usize::from(elastic);
            next.control += 1 + usize::from(elastic);
            next.path += usize::from(elastic);
            block
        })
        .collect();
    (blocks, next)
}

/// The partials of a muscle–tendon length l_MT and lengthening velocity v_MT with respect to
/// one variable of the model; `None` where structurally zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PathPartial {
    /// ∂l_MT/∂z.
    pub length: Option<f64>,
    /// ∂v_MT/∂z.
    pub velocity: Option<f64>,
}

impl PathPartial {
    /// The chain rule ∂r/∂z = ∂r/∂l_MT·∂l_MT/∂z + ∂r/∂v_MT·∂v_MT/∂z, without the structural
    /// zeros.
    fn chain(&self, d_length: f64, d_velocity: f64) -> f64 {
        match (self.length, self.velocity) {
            (Some(l), Some(v)) => d_length * l + d_velocity * v,
            (Some(l), None) => d_length * l,
            (None, Some(v)) => d_velocity * v,
            (None, None) => 0.0,
        }
    }
}

/// One muscle at one point, as [`MuscleBlock::evaluate`] needs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MusclePoint<'a> {
    /// The point's states.
    pub x: &'a [f64],
    /// The point's controls.
    pub u: &'a [f64],
    /// The activation and its derivative with respect to the last activation state
    /// ([`MuscleBlock::activation`]).
    pub activation: (f64, f64),
    /// Muscle–tendon length l_MT \[m\].
    pub length: f64,
    /// Muscle–tendon lengthening velocity v_MT \[m/s\].
    pub velocity: f64,
    /// Partials of l_MT and v_MT with respect to the block's path columns, in their order.
    pub path_partials: &'a [PathPartial],
}

/// The Winters–Stark branches of one evaluation: held at given modes (consumed in muscle
/// order, one per switching activation) or taken from the states.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Modes<'a> {
    held: Option<&'a [bool]>,
    next: usize,
}

impl<'a> Modes<'a> {
    /// The branches `held` (one per switching activation, in muscle order), or, with `None`,
    /// the ones the states are on.
    pub fn new(held: Option<&'a [bool]>) -> Self {
        Self { held, next: 0 }
    }
}

impl MuscleBlock {
    /// The state the muscle's force depends on: f̃_T with an elastic tendon, else the last
    /// activation state.
    pub fn force_column(&self) -> usize {
        self.tendon_state.unwrap_or(self.activation.last_state())
    }

    /// The activation q and its derivative with respect to the last activation state
    /// ([`ActivationBlock::activation`]).
    pub fn activation(&self, muscle: &Muscle, x: &[f64]) -> (f64, f64) {
        self.activation.activation(&muscle.activation, x)
    }

    /// Appends the states' bounds: activation states in \[0, 1\] starting at
    /// `initial_activation`, f̃_T in [`TENDON_FORCE_BOUNDS`] starting at `initial_tendon_force`.
    pub fn state_info(
        &self,
        muscle: &Muscle,
        initial_activation: Option<f64>,
        initial_tendon_force: Option<f64>,
        out: &mut Vec<VariableInfo>,
    ) {
        for _ in 0..self.activation.states {
            let [lower, upper] = muscle.activation_bounds;
            let mut info = VariableInfo::bounded(lower, upper);
            info.initial = initial_activation;
            out.push(info);
        }
        if self.tendon_state.is_some() {
            let [lower, upper] = TENDON_FORCE_BOUNDS;
            let mut info = VariableInfo::bounded(lower, upper);
            info.initial = initial_tendon_force;
            out.push(info);
        }
    }

    /// Appends the controls' bounds: the excitation bounds, ḟ_T in ±`rate_bound` starting at
    /// `initial_rate`.
    pub fn control_info(
        &self,
        muscle: &Muscle,
        rate_bound: f64,
        initial_rate: Option<f64>,
        out: &mut Vec<VariableInfo>,
    ) {
        let [lower, upper] = muscle.excitation_bounds;
        out.push(VariableInfo::bounded(lower, upper));
        if self.tendon_rate.is_some() {
            let mut rate = VariableInfo::bounded(-rate_bound, rate_bound);
            rate.initial = initial_rate;
            out.push(rate);
        }
    }

    /// Appends the controls' effort weights: the muscle's weight, 0 for ḟ_T.
    pub fn control_weights(&self, muscle: &Muscle, out: &mut Vec<f64>) {
        out.push(muscle.weight);
        if self.tendon_rate.is_some() {
            out.push(0.0);
        }
    }

    /// Appends the controls' typical magnitudes: 1 for the excitation, 10/s for ḟ_T.
    pub fn control_scales(&self, out: &mut Vec<f64>) {
        out.push(1.0);
        if self.tendon_rate.is_some() {
            out.push(TENDON_FORCE_RATE_SCALE);
        }
    }

    /// Appends Moco's state labels: the activation states (the last one, q of eq. 3.5, as
    /// `activation`) and `normalized_tendon_force`.
    pub fn state_labels(&self, muscle: &Muscle, out: &mut Vec<String>) {
        out.extend(state_labels(
            &muscle.name,
            muscle.activation.state_names(),
            self.tendon_state.is_some(),
        ));
    }

    /// Appends Moco's control labels: the excitation and the tendon-force derivative.
    pub fn control_labels(&self, muscle: &Muscle, out: &mut Vec<String>) {
        out.push(excitation_label(&muscle.name));
        if self.tendon_rate.is_some() {
            out.push(tendon_force_derivative_label(&muscle.name));
        }
    }

    /// Appends the Jacobian entries of the block's rows in the order of
    /// [`MuscleBlock::evaluate`]: the activation dynamics ([`ActivationBlock::pattern`]),
    /// d f̃_T/dt = ḟ_T, and the tendon equilibrium's dependence on the path columns, q, f̃_T
    /// and ḟ_T.
    pub fn pattern(&self, out: &mut Vec<JacobianEntry>) {
        let nx = self.state_count;
        self.activation.pattern(out);
        if let (Some(s), Some(rate), Some(p)) =
            (self.tendon_state, self.tendon_rate, self.tendon_path)
        {
            out.push(JacobianEntry {
                row: s,
                column: nx + rate,
            });
            let columns = [self.activation.last_state(), s, nx + rate];
            out.extend(
                self.path_columns
                    .iter()
                    .chain(&columns)
                    .map(|&column| JacobianEntry {
                        row: nx + p,
                        column,
                    }),
            );
        }
    }

    /// The columns of `[x; u]` of the muscle's own variables: its activation states, f̃_T
    /// (elastic tendon), its excitation and ḟ_T (elastic tendon).
    pub fn own_columns(&self) -> Vec<usize> {
        let mut columns: Vec<usize> =
            (self.activation.first_state..=self.activation.last_state()).collect();
        columns.extend(self.tendon_state);
        columns.push(self.activation.excitation_column);
        columns.extend(self.tendon_rate.map(|rate| self.state_count + rate));
        columns
    }

    /// Appends the pairs (a, b), a ≤ b, of `[x; u]` on which the block's rows can have
    /// curvature: every pair among the muscle's own columns ([`MuscleBlock::own_columns`]) and
    /// the path columns its length and velocity depend on. The block's rows (activation
    /// dynamics, d f̃_T/dt = ḟ_T, the tendon equilibrium) and its force depend on nothing
    /// else, so the pairs of two different muscles' own columns are zero.
    pub fn hessian_pattern(&self, out: &mut Vec<(usize, usize)>) {
        let mut columns = self.path_columns.to_vec();
        columns.extend(self.own_columns());
        for (i, &a) in columns.iter().enumerate() {
            for &b in &columns[i..] {
                out.push((a.min(b), a.max(b)));
            }
        }
    }

    /// Whether [`MuscleBlock::lagrangian_hessian`] gives the block's curvature: wherever q is
    /// the last activation state itself — De Groote and first-order activation, and
    /// Winters–Stark's with the linear active-state relation h(ψ) = ψ, whose two stages are
    /// linear on each branch (eq. 3.6) and so have no curvature.
    pub fn has_closed_form_hessian(muscle: &Muscle) -> bool {
        match muscle.activation {
            ActivationDynamics::DeGroote2016(_) | ActivationDynamics::FirstOrder(_) => true,
            ActivationDynamics::WintersStark(ws) => ws.active_state == ActiveStateRelation::Linear,
        }
    }

    /// Appends the exact curvature of the block's rows at `point` (entries (a, b, value), a ≤ b,
    /// of `[x; u]`; repeated pairs add up), for the multipliers `dynamics_weights` of the
    /// states' rates and `path_weights` of the path rows: De Groote's activation dynamics in
    /// (e, a) ([`crate::muscle::DeGrooteActivation::second_partials`]) and the elastic
    /// tendon's equilibrium in (a, f̃_T, ḟ_T, l_MT, v_MT)
    /// ([`crate::muscle::HillTypeMuscle::tendon_equilibrium_hessian`]), carried to the path
    /// columns by the chain rule — l_MT and v_MT affine in them (constant moment arms), so only
    /// their first partials enter. Only where [`MuscleBlock::has_closed_form_hessian`].
    pub fn lagrangian_hessian(
        &self,
        muscle: &Muscle,
        point: &MusclePoint,
        dynamics_weights: &[f64],
        path_weights: &[f64],
        out: &mut Vec<(usize, usize, f64)>,
    ) -> Result<()> {
        let (x, u) = (point.x, point.u);
        let state = self.activation.last_state();
        if let ActivationDynamics::DeGroote2016(dg) = &muscle.activation {
            let weight = dynamics_weights[state];
            if weight != 0.0 {
                let column = self.activation.excitation_column;
                let [ee, ea, aa] = dg.second_partials(u[self.excitation], x[state]);
                out.extend([
                    (state, state, weight * aa),
                    (state, column, weight * ea),
                    (column, column, weight * ee),
                ]);
            }
        }
        let (Some(s), Some(rate), Some(p)) =
            (self.tendon_state, self.tendon_rate, self.tendon_path)
        else {
            return Ok(());
        };
        let weight = path_weights[p];
        if weight == 0.0 {
            return Ok(());
        }
        let h = muscle.model.tendon_equilibrium_hessian(
            point.activation.0,
            x[s],
            u[rate],
            point.length,
            point.velocity,
        )?;
        // Each of (q, f̃_T, ḟ_T, l_MT, v_MT) as (column, ∂/∂column) of `[x; u]`.
        let mut columns: [Vec<(usize, f64)>; 5] = [
            vec![(state, 1.0)],
            vec![(s, 1.0)],
            vec![(self.state_count + rate, 1.0)],
            Vec::new(),
            Vec::new(),
        ];
        for (&column, partial) in self.path_columns.iter().zip(point.path_partials) {
            columns[3].extend(partial.length.map(|d| (column, d)));
            columns[4].extend(partial.velocity.map(|d| (column, d)));
        }
        // Jᵀ·H·J on the upper triangle (each pair below it is the mirror of one above).
        for (i, row) in h.iter().enumerate() {
            for (k, &value) in row.iter().enumerate() {
                if value == 0.0 {
                    continue;
                }
                for &(a, da) in &columns[i] {
                    for &(b, db) in &columns[k] {
                        if a <= b {
                            out.push((a, b, weight * value * da * db));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The switching function of a Winters–Stark activation with τ_a ≠ τ_d
    /// ([`ActivationBlock::switching_function`]).
    pub fn switching_function(&self, muscle: &Muscle) -> Option<Vec<(usize, f64)>> {
        self.activation.switching_function(&muscle.activation)
    }

    /// The branch the activation states in `x` are on (`None` without a switch).
    pub fn mode(&self, muscle: &Muscle, x: &[f64]) -> Option<bool> {
        muscle.activation.branch(self.activation.state_values(x))
    }

    /// Writes the block's rows at `point` into `out` — the activation states' time derivatives
    /// on the branch `modes` gives, d f̃_T/dt = ḟ_T, and the tendon-equilibrium residual of De
    /// Groote et al. (2016) ([`crate::muscle::HillTypeMuscle::tendon_equilibrium`]) — and
    /// appends their partials to `jacobian` in the order of [`MuscleBlock::pattern`].
    pub fn evaluate(
        &self,
        muscle: &Muscle,
        point: &MusclePoint,
        modes: &mut Modes,
        out: &mut PointEvaluation,
        jacobian: &mut Vec<f64>,
    ) -> Result<()> {
        let (x, u) = (point.x, point.u);
        let (activation, activation_slope) = point.activation;
        let branch = self.activation.branch(&muscle.activation, x, modes);
        self.activation.evaluate(
            &muscle.activation,
            x,
            u[self.excitation],
            branch,
            &mut out.dynamics,
            jacobian,
        );
        if let (Some(s), Some(rate), Some(p)) =
            (self.tendon_state, self.tendon_rate, self.tendon_path)
        {
            out.dynamics[s] = u[rate];
            jacobian.push(1.0);
            let e = muscle.model.tendon_equilibrium(
                activation,
                x[s],
                u[rate],
                point.length,
                point.velocity,
            )?;
            out.path[p] = e.residual;
            jacobian.extend(
                point
                    .path_partials
                    .iter()
                    .map(|d| d.chain(e.d_muscle_tendon_length, e.d_muscle_tendon_velocity)),
            );
            jacobian.extend([
                e.d_activation * activation_slope,
                e.d_tendon_force,
                e.d_tendon_force_rate,
            ]);
        }
        Ok(())
    }
}

/// The [`ContinuousModel`](crate::ocp::model::ContinuousModel) methods of a model whose only
/// switches are its muscles' Winters–Stark activations (eq. 3.6, with τ_a ≠ τ_d), inside its
/// `impl ContinuousModel` block: `evaluate` and `evaluate_in_modes` call the model's
/// `evaluate_on_branches(t, x, u, modes, out)` with the branches the states are on or the ones
/// held; `switching_functions` and `modes` are those of the muscles `self.<path>`, laid out in
/// `self.layout`.
macro_rules! muscle_switching_methods {
    ($($muscles:ident).+) => {
        fn evaluate(
            &self,
            t: f64,
            x: &[f64],
            u: &[f64],
            out: &mut $crate::ocp::model::PointEvaluation,
        ) -> $crate::error::Result<()> {
            let modes = $crate::ocp::model::muscle_block::Modes::new(None);
            self.evaluate_on_branches(t, x, u, modes, out)
        }

        fn switching_functions(&self) -> Vec<Vec<(usize, f64)>> {
            self.$($muscles).+
                .iter()
                .zip(&self.layout)
                .filter_map(|(muscle, l)| l.switching_function(muscle))
                .collect()
        }

        fn modes(&self, x: &[f64]) -> Vec<bool> {
            self.$($muscles).+
                .iter()
                .zip(&self.layout)
                .filter_map(|(muscle, l)| l.mode(muscle, x))
                .collect()
        }

        fn evaluate_in_modes(
            &self,
            t: f64,
            x: &[f64],
            u: &[f64],
            modes: &[bool],
            out: &mut $crate::ocp::model::PointEvaluation,
        ) -> $crate::error::Result<()> {
            let modes = $crate::ocp::model::muscle_block::Modes::new(Some(modes));
            self.evaluate_on_branches(t, x, u, modes, out)
        }
    };
}
pub(crate) use muscle_switching_methods;

/// Where one muscle's activation states and excitation sit in a point's `[x; u]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ActivationBlock {
    /// Index of the first activation state.
    pub first_state: usize,
    /// Number of activation states.
    pub states: usize,
    /// Column of the excitation in `[x; u]`.
    pub excitation_column: usize,
}

impl ActivationBlock {
    /// The activation states in `x`.
    pub fn state_values<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[self.first_state..self.first_state + self.states]
    }

    /// Index of the last activation state (the one the force depends on).
    pub fn last_state(&self) -> usize {
        self.first_state + self.states - 1
    }

    /// The Jacobian entries of the block's dynamics rows, in the order of
    /// [`ActivationBlock::evaluate`].
    pub fn pattern(&self, out: &mut Vec<JacobianEntry>) {
        for a in 0..self.states {
            let row = self.first_state + a;
            for b in 0..self.states {
                out.push(JacobianEntry {
                    row,
                    column: self.first_state + b,
                });
            }
            if a == 0 {
                out.push(JacobianEntry {
                    row,
                    column: self.excitation_column,
                });
            }
        }
    }

    /// The activation q (h(ψ) for Winters–Stark, eq. 3.6; the state itself otherwise) and its
    /// derivative with respect to the last activation state.
    pub fn activation(&self, dynamics: &ActivationDynamics, x: &[f64]) -> (f64, f64) {
        let states = self.state_values(x);
        let slope = match dynamics {
            ActivationDynamics::WintersStark(ws) => ws.active_state.derivative(states[1]),
            _ => 1.0,
        };
        (dynamics.activation(states), slope)
    }

    /// The switching function N_a − ψ of a Winters–Stark activation with τ_a ≠ τ_d (eq. 3.6),
    /// as (column, coefficient); `None` for dynamics without a switch.
    pub fn switching_function(&self, dynamics: &ActivationDynamics) -> Option<Vec<(usize, f64)>> {
        dynamics
            .branch(&[0.0, 0.0])
            .map(|_| vec![(self.first_state, 1.0), (self.first_state + 1, -1.0)])
    }

    /// The branch of a switching activation: the next of the held `modes` (which advance) when
    /// they are held, else the one the states are on; `None` without a switch.
    pub fn branch(
        &self,
        dynamics: &ActivationDynamics,
        x: &[f64],
        modes: &mut Modes,
    ) -> Option<bool> {
        match (modes.held, dynamics.branch(self.state_values(x))) {
            (Some(held), Some(_)) => {
                modes.next += 1;
                Some(held[modes.next - 1])
            }
            (_, own) => own,
        }
    }

    /// Writes the activation states' time derivatives into `derivatives` (indexed like x) and
    /// appends their partials to `jacobian` in the order of [`ActivationBlock::pattern`].
    pub fn evaluate(
        &self,
        dynamics: &ActivationDynamics,
        x: &[f64],
        excitation: f64,
        branch: Option<bool>,
        derivatives: &mut [f64],
        jacobian: &mut Vec<f64>,
    ) {
        let states = self.state_values(x);
        let (values, partials) = activation_partials(dynamics, excitation, states, branch);
        derivatives[self.first_state..self.first_state + self.states]
            .copy_from_slice(&values[..self.states]);
        for (a, row) in partials[..self.states].iter().enumerate() {
            jacobian.extend_from_slice(&row[..self.states]);
            if a == 0 {
                jacobian.push(row[self.states]);
            }
        }
    }
}

/// The most activation states a muscle has (Winters–Stark's two stages).
const MAX_ACTIVATION_STATES: usize = 2;

/// Time derivatives of the n activation states and their partials (the first n entries, on the
/// stack: this runs for every muscle at every point of every iterate): `partials[a][b]` is
/// ∂ẋ_a/∂x_b, `partials[a][n]` is ∂ẋ_a/∂u. For Winters–Stark the branch (τ_a or τ_d) is the one
/// given, or else the one the states are on: the exact, piecewise-linear dynamics.
fn activation_partials(
    dynamics: &ActivationDynamics,
    u: f64,
    states: &[f64],
    branch: Option<bool>,
) -> (
    [f64; MAX_ACTIVATION_STATES],
    [[f64; MAX_ACTIVATION_STATES + 1]; MAX_ACTIVATION_STATES],
) {
    let n = states.len();
    let mut derivatives = [0.0; MAX_ACTIVATION_STATES];
    dynamics.derivatives_on_branch(u, states, branch, &mut derivatives[..n]);
    let mut partials = [[0.0; MAX_ACTIVATION_STATES + 1]; MAX_ACTIVATION_STATES];
    match dynamics {
        ActivationDynamics::WintersStark(ws) => {
            let tau1 = ws.excitation_time_constant;
            let tau = match branch {
                Some(true) => ws.activation_time_constant,
                Some(false) => ws.deactivation_time_constant,
                None => ws.calcium_time_constant(states[0], states[1]),
            };
            partials[0][0] = -1.0 / tau1;
            partials[0][2] = 1.0 / tau1;
            partials[1][0] = 1.0 / tau;
            partials[1][1] = -1.0 / tau;
        }
        ActivationDynamics::DeGroote2016(dg) => {
            let (d_e, d_a) = dg.partials(u, states[0]);
            partials[0][0] = d_a;
            partials[0][1] = d_e;
        }
        ActivationDynamics::FirstOrder(fo) => {
            partials[0][0] = -1.0 / fo.time_constant;
            partials[0][1] = 1.0 / fo.time_constant;
        }
    }
    (derivatives, partials)
}

/// Moco's labels of a muscle's states: its activation stages `/forceset/<name>/<stage>`, the
/// last one `activation`, and, with an elastic tendon, `/forceset/<name>/normalized_tendon_force`.
pub(crate) fn state_labels<S: AsRef<str>>(name: &str, stages: &[S], elastic: bool) -> Vec<String> {
    let mut labels: Vec<String> = stages
        .iter()
        .enumerate()
        .map(|(a, stage)| {
            let label = if a + 1 == stages.len() {
                "activation"
            } else {
                stage.as_ref()
            };
            format!("/forceset/{name}/{label}")
        })
        .collect();
    if elastic {
        labels.push(format!("/forceset/{name}/normalized_tendon_force"));
    }
    labels
}

/// Moco's label of a muscle's excitation control.
pub(crate) fn excitation_label(name: &str) -> String {
    format!("/forceset/{name}")
}

/// Moco's label of the tendon-force derivative of an elastic muscle (a derivative variable).
pub(crate) fn tendon_force_derivative_label(name: &str) -> String {
    format!("/forceset/{name}/implicitderiv_normalized_tendon_force")
}
