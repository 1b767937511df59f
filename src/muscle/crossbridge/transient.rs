//! Transient simulation of eq. 3.7 under a prescribed velocity history (isometric,
//! isovelocity, steps, quick release or stretch) or an isotonic load, with N scaled by the
//! activation q(t) of an [`ActivationDynamics`] model (the cross-bridge element replacing the
//! contractile element of the chapter's fig. 3.11).

use serde::{Deserialize, Serialize};

use crate::error::{require_in_range, require_non_negative, require_positive, Error, Result};
use crate::muscle::ActivationDynamics;
use crate::numerics::roots::solve_monotone;

use super::distribution::{CrossBridgeModel, Distribution, Grid};
use super::energy::EnergyRates;

/// From `start_time` on, the filaments slide at `shortening_velocity`; at `start_time` they
/// first jump by `shortening_step` (a quick release if > 0, a quick stretch if < 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySegment {
    /// Start of the segment \[s\].
    pub start_time: f64,
    /// Shortening velocity v_s (length unit of x per second; negative lengthens).
    #[serde(default)]
    pub shortening_velocity: f64,
    /// Instantaneous shortening at `start_time` (length unit of x).
    #[serde(default)]
    pub shortening_step: f64,
}

/// The mechanical condition, chosen by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Loading {
    /// A prescribed piecewise-constant velocity with optional length steps.
    PrescribedVelocity {
        /// Segments sorted by start time; isometric before the first one.
        segments: Vec<VelocitySegment>,
    },
    /// Isometric until `release_time`, then the force is held at `normalized_load`·F0 (a quick
    /// release to that load, then the velocity follows from the force balance).
    Isotonic {
        /// Time of the release \[s\].
        release_time: f64,
        /// The load in units of the full-activation isometric force F0.
        normalized_load: f64,
    },
}

/// Activation coupling: q(t) from activation dynamics driven by a piecewise-constant excitation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivationCoupling {
    /// The activation dynamics (Winters–Stark by default, eq. 3.6).
    #[serde(default)]
    pub dynamics: ActivationDynamics,
    /// Excitation steps `[time, u]`, sorted; the first value holds from t = 0 and sets the
    /// initial (equilibrium) activation state.
    pub excitation: Vec<[f64; 2]>,
}

impl ActivationCoupling {
    fn excitation_at(&self, time: f64) -> f64 {
        let i = self.excitation.partition_point(|step| step[0] <= time);
        self.excitation[i.saturating_sub(1)][1]
    }

