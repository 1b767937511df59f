//! Forward simulation of one Hill-type muscle-tendon unit and its activation dynamics under a
//! given excitation and loading condition.
//!
//! The states are the activation states (eq. 3.6 or De Groote 2016) and, where the contraction
//! has one, the normalised tendon force (elastic tendon, length-driven) or the fibre length
//! (after an isotonic release). They are integrated with the classical fourth-order Runge–Kutta
//! method on a fixed step, with the step shortened so that every discontinuity of the inputs
//! (pulse edges, the release, ramp corners) and every output time is a step boundary; within
//! such a segment the right-hand side is smooth, so the method keeps its order 4 except where
//! the Winters–Stark switch τ_a ↔ τ_d makes the right-hand side's derivative jump. Every run is
//! repeated with half the step, and the change of the force is reported
//! ([`SimulationResult::step_change`]): a check on the step size that costs one extra run.

pub mod condition;
pub mod excitation;
pub mod output;
pub mod problem;
pub mod summary;

use serde::{Deserialize, Serialize};

use crate::error::{number, require_positive, Error, Result};
use crate::limits::Limits;
use crate::muscle::{
    ActivationDynamics, HillTypeMuscle, MuscleState, PassiveArrangement, TendonCompliance,
};
use crate::numerics::roots::solve_bracketed;

pub use condition::{LengthHistory, LoadingCondition};
pub use excitation::Excitation;
pub use problem::{SimulationProblem, Sweep, SweepParameter};
pub use summary::Summary;

/// Integration and output settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// Simulated time \[s\], from t = 0.
    pub duration: f64,
    /// Largest integration step \[s\] (default 1e-4).
    #[serde(default = "SimulationSettings::default_step")]
    pub step: f64,
    /// Interval between output samples \[s\] (default 1e-3).
    #[serde(default = "SimulationSettings::default_output_interval")]
    pub output_interval: f64,
    /// The work budget (not a key of the file: `--max-work` raises it): the most integration
    /// steps, duration / step and duration / the fastest activation time constant.
    #[serde(skip)]
    pub limits: Limits,
}

impl SimulationSettings {
    fn default_step() -> f64 {
        1e-4
    }
    fn default_output_interval() -> f64 {
        1e-3
    }

    /// Checks that all times are positive and the step is no longer than the output interval.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.duration"), self.duration)?;
        require_positive(&format!("{prefix}.step"), self.step)?;
        require_positive(&format!("{prefix}.output_interval"), self.output_interval)?;
        if self.step > self.output_interval {
            return Err(Error::invalid(
                format!("{prefix}.step"),
                format!(
                    "{} s is longer than the output interval {} s",
                    number(self.step),
                    number(self.output_interval)
                ),
            ));
        }
        if self.duration < 2.0 * self.step {
            return Err(Error::invalid(
                format!("{prefix}.duration"),
                format!(
                    "{} s is shorter than two integration steps of {} s",
                    number(self.duration),
                    number(self.step)
                ),
            ));
        }
        let steps = self.duration / self.step;
        let limit = self.limits.simulation_steps;
        if steps > limit {
            return Err(Error::invalid(
                format!("{prefix}.step"),
                format!(
                    "{} s gives duration / step = {steps:.3e} integration steps, above the \
                     limit of {limit:e}; {}",
                    number(self.step),
                    Limits::how_to_raise()
                ),
            ));
        }
        if self.duration / self.output_interval > 1e7 {
            return Err(Error::invalid(
                format!("{prefix}.output_interval"),
                "more than 10⁷ output samples".to_string(),
            ));
        }
        Ok(())
    }
}

/// One simulation: a muscle, its activation dynamics, what drives it and how it is loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The muscle-tendon unit.
    pub muscle: HillTypeMuscle,
    /// Its activation dynamics.
    pub activation: ActivationDynamics,
    /// The neural excitation u(t).
    pub excitation: Excitation,
    /// The loading condition.
    pub condition: LoadingCondition,
    /// Integration settings.
    pub settings: SimulationSettings,
}

/// The recorded state at one output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// t \[s\].
    pub time: f64,
    /// u(t).
    pub excitation: f64,
    /// The activation states (names in [`Trajectory::activation_state_names`]).
    pub activation_states: Vec<f64>,
    /// q(t), the active state of eq. 3.5.
    pub activation: f64,
    /// Lengths, velocities and forces of the unit.
    pub muscle: MuscleState,
}

