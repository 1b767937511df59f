//! The stated work budgets: the largest sizes a problem file may ask for, each standing for a
//! memory and time budget, refused beyond it at load with a message naming the key and the
//! way to raise it (`--max-work FACTOR` on the command line, [`Limits::scaled`] in the
//! library). The defaults keep every run within a few GB and minutes on a laptop; the bundled
//! problems are far below them.

use crate::error::{number, Error, Result};

/// The budgets; [`Limits::default`] is the stated one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Mesh intervals of `musco solve` (default 100,000: the six-muscle `elbow_effort` needs
    /// about 12 kB and 0.25 ms per interval — measured 130 MB and 2.4 s at 10,000 intervals,
    /// 500 MB and 9.7 s at 40,000 — so about 1.2 GB and half a minute at the limit; a
    /// nonlinear problem solves such a program once per SCP iteration).
    pub mesh_intervals: usize,
    /// Integration steps of `musco simulate`, counted as duration / step and duration / the
    /// fastest activation time constant (default 10⁷: seconds to minutes of Runge–Kutta).
    pub simulation_steps: f64,
    /// Points of each steady force-velocity branch of `musco huxley` (`steady.points`,
    /// `steady.lengthening_points`; default 10⁴, each a steady solve over the whole x-grid).
    pub steady_points: usize,
    /// Time steps of a `musco huxley` transient, duration / time_step (default 10⁷: each step
    /// advances n(x) over the whole grid, minutes at the limit).
    pub transient_steps: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            mesh_intervals: 100_000,
            simulation_steps: 1e7,
            steady_points: 10_000,
            transient_steps: 1e7,
        }
    }
}

impl Limits {
    /// The default budgets times `factor` ≥ 1 (`--max-work FACTOR`).
    pub fn scaled(factor: f64) -> Result<Self> {
        if !(factor.is_finite() && factor >= 1.0) {
            return Err(Error::invalid(
                "--max-work",
                format!("must be a finite factor ≥ 1, got {}", number(factor)),
            ));
        }
        let base = Self::default();
        Ok(Self {
            mesh_intervals: (base.mesh_intervals as f64 * factor).min(usize::MAX as f64) as usize,
            simulation_steps: base.simulation_steps * factor,
            steady_points: (base.steady_points as f64 * factor).min(usize::MAX as f64) as usize,
            transient_steps: base.transient_steps * factor,
        })
    }

    /// The sentence every budget's refusal ends with.
    pub fn how_to_raise() -> &'static str {
        "pass --max-work FACTOR (e.g. --max-work 10) to raise every limit by that factor, if \
         the machine has the memory and time"
    }
}