    fn validate(&self, prefix: &str) -> Result<()> {
        self.dynamics.validate(&format!("{prefix}.dynamics"))?;
        if self.excitation.is_empty() {
            return Err(Error::invalid(
                format!("{prefix}.excitation"),
                "needs at least one step [time, u]",
            ));
        }
        for (i, [time, u]) in self.excitation.iter().copied().enumerate() {
            require_non_negative(&format!("{prefix}.excitation[{i}] (time)"), time)?;
            require_in_range(&format!("{prefix}.excitation[{i}] (u)"), u, 0.0, 1.0)?;
            if i > 0 && time <= self.excitation[i - 1][0] {
                return Err(Error::invalid(
                    format!("{prefix}.excitation[{i}]"),
                    format!(
                        "times must increase, got {time} after {}",
                        self.excitation[i - 1][0]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The initial distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialState {
    /// No bridge attached.
    Relaxed,
    /// The isometric steady state at the initial activation.
    #[default]
    Isometric,
}

/// A transient run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransientSpec {
    /// Simulated time \[s\].
    pub duration: f64,
    /// Time step \[s\]; steps are shortened to land on segment starts, excitation steps and
    /// snapshot times.
    pub time_step: f64,
    /// The initial distribution (default: isometric).
    #[serde(default)]
    pub initial: InitialState,
    /// The mechanical condition.
    pub loading: Loading,
    /// Activation coupling; without it q = 1 throughout.
    #[serde(default)]
    pub activation: Option<ActivationCoupling>,
    /// Times \[s\] at which n(x) is recorded.
    #[serde(default)]
    pub snapshot_times: Vec<f64>,
}

impl TransientSpec {
    /// Checks the run, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.duration"), self.duration)?;
        require_positive(&format!("{prefix}.time_step"), self.time_step)?;
        if self.time_step > self.duration {
            return Err(Error::invalid(
                format!("{prefix}.time_step"),
                format!(
                    "must not exceed the duration {}, got {}",
                    self.duration, self.time_step
                ),
            ));
        }
        match &self.loading {
            Loading::PrescribedVelocity { segments } => {
                for (i, segment) in segments.iter().enumerate() {
                    let field = format!("{prefix}.loading.segments[{i}]");
                    require_non_negative(&format!("{field}.start_time"), segment.start_time)?;
                    if !segment.shortening_velocity.is_finite() {
                        return Err(Error::invalid(
                            format!("{field}.shortening_velocity"),
                            format!("must be finite, got {}", segment.shortening_velocity),
                        ));
                    }
                    if !segment.shortening_step.is_finite() {
                        return Err(Error::invalid(
                            format!("{field}.shortening_step"),
                            format!("must be finite, got {}", segment.shortening_step),
                        ));
                    }
                    if i > 0 && segment.start_time <= segments[i - 1].start_time {
                        return Err(Error::invalid(
                            format!("{field}.start_time"),
                            format!(
                                "segments must start at increasing times, got {} after {}",
                                segment.start_time,
                                segments[i - 1].start_time
                            ),
                        ));
                    }
                }
            }
            Loading::Isotonic {
                release_time,
                normalized_load,
            } => {
                require_non_negative(&format!("{prefix}.loading.release_time"), *release_time)?;
                require_non_negative(
                    &format!("{prefix}.loading.normalized_load"),
                    *normalized_load,
                )?;
            }
        }
        if let Some(coupling) = &self.activation {
            coupling.validate(&format!("{prefix}.activation"))?;
        }
        for (i, &t) in self.snapshot_times.iter().enumerate() {
            require_in_range(
                &format!("{prefix}.snapshot_times[{i}]"),
                t,
                0.0,
                self.duration,
            )?;
        }
        Ok(())
    }
}

/// One recorded time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TransientSample {
    /// Time \[s\].
    pub time: f64,
    /// Mean sliding (shortening) velocity over the step that ended here; length steps are
    /// not included (they appear in `shortening`).
    pub shortening_velocity: f64,
    /// Total shortening since t = 0 (length unit of x).
    pub shortening: f64,
    /// Activation q.
    pub activation: f64,
    /// F / F0 (F0 the full-activation isometric force on the same grid).
    pub normalized_force: f64,
    /// ∫n dx / N.
    pub attached_amount: f64,
    /// Force and energy rates.
    pub energy: EnergyRates,
}

/// n(x) at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Snapshot {
    /// Time \[s\].
    pub time: f64,
    /// Cell centres.
    pub stretch: Vec<f64>,
    /// n/N at the centres.
    pub attached: Vec<f64>,
}

/// The result of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transient {
    /// F0 = k·∫x·n dx, isometric steady state at q = 1 on the grid.
    pub isometric_force: f64,
    /// Samples at t = 0 and after every step.
    pub samples: Vec<TransientSample>,
    /// The requested snapshots, in the order asked.
    pub snapshots: Vec<Snapshot>,
    /// The final distribution.
    pub final_state: Distribution,
}

/// Activation states integrated with the classical Runge–Kutta method over each step.
pub(crate) struct ActivationState<'a> {
    coupling: Option<&'a ActivationCoupling>,
    states: Vec<f64>,
}

impl<'a> ActivationState<'a> {
    pub(crate) fn new(coupling: Option<&'a ActivationCoupling>) -> Self {
        let states = coupling
            .map(|c| c.dynamics.steady_state(c.excitation_at(0.0)))
            .unwrap_or_default();
        Self { coupling, states }
    }

