//! The row-major grid every layer of a map is stored in.

use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use serde::{Deserialize, Serialize};

use crate::TerrainError;

/// A cell of a grid: `x` is the column, `y` the row, row 0 at the top (image convention).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(from = "(usize, usize)", into = "(usize, usize)")]
pub struct Cell {
    /// Column, `0..width`.
    pub x: usize,
    /// Row, `0..height`, row 0 at the top.
    pub y: usize,
}

impl Cell {
    /// The cell in column `x`, row `y`.
    pub const fn new(x: usize, y: usize) -> Self {
        Self { x, y }
    }

    /// Whether the two cells are distinct and touch by a side or a corner (8-connectivity).
    pub fn is_8_adjacent(self, other: Cell) -> bool {
        let dx = self.x.abs_diff(other.x);
        let dy = self.y.abs_diff(other.y);
        dx <= 1 && dy <= 1 && (dx, dy) != (0, 0)
    }
}

impl From<(usize, usize)> for Cell {
    fn from((x, y): (usize, usize)) -> Self {
        Self { x, y }
    }
}

impl From<Cell> for (usize, usize) {
    fn from(cell: Cell) -> Self {
        (cell.x, cell.y)
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// A `width × height` grid of values stored row-major: cell `(x, y)` is at index
/// `y · width + x`. Never empty: both dimensions are at least 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid<T> {
    width: usize,
    height: usize,
    cells: Vec<T>,
}

impl<T> Grid<T> {
    /// A grid from row-major values. Fails if a dimension is zero or `cells.len() != width · height`.
    pub fn from_vec(width: usize, height: usize, cells: Vec<T>) -> Result<Self, TerrainError> {
        if width == 0 || height == 0 {
            return Err(TerrainError::EmptyGrid { width, height });
        }
        let expected = width.checked_mul(height).ok_or(TerrainError::GridTooLarge { width, height })?;
        if cells.len() != expected {
            return Err(TerrainError::CellCount { width, height, found: cells.len() });
        }
        Ok(Self { width, height, cells })
    }

    /// A grid with every cell set to `value`.
    pub fn filled(width: usize, height: usize, value: T) -> Result<Self, TerrainError>
    where
        T: Clone,
    {
        if width == 0 || height == 0 {
            return Err(TerrainError::EmptyGrid { width, height });
        }
        let n = width.checked_mul(height).ok_or(TerrainError::GridTooLarge { width, height })?;
        Ok(Self { width, height, cells: vec![value; n] })
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// `(width, height)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Number of cells, `width · height` (never zero).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Always `false`: a grid has at least one cell. Present for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Whether `cell` lies inside the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.x < self.width && cell.y < self.height
    }

    /// Row-major index of `cell`, or `None` outside the grid.
    pub fn index_of(&self, cell: Cell) -> Option<usize> {
        self.contains(cell).then(|| cell.y * self.width + cell.x)
    }

    /// The cell at a row-major index. The index must be `< len()`.
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new(index % self.width, index / self.width)
    }

    /// The value at `cell`, or `None` outside the grid.
    pub fn get(&self, cell: Cell) -> Option<&T> {
        self.index_of(cell).map(|i| &self.cells[i])
    }

    /// The value at `cell`, mutably, or `None` outside the grid.
    pub fn get_mut(&mut self, cell: Cell) -> Option<&mut T> {
        self.index_of(cell).map(|i| &mut self.cells[i])
    }

    /// All values, row-major.
    pub fn as_slice(&self) -> &[T] {
        &self.cells
    }

