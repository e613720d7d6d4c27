//! Energy measurements: one unit-distance energy per measured cell (interfaces.md, the
//! measurements CSV: header `x,y,energy`, one row per measurement, a cell may repeat).

#[cfg(feature = "io")]
use std::path::Path;

use terrawatt_terrain::Cell;

#[cfg(feature = "io")]
use crate::EnergyError;

/// One measurement: the unit-distance energy in J/m measured while driving across `cell`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The cell.
    pub cell: Cell,
    /// Measured energy per metre, J/m (finite; may be below the true cost because of noise).
    pub energy_j_per_m: f64,
}

#[cfg(feature = "io")]
/// Parses a cell coordinate: a whole number `>= 0` (`3` or `3.0`).
fn parse_coordinate(text: &str) -> Option<usize> {
    if let Ok(v) = text.parse::<usize>() {
        return Some(v);
    }
    let v: f64 = text.parse().ok()?;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "checked whole and in range")]
    (v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 9.0e15).then_some(v as usize)
}

#[cfg(feature = "io")]
/// Opens a CSV file with a header and finds the `required` columns (any order, other columns
/// ignored). `bad(line, message)` builds the caller's error; a missing column names all of them.
pub(crate) fn open_headed_csv<const N: usize>(
    path: &Path,
    required: [&str; N],
    bad: impl Fn(u64, String) -> EnergyError,
) -> Result<(csv::Reader<std::fs::File>, [usize; N]), EnergyError> {
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path).map_err(|e| {
        let message = e.to_string();
        match e.into_kind() {
            csv::ErrorKind::Io(source) => {
                EnergyError::Terrain(terrawatt_terrain::TerrainError::Io { path: path.to_owned(), source })
            }
            _ => bad(0, message),
        }
    })?;
    let headers = rdr.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let mut cols = [0usize; N];
    for (col, name) in cols.iter_mut().zip(required) {
        *col = headers.iter().position(|h| h == name).ok_or_else(|| {
            bad(
                1,
                format!(
                    "the header must name the columns {}; `{name}` is missing (found {:?})",
                    required.join(","),
                    headers.iter().collect::<Vec<_>>()
                ),
            )
        })?;
    }
    Ok((rdr, cols))
}

#[cfg(feature = "io")]
/// Reads a measurements CSV (header naming `x`, `y`, `energy`; other columns ignored) for a
/// `width × height` map. Rejects a missing column, coordinates that are not whole numbers or lie
/// outside the map, and non-finite energies, naming the line.
pub fn read_measurements_csv(path: &Path, width: usize, height: usize) -> Result<Vec<Measurement>, EnergyError> {
    let bad = |line: u64, message: String| EnergyError::BadMeasurement { path: path.to_owned(), line, message };
    let (mut rdr, [cx, cy, ce]) = open_headed_csv(path, ["x", "y", "energy"], bad)?;
    let mut out = Vec::new();
    for record in rdr.records() {
        let record = record.map_err(|e| bad(e.position().map_or(0, csv::Position::line), e.to_string()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let field = |i: usize| record.get(i).unwrap_or("");
        let coordinate = |i: usize, name: &str, limit: usize| {
            let text = field(i);
            let v = parse_coordinate(text).ok_or_else(|| {
                bad(
                    line,
                    format!(
                        "{name} = {text:?} is not a whole number >= 0 (a cell {})",
                        if name == "x" { "column" } else { "row" }
                    ),
                )
            })?;
            if v >= limit {
                return Err(bad(line, format!("{name} = {v} is outside the map ({name} must be < {limit})")));
            }
            Ok(v)
        };
        let x = coordinate(cx, "x", width)?;
        let y = coordinate(cy, "y", height)?;
        let text = field(ce);
        let energy: f64 = text.parse().map_err(|_| {
            bad(line, format!("energy = {:?} is not a number (J/m)", terrawatt_terrain::cut_for_message(text)))
        })?;
        if !(energy.is_finite() && energy.abs() <= crate::MAX_ENERGY_J_PER_M) {
            return Err(bad(
                line,
                format!(
                    "energy = {} is out of range: a measurement is a finite J/m of magnitude at most 1e12",
                    terrawatt_terrain::cut_for_message(text)
                ),
            ));
        }
        out.push(Measurement { cell: Cell::new(x, y), energy_j_per_m: energy });
    }
    Ok(out)
}

#[cfg(test)]
#[cfg(feature = "io")]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Vec<Measurement>, EnergyError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(&p, text).unwrap();
        read_measurements_csv(&p, 4, 3)
    }

    #[test]
    fn reads_rows_in_any_column_order() {
        let m = read("energy,y,x,note\n42.5,2,3,a\n40,0,0,b\n40.5,0,0,\n").unwrap();
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].cell, Cell::new(3, 2));
        assert!((m[0].energy_j_per_m - 42.5).abs() < 1e-12);
        assert!(read("x,y,energy\n").unwrap().is_empty());
    }

    fn check_rejected(text: &str, needle: &str) {
        let e = read(text).unwrap_err().to_string();
        assert!(e.contains(needle), "{text:?}: {e}");
    }

    #[test]
    fn rejects_bad_rows_naming_the_line() {
        check_rejected("x,y\n1,2\n", "`energy` is missing");
        check_rejected("x,y,energy\n1,1,40\n4,0,40\n", "line 3: x = 4 is outside the map");
        check_rejected("x,y,energy\n1,3,40\n", "y = 3 is outside");
        check_rejected("x,y,energy\n-1,0,40\n", "not a whole number");
        check_rejected("x,y,energy\n1.5,0,40\n", "not a whole number");
        check_rejected("x,y,energy\n1,0,nan\n", "line 2: energy = nan is out of range");
        check_rejected("x,y,energy\n1,0,1e308\n", "line 2: energy = 1e308 is out of range");
        check_rejected("x,y,energy\n1,0,inf\n", "finite J/m");
        check_rejected("x,y,energy\n1,0,abc\n", "not a number");
        check_rejected("x,y,energy\n1,0\n", "line 2");
    }
}
