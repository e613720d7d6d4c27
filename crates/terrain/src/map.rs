//! Terrain classes and the map that holds them.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::{Cell, Grid, Point, TerrainError};

/// A terrain class id (grass, dirt, corn, …), as segmented from an aerial image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ClassId(pub u16);

impl ClassId {
    /// The largest class id a map may hold.
    pub const MAX: ClassId = ClassId(u16::MAX);
}

impl std::fmt::Display for ClassId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// The smallest cell side accepted, m (1 µm).
pub const MIN_CELL_SIZE_M: f64 = 1e-6;
/// The largest cell side accepted, m (1000 km).
pub const MAX_CELL_SIZE_M: f64 = 1e6;

/// Checks a cell side in metres: finite and in [[`MIN_CELL_SIZE_M`], [`MAX_CELL_SIZE_M`]]. The
/// one rule every constructor, reader and front end applies to a cell size.
///
/// ```
/// assert!(terrawatt_terrain::check_cell_size(0.5).is_ok());
/// assert!(terrawatt_terrain::check_cell_size(0.0).is_err());
/// assert!(terrawatt_terrain::check_cell_size(f64::NAN).is_err());
/// ```
pub fn check_cell_size(cell_size_m: f64) -> Result<f64, TerrainError> {
    if cell_size_m.is_finite() && (MIN_CELL_SIZE_M..=MAX_CELL_SIZE_M).contains(&cell_size_m) {
        Ok(cell_size_m)
    } else {
        Err(TerrainError::BadCellSize(cell_size_m))
    }
}

/// A segmented map: a class per cell, the cell size, which classes cannot be driven on and,
/// optionally, an elevation per cell.
///
/// Every layer has the shape of the class grid; this is checked when a layer is added.
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainMap {
    classes: Grid<ClassId>,
    cell_size_m: f64,
    impassable: BTreeSet<ClassId>,
    elevation_m: Option<Grid<f64>>,
}

impl TerrainMap {
    /// A map with every class passable and no elevation. `cell_size_m` must be in
    /// `[1e-6, 1e6]` m.
    pub fn new(classes: Grid<ClassId>, cell_size_m: f64) -> Result<Self, TerrainError> {
        let cell_size_m = check_cell_size(cell_size_m)?;
        Ok(Self { classes, cell_size_m, impassable: BTreeSet::new(), elevation_m: None })
    }

    /// Marks classes as impassable (e.g. corn rows).
    #[must_use]
    pub fn with_impassable(mut self, classes: impl IntoIterator<Item = ClassId>) -> Self {
        self.impassable.extend(classes);
        self
    }

    /// Adds an elevation layer in metres; it must have the class grid's shape and finite values.
    pub fn with_elevation(mut self, elevation_m: Grid<f64>) -> Result<Self, TerrainError> {
        self.classes.check_same_shape(&elevation_m, "elevation")?;
        if let Some((cell, &value)) = elevation_m.iter_cells().find(|(_, v)| !v.is_finite()) {
            return Err(TerrainError::BadElevation { cell, value });
        }
        self.elevation_m = Some(elevation_m);
        Ok(self)
    }

    /// The class grid.
    pub fn classes(&self) -> &Grid<ClassId> {
        &self.classes
    }

    /// Side of a cell in metres.
    pub fn cell_size_m(&self) -> f64 {
        self.cell_size_m
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.classes.width()
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.classes.height()
    }

    /// The classes marked impassable.
    pub fn impassable_classes(&self) -> &BTreeSet<ClassId> {
        &self.impassable
    }

    /// The elevation layer, if any.
    pub fn elevation_m(&self) -> Option<&Grid<f64>> {
        self.elevation_m.as_ref()
    }

    /// The class of `cell`, or `None` outside the map.
    pub fn class_at(&self, cell: Cell) -> Option<ClassId> {
        self.classes.get(cell).copied()
    }

    /// Whether `cell` is inside the map and its class is passable.
    pub fn is_passable(&self, cell: Cell) -> bool {
        self.class_at(cell).is_some_and(|c| !self.impassable.contains(&c))
    }

