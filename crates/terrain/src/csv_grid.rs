//! Reading grids from headerless text files: comma-separated (what
//! `numpy.savetxt(path, a, delimiter=",")` writes) or whitespace-separated (`numpy.savetxt`'s
//! default delimiter, tabs, or aligned columns — what `numpy.loadtxt(path)` reads).
//!
//! Line `y` of the file holds row `y` of the grid. The delimiter is decided by the first line
//! of values: if it holds a comma, values are separated by commas (and may be padded with
//! spaces); otherwise by runs of spaces and tabs. Lines that start with `#` (numpy's
//! `header=`/`comments=`) and blank lines are skipped. Each value goes through a parser that
//! decides what is acceptable for the layer, so an error always names the file, the line, the
//! column and the offending text. A file that is not text (a `.npy`, `.npz`, PNG or TIFF given
//! where a CSV grid is read) is refused with a message naming the formats that are read.

use std::io::Read;
use std::path::Path;

use crate::{ClassId, Grid, TerrainError, ValueProblem, parse_class, parse_finite};

/// Reads a CSV grid from `path`, parsing every value with `parse`.
pub fn read_csv_grid<T>(path: &Path, parse: impl Fn(&str) -> Result<T, ValueProblem>) -> Result<Grid<T>, TerrainError> {
    let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    read_csv_grid_from(std::io::BufReader::new(file), path, parse)
}

/// Reads a CSV grid from any reader; `path` is used only in error messages.
pub fn read_csv_grid_from<T>(
    mut reader: impl Read,
    path: &Path,
    parse: impl Fn(&str) -> Result<T, ValueProblem>,
) -> Result<Grid<T>, TerrainError> {
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    if let Some(kind) = binary_kind(&bytes) {
        return Err(TerrainError::Csv {
            path: path.to_owned(),
            line: 0,
            message: format!(
                "this is {kind}, not a text grid; grid layers are read from CSV or whitespace-separated text \
                 (numpy.savetxt), class masks also from PNG (.png) and ROS maps (.yaml), elevation also from GeoTIFF (.tif)"
            ),
        });
    }
    let text = match std::str::from_utf8(&bytes) {
        Ok(t) => t,
        Err(e) => {
            let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
            return Err(TerrainError::Csv {
                path: path.to_owned(),
                line: line as u64,
                message: "not UTF-8 text; a grid file holds numbers as text (CSV or whitespace-separated)".into(),
            });
        }
    };
    let is_data = |l: &&str| !l.trim().is_empty() && !l.trim_start().starts_with('#');
    let comma = text.lines().find(is_data).is_some_and(|l| l.contains(','));
    let mut grid = GridBuilder { path, parse, width: None, height: 0, cells: Vec::new() };
    if comma {
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let mut record = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut record) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => {
                    let line = e.position().map_or(0, csv::Position::line);
                    return Err(TerrainError::Csv { path: path.to_owned(), line, message: e.to_string() });
                }
            }
            let line = record.position().map_or(0, csv::Position::line);
            grid.row(line, record.iter())?;
        }
    } else {
        for (i, l) in text.lines().enumerate() {
            let values = l.split('#').next().unwrap_or("");
            if values.trim().is_empty() {
                continue;
            }
            grid.row(i as u64 + 1, values.split_whitespace())?;
        }
    }
    let Some(width) = grid.width else {
        return Err(TerrainError::EmptyFile { path: path.to_owned() });
    };
    Grid::from_vec(width, grid.height, grid.cells)
}

/// Rows of a grid file as they are read: widths checked, values parsed, the cell limit
/// enforced as the grid grows.
struct GridBuilder<'a, T, P> {
    path: &'a Path,
    parse: P,
    width: Option<usize>,
    height: usize,
    cells: Vec<T>,
}

