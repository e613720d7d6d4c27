//! The size limit the readers enforce before they allocate a map: at most [`max_cells`] cells
//! (default [`DEFAULT_MAX_CELLS`] = 4096², a 2 km × 2 km farm at 0.5 m). A file that declares
//! more (an image header, a TIFF's dimensions) or holds more (a CSV grid, checked while it is
//! read) is refused with [`crate::TerrainError::TooManyCells`], which names the limit and how
//! to raise it. The command-line program sets it from `--max-cells`; a library user raises it
//! with [`set_max_cells`].

use std::sync::atomic::{AtomicU64, Ordering};

/// The default limit: 4096 × 4096 cells.
pub const DEFAULT_MAX_CELLS: u64 = 4096 * 4096;

static MAX_CELLS: AtomicU64 = AtomicU64::new(DEFAULT_MAX_CELLS);

/// The largest number of cells a reader accepts.
pub fn max_cells() -> u64 {
    MAX_CELLS.load(Ordering::Relaxed)
}

/// Sets the largest number of cells a reader accepts (for the whole process).
pub fn set_max_cells(n: u64) {
    MAX_CELLS.store(n, Ordering::Relaxed);
}

/// Checks a declared `width × height` against the limit.
pub fn check_cells(path: &std::path::Path, width: u64, height: u64) -> Result<(), crate::TerrainError> {
    let cells = width.saturating_mul(height);
    if cells > max_cells() {
        return Err(crate::TerrainError::TooManyCells { path: path.to_owned(), width, height, limit: max_cells() });
    }
    Ok(())
}
