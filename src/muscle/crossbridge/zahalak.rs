//! Zahalak's (1981) distribution-moment approximation of eq. 3.7: n(x, t) is replaced by a
//! Gaussian with the same first three moments Q_λ = ∫x^λ·n dx (λ = 0, 1, 2), a three-state
//! model in place of the PDE.
//!
//! Multiplying eq. 3.7 by x^λ and integrating over x (n → 0 at ±∞) gives exactly
//! `dQ_λ/dt = q·β_λ − ∫x^λ·(f + g)·n dx − λ·v_s·Q_{λ−1}`, with β_λ = ∫x^λ·f dx; the
//! approximation is only in evaluating the middle integral for a Gaussian n of mean
//! Q1/Q0 and variance Q2/Q0 − (Q1/Q0)². f + g is linear between breakpoints, so that integral
//! is a sum of truncated-Gaussian moments (erf and exp, no quadrature). Force is k·Q1 (eq. 3.8),
//! the attached amount Q0 (stiffness).

use serde::Serialize;

use crate::error::{Error, Result};
use crate::numerics::dense::solve_general;

use super::distribution::CrossBridgeModel;
use super::transient::{step_times, ActivationState, InitialState, Loading, TransientSpec};

/// The moments (∫n dx, ∫x·n dx, ∫x²·n dx) / N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DistributionMoments {
    /// Q0 = ∫n dx.
    pub amount: f64,
    /// Q1 = ∫x·n dx (force / k).
    pub first: f64,
    /// Q2 = ∫x²·n dx.
    pub second: f64,
}

impl DistributionMoments {
    fn as_array(&self) -> [f64; 3] {
        [self.amount, self.first, self.second]
    }

    fn from_array(q: [f64; 3]) -> Self {
        Self {
            amount: q[0],
            first: q[1],
            second: q[2],
        }
    }

    /// Mean and standard deviation of the Gaussian with these moments, if it exists.
    pub fn gaussian(&self) -> Option<(f64, f64)> {
        if self.amount.is_nan() || self.amount <= 0.0 {
            return None;
        }
        let mean = self.first / self.amount;
        let variance = self.second / self.amount - mean * mean;
        (variance > 0.0).then(|| (mean, variance.sqrt()))
    }
}

const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

/// Standard normal density, 0 at ±∞.
fn density(z: f64) -> f64 {
    if z.is_infinite() {
        0.0
    } else {
        INV_SQRT_2PI * (-0.5 * z * z).exp()
    }
}

/// z^power·φ(z), 0 at ±∞.
fn weighted_density(z: f64, power: i32) -> f64 {
    if z.is_infinite() {
        0.0
    } else {
        z.powi(power) * density(z)
    }
}

/// Φ(β) − Φ(α) without cancellation in either tail.
fn normal_mass(alpha: f64, beta: f64) -> f64 {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    if alpha >= 0.0 {
        0.5 * (libm::erfc(alpha * s) - libm::erfc(beta * s))
    } else if beta <= 0.0 {
        0.5 * (libm::erfc(-beta * s) - libm::erfc(-alpha * s))
    } else {
        1.0 - 0.5 * libm::erfc(-alpha * s) - 0.5 * libm::erfc(beta * s)
    }
}

/// ∫_a^b x^k·φ_{μ,σ}(x) dx for k = 0..=3 (a, b may be infinite), from the truncated standard
/// normal moments M_k = (k − 1)·M_{k−2} + α^{k−1}φ(α) − β^{k−1}φ(β).
fn gaussian_moments(mean: f64, sd: f64, a: f64, b: f64) -> [f64; 4] {
    let (alpha, beta) = ((a - mean) / sd, (b - mean) / sd);
    let m0 = normal_mass(alpha, beta);
    let m1 = density(alpha) - density(beta);
    let m2 = m0 + weighted_density(alpha, 1) - weighted_density(beta, 1);
    let m3 = 2.0 * m1 + weighted_density(alpha, 2) - weighted_density(beta, 2);
    let m = [m0, m1, m2, m3];
    let binomial = [
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0],
        [1.0, 2.0, 1.0, 0.0],
        [1.0, 3.0, 3.0, 1.0],
    ];
    let mut out = [0.0; 4];
    for (k, slot) in out.iter_mut().enumerate() {
        for j in 0..=k {
            *slot += binomial[k][j] * mean.powi((k - j) as i32) * sd.powi(j as i32) * m[j];
        }
    }
    out
}

/// β_λ = ∫x^λ·f dx, λ = 0, 1, 2 (f vanishes on the infinite end pieces).
fn attachment_moments(model: &CrossBridgeModel) -> [f64; 3] {
    let mut beta = [0.0; 3];
    for (a, b, piece) in model.linear_pieces() {
        let [intercept, slope] = piece.attachment;
        if (intercept == 0.0 && slope == 0.0) || !(a.is_finite() && b.is_finite()) {
            continue;
        }
        for (lambda, slot) in beta.iter_mut().enumerate() {
            let p = lambda as i32;
            *slot += intercept * (b.powi(p + 1) - a.powi(p + 1)) / (p + 1) as f64
                + slope * (b.powi(p + 2) - a.powi(p + 2)) / (p + 2) as f64;
        }
    }
    beta
}

