//! One interface to a model's muscle paths, whichever source they come from: function-based
//! paths ([`MuscleGeometry`], functions of the coordinates) or MuscleAnalysis tables
//! ([`TableGeometry`], functions of time along the motion they were computed from). A
//! collocation point of a prescribed motion has both a time and the coordinates' values and
//! speeds there, so [`MusclePaths::evaluate`] takes all three and each source uses what it
//! needs; both give the lengthening speed as −Σ_j r_j q̇_j of the same speeds.

use super::path_tables::TableGeometry;
use super::paths::{MuscleGeometry, PathState};

/// A model's muscle paths.
#[derive(Debug, Clone, PartialEq)]
pub enum MusclePaths {
    /// From a `FunctionBasedPathSet` (`docs/opensim.md`, "Muscle geometry").
    Functions(MuscleGeometry),
    /// From MuscleAnalysis tables (`docs/opensim.md`, "Muscle paths from MuscleAnalysis tables").
    Tables(TableGeometry),
}

impl MusclePaths {
    /// The muscles' names, in the model's order.
    pub fn muscle_names(&self) -> &[String] {
        match self {
            Self::Functions(g) => g.muscle_names(),
            Self::Tables(g) => g.muscle_names(),
        }
    }

    /// The number of free coordinates the paths are evaluated at.
    pub fn free_coordinate_count(&self) -> usize {
        match self {
            Self::Functions(g) => g.free_coordinate_count(),
            Self::Tables(g) => g.free_coordinate_count(),
        }
    }

    /// The free coordinates muscle `muscle` can have moment arms about, ascending; the order of
    /// [`PathState::moment_arms`].
    pub fn spanned(&self, muscle: usize) -> &[usize] {
        match self {
            Self::Functions(g) => g.spanned(muscle),
            Self::Tables(g) => g.spanned(muscle),
        }
    }

    /// Muscle `muscle`'s path at `time`, where the free coordinates have values `q` and speeds
    /// `speeds` ([`super::model::Model::free_coordinates`] order). No allocation.
    pub fn evaluate(&self, muscle: usize, time: f64, q: &[f64], speeds: &[f64]) -> PathState {
        match self {
            Self::Functions(g) => g.evaluate(muscle, q, speeds),
            Self::Tables(g) => g.evaluate(muscle, time, speeds),
        }
    }

    /// The moment arm of muscle `muscle` about free coordinate `free` in `state` (zero for a
    /// coordinate it does not span).
    pub fn moment_arm(&self, muscle: usize, state: &PathState, free: usize) -> f64 {
        self.spanned(muscle)
            .iter()
            .position(|&j| j == free)
            .map_or(0.0, |slot| state.moment_arms[slot])
    }
}