impl<T, P: Fn(&str) -> Result<T, ValueProblem>> GridBuilder<'_, T, P> {
    fn row<'t>(&mut self, line: u64, values: impl Iterator<Item = &'t str>) -> Result<(), TerrainError> {
        let start = self.cells.len();
        for (i, text) in values.enumerate() {
            let value = (self.parse)(text).map_err(|problem| TerrainError::BadValue {
                path: self.path.to_owned(),
                line,
                column: i + 1,
                value: text.to_owned(),
                problem,
            })?;
            self.cells.push(value);
        }
        let found = self.cells.len() - start;
        let expected = *self.width.get_or_insert(found);
        if found != expected {
            return Err(TerrainError::RaggedRow { path: self.path.to_owned(), line, expected, found });
        }
        self.height += 1;
        crate::limits::check_cells(self.path, expected as u64, self.height as u64)
    }
}

/// What a binary file given as a grid is, by its first bytes.
fn binary_kind(bytes: &[u8]) -> Option<&'static str> {
    const KINDS: [(&[u8], &str); 6] = [
        (b"\x93NUMPY", "a NumPy .npy file (give it the extension .npy and it is read as one)"),
        (b"PK\x03\x04", "a zip archive (a NumPy .npz? give it the extension .npz and it is read as one)"),
        (b"\x89PNG", "a PNG image (give it a .png extension)"),
        (b"II*\0", "a TIFF image (give it a .tif extension)"),
        (b"MM\0*", "a TIFF image (give it a .tif extension)"),
        (b"\x1f\x8b", "a gzip-compressed file (decompress it first)"),
    ];
    KINDS.iter().find(|(magic, _)| bytes.starts_with(magic)).map(|(_, kind)| *kind)
}

/// Reads a class grid from CSV (non-negative whole numbers).
pub fn read_class_csv(path: &Path) -> Result<Grid<ClassId>, TerrainError> {
    read_csv_grid(path, parse_class)
}

