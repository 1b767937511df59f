//! Tracking goals: the `[tracking]` table of a problem file. Control tracking is Moco's
//! `MocoControlTrackingGoal` (the goal of exampleMocoInverse's EMG variant):
//! `w·∫ Σ_i (u_i(t) − s_i·r_i(t))² dt` over the tracked muscles' excitations u_i, with r_i a
//! column of a reference table (e.g. normalised EMG) through a quintic interpolating spline
//! (as OpenSim's `GCVSplineSet` of degree 5 without smoothing, `docs/opensim-motion.md`) and
//! s_i a scale factor. Muscles without a reference are left to the effort goal.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{require_non_negative, require_positive, Error, Result};
use crate::io::problem_file::{resolve_relative, unreadable_data_file};
use crate::io::sto;
use crate::numerics::quintic_spline::QuinticSpline;
use crate::ocp::problem::Muscle;
use crate::opensim::motion::column_spline;

/// `[tracking]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingSpec {
    /// The reference table (`.sto`, `.mot` or `.csv`), relative to the problem file.
    pub file: PathBuf,
    /// The goal's weight w (> 0).
    pub weight: f64,
    /// The tracked muscles.
    pub controls: Vec<TrackedControlSpec>,
}

/// One tracked excitation, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackedControlSpec {
    /// The muscle's name.
    pub muscle: String,
    /// The reference table's column.
    pub column: String,
    /// The scale factor s (≥ 0) of the column.
    #[serde(default = "unit_scale")]
    pub scale: f64,
}

fn unit_scale() -> f64 {
    1.0
}

/// A resolved control-tracking goal.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlTracking {
    /// The weight w.
    pub weight: f64,
    /// The tracked excitations.
    pub controls: Vec<TrackedControl>,
}

/// One tracked excitation.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedControl {
    /// Index of the muscle in the problem.
    pub muscle: usize,
    /// The reference column's label, for messages.
    pub column: String,
    /// The scale s.
    pub scale: f64,
    /// r(t).
    pub reference: QuinticSpline,
}

impl TrackedControl {
    /// The tracked value s·r(t).
    pub fn target(&self, time: f64) -> f64 {
        self.scale * self.reference.sample(time).value
    }

    /// The largest |r| at the reference's knots.
    pub fn reference_bound(&self) -> f64 {
        self.reference
            .knots()
            .iter()
            .map(|&t| self.reference.sample(t).value.abs())
            .fold(0.0, f64::max)
    }
}

/// Resolves `[tracking]` (read relative to the problem file at `path`) for `muscles` over
/// [initial_time, final_time].
pub fn resolve_tracking(
    spec: &TrackingSpec,
    path: &Path,
    muscles: &[Muscle],
    initial_time: f64,
    final_time: f64,
) -> Result<ControlTracking> {
    require_positive("tracking.weight", spec.weight)?;
    if spec.controls.is_empty() {
        return Err(Error::invalid(
            "tracking.controls",
            "name at least one muscle to track: { muscle = \"…\", column = \"…\", scale = … }",
        ));
    }
    let file = resolve_relative(path, &spec.file);
    let table = sto::read(&file).map_err(|e| unreadable_data_file("tracking.file", e))?;
    let (first, last) = match (table.times.first(), table.times.last()) {
        (Some(&first), Some(&last)) if table.times.len() >= 3 => (first, last),
        _ => {
            return Err(table.error(
                None,
                "a reference needs at least 3 rows for its quintic spline",
            ))
        }
    };
    if initial_time < first || final_time > last {
        return Err(table.error(
            None,
            format!(
                "the reference spans {first} s to {last} s but the mesh runs from \
                 {initial_time} s to {final_time} s; give a reference that covers the mesh"
            ),
        ));
    }
    let mut controls = Vec::with_capacity(spec.controls.len());
    for (k, control) in spec.controls.iter().enumerate() {
        let key = format!("tracking.controls[{k}]");
        let muscle = muscles
            .iter()
            .position(|m| m.name == control.muscle)
            .ok_or_else(|| {
                Error::invalid(
                    format!("{key}.muscle"),
                    format!("`{}` is not a muscle of the problem", control.muscle),
                )
            })?;
        if let Some(j) = spec.controls[..k]
            .iter()
            .position(|c| c.muscle == control.muscle)
        {
            return Err(Error::invalid(
                format!("{key}.muscle"),
                format!(
                    "`{}` is tracked by tracking.controls[{j}] too",
                    control.muscle
                ),
            ));
        }
        require_non_negative(&format!("{key}.scale"), control.scale)?;
        let column = table
            .labels
            .iter()
            .position(|l| *l == control.column)
            .ok_or_else(|| {
                table.error(
                    Some(table.labels_line),
                    format!(
                        "no column `{}` ({key}.column); the columns are: {}",
                        control.column,
                        table.labels.join(", ")
                    ),
                )
            })?;
        controls.push(TrackedControl {
            muscle,
            column: control.column.clone(),
            scale: control.scale,
            reference: column_spline(&table, &table.labels[column], &table.column(column))?,
        });
    }
    Ok(ControlTracking {
        weight: spec.weight,
        controls,
    })
}
