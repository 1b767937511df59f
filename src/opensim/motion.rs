//! Generalized coordinates from OpenSim inverse-kinematics or RRA files (`.sto`, `.mot`), as
//! OpenSim's MocoInverse sees them: every coordinate column through the natural quintic
//! interpolating spline ([`QuinticSpline`]), values in radians or metres, speeds and
//! accelerations its derivatives.
//!
//! MocoInverse (`MocoInverse::initializeInternal`, opensim-core 4.x) converts the table to
//! radians (`TableProcessor::processAndConvertToRadians`: the rotational coordinates, when the
//! header says `inDegrees=yes`; the header must say yes or no), and prescribes the motion with
//! `PositionMotion::createFromStatesTrajectory`, which fits a `GCVSplineSet` (degree 5, error
//! variance 0) to every `…/value` column over all of the table's rows; speeds and
//! accelerations are the spline's first and second derivatives. `…/speed` columns are not
//! used. Dependent coordinates (a `CoordinateCouplerConstraint`'s, such as the patella's
//! `knee_angle_r_beta`) follow from their independent coordinate through the coupler and are
//! not read here.

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::sto::{self, TimeSeries};
use crate::numerics::quintic_spline::QuinticSpline;

/// The natural quintic spline through `values` at the table's times; a fault names the table
/// and the column `label`.
pub fn column_spline(table: &TimeSeries, label: &str, values: &[f64]) -> Result<QuinticSpline> {
    QuinticSpline::natural_interpolant(&table.times, values).map_err(|e| {
        let reason = match e {
            Error::InvalidParameter { reason, .. } => reason,
            other => other.to_string(),
        };
        table.error(None, format!("column `{label}`: {reason}"))
    })
}

/// A time interval \[s\] that the data must cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeWindow {
    /// First time \[s\].
    pub start: f64,
    /// Last time \[s\].
    pub end: f64,
}

impl TimeWindow {
    /// Checks that the window is an interval (start < end, both finite) inside the table's
    /// times; the error names the file, the window and the data's span.
    pub(crate) fn check_inside(&self, table: &TimeSeries) -> Result<()> {
        if !(self.start.is_finite() && self.end.is_finite() && self.start < self.end) {
            return Err(Error::invalid(
                "time window",
                format!(
                    "must be finite with start < end, got [{}, {}] s",
                    self.start, self.end
                ),
            ));
        }
        let (first, last) = match (table.times.first(), table.times.last()) {
            (Some(&first), Some(&last)) => (first, last),
            _ => return Err(table.error(None, "the table has no rows")),
        };
        if self.start < first || self.end > last {
            return Err(table.error(
                None,
                format!(
                    "the time window [{}, {}] s is not inside the data, which span [{first}, \
                     {last}] s; choose a window inside the data or give a longer table",
                    self.start, self.end
                ),
            ));
        }
        Ok(())
    }
}

/// A coordinate's value \[rad or m\], speed \[rad/s or m/s\] and acceleration \[rad/s² or m/s²\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoordinateSample {
    /// q.
    pub value: f64,
    /// q̇.
    pub speed: f64,
    /// q̈.
    pub acceleration: f64,
}

/// The prescribed coordinates of a motion, by name, over a time window inside the data.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    names: Vec<String>,
    splines: Vec<QuinticSpline>,
    window: TimeWindow,
}

/// The coordinate a column label names: `…/<coordinate>/value` (OpenSim's absolute
/// `/jointset/<joint>/<coordinate>/value`, as `PositionMotion::createFromTable` takes any
/// label ending in `/value`) or a bare `<coordinate>` (IK `.mot` files); other paths
/// (`…/speed`, forces, activations) name none.
pub fn coordinate_of_label(label: &str) -> Option<&str> {
    match label.strip_suffix("/value") {
        Some(path) => path.rsplit('/').next().filter(|name| !name.is_empty()),
        None => (!label.contains('/')).then_some(label),
    }
}

impl Motion {
    /// Reads `coordinates` (in this order) from the IK/RRA table at `path`; `is_rotational`
    /// says which are angles (converted from degrees when the header says `inDegrees=yes`;
    /// the others are metres). The window must lie inside the table's times.
    pub fn read(
        path: &Path,
        coordinates: &[&str],
        is_rotational: &dyn Fn(&str) -> bool,
        window: TimeWindow,
    ) -> Result<Self> {
        let table = sto::read(path)?;
        let in_degrees = table.in_degrees()?;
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
        let columns = coordinate_columns(&table)?;
        let splines = coordinates
            .iter()
            .map(|&name| {
                let index = columns
                    .iter()
                    .find(|(coordinate, _)| *coordinate == name)
                    .map(|&(_, index)| index)
                    .ok_or_else(|| missing_coordinate(&table, name, &columns))?;
                let mut values = table.column(index);
                if in_degrees && is_rotational(name) {
                    values.iter_mut().for_each(|v| *v = v.to_radians());
                }
                column_spline(&table, &table.labels[index], &values)
            })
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

    /// q, q̇, q̈ of coordinate `index` (of [`Motion::names`]) at `time`. No allocation.
    pub fn sample(&self, index: usize, time: f64) -> CoordinateSample {
        let s = self.splines[index].sample(time);
        CoordinateSample {
            value: s.value,
            speed: s.first_derivative,
            acceleration: s.second_derivative,
        }
    }

    /// Every coordinate at `time`, into `out` (one entry per coordinate). No allocation.
    pub fn sample_all(&self, time: f64, out: &mut [CoordinateSample]) {
        for (index, sample) in out.iter_mut().enumerate().take(self.splines.len()) {
            *sample = self.sample(index, time);
        }
    }
}

/// (coordinate, column index) of every label that names a coordinate; a coordinate with two
/// columns is an error.
fn coordinate_columns(table: &TimeSeries) -> Result<Vec<(&str, usize)>> {
    let mut columns: Vec<(&str, usize)> = Vec::new();
    for (index, label) in table.labels.iter().enumerate() {
        let Some(name) = coordinate_of_label(label) else {
            continue;
        };
        if let Some(&(_, other)) = columns.iter().find(|(c, _)| *c == name) {
            return Err(table.error(
                Some(table.labels_line),
                format!(
                    "coordinate `{name}` has two columns, `{}` and `{label}`; keep one",
                    table.labels[other]
                ),
            ));
        }
        columns.push((name, index));
    }
    Ok(columns)
}

fn missing_coordinate(table: &TimeSeries, name: &str, columns: &[(&str, usize)]) -> Error {
    let present: Vec<&str> = columns.iter().map(|&(c, _)| c).collect();
    table.error(
        Some(table.labels_line),
        format!(
            "no column for coordinate `{name}` (a label `{name}` or `/jointset/<joint>/{name}/value`); \
             the coordinates in the file are: {}; export the motion with every coordinate of the model",
            if present.is_empty() { "none".to_string() } else { present.join(", ") }
        ),
    )
}
