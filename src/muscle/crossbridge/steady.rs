//! Steady states at constant velocity: Huxley's (1957) closed form, the numerical steady state
//! of the moving-grid scheme for any rates, and the steady force-velocity curve.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::numerics::roots::solve_bracketed;

use super::distribution::{CrossBridgeModel, DecayCache, Distribution, Grid};
use super::energy::EnergyRates;
use super::rates::HuxleyRates;

impl HuxleyRates {
    /// Huxley's dimensionless velocity w = 2·v_s/((f1 + g1)·h) (the datasets' V/φ).
    pub fn dimensionless_velocity(&self, shortening_velocity: f64) -> f64 {
        2.0 * shortening_velocity / (self.rate_sum() * self.attachment_range)
    }

    /// ∫x·n dx / N in the isometric steady state: (f1/(f1 + g1))·h²/2.
    pub fn isometric_stretch_moment(&self) -> f64 {
        let h = self.attachment_range;
        self.attachment_rate / self.rate_sum() * h * h / 2.0
    }

    /// ∫g·n dx / N in the isometric steady state: g1·(f1/(f1 + g1))·h/2.
    pub fn isometric_detachment_flux(&self) -> f64 {
        self.detachment_rate * self.attachment_rate / self.rate_sum() * self.attachment_range / 2.0
    }

    /// Closed-form steady n(x)/N at constant shortening velocity (either sign; for
    /// lengthening only when g3 = 0). Integrating eq. 3.7 with ∂n/∂t = 0 upstream from
    /// n = 0 gives, for v_s > 0 (Huxley 1957),
    /// n = P·[1 − exp(−(f1+g1)(h² − x²)/(2h·v_s))] on 0 < x < h, n(0)·exp(g2·x/v_s) for x < 0;
    /// for v_s < 0 with s = −v_s, n = P·[1 − exp(−(f1+g1)x²/(2h·s))] on 0 < x < h and
    /// n(h)·exp(−g1(x² − h²)/(2h·s)) beyond, where P = f1/(f1 + g1).
    pub fn steady_attached(&self, x: f64, shortening_velocity: f64) -> Option<f64> {
        let (h, sum) = (self.attachment_range, self.rate_sum());
        let p = self.attachment_rate / sum;
        let u = shortening_velocity;
        if u == 0.0 {
            return Some(if x > 0.0 && x < h { p } else { 0.0 });
        }
        if u > 0.0 {
            Some(if x >= h {
                0.0
            } else if x >= 0.0 {
                p * (1.0 - (-sum * (h * h - x * x) / (2.0 * h * u)).exp())
            } else {
                let at_zero = p * (1.0 - (-sum * h / (2.0 * u)).exp());
                at_zero * (self.compressed_detachment_rate * x / u).exp()
            })
        } else {
            if self.overstretch_detachment_rate != 0.0 {
                return None;
            }
            let s = -u;
            Some(if x <= 0.0 {
                0.0
            } else if x <= h {
                p * (1.0 - (-sum * x * x / (2.0 * h * s)).exp())
            } else {
                let at_h = p * (1.0 - (-sum * h / (2.0 * s)).exp());
                at_h * (-self.detachment_rate * (x * x - h * h) / (2.0 * h * s)).exp()
            })
        }
    }

    /// Closed-form steady (∫x·n dx, ∫g·n dx) / N at constant shortening velocity, from
    /// integrating [`HuxleyRates::steady_attached`]; `None` for lengthening with g3 > 0.
    ///
    /// With w = [`HuxleyRates::dimensionless_velocity`] (of |v_s|), E = 1 − e^(−1/w),
    /// P = f1/(f1 + g1) and I = P·(h²/2)(1 − w·E):
    /// shortening: ∫x n = I − P·E·(v_s/g2)², ∫g n = (g1/h)·I + P·E·v_s;
    /// lengthening: ∫x n = I + P·E·h·s/g1, ∫g n = (g1/h)·I + P·E·s.
    /// Normalised, shortening gives the datasets' T/T0 = 1 − w·E·(1 + ½((f1+g1)/g2)²·w),
    /// lengthening T/T0 = 1 + w·E·f1/g1.
    pub fn steady_moments(&self, shortening_velocity: f64) -> Option<(f64, f64)> {
        let (h, g1, g2) = (
            self.attachment_range,
            self.detachment_rate,
            self.compressed_detachment_rate,
        );
        let p = self.attachment_rate / self.rate_sum();
        let speed = shortening_velocity.abs();
        if speed == 0.0 {
            return Some((
                self.isometric_stretch_moment(),
                self.isometric_detachment_flux(),
            ));
        }
        let w = self.dimensionless_velocity(speed);
        let e = -(-1.0 / w).exp_m1();
        let inner = p * h * h / 2.0 * (1.0 - w * e);
        if shortening_velocity > 0.0 {
            let ratio = speed / g2;
            Some((
                inner - p * e * ratio * ratio,
                g1 / h * inner + p * e * speed,
            ))
        } else if self.overstretch_detachment_rate == 0.0 {
            Some((
                inner + p * e * h * speed / g1,
                g1 / h * inner + p * e * speed,
            ))
        } else {
            None
        }
    }

