//! Grid files by extension: numpy's `.npy` (one array) and `.npz` (a zip of named `.npy`
//! members, what `numpy.savez` and `numpy.savez_compressed` write), read into and written from
//! [`Grid`]s, and the one grid writer ([`write_grid`]: `.npy`, `.npz` or a CSV grid).
//!
//! An array is indexed `[row, column]` = `[y, x]`, row 0 at the top: the layout of every grid
//! here, so `numpy.save("c.npy", classes)` of a segmentation array is a class map as it stands.
//! C and Fortran order are both read; any byte order; float (`f4`, `f8`), integer (`i1`…`i8`,
//! `u1`…`u8`) and bool dtypes, each element checked by the layer's rule ([`crate::ValueRule`]: a class
//! map takes any integer dtype, or whole floats; an elevation finite floats or integers). The
//! header's shape is checked against [`crate::limits`] before anything is allocated. Writing is
//! C order, little-endian `f8` for numbers and `u2` for class ids: bit-exact round trips.

use std::io::{Read, Write};
use std::path::Path;

use ndarray::Array2;
use ndarray_npy::npy::header::Header;
use ndarray_npy::{NpzWriter, ReadNpyExt, WriteNpyExt};

use crate::{Cell, ClassId, Grid, Number, TerrainError, ValueProblem, ValueRule};

fn npy_error(path: &Path, message: impl std::fmt::Display) -> TerrainError {
    TerrainError::Npy { path: path.to_owned(), message: message.to_string() }
}

fn data_error(path: &Path, dtype: &str, e: &ndarray_npy::ReadNpyError) -> TerrainError {
    use ndarray_npy::ReadNpyError;
    let message = match e {
        ReadNpyError::MissingData => "holds fewer values than its header's shape says (a truncated file)".to_owned(),
        ReadNpyError::ExtraBytes(n) => format!("holds {n} bytes more than its header's shape says"),
        e => format!("({dtype}) cannot be read: {e}"),
    };
    npy_error(path, message)
}

/// The dtype of a header as numpy writes it (`<f8`, `|u1`, …), without quotes.
fn dtype_of(header: &Header) -> String {
    header.type_descriptor.to_string().trim_matches('\'').to_owned()
}

/// Reads one array through `open` (called twice: once for the header, whose shape is checked
/// before allocating, once for the data) into a grid, each element through `rule`.
fn read_array<T, R: Read>(
    path: &Path,
    mut open: impl FnMut() -> Result<R, TerrainError>,
    rule: fn(Number) -> Result<T, ValueProblem>,
) -> Result<Grid<T>, TerrainError> {
    let header = Header::from_reader(&mut open()?).map_err(|e| {
        npy_error(path, format!("is not a readable .npy array (its header is truncated or malformed: {e})"))
    })?;
    let [height, width] = header.shape[..] else {
        return Err(npy_error(
            path,
            format!(
                "holds a {}-D array of shape {:?}; a grid is a 2-D array indexed [row, column]",
                header.shape.len(),
                header.shape
            ),
        ));
    };
    if width == 0 || height == 0 {
        return Err(npy_error(path, format!("holds an empty {height}×{width} array (rows × columns)")));
    }
    crate::limits::check_cells(path, width as u64, height as u64)?;
    let dtype = dtype_of(&header);
    // The byte-order mark ('<', '>', '|', '=') does not change what a value is.
    let kind = dtype.trim_start_matches(['<', '>', '|', '=']);
    macro_rules! read_as {
        ($t:ty, $number:expr) => {{
            let array = Array2::<$t>::read_npy(open()?).map_err(|e| data_error(path, &dtype, &e))?;
            convert(path, &array, $number, rule)
        }};
    }
    match kind {
        "f8" => read_as!(f64, Number::Float),
        "f4" => read_as!(f32, |v: f32| Number::Float(f64::from(v))),
        "i8" => read_as!(i64, |v: i64| Number::Int(i128::from(v))),
        "i4" => read_as!(i32, |v: i32| Number::Int(i128::from(v))),
        "i2" => read_as!(i16, |v: i16| Number::Int(i128::from(v))),
        "i1" => read_as!(i8, |v: i8| Number::Int(i128::from(v))),
        "u8" => read_as!(u64, |v: u64| Number::Int(i128::from(v))),
        "u4" => read_as!(u32, |v: u32| Number::Int(i128::from(v))),
        "u2" => read_as!(u16, |v: u16| Number::Int(i128::from(v))),
        "u1" => read_as!(u8, |v: u8| Number::Int(i128::from(v))),
        "b1" => read_as!(bool, |v: bool| Number::Int(i128::from(v))),
        _ => Err(npy_error(
            path,
            format!(
                "has dtype {dtype}, which is not read: a grid holds floats (f4, f8), integers or bools; convert it first, e.g. numpy.save(path, a.astype(numpy.float64))"
            ),
        )),
    }
}

