//! The polishing step of the interior-point method: Newton's step with μ = 0 on the active
//! set the barrier has found (the bounds whose multiplier exceeds their slack held on them,
//! the others free with zero multipliers), solved on the barrier's own KKT system, with a
//! primal-dual active-set loop where the guess of the active set is wrong.

use super::{Barrier, Iterate};
use crate::error::Result;
use crate::ocp::problem::ScpSettings;

/// Which bound of a variable the polishing step holds it on.
#[derive(Clone, Copy)]
enum Side {
    Lower,
    Upper,
}

/// A variable closer than this to a bound (scaled) is held on it by the polishing step.
const ACTIVE_DISTANCE: f64 = 1e-7;
/// The diagonal weight that holds a variable on its bound in the polishing step's KKT
/// system: its step is then exact to ~1e-14 relative, and the variable is put on the bound.
const HOLD_WEIGHT: f64 = 1e14;
/// The polishing step's dual regularisation δ_c: a constraint on held variables only keeps
/// a finite multiplier.
const POLISH_REGULARIZATION: f64 = 1e-10;
/// How far (scaled) the polishing step may carry a free variable across its bound before it
/// is held there and the step solved again; less is put onto the bound.
const POLISH_CROSSING: f64 = 1e-9;
/// Active-set passes of one polishing step at most: each frees or holds a few bounds (the
/// 6-muscle De Groote elbow at 400 intervals settles its 2283 held bounds in 11).
const POLISH_PASSES: usize = 20;
/// Polishing steps at most.
const POLISH_STEPS: usize = 3;
/// Largest move of any scaled variable in the polishing step.
const POLISH_LARGEST_STEP: f64 = 1e-2;

/// The outcome of a polishing step: the iterate, its scaled Jacobian and its stationarity.
pub(super) struct Polished {
    pub(super) it: Iterate,
    jacobian: Vec<f64>,
    pub(super) stationarity: f64,
}

