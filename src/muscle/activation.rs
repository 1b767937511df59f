//! Activation dynamics: from neural excitation u(t) to the active state q(t) of eq. 3.5.
//!
//! * [`WintersStark`]: the chapter's two first-order stages (eq. 3.6; Winters & Stark 1985).
//! * [`DeGrooteActivation`]: De Groote et al. (2016) smooth first-order dynamics exactly as
//!   OpenSim 4.6's `DeGrooteFregly2016Muscle` implements them.
//! * [`FirstOrderActivation`]: `τ·dq/dt = u − q`, one linear stage.
//!
//! Every model keeps its states in [0, 1] when u ∈ [0, 1] (each right-hand side is
//! `(target − state)/τ` with a target in [0, 1]).

use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};

/// q = h(ψ), the relation of the calcium concentration to the active state (eq. 3.6, last line).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ActiveStateRelation {
    /// h(ψ) = ψ, the chapter's usual assumption.
    #[default]
    Linear,
    /// h(ψ) = (exp(A·ψ) − 1)/(exp(A) − 1), the curvilinear relation of Lloyd & Besier (2003)
    /// with shape factor A < 0 (−3 < A < 0 in their work); h(0) = 0, h(1) = 1.
    Exponential {
        /// Shape factor A (non-zero; negative bends the curve upward).
        shape_factor: f64,
    },
}

impl ActiveStateRelation {
    /// h(ψ).
    pub fn value(&self, psi: f64) -> f64 {
        match *self {
            Self::Linear => psi,
            Self::Exponential { shape_factor: a } => (a * psi).exp_m1() / a.exp_m1(),
        }
    }

    /// dh/dψ.
    pub fn derivative(&self, psi: f64) -> f64 {
        match *self {
            Self::Linear => 1.0,
            Self::Exponential { shape_factor: a } => a * (a * psi).exp() / a.exp_m1(),
        }
    }
}

/// Winters & Stark (1985) activation dynamics, eq. 3.6:
///
/// `τ1·dN_a/dt + N_a = u(t)`, `τ_{a/d}·dψ/dt + ψ = N_a`, `q = h(ψ)`,
///
/// with τ_a while N_a > ψ (calcium is released) and τ_d otherwise (it is pumped back).
/// States: `[N_a, ψ]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WintersStark {
    /// τ1, excitation time constant \[s\] (chapter: about 30 ms).
    #[serde(default = "WintersStark::default_tau1")]
    pub excitation_time_constant: f64,
    /// τ_a, activation time constant \[s\] (chapter: about 10 ms).
    #[serde(default = "WintersStark::default_tau_a")]
    pub activation_time_constant: f64,
    /// τ_d, deactivation time constant \[s\] (chapter: about 50 ms).
    #[serde(default = "WintersStark::default_tau_d")]
    pub deactivation_time_constant: f64,
    /// h(ψ).
    #[serde(default)]
    pub active_state: ActiveStateRelation,
}

impl WintersStark {
    fn default_tau1() -> f64 {
        0.030
    }
    fn default_tau_a() -> f64 {
        0.010
    }
    fn default_tau_d() -> f64 {
        0.050
    }

    /// The time constant of the second stage: τ_a if N_a > ψ, else τ_d.
    pub fn calcium_time_constant(&self, excitation_state: f64, calcium: f64) -> f64 {
        if excitation_state > calcium {
            self.activation_time_constant
        } else {
            self.deactivation_time_constant
        }
    }
}

impl Default for WintersStark {
    fn default() -> Self {
        Self {
            excitation_time_constant: Self::default_tau1(),
            activation_time_constant: Self::default_tau_a(),
            deactivation_time_constant: Self::default_tau_d(),
            active_state: ActiveStateRelation::Linear,
        }
    }
}

