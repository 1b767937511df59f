//! The forward-simulation initial guess (as Moco's time-stepping guess): constant controls
//! are applied and the states integrated from their initial values with the classical
//! fourth-order Runge–Kutta method (Kutta 1901), so that the guess satisfies the dynamics
//! instead of only the bounds. The controls are the ones that best hold the initial state at rest —
//! least-squares ẋ(0, x₀, u) → 0 within the control bounds, by Gauss–Newton with the exact
//! Jacobian (e.g. an excitation equal to the initial activation) — rather than the midpoints
//! of their bounds, which would throw a skeleton against its bounds.
//!
//! Auxiliary controls that the path constraints determine (a tendon-force derivative, fixed
//! by the tendon–fibre equilibrium) are solved for at every evaluation by Newton's method on
//! the path constraints with their exact Jacobian. States are kept inside their bounds (a mass
//! that falls stops at its bound), which is what the solver does with every guess.

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::error::{Error, Result};
use crate::ocp::model::{JacobianEntry, PointEvaluation};
use crate::ocp::transcription::collocation::Transcription;

/// Runge–Kutta steps between consecutive collocation points.
const SUBSTEPS: usize = 4;
/// Gauss–Newton iterations for the controls that hold the initial state.
const HOLD_ITERATIONS: usize = 20;
/// Newton iterations allowed for the auxiliary controls at one evaluation.
const NEWTON_ITERATIONS: usize = 30;

/// The forward-simulation guess for `t`, in the transcription's variable layout.
///
/// Errors: a model whose path constraints are not one per auxiliary control (they could not
/// be solved for), or auxiliary controls that Newton's method cannot find at some time.
pub fn forward_simulation(t: &Transcription) -> Result<Vec<f64>> {
    let model = t.model;
    let states = model.state_names().len();
    let width = t.point_width();
    let auxiliary: Vec<usize> = model
        .interpolated_controls()
        .iter()
        .enumerate()
        .filter(|(_, &interpolated)| !interpolated)
        .map(|(c, _)| c)
        .collect();
    if auxiliary.len() != model.path_count() {
        return Err(Error::invalid(
            "solver.initial_guess",
            format!(
                "a forward simulation needs one path constraint per auxiliary control; the model \
                 has {} path constraints and {} auxiliary controls",
                model.path_count(),
                auxiliary.len()
            ),
        ));
    }
    let mut z = t.initial_guess(false);
    let infos = model.state_info();
    let times = t.times();
    let mut x: Vec<f64> = (0..states).map(|s| z[t.state_index(0, s)]).collect();
    let mut u: Vec<f64> = z[states..width].to_vec();
    let mut evaluation = PointEvaluation::for_model(model);
    let mut simulator = Simulator {
        t,
        auxiliary: &auxiliary,
        pattern: model.jacobian_pattern(),
        evaluation: &mut evaluation,
    };
    simulator.hold_initial_state(times[0], &x, &mut u)?;
    z[states..width].copy_from_slice(&u);
    for j in 1..times.len() {
        let h = (times[j] - times[j - 1]) / SUBSTEPS as f64;
        for step in 0..SUBSTEPS {
            let time = times[j - 1] + step as f64 * h;
            let k1 = simulator.derivative(time, &x, &mut u)?;
            let k2 = simulator.derivative(time + 0.5 * h, &shifted(&x, &k1, 0.5 * h), &mut u)?;
            let k3 = simulator.derivative(time + 0.5 * h, &shifted(&x, &k2, 0.5 * h), &mut u)?;
            let k4 = simulator.derivative(time + h, &shifted(&x, &k3, h), &mut u)?;
            for s in 0..states {
                x[s] += h / 6.0 * (k1[s] + 2.0 * k2[s] + 2.0 * k3[s] + k4[s]);
                x[s] = x[s].clamp(infos[s].lower, infos[s].upper);
            }
        }
        simulator.solve_auxiliary(times[j], &x, &mut u)?;
        z[j * width..j * width + states].copy_from_slice(&x);
        z[j * width + states..(j + 1) * width].copy_from_slice(&u);
    }
    Ok(z)
}

fn shifted(x: &[f64], k: &[f64], h: f64) -> Vec<f64> {
    x.iter().zip(k).map(|(x, k)| x + h * k).collect()
}

