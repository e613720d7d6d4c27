//! Reading the inputs that several commands share (`--cell-size`, `--classes`/`--palette`,
//! `--elevation`), with errors that name the option.

use anyhow::Context as _;

/// Checks `--cell-size`.
pub fn check_cell_size(cell_size_m: f64) -> anyhow::Result<()> {
    terrawatt_terrain::check_cell_size(cell_size_m).context("--cell-size")?;
    Ok(())
}

/// Reads `--classes` (CSV grid, PNG mask through `--palette` if given, or a ROS `map_server`
/// YAML whose resolution must equal `--cell-size`).
pub fn read_classes(
    classes: &std::path::Path,
    palette: Option<&std::path::Path>,
    cell_size_m: f64,
) -> anyhow::Result<terrawatt_terrain::Grid<terrawatt_terrain::ClassId>> {
    if classes.extension().is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml")) {
        return Ok(ros_map(classes, "--classes", cell_size_m, None)?.classes);
    }
    let palette =
        palette.map(terrawatt_terrain::Palette::read).transpose().context("reading the palette (--palette)")?;
    terrawatt_terrain::read_class_map(classes, palette.as_ref()).context("reading the class map (--classes)")
}

/// Reads a ROS map given with `option`; its resolution must equal `--cell-size` and, if given,
/// its image must have `shape` (columns, rows).
pub fn ros_map(
    path: &std::path::Path,
    option: &str,
    cell_size_m: f64,
    shape: Option<(usize, usize)>,
) -> anyhow::Result<terrawatt_terrain::RosMap> {
    let ros = terrawatt_terrain::read_ros_map(path).with_context(|| format!("reading the ROS map ({option})"))?;
    if (ros.resolution_m - cell_size_m).abs() > 1e-9 * cell_size_m {
        anyhow::bail!(
            "{option} {}: the ROS map's resolution is {} m/pixel but --cell-size is {cell_size_m} m; pass --cell-size {}",
            path.display(),
            ros.resolution_m,
            ros.resolution_m
        );
    }
    if let Some((w, h)) = shape
        && ros.classes.shape() != (w, h)
    {
        let (rw, rh) = ros.classes.shape();
        anyhow::bail!("{option} {}: the ROS map is {rw}×{rh} pixels but the map is {w}×{h} cells", path.display());
    }
    Ok(ros)
}

/// Reads `--elevation` (CSV grid or GeoTIFF); a GeoTIFF's pixel size must equal the cell size.
/// Nodata pixels are NaN in the result's grid (see `terrawatt_terrain::Elevation`); the caller decides.
pub fn elevation(path: &std::path::Path, cell_size_m: f64) -> anyhow::Result<terrawatt_terrain::Elevation> {
    let e = terrawatt_terrain::read_elevation(path).context("reading the elevation grid (--elevation)")?;
    if let Some(size) = e.pixel_size_m {
        check_pixel_size(path, "--elevation", size, cell_size_m)?;
    }
    Ok(e)
}

/// Checks that a GeoTIFF's pixel size (given with `option`) is the cell size.
pub fn check_pixel_size(
    path: &std::path::Path,
    option: &str,
    (sx, sy): (f64, f64),
    cell_size_m: f64,
) -> anyhow::Result<()> {
    let off = |v: f64| (v - cell_size_m).abs() > 1e-6 * cell_size_m;
    if off(sx) || off(sy) {
        anyhow::bail!(
            "{option} {}: the GeoTIFF's pixels are {sx} × {sy} m but --cell-size is {cell_size_m} m; resample the DEM to the class map's grid or pass --cell-size {sx}",
            path.display()
        );
    }
    Ok(())
}

/// Reads `--geo-frame`: a GeoTIFF with a georeference, its pixel size the cell size and its
/// shape the energy grid's.
pub fn geo_frame(
    path: &std::path::Path,
    cell_size_m: f64,
    shape: (usize, usize),
    of: &str,
) -> anyhow::Result<terrawatt_terrain::GeoReference> {
    use anyhow::Context as _;
    let e = terrawatt_terrain::read_elevation_geotiff(path).context("reading --geo-frame")?;
    if e.grid.shape() != shape {
        let (w, h) = e.grid.shape();
        anyhow::bail!(
            "--geo-frame {}: the GeoTIFF is {w}×{h} pixels but {of} is {}×{} cells",
            path.display(),
            shape.0,
            shape.1
        );
    }
    let Some(g) = e.georef else {
        anyhow::bail!(
            "--geo-frame {}: the GeoTIFF has no georeference (ModelTiepointTag and ModelPixelScaleTag)",
            path.display()
        );
    };
    check_pixel_size(path, "--geo-frame", g.pixel_size(), cell_size_m)?;
    Ok(g)
}