/// dQ_λ/dt of the distribution-moment model at shortening velocity v_s and activation q.
pub fn moment_derivatives(
    model: &CrossBridgeModel,
    moments: &DistributionMoments,
    shortening_velocity: f64,
    activation: f64,
) -> [f64; 3] {
    let beta = attachment_moments(model);
    let mut loss = [0.0; 3];
    if let Some((mean, sd)) = moments.gaussian() {
        for (a, b, piece) in model.linear_pieces() {
            let c0 = piece.attachment[0] + piece.detachment[0];
            let c1 = piece.attachment[1] + piece.detachment[1];
            if c0 == 0.0 && c1 == 0.0 {
                continue;
            }
            let i = gaussian_moments(mean, sd, a, b);
            for (lambda, slot) in loss.iter_mut().enumerate() {
                *slot += moments.amount * (c0 * i[lambda] + c1 * i[lambda + 1]);
            }
        }
    }
    let q = moments.as_array();
    [
        activation * beta[0] - loss[0],
        activation * beta[1] - loss[1] - shortening_velocity * q[0],
        activation * beta[2] - loss[2] - 2.0 * shortening_velocity * q[1],
    ]
}

/// The steady moments at each shortening velocity (full activation), by Newton's method with
/// continuation from the isometric state outward; `start` is the initial guess at the first
/// velocity handled (v_s = 0 is solved first if present, else the velocity nearest 0).
pub fn steady_moments(
    model: &CrossBridgeModel,
    velocities: &[f64],
    start: DistributionMoments,
) -> Result<Vec<DistributionMoments>> {
    let mut order: Vec<usize> = (0..velocities.len()).collect();
    order.sort_by(|&i, &k| velocities[i].abs().total_cmp(&velocities[k].abs()));
    let mut solutions: Vec<Option<DistributionMoments>> = vec![None; velocities.len()];
    let (mut last_positive, mut last_negative) = (start, start);
    for i in order {
        let u = velocities[i];
        let guess = if u >= 0.0 {
            last_positive
        } else {
            last_negative
        };
        let solution = newton(model, u, guess)?;
        if u >= 0.0 {
            last_positive = solution;
        }
        if u <= 0.0 {
            last_negative = solution;
        }
        solutions[i] = Some(solution);
    }
    Ok(solutions.into_iter().flatten().collect())
}

