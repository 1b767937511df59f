//! The Hill-type muscle-tendon unit of eq. 3.5 and fig. 3.12: a contractile element (CE) with a
//! parallel element (PE) and a series element (SE, the tendon), with pennation.
//!
//! * Contractile force, eq. 3.5: `F_CE = F_max·q(t)·f(l)·g(v)`.
//! * Pennation, constant-thickness (planimetric) geometry (Huijing & Woittiez 1984; as in
//!   OpenSim): the fibre's width `w = l_opt·sin α_opt` is constant, so
//!   `l_M = sqrt((l_MT − l_T)² + w²)` and `cos α = (l_MT − l_T)/l_M`.
//! * Projection onto the tendon: `F_SE = F_fibre·cos α` (Zajac 1989; OpenSim). The chapter
//!   writes `F_SE = F_CE / cos α`; that would make a pennate fibre *stronger* along the line of
//!   pull than along itself, which violates the force balance at the fibre-aponeurosis junction
//!   (only the fibre force's component along the tendon is transmitted). musco uses `cos α`.
//! * The passive element is parallel to the CE only (OpenSim's arrangement), or, as in the
//!   chapter's `F_mus = F_SE + F_PE`, spans the whole unit ([`PassiveArrangement`]).
//! * Fibre damping `β·ṽ` (Millard et al. 2013) is part of the fibre force, as in OpenSim's
//!   `DeGrooteFregly2016Muscle`: `F_M = F_max(q·f_L·f_V + f_P + β·ṽ)`, ṽ the normalised
//!   lengthening velocity.
//!
//! Velocities of lengths (`fiber_velocity`, `muscle_tendon_velocity`) are time derivatives,
//! positive when lengthening; the force-velocity curve is evaluated at the normalised
//! *shortening* velocity `ν = −v_M/(v_max·l_opt)`, the chapter's convention.

use serde::{Deserialize, Serialize};

use crate::error::{number, require_non_negative, require_positive, Error, Result};
use crate::muscle::{
    ActiveForceLengthCurve, ForceVelocityCurve, PassiveForceLengthCurve, TendonForceLengthCurve,
};
use crate::numerics::jet::Jet;
use crate::numerics::roots::{solve_bracketed, solve_monotone};

/// Where the passive parallel element sits (fig. 3.12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PassiveArrangement {
    /// PE parallel to the contractile element only, in series with the tendon (OpenSim).
    #[default]
    ParallelToFiber,
    /// PE across the whole muscle-tendon unit: `F_mus = F_SE + F_PE` (eq. 3.5). Its normalised
    /// length is `1 + (l_MT − l_MT,slack)/l_opt` with `l_MT,slack = l_opt·cos α_opt + l_ts`.
    AcrossUnit,
}

/// Whether the tendon stretches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TendonCompliance {
    /// Tendon length fixed at its slack length: fibre length and velocity follow from the
    /// muscle-tendon length and its rate.
    #[default]
    Rigid,
    /// The tendon follows its force-length curve; the normalised tendon force is a state.
    Elastic,
}

/// Parameters of one Hill-type muscle-tendon unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HillTypeMuscle {
    /// F_max, maximal isometric force at the optimal fibre length \[N\] (eq. 3.3).
    pub max_isometric_force: f64,
    /// l_opt, optimal fibre length \[m\].
    pub optimal_fiber_length: f64,
    /// l_ts, tendon slack length \[m\].
    pub tendon_slack_length: f64,
    /// α_opt, pennation angle at the optimal fibre length \[rad\], in [0, π/2).
    #[serde(default)]
    pub pennation_angle_at_optimal: f64,
    /// v_max, maximal contraction velocity [optimal fibre lengths per second].
    #[serde(default = "HillTypeMuscle::default_max_contraction_velocity")]
    pub max_contraction_velocity: f64,
    /// β, fibre damping (dimensionless, in units of F_max per normalised velocity).
    #[serde(default)]
    pub fiber_damping: f64,
    /// Active force-length curve f(l) of eq. 3.3.
    #[serde(default)]
    pub force_length: ActiveForceLengthCurve,
    /// Force-velocity curve g(v) of eq. 3.2.
    #[serde(default)]
    pub force_velocity: ForceVelocityCurve,
    /// Passive parallel element.
    #[serde(default)]
    pub passive: PassiveForceLengthCurve,
    /// Where the passive element sits.
    #[serde(default)]
    pub passive_arrangement: PassiveArrangement,
    /// Series element (tendon) curve.
    #[serde(default)]
    pub tendon_curve: TendonForceLengthCurve,
    /// Rigid or elastic tendon.
    #[serde(default)]
    pub tendon: TendonCompliance,
}

/// Fibre geometry at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiberGeometry {
    /// l_M \[m\].
    pub fiber_length: f64,
    /// cos α.
    pub cos_pennation: f64,
}

/// Every force of the unit at one instant \[N\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MuscleForces {
    /// F_CE = F_max·q·f(l)·g(v), along the fibre (eq. 3.5).
    pub active_fiber_force: f64,
    /// F_PE, along the fibre (parallel-to-fibre) or along the line of pull (across-unit).
    pub passive_force: f64,
    /// Damping force along the fibre, F_max·β·ṽ.
    pub damping_force: f64,
    /// Total force along the fibre (CE + damping, + PE when parallel to the fibre).
    pub fiber_force: f64,
    /// F_SE = fibre force × cos α (Zajac 1989).
    pub tendon_force: f64,
    /// Force at the unit's ends, F_mus = F_SE (+ F_PE when across the unit).
    pub muscle_tendon_force: f64,
}

