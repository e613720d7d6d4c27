//! Output files: every command collects its outputs in one [`Outputs`] set (checked before the
//! work, written to temporaries, renamed into place together at the end; see
//! `terrawatt_experiments::output`). These helpers write CSV rows into such a set.

use std::path::Path;

use anyhow::Result;
pub use terrawatt_outputs::Outputs;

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

/// Writes a grid layer in the format `path` names (`.npy`, `.npz` with the one member `member`,
/// or a headerless CSV grid: `terrawatt_terrain::write_grid`, bit-exact round trips).
pub fn write_grid(
    outputs: &mut Outputs,
    path: &Path,
    layer: terrawatt_terrain::GridLayer<'_>,
    member: &str,
) -> Result<()> {
    outputs.write(path, |w| Ok(terrawatt_terrain::write_grid(w, path, layer, member)?))
}
