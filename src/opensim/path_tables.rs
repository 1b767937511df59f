//! Muscle paths from OpenSim's MuscleAnalysis tables, for models whose paths are wrapping
//! `GeometryPath`s: `<prefix>_MuscleAnalysis_Length.sto` (the muscle–tendon length of every
//! muscle, one column each) and `<prefix>_MuscleAnalysis_MomentArm_<coordinate>.sto` (the
//! moment arms about one coordinate), as `MuscleAnalysis::printResults` (opensim-core 4.6,
//! `MuscleAnalysis.cpp`) writes them from `Muscle::getLength` and `Muscle::computeMomentArm`
//! at every recorded state of a motion.
//!
//! The tables are functions of time along that motion, not of the coordinates: each column goes
//! through the natural quintic interpolating spline ([`QuinticSpline`], the spline the motion
//! itself uses), and a muscle's path at time t is l(t) and r_j(t). Its lengthening speed is
//! v = −Σ_j r_j(t) q̇_j(t) over the free coordinates, with q̇ the motion's speeds: what
//! OpenSim's `GeometryPath::getLengtheningSpeed` gives at the state MocoInverse prescribes
//! (checked with OpenSim 4.6 to 2·10⁻¹⁵ m/s, wrapping muscles included), and the speed that
//! makes the muscle's power −F·v equal the power Σ_j (r_j F) q̇_j of the generalized forces of
//! the moment balance (Sherman, Seth & Delp 2013, DETC2013-13633: r_j = −∂l/∂q_j by virtual
//! work). The time derivative of the length's spline ([`TableGeometry::length_rate`]) is
//! not used for it: where OpenSim's wrapping makes its moment arms differ from −∂l/∂q, it
//! differs from what OpenSim computes (`docs/opensim.md` measures both).
//!
//! `computeMomentArm` (`MomentArmSolver`) projects the unit speed of the coordinate onto the
//! model's constraints, so the moment arm about a free coordinate already includes the
//! coordinates coupled to it (the patella's β about the knee). Tables about coordinates that
//! are not free (coupled, locked, welded or not in the model) are not used.

use std::path::{Path, PathBuf};

use super::model::{Dependence, Model};
use super::motion::{column_spline, TimeWindow};
use super::paths::{PathState, MAX_SPANNED};
use crate::error::{Error, Result};
use crate::io::sto::{self, TimeSeries};
use crate::numerics::quintic_spline::QuinticSpline;

/// What comes between the prefix and the coordinate in a moment-arm file's name.
const MOMENT_ARM_INFIX: &str = "_MuscleAnalysis_MomentArm_";
/// The end of the length file's name.
const LENGTH_SUFFIX: &str = "_MuscleAnalysis_Length.sto";

/// Moment arms of at most this size \[m\] are zero: `MomentArmSolver`'s rounding about a
/// coordinate a muscle does not cross is of order 10⁻¹⁷ m (MuscleAnalysis prints them as 0 at its
/// 8 decimals), real moment arms are millimetres.
pub const ZERO_MOMENT_ARM: f64 = 1e-12;

/// One `<prefix>_MuscleAnalysis_MomentArm_<coordinate>.sto`.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentArmTable {
    /// The coordinate, from the file's name.
    pub coordinate: String,
    /// The table: one column per muscle [m per rad or m per m].
    pub table: TimeSeries,
}

/// The files of one MuscleAnalysis.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleAnalysisTables {
    /// The folder of the files.
    pub folder: PathBuf,
    /// The `<prefix>` of their names.
    pub prefix: String,
    /// `<prefix>_MuscleAnalysis_Length.sto`: one column per muscle \[m\].
    pub length: TimeSeries,
    /// Every `<prefix>_MuscleAnalysis_MomentArm_<coordinate>.sto` beside it, by file name.
    pub moment_arms: Vec<MomentArmTable>,
}