    pub(crate) fn activation(&self) -> f64 {
        match self.coupling {
            Some(c) => c.dynamics.activation(&self.states),
            None => 1.0,
        }
    }

    /// Advances over [time, time + dt] with the excitation held at its value at the step's
    /// midpoint (steps never straddle an excitation change).
    pub(crate) fn advance(&mut self, time: f64, dt: f64) {
        let Some(c) = self.coupling else { return };
        let u = c.excitation_at(time + 0.5 * dt);
        let count = self.states.len();
        let rhs = |state: &[f64]| {
            let mut out = vec![0.0; count];
            c.dynamics.derivatives_into(u, state, &mut out);
            out
        };
        let y = &self.states;
        let k1 = rhs(y);
        let y2: Vec<f64> = (0..count).map(|i| y[i] + 0.5 * dt * k1[i]).collect();
        let k2 = rhs(&y2);
        let y3: Vec<f64> = (0..count).map(|i| y[i] + 0.5 * dt * k2[i]).collect();
        let k3 = rhs(&y3);
        let y4: Vec<f64> = (0..count).map(|i| y[i] + dt * k3[i]).collect();
        let k4 = rhs(&y4);
        self.states = (0..count)
            .map(|i| {
                (y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).clamp(0.0, 1.0)
            })
            .collect();
    }
}

/// Simulates `spec` on `grid`.
pub fn simulate(model: &CrossBridgeModel, grid: &Grid, spec: &TransientSpec) -> Result<Transient> {
    spec.validate("transient")?;
    let isometric_moment = Distribution::isometric(model, grid, 1.0).stretch_moment();
    let mut activation = ActivationState::new(spec.activation.as_ref());
    let mut state = match spec.initial {
        InitialState::Relaxed => Distribution::relaxed(grid),
        InitialState::Isometric => Distribution::isometric(model, grid, activation.activation()),
    };

    let times = step_times(spec);

    let sample = |state: &Distribution, time, velocity, shortening, q| {
        let integrals = state.integrals(model, q);
        TransientSample {
            time,
            shortening_velocity: velocity,
            shortening,
            activation: q,
            normalized_force: integrals.stretch_moment / isometric_moment,
            attached_amount: integrals.attached_amount,
            energy: EnergyRates::from_integrals(model, &integrals, velocity),
        }
    };
    let snapshot = |state: &Distribution, time| Snapshot {
        time,
        stretch: (0..grid.cells()).map(|j| state.centre(j)).collect(),
        attached: state.attached().to_vec(),
    };

    let mut shortening = 0.0;
    let mut samples = vec![sample(&state, 0.0, 0.0, 0.0, activation.activation())];
    let mut snapshots: Vec<Option<Snapshot>> = vec![None; spec.snapshot_times.len()];
    let record_snapshots = |snapshots: &mut Vec<Option<Snapshot>>, state: &Distribution, t: f64| {
        for (slot, &wanted) in snapshots.iter_mut().zip(&spec.snapshot_times) {
            if slot.is_none() && wanted <= t {
                *slot = Some(snapshot(state, t));
            }
        }
    };
    record_snapshots(&mut snapshots, &state, 0.0);
    let mut previous_displacement = 0.0;
    let mut released = false;
    let mut applied_steps = 0usize;
    for pair in times.windows(2) {
        let (time, end) = (pair[0], pair[1]);
        let dt = end - time;
        let q_start = activation.activation();
        activation.advance(time, dt);
        let q = 0.5 * (q_start + activation.activation());
        let displacement = match &spec.loading {
            Loading::PrescribedVelocity { segments } => {
                // Length steps of segments that start at the current time come first.
                while applied_steps < segments.len() && segments[applied_steps].start_time <= time {
                    let step = segments[applied_steps].shortening_step;
                    if step != 0.0 {
                        state.advance(model, -step, 0.0, q_start, time)?;
                        shortening += step;
                    }
                    applied_steps += 1;
                }
                let velocity = segments
                    .iter()
                    .rev()
                    .find(|s| s.start_time <= time)
                    .map(|s| s.shortening_velocity)
                    .unwrap_or(0.0);
                -velocity * dt
            }
            Loading::Isotonic {
                release_time,
                normalized_load,
            } => {
                if time < *release_time {
                    0.0
                } else {
                    let target = normalized_load * isometric_moment;
                    if !released {
                        // Quick release: a pure shift d changes ∫x n dx by d·∫n dx.
                        let amount = state.attached_amount();
                        if amount > 0.0 {
                            let jump = (target - state.stretch_moment()) / amount;
                            state.advance(model, jump, 0.0, q_start, time)?;
                            shortening -= jump;
                        }
                        released = true;
                    }
                    isotonic_displacement(
                        model,
                        &state,
                        target,
                        dt,
                        q,
                        time,
                        previous_displacement,
                    )?
                }
            }
        };
        state.advance(model, displacement, dt, q, time)?;
        previous_displacement = displacement;
        shortening -= displacement;
        samples.push(sample(
            &state,
            end,
            -displacement / dt,
            shortening,
            activation.activation(),
        ));
        record_snapshots(&mut snapshots, &state, end);
    }
    let snapshots = snapshots.into_iter().flatten().collect();
    Ok(Transient {
        isometric_force: model.stiffness() * isometric_moment,
        samples,
        snapshots,
        final_state: state,
    })
}

/// The times a run steps through, from 0 to the duration: between consecutive events (segment
/// starts, the release, excitation changes, snapshot times, the end) equal steps no longer
/// than `time_step`, landing exactly on each event.
pub(crate) fn step_times(spec: &TransientSpec) -> Vec<f64> {
    let mut events: Vec<f64> = spec.snapshot_times.clone();
    match &spec.loading {
        Loading::PrescribedVelocity { segments } => {
            events.extend(segments.iter().map(|s| s.start_time))
        }
        Loading::Isotonic { release_time, .. } => events.push(*release_time),
    }
    if let Some(c) = &spec.activation {
        events.extend(c.excitation.iter().map(|step| step[0]));
    }
    events.push(spec.duration);
    events.retain(|&t| t > 0.0 && t <= spec.duration);
    events.sort_by(f64::total_cmp);
    events.dedup();
    let mut times = vec![0.0];
    for event in events {
        let start = times[times.len() - 1];
        let steps = ((event - start) / spec.time_step * (1.0 - 1e-12))
            .ceil()
            .max(1.0) as usize;
        let dt = (event - start) / steps as f64;
        times.extend((1..steps).map(|i| start + i as f64 * dt));
        times.push(event);
    }
    times
}

/// The displacement over one step that leaves ∫x·n dx at `target` (the isotonic force
/// balance, solved by safeguarded Newton with the instantaneous stiffness ∫n dx as slope).
fn isotonic_displacement(
    model: &CrossBridgeModel,
    state: &Distribution,
    target: f64,
    dt: f64,
    activation: f64,
    time: f64,
    guess: f64,
) -> Result<f64> {
    let amount = state.attached_amount().max(1e-12);
    let residual = |displacement: f64| {
        let mut trial = state.clone();
        trial.advance_unchecked(model, displacement, dt, activation);
        (
            trial.stretch_moment() - target,
            trial.attached_amount().max(amount),
        )
    };
    let step = guess.abs().max(1e-3 * state.grid().cell_width());
    let root = solve_monotone(residual, guess, step, 1e-13);
    root.ok_or_else(|| {
        Error::NoSolution(format!(
            "no sliding displacement holds the isotonic load at t = {time} s"
        ))
    })
}