    /// Closed-form steady F/F0 at shortening velocity v_s (see [`HuxleyRates::steady_moments`]).
    pub fn steady_normalized_force(&self, shortening_velocity: f64) -> Option<f64> {
        self.steady_moments(shortening_velocity)
            .map(|(moment, _)| moment / self.isometric_stretch_moment())
    }

    /// The closed form's unloaded shortening velocity: the root of
    /// 1 − w·E·(1 + ½((f1+g1)/g2)²·w) = 0, converted back to v_s = w·(f1 + g1)·h/2.
    pub fn max_shortening_velocity(&self) -> Result<f64> {
        let half_ratio_squared = 0.5 * (self.rate_sum() / self.compressed_detachment_rate).powi(2);
        let force_and_slope = |w: f64| {
            let decay = (-1.0 / w).exp();
            let e = 1.0 - decay;
            let force = 1.0 - w * e * (1.0 + half_ratio_squared * w);
            let slope =
                -((e - decay / w) * (1.0 + half_ratio_squared * w) + w * e * half_ratio_squared);
            (force, slope)
        };
        let w = solve_bracketed(force_and_slope, 1e-3, 1e6, 1e-14).ok_or_else(|| {
            Error::NoSolution("the closed-form force has no zero for shortening".into())
        })?;
        Ok(w * self.rate_sum() * self.attachment_range / 2.0)
    }
}

/// The numerical steady state of the moving-grid scheme at constant shortening velocity v_s
/// and activation q: at a time step of Δx/|v_s| every cell moves exactly one cell per step,
/// so the scheme's fixed point is one sweep from the upstream end (n = 0) downstream.
/// Errors if bridges above the grid's outflow tolerance would leave the downstream end.
pub fn steady_distribution(
    model: &CrossBridgeModel,
    grid: &Grid,
    shortening_velocity: f64,
    activation: f64,
) -> Result<Distribution> {
    let (distribution, outflow) =
        steady_distribution_unchecked(model, grid, shortening_velocity, activation);
    if outflow > grid.outflow_tolerance() {
        let (field, end) = if shortening_velocity > 0.0 {
            ("grid.x_min", grid.lower())
        } else {
            ("grid.x_max", grid.upper())
        };
        return Err(Error::invalid(
            field,
            format!(
                "grid too short for the shortening velocity {shortening_velocity}: in the steady \
                 state n = {outflow:.3e} N (more than outflow_tolerance = {:e}) leaves the grid \
                 at x = {end}; extend the grid beyond {end}",
                grid.outflow_tolerance()
            ),
        ));
    }
    Ok(distribution)
}

/// [`steady_distribution`] and the attached fraction that leaves the downstream end.
fn steady_distribution_unchecked(
    model: &CrossBridgeModel,
    grid: &Grid,
    shortening_velocity: f64,
    activation: f64,
) -> (Distribution, f64) {
    if shortening_velocity == 0.0 {
        return (Distribution::isometric(model, grid, activation), 0.0);
    }
    let dx = grid.cell_width();
    let cells = grid.cells();
    let centre = |j: usize| grid.centre(j);
    let duration = dx / shortening_velocity.abs();
    let mut cache = DecayCache::default();
    let mut attached = vec![0.0; cells];
    let outflow;
    if shortening_velocity > 0.0 {
        for j in (1..cells).rev() {
            attached[j - 1] = model.transfer(
                attached[j],
                centre(j),
                dx,
                -dx,
                duration,
                activation,
                &mut cache,
            );
        }
        outflow = model.transfer(
            attached[0],
            centre(0),
            dx,
            -dx,
            duration,
            activation,
            &mut cache,
        );
    } else {
        for j in 0..cells - 1 {
            attached[j + 1] = model.transfer(
                attached[j],
                centre(j),
                dx,
                dx,
                duration,
                activation,
                &mut cache,
            );
        }
        outflow = model.transfer(
            attached[cells - 1],
            centre(cells - 1),
            dx,
            dx,
            duration,
            activation,
            &mut cache,
        );
    }
    (Distribution::from_values(grid, attached), outflow)
}

/// One point of a steady force-velocity curve (full activation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteadyPoint {
    /// Shortening velocity v_s (length unit of x per second; negative when lengthening).
    pub shortening_velocity: f64,
    /// v_s / v_max.
    pub normalized_velocity: f64,
    /// F / F0 (F0 the isometric force on the same grid).
    pub normalized_force: f64,
    /// Force, k·∫x·n dx.
    pub force: f64,
    /// Energy rates of this steady state.
    pub energy: EnergyRates,
    /// ATP rate over the isometric ATP rate (the Fenn effect: > 1 when shortening).
    pub normalized_atp_rate: f64,
}

/// How to sample the steady force-velocity curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyCurveSpec {
    /// Shortening points, evenly spaced in v_s/v_max over [0, 1] (default 100).
    #[serde(default = "SteadyCurveSpec::default_points")]
    pub points: usize,
    /// Extra lengthening points, evenly spaced over [−max_lengthening, 0) (default 0).
    #[serde(default)]
    pub lengthening_points: usize,
    /// Fastest lengthening, in units of v_max (default 1).
    #[serde(default = "SteadyCurveSpec::default_max_lengthening")]
    pub max_lengthening: f64,
}