impl MuscleAnalysisTables {
    /// Reads `length_file`, `<prefix>_MuscleAnalysis_Length.sto`, and every
    /// `<prefix>_MuscleAnalysis_MomentArm_<coordinate>.sto` in its folder. Which moment-arm
    /// files exist decides which coordinates the muscles can have moment arms about.
    pub fn read(length_file: &Path) -> Result<Self> {
        let advice = "run OpenSim's AnalyzeTool with a MuscleAnalysis (compute_moments true) over \
                      the motion; it writes <prefix>_MuscleAnalysis_Length.sto and one \
                      <prefix>_MuscleAnalysis_MomentArm_<coordinate>.sto per coordinate";
        let name = length_file
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("");
        let Some(prefix) = name.strip_suffix(LENGTH_SUFFIX) else {
            return Err(data_error(
                length_file,
                format!("not a MuscleAnalysis length table: the name must end in {LENGTH_SUFFIX}; {advice}"),
            ));
        };
        if !length_file.is_file() {
            return Err(data_error(
                length_file,
                format!("no such file: the muscle lengths are missing; {advice}"),
            ));
        }
        let length = sto::read(length_file)?;
        let folder = match length_file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let start = format!("{prefix}{MOMENT_ARM_INFIX}");
        let entries = std::fs::read_dir(&folder).map_err(|source| Error::Io {
            path: folder.clone(),
            source,
        })?;
        let mut files: Vec<(String, PathBuf)> = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|source| Error::Io {
                path: folder.clone(),
                source,
            })?;
            let file_name = entry.file_name();
            let coordinate = file_name
                .to_str()
                .and_then(|n| n.strip_prefix(&start))
                .and_then(|n| n.strip_suffix(".sto"));
            if let Some(coordinate) = coordinate.filter(|c| !c.is_empty()) {
                files.push((coordinate.to_string(), entry.path()));
            }
        }
        files.sort();
        let moment_arms = files
            .into_iter()
            .map(|(coordinate, path)| {
                Ok(MomentArmTable {
                    coordinate,
                    table: sto::read(&path)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            folder,
            prefix: prefix.to_string(),
            length,
            moment_arms,
        })
    }

    /// Where the moment-arm table of `coordinate` is (or would be).
    pub fn moment_arm_path(&self, coordinate: &str) -> PathBuf {
        self.folder
            .join(format!("{}{MOMENT_ARM_INFIX}{coordinate}.sto", self.prefix))
    }
}

fn data_error(path: &Path, message: String) -> Error {
    Error::DataFile {
        path: path.to_path_buf(),
        line: None,
        message,
    }
}

/// A muscle's splines.
#[derive(Debug, Clone, PartialEq)]
struct TablePath {
    length: QuinticSpline,
    /// The free coordinates with a nonzero moment-arm column, ascending.
    spanned: Vec<usize>,
    /// Their moment arms, same order.
    moment_arms: Vec<QuinticSpline>,
}

/// The paths of every muscle of a model from MuscleAnalysis tables, evaluated along the motion
/// they were computed from.
#[derive(Debug, Clone, PartialEq)]
pub struct TableGeometry {
    names: Vec<String>,
    paths: Vec<TablePath>,
    free_count: usize,
}

impl TableGeometry {
    /// Each muscle of `model` with its length and moment arms from `tables`, splined in time,
    /// for the time window `window` of the motion the tables were computed from.
    ///
    /// Every muscle needs a column in the length table and in every moment-arm table used (the
    /// tables of the free coordinates); every table must cover the window with at least three
    /// rows. Every free coordinate needs its table, except those named in `uncrossed`: the
    /// coordinates the caller knows no muscle crosses, whose moment arms are zero (the zeros
    /// MuscleAnalysis writes for them); a table for one of those must be zero (|r| ≤
    /// [`ZERO_MOMENT_ARM`]) for every muscle.
    pub fn new(
        model: &Model,
        tables: &MuscleAnalysisTables,
        window: TimeWindow,
        uncrossed: &[&str],
    ) -> Result<Self> {
        let free = model.free_coordinates();
        let dependences = model.dependences();
        let free_name = |j: usize| model.coordinates[free[j]].name.as_str();
        if let Some(name) = uncrossed
            .iter()
            .find(|c| !free.iter().any(|&i| model.coordinates[i].name == **c))
        {
            return Err(Error::invalid(
                "uncrossed coordinates",
                format!(
                    "'{name}' is not a free coordinate of {}; name only free coordinates",
                    model.path.display()
                ),
            ));
        }
        let used: Vec<(usize, &TimeSeries)> = tables
            .moment_arms
            .iter()
            .filter_map(
                |t| match model.coordinate(&t.coordinate).map(|i| dependences[i]) {
                    Some(Dependence::Free(j)) => Some((j, &t.table)),
                    _ => None,
                },
            )
            .collect();
        if let Some(j) = (0..free.len())
            .find(|&j| !used.iter().any(|&(k, _)| k == j) && !uncrossed.contains(&free_name(j)))
        {
            let expected = tables.moment_arm_path(free_name(j));
            return Err(tables.length.error(
                None,
                format!(
                    "no moment-arm table for free coordinate '{}' (expected {}): run the \
                     MuscleAnalysis with moment_arm_coordinate_list all (it writes a table for \
                     every coordinate, zeros for those no muscle crosses), or, if no muscle of \
                     the model crosses '{}', name it among the uncrossed coordinates",
                    free_name(j),
                    expected.display(),
                    free_name(j)
                ),
            ));
        }
        for table in std::iter::once(&tables.length).chain(used.iter().map(|(_, t)| *t)) {
            check_covers(table, window)?;
        }
        let mut paths = Vec::with_capacity(model.muscles.len());
        for muscle in &model.muscles {
            let length = spline(&tables.length, &muscle.name, "length")?;
            let mut arms: Vec<(usize, QuinticSpline)> = Vec::new();
            for &(j, table) in &used {
                let column = column_of(table, &muscle.name, "moment-arm")?;
                let nonzero = table
                    .rows
                    .iter()
                    .position(|row| row[column].abs() > ZERO_MOMENT_ARM);
                let Some(row) = nonzero else { continue };
                if uncrossed.contains(&free_name(j)) {
                    return Err(table.error(
                        Some(table.lines[row]),
                        format!(
                            "column `{}`: {} m, but '{}' was named among the coordinates no \
                             muscle crosses; do not name it",
                            muscle.name,
                            table.rows[row][column],
                            free_name(j)
                        ),
                    ));
                }
                let values = table.column(column);
                arms.push((j, column_spline(table, &table.labels[column], &values)?));
            }
            arms.sort_by_key(|(j, _)| *j);
            if arms.len() > MAX_SPANNED {
                return Err(tables.length.error(
                    None,
                    format!(
                        "muscle '{}' has nonzero moment arms about {} free coordinates; musco \
                         holds at most {MAX_SPANNED} per muscle",
                        muscle.name,
                        arms.len()
                    ),
                ));
            }
            let (spanned, moment_arms) = arms.into_iter().unzip();
            paths.push(TablePath {
                length,
                spanned,
                moment_arms,
            });
        }
        Ok(Self {
            names: model.muscles.iter().map(|m| m.name.clone()).collect(),
            paths,
            free_count: free.len(),
        })
    }