/// A simulated time series.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Names of the activation states.
    pub activation_state_names: &'static [&'static str],
    /// Samples at the output times.
    pub samples: Vec<Sample>,
}

/// A trajectory with its step-size check and summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationResult {
    /// The trajectory at the requested step.
    pub trajectory: Trajectory,
    /// max |F(h) − F(h/2)| / max |F(h/2)| over the output times: the relative change of the
    /// muscle-tendon force when the step is halved (about 15× the error of the h/2 run for a
    /// fourth-order method).
    pub step_change: f64,
    /// Peak force, ripple and the other numbers users ask for.
    pub summary: Summary,
}

/// What the contraction state (the last entry of the state vector, when present) is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// l_MT prescribed (isometric, prescribed length, or isotonic before the release).
    LengthDriven,
    /// Constant load after an isotonic release; the fibre length is the contraction state.
    LoadClamped {
        /// The load carried after the release \[N\].
        load: f64,
    },
}

impl Simulation {
    /// Checks every part, naming fields as they appear in a problem file.
    pub fn validate(&self) -> Result<()> {
        self.muscle.validate("muscle")?;
        self.activation.validate("activation")?;
        self.excitation.validate("excitation")?;
        self.condition.validate("condition")?;
        self.settings.validate("simulation")?;
        self.check_time_constants()
    }