impl SteadyCurveSpec {
    fn default_points() -> usize {
        100
    }
    fn default_max_lengthening() -> f64 {
        1.0
    }

    /// Checks the counts and the range, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        if self.points < 2 {
            return Err(Error::invalid(
                format!("{prefix}.points"),
                format!("needs at least 2 points, got {}", self.points),
            ));
        }
        crate::error::require_positive(&format!("{prefix}.max_lengthening"), self.max_lengthening)
    }
}

impl Default for SteadyCurveSpec {
    fn default() -> Self {
        Self {
            points: Self::default_points(),
            lengthening_points: 0,
            max_lengthening: Self::default_max_lengthening(),
        }
    }
}

/// A steady force-velocity curve at full activation, ordered by velocity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyCurve {
    /// v_max, the shortening velocity where the steady force vanishes.
    pub max_shortening_velocity: f64,
    /// F0 = k·∫x·n dx in the isometric steady state.
    pub isometric_force: f64,
    /// The points, lengthening first.
    pub points: Vec<SteadyPoint>,
}

/// Steady ∫x·n dx / N at v_s on `grid`, tolerating outflow (used while searching for v_max).
fn steady_moment_unchecked(model: &CrossBridgeModel, grid: &Grid, shortening_velocity: f64) -> f64 {
    steady_distribution_unchecked(model, grid, shortening_velocity, 1.0)
        .0
        .stretch_moment()
}

/// The numerical unloaded shortening velocity: the root of the steady force on `grid`.
pub fn max_shortening_velocity(model: &CrossBridgeModel, grid: &Grid) -> Result<f64> {
    let mut low = 1e-9 * (grid.upper() - grid.lower());
    let mut high = low;
    let mut doublings = 0;
    while steady_moment_unchecked(model, grid, high) > 0.0 {
        // A truncated grid keeps the force positive at any speed: report the grid instead.
        steady_distribution(model, grid, high, 1.0)?;
        low = high;
        high *= 2.0;
        doublings += 1;
        if doublings > 80 {
            return Err(Error::NoSolution(
                "the steady force stays positive at every shortening velocity tried".into(),
            ));
        }
    }
    let relative_step = 1e-7;
    let moment_and_slope = |u: f64| {
        let m = steady_moment_unchecked(model, grid, u);
        let step = relative_step * u;
        let slope = (steady_moment_unchecked(model, grid, u + step) - m) / step;
        (m, slope)
    };
    let velocity = solve_bracketed(moment_and_slope, low, high, 1e-13)
        .ok_or_else(|| Error::NoSolution("no zero of the steady force was bracketed".into()))?;
    // The root itself must be resolved by the grid.
    steady_distribution(model, grid, velocity, 1.0)?;
    Ok(velocity)
}

/// The steady state at v_s on `grid` at full activation, as a [`SteadyPoint`] (needs v_max
/// and the isometric references for the normalised columns).
pub fn steady_point(
    model: &CrossBridgeModel,
    grid: &Grid,
    shortening_velocity: f64,
    max_shortening_velocity: f64,
    isometric: &Distribution,
) -> Result<SteadyPoint> {
    let distribution = steady_distribution(model, grid, shortening_velocity, 1.0)?;
    let energy = EnergyRates::of(model, &distribution, shortening_velocity, 1.0);
    let isometric_moment = isometric.stretch_moment();
    Ok(SteadyPoint {
        shortening_velocity,
        normalized_velocity: shortening_velocity / max_shortening_velocity,
        normalized_force: distribution.stretch_moment() / isometric_moment,
        force: energy.force,
        energy,
        normalized_atp_rate: energy.atp_rate / isometric.detachment_flux(model),
    })
}

/// The steady force-velocity curve sampled as `spec` says (velocities in units of the
/// numerical v_max of this grid).
pub fn force_velocity_curve(
    model: &CrossBridgeModel,
    grid: &Grid,
    spec: &SteadyCurveSpec,
) -> Result<SteadyCurve> {
    spec.validate("steady")?;
    let max_velocity = max_shortening_velocity(model, grid)?;
    let isometric = Distribution::isometric(model, grid, 1.0);
    let mut normalized: Vec<f64> = (0..spec.lengthening_points)
        .map(|i| {
            -spec.max_lengthening * (spec.lengthening_points - i) as f64
                / spec.lengthening_points as f64
        })
        .collect();
    normalized.extend((0..spec.points).map(|i| i as f64 / (spec.points - 1) as f64));
    let points = normalized
        .iter()
        .map(|&nu| steady_point(model, grid, nu * max_velocity, max_velocity, &isometric))
        .collect::<Result<Vec<_>>>()?;
    Ok(SteadyCurve {
        max_shortening_velocity: max_velocity,
        isometric_force: model.stiffness() * isometric.stretch_moment(),
        points,
    })
}