fn convert<E: Copy, T>(
    path: &Path,
    array: &Array2<E>,
    number: impl Fn(E) -> Number,
    rule: fn(Number) -> Result<T, ValueProblem>,
) -> Result<Grid<T>, TerrainError> {
    let (height, width) = array.dim();
    let mut cells = Vec::with_capacity(width * height);
    // `indexed_iter` walks the logical (row-major) order whatever the memory order.
    for ((y, x), &e) in array.indexed_iter() {
        let n = number(e);
        let value = rule(n).map_err(|problem| TerrainError::BadArrayValue {
            path: path.to_owned(),
            cell: Cell::new(x, y),
            value: n.to_string(),
            problem,
        })?;
        cells.push(value);
    }
    Grid::from_vec(width, height, cells)
}

/// Reads a grid from a `.npy` file, each element through `rule` (e.g. [`crate::CLASS_RULE`]'s
/// `array`).
pub fn read_npy_grid<T>(path: &Path, rule: fn(Number) -> Result<T, ValueProblem>) -> Result<Grid<T>, TerrainError> {
    let open = || {
        let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
        Ok(std::io::BufReader::new(file))
    };
    read_array(path, open, rule)
}

/// Reads the member `name` (with or without `.npy`) of a `.npz` file as a grid, each element
/// through `rule`. Stored and deflate-compressed members are read.
pub fn read_npz_grid<T>(
    path: &Path,
    name: &str,
    rule: fn(Number) -> Result<T, ValueProblem>,
) -> Result<Grid<T>, TerrainError> {
    let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    let mut archive = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| npy_error(path, format!("is not a readable .npz (zip) file: {e}")))?;
    let member = if name.ends_with(".npy") { name.to_owned() } else { format!("{name}.npy") };
    if archive.index_for_name(&member).is_none() {
        let mut names: Vec<String> =
            archive.file_names().filter_map(Result::ok).map(|n| n.trim_end_matches(".npy").to_owned()).collect();
        names.sort_unstable();
        return Err(npy_error(path, format!("has no array named {name:?} (it holds {names:?})")));
    }
    // A zip member is a stream that cannot be rewound: its header is read and checked against
    // the cell limit first, then the rest of it, and the array is decoded from memory.
    let member_error = |e: &dyn std::fmt::Display| npy_error(path, format!("member {member}: {e}"));
    let mut entry = archive.by_name(&member).map_err(|e| member_error(&e))?;
    // numpy's headers are at most 65 535 bytes after the 10-byte preamble (format 1.0).
    let mut bytes = Vec::new();
    (&mut entry).take(65_545).read_to_end(&mut bytes).map_err(|e| member_error(&e))?;
    let header = Header::from_reader(&mut &bytes[..])
        .map_err(|e| npy_error(path, format!("member {member} is not a readable .npy array ({e})")))?;
    if let [height, width] = header.shape[..] {
        crate::limits::check_cells(path, width as u64, height as u64)?;
    }
    entry.read_to_end(&mut bytes).map_err(|e| member_error(&e))?;
    read_array(path, || Ok(&bytes[..]), rule)
}

