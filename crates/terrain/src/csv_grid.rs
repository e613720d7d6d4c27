//! Reading grids from headerless CSV files (what `numpy.savetxt(path, a, delimiter=",")` writes).
//!
//! Line `y` of the file holds row `y` of the grid. Values may be padded with spaces; lines that
//! start with `#` (numpy's `header=`/`comments=`) and blank lines are skipped. Each value goes
//! through a parser that decides what is acceptable for the layer, so an error always names the
//! file, the line, the column and the offending text.

use std::io::Read;
use std::path::Path;

use crate::{ClassId, Grid, TerrainError, ValueProblem};

/// Reads a CSV grid from `path`, parsing every value with `parse`.
pub fn read_csv_grid<T>(path: &Path, parse: impl Fn(&str) -> Result<T, ValueProblem>) -> Result<Grid<T>, TerrainError> {
    let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    read_csv_grid_from(std::io::BufReader::new(file), path, parse)
}

/// Reads a CSV grid from any reader; `path` is used only in error messages.
pub fn read_csv_grid_from<T>(
    reader: impl Read,
    path: &Path,
    parse: impl Fn(&str) -> Result<T, ValueProblem>,
) -> Result<Grid<T>, TerrainError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(reader);
    let mut width = None;
    let mut height = 0usize;
    let mut cells = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map_or(0, csv::Position::line);
                if let csv::ErrorKind::Io(_) = e.kind() {
                    let csv::ErrorKind::Io(source) = e.into_kind() else { unreachable!() };
                    return Err(TerrainError::Io { path: path.to_owned(), source });
                }
                return Err(TerrainError::Csv { path: path.to_owned(), line, message: e.to_string() });
            }
        }
        let line = record.position().map_or(0, csv::Position::line);
        let expected = *width.get_or_insert(record.len());
        if record.len() != expected {
            return Err(TerrainError::RaggedRow { path: path.to_owned(), line, expected, found: record.len() });
        }
        for (i, text) in record.iter().enumerate() {
            let value = parse(text).map_err(|problem| TerrainError::BadValue {
                path: path.to_owned(),
                line,
                column: i + 1,
                value: text.to_owned(),
                problem,
            })?;
            cells.push(value);
        }
        height += 1;
    }
    let Some(width) = width else {
        return Err(TerrainError::EmptyFile { path: path.to_owned() });
    };
    Grid::from_vec(width, height, cells)
}

/// Parses any number, `inf`/`-inf`/`nan` included (the caller decides what it accepts).
pub fn parse_number(text: &str) -> Result<f64, ValueProblem> {
    text.parse::<f64>().map_err(|_| ValueProblem::NotNumeric)
}

/// Parses a finite number (elevations in metres).
pub fn parse_finite(text: &str) -> Result<f64, ValueProblem> {
    let v = parse_number(text)?;
    if v.is_nan() {
        Err(ValueProblem::NaN)
    } else if v.is_infinite() {
        Err(ValueProblem::Infinite)
    } else {
        Ok(v)
    }
}

/// Parses a class id: a non-negative whole number. `3`, `3.0` and numpy's default
/// `3.000000000000000000e+00` are all class 3.
pub fn parse_class(text: &str) -> Result<ClassId, ValueProblem> {
    if let Ok(id) = text.parse::<u16>() {
        return Ok(ClassId(id));
    }
    let v = parse_number(text)?;
    if v.is_nan() {
        Err(ValueProblem::NaN)
    } else if v.is_infinite() {
        Err(ValueProblem::Infinite)
    } else if v < 0.0 {
        Err(ValueProblem::Negative)
    } else if v.fract() != 0.0 {
        Err(ValueProblem::NotInteger)
    } else if v > f64::from(ClassId::MAX.0) {
        Err(ValueProblem::TooLarge)
    } else {
        // In 0..=65535 and whole, so the conversion is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "range checked above")]
        Ok(ClassId(v as u16))
    }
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
        assert!(matches!(e, TerrainError::Csv { .. } | TerrainError::BadValue { .. }), "{e}");
    }

    #[test]
    fn missing_file_is_io_error_naming_path() {
        let e = read_class_csv(Path::new("/nonexistent/classes.csv")).unwrap_err();
        assert!(matches!(e, TerrainError::Io { .. }));
        assert!(e.to_string().contains("/nonexistent/classes.csv"));
    }
}
