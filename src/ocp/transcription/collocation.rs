//! Direct collocation of a [`ContinuousModel`] as OpenSim Moco transcribes it
//! (`CasOCTrapezoidal`, `CasOCHermiteSimpson`), with the defects, grid and quadrature of the
//! chosen [`Scheme`] ([`super::trapezoidal`], [`super::hermite_simpson`]): the scheme's defect
//! rows for every state on every interval, Hermite–Simpson's midpoint controls tied to the
//! mean of their neighbours (Moco's default), path equalities at every point, midpoints
//! included, and the effort integral by the scheme's quadrature.
//!
//! The variables are ordered point by point, `[x_0, u_0, x_1, u_1, …]`. The constraint Jacobian
//! has a fixed pattern ([`Transcription::jacobian_pattern`]); each evaluation fills the values
//! in that order.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::ocp::model::{ContinuousModel, JacobianEntry, PointEvaluation, VariableInfo};
use crate::ocp::transcription::{Quantity, Scheme};

/// Distance from a switch within which a point counts as on it (as in the solver's flips).
pub const SWITCH_TOLERANCE: f64 = 1e-6;

/// The transcription of a model on a uniform mesh.
pub struct Transcription<'a> {
    /// The model.
    pub model: &'a dyn ContinuousModel,
    /// The scheme.
    pub scheme: Scheme,
    /// Number of mesh intervals N.
    pub intervals: usize,
    /// Final time T \[s\] (the initial time is 0).
    pub duration: f64,
    states: usize,
    controls: usize,
    paths: usize,
    model_pattern: Vec<JacobianEntry>,
    entries_of_state: Vec<Vec<usize>>,
    interpolated: Vec<usize>,
    /// States with x(T) = x(0) (periodic boundary rows after the path rows).
    periodic: Vec<usize>,
    /// (state s, control c) with x_s(0) = u_c(0) (rows after the periodic ones).
    initial_links: Vec<(usize, usize)>,
    pattern: Vec<(usize, usize)>,
}

/// One term of a defect row.
#[derive(Debug, Clone, Copy)]
enum DefectTerm {
    /// coefficient · z[column].
    Linear {
        row: usize,
        column: usize,
        coefficient: f64,
    },
    /// coefficient · f_state at `point`.
    Dynamics {
        row: usize,
        point: usize,
        state: usize,
        coefficient: f64,
    },
}

/// Values of the constraints and their Jacobian at one iterate.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintValues {
    /// c(z), the equality constraints (defects, control interpolation, path).
    pub values: Vec<f64>,
    /// Jacobian values in the order of [`Transcription::jacobian_pattern`].
    pub jacobian: Vec<f64>,
}

/// Points × variables per point from which the points are evaluated side by side (below it
/// the threads' hand-over costs more than it saves).
const PARALLEL_POINT_WORK: usize = 4096;