/// De Groote et al. (2016) activation dynamics, as OpenSim 4.6 computes them:
///
/// `f = ½·tanh(b(e − a))`, `z = ½ + 1.5a`,
/// `da/dt = [(f + ½)/(τ_a·z) + (½ − f)·z/τ_d]·(e − a)`.
///
/// State: `[a]`. (OpenSim 4.6 reads τ_a, τ_d and b into function-level statics, so the first
/// muscle evaluated in a process fixes them for all; musco keeps them per muscle.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeGrooteActivation {
    /// τ_a \[s\] (OpenSim default 0.015).
    #[serde(default = "DeGrooteActivation::default_tau_a")]
    pub activation_time_constant: f64,
    /// τ_d \[s\] (OpenSim default 0.060).
    #[serde(default = "DeGrooteActivation::default_tau_d")]
    pub deactivation_time_constant: f64,
    /// b, OpenSim's `activation_dynamics_smoothing` (default 0.1; OpenSim recommends 10).
    #[serde(default = "DeGrooteActivation::default_smoothing")]
    pub smoothing: f64,
}

impl DeGrooteActivation {
    fn default_tau_a() -> f64 {
        0.015
    }
    fn default_tau_d() -> f64 {
        0.060
    }
    fn default_smoothing() -> f64 {
        0.1
    }

    /// da/dt at excitation `e` and activation `a`.
    pub fn derivative(&self, e: f64, a: f64) -> f64 {
        let f = 0.5 * (self.smoothing * (e - a)).tanh();
        let z = 0.5 + 1.5 * a;
        ((f + 0.5) / (self.activation_time_constant * z)
            + (0.5 - f) * z / self.deactivation_time_constant)
            * (e - a)
    }

    /// (∂/∂e, ∂/∂a) of [`DeGrooteActivation::derivative`].
    pub fn partials(&self, e: f64, a: f64) -> (f64, f64) {
        let (ta, td, b) = (
            self.activation_time_constant,
            self.deactivation_time_constant,
            self.smoothing,
        );
        let th = (b * (e - a)).tanh();
        let f = 0.5 * th;
        let df_de = 0.5 * b * (1.0 - th * th);
        let z = 0.5 + 1.5 * a;
        let rate = (f + 0.5) / (ta * z) + (0.5 - f) * z / td;
        let drate_df = 1.0 / (ta * z) - z / td;
        let drate_dz = -(f + 0.5) / (ta * z * z) + (0.5 - f) / td;
        let d_de = drate_df * df_de * (e - a) + rate;
        let d_da = (drate_df * (-df_de) + drate_dz * 1.5) * (e - a) - rate;
        (d_de, d_da)
    }

    /// (∂²/∂e², ∂²/∂e∂a, ∂²/∂a²) of [`DeGrooteActivation::derivative`] g = R(f, z)·(e − a),
    /// with f = tanh(b(e − a))/2, z = 0.5 + 1.5a and R = (f + ½)/(τ_a·z) + (½ − f)·z/τ_d (De
    /// Groote et al. 2016): R is linear in f, so R_ff = 0, and (R·d)″ = R″·d + 2R′·d′ with
    /// d = e − a.
    pub fn second_partials(&self, e: f64, a: f64) -> [f64; 3] {
        let (ta, td, b) = (
            self.activation_time_constant,
            self.deactivation_time_constant,
            self.smoothing,
        );
        let d = e - a;
        let th = (b * d).tanh();
        let f = 0.5 * th;
        // f′(d) and f″(d).
        let f1 = 0.5 * b * (1.0 - th * th);
        let f2 = -b * b * th * (1.0 - th * th);
        let z = 0.5 + 1.5 * a;
        let r_f = 1.0 / (ta * z) - z / td;
        let r_z = -(f + 0.5) / (ta * z * z) + (0.5 - f) / td;
        let r_fz = -1.0 / (ta * z * z) - 1.0 / td;
        let r_zz = 2.0 * (f + 0.5) / (ta * z * z * z);
        // R's partials in (e, a): d_e = 1, d_a = −1, z_a = 1.5.
        let (r_e, r_a) = (r_f * f1, -r_f * f1 + 1.5 * r_z);
        let r_ee = r_f * f2;
        let r_ea = 1.5 * r_fz * f1 - r_f * f2;
        let r_aa = -3.0 * r_fz * f1 + r_f * f2 + 2.25 * r_zz;
        [
            r_ee * d + 2.0 * r_e,
            r_ea * d - r_e + r_a,
            r_aa * d - 2.0 * r_a,
        ]
    }
}

