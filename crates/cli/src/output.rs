//! Output files: every command collects its outputs in one [`Outputs`] set (checked before the
//! work, written to temporaries, renamed into place together at the end; see
//! `experiments::output`). These helpers write CSV rows into such a set.

use std::path::Path;

use anyhow::Result;
pub use experiments::output::Outputs;

/// Writes rows as CSV under the header `columns` (the rows' fields, in order), which is written
/// even when there are no rows.
pub fn write_csv_with_header<R: serde::Serialize>(
    outputs: &mut Outputs,
    path: &Path,
    columns: &[&str],
    rows: impl IntoIterator<Item = R>,
) -> Result<()> {
    outputs.write(path, |w| {
        let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(w);
        csv.write_record(columns)?;
        for row in rows {
            csv.serialize(row)?;
        }
        csv.flush()?;
        Ok(())
    })
}

/// Writes a grid of numbers as a headerless CSV grid (row `y` on line `y`), the format every
/// grid reader takes; values in Rust's shortest round-trip form (`inf` as `inf`).
pub fn write_grid(outputs: &mut Outputs, path: &Path, grid: &terrain::Grid<f64>) -> Result<()> {
    outputs.write(path, |w| {
        let mut line = String::new();
        for row in grid.as_slice().chunks(grid.width()) {
            line.clear();
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                line.push_str(&format!("{v:?}"));
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })
}