    /// Refuses activation time constants so short that the explicit integration would need
    /// more than `settings.limits.simulation_steps` steps (duration / τ), or a step above 2τ (where
    /// Runge–Kutta loses stability).
    fn check_time_constants(&self) -> Result<()> {
        use crate::muscle::ActivationDynamics as A;
        let constants: Vec<(&str, f64)> = match &self.activation {
            A::WintersStark(ws) => vec![
                ("excitation_time_constant", ws.excitation_time_constant),
                ("activation_time_constant", ws.activation_time_constant),
                ("deactivation_time_constant", ws.deactivation_time_constant),
            ],
            A::DeGroote2016(dg) => vec![
                ("activation_time_constant", dg.activation_time_constant),
                ("deactivation_time_constant", dg.deactivation_time_constant),
            ],
            A::FirstOrder(fo) => vec![("time_constant", fo.time_constant)],
        };
        let duration = self.settings.duration;
        let step = self.settings.step;
        for (key, tau) in constants {
            let steps = duration / tau;
            let limit = self.settings.limits.simulation_steps;
            if steps > limit {
                return Err(Error::invalid(
                    format!("activation.{key}"),
                    format!(
                        "{} s needs about duration / τ = {steps:.3e} integration steps, \
                         above the limit of {limit:e}; {}",
                        number(tau),
                        Limits::how_to_raise()
                    ),
                ));
            }
            if step > 2.0 * tau {
                return Err(Error::invalid(
                    format!("activation.{key}"),
                    format!(
                        "{} s is shorter than half the integration step simulation.step = \
                         {} s; shorten the step to at most 2τ",
                        number(tau),
                        number(step)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Runs the simulation (and its half-step check).
    pub fn run(&self) -> Result<SimulationResult> {
        self.validate()?;
        let trajectory = self.integrate(self.settings.step)?;
        let refined = self.integrate(0.5 * self.settings.step)?;
        let force = |s: &Sample| s.muscle.forces.muscle_tendon_force;
        let scale = refined
            .samples
            .iter()
            .map(|s| force(s).abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let step_change = trajectory
            .samples
            .iter()
            .zip(&refined.samples)
            .map(|(a, b)| (force(a) - force(b)).abs())
            .fold(0.0, f64::max)
            / scale;
        let summary = Summary::of(self, &trajectory);
        Ok(SimulationResult {
            trajectory,
            step_change,
            summary,
        })
    }

    /// The muscle-tendon length and its rate while the length is prescribed.
    fn prescribed_length(&self, t: f64) -> (f64, f64) {
        let slack = self.muscle.slack_muscle_tendon_length();
        match &self.condition {
            LoadingCondition::Isometric {
                muscle_tendon_length,
            }
            | LoadingCondition::Isotonic {
                muscle_tendon_length,
                ..
            } => (muscle_tendon_length.unwrap_or(slack), 0.0),
            LoadingCondition::PrescribedLength { length } => length.length_and_velocity(t),
        }
    }

    /// Writes dx/dt into `derivative` and returns the unit's state, at time t with excitation u.
    fn evaluate(
        &self,
        phase: Phase,
        t: f64,
        u: f64,
        x: &[f64],
        branch: Option<bool>,
        derivative: &mut [f64],
    ) -> Result<MuscleState> {
        let n_act = self.activation.state_count();
        self.activation
            .derivatives_on_branch(u, &x[..n_act], branch, &mut derivative[..n_act]);
        let q = self.activation.activation(&x[..n_act]);
        let state = match phase {
            Phase::LengthDriven => {
                let (length, velocity) = self.prescribed_length(t);
                match self.muscle.tendon {
                    TendonCompliance::Rigid => {
                        self.muscle.rigid_tendon_state(q, length, velocity)?
                    }
                    TendonCompliance::Elastic => {
                        let (rate, state) = self
                            .muscle
                            .elastic_tendon_derivative(q, x[n_act], length, velocity)?;
                        derivative[n_act] = rate;
                        state
                    }
                }
            }
            Phase::LoadClamped { load } => {
                let (rate, state) = self.load_clamped(q, x[n_act], load)?;
                derivative[n_act] = rate;
                state
            }
        };
        let finite = derivative.iter().all(|d| d.is_finite());
        if !finite {
            return Err(Error::NonFinite {
                what: "the state derivatives".into(),
                time: t,
            });
        }
        // Finite derivatives can come with infinite forces (a rigid tendon at a length where
        // the passive curve overflows): such a run has no result to report.
        let f = &state.forces;
        let unit = [
            state.fiber_length,
            state.fiber_velocity,
            f.active_fiber_force,
            f.passive_force,
            f.damping_force,
            f.fiber_force,
            f.tendon_force,
            f.muscle_tendon_force,
        ];
        if !unit.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                what: "the muscle's fibre length or forces (is the muscle-tendon length within \
                       the muscle's range?)"
                    .into(),
                time: t,
            });
        }
        Ok(state)
    }

    /// After an isotonic release: the fibre-length rate and the unit's state for fibre length
    /// `fiber_length`, from the force balance `F_mus = load`.
    fn load_clamped(
        &self,
        activation: f64,
        fiber_length: f64,
        load: f64,
    ) -> Result<(f64, MuscleState)> {
        let muscle = &self.muscle;
        let f_max = muscle.max_isometric_force;
        let geometry = muscle.geometry_from_fiber_length(fiber_length)?;
        let projected = fiber_length * geometry.cos_pennation;
        let tendon_length_at = |tendon_force: f64| match muscle.tendon {
            TendonCompliance::Rigid => muscle.tendon_slack_length,
            TendonCompliance::Elastic => {
                muscle.tendon_slack_length * muscle.tendon_curve.inverse(tendon_force / f_max)
            }
        };
        let normalized_length = fiber_length / muscle.optimal_fiber_length;
        let (tendon_force, passive_along_fiber) = match muscle.passive_arrangement {
            PassiveArrangement::ParallelToFiber => (load, muscle.passive.value(normalized_length)),
            PassiveArrangement::AcrossUnit => {
                // F_SE + F_PE(l_MT(F_SE)) = load, increasing in F_SE.
                let balance = |tendon_force: f64| {
                    let length = tendon_length_at(tendon_force) + projected;
                    let forces = muscle.forces(0.0, geometry, 0.0, length);
                    (tendon_force + forces.muscle_tendon_force - load, f64::NAN)
                };
                let low = muscle.tendon_curve.min_force().max(0.0) * f_max - load;
                let tendon_force =
                    solve_bracketed(balance, low.min(0.0), load, 1e-12).ok_or_else(|| {
                        Error::NoSolution(format!(
                            "no tendon force balances the load of {} N with the passive \
                             element across the unit",
                            number(load)
                        ))
                    })?;
                (tendon_force, 0.0)
            }
        };
        let target = tendon_force / (f_max * geometry.cos_pennation) - passive_along_fiber;
        let nu = muscle.solve_shortening_velocity(activation, normalized_length, target)?;
        let fiber_velocity = -nu * muscle.max_contraction_velocity * muscle.optimal_fiber_length;
        let tendon_length = tendon_length_at(tendon_force);
        let muscle_tendon_length = tendon_length + projected;
        let forces = muscle.forces(activation, geometry, fiber_velocity, muscle_tendon_length);
        Ok((
            fiber_velocity,
            MuscleState {
                muscle_tendon_length,
                fiber_length,
                fiber_velocity,
                tendon_length,
                pennation_angle: geometry.cos_pennation.acos(),
                forces,
            },
        ))
    }

    /// Times that must be step boundaries: output times, input discontinuities, the release.
    fn segment_boundaries(&self) -> (Vec<f64>, Vec<f64>) {
        let end = self.settings.duration;
        let interval = self.settings.output_interval;
        let count = (end / interval).round() as usize;
        let mut outputs: Vec<f64> = (0..=count)
            .map(|k| k as f64 * interval)
            .filter(|t| *t < end - 1e-12)
            .collect();
        outputs.push(end);
        let mut boundaries = outputs.clone();
        boundaries.extend(self.excitation.breakpoints(0.0, end));
        match &self.condition {
            LoadingCondition::PrescribedLength { length } => {
                boundaries.extend(length.breakpoints(0.0, end))
            }
            LoadingCondition::Isotonic {
                release_time,
                measure_delay,
                ..
            } => {
                for t in [*release_time, release_time + measure_delay] {
                    if t > 0.0 && t < end {
                        boundaries.push(t);
                        outputs.push(t);
                    }
                }
            }
            LoadingCondition::Isometric { .. } => {}
        }
        let tidy = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        };
        tidy(&mut boundaries);
        tidy(&mut outputs);
        (boundaries, outputs)
    }

    /// The initial state: activation in equilibrium with the resting excitation; an elastic tendon in static
    /// equilibrium with the fibre at rest.
    fn initial_state(&self) -> Result<Vec<f64>> {
        let u0 = self.excitation.resting_value();
        let mut x = self.activation.steady_state(u0);
        if self.muscle.tendon == TendonCompliance::Elastic {
            let q0 = self.activation.activation(&x);
            let (length, _) = self.prescribed_length(0.0);
            x.push(self.muscle.equilibrium_tendon_force(q0, length)?);
        }
        Ok(x)
    }

    /// The state right after an isotonic release at time t: the fibre length (continuous
    /// through the release) replaces the tendon force as contraction state.
    fn release(&self, t: f64, x: &[f64]) -> Result<Vec<f64>> {
        let mut derivative = vec![0.0; x.len()];
        let n_act = self.activation.state_count();
        let branch = self.activation.branch(&x[..n_act]);
        let state = self.evaluate(
            Phase::LengthDriven,
            t,
            self.excitation.value(t),
            x,
            branch,
            &mut derivative,
        )?;
        let mut released = x[..n_act].to_vec();
        released.push(state.fiber_length);
        Ok(released)
    }

    /// The output sample at time t.
    fn sample(&self, phase: Phase, t: f64, x: &[f64]) -> Result<Sample> {
        let u = self.excitation.value(t);
        let mut derivative = vec![0.0; x.len()];
        let n_act = self.activation.state_count();
        let branch = self.activation.branch(&x[..n_act]);
        let muscle = self.evaluate(phase, t, u, x, branch, &mut derivative)?;
        Ok(Sample {
            time: t,
            excitation: u,
            activation_states: x[..n_act].to_vec(),
            activation: self.activation.activation(&x[..n_act]),
            muscle,
        })
    }

    /// Classical Runge–Kutta steps of at most `step` across the segment [a, b], on which the
    /// inputs are smooth. The Winters–Stark switch (N_a = ψ, where τ_a and τ_d trade places) is
    /// located by bisection and made a step boundary, with the branch held fixed within each
    /// step, so the method keeps its order across the switch.
    fn integrate_segment(
        &self,
        phase: Phase,
        a: f64,
        b: f64,
        step: f64,
        x: &mut [f64],
    ) -> Result<()> {
        let n_act = self.activation.state_count();
        let steps = ((b - a) / step - 1e-9).ceil().max(1.0) as usize;
        let h = (b - a) / steps as f64;
        let mut t = a;
        let mut branch = self.activation.branch(&x[..n_act]);
        let mut trial = vec![0.0; x.len()];
        let mut work = RungeKuttaWorkspace::new(x.len());
        while t < b - 1e-15 * b.abs().max(1.0) {
            let h_step = h.min(b - t);
            self.rk4_step(phase, (a, b), t, h_step, x, branch, &mut work, &mut trial)?;
            let crossed = branch.is_some_and(|side| {
                let g = self.activation.switching_function(&trial[..n_act]);
                if side {
                    g <= 0.0
                } else {
                    g > 0.0
                }
            });
            if !crossed {
                x.copy_from_slice(&trial);
                t += h_step;
                continue;
            }
            // Bisect for the fraction θ of the step at which N_a − ψ changes sign.
            let side = branch.unwrap_or(false);
            let (mut inside, mut outside) = (0.0, 1.0);
            for _ in 0..60 {
                let theta = 0.5 * (inside + outside);
                self.rk4_step(
                    phase,
                    (a, b),
                    t,
                    theta * h_step,
                    x,
                    branch,
                    &mut work,
                    &mut trial,
                )?;
                let g = self.activation.switching_function(&trial[..n_act]);
                if (g > 0.0) == side {
                    inside = theta;
                } else {
                    outside = theta;
                }
            }
            self.rk4_step(
                phase,
                (a, b),
                t,
                outside * h_step,
                x,
                branch,
                &mut work,
                &mut trial,
            )?;
            x.copy_from_slice(&trial);
            t += outside * h_step;
            branch = Some(!side);
        }
        Ok(())
    }

    /// One classical Runge–Kutta step of length h from (t, x) into `out`, with u taken on the
    /// input segment and the activation branch held fixed.
    #[allow(clippy::too_many_arguments)]
    fn rk4_step(
        &self,
        phase: Phase,
        (a, b): (f64, f64),
        t: f64,
        h: f64,
        x: &[f64],
        branch: Option<bool>,
        work: &mut RungeKuttaWorkspace,
        out: &mut [f64],
    ) -> Result<()> {
        let u_at = |t: f64| self.excitation.value_within(t, a, b);
        let RungeKuttaWorkspace {
            k1,
            k2,
            k3,
            k4,
            stage,
        } = work;
        self.evaluate(phase, t, u_at(t), x, branch, k1)?;
        for i in 0..x.len() {
            stage[i] = x[i] + 0.5 * h * k1[i];
        }
        self.evaluate(phase, t + 0.5 * h, u_at(t + 0.5 * h), stage, branch, k2)?;
        for i in 0..x.len() {
            stage[i] = x[i] + 0.5 * h * k2[i];
        }
        self.evaluate(phase, t + 0.5 * h, u_at(t + 0.5 * h), stage, branch, k3)?;
        for i in 0..x.len() {
            stage[i] = x[i] + h * k3[i];
        }
        self.evaluate(phase, t + h, u_at(t + h), stage, branch, k4)?;
        for i in 0..x.len() {
            out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }

    /// Integrates with largest step `step` and records the output samples.
    fn integrate(&self, step: f64) -> Result<Trajectory> {
        let (boundaries, outputs) = self.segment_boundaries();
        let release = match self.condition {
            LoadingCondition::Isotonic {
                release_time, load, ..
            } => Some((release_time, load)),
            _ => None,
        };
        let mut phase = Phase::LengthDriven;
        let mut x = self.initial_state()?;
        if let Some((0.0, load)) = release {
            x = self.release(0.0, &x)?;
            phase = Phase::LoadClamped { load };
        }
        let mut samples = Vec::with_capacity(outputs.len());
        let mut next_output = 0;
        if outputs.first() == Some(&0.0) {
            samples.push(self.sample(phase, 0.0, &x)?);
            next_output = 1;
        }
        for window in boundaries.windows(2) {
            let (a, b) = (window[0], window[1]);
            self.integrate_segment(phase, a, b, step, &mut x)?;
            if let Some((time, load)) = release {
                if phase == Phase::LengthDriven && (time - b).abs() < 1e-12 {
                    x = self.release(b, &x)?;
                    phase = Phase::LoadClamped { load };
                }
            }
            if outputs
                .get(next_output)
                .is_some_and(|t| (t - b).abs() < 1e-12)
            {
                samples.push(self.sample(phase, b, &x)?);
                next_output += 1;
            }
        }
        Ok(Trajectory {
            activation_state_names: self.activation.state_names(),
            samples,
        })
    }
}

/// Stage buffers of one Runge–Kutta step, allocated once per segment.
struct RungeKuttaWorkspace {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    stage: Vec<f64>,
}

impl RungeKuttaWorkspace {
    fn new(n: usize) -> Self {
        Self {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            stage: vec![0.0; n],
        }
    }
}