/// The residual of the implicit elastic-tendon formulation and its exact partial derivatives.
///
/// De Groote et al. (2016), as OpenSim Moco imposes it at every collocation point: with the
/// normalised tendon force f̃_T as state and its rate ḟ_T as an extra control,
/// `r = f̃_T − F_M·cos α / F_max = 0`, where `l_T = l_ts·f_T⁻¹(f̃_T)`, the fibre geometry follows
/// from `l_MT − l_T`, `v_T = l_ts·ḟ_T / f_T'(l̃_T)` and `v_M = (v_MT − v_T)·cos α`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TendonEquilibrium {
    /// r (dimensionless, in units of F_max).
    pub residual: f64,
    /// ∂r/∂q.
    pub d_activation: f64,
    /// ∂r/∂f̃_T.
    pub d_tendon_force: f64,
    /// ∂r/∂ḟ_T.
    pub d_tendon_force_rate: f64,
    /// ∂r/∂l_MT [1/m].
    pub d_muscle_tendon_length: f64,
    /// ∂r/∂v_MT [s/m].
    pub d_muscle_tendon_velocity: f64,
}

/// A rigid-tendon muscle-tendon force and its exact partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTendonForce {
    /// F_mus \[N\].
    pub force: f64,
    /// ∂F_mus/∂q \[N\].
    pub d_activation: f64,
    /// ∂F_mus/∂l_MT [N/m].
    pub d_muscle_tendon_length: f64,
    /// ∂F_mus/∂v_MT [N·s/m].
    pub d_muscle_tendon_velocity: f64,
}

/// The full state of the unit at one instant, as written to output files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleState {
    /// l_MT \[m\].
    pub muscle_tendon_length: f64,
    /// l_M \[m\].
    pub fiber_length: f64,
    /// dl_M/dt [m/s], positive when lengthening.
    pub fiber_velocity: f64,
    /// l_T \[m\].
    pub tendon_length: f64,
    /// α \[rad\].
    pub pennation_angle: f64,
    /// The forces.
    pub forces: MuscleForces,
}

impl HillTypeMuscle {
    fn default_max_contraction_velocity() -> f64 {
        10.0
    }

    /// A unit with the given F_max, l_opt and l_ts and every other setting at its default
    /// (no pennation, v_max = 10 l_opt/s, Gaussian f(l), Hill g(v), exponential PE, rigid tendon).
    pub fn new(
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
    ) -> Self {
        Self {
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal: 0.0,
            max_contraction_velocity: Self::default_max_contraction_velocity(),
            fiber_damping: 0.0,
            force_length: ActiveForceLengthCurve::default(),
            force_velocity: ForceVelocityCurve::default(),
            passive: PassiveForceLengthCurve::default(),
            passive_arrangement: PassiveArrangement::default(),
            tendon_curve: TendonForceLengthCurve::default(),
            tendon: TendonCompliance::default(),
        }
    }

