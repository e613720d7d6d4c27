//! The one error type of the crate.

use terrawatt_terrain::{Cell, ClassId};

/// Everything that can go wrong building an energy grid or evaluating the energy model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EnergyError {
    /// Reading the grid file failed (the terrain error names file, line and column).
    #[error(transparent)]
    Terrain(#[from] terrawatt_terrain::TerrainError),
    /// A cost is NaN.
    #[error("energy cost at cell {cell} is NaN; use inf to mark an impassable cell")]
    NaNCost {
        /// The cell.
        cell: Cell,
    },
    /// A cost is negative.
    #[error("energy cost at cell {cell} is {value} J/m; costs must be >= 0 (inf marks an impassable cell)")]
    NegativeCost {
        /// The cell.
        cell: Cell,
        /// The cost.
        value: f64,
    },
    /// A finite cost above [`crate::MAX_ENERGY_J_PER_M`].
    #[error(
        "energy cost at cell {cell} is {value:e} J/m, above the largest accepted 1e12 J/m (inf marks an impassable cell)"
    )]
    CostTooLarge {
        /// The cell.
        cell: Cell,
        /// The cost.
        value: f64,
    },
    /// An occupancy scale's range is not two finite J/m values `lo <= hi`.
    #[error("the energy range must be two finite J/m values LO <= HI, got {lo}, {hi}")]
    BadRange {
        /// J/m of value 0.
        lo: f64,
        /// J/m of value 99.
        hi: f64,
    },
    /// A robot-model parameter is out of range.
    #[error("robot model: {field} must be {what}, got {value}")]
    BadParameter {
        /// The parameter's name.
        field: &'static str,
        /// What is accepted.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A row of a measurements file is malformed.
    #[error("measurements {} line {line}: {message}", path.display())]
    BadMeasurement {
        /// The file.
        path: std::path::PathBuf,
        /// 1-based line number (0 if the whole file is at fault).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A row of a robot log is malformed.
    #[error("robot log {} line {line}: {message}", path.display())]
    BadTelemetry {
        /// The file.
        path: std::path::PathBuf,
        /// 1-based line number (0 if the whole file is at fault).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A sample of a robot log given as rows (an array) is malformed.
    #[error("robot log sample {index}: {message}")]
    BadSample {
        /// 0-based row.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// The model has no rolling resistance for a class that occurs in the map.
    #[error("robot model has no rolling resistance for class {0}, which occurs in the map")]
    UnknownClass(ClassId),
}
