//! The one error type of the crate.

use terrawatt_terrain::Cell;

/// Everything that can go wrong building a graph or planning on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The cell size is not a number of metres in
    /// [[`terrawatt_terrain::MIN_CELL_SIZE_M`], [`terrawatt_terrain::MAX_CELL_SIZE_M`]].
    #[error("cell size must be a number of metres in [1e-6, 1e6], got {0}")]
    BadCellSize(f64),
    /// The robot mass for the gravity term is negative or not finite.
    #[error("robot mass must be a finite number of kg >= 0, got {0}")]
    BadMass(f64),
    /// The grid has too many cells for 32-bit cell indices.
    #[error("a grid of {cells} cells is too large (at most 4294967294)")]
    TooLarge {
        /// Number of cells.
        cells: usize,
    },
    /// The elevation layer has another shape than the cost field.
    #[error(
        "the elevation grid is {}×{} (width×height) but the energy grid is {}×{}",
        found.0, found.1, expected.0, expected.1
    )]
    ElevationShape {
        /// `(width, height)` of the cost field.
        expected: (usize, usize),
        /// `(width, height)` of the elevation grid.
        found: (usize, usize),
    },
    /// An elevation is not finite.
    #[error("elevation at cell {cell} is {value}; elevations must be finite metres")]
    BadElevation {
        /// The cell.
        cell: Cell,
        /// Its value.
        value: f64,
    },
    /// A cost given to [`crate::GridGraph::from_array`] is not an energy per metre.
    #[error(
        "cost at cell {cell} is {value}; costs are J/m in [0, 1e12], or inf for an impassable cell (never NaN or negative)"
    )]
    BadCost {
        /// The first such cell (row-major).
        cell: Cell,
        /// Its value.
        value: f64,
    },
    /// A run to rewrite is not a span of a row of the grid.
    #[error(
        "the run of row {y} from x = {x_start} to {x_end} is not a span of the {width}×{height} grid (y must be < {height}, x_start <= x_end <= {width})"
    )]
    BadRun {
        /// Its row.
        y: usize,
        /// Its first column.
        x_start: usize,
        /// One past its last column.
        x_end: usize,
        /// Columns of the grid.
        width: usize,
        /// Rows of the grid.
        height: usize,
    },
    /// A cost array with no row or no column.
    #[error("the cost array is empty ({height} rows × {width} columns)")]
    EmptyGrid {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The start or goal lies outside the grid.
    #[error("{which} cell {cell} is outside the {width}×{height} grid (x must be < {width}, y < {height})")]
    OutOfBounds {
        /// Start or goal.
        which: Endpoint,
        /// The cell.
        cell: Cell,
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The start or goal is an impassable cell.
    #[error("{which} cell {cell} is impassable (its cost is inf)")]
    Impassable {
        /// Start or goal.
        which: Endpoint,
        /// The cell.
        cell: Cell,
    },
    /// No legal path joins start and goal.
    #[error("the goal {goal} cannot be reached from the start {start}: impassable cells separate them")]
    Unreachable {
        /// The start.
        start: Cell,
        /// The goal.
        goal: Cell,
    },
    /// A move of a trajectory is not a legal move of the graph.
    #[error("the move {from} → {to} is not legal: {reason}")]
    IllegalMove {
        /// Where the move starts.
        from: Cell,
        /// Where it ends.
        to: Cell,
        /// Why it is not legal.
        reason: &'static str,
    },
}

/// Which end of a query a cell is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// The start cell.
    Start,
    /// The goal cell.
    Goal,
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Start => "start",
            Self::Goal => "goal",
        })
    }
}