    /// The centre of `cell` in the map frame, metres: `((x + ½)·s, (y + ½)·s)`.
    pub fn cell_centre_m(&self, cell: Cell) -> Point {
        cell_centre_m(cell, self.cell_size_m)
    }

    /// The cell containing the map-frame point `p` (metres), or `None` outside the map.
    /// Cell `(x, y)` covers `[x·s, (x+1)·s) × [y·s, (y+1)·s)`.
    pub fn cell_containing_m(&self, p: Point) -> Option<Cell> {
        let (x_m, y_m) = (p.x, p.y);
        let s = self.cell_size_m;
        if !(x_m.is_finite() && y_m.is_finite()) || x_m < 0.0 || y_m < 0.0 {
            return None;
        }
        let (fx, fy) = ((x_m / s).floor(), (y_m / s).floor());
        #[allow(clippy::cast_precision_loss, reason = "grid dimensions are far below 2^52")]
        let inside = fx < self.width() as f64 && fy < self.height() as f64;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "range checked above")]
        inside.then(|| Cell::new(fx as usize, fy as usize))
    }

    /// Every class that occurs in the map, ascending.
    pub fn classes_present(&self) -> BTreeSet<ClassId> {
        self.classes.as_slice().iter().copied().collect()
    }
}

/// The centre of `cell` in the map frame for cell size `cell_size_m`.
pub fn cell_centre_m(cell: Cell, cell_size_m: f64) -> Point {
    #[allow(clippy::cast_precision_loss, reason = "grid dimensions are far below 2^52")]
    Point::new((cell.x as f64 + 0.5) * cell_size_m, (cell.y as f64 + 0.5) * cell_size_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> TerrainMap {
        let classes = Grid::from_vec(3, 2, [0, 1, 2, 2, 1, 0].map(ClassId).to_vec()).unwrap();
        TerrainMap::new(classes, 0.5).unwrap().with_impassable([ClassId(2)])
    }

    #[test]
    fn passability_follows_classes() {
        let m = map();
        assert!(m.is_passable(Cell::new(0, 0)));
        assert!(!m.is_passable(Cell::new(2, 0)));
        assert!(!m.is_passable(Cell::new(0, 1)));
        assert!(!m.is_passable(Cell::new(3, 0)), "outside the map is not passable");
        assert_eq!(m.classes_present().len(), 3);
    }

    #[test]
    fn map_frame() {
        let m = map();
        assert_eq!(m.cell_centre_m(Cell::new(2, 1)), Point::new(1.25, 0.75));
        assert_eq!(m.cell_containing_m(Point::new(1.25, 0.75)), Some(Cell::new(2, 1)));
        assert_eq!(m.cell_containing_m(Point::new(0.5, 0.0)), Some(Cell::new(1, 0)), "lower edges belong to the cell");
        assert_eq!(m.cell_containing_m(Point::new(1.5, 0.2)), None, "right edge of the map is outside");
        assert_eq!(m.cell_containing_m(Point::new(-0.01, 0.2)), None);
        assert_eq!(m.cell_containing_m(Point::new(f64::NAN, 0.2)), None);
    }

    #[test]
    fn bad_cell_size_and_layers_are_rejected() {
        let classes = Grid::filled(2, 2, ClassId(0)).unwrap();
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(TerrainMap::new(classes.clone(), s), Err(TerrainError::BadCellSize(_))));
        }
        let m = TerrainMap::new(classes, 1.0).unwrap();
        let e = m.clone().with_elevation(Grid::filled(3, 2, 0.0).unwrap()).unwrap_err();
        assert!(matches!(e, TerrainError::SizeMismatch { layer: "elevation", expected: (2, 2), found: (3, 2) }));
        let mut h = Grid::filled(2, 2, 0.0).unwrap();
        h.as_mut_slice()[3] = f64::NAN;
        let e = m.with_elevation(h).unwrap_err();
        assert!(matches!(e, TerrainError::BadElevation { cell: Cell { x: 1, y: 1 }, .. }));
    }
}