impl Barrier<'_> {
    /// The polished solution from `it` ([`Barrier::polish`]), improved by up to
    /// [`POLISH_STEPS`] − 1 further steps on the settled active set (each squares the
    /// residuals) while they lower the residuals and are not yet 1e-3 of the tolerances; `None`
    /// when the first step does not pass the KKT test. `jacobian` is the scaled Jacobian at
    /// `it`.
    pub(super) fn polished_solution(
        &mut self,
        it: &Iterate,
        jacobian: &[f64],
        settings: &ScpSettings,
    ) -> Result<Option<Polished>> {
        let Some(mut polished) = self.polish(it, jacobian, settings)? else {
            return Ok(None);
        };
        let residual = |p: &Polished| {
            (p.it.at.violation_max / settings.feasibility_tolerance)
                .max(p.stationarity / settings.optimality_tolerance)
        };
        for _ in 1..POLISH_STEPS {
            if residual(&polished) <= 1e-3 {
                break;
            }
            self.curvature_at(&polished.it)?;
            match self.polish(&polished.it, &polished.jacobian, settings)? {
                Some(next) if residual(&next) < residual(&polished) => polished = next,
                _ => break,
            }
        }
        Ok(Some(polished))
    }

    /// The active-set Newton step at a first-order point (μ = 0; Nocedal & Wright 2006,
    /// §18.1): the bounds whose multipliers exceed their slacks are held exactly, the rest are
    /// free with zero multipliers, so the complementarity gap the barrier leaves (about μ per
    /// bound) vanishes. It is solved with the barrier's own KKT system — a held variable gets
    /// the diagonal weight [`HOLD_WEIGHT`] and the right-hand side that puts it on its bound
    /// — so only the values are factorised again. A free variable the step carries across a
    /// bound is held on it, a held bound whose multiplier pulls is freed, and the step solved
    /// again (a primal-dual active-set pass, at most [`POLISH_PASSES`]). The polished iterate,
    /// when it passes the KKT test with its own multipliers; `None` when the active set does
    /// not settle, the reduced Hessian is not positive definite, or the step is long.
    /// `jacobian` is the scaled Jacobian at `it`, and `self.hessian` must hold the Lagrangian
    /// curvature there ([`Barrier::curvature_at`]).
    fn polish(
        &mut self,
        it: &Iterate,
        jacobian: &[f64],
        settings: &ScpSettings,
    ) -> Result<Option<Polished>> {
        let nf = self.free.len();
        let m = self.t.constraint_count();
        let mut hold: Vec<Option<Side>> = (0..nf)
            .map(|k| {
                let (sl, su) = self.slacks(&it.zeta, k);
                if sl <= ACTIVE_DISTANCE || it.lower_duals[k] > sl {
                    Some(Side::Lower)
                } else if su <= ACTIVE_DISTANCE || it.upper_duals[k] > su {
                    Some(Side::Upper)
                } else {
                    None
                }
            })
            .collect();
        let residuals = self.sub.scaled_residuals(&it.at.constraints.values);
        let jty = self.jacobian_transpose_times(jacobian, &it.y);
        for _ in 0..POLISH_PASSES {
            let diagonal: Vec<f64> = self
                .free
                .iter()
                .zip(&hold)
                .map(|(&i, h)| {
                    self.objective_diagonal[i] + if h.is_some() { HOLD_WEIGHT } else { 0.0 }
                })
                .collect();
            if !self.kkt.factor(
                &diagonal,
                Some(&self.hessian),
                jacobian,
                POLISH_REGULARIZATION,
            )? {
                return Ok(None);
            }
            let mut rhs = vec![0.0; nf + m];
            for (k, &i) in self.free.iter().enumerate() {
                rhs[k] = match hold[k] {
                    Some(Side::Lower) => HOLD_WEIGHT * (self.lower[k] - it.zeta[i]),
                    Some(Side::Upper) => HOLD_WEIGHT * (self.upper[k] - it.zeta[i]),
                    None => -(self.objective_diagonal[i] * it.zeta[i] + jty[k]),
                };
            }
            for (r, c) in rhs[nf..].iter_mut().zip(&residuals) {
                *r = -c;
            }
            self.kkt.solve(&mut rhs)?;
            if rhs.iter().any(|v| !v.is_finite())
                || rhs[..nf].iter().any(|d| d.abs() > POLISH_LARGEST_STEP)
            {
                return Ok(None);
            }
            let mut zeta = it.zeta.clone();
            let mut crossed = false;
            for (k, &i) in self.free.iter().enumerate() {
                zeta[i] = match hold[k] {
                    Some(Side::Lower) => self.lower[k],
                    Some(Side::Upper) => self.upper[k],
                    None => it.zeta[i] + rhs[k],
                };
                // A variable the step carries just across its bound (a degenerate one: slack and
                // multiplier both vanish) goes onto the bound; further, it is held there.
                if hold[k].is_none() {
                    if zeta[i] < self.lower[k] {
                        if zeta[i] < self.lower[k] - POLISH_CROSSING {
                            hold[k] = Some(Side::Lower);
                            crossed = true;
                        }
                        zeta[i] = self.lower[k];
                    } else if zeta[i] > self.upper[k] {
                        if zeta[i] > self.upper[k] + POLISH_CROSSING {
                            hold[k] = Some(Side::Upper);
                            crossed = true;
                        }
                        zeta[i] = self.upper[k];
                    }
                }
            }
            if crossed {
                continue;
            }
            let Ok(at) = self.evaluate(&zeta) else {
                return Ok(None);
            };
            let y: Vec<f64> = it.y.iter().zip(&rhs[nf..]).map(|(y, dy)| y + dy).collect();
            // The held bounds' multipliers close the stationarity rows at the new point.
            let jacobian_new = self.jacobian(&at);
            let jty_new = self.jacobian_transpose_times(&jacobian_new, &y);
            let gradient: Vec<f64> = (0..nf)
                .map(|k| self.objective_diagonal[self.free[k]] * zeta[self.free[k]] + jty_new[k])
                .collect();
            let scale = 1.0 + gradient.iter().fold(0.0f64, |a, g| a.max(g.abs()));
            let (mut lower_duals, mut upper_duals) = (vec![0.0; nf], vec![0.0; nf]);
            let mut pulling = false;
            for k in 0..nf {
                let multiplier = match hold[k] {
                    Some(Side::Lower) => {
                        lower_duals[k] = gradient[k];
                        gradient[k]
                    }
                    Some(Side::Upper) => {
                        upper_duals[k] = -gradient[k];
                        -gradient[k]
                    }
                    None => continue,
                };
                if multiplier < -1e-8 * scale {
                    hold[k] = None;
                    pulling = true;
                }
            }
            if pulling {
                continue;
            }
            let polished = Iterate {
                zeta,
                at,
                y,
                lower_duals,
                upper_duals,
            };
            let errors = self.errors(&polished, &jacobian_new, 0.0);
            let passed = errors.infeasibility <= settings.feasibility_tolerance
                && errors.stationarity <= settings.optimality_tolerance;
            return Ok(passed.then_some(Polished {
                it: polished,
                jacobian: jacobian_new,
                stationarity: errors.stationarity,
            }));
        }
        Ok(None)
    }
}