/// Reads an elevation grid in metres from CSV (finite numbers).
pub fn read_elevation_csv(path: &Path) -> Result<Grid<f64>, TerrainError> {
    read_csv_grid(path, parse_finite)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_number;

    fn read<T>(text: &str, parse: impl Fn(&str) -> Result<T, ValueProblem>) -> Result<Grid<T>, TerrainError> {
        read_csv_grid_from(text.as_bytes(), Path::new("t.csv"), parse)
    }

    #[test]
    fn reads_numpy_savetxt_output() {
        let g = read("1.000000000000000000e+00,2.5e+00\ninf,4\n", parse_number).unwrap();
        assert_eq!(g.shape(), (2, 2));
        assert_eq!(g.as_slice()[1].to_bits(), 2.5f64.to_bits());
        assert!(g[crate::Cell::new(0, 1)].is_infinite());
    }

    #[test]
    fn skips_comments_blank_lines_and_spaces() {
        let g = read("# header\n 1 , 2 \n\n3,4\n", parse_class).unwrap();
        assert_eq!(g.as_slice(), &[ClassId(1), ClassId(2), ClassId(3), ClassId(4)]);
    }

    fn check_class(text: &str, expected: Result<u16, ValueProblem>) {
        assert_eq!(parse_class(text).map(|c| c.0), expected, "{text:?}");
    }

    #[test]
    fn class_values() {
        check_class("0", Ok(0));
        check_class("7", Ok(7));
        check_class("3.000000000000000000e+00", Ok(3));
        check_class("-0.0", Ok(0));
        check_class("65535", Ok(65535));
        check_class("65536", Err(ValueProblem::TooLarge));
        check_class("-1", Err(ValueProblem::Negative));
        check_class("1.5", Err(ValueProblem::NotInteger));
        check_class("nan", Err(ValueProblem::NaN));
        check_class("inf", Err(ValueProblem::Infinite));
        check_class("grass", Err(ValueProblem::NotNumeric));
        check_class("", Err(ValueProblem::NotNumeric));
    }

    #[test]
    fn ragged_row_names_line() {
        let e = read("1,2,3\n4,5,6\n7,8\n", parse_number).unwrap_err();
        assert!(matches!(e, TerrainError::RaggedRow { line: 3, expected: 3, found: 2, .. }), "{e}");
        assert!(e.to_string().contains("t.csv line 3"), "{e}");
    }

    #[test]
    fn bad_value_names_line_column_and_text() {
        let e = read("1,2\n3,abc\n", parse_number).unwrap_err();
        assert!(
            matches!(&e, TerrainError::BadValue { line: 2, column: 2, value, problem: ValueProblem::NotNumeric, .. } if value == "abc"),
            "{e}"
        );
        let e = read("1,2\nnan,3\n", parse_finite).unwrap_err();
        assert!(matches!(e, TerrainError::BadValue { line: 2, column: 1, problem: ValueProblem::NaN, .. }), "{e}");
        let e = read("1,-2\n", parse_class).unwrap_err();
        assert!(matches!(e, TerrainError::BadValue { problem: ValueProblem::Negative, .. }), "{e}");
    }

    #[test]
    fn empty_files_are_rejected() {
        for text in ["", "\n\n", "# only a comment\n"] {
            let e = read(text, parse_number).unwrap_err();
            assert!(matches!(e, TerrainError::EmptyFile { .. }), "{text:?}: {e}");
        }
    }

    #[test]
    fn invalid_utf8_is_a_csv_error() {
        let e = read_csv_grid_from(&b"1,2\n\xff\xfe,3\n"[..], Path::new("t.csv"), parse_number).unwrap_err();
        assert!(matches!(e, TerrainError::Csv { line: 2, .. }), "{e}");
        assert!(e.to_string().contains("not UTF-8 text"), "{e}");
    }

    #[test]
    fn whitespace_separated_like_numpy_savetxt_default() {
        // np.savetxt(p, [[1, 2.5], [3, 4]]) and np.savetxt(p, a, fmt="%5d", delimiter="\t").
        let g = read(
            "1.000000000000000000e+00 2.500000000000000000e+00\n3.000000000000000000e+00 4.000000000000000000e+00\n",
            parse_number,
        )
        .unwrap();
        assert_eq!(g.shape(), (2, 2));
        assert_eq!(g.as_slice(), &[1.0, 2.5, 3.0, 4.0]);
        let g = read("# h\n    1\t    2\n\n    3\t    4  # note\n", parse_class).unwrap();
        assert_eq!(g.as_slice(), &[ClassId(1), ClassId(2), ClassId(3), ClassId(4)]);
        let e = read("1 2 3\n4 5\n", parse_number).unwrap_err();
        assert!(matches!(e, TerrainError::RaggedRow { line: 2, expected: 3, found: 2, .. }), "{e}");
        let e = read("1 2\n3 x\n", parse_number).unwrap_err();
        assert!(matches!(e, TerrainError::BadValue { line: 2, column: 2, .. }), "{e}");
    }

    #[test]
    fn binary_files_name_the_supported_formats() {
        for (bytes, needle) in [
            (&b"\x93NUMPY\x01\x00v\x00{'descr': '<f8'}"[..], ".npy"),
            (&b"PK\x03\x04rest"[..], "npz"),
            (&b"\x89PNG\r\n\x1a\n"[..], ".png"),
            (&b"II*\0\x08\0\0\0"[..], ".tif"),
        ] {
            let e = read_csv_grid_from(bytes, Path::new("t.csv"), parse_number).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("CSV"), "{e}");
        }
    }

    #[test]
    fn long_values_are_cut_in_messages() {
        let long = "x".repeat(25_000);
        let e = read(&format!("1 {long}\n"), parse_number).unwrap_err().to_string();
        assert!(e.len() < 400, "{} characters", e.len());
        assert!(e.contains("25000 characters"), "{e}");
    }

    #[test]
    fn the_cell_limit_stops_a_large_grid() {
        // One row over a low limit; the limit is process-wide, so restore it at once.
        let row = vec!["1"; 100].join(",");
        let text = format!("{row}\n").repeat(50);
        let before = crate::limits::max_cells();
        crate::limits::set_max_cells(1000);
        let r = read(&text, parse_number);
        crate::limits::set_max_cells(before);
        let e = r.unwrap_err();
        assert!(matches!(e, TerrainError::TooManyCells { limit: 1000, .. }), "{e}");
        assert!(e.to_string().contains("--max-cells"), "{e}");
    }

    #[test]
    fn missing_file_is_io_error_naming_path() {
        let e = read_class_csv(Path::new("/nonexistent/classes.csv")).unwrap_err();
        assert!(matches!(e, TerrainError::Io { .. }));
        assert!(e.to_string().contains("/nonexistent/classes.csv"));
    }
}