    /// Checks every parameter, naming fields under `prefix` (e.g. `muscle`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(
            &format!("{prefix}.max_isometric_force"),
            self.max_isometric_force,
        )?;
        require_positive(
            &format!("{prefix}.optimal_fiber_length"),
            self.optimal_fiber_length,
        )?;
        require_positive(
            &format!("{prefix}.tendon_slack_length"),
            self.tendon_slack_length,
        )?;
        require_positive(
            &format!("{prefix}.max_contraction_velocity"),
            self.max_contraction_velocity,
        )?;
        require_non_negative(&format!("{prefix}.fiber_damping"), self.fiber_damping)?;
        let alpha = self.pennation_angle_at_optimal;
        if !(alpha.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&alpha)) {
            return Err(Error::invalid(
                format!("{prefix}.pennation_angle_at_optimal"),
                format!("must lie in [0, π/2) rad (below 90°), got {alpha} rad"),
            ));
        }
        self.force_length
            .validate(&format!("{prefix}.force_length"))?;
        self.force_velocity
            .validate(&format!("{prefix}.force_velocity"))?;
        self.passive.validate(&format!("{prefix}.passive"))?;
        self.tendon_curve
            .validate(&format!("{prefix}.tendon_curve"))
    }

    /// The constant fibre width `w = l_opt·sin α_opt` \[m\] (planimetric model).
    pub fn fiber_width(&self) -> f64 {
        self.optimal_fiber_length * self.pennation_angle_at_optimal.sin()
    }

    /// Muscle-tendon length at which the unit is slack with the fibre at its optimal length:
    /// `l_opt·cos α_opt + l_ts` \[m\].
    pub fn slack_muscle_tendon_length(&self) -> f64 {
        self.optimal_fiber_length * self.pennation_angle_at_optimal.cos() + self.tendon_slack_length
    }

    /// Fibre length and pennation from the fibre's projection on the line of pull,
    /// `l_MT − l_T` \[m\], which must be positive.
    pub fn fiber_geometry(&self, projected_length: f64) -> Result<FiberGeometry> {
        if !(projected_length.is_finite() && projected_length > 0.0) {
            return Err(Error::NoSolution(format!(
                "the fibre's projection on the line of pull is {} m: the muscle-tendon \
                 length is shorter than the tendon",
                number(projected_length)
            )));
        }
        let w = self.fiber_width();
        let fiber_length = projected_length.hypot(w);
        Ok(FiberGeometry {
            fiber_length,
            cos_pennation: projected_length / fiber_length,
        })
    }

    /// Fibre geometry from the fibre length itself (`l_M > w` required).
    pub fn geometry_from_fiber_length(&self, fiber_length: f64) -> Result<FiberGeometry> {
        let w = self.fiber_width();
        if !(fiber_length.is_finite() && fiber_length > w) {
            return Err(Error::NoSolution(format!(
                "fibre length {fiber_length} m is not longer than the fibre width {w} m"
            )));
        }
        Ok(FiberGeometry {
            fiber_length,
            cos_pennation: (fiber_length * fiber_length - w * w).sqrt() / fiber_length,
        })
    }

    /// Normalised length of the passive element (fibre length, or the whole unit's length for
    /// [`PassiveArrangement::AcrossUnit`]).
    fn passive_normalized_length(&self, fiber_length: f64, muscle_tendon_length: f64) -> f64 {
        match self.passive_arrangement {
            PassiveArrangement::ParallelToFiber => fiber_length / self.optimal_fiber_length,
            PassiveArrangement::AcrossUnit => {
                1.0 + (muscle_tendon_length - self.slack_muscle_tendon_length())
                    / self.optimal_fiber_length
            }
        }
    }

    /// All forces for activation `q`, fibre length and velocity (dl_M/dt) and pennation, at
    /// muscle-tendon length `muscle_tendon_length` (which only the across-unit PE needs).
    pub fn forces(
        &self,
        activation: f64,
        geometry: FiberGeometry,
        fiber_velocity: f64,
        muscle_tendon_length: f64,
    ) -> MuscleForces {
        let f_max = self.max_isometric_force;
        let normalized_length = geometry.fiber_length / self.optimal_fiber_length;
        let nu = -fiber_velocity / (self.max_contraction_velocity * self.optimal_fiber_length);
        let active_fiber_force = f_max
            * activation
            * self.force_length.value(normalized_length)
            * self.force_velocity.value(nu);
        let damping_force = -f_max * self.fiber_damping * nu;
        let passive_force = f_max
            * self
                .passive
                .value(self.passive_normalized_length(geometry.fiber_length, muscle_tendon_length));
        let (fiber_force, across) = match self.passive_arrangement {
            PassiveArrangement::ParallelToFiber => {
                (active_fiber_force + damping_force + passive_force, 0.0)
            }
            PassiveArrangement::AcrossUnit => (active_fiber_force + damping_force, passive_force),
        };
        let tendon_force = fiber_force * geometry.cos_pennation;
        MuscleForces {
            active_fiber_force,
            passive_force,
            damping_force,
            fiber_force,
            tendon_force,
            muscle_tendon_force: tendon_force + across,
        }
    }

    /// Rigid tendon: the state of the unit at length `l_MT` and lengthening rate `v_MT`.
    /// The fibre velocity is `v_M = v_MT·cos α` (exact for constant width).
    pub fn rigid_tendon_state(
        &self,
        activation: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<MuscleState> {
        let geometry = self.fiber_geometry(muscle_tendon_length - self.tendon_slack_length)?;
        let fiber_velocity = muscle_tendon_velocity * geometry.cos_pennation;
        Ok(MuscleState {
            muscle_tendon_length,
            fiber_length: geometry.fiber_length,
            fiber_velocity,
            tendon_length: self.tendon_slack_length,
            pennation_angle: geometry.cos_pennation.acos(),
            forces: self.forces(activation, geometry, fiber_velocity, muscle_tendon_length),
        })
    }

    /// Solves the fibre force balance along the fibre for the normalised shortening velocity ν:
    /// `q·f_L·g(ν) − β·ν = target`, where `target` is the required fibre force over F_max less
    /// the passive force (when parallel to the fibre). The left side strictly decreases in ν.
    ///
    /// This is where the inversion of g(v) is singular at zero activation; with fibre damping
    /// β > 0 the equation always has exactly one root (Millard et al. 2013), without it the
    /// root exists only for `q·f_L > 0` and a target inside the curve's range.
    pub fn solve_shortening_velocity(
        &self,
        activation: f64,
        normalized_length: f64,
        target: f64,
    ) -> Result<f64> {
        let scale = activation * self.force_length.value(normalized_length);
        let beta = self.fiber_damping;
        if beta == 0.0 {
            if scale <= 0.0 {
                return Err(Error::NoSolution(format!(
                    "the fibre force balance cannot be inverted for the fibre velocity: \
                     activation × f(l) = {scale} and there is no fibre damping \
                     (set fiber_damping > 0, e.g. 0.01)"
                )));
            }
            let g = target / scale;
            let nu = self.force_velocity.inverse(g);
            if !nu.is_finite() {
                return Err(Error::NoSolution(format!(
                    "required force-velocity multiplier {g} is outside the curve's range \
                     (set fiber_damping > 0 to allow it)"
                )));
            }
            return Ok(nu);
        }
        let fv = &self.force_velocity;
        solve_monotone(
            |nu| {
                (
                    scale * fv.value(nu) - beta * nu - target,
                    scale * fv.derivative(nu) - beta,
                )
            },
            0.0,
            0.5,
            1e-14,
        )
        .ok_or_else(|| {
            Error::NoSolution(format!(
                "no fibre velocity balances a normalised fibre force of {target}"
            ))
        })
    }

    /// Elastic tendon: the state of the unit and the rate of change of the normalised tendon
    /// force f̃_T (the state), at length `l_MT` and lengthening rate `v_MT`.
    ///
    /// The tendon force fixes the tendon length (`l_T = l_ts·f_T⁻¹(f̃_T)`), hence the fibre
    /// geometry; the fibre force balance `F_max·f̃_T = F_fibre·cos α` gives the fibre velocity;
    /// the tendon then stretches at `v_T = v_MT − v_M/cos α`, so
    /// `df̃_T/dt = f_T'(l̃_T)·v_T/l_ts`.
    pub fn elastic_tendon_derivative(
        &self,
        activation: f64,
        normalized_tendon_force: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<(f64, MuscleState)> {
        if normalized_tendon_force.is_nan()
            || normalized_tendon_force <= self.tendon_curve.min_force()
        {
            return Err(Error::NoSolution(format!(
                "the normalised tendon force {normalized_tendon_force} is outside the tendon \
                 curve's range (above {}): an integration step too long for this stiff tendon?",
                self.tendon_curve.min_force()
            )));
        }
        let normalized_tendon_length = self.tendon_curve.inverse(normalized_tendon_force);
        let tendon_length = self.tendon_slack_length * normalized_tendon_length;
        let geometry = self.fiber_geometry(muscle_tendon_length - tendon_length)?;
        let normalized_length = geometry.fiber_length / self.optimal_fiber_length;
        let passive_along_fiber = match self.passive_arrangement {
            PassiveArrangement::ParallelToFiber => self.passive.value(normalized_length),
            PassiveArrangement::AcrossUnit => 0.0,
        };
        let target = normalized_tendon_force / geometry.cos_pennation - passive_along_fiber;
        let nu = self.solve_shortening_velocity(activation, normalized_length, target)?;
        let fiber_velocity = -nu * self.max_contraction_velocity * self.optimal_fiber_length;
        let tendon_velocity = muscle_tendon_velocity - fiber_velocity / geometry.cos_pennation;
        let derivative = self.tendon_curve.derivative(normalized_tendon_length) * tendon_velocity
            / self.tendon_slack_length;
        let forces = self.forces(activation, geometry, fiber_velocity, muscle_tendon_length);
        Ok((
            derivative,
            MuscleState {
                muscle_tendon_length,
                fiber_length: geometry.fiber_length,
                fiber_velocity,
                tendon_length,
                pennation_angle: geometry.cos_pennation.acos(),
                forces,
            },
        ))
    }

    /// The isometric tendon-force residual `f̃_T − (q·f_L + f_P)·cos α` (ν = 0) at tendon force
    /// f̃_T and length `l_MT`; its root is the static equilibrium of an elastic tendon.
    pub fn isometric_equilibrium_residual(
        &self,
        activation: f64,
        normalized_tendon_force: f64,
        muscle_tendon_length: f64,
    ) -> Result<f64> {
        let tendon_length =
            self.tendon_slack_length * self.tendon_curve.inverse(normalized_tendon_force);
        let geometry = self.fiber_geometry(muscle_tendon_length - tendon_length)?;
        let forces = self.forces(activation, geometry, 0.0, muscle_tendon_length);
        Ok(normalized_tendon_force - forces.tendon_force / self.max_isometric_force)
    }

    /// The normalised tendon force at which an elastic tendon is in static equilibrium with a
    /// fibre at rest (ν = 0), for activation `q` and length `l_MT` — the natural initial state.
    pub fn equilibrium_tendon_force(
        &self,
        activation: f64,
        muscle_tendon_length: f64,
    ) -> Result<f64> {
        // The residual increases with f̃_T (tendon stretches, fibre shortens); find where the
        // projection still is positive, then bracket.
        let min_force = self.tendon_curve.min_force().max(0.0);
        let mut high = 1.0;
        // A tendon force that leaves the fibre no room counts as "too high": a finite positive
        // stand-in, so that the bisection can move away from it.
        let residual = |f: f64| {
            self.isometric_equilibrium_residual(activation, f, muscle_tendon_length)
                .unwrap_or(f64::MAX)
        };
        let r_low =
            self.isometric_equilibrium_residual(activation, min_force, muscle_tendon_length)?;
        if r_low >= 0.0 {
            return Ok(min_force);
        }
        while residual(high) < 0.0 {
            high *= 2.0;
            if high > 1e6 {
                return Err(Error::NoSolution(format!(
                    "no tendon force balances the fibre at l_MT = {muscle_tendon_length} m"
                )));
            }
        }
        // Plain bisection (a NaN slope disables the Newton step): this runs once per start.
        solve_bracketed(|f| (residual(f), f64::NAN), min_force, high, 1e-15).ok_or_else(|| {
            Error::NoSolution(format!(
                "no tendon force balances the fibre at l_MT = {muscle_tendon_length} m"
            ))
        })
    }

    /// The fibre force over F_max, `m = q·f_L·g(ν) + f_P + β·ṽ` (f_P only when parallel to the
    /// fibre), and its partials (∂m/∂q, ∂m/∂l̃_M, ∂m/∂ṽ) at normalised length `l` and
    /// normalised lengthening velocity `v_tilde = −ν`.
    fn normalized_fiber_force(&self, activation: f64, l: f64, v_tilde: f64) -> [f64; 4] {
        self.fiber_curves(l, v_tilde).normalized_force(activation)
    }

    /// The curves of the fibre force at normalised length `l` and lengthening velocity
    /// `v_tilde`: every factor of m that does not depend on the activation.
    fn fiber_curves(&self, l: f64, v_tilde: f64) -> FiberCurves {
        let (passive, passive_slope) = match self.passive_arrangement {
            PassiveArrangement::ParallelToFiber => {
                (self.passive.value(l), self.passive.derivative(l))
            }
            PassiveArrangement::AcrossUnit => (0.0, 0.0),
        };
        FiberCurves {
            force_length: self.force_length.value(l),
            force_length_slope: self.force_length.derivative(l),
            force_velocity: self.force_velocity.value(-v_tilde),
            force_velocity_slope: self.force_velocity.derivative(-v_tilde),
            passive,
            passive_slope,
            damping: self.fiber_damping,
            damping_force: self.fiber_damping * v_tilde,
        }
    }

    /// The implicit elastic-tendon residual (De Groote et al. 2016) and its exact partials at
    /// activation q, normalised tendon force f̃_T and its rate ḟ_T [1/s], muscle-tendon length
    /// l_MT \[m\] and lengthening rate v_MT [m/s]. See [`TendonEquilibrium`].
    pub fn tendon_equilibrium(
        &self,
        activation: f64,
        normalized_tendon_force: f64,
        normalized_tendon_force_rate: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<TendonEquilibrium> {
        let (l_opt, l_ts) = (self.optimal_fiber_length, self.tendon_slack_length);
        let velocity_scale = self.max_contraction_velocity * l_opt;
        let tendon = &self.tendon_curve;
        let (normalized_tendon_length, slope) = self.stiff_tendon(normalized_tendon_force)?;
        // κ = dl̃_T/df̃_T = 1/f_T', dκ/df̃_T = −f_T''·κ³.
        let kappa = 1.0 / slope;
        let d_kappa = -tendon.second_derivative(normalized_tendon_length) * kappa * kappa * kappa;
        let geometry =
            self.fiber_geometry(muscle_tendon_length - l_ts * normalized_tendon_length)?;
        let (fiber_length, cos_alpha) = (geometry.fiber_length, geometry.cos_pennation);
        let width = self.fiber_width();
        let tendon_velocity = l_ts * normalized_tendon_force_rate * kappa;
        let relative_velocity = muscle_tendon_velocity - tendon_velocity;
        let fiber_velocity = relative_velocity * cos_alpha;
        let [m, dm_da, dm_dl, dm_dv] = self.normalized_fiber_force(
            activation,
            fiber_length / l_opt,
            fiber_velocity / velocity_scale,
        );

        // Derivatives of the projection p = l_MT − l_T and the tendon velocity.
        let d_cos_dp = width * width / (fiber_length * fiber_length * fiber_length);
        let partial = |dp: f64, d_relative_velocity: f64| {
            let d_fiber_length = cos_alpha * dp;
            let d_cos = d_cos_dp * dp;
            let d_fiber_velocity = d_relative_velocity * cos_alpha + relative_velocity * d_cos;
            -((dm_dl * d_fiber_length / l_opt + dm_dv * d_fiber_velocity / velocity_scale)
                * cos_alpha
                + m * d_cos)
        };
        let dp_dforce = -l_ts * kappa;
        let dv_t_dforce = l_ts * normalized_tendon_force_rate * d_kappa;
        Ok(TendonEquilibrium {
            residual: normalized_tendon_force - m * cos_alpha,
            d_activation: -dm_da * cos_alpha,
            d_tendon_force: 1.0 + partial(dp_dforce, -dv_t_dforce),
            d_tendon_force_rate: partial(0.0, -l_ts * kappa),
            d_muscle_tendon_length: partial(1.0, 0.0),
            d_muscle_tendon_velocity: partial(0.0, 1.0),
        })
    }

    /// l̃_T = f_T⁻¹(f̃_T) and the slope f_T′ there; an error where the curve is flat (the
    /// implicit formulation divides by the slope).
    fn stiff_tendon(&self, normalized_tendon_force: f64) -> Result<(f64, f64)> {
        let length = self.tendon_curve.inverse(normalized_tendon_force);
        let slope = self.tendon_curve.derivative(length);
        if !(slope.is_finite() && slope > 0.0) {
            return Err(Error::NoSolution(format!(
                "the tendon curve is flat at the normalised tendon force {normalized_tendon_force}: \
                 the implicit formulation needs a tendon force inside the curve's stiff range"
            )));
        }
        Ok((length, slope))
    }

    /// The exact Hessian of the elastic-tendon residual r of [`HillTypeMuscle::tendon_equilibrium`]
    /// in (q, f̃_T, ḟ_T, l_MT, v_MT), rows and columns in that order: De Groote et al. (2016)'s
    /// construction evaluated on second-order jets. With κ = dl̃_T/df̃_T = 1/f_T′ (so
    /// κ′ = −f_T″κ³ and κ″ = −f_T‴κ⁴ + 3f_T″²κ⁵), the projection p = l_MT − l_ts·l̃_T and the
    /// relative velocity ρ = v_MT − l_ts·ḟ_T·κ, `r = f̃_T − m·cos α` (see
    /// `HillTypeMuscle::fiber_force_along_tendon`).
    pub fn tendon_equilibrium_hessian(
        &self,
        activation: f64,
        normalized_tendon_force: f64,
        normalized_tendon_force_rate: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<[[f64; 5]; 5]> {
        let l_ts = self.tendon_slack_length;
        let tendon = &self.tendon_curve;
        let (tendon_length, slope) = self.stiff_tendon(normalized_tendon_force)?;
        let (f2, f3) = (
            tendon.second_derivative(tendon_length),
            tendon.third_derivative(tendon_length),
        );
        let kappa = 1.0 / slope;
        let kappa1 = -f2 * kappa.powi(3);
        let kappa2 = -f3 * kappa.powi(4) + 3.0 * f2 * f2 * kappa.powi(5);
        let q = Jet::<5>::variable(activation, 0);
        let force = Jet::variable(normalized_tendon_force, 1);
        let rate = Jet::variable(normalized_tendon_force_rate, 2);
        let length = Jet::variable(muscle_tendon_length, 3);
        let velocity = Jet::variable(muscle_tendon_velocity, 4);
        let tendon_length = force.compose(tendon_length, kappa, kappa1);
        let kappa = force.compose(kappa, kappa1, kappa2);
        let projection = length - tendon_length * l_ts;
        let relative_velocity = velocity - rate * kappa * l_ts;
        let along = self.fiber_force_along_tendon(q, projection, relative_velocity)?;
        Ok((force - along).hessian)
    }

    /// The exact Hessian of the rigid-tendon force F_mus of [`HillTypeMuscle::rigid_tendon_force`]
    /// in (q, l_MT, v_MT) \[N per unit of each\]: `F_mus = F_max·(m·cos α + f_P,unit)` with the
    /// projection l_MT − l_ts and the fibre's velocity v_MT·cos α (eq. 3.5), evaluated on
    /// second-order jets (`HillTypeMuscle::fiber_force_along_tendon`).
    pub fn rigid_tendon_force_hessian(
        &self,
        activation: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<[[f64; 3]; 3]> {
        let l_opt = self.optimal_fiber_length;
        let q = Jet::<3>::variable(activation, 0);
        let length = Jet::variable(muscle_tendon_length, 1);
        let velocity = Jet::variable(muscle_tendon_velocity, 2);
        let projection = length + (-self.tendon_slack_length);
        let mut force = self.fiber_force_along_tendon(q, projection, velocity)?;
        if self.passive_arrangement == PassiveArrangement::AcrossUnit {
            let l = 1.0 + (muscle_tendon_length - self.slack_muscle_tendon_length()) / l_opt;
            force = force
                + length.compose(
                    self.passive.value(l),
                    self.passive.derivative(l) / l_opt,
                    self.passive.second_derivative(l) / (l_opt * l_opt),
                );
        }
        Ok(force.scale(self.max_isometric_force).hessian)
    }

    /// The normalised fibre force along the tendon, m·cos α, as a jet, from jets of the
    /// activation q, the fibre's projection p on the line of pull and the relative velocity ρ
    /// of the unit over the tendon: l_M = √(p² + w²) (so dl_M/dp = cos α), cos α = p/l_M
    /// (d cos α/dp = w²/l_M³, d² cos α/dp² = −3w²p/l_M⁵), ṽ = ρ·cos α/(v_max·l_opt) and
    /// `m = q·f_L(l̃_M)·f_V(−ṽ) + f_P(l̃_M) + β·ṽ` (eq. 3.5; f_P only parallel to the fibre).
    fn fiber_force_along_tendon<const N: usize>(
        &self,
        activation: Jet<N>,
        projection: Jet<N>,
        relative_velocity: Jet<N>,
    ) -> Result<Jet<N>> {
        let l_opt = self.optimal_fiber_length;
        let velocity_scale = self.max_contraction_velocity * l_opt;
        let p = projection.value;
        let geometry = self.fiber_geometry(p)?;
        let (fiber_length, cos) = (geometry.fiber_length, geometry.cos_pennation);
        let w2 = self.fiber_width().powi(2);
        let cos_p = w2 / fiber_length.powi(3);
        let cos_pp = -3.0 * w2 * p / fiber_length.powi(5);
        let cos = projection.compose(cos, cos_p, cos_pp);
        let l = projection.compose(fiber_length, cos.value, cos_p) * (1.0 / l_opt);
        let v_tilde = relative_velocity * cos * (1.0 / velocity_scale);
        let (l0, nu) = (l.value, -v_tilde.value);
        let force_length = l.compose(
            self.force_length.value(l0),
            self.force_length.derivative(l0),
            self.force_length.second_derivative(l0),
        );
        // f_V(−ṽ): the curve is a function of the shortening velocity ν = −ṽ.
        let force_velocity = v_tilde.compose(
            self.force_velocity.value(nu),
            -self.force_velocity.derivative(nu),
            self.force_velocity.second_derivative(nu),
        );
        let mut m = activation * force_length * force_velocity + v_tilde * self.fiber_damping;
        if self.passive_arrangement == PassiveArrangement::ParallelToFiber {
            m = m + l.compose(
                self.passive.value(l0),
                self.passive.derivative(l0),
                self.passive.second_derivative(l0),
            );
        }
        Ok(m * cos)
    }

    /// The rigid-tendon muscle-tendon force F_mus and its exact partials at activation q,
    /// length l_MT and lengthening rate v_MT (see [`HillTypeMuscle::rigid_tendon_state`]).
    pub fn rigid_tendon_force(
        &self,
        activation: f64,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<RigidTendonForce> {
        Ok(self
            .rigid_tendon_point(muscle_tendon_length, muscle_tendon_velocity)?
            .force(activation))
    }

    /// The rigid-tendon unit at length l_MT and lengthening rate v_MT, ready to give F_mus at
    /// any activation ([`RigidTendonPoint::force`]): with a rigid tendon the fibre's length,
    /// velocity and pennation follow from l_MT and v_MT alone (eq. 3.5), so only the
    /// activation's factor of eq. 3.5 is left.
    pub fn rigid_tendon_point(
        &self,
        muscle_tendon_length: f64,
        muscle_tendon_velocity: f64,
    ) -> Result<RigidTendonPoint> {
        let l_opt = self.optimal_fiber_length;
        let velocity_scale = self.max_contraction_velocity * l_opt;
        let geometry = self.fiber_geometry(muscle_tendon_length - self.tendon_slack_length)?;
        let (fiber_length, cos_alpha) = (geometry.fiber_length, geometry.cos_pennation);
        let width = self.fiber_width();
        let fiber_velocity = muscle_tendon_velocity * cos_alpha;
        let curves = self.fiber_curves(fiber_length / l_opt, fiber_velocity / velocity_scale);
        let (across, across_slope) = match self.passive_arrangement {
            PassiveArrangement::ParallelToFiber => (0.0, 0.0),
            PassiveArrangement::AcrossUnit => {
                let l = self.passive_normalized_length(fiber_length, muscle_tendon_length);
                (self.passive.value(l), self.passive.derivative(l) / l_opt)
            }
        };
        Ok(RigidTendonPoint {
            curves,
            max_isometric_force: self.max_isometric_force,
            optimal_fiber_length: l_opt,
            velocity_scale,
            muscle_tendon_velocity,
            cos_alpha,
            d_cos: width * width / (fiber_length * fiber_length * fiber_length),
            across,
            across_slope,
        })
    }
}

/// The factors of the normalised fibre force `m = q·f_L·g + f_P + β·ṽ` at one fibre length
/// and velocity (eq. 3.5 with the curves of eqs. 3.2–3.4), and their slopes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FiberCurves {
    /// f_L(l̃_M).
    force_length: f64,
    /// f_L'(l̃_M).
    force_length_slope: f64,
    /// g(ν), ν = −ṽ.
    force_velocity: f64,
    /// g'(ν).
    force_velocity_slope: f64,
    /// f_P(l̃_M) (zero unless parallel to the fibre).
    passive: f64,
    /// f_P'(l̃_M).
    passive_slope: f64,
    /// β.
    damping: f64,
    /// β·ṽ.
    damping_force: f64,
}

impl FiberCurves {
    /// m and its partials (∂m/∂q, ∂m/∂l̃_M, ∂m/∂ṽ) at activation q.
    fn normalized_force(&self, activation: f64) -> [f64; 4] {
        let (f_l, g) = (self.force_length, self.force_velocity);
        [
            activation * f_l * g + self.passive + self.damping_force,
            f_l * g,
            activation * self.force_length_slope * g + self.passive_slope,
            -activation * f_l * self.force_velocity_slope + self.damping,
        ]
    }
}

/// A rigid-tendon unit at one muscle–tendon length and lengthening rate (see
/// [`HillTypeMuscle::rigid_tendon_point`]); F_mus is affine in the activation q, so a
/// prescribed motion's points are computed once for every activation an optimiser tries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTendonPoint {
    curves: FiberCurves,
    max_isometric_force: f64,
    optimal_fiber_length: f64,
    /// v_max·l_opt [m/s].
    velocity_scale: f64,
    /// v_MT [m/s].
    muscle_tendon_velocity: f64,
    cos_alpha: f64,
    /// ∂cos α/∂l_MT [1/m].
    d_cos: f64,
    /// The passive force across the unit over F_max, and its slope in l_MT [1/m].
    across: f64,
    across_slope: f64,
}

impl RigidTendonPoint {
    /// F_mus and its exact partials at activation q.
    pub fn force(&self, activation: f64) -> RigidTendonForce {
        let [m, dm_da, dm_dl, dm_dv] = self.curves.normalized_force(activation);
        let (cos_alpha, d_cos) = (self.cos_alpha, self.d_cos);
        let (f_max, velocity_scale) = (self.max_isometric_force, self.velocity_scale);
        let d_length = (dm_dl * cos_alpha / self.optimal_fiber_length
            + dm_dv * self.muscle_tendon_velocity * d_cos / velocity_scale)
            * cos_alpha
            + m * d_cos;
        RigidTendonForce {
            force: f_max * (m * cos_alpha + self.across),
            d_activation: f_max * dm_da * cos_alpha,
            d_muscle_tendon_length: f_max * (d_length + self.across_slope),
            d_muscle_tendon_velocity: f_max * dm_dv * cos_alpha * cos_alpha / velocity_scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::{DeGrooteForceLength, DeGrooteForceVelocity, DeGrootePassive};

    fn pennate_muscle(arrangement: PassiveArrangement) -> HillTypeMuscle {
        HillTypeMuscle {
            pennation_angle_at_optimal: 0.3,
            fiber_damping: 0.02,
            passive_arrangement: arrangement,
            force_length: ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength::default()),
            force_velocity: ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity::default()),
            passive: PassiveForceLengthCurve::DeGroote2016(DeGrootePassive::default()),
            ..HillTypeMuscle::new(600.0, 0.12, 0.20)
        }
    }

    /// Central difference of `f` at `x` with a relative step.
    fn central(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * x.abs().max(1e-3);
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    fn close(exact: f64, approximate: f64, label: &str) {
        let tolerance = 1e-6 * exact.abs().max(1e-2);
        assert!(
            (exact - approximate).abs() <= tolerance,
            "{label}: exact {exact}, FD {approximate}"
        );
    }

    #[test]
    fn tendon_equilibrium_partials_match_finite_differences() {
        for arrangement in [
            PassiveArrangement::ParallelToFiber,
            PassiveArrangement::AcrossUnit,
        ] {
            let muscle = pennate_muscle(arrangement);
            let (q, f, rate, l, v) = (0.6, 0.4, 2.5, 0.33, -0.15);
            let r = |q: f64, f: f64, rate: f64, l: f64, v: f64| {
                muscle
                    .tendon_equilibrium(q, f, rate, l, v)
                    .unwrap()
                    .residual
            };
            let e = muscle.tendon_equilibrium(q, f, rate, l, v).unwrap();
            close(e.d_activation, central(|x| r(x, f, rate, l, v), q), "q");
            close(e.d_tendon_force, central(|x| r(q, x, rate, l, v), f), "f̃_T");
            close(
                e.d_tendon_force_rate,
                central(|x| r(q, f, x, l, v), rate),
                "ḟ_T",
            );
            close(
                e.d_muscle_tendon_length,
                central(|x| r(q, f, rate, x, v), l),
                "l_MT",
            );
            close(
                e.d_muscle_tendon_velocity,
                central(|x| r(q, f, rate, l, x), v),
                "v_MT",
            );
        }
    }

    /// The jets' Hessian of the tendon equilibrium in (q, f̃_T, ḟ_T, l_MT, v_MT) and of the
    /// rigid-tendon force in (q, l_MT, v_MT) equal the central differences of the exact
    /// partials, for both passive arrangements, shortening and lengthening, at a pennate
    /// muscle (so that every term of cos α's chain rule counts).
    #[test]
    fn tendon_hessians_match_differences_of_the_partials() {
        fn check<const N: usize>(
            label: &str,
            at: [f64; N],
            exact: [[f64; N]; N],
            gradient: impl Fn([f64; N]) -> [f64; N],
        ) {
            let scale = exact.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
            for b in 0..N {
                let h = 1e-6 * at[b].abs().max(1.0);
                let (mut plus, mut minus) = (at, at);
                plus[b] += h;
                minus[b] -= h;
                let (gp, gm) = (gradient(plus), gradient(minus));
                for a in 0..N {
                    let difference = (gp[a] - gm[a]) / (2.0 * h);
                    assert!(
                        (exact[a][b] - difference).abs() <= 1e-6 * scale,
                        "{label} H[{a}][{b}] = {} vs {difference}",
                        exact[a][b]
                    );
                }
            }
        }
        for arrangement in [
            PassiveArrangement::ParallelToFiber,
            PassiveArrangement::AcrossUnit,
        ] {
            let muscle = pennate_muscle(arrangement);
            let label = format!("{arrangement:?}");
            for (q, f, rate, l, v) in [(0.6, 0.4, 2.5, 0.33, -0.15), (0.3, 0.8, -4.0, 0.34, 0.2)] {
                let exact = muscle.tendon_equilibrium_hessian(q, f, rate, l, v).unwrap();
                check(&label, [q, f, rate, l, v], exact, |w| {
                    let e = muscle
                        .tendon_equilibrium(w[0], w[1], w[2], w[3], w[4])
                        .unwrap();
                    [
                        e.d_activation,
                        e.d_tendon_force,
                        e.d_tendon_force_rate,
                        e.d_muscle_tendon_length,
                        e.d_muscle_tendon_velocity,
                    ]
                });
                let exact = muscle.rigid_tendon_force_hessian(q, l, v).unwrap();
                check(&label, [q, l, v], exact, |w| {
                    let f = muscle.rigid_tendon_force(w[0], w[1], w[2]).unwrap();
                    [
                        f.d_activation,
                        f.d_muscle_tendon_length,
                        f.d_muscle_tendon_velocity,
                    ]
                });
            }
        }
    }

    #[test]
    fn tendon_equilibrium_vanishes_on_the_explicit_solution() {
        // The explicit formulation's tendon-force rate at a state must make the implicit
        // residual zero there (both describe the same dynamics).
        let muscle = pennate_muscle(PassiveArrangement::ParallelToFiber);
        let (q, f, l, v) = (0.7, 0.5, 0.32, 0.1);
        let (rate, _) = muscle.elastic_tendon_derivative(q, f, l, v).unwrap();
        let e = muscle.tendon_equilibrium(q, f, rate, l, v).unwrap();
        assert!(e.residual.abs() < 1e-12, "residual {}", e.residual);
    }

    #[test]
    fn rigid_tendon_force_and_partials() {
        for arrangement in [
            PassiveArrangement::ParallelToFiber,
            PassiveArrangement::AcrossUnit,
        ] {
            let muscle = pennate_muscle(arrangement);
            let (q, l, v) = (0.45, 0.335, -0.4);
            let force = |q: f64, l: f64, v: f64| muscle.rigid_tendon_force(q, l, v).unwrap().force;
            let state = muscle.rigid_tendon_state(q, l, v).unwrap();
            let rigid = muscle.rigid_tendon_force(q, l, v).unwrap();
            assert!((rigid.force - state.forces.muscle_tendon_force).abs() < 1e-9);
            close(rigid.d_activation, central(|x| force(x, l, v), q), "q");
            close(
                rigid.d_muscle_tendon_length,
                central(|x| force(q, x, v), l),
                "l_MT",
            );
            close(
                rigid.d_muscle_tendon_velocity,
                central(|x| force(q, l, x), v),
                "v_MT",
            );
        }
    }
}
