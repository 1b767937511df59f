//! Per-muscle terms shared by the SCP models ([`crate::ocp::model::predictive`],
//! [`crate::ocp::model::prescribed`]): a muscle's block of activation states with its exact
//! partials — Winters & Stark (1985) (eq. 3.6, with the switch of τ_a ≠ τ_d), De Groote et
//! al. (2016), first order — and the Winters–Stark switching function.

use crate::muscle::ActivationDynamics;
use crate::ocp::model::JacobianEntry;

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

    /// The branch of a switching activation: `modes[*next]` (and `*next` advances) when the
    /// modes are held, else the one the states are on; `None` without a switch.
    pub fn branch(
        &self,
        dynamics: &ActivationDynamics,
        x: &[f64],
        modes: Option<&[bool]>,
        next: &mut usize,
    ) -> Option<bool> {
        match (modes, dynamics.branch(self.state_values(x))) {
            (Some(modes), Some(_)) => {
                *next += 1;
                Some(modes[*next - 1])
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
        derivatives[self.first_state..self.first_state + self.states].copy_from_slice(&values);
        for (a, row) in partials.iter().enumerate() {
            jacobian.extend_from_slice(&row[..self.states]);
            if a == 0 {
                jacobian.push(row[self.states]);
            }
        }
    }
}

/// Time derivatives of the activation states and their partials: `partials[a][b]` is
/// ∂ẋ_a/∂x_b, `partials[a][n]` is ∂ẋ_a/∂u. For Winters–Stark the branch (τ_a or τ_d) is the one
/// given, or else the one the states are on: the exact, piecewise-linear dynamics.
fn activation_partials(
    dynamics: &ActivationDynamics,
    u: f64,
    states: &[f64],
    branch: Option<bool>,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = states.len();
    let mut derivatives = vec![0.0; n];
    dynamics.derivatives_on_branch(u, states, branch, &mut derivatives);
    let mut partials = vec![vec![0.0; n + 1]; n];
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

/// Moco's state labels of one muscle: its activation states (the last one, q of eq. 3.5, as
/// `activation`) and, with an elastic tendon, `normalized_tendon_force`.
pub(crate) fn state_labels(
    name: &str,
    dynamics: &ActivationDynamics,
    elastic: bool,
) -> Vec<String> {
    let stages = dynamics.state_names();
    let mut labels: Vec<String> = stages
        .iter()
        .enumerate()
        .map(|(a, stage)| {
            let label = if a + 1 == stages.len() {
                "activation"
            } else {
                stage
            };
            format!("/forceset/{name}/{label}")
        })
        .collect();
    if elastic {
        labels.push(format!("/forceset/{name}/normalized_tendon_force"));
    }
    labels
}

/// Moco's control labels of one muscle: its excitation and, with an elastic tendon, the
/// tendon-force derivative.
pub(crate) fn control_labels(name: &str, elastic: bool) -> Vec<String> {
    let mut labels = vec![format!("/forceset/{name}")];
    if elastic {
        labels.push(format!(
            "/forceset/{name}/implicitderiv_normalized_tendon_force"
        ));
    }
    labels
}