struct Simulator<'a, 'b> {
    t: &'a Transcription<'b>,
    auxiliary: &'a [usize],
    /// The model's Jacobian pattern, fetched once.
    pattern: Vec<JacobianEntry>,
    evaluation: &'a mut PointEvaluation,
}

impl Simulator<'_, '_> {
    /// ẋ at (time, x) with the auxiliary controls in `u` solved for first.
    fn derivative(&mut self, time: f64, x: &[f64], u: &mut [f64]) -> Result<Vec<f64>> {
        self.solve_auxiliary(time, x, u)?;
        self.t.model.evaluate(time, x, u, self.evaluation)?;
        Ok(self.evaluation.dynamics.clone())
    }

    /// The controls within their bounds that make ẋ (scaled by the state scales) least at
    /// (time, x): projected Gauss–Newton on the excitations, the auxiliary controls solved
    /// for at every evaluation.
    fn hold_initial_state(&mut self, time: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
        let model = self.t.model;
        let states = x.len();
        let controls = u.len();
        let free: Vec<usize> = (0..controls)
            .filter(|c| !self.auxiliary.contains(c))
            .collect();
        let info = model.control_info();
        let scales = model.state_scales();
        for _ in 0..HOLD_ITERATIONS {
            self.solve_auxiliary(time, x, u)?;
            model.evaluate(time, x, u, self.evaluation)?;
            let residual: Vec<f64> = (0..states)
                .map(|s| self.evaluation.dynamics[s] / scales[s])
                .collect();
            let mut jacobian = Mat::<f64>::zeros(states, free.len());
            for (entry, &value) in self.pattern.iter().zip(&self.evaluation.jacobian) {
                if entry.row >= states || entry.column < states {
                    continue;
                }
                if let Some(k) = free.iter().position(|&c| c == entry.column - states) {
                    jacobian[(entry.row, k)] += value / scales[entry.row];
                }
            }
            // (JᵀJ + εI) δ = −Jᵀr: a little damping for controls that do not act at t = 0.
            let mut normal = jacobian.transpose() * &jacobian;
            for k in 0..free.len() {
                normal[(k, k)] += 1e-12 * (1.0 + normal[(k, k)]);
            }
            let rhs = Mat::<f64>::from_fn(free.len(), 1, |k, _| {
                -(0..states)
                    .map(|s| jacobian[(s, k)] * residual[s])
                    .sum::<f64>()
            });
            let step = normal.partial_piv_lu().solve(&rhs);
            let mut largest = 0.0f64;
            for (k, &c) in free.iter().enumerate() {
                let next = (u[c] + step[(k, 0)]).clamp(info[c].lower, info[c].upper);
                largest = largest.max((next - u[c]).abs());
                u[c] = next;
            }
            if largest <= 1e-12 || largest.is_nan() {
                break;
            }
        }
        self.solve_auxiliary(time, x, u)
    }

    /// Newton's method on g(t, x, u) = 0 for the auxiliary controls, from their values in `u`.
    fn solve_auxiliary(&mut self, time: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
        let count = self.auxiliary.len();
        if count == 0 {
            return Ok(());
        }
        let model = self.t.model;
        let states = x.len();
        for _ in 0..NEWTON_ITERATIONS {
            model.evaluate(time, x, u, self.evaluation)?;
            let residual = self
                .evaluation
                .path
                .iter()
                .fold(0.0f64, |a, g| a.max(g.abs()));
            if residual <= 1e-12 {
                return Ok(());
            }
            let mut jacobian = Mat::<f64>::zeros(count, count);
            for (entry, &value) in self.pattern.iter().zip(&self.evaluation.jacobian) {
                if entry.row < states || entry.column < states {
                    continue;
                }
                if let Some(k) = self
                    .auxiliary
                    .iter()
                    .position(|&c| c == entry.column - states)
                {
                    jacobian[(entry.row - states, k)] += value;
                }
            }
            let rhs = Mat::<f64>::from_fn(count, 1, |r, _| -self.evaluation.path[r]);
            let step = jacobian.partial_piv_lu().solve(&rhs);
            for (k, &c) in self.auxiliary.iter().enumerate() {
                u[c] += step[(k, 0)];
            }
            if !u.iter().all(|v| v.is_finite()) {
                break;
            }
        }
        Err(Error::NonFinite {
            what: "the auxiliary controls of the forward-simulation guess".into(),
            time,
        })
    }
}
