//! The generalized forces a motion requires (the right-hand side τ of the moment balance
//! Σᵢ rᵢⱼ Fᵢ + reserves = τⱼ), from OpenSim's Inverse Dynamics tool output (`.sto`, columns
//! `<coordinate>_moment` and `<coordinate>_force`) or a CSV with one column per coordinate
//! (named `<coordinate>`, like `opensim_generalized_forces.csv`).
//!
//! A dependent coordinate qd = f(qi) of a `CoordinateCouplerConstraint` moves with its
//! independent coordinate, so its generalized force acts on qi through the constraint:
//! by virtual work, τᵢ += (∂qd/∂qi)·τd (the slope of a linear coupler; opensim-core's
//! `CoordinateCouplerConstraint`, and the fold `g[ind] += slope·g[dep]` of the walking
//! case's export script). The fold is done on the tabulated values.
//!
//! Between the tabulated times each folded column is interpolated by the natural quintic
//! spline ([`QuinticSpline`]) — the interpolant OpenSim applies to the coordinates the forces
//! come from: inverse dynamics of a motion given by quintic splines is smooth, and the
//! interpolant reproduces the table exactly at its own times (where a collocation mesh on the
//! table's grid samples it) and to sixth order in the step between them.

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::sto::{self, TimeSeries};
use crate::numerics::quintic_spline::QuinticSpline;

use super::motion::{column_spline, TimeWindow};

/// A linear coupling qd = slope · qi + offset of a dependent coordinate to an independent one.
#[derive(Debug, Clone, PartialEq)]
pub struct Coupling<'a> {
    /// The dependent coordinate (not a free coordinate).
    pub dependent: &'a str,
    /// The independent coordinate it follows.
    pub independent: &'a str,
    /// ∂qd/∂qi.
    pub slope: f64,
}

/// The required generalized forces \[N·m or N\] of free coordinates, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralizedForces {
    names: Vec<String>,
    splines: Vec<QuinticSpline>,
    window: TimeWindow,
}

impl GeneralizedForces {
    /// Reads the generalized forces of `coordinates` (in this order) from `path` (`.sto`,
    /// `.mot`, or by its extension `.csv`), the forces of each coupling's dependent coordinate
    /// added to its independent one. The window must lie inside the table's times.
    pub fn read(
        path: &Path,
        coordinates: &[&str],
        couplings: &[Coupling],
        window: TimeWindow,
    ) -> Result<Self> {
        let targets = couplings
            .iter()
            .map(|coupling| {
                let target = coordinates.iter().position(|&c| c == coupling.independent);
                let free = coordinates.contains(&coupling.dependent);
                match target {
                    Some(target) if !free && coupling.slope.is_finite() => Ok(target),
                    _ => Err(Error::invalid(
                        "coupling",
                        format!(
                            "`{}` must follow one of the coordinates (got `{}`), must not be one \
                             itself, and needs a finite slope (got {})",
                            coupling.dependent, coupling.independent, coupling.slope
                        ),
                    )),
                }
            })
            .collect::<Result<Vec<usize>>>()?;
        let table = sto::read(path)?;
        window.check_inside(&table)?;
        if table.times.len() < 3 {
            return Err(table.error(
                None,
                format!(
                    "{} rows; a quintic spline needs at least 3",
                    table.times.len()
                ),
            ));
        }
        let free_hint = "run inverse dynamics on the model whose coordinates are asked for";
        let indices = coordinates
            .iter()
            .map(|&name| force_column(&table, name, free_hint))
            .collect::<Result<Vec<_>>>()?;
        let mut columns: Vec<Vec<f64>> = indices.iter().map(|&i| table.column(i)).collect();
        let dependent_hint = "if the table already adds it to its independent coordinate, read \
                              it without the coupling";
        for (coupling, &target) in couplings.iter().zip(&targets) {
            let dependent = table.column(force_column(&table, coupling.dependent, dependent_hint)?);
            for (g, d) in columns[target].iter_mut().zip(&dependent) {
                *g += coupling.slope * d;
            }
        }
        let splines = columns
            .iter()
            .zip(&indices)
            .map(|(values, &i)| column_spline(&table, &table.labels[i], values))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            names: coordinates.iter().map(|c| c.to_string()).collect(),
            splines,
            window,
        })
    }

    /// The coordinates, in the order they were asked for.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The time window the data cover.
    pub fn window(&self) -> TimeWindow {
        self.window
    }

    /// The generalized force of coordinate `index` (of [`GeneralizedForces::names`]) at
    /// `time`. No allocation.
    pub fn value(&self, index: usize, time: f64) -> f64 {
        self.splines[index].sample(time).value
    }

    /// Every coordinate's generalized force at `time`, into `out`. No allocation.
    pub fn values_into(&self, time: f64, out: &mut [f64]) {
        for (index, value) in out.iter_mut().enumerate().take(self.splines.len()) {
            *value = self.value(index, time);
        }
    }
}

/// The column of coordinate `name`: the one label among `name`, `name_moment`, `name_force`;
/// `hint` says what to do when there is none.
fn force_column(table: &TimeSeries, name: &str, hint: &str) -> Result<usize> {
    let candidates = [
        name.to_string(),
        format!("{name}_moment"),
        format!("{name}_force"),
    ];
    let found: Vec<usize> = table
        .labels
        .iter()
        .enumerate()
        .filter(|(_, label)| candidates.contains(label))
        .map(|(index, _)| index)
        .collect();
    match found.as_slice() {
        [index] => Ok(*index),
        [] => Err(table.error(
            Some(table.labels_line),
            format!(
                "no column for coordinate `{name}` (`{name}`, `{name}_moment` or `{name}_force`); \
                 the columns are: {}; {hint}",
                table.labels.join(", ")
            ),
        )),
        several => Err(table.error(
            Some(table.labels_line),
            format!(
                "coordinate `{name}` has {} columns ({}); keep one",
                several.len(),
                several
                    .iter()
                    .map(|&i| format!("`{}`", table.labels[i]))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}