    /// The muscles' names, in the model's order.
    pub fn muscle_names(&self) -> &[String] {
        &self.names
    }

    /// The number of free coordinates the geometry is evaluated at.
    pub fn free_coordinate_count(&self) -> usize {
        self.free_count
    }

    /// The free coordinates (indices into [`Model::free_coordinates`]) about which muscle
    /// `muscle` has a moment-arm table with a nonzero column, ascending.
    pub fn spanned(&self, muscle: usize) -> &[usize] {
        &self.paths[muscle].spanned
    }

    /// Muscle `muscle`'s path at `time` along the tables' motion, its lengthening speed
    /// −Σ r_j q̇_j from the free coordinates' `speeds` ([`Model::free_coordinates`] order). No
    /// allocation.
    pub fn evaluate(&self, muscle: usize, time: f64, speeds: &[f64]) -> PathState {
        let path = &self.paths[muscle];
        let mut state = PathState {
            length: path.length.sample(time).value,
            ..PathState::default()
        };
        for (slot, (&j, arm)) in path.spanned.iter().zip(&path.moment_arms).enumerate() {
            state.moment_arms[slot] = arm.sample(time).value;
            state.lengthening_speed -= state.moment_arms[slot] * speeds[j];
        }
        state
    }

    /// The time derivative of muscle `muscle`'s length spline at `time` \[m/s\]: the other
    /// estimate of its lengthening speed.
    pub fn length_rate(&self, muscle: usize, time: f64) -> f64 {
        self.paths[muscle].length.sample(time).first_derivative
    }
}

/// The index of `muscle`'s column in `table`, or an error naming the file, its labels line and
/// the muscle.
fn column_of(table: &TimeSeries, muscle: &str, what: &str) -> Result<usize> {
    table
        .labels
        .iter()
        .position(|l| l == muscle)
        .ok_or_else(|| {
            table.error(
                Some(table.labels_line),
                format!(
                    "no column for muscle '{muscle}' in this {what} table; run the MuscleAnalysis \
                 with every muscle of the model (muscle_list all)"
                ),
            )
        })
}

/// The spline of `muscle`'s column of `table`.
fn spline(table: &TimeSeries, muscle: &str, what: &str) -> Result<QuinticSpline> {
    let column = column_of(table, muscle, what)?;
    column_spline(table, &table.labels[column], &table.column(column))
}

/// The table must cover the window with at least 3 rows (a quintic spline needs them).
fn check_covers(table: &TimeSeries, window: TimeWindow) -> Result<()> {
    window.check_inside(table)?;
    if table.times.len() < 3 {
        return Err(table.error(
            None,
            format!(
                "{} rows; a quintic spline needs at least 3",
                table.times.len()
            ),
        ));
    }
    Ok(())
}