/// Reads a grid layer from a file chosen by its extension (case-insensitive): `.npy` one array,
/// `.npz` the layer's member ([`ValueRule::member`]), anything else a CSV grid.
pub fn read_grid<T>(path: &Path, rule: ValueRule<T>) -> Result<Grid<T>, TerrainError> {
    match array_extension(path) {
        Some("npy") => read_npy_grid(path, rule.array),
        Some(_) => read_npz_grid(path, rule.member, rule.array),
        None => crate::read_csv_grid(path, rule.text),
    }
}

/// One layer to write to a grid file.
#[derive(Debug, Clone, Copy)]
pub enum GridLayer<'a> {
    /// Numbers: little-endian `f8` in arrays, Rust's shortest round-trip form in CSV (`inf`,
    /// `NaN`).
    Number(&'a Grid<f64>),
    /// Class ids: little-endian `u2` in arrays, whole numbers in CSV.
    Class(&'a Grid<ClassId>),
}

impl GridLayer<'_> {
    fn write_npy(self, w: impl Write) -> Result<(), ndarray_npy::WriteNpyError> {
        match self {
            Self::Number(grid) => grid.view().write_npy(w),
            Self::Class(grid) => grid.map(|c| c.0).view().write_npy(w),
        }
    }

    fn width(self) -> usize {
        match self {
            Self::Number(grid) => grid.width(),
            Self::Class(grid) => grid.width(),
        }
    }
}

/// Writes a layer as a headerless CSV grid (row `y` on line `y`, comma-separated), the format
/// [`crate::read_csv_grid`] reads back to the same bits.
pub fn write_csv_grid(w: &mut dyn Write, layer: GridLayer<'_>) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut line = String::new();
    let width = layer.width();
    let push = |i: usize, line: &mut String, w: &mut dyn Write| -> std::io::Result<()> {
        if (i + 1).is_multiple_of(width) {
            line.push('\n');
            w.write_all(line.as_bytes())?;
            line.clear();
        } else {
            line.push(',');
        }
        Ok(())
    };
    match layer {
        GridLayer::Number(grid) => {
            for (i, v) in grid.as_slice().iter().enumerate() {
                let _ = write!(line, "{v:?}");
                push(i, &mut line, w)?;
            }
        }
        GridLayer::Class(grid) => {
            for (i, c) in grid.as_slice().iter().enumerate() {
                let _ = write!(line, "{}", c.0);
                push(i, &mut line, w)?;
            }
        }
    }
    Ok(())
}

/// Writes a layer in the format its output path names (case-insensitive): `.npy` one array,
/// `.npz` one member named `member`, anything else a CSV grid. The one grid writer of the
/// workspace.
pub fn write_grid(w: &mut dyn Write, path: &Path, layer: GridLayer<'_>, member: &str) -> std::io::Result<()> {
    match array_extension(path) {
        Some("npy") => write_npy(w, layer),
        Some(_) => write_npz(w, &[(member, layer)]),
        None => write_csv_grid(w, layer),
    }
}

/// Writes one layer as a `.npy` array of shape `(height, width)`.
pub fn write_npy(w: &mut dyn Write, layer: GridLayer<'_>) -> std::io::Result<()> {
    layer.write_npy(w).map_err(std::io::Error::other)
}

/// Writes named layers as an uncompressed `.npz` (what `numpy.savez` writes; `numpy.load`
/// reads it), members in the order given.
pub fn write_npz(w: &mut dyn Write, layers: &[(&str, GridLayer<'_>)]) -> std::io::Result<()> {
    let mut npz = NpzWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, layer) in layers {
        match layer {
            GridLayer::Number(grid) => npz.add_array(*name, &grid.view()),
            GridLayer::Class(grid) => npz.add_array(*name, &grid.map(|c| c.0).view()),
        }
        .map_err(std::io::Error::other)?;
    }
    let bytes = npz.finish().map_err(std::io::Error::other)?.into_inner();
    w.write_all(&bytes)
}

/// Whether `path` names an array file by its extension: `Some("npy")`, `Some("npz")`, or `None`.
pub fn array_extension(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?;
    ["npy", "npz"].into_iter().find(|e| ext.eq_ignore_ascii_case(e))
}