impl<'a> Transcription<'a> {
    /// Transcribes `model` with `intervals` mesh intervals over [0, duration].
    pub fn new(
        model: &'a dyn ContinuousModel,
        scheme: Scheme,
        intervals: usize,
        duration: f64,
    ) -> Result<Self> {
        if intervals == 0 {
            return Err(Error::invalid("mesh_intervals", "must be at least 1"));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::invalid(
                "final_time",
                format!("must be > 0, got {duration}"),
            ));
        }
        let model_pattern = model.jacobian_pattern();
        let states = model.state_names().len();
        let mut entries_of_state = vec![Vec::new(); states];
        for (index, entry) in model_pattern.iter().enumerate() {
            if entry.row < states {
                entries_of_state[entry.row].push(index);
            }
        }
        let mut transcription = Self {
            model,
            scheme,
            intervals,
            duration,
            states,
            controls: model.control_names().len(),
            paths: model.path_count(),
            model_pattern,
            entries_of_state,
            interpolated: model
                .interpolated_controls()
                .iter()
                .enumerate()
                .filter_map(|(c, &tied)| tied.then_some(c))
                .collect(),
            periodic: Vec::new(),
            initial_links: Vec::new(),
            pattern: Vec::new(),
        };
        transcription.pattern = transcription.build_pattern();
        Ok(transcription)
    }

    /// Adds the periodic boundary condition x_s(T) = x_s(0) for each state in `states` (one
    /// linear row each, after the path constraints).
    pub fn with_periodic_states(mut self, states: Vec<usize>) -> Result<Self> {
        if let Some(&bad) = states.iter().find(|&&s| s >= self.states) {
            return Err(Error::invalid(
                "boundary",
                format!(
                    "periodic state {bad} of a model with {} states",
                    self.states
                ),
            ));
        }
        self.periodic = states;
        self.pattern = self.build_pattern();
        Ok(self)
    }

    /// Adds the initial condition x_s(0) = u_c(0) for each (s, c) in `links` (one linear row
    /// each, after the periodic ones): a state that starts in equilibrium with a control.
    pub fn with_initial_links(mut self, links: Vec<(usize, usize)>) -> Result<Self> {
        if let Some(&(s, c)) = links
            .iter()
            .find(|&&(s, c)| s >= self.states || c >= self.controls)
        {
            return Err(Error::invalid(
                "boundary",
                format!(
                    "initial link of state {s} and control {c} in a model with {} states and {} \
                     controls",
                    self.states, self.controls
                ),
            ));
        }
        self.initial_links = links;
        self.pattern = self.build_pattern();
        Ok(self)
    }

    /// Number of collocation points (N + 1 or 2N + 1).
    pub fn point_count(&self) -> usize {
        self.scheme.point_count(self.intervals)
    }

    /// Mesh interval h \[s\].
    pub fn interval(&self) -> f64 {
        self.duration / self.intervals as f64
    }

    /// Times of the collocation points \[s\].
    pub fn times(&self) -> Vec<f64> {
        self.scheme.times(self.intervals, 0.0, self.duration)
    }

    /// Variables per point (states then controls).
    pub fn point_width(&self) -> usize {
        self.states + self.controls
    }

    /// Total number of variables.
    pub fn variable_count(&self) -> usize {
        self.point_count() * self.point_width()
    }

    /// Index of state `s` at point `j`.
    pub fn state_index(&self, j: usize, s: usize) -> usize {
        j * self.point_width() + s
    }

    /// Index of control `c` at point `j`.
    pub fn control_index(&self, j: usize, c: usize) -> usize {
        j * self.point_width() + self.states + c
    }

    /// Number of control-interpolation rows per interval.
    fn interpolation_rows(&self) -> usize {
        if self.scheme.control_interpolation().is_empty() {
            0
        } else {
            self.interpolated.len()
        }
    }

    /// Rows per interval: defects (and control interpolation for Hermite–Simpson).
    fn interval_rows(&self) -> usize {
        self.scheme.defect_count() * self.states + self.interpolation_rows()
    }

    /// Number of equality constraints.
    pub fn constraint_count(&self) -> usize {
        self.link_row(0) + self.initial_links.len()
    }

    /// Row of the k-th initial link.
    fn link_row(&self, k: usize) -> usize {
        self.periodic_row(0) + self.periodic.len() + k
    }

    /// Row of the k-th periodic boundary condition.
    fn periodic_row(&self, k: usize) -> usize {
        self.intervals * self.interval_rows() + self.point_count() * self.paths + k
    }

    /// Row of the first path constraint at point `j`.
    fn path_row(&self, j: usize) -> usize {
        self.intervals * self.interval_rows() + j * self.paths
    }

    /// Whether a constraint row is a dynamics defect of state `s` (for scaling), a control
    /// interpolation of control `c`, or a path constraint.
    pub fn row_kind(&self, row: usize) -> RowKind {
        let defect_rows = self.intervals * self.interval_rows();
        if row >= self.link_row(0) {
            return RowKind::InitialLink(self.initial_links[row - self.link_row(0)].0);
        }
        if row >= self.periodic_row(0) {
            return RowKind::Periodic(self.periodic[row - self.periodic_row(0)]);
        }
        if row >= defect_rows {
            return RowKind::Path((row - defect_rows) % self.paths.max(1));
        }
        let within = row % self.interval_rows();
        let defect_rows = self.scheme.defect_count() * self.states;
        if within < defect_rows {
            RowKind::Defect(within % self.states)
        } else {
            RowKind::ControlInterpolation(self.interpolated[within - defect_rows])
        }
    }

    /// The (row, column) of every Jacobian value, in evaluation order (duplicates are summed).
    pub fn jacobian_pattern(&self) -> &[(usize, usize)] {
        &self.pattern
    }

    /// Enumerates the terms of the defect, control-interpolation and periodic rows: each row is
    /// `Σ coefficient·z[column] + Σ coefficient·f_state(point)`.
    fn defect_terms(&self, mut term: impl FnMut(DefectTerm)) {
        let h = self.interval();
        let nx = self.states;
        let linear = |row, column, coefficient| DefectTerm::Linear {
            row,
            column,
            coefficient,
        };
        let dynamics = |row, point, state, coefficient| DefectTerm::Dynamics {
            row,
            point,
            state,
            coefficient,
        };
        let defects = self.scheme.defects(h);
        let interpolation = self.scheme.control_interpolation();
        for k in 0..self.intervals {
            let base = k * self.interval_rows();
            let first = self.scheme.stride() * k;
            for s in 0..nx {
                for (d, defect) in defects.iter().enumerate() {
                    let row = base + d * nx + s;
                    for t in defect {
                        let point = first + t.point;
                        term(match t.quantity {
                            Quantity::State => {
                                linear(row, self.state_index(point, s), t.coefficient)
                            }
                            Quantity::Rate => dynamics(row, point, s, t.coefficient),
                        });
                    }
                }
            }
            if !interpolation.is_empty() {
                for (i, &c) in self.interpolated.iter().enumerate() {
                    let row = base + defects.len() * nx + i;
                    for &(point, coefficient) in interpolation {
                        term(linear(
                            row,
                            self.control_index(first + point, c),
                            coefficient,
                        ));
                    }
                }
            }
        }
        let last = self.point_count() - 1;
        for (k, &s) in self.periodic.iter().enumerate() {
            let row = self.periodic_row(k);
            term(linear(row, self.state_index(last, s), 1.0));
            term(linear(row, self.state_index(0, s), -1.0));
        }
        for (k, &(s, c)) in self.initial_links.iter().enumerate() {
            let row = self.link_row(k);
            term(linear(row, self.state_index(0, s), 1.0));
            term(linear(row, self.control_index(0, c), -1.0));
        }
    }

    /// Emits (row, column, value) for every pattern entry in a fixed order; the values are
    /// zero when `evaluations` is `None` (only the pattern is wanted).
    fn visit(
        &self,
        evaluations: Option<&[PointEvaluation]>,
        mut emit: impl FnMut(usize, usize, f64),
    ) {
        let nx = self.states;
        let model_jacobian =
            |j: usize, index: usize| evaluations.map_or(0.0, |e| e[j].jacobian[index]);
        self.defect_terms(|term| match term {
            DefectTerm::Linear {
                row,
                column,
                coefficient,
            } => emit(row, column, coefficient),
            DefectTerm::Dynamics {
                row,
                point,
                state,
                coefficient,
            } => {
                for &index in &self.entries_of_state[state] {
                    let column = point * self.point_width() + self.model_pattern[index].column;
                    emit(row, column, coefficient * model_jacobian(point, index));
                }
            }
        });
        for j in 0..self.point_count() {
            for (index, entry) in self.model_pattern.iter().enumerate() {
                if entry.row >= nx {
                    emit(
                        self.path_row(j) + entry.row - nx,
                        j * self.point_width() + entry.column,
                        model_jacobian(j, index),
                    );
                }
            }
        }
    }

    fn build_pattern(&self) -> Vec<(usize, usize)> {
        let mut pattern = Vec::new();
        self.visit(None, |row, column, _| pattern.push((row, column)));
        pattern
    }

    /// Every occurrence of a dynamics value f_s(point) in the constraints, as
    /// (row, point, state, coefficient): what the Lagrangian's curvature is made of.
    pub fn dynamics_occurrences(&self) -> Vec<(usize, usize, usize, f64)> {
        let mut occurrences = Vec::new();
        self.defect_terms(|term| {
            if let DefectTerm::Dynamics {
                row,
                point,
                state,
                coefficient,
            } = term
            {
                occurrences.push((row, point, state, coefficient));
            }
        });
        occurrences
    }

    /// ∂c/∂T at fixed z, per row, for a model that does not depend on t explicitly (a
    /// skeleton's), with `points` the model evaluated at z: every rate term of a defect is
    /// h·(a constant)·f with h = T/N (`trapezoidal::defect`, `hermite_simpson::midpoint_defect`
    /// and `simpson_defect`), and no other term or row involves T, so ∂c_r/∂T is the sum of
    /// row r's rate terms over T.
    pub fn duration_derivative(&self, points: &[PointEvaluation]) -> Vec<f64> {
        let mut derivative = vec![0.0; self.constraint_count()];
        for (row, point, state, coefficient) in self.dynamics_occurrences() {
            derivative[row] += coefficient * points[point].dynamics[state] / self.duration;
        }
        derivative
    }

    /// Row of path constraint p at point j.
    pub fn path_constraint_row(&self, j: usize, p: usize) -> usize {
        self.path_row(j) + p
    }

    /// Evaluates the model at every point of the iterate `z`: on the branches the states are
    /// on, or, with `modes`, on the branches `modes[j]` the subproblems hold each point to.
    /// Points held at a branch are on its side, on the switch (within 1e-6, where the
    /// branches' values agree to that order) or a little beyond it on the wrong side (which
    /// the sign constraints allow only as far as a point already was); evaluating them on the
    /// held branch keeps the constraints continuous in z for fixed modes.
    pub fn evaluate_points(
        &self,
        z: &[f64],
        modes: Option<&[Vec<bool>]>,
        out: &mut [PointEvaluation],
    ) -> Result<()> {
        let times = self.times();
        let switching = !self.model.switching_functions().is_empty();
        let evaluate = |j: usize, evaluation: &mut PointEvaluation| {
            let x = &z[self.state_index(j, 0)..self.state_index(j, 0) + self.states];
            let u = &z[self.control_index(j, 0)..self.control_index(j, 0) + self.controls];
            match modes {
                Some(modes) if switching => self
                    .model
                    .evaluate_in_modes(times[j], x, u, &modes[j], evaluation),
                _ => self.model.evaluate(times[j], x, u, evaluation),
            }
            .map_err(|e| match e {
                Error::NoSolution(message) => Error::NoSolution(format!(
                    "at t = {} s: {message}",
                    crate::error::number(times[j])
                )),
                other => other,
            })?;
            self.check_finite(times[j], x, u, evaluation)
        };
        // The points are independent: side by side when there is enough work to share (each
        // point's evaluation is the same either way, and the first error in time order is
        // reported).
        if out.len() * self.point_width() < PARALLEL_POINT_WORK {
            return out
                .iter_mut()
                .enumerate()
                .try_for_each(|(j, evaluation)| evaluate(j, evaluation));
        }
        let results: Vec<Result<()>> = out
            .par_iter_mut()
            .enumerate()
            .map(|(j, evaluation)| evaluate(j, evaluation))
            .collect();
        results.into_iter().collect()
    }

    /// An error naming the first non-finite rate, path value or Jacobian entry of a point,
    /// with the state and control values it came from (the model's parameters then explain
    /// it: a value the magnitude checks of the problem let through).
    fn check_finite(&self, t: f64, x: &[f64], u: &[f64], at: &PointEvaluation) -> Result<()> {
        let first_bad = |values: &[f64]| values.iter().position(|v| !v.is_finite());
        let what = if let Some(s) = first_bad(&at.dynamics) {
            let names = self.model.state_names();
            format!(
                "the rate of state `{}`",
                names.get(s).map_or("?", String::as_str)
            )
        } else if let Some(p) = first_bad(&at.path) {
            format!("path constraint {p} of the model")
        } else if first_bad(&at.jacobian).is_some() {
            "the Jacobian of the model's dynamics".to_string()
        } else {
            return Ok(());
        };
        let values = |names: Vec<String>, values: &[f64]| {
            names
                .iter()
                .zip(values)
                .map(|(n, v)| format!("{n} = {}", crate::error::number(*v)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        Err(Error::NoSolution(format!(
            "non-finite value in {what} at t = {} s, from {}; {}: check the parameters of \
             the muscles and the skeleton",
            crate::error::number(t),
            values(self.model.state_names(), x),
            values(self.model.control_names(), u)
        )))
    }

    /// c(z) and its Jacobian values, from point evaluations at z.
    pub fn constraints(&self, z: &[f64], points: &[PointEvaluation], out: &mut ConstraintValues) {
        out.values.fill(0.0);
        let values = &mut out.values;
        self.defect_terms(|term| match term {
            DefectTerm::Linear {
                row,
                column,
                coefficient,
            } => values[row] += coefficient * z[column],
            DefectTerm::Dynamics {
                row,
                point,
                state,
                coefficient,
            } => values[row] += coefficient * points[point].dynamics[state],
        });
        for (j, point) in points.iter().enumerate() {
            let row = self.path_row(j);
            out.values[row..row + self.paths].copy_from_slice(&point.path);
        }
        let mut index = 0;
        self.visit(Some(points), |_, _, value| {
            out.jacobian[index] = value;
            index += 1;
        });
    }

    /// Quadrature weight of each point (trapezoid, or Simpson's h/6, 2h/3, h/6 per interval).
    pub fn quadrature_weights(&self) -> Vec<f64> {
        self.scheme
            .quadrature_weights(self.intervals, self.interval())
    }

    /// Bounds of every variable; boundary values pin the first and last points.
    pub fn variable_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let states = self.model.state_info();
        let controls = self.model.control_info();
        let last = self.point_count() - 1;
        let mut lower = Vec::with_capacity(self.variable_count());
        let mut upper = Vec::with_capacity(self.variable_count());
        for j in 0..self.point_count() {
            for info in states.iter().chain(&controls) {
                let fixed = match j {
                    0 => info.initial,
                    _ if j == last => info.final_value,
                    _ => None,
                };
                let (lo, hi) = fixed.map_or((info.lower, info.upper), |v| (v, v));
                lower.push(lo);
                upper.push(hi);
            }
        }
        (lower, upper)
    }

    /// Moco's default initial guess: the midpoint of each variable's bounds (0 where a bound is
    /// infinite), with the boundary values at the ends; or, with `interpolate`, a straight line
    /// between initial and final values where both are given.
    pub fn initial_guess(&self, interpolate: bool) -> Vec<f64> {
        let (lower, upper) = self.variable_bounds();
        let mut z: Vec<f64> = lower
            .iter()
            .zip(&upper)
            .map(|(&lo, &hi)| midpoint(lo, hi))
            .collect();
        if interpolate {
            let infos: Vec<VariableInfo> = self
                .model
                .state_info()
                .into_iter()
                .chain(self.model.control_info())
                .collect();
            let last = (self.point_count() - 1) as f64;
            for (i, info) in infos.iter().enumerate() {
                if let (Some(a), Some(b)) = (info.initial, info.final_value) {
                    for j in 0..self.point_count() {
                        z[j * self.point_width() + i] = a + (b - a) * j as f64 / last;
                    }
                }
            }
        }
        z
    }
}

/// What a constraint row is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// A dynamics defect of state s.
    Defect(usize),
    /// A midpoint-control interpolation of control c.
    ControlInterpolation(usize),
    /// Path constraint p.
    Path(usize),
    /// The periodic boundary condition x_s(T) = x_s(0) of state s.
    Periodic(usize),
    /// The initial condition x_s(0) = u_c(0) of state s.
    InitialLink(usize),
}

fn midpoint(lower: f64, upper: f64) -> f64 {
    match (lower.is_finite(), upper.is_finite()) {
        (true, true) => 0.5 * (lower + upper),
        (true, false) => lower,
        (false, true) => upper,
        (false, false) => 0.0,
    }
}
