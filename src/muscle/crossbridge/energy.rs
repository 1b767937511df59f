//! Energy of the cross-bridge cycle: ATP turnover from the detachment flux (one ATP per
//! attachment-detachment cycle, Huxley 1957), mechanical power, and their ratio.

use serde::Serialize;

use super::distribution::{CrossBridgeModel, Distribution, Integrals};

/// Energy rates of a distribution, all per unit bridge count N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergyRates {
    /// Force F = k·∫x·n dx (eq. 3.8).
    pub force: f64,
    /// ATP turnover ∫g(x)·n dx [1/s × length unit]: each detachment ends one cycle and splits
    /// one ATP (Huxley 1957).
    pub atp_rate: f64,
    /// Attachment flux ∫f(x)·(q − n) dx; equals `atp_rate` in any steady state (eq. 3.7
    /// integrated over x with ∂n/∂t = 0 and n = 0 at both ends).
    pub attachment_rate: f64,
    /// Mechanical power F·v_s (positive when the muscle shortens and does work).
    pub mechanical_power: f64,
    /// Work per cycle, power / ATP rate, in units of k·(length unit)²; divide by the free
    /// energy of one ATP to get the efficiency. Zero when no bridge detaches.
    pub work_per_cycle: f64,
}

impl EnergyRates {
    /// The rates of `distribution` at shortening velocity v_s and activation q.
    pub fn of(
        model: &CrossBridgeModel,
        distribution: &Distribution,
        shortening_velocity: f64,
        activation: f64,
    ) -> Self {
        Self::from_integrals(
            model,
            &distribution.integrals(model, activation),
            shortening_velocity,
        )
    }

    /// The rates from already computed integrals of a distribution.
    pub fn from_integrals(
        model: &CrossBridgeModel,
        integrals: &Integrals,
        shortening_velocity: f64,
    ) -> Self {
        let force = model.stiffness() * integrals.stretch_moment;
        let atp_rate = integrals.detachment_flux;
        let mechanical_power = force * shortening_velocity;
        Self {
            force,
            atp_rate,
            attachment_rate: integrals.attachment_flux,
            mechanical_power,
            work_per_cycle: if atp_rate > 0.0 {
                mechanical_power / atp_rate
            } else {
                0.0
            },
        }
    }
}
