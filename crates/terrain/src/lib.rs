//! Terrain maps for terrawatt: the grid every layer is stored in, terrain classes, passability
//! and elevation, and the readers that bring them in from files.
//!
//! Main types: [`Grid`] (row-major, cell `(x, y)` = column, row, row 0 at the top),
//! [`Cell`], [`ClassId`], [`TerrainMap`] (class per cell, cell size, impassable classes,
//! optional elevation) and [`Palette`] (RGB colour → class). Readers: [`read_csv_grid`] with a
//! per-value parser (so each layer decides what it accepts; comma- or whitespace-separated, as
//! numpy writes them), [`read_class_csv`], [`read_elevation_csv`], [`read_elevation_geotiff`]
//! (pixel size, georeference, `GDAL_NODATA` pixels as NaN, geographic CRSs refused),
//! [`read_elevation`] (by extension), [`read_class_png`] (every PNG mode, indexed = class id),
//! [`read_ros_map`] (ROS `map_server` YAML + PGM in trinary, scale or raw mode, with the origin
//! and resolution) and [`read_class_map`] (by extension). Every reader refuses a map larger
//! than [`limits::max_cells`] before allocating it. Every failure is a [`TerrainError`] that
//! names the file, line and column or the layer at fault; the rules are in docs/formats.md.
//!
//! This crate knows nothing of energy, planning or Gaussian processes.
//!
//! A class map from an array indexed `[y, x]` (numpy's order, row 0 at the top), and the map over it:
//!
//! ```
//! use terrawatt_terrain::ndarray::array;
//! use terrawatt_terrain::{Cell, ClassId, Grid, Point, TerrainMap};
//!
//! let classes = Grid::from_array(array![[0u16, 0, 1], [2, 1, 1]].mapv(ClassId))?; // 2 rows × 3 columns
//! let map = TerrainMap::new(classes, 0.5)?.with_impassable([ClassId(2)]); // 0.5 m cells
//! assert_eq!(map.class_at(Cell::new(2, 0)), Some(ClassId(1))); // column 2, row 0
//! assert!(!map.is_passable(Cell::new(0, 1)));
//! assert_eq!(map.cell_centre_m(Cell::new(1, 1)), Point::new(0.75, 0.75));
//! # Ok::<(), terrawatt_terrain::TerrainError>(())
//! ```
//!
//! Reading a layer from a file, the format chosen by the extension (CSV here; `.npy`, `.npz`,
//! `.png`, `.yaml` alike):
//!
//! ```
//! # let dir = std::env::temp_dir().join(format!("terrawatt-doc-terrain-{}", std::process::id()));
//! # std::fs::create_dir_all(&dir)?;
//! let path = dir.join("classes.csv");
//! std::fs::write(&path, "0,0,1\n2,1,1\n")?;
//! let classes = terrawatt_terrain::read_class_map(&path, None)?;
//! assert_eq!(classes.view().dim(), (2, 3)); // (rows, columns)
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "io")]
mod csv_grid;
mod error;
mod frame;
#[cfg(feature = "io")]
mod geotiff;
mod grid;
#[cfg(feature = "io")]
mod grid_file;
pub mod limits;
mod map;
#[cfg(feature = "io")]
mod png;
#[cfg(feature = "io")]
pub mod ros_map;
mod values;

#[cfg(feature = "io")]
pub use csv_grid::{read_class_csv, read_csv_grid, read_csv_grid_from, read_elevation_csv};
pub use error::{TerrainError, ValueProblem, cut_for_message};
pub use frame::{MapFrame, Point};
#[cfg(feature = "io")]
pub use geotiff::{Elevation, GeoReference, read_elevation, read_elevation_geotiff};
pub use grid::{Cell, Grid};
#[cfg(feature = "io")]
pub use grid_file::{
    GridLayer, array_extension, read_grid, read_npy_grid, read_npz_grid, write_csv_grid, write_grid, write_npy,
    write_npz,
};
pub use map::{ClassId, MAX_CELL_SIZE_M, MIN_CELL_SIZE_M, TerrainMap, cell_centre_m, check_cell_size};
pub use nalgebra;
pub use ndarray;
#[cfg(feature = "io")]
pub use png::{Palette, PaletteEntry, decode_class_png, read_class_map, read_class_png};
#[cfg(feature = "io")]
pub use ros_map::{RosMap, RosMapMode, raw_map_files, read_ros_map};
pub use values::{
    CLASS_RULE, ELEVATION_RULE, Number, ValueRule, class_from_array, elevation_from_array, finite_from_array,
    number_from_array, parse_class, parse_finite, parse_number,
};