    /// All values, row-major, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.cells
    }

    /// The row-major values.
    pub fn into_vec(self) -> Vec<T> {
        self.cells
    }

    /// Row `y` as a slice. `y` must be `< height()`.
    pub fn row(&self, y: usize) -> &[T] {
        &self.cells[y * self.width..(y + 1) * self.width]
    }

    /// Every cell with its value, row-major.
    pub fn iter_cells(&self) -> impl Iterator<Item = (Cell, &T)> + '_ {
        self.cells.iter().enumerate().map(|(i, v)| (self.cell_at(i), v))
    }

    /// A grid of the same shape with `f` applied to every value.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> Grid<U> {
        Grid { width: self.width, height: self.height, cells: self.cells.iter().map(f).collect() }
    }

    /// The grid as a 2-D array view indexed `[y, x]` (numpy's `[row, column]`), without a copy.
    pub fn view(&self) -> ArrayView2<'_, T> {
        ArrayView2::from_shape((self.height, self.width), &self.cells)
            .unwrap_or_else(|_| unreachable!("a grid's cells are height × width by construction"))
    }

    /// The grid as a mutable 2-D array view indexed `[y, x]`, without a copy.
    pub fn view_mut(&mut self) -> ArrayViewMut2<'_, T> {
        ArrayViewMut2::from_shape((self.height, self.width), &mut self.cells)
            .unwrap_or_else(|_| unreachable!("a grid's cells are height × width by construction"))
    }

    /// The grid as an owned 2-D array of shape `(height, width)`, without a copy (the cells
    /// move).
    pub fn into_array(self) -> Array2<T> {
        Array2::from_shape_vec((self.height, self.width), self.cells)
            .unwrap_or_else(|_| unreachable!("a grid's cells are height × width by construction"))
    }

    /// A grid from a 2-D array indexed `[y, x]` (rows × columns, row 0 at the top): without a
    /// copy when the array is in standard (C) layout, copied into it otherwise (a transposed or
    /// Fortran-order array, a strided slice). Fails on an empty array.
    pub fn from_array(array: Array2<T>) -> Result<Self, TerrainError>
    where
        T: Clone,
    {
        let (height, width) = array.dim();
        let array = if array.is_standard_layout() { array } else { array.as_standard_layout().into_owned() };
        let (mut cells, offset) = array.into_raw_vec_and_offset();
        // A standard-layout array holds its elements contiguously from `offset` (a slice of a
        // bigger array keeps the whole buffer).
        let start = offset.unwrap_or(0);
        if start > 0 || cells.len() != width * height {
            cells.drain(..start);
            cells.truncate(width * height);
        }
        Self::from_vec(width, height, cells)
    }

    /// A grid copied from a 2-D array view indexed `[y, x]`, of any layout.
    pub fn from_array_view(view: ArrayView2<'_, T>) -> Result<Self, TerrainError>
    where
        T: Clone,
    {
        let (height, width) = view.dim();
        Self::from_vec(width, height, view.iter().cloned().collect())
    }

    /// Fails with [`TerrainError::SizeMismatch`] unless `other` has the same shape.
    pub fn check_same_shape<U>(&self, other: &Grid<U>, layer: &'static str) -> Result<(), TerrainError> {
        if self.shape() == other.shape() {
            Ok(())
        } else {
            Err(TerrainError::SizeMismatch { layer, expected: self.shape(), found: other.shape() })
        }
    }
}

impl<T> std::ops::Index<Cell> for Grid<T> {
    type Output = T;

    /// Panics outside the grid; use [`Grid::get`] for coordinates that come from users.
    fn index(&self, cell: Cell) -> &T {
        assert!(self.contains(cell), "cell {cell} outside a {}×{} grid", self.width, self.height);
        &self.cells[cell.y * self.width + cell.x]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_major_layout() {
        let g = Grid::from_vec(3, 2, vec![0, 1, 2, 10, 11, 12]).unwrap();
        assert_eq!(g[Cell::new(2, 0)], 2);
        assert_eq!(g[Cell::new(0, 1)], 10);
        assert_eq!(g.index_of(Cell::new(1, 1)), Some(4));
        assert_eq!(g.cell_at(5), Cell::new(2, 1));
        assert_eq!(g.row(1), &[10, 11, 12]);
        assert_eq!(g.get(Cell::new(3, 0)), None);
        assert_eq!(g.get(Cell::new(0, 2)), None);
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(matches!(Grid::from_vec(0, 2, Vec::<u8>::new()), Err(TerrainError::EmptyGrid { .. })));
        assert!(matches!(
            Grid::from_vec(2, 2, vec![1, 2, 3]),
            Err(TerrainError::CellCount { width: 2, height: 2, found: 3 })
        ));
    }

    #[test]
    fn adjacency() {
        let c = Cell::new(1, 1);
        assert!(c.is_8_adjacent(Cell::new(0, 0)));
        assert!(c.is_8_adjacent(Cell::new(2, 1)));
        assert!(!c.is_8_adjacent(c));
        assert!(!c.is_8_adjacent(Cell::new(3, 1)));
    }
}
