//! Huxley's (1957) cross-bridge model, section 3.3.3 of the reference chapter: the
//! distribution n(x, t) of attached bridges over their stretch x obeys eq. 3.7,
//! `∂n/∂t + v·∂n/∂x = f(x)(N − n) − g(x)·n` (v = dx/dt = −v_s, v_s the shortening velocity),
//! and the force is eq. 3.8, `F = k·∫x·n dx`.
//!
//! * [`rates`]: f and g (Huxley 1957, optional detachment beyond h, piecewise-linear).
//! * [`distribution`]: the moving-grid (method of characteristics) solver step.
//! * [`transient`]: velocity histories, isotonic loads, activation coupling (N scaled by q(t)).
//! * [`steady`]: Huxley's closed-form steady state, the numerical steady state, F-V curves.
//! * [`energy`]: ATP turnover, mechanical power, work per cycle.
//! * [`zahalak`]: Zahalak's (1981) distribution-moment approximation (three moments).
//!
//! The model only: the `musco huxley` study (problem file, report, the Hill constants the rates
//! imply) is the top-level `huxley` module, which uses this one and the fitter. See
//! `docs/crossbridge.md` for the discretisation and its convergence.

pub mod distribution;
pub mod energy;
pub mod rates;
pub mod steady;
pub mod transient;
pub mod zahalak;

pub use distribution::{CrossBridgeModel, Distribution, Grid, GridSpec, Integrals};
pub use energy::EnergyRates;
pub use rates::{HuxleyRates, PiecewiseLinearRate, PiecewiseLinearRates, RateFunctions};
pub use steady::{
    force_velocity_curve, max_shortening_velocity, steady_distribution, SteadyCurve,
    SteadyCurveSpec, SteadyPoint,
};
pub use transient::{
    simulate, ActivationCoupling, InitialState, Loading, Snapshot, Transient, TransientSample,
    TransientSpec, VelocitySegment,
};
