//! The one error type of the crate.

use std::path::PathBuf;

/// What is wrong with one value of a grid file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValueProblem {
    /// Not a number at all.
    NotNumeric,
    /// `nan`: never a valid cost, class or elevation.
    NaN,
    /// `inf` or `-inf` where only finite values make sense (classes, elevations).
    Infinite,
    /// Below zero where only non-negative values make sense (classes, energy costs).
    Negative,
    /// A class id with a fractional part.
    NotInteger,
    /// A class id above [`crate::ClassId::MAX`].
    TooLarge,
    /// A finite number above the largest value the layer accepts (e.g. an energy above
    /// `1e12` J/m, where sums over a path would lose all precision or overflow).
    AboveMax(f64),
}

impl std::fmt::Display for ValueProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NotNumeric => "is not a number",
            Self::NaN => "is NaN",
            Self::Infinite => "is infinite (only finite values are accepted here)",
            Self::Negative => "is negative (only values >= 0 are accepted here)",
            Self::NotInteger => "is not an integer (class ids are whole numbers)",
            Self::TooLarge => "is too large for a class id (at most 65535)",
            Self::AboveMax(max) => return write!(f, "is above the largest accepted value {max:e}"),
        })
    }
}

/// Everything that can go wrong building or reading a terrain layer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TerrainError {
    /// A file could not be opened or read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A grid file holds no rows.
    #[error("{} is empty: a grid file needs at least one row of values", path.display())]
    EmptyFile {
        /// The file.
        path: PathBuf,
    },
    /// A CSV row has a different number of values than the first row.
    #[error(
        "{} line {line}: row has {found} values but the first row has {expected}; every row of a grid must have the same length",
        path.display()
    )]
    RaggedRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Number of values in the first row.
        expected: usize,
        /// Number of values in this row.
        found: usize,
    },
    /// One value of a grid file is not acceptable.
    #[error("{} line {line}, column {column}: value {} {problem}", path.display(), quote(value))]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// 1-based column (the value's position in its row).
        column: usize,
        /// The text of the value.
        value: String,
        /// What is wrong with it.
        problem: ValueProblem,
    },
    /// One element of an array file (`.npy`, `.npz`) is not acceptable.
    #[error("{} element [{}, {}] (cell ({}, {})): value {value} {problem}", path.display(), cell.y, cell.x, cell.x, cell.y)]
    BadArrayValue {
        /// The file.
        path: PathBuf,
        /// The cell (`x` = column, `y` = row: the element `[y, x]`).
        cell: crate::Cell,
        /// The element as read.
        value: String,
        /// What is wrong with it.
        problem: ValueProblem,
    },
    /// An array file (`.npy`, `.npz`) cannot be read as a grid.
    #[error("{} {message}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A CSV file is not valid CSV (e.g. invalid UTF-8).
    #[error("{} line {line}: malformed CSV: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 if unknown).
        line: u64,
        /// What the CSV parser said.
        message: String,
    },
    /// A PNG could not be decoded.
    #[error("{} is not a readable PNG: {message}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        message: String,
    },
    /// A TIFF could not be decoded or is not a one-band elevation image.
    #[error("{} is not a readable elevation GeoTIFF: {message}", path.display())]
    Tiff {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A ROS map_server YAML file (or its image) is malformed.
    #[error("{} is not a valid ROS map: {message}", path.display())]
    RosMap {
        /// The YAML file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An RGB PNG was given without a palette, or its colour type is not supported.
    #[error("{}: {message}", path.display())]
    PngColour {
        /// The file.
        path: PathBuf,
        /// What is wrong and what is accepted.
        message: String,
    },
    /// A pixel of an RGB class mask has a colour the palette does not list.
    #[error(
        "{}: pixel ({x}, {y}) has colour ({}, {}, {}) which the palette does not list ({count} pixels have unlisted colours)",
        path.display(), rgb[0], rgb[1], rgb[2]
    )]
    UnknownColour {
        /// The PNG.
        path: PathBuf,
        /// Column of the first such pixel.
        x: usize,
        /// Row of the first such pixel.
        y: usize,
        /// Its colour.
        rgb: [u8; 3],
        /// How many pixels have colours the palette does not list.
        count: usize,
    },
    /// A palette file is malformed.
    #[error("palette {} line {line}: {message}", path.display())]
    Palette {
        /// The palette file.
        path: PathBuf,
        /// 1-based line number (0 if the whole file is at fault).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A map frame's transform is not usable.
    #[error("the map frame's transform is not usable: {what}")]
    BadFrame {
        /// What is wrong with it.
        what: &'static str,
    },
    /// A palette lists one colour for two classes.
    #[error("colour ({}, {}, {}) is listed for class {first} and for class {second}", rgb[0], rgb[1], rgb[2])]
    PaletteConflict {
        /// The colour.
        rgb: [u8; 3],
        /// The class listed first.
        first: crate::ClassId,
        /// The other class.
        second: crate::ClassId,
    },
    /// A file declares or holds more cells than the readers accept ([`crate::limits`]).
    #[error(
        "{} is {width}×{height} = {} cells, more than the limit of {limit} cells; raise it with --max-cells (library: terrawatt_terrain::limits::set_max_cells) if the machine has the memory",
        path.display(), width.saturating_mul(*height)
    )]
    TooManyCells {
        /// The file.
        path: PathBuf,
        /// Columns (as declared or read so far).
        width: u64,
        /// Rows (as declared or read so far).
        height: u64,
        /// The limit in force.
        limit: u64,
    },
    /// Elevation pixels hold the file's nodata value (GDAL_NODATA) where a complete DEM is needed.
    #[error(
        "{} has {count} nodata pixels (value {nodata}), the first at pixel ({}, {}); heights are needed at every cell here: fill them (e.g. gdal_fillnodata.py) or crop the DEM and the class map to the covered area",
        path.display(), first.x, first.y
    )]
    Nodata {
        /// The DEM.
        path: PathBuf,
        /// How many pixels are nodata.
        count: usize,
        /// The first one (row-major).
        first: crate::Cell,
        /// The declared nodata value, as written in the file.
        nodata: String,
    },
    /// A grid was built with a zero dimension.
    #[error("a grid must have at least one row and one column, got {width}×{height}")]
    EmptyGrid {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// `width × height` overflows.
    #[error("a {width}×{height} grid is too large")]
    GridTooLarge {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The number of values does not match the dimensions.
    #[error("a {width}×{height} grid needs {} values, got {found}", width * height)]
    CellCount {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Values given.
        found: usize,
    },
    /// Two layers of a map have different shapes.
    #[error(
        "the {layer} layer is {}×{} (width×height) but the class map is {}×{}; every layer must cover the same cells",
        found.0, found.1, expected.0, expected.1
    )]
    SizeMismatch {
        /// Which layer is off (`"elevation"`, `"energy"`, …).
        layer: &'static str,
        /// `(width, height)` of the class map.
        expected: (usize, usize),
        /// `(width, height)` of the layer.
        found: (usize, usize),
    },
    /// The cell size is not a number of metres in [1e-6, 1e6] (`check_cell_size`).
    #[error("cell size must be a number of metres in [1e-6, 1e6], got {0}")]
    BadCellSize(f64),
    /// An elevation value is not finite (only from in-memory construction; files give `BadValue`).
    #[error("elevation at cell {cell} is {value}; elevations must be finite metres")]
    BadElevation {
        /// The cell.
        cell: crate::Cell,
        /// Its value.
        value: f64,
    },
}

/// A value from a file quoted for a message: at most 60 characters.
fn quote(value: &str) -> String {
    format!("{:?}", cut_for_message(value))
}

/// Text from a file cut for an error message: at most 60 characters, with the length of what
/// was cut.
pub fn cut_for_message(value: &str) -> String {
    let n = value.chars().count();
    if n <= 60 {
        value.to_owned()
    } else {
        let head: String = value.chars().take(60).collect();
        format!("{head}… ({n} characters)")
    }
}