fn newton(
    model: &CrossBridgeModel,
    u: f64,
    guess: DistributionMoments,
) -> Result<DistributionMoments> {
    let residual =
        |q: [f64; 3]| moment_derivatives(model, &DistributionMoments::from_array(q), u, 1.0);
    let norm = |r: [f64; 3], q: [f64; 3]| {
        (0..3)
            .map(|i| (r[i] / q[i].abs().max(1e-12)).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut q = guess.as_array();
    let mut r = residual(q);
    for _ in 0..100 {
        let mut jacobian = [[0.0; 3]; 3];
        for k in 0..3 {
            let step = 1e-7 * q[k].abs().max(1e-6);
            let mut shifted = q;
            shifted[k] += step;
            let rs = residual(shifted);
            for row in 0..3 {
                jacobian[row][k] = (rs[row] - r[row]) / step;
            }
        }
        let Some(delta) = solve_general(&jacobian, &[-r[0], -r[1], -r[2]]) else {
            break;
        };
        let current = norm(r, q);
        let mut damping = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            let trial = [
                q[0] + damping * delta[0],
                q[1] + damping * delta[1],
                q[2] + damping * delta[2],
            ];
            if DistributionMoments::from_array(trial).gaussian().is_some() {
                let rt = residual(trial);
                if norm(rt, trial) < current || current < 1e-13 {
                    q = trial;
                    r = rt;
                    accepted = true;
                    break;
                }
            }
            damping *= 0.5;
        }
        let relative_step = (0..3).map(|i| (delta[i] / q[i]).abs()).fold(0.0, f64::max);
        if !accepted || relative_step < 1e-13 {
            break;
        }
    }
    if norm(r, q) > 1e-8 {
        return Err(Error::NoSolution(format!(
            "the distribution-moment model has no steady state found at v_s = {u}"
        )));
    }
    Ok(DistributionMoments::from_array(q))
}

/// The moments of the exact isometric distribution n = f/(f + g) (q = 1), by 3-point
/// Gauss–Legendre on 64 panels per piece (f vanishes on the infinite end pieces): the
/// starting point for the moment model's own isometric steady state.
pub fn isometric_guess(model: &CrossBridgeModel) -> DistributionMoments {
    let nodes = [
        (-(0.6f64).sqrt(), 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        ((0.6f64).sqrt(), 5.0 / 9.0),
    ];
    let mut q = [0.0; 3];
    for (a, b, piece) in model.linear_pieces() {
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        let panels = 64;
        let width = (b - a) / panels as f64;
        for i in 0..panels {
            let mid = a + (i as f64 + 0.5) * width;
            for (node, weight) in nodes {
                let x = mid + 0.5 * width * node;
                let f = piece.attachment[0] + piece.attachment[1] * x;
                let total = f + piece.detachment[0] + piece.detachment[1] * x;
                if total > 0.0 {
                    let n = 0.5 * width * weight * f / total;
                    q[0] += n;
                    q[1] += x * n;
                    q[2] += x * x * n;
                }
            }
        }
    }
    DistributionMoments::from_array(q)
}

/// One recorded time of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MomentSample {
    /// Time \[s\].
    pub time: f64,
    /// Mean shortening velocity over the step that ended here.
    pub shortening_velocity: f64,
    /// Activation q.
    pub activation: f64,
    /// The moments.
    pub moments: DistributionMoments,
    /// Force k·Q1 over the model's own isometric force at q = 1.
    pub normalized_force: f64,
}

/// The moments after the filaments jump by `shortening` (x → x − δ).
fn shifted(q: [f64; 3], shortening: f64) -> [f64; 3] {
    [
        q[0],
        q[1] - shortening * q[0],
        q[2] - 2.0 * shortening * q[1] + shortening * shortening * q[0],
    ]
}

/// Simulates the distribution-moment model through `spec` (same loading, activation and time
/// steps as the full model's [`super::transient::simulate`]; classical Runge–Kutta per step).
/// Under an isotonic load Q1 is held, so v_s = (q·β1 − ∫x(f + g)n dx)/Q0 explicitly, after a
/// quick release δ = (Q1 − Q1_load)/Q0 that is exact for the moments.
pub fn simulate(model: &CrossBridgeModel, spec: &TransientSpec) -> Result<Vec<MomentSample>> {
    spec.validate("transient")?;
    let isometric = steady_moments(model, &[0.0], isometric_guess(model))?[0];
    let mut activation = ActivationState::new(spec.activation.as_ref());
    let scale = |m: DistributionMoments, q: f64| m.as_array().map(|v| v * q);
    let mut q = match spec.initial {
        InitialState::Relaxed => [0.0; 3],
        InitialState::Isometric => scale(isometric, activation.activation()),
    };
    let sample = |time, velocity, a, q: [f64; 3]| MomentSample {
        time,
        shortening_velocity: velocity,
        activation: a,
        moments: DistributionMoments::from_array(q),
        normalized_force: q[1] / isometric.first,
    };
    let mut samples = vec![sample(0.0, 0.0, activation.activation(), q)];
    let mut applied_steps = 0usize;
    let mut released = false;
    for pair in step_times(spec).windows(2) {
        let (time, end) = (pair[0], pair[1]);
        let dt = end - time;
        let q_start = activation.activation();
        activation.advance(time, dt);
        let q_end = activation.activation();
        let q_mid = 0.5 * (q_start + q_end);
        // The velocity law for this step: prescribed, or from holding Q1 (isotonic).
        let held = match &spec.loading {
            Loading::PrescribedVelocity { segments } => {
                while applied_steps < segments.len() && segments[applied_steps].start_time <= time {
                    q = shifted(q, segments[applied_steps].shortening_step);
                    applied_steps += 1;
                }
                None
            }
            Loading::Isotonic {
                release_time,
                normalized_load,
            } => {
                if time < *release_time {
                    None
                } else {
                    let target = normalized_load * isometric.first;
                    if !released && q[0] > 0.0 {
                        q = shifted(q, (q[1] - target) / q[0]);
                    }
                    released = true;
                    Some(target)
                }
            }
        };
        let prescribed = match &spec.loading {
            Loading::PrescribedVelocity { segments } => segments
                .iter()
                .rev()
                .find(|s| s.start_time <= time)
                .map(|s| s.shortening_velocity)
                .unwrap_or(0.0),
            Loading::Isotonic { .. } => 0.0,
        };
        let rate = |state: [f64; 3], a: f64| -> ([f64; 3], f64) {
            let moments = DistributionMoments::from_array(state);
            let velocity = match held {
                Some(_) if state[0] > 0.0 => {
                    let r = moment_derivatives(model, &moments, 0.0, a);
                    r[1] / state[0]
                }
                Some(_) => 0.0,
                None => prescribed,
            };
            (moment_derivatives(model, &moments, velocity, a), velocity)
        };
        let add =
            |y: [f64; 3], k: [f64; 3], h: f64| [y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2]];
        let (k1, v1) = rate(q, q_start);
        let (k2, v2) = rate(add(q, k1, 0.5 * dt), q_mid);
        let (k3, v3) = rate(add(q, k2, 0.5 * dt), q_mid);
        let (k4, v4) = rate(add(q, k3, dt), q_end);
        for i in 0..3 {
            q[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if let Some(target) = held {
            q[1] = target;
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "distribution moments".into(),
                time: end,
            });
        }
        let velocity = (v1 + 2.0 * v2 + 2.0 * v3 + v4) / 6.0;
        samples.push(sample(end, velocity, q_end, q));
    }
    Ok(samples)
}