impl Default for DeGrooteActivation {
    fn default() -> Self {
        Self {
            activation_time_constant: Self::default_tau_a(),
            deactivation_time_constant: Self::default_tau_d(),
            smoothing: Self::default_smoothing(),
        }
    }
}

/// One linear stage `τ·dq/dt = u − q`. State: `[q]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FirstOrderActivation {
    /// τ \[s\].
    #[serde(default = "FirstOrderActivation::default_tau")]
    pub time_constant: f64,
}

impl FirstOrderActivation {
    fn default_tau() -> f64 {
        0.040
    }
}

impl Default for FirstOrderActivation {
    fn default() -> Self {
        Self {
            time_constant: Self::default_tau(),
        }
    }
}

/// The activation dynamics of a muscle, chosen in the problem file by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ActivationDynamics {
    /// Winters & Stark (1985), eq. 3.6.
    WintersStark(WintersStark),
    /// De Groote et al. (2016), as in OpenSim.
    #[serde(rename = "de-groote-2016")]
    DeGroote2016(DeGrooteActivation),
    /// One linear first-order stage.
    FirstOrder(FirstOrderActivation),
}

impl Default for ActivationDynamics {
    fn default() -> Self {
        Self::WintersStark(WintersStark::default())
    }
}

impl ActivationDynamics {
    /// Number of states.
    pub fn state_count(&self) -> usize {
        match self {
            Self::WintersStark(_) => 2,
            Self::DeGroote2016(_) | Self::FirstOrder(_) => 1,
        }
    }

    /// Column names of the states (without units: all are dimensionless in [0, 1]).
    pub fn state_names(&self) -> &'static [&'static str] {
        match self {
            Self::WintersStark(_) => &["excitation_state", "calcium"],
            Self::DeGroote2016(_) | Self::FirstOrder(_) => &["activation"],
        }
    }

    /// The states in equilibrium with a constant excitation `u` (every stage equals u).
    pub fn steady_state(&self, u: f64) -> Vec<f64> {
        vec![u; self.state_count()]
    }

    /// Writes the time derivatives of `state` at excitation `u` into `out`.
    pub fn derivatives_into(&self, u: f64, state: &[f64], out: &mut [f64]) {
        self.derivatives_on_branch(u, state, self.branch(state), out);
    }

    /// Which branch of a switching model the states are on: for Winters–Stark with τ_a ≠ τ_d,
    /// `Some(true)` while N_a > ψ (activating, τ_a) and `Some(false)` otherwise (τ_d); `None`
    /// for models without a switch.
    pub fn branch(&self, state: &[f64]) -> Option<bool> {
        match self {
            Self::WintersStark(ws)
                if ws.activation_time_constant != ws.deactivation_time_constant =>
            {
                Some(state[0] > state[1])
            }
            _ => None,
        }
    }

    /// Whether the dynamics switch between branches (Winters–Stark with τ_a ≠ τ_d).
    pub fn has_switch(&self) -> bool {
        self.branch(&[0.0, 0.0]).is_some()
    }

    /// The switching function N_a − ψ whose sign selects the branch (zero on the switch).
    pub fn switching_function(&self, state: &[f64]) -> f64 {
        match self {
            Self::WintersStark(_) => state[0] - state[1],
            Self::DeGroote2016(_) | Self::FirstOrder(_) => 0.0,
        }
    }

    /// Like [`ActivationDynamics::derivatives_into`], with the branch of a switching model held
    /// fixed (so that an integrator can step exactly up to the switch and beyond it).
    pub fn derivatives_on_branch(
        &self,
        u: f64,
        state: &[f64],
        branch: Option<bool>,
        out: &mut [f64],
    ) {
        match self {
            Self::WintersStark(ws) => {
                let (n_a, psi) = (state[0], state[1]);
                let tau = match branch {
                    Some(true) => ws.activation_time_constant,
                    Some(false) => ws.deactivation_time_constant,
                    None => ws.calcium_time_constant(n_a, psi),
                };
                out[0] = (u - n_a) / ws.excitation_time_constant;
                out[1] = (n_a - psi) / tau;
            }
            Self::DeGroote2016(dg) => out[0] = dg.derivative(u, state[0]),
            Self::FirstOrder(fo) => out[0] = (u - state[0]) / fo.time_constant,
        }
    }

    /// The active state q(t) of eq. 3.5 for these states.
    pub fn activation(&self, state: &[f64]) -> f64 {
        match self {
            Self::WintersStark(ws) => ws.active_state.value(state[1]),
            Self::DeGroote2016(_) | Self::FirstOrder(_) => state[0],
        }
    }

    /// Checks the time constants, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match self {
            Self::WintersStark(ws) => {
                require_positive(
                    &format!("{prefix}.excitation_time_constant"),
                    ws.excitation_time_constant,
                )?;
                require_positive(
                    &format!("{prefix}.activation_time_constant"),
                    ws.activation_time_constant,
                )?;
                require_positive(
                    &format!("{prefix}.deactivation_time_constant"),
                    ws.deactivation_time_constant,
                )?;
                if let ActiveStateRelation::Exponential { shape_factor } = ws.active_state {
                    if !shape_factor.is_finite() || shape_factor == 0.0 {
                        return Err(Error::invalid(
                            format!("{prefix}.active_state.shape_factor"),
                            format!("must be finite and non-zero, got {shape_factor}"),
                        ));
                    }
                }
                Ok(())
            }
            Self::DeGroote2016(dg) => {
                require_positive(
                    &format!("{prefix}.activation_time_constant"),
                    dg.activation_time_constant,
                )?;
                require_positive(
                    &format!("{prefix}.deactivation_time_constant"),
                    dg.deactivation_time_constant,
                )?;
                require_positive(&format!("{prefix}.smoothing"), dg.smoothing)
            }
            Self::FirstOrder(fo) => {
                require_positive(&format!("{prefix}.time_constant"), fo.time_constant)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The second partials equal central differences of the exact first partials, across
    /// activation and deactivation and both smoothings (OpenSim's 0.1 and its recommended 10).
    #[test]
    fn de_groote_second_partials_match_differences_of_the_first() {
        for smoothing in [0.1, 10.0] {
            let dg = DeGrooteActivation {
                smoothing,
                ..DeGrooteActivation::default()
            };
            for (e, a) in [(0.8, 0.2), (0.1, 0.7), (0.45, 0.4), (0.0, 1.0)] {
                let h = 1e-6;
                let (de_e, da_e) = {
                    let (p, m) = (dg.partials(e + h, a), dg.partials(e - h, a));
                    ((p.0 - m.0) / (2.0 * h), (p.1 - m.1) / (2.0 * h))
                };
                let da_a = (dg.partials(e, a + h).1 - dg.partials(e, a - h).1) / (2.0 * h);
                let [ee, ea, aa] = dg.second_partials(e, a);
                for (exact, difference) in [(ee, de_e), (ea, da_e), (aa, da_a)] {
                    assert!(
                        (exact - difference).abs() <= 1e-6 * (1.0 + difference.abs()),
                        "b = {smoothing}, (e, a) = ({e}, {a}): {exact} vs {difference}"
                    );
                }
            }
        }
    }
}
