//! Elevation grids from GeoTIFF (the `tiff` crate): a single-band image of any integer or float
//! sample type, pixel `(x, y)` = cell `(x, y)`, values in metres, with the pixel size read from
//! the GeoTIFF `ModelPixelScaleTag` (33550) — or a `ModelTransformationTag` (34264), north-up
//! or rotated — when present, and the georeference (where the image lies in its coordinate
//! reference system, [`GeoReference`], whose [`GeoReference::frame`] is the map frame's
//! `world_from_map`) from `ModelTiepointTag` (33922) or the transformation and the
//! `GeoKeyDirectoryTag` (34735: model type, raster type, EPSG code of the CRS, linear units)
//! when present.
//!
//! Rules, so that no DEM is read wrong without a word (docs/formats.md):
//! - **nodata**: the pixels equal to the `GDAL_NODATA` value (tag 42113, e.g. `-9999`, SRTM's
//!   `-32768`, or `nan`) are nodata: they are NaN in [`Elevation::grid`] and counted in
//!   [`Elevation::nodata_cells`]. [`Elevation::complete`] refuses a DEM with nodata where
//!   heights are needed everywhere (`measure`, scenario and field files); `plan` makes those
//!   cells impassable and says so. NaN or infinite pixels that are not the declared nodata value
//!   are refused.
//! - **units**: a geographic CRS (`GTModelTypeGeoKey` = 2, or a `GeographicTypeGeoKey` without
//!   a projected CRS: degrees, as SRTM and Copernicus ship) and projected CRSs in feet are
//!   refused with the fix (reproject to a metric projected CRS with `gdalwarp`).
//! - **geometry**: a pixel scale that is not positive and finite, a sheared or singular
//!   `ModelTransformationTag` (a rotated one is read: its pixel size is the length of its
//!   sides), and several full-resolution images (pages) are refused;
//!   reduced-resolution overviews and masks after the first image (COGs) are ignored.
//! - **compression**: none, LZW, Deflate, PackBits, ZSTD and JPEG are read (with the horizontal
//!   and floating-point predictors); anything else (LERC, LZMA, WebP, JPEG-XL) is refused by
//!   name with a `gdal_translate` command that converts it.

use std::path::Path;

use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

use crate::{Grid, TerrainError, ValueProblem};

/// An elevation grid and, if the file says, its pixel size `(x, y)` in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Elevation {
    /// Elevation per cell, metres: finite, or NaN at the [`Elevation::nodata_cells`] nodata
    /// pixels.
    pub grid: Grid<f64>,
    /// The declared nodata value (`GDAL_NODATA`) as written in the file, if any.
    pub nodata: Option<String>,
    /// How many pixels are nodata (NaN in `grid`).
    pub nodata_cells: usize,
    /// The file it came from.
    pub path: std::path::PathBuf,
    /// Pixel size from the GeoTIFF's `ModelPixelScaleTag`, metres, if present.
    pub pixel_size_m: Option<(f64, f64)>,
    /// Where the image lies in its CRS, if the file has a tiepoint and a pixel scale.
    pub georef: Option<GeoReference>,
}

/// A GeoTIFF's placement in its CRS: where each pixel lies (north-up, or rotated by a
/// ModelTransformationTag), and the CRS's EPSG code if the GeoKeys give one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoReference {
    /// `[a, b, d, e, f, h]`: the point `(i, j)` of the raster (column, row; `(0, 0)` the top-left
    /// corner of the top-left pixel) lies at CRS `(a·i + b·j + d, e·i + f·j + h)`. North-up:
    /// `b = e = 0`, `a` the pixel width, `−f` its height, `(d, h)` the top-left corner.
    pub pixel_to_crs: [f64; 6],
    /// `ProjectedCSTypeGeoKey` (3072) or, failing that, `GeographicTypeGeoKey` (2048).
    pub epsg: Option<u16>,
}

impl GeoReference {
    /// A north-up raster with its top-left corner at `top_left` and pixels `pixel_size` CRS
    /// units wide and high.
    pub fn north_up(top_left: (f64, f64), pixel_size: (f64, f64), epsg: Option<u16>) -> Self {
        Self { pixel_to_crs: [pixel_size.0, 0.0, top_left.0, 0.0, -pixel_size.1, top_left.1], epsg }
    }

    /// CRS coordinates of the top-left corner of the top-left pixel.
    pub fn top_left(&self) -> (f64, f64) {
        (self.pixel_to_crs[2], self.pixel_to_crs[5])
    }

    /// The length of a pixel's sides in CRS units, along its columns and its rows.
    pub fn pixel_size(&self) -> (f64, f64) {
        let [a, b, _, e, f, _] = self.pixel_to_crs;
        (a.hypot(e), b.hypot(f))
    }

    /// The map frame of a grid of `cell_size_m` cells laid on this raster, one cell per pixel:
    /// `world_from_map` takes map-frame metres to CRS coordinates (and its inverse back).
    pub fn frame(&self, cell_size_m: f64) -> Result<crate::MapFrame, TerrainError> {
        crate::MapFrame::raster(self.pixel_to_crs, cell_size_m)
    }
}

impl Elevation {
    /// The grid, if every pixel has a height; else [`TerrainError::Nodata`].
    pub fn complete(self) -> Result<Grid<f64>, TerrainError> {
        if self.nodata_cells == 0 {
            return Ok(self.grid);
        }
        let first = self.grid.iter_cells().find(|(_, v)| v.is_nan()).map_or(crate::Cell::new(0, 0), |(c, _)| c);
        Err(TerrainError::Nodata {
            path: self.path,
            count: self.nodata_cells,
            first,
            nodata: self.nodata.unwrap_or_default(),
        })
    }
}

/// The GeoKeys of a GeoTIFF: a header of 4 shorts, then `(key, location, count, value)` per key.
struct GeoKeys(Vec<u16>);

impl GeoKeys {
    /// A key stored inline (location 0).
    fn get(&self, id: u16) -> Option<u16> {
        self.0.get(4..).unwrap_or(&[]).chunks_exact(4).find(|k| k[0] == id && k[1] == 0).map(|k| k[3])
    }
}

/// The georeference of a decoded GeoTIFF, from its transformation (or tiepoint and pixel
/// scale) and GeoKeys.
fn georeference(
    tie: Option<Vec<f64>>,
    transform: Option<[f64; 6]>,
    pixel_size: Option<(f64, f64)>,
    keys: &GeoKeys,
) -> Option<GeoReference> {
    // Raster space: 1 PixelIsArea (the default: raster coordinates are pixels' corners), 2
    // PixelIsPoint (their centres, so the corner of pixel (0, 0) is at raster (−½, −½)).
    let half = if keys.get(1025) == Some(2) { 0.5 } else { 0.0 };
    let epsg = keys.get(3072).or_else(|| keys.get(2048)).filter(|&c| c != 0 && c != 32767);
    let pixel_to_crs = match (transform, tie) {
        (Some([a, b, d, e, f, h]), _) => [a, b, d - half * (a + b), e, f, h - half * (e + f)],
        (None, Some(tie)) => {
            let (sx, sy) = pixel_size?;
            let [i, j, _, x, y, ..] = tie[..] else { return None };
            if ![i, j, x, y].iter().all(|v| v.is_finite()) {
                return None;
            }
            [sx, 0.0, x - (i + half) * sx, 0.0, -sy, y + (j + half) * sy]
        }
        (None, None) => return None,
    };
    Some(GeoReference { pixel_to_crs, epsg })
}

/// Compression codes the reader decodes, and names for the ones it does not.
fn check_compression(code: u16) -> Result<(), String> {
    let name = match code {
        1 | 5 | 6 | 7 | 8 | 32773 | 32946 | 50000 => return Ok(()),
        2 => "CCITT Huffman",
        3 | 4 => "CCITT fax",
        34887 => "LERC",
        34925 => "LZMA",
        50001 => "WebP",
        50002 | 52546 => "JPEG-XL",
        _ => "unknown",
    };
    Err(format!(
        "compression {name} (code {code}) is not supported; supported are none, LZW, Deflate, PackBits, ZSTD and JPEG: convert with `gdal_translate -co COMPRESS=DEFLATE in.tif out.tif`"
    ))
}

/// Whether a sample equals the nodata value (compared in the sample type's precision).
fn is_nodata(v: f64, nodata: Option<f64>, single: bool) -> bool {
    match nodata {
        None => false,
        Some(n) if n.is_nan() => v.is_nan(),
        #[allow(clippy::cast_possible_truncation, reason = "comparing in the file's f32 precision")]
        Some(n) if single => (v as f32).to_bits() == (n as f32).to_bits(),
        #[allow(clippy::float_cmp, reason = "nodata is an exact sample value")]
        Some(n) => v == n,
    }
}

/// Reads an elevation GeoTIFF (see the module docs for the rules).
pub fn read_elevation_geotiff(path: &Path) -> Result<Elevation, TerrainError> {
    let bad = |message: String| TerrainError::Tiff { path: path.to_owned(), message };
    let tiff_error = |e: tiff::TiffError| match e {
        tiff::TiffError::IoError(source) if source.kind() != std::io::ErrorKind::UnexpectedEof => {
            TerrainError::Io { path: path.to_owned(), source }
        }
        tiff::TiffError::IoError(_) => bad("the file ends early: truncated, or not a TIFF".into()),
        other => bad(other.to_string()),
    };
    let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    let mut dec = Decoder::new(std::io::BufReader::new(file)).map_err(tiff_error)?;
    let (w, h) = dec.dimensions().map_err(tiff_error)?;
    crate::limits::check_cells(path, u64::from(w), u64::from(h))?;
    let colour = dec.colortype().map_err(tiff_error)?;
    if !matches!(colour, tiff::ColorType::Gray(_)) {
        let kind = match colour {
            tiff::ColorType::RGB(_) | tiff::ColorType::YCbCr(_) | tiff::ColorType::Lab(_) => "a colour image",
            tiff::ColorType::RGBA(_) | tiff::ColorType::CMYK(_) => "a colour image with four channels",
            tiff::ColorType::Palette(_) => "a palette image",
            _ => "an image of several bands",
        };
        return Err(bad(format!(
            "it is {kind}; an elevation GeoTIFF has one band (extract it with `gdal_translate -b 1 in.tif out.tif`)"
        )));
    }
    if let Some(code) = dec.find_tag_unsigned::<u16>(Tag::Compression).map_err(tiff_error)? {
        check_compression(code).map_err(bad)?;
    }
    let keys = GeoKeys(dec.find_tag_unsigned_vec::<u16>(Tag::GeoKeyDirectoryTag).ok().flatten().unwrap_or_default());
    // Units: a geographic model (degrees) or a projected CRS in feet cannot be metres.
    let geographic = keys.get(1024) == Some(2) || (keys.get(3072).is_none() && keys.get(2048).is_some());
    if geographic {
        let code = keys.get(2048).map_or_else(String::new, |c| format!(" (EPSG:{c})"));
        return Err(bad(format!(
            "the DEM is in a geographic CRS{code}: its pixels are degrees, not metres. Reproject it to a projected CRS in metres first, e.g. `gdalwarp -t_srs EPSG:326ZZ -tr 0.5 0.5 in.tif out.tif` with the UTM zone ZZ of the site"
        )));
    }
    if let Some(unit @ (9002 | 9003)) = keys.get(3076) {
        return Err(bad(format!(
            "the CRS's linear unit is feet (GeoKey ProjLinearUnits = {unit}); reproject it to a CRS in metres (`gdalwarp -t_srs EPSG:…`)"
        )));
    }
    let scale = dec
        .find_tag(Tag::ModelPixelScaleTag)
        .map_err(tiff_error)?
        .map(|v| v.into_f64_vec())
        .transpose()
        .map_err(tiff_error)?;
    let transform = dec
        .find_tag(Tag::ModelTransformationTag)
        .map_err(tiff_error)?
        .map(|v| v.into_f64_vec())
        .transpose()
        .map_err(tiff_error)?;
    let mut pixel_size_m = match &scale {
        Some(v) => match v[..] {
            [sx, sy, ..] if sx.is_finite() && sy.is_finite() && sx > 0.0 && sy > 0.0 => Some((sx, sy)),
            _ => {
                return Err(bad(format!(
                    "ModelPixelScaleTag {v:?} is not a pair of positive finite pixel sizes; the file's georeference is broken"
                )));
            }
        },
        None => None,
    };
    let mut pixel_to_crs = None;
    if let Some(t) = &transform {
        // x = a·i + b·j + d, y = e·i + f·j + h: north-up (b = e = 0) or rotated, but square
        // pixels' sides must stay perpendicular (no shear) for a grid of square cells.
        let [a, b, _, d, e, f, _, hh, ..] = t[..] else {
            return Err(bad(format!("ModelTransformationTag has {} values, 16 expected", t.len())));
        };
        let frame = crate::MapFrame::raster([a, b, d, e, f, hh], 1.0)
            .map_err(|e| bad(format!("ModelTransformationTag {:?}: {e}", &t[..8])))?;
        if !frame.is_orthogonal() {
            return Err(bad(
                "ModelTransformationTag describes a sheared raster (its pixel sides are not perpendicular); warp it first (`gdalwarp in.tif out.tif`)".into(),
            ));
        }
        pixel_size_m = pixel_size_m.or(Some(frame.scale()));
        pixel_to_crs = Some([a, b, d, e, f, hh]);
    }
    let tie = dec
        .find_tag(Tag::ModelTiepointTag)
        .map_err(tiff_error)?
        .map(|v| v.into_f64_vec())
        .transpose()
        .map_err(tiff_error)?;
    let georef = georeference(tie, pixel_to_crs, pixel_size_m, &keys);
    let nodata_text = dec.find_tag(Tag::GdalNodata).ok().flatten().and_then(|v| v.into_string().ok());
    let nodata_text = nodata_text.map(|t| t.trim_matches(char::from(0)).trim().to_owned());
    let nodata = match &nodata_text {
        None => None,
        Some(t) => Some(t.parse::<f64>().map_err(|_| bad(format!("GDAL_NODATA {t:?} is not a number")))?),
    };
    let decoded = dec.read_image().map_err(tiff_error)?;
    let single = matches!(decoded, DecodingResult::F32(_));
    let mut values: Vec<f64> = match decoded {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
        _ => return Err(bad("64-bit integer or 16-bit float samples are not supported; save as float32".into())),
    };
    // Further images: overviews (NewSubfileType bit 0) and masks (bit 2) are fine, pages are not.
    let mut page = 1;
    while dec.more_images() {
        dec.next_image().map_err(tiff_error)?;
        let kind = dec.find_tag_unsigned::<u32>(Tag::NewSubfileType).ok().flatten().unwrap_or(0);
        if kind & 0b101 == 0 {
            return Err(bad(format!(
                "the file holds more than one image (image {} is a full page, not an overview); an elevation GeoTIFF holds one: extract it (`gdal_translate -b 1` or tifffile)",
                page + 1
            )));
        }
        page += 1;
    }
    let (w, h) = (w as usize, h as usize);
    if values.len() != w * h {
        return Err(bad(format!("{} samples for a {w}×{h} image", values.len())));
    }
    let mut nodata_cells = 0;
    for (i, v) in values.iter_mut().enumerate() {
        if is_nodata(*v, nodata, single) {
            *v = f64::NAN;
            nodata_cells += 1;
        } else if !v.is_finite() {
            return Err(TerrainError::BadValue {
                path: path.to_owned(),
                line: (i / w + 1) as u64,
                column: i % w + 1,
                value: v.to_string(),
                problem: if v.is_nan() { ValueProblem::NaN } else { ValueProblem::Infinite },
            });
        }
    }
    Ok(Elevation {
        grid: Grid::from_vec(w, h, values)?,
        nodata: nodata_text,
        nodata_cells,
        path: path.to_owned(),
        pixel_size_m,
        georef,
    })
}

/// Reads an elevation grid from a GeoTIFF (`.tif`, `.tiff`), a numpy array (`.npy`, or the
/// member `elevation_m` of a `.npz`; NaN elements are nodata, as a GeoTIFF's nodata pixels) or
/// a CSV grid (anything else).
pub fn read_elevation(path: &Path) -> Result<Elevation, TerrainError> {
    let is_tiff = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"));
    if is_tiff {
        return read_elevation_geotiff(path);
    }
    let grid = crate::read_grid(path, crate::ELEVATION_RULE)?;
    let nodata_cells = grid.as_slice().iter().filter(|v| v.is_nan()).count();
    Ok(Elevation {
        grid,
        nodata: (nodata_cells > 0).then(|| "NaN".to_owned()),
        nodata_cells,
        path: path.to_owned(),
        pixel_size_m: None,
        georef: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crs(g: &GeoReference, cell_size_m: f64, x: f64, y: f64) -> (f64, f64) {
        let p = g.frame(cell_size_m).unwrap().to_world(crate::Point::new(x, y));
        (p.x, p.y)
    }

    #[test]
    fn the_frame_and_its_inverse_agree() {
        let north_up = GeoReference::north_up((500_000.0, 5_200_000.0), (0.5, 0.5), Some(32633));
        // Rotated by 30° with 0.5 m pixels.
        let (s, c) = (30f64.to_radians().sin() * 0.5, 30f64.to_radians().cos() * 0.5);
        let rotated = GeoReference { pixel_to_crs: [c, s, 500_000.0, s, -c, 5_200_000.0], epsg: None };
        for g in [north_up, rotated] {
            let frame = g.frame(0.5).unwrap();
            assert!(frame.is_orthogonal());
            let (sx, sy) = g.pixel_size();
            assert!((sx - 0.5).abs() < 1e-12 && (sy - 0.5).abs() < 1e-12);
            for (x, y) in [(0.0, 0.0), (12.25, 3.5), (999.75, 0.125)] {
                let w = frame.to_world(crate::Point::new(x, y));
                let back = frame.to_map(w);
                assert!((back.x - x).abs() < 1e-9 && (back.y - y).abs() < 1e-9, "{x},{y} -> {w} -> {back}");
                // Distances in metres are kept (a frame in metres).
                let d = (w - frame.to_world(crate::Point::origin())).norm();
                assert!((d - x.hypot(y)).abs() < 1e-6, "{d} vs {}", x.hypot(y));
            }
        }
    }
    use tiff::encoder::{TiffEncoder, colortype};

    fn write_tiff(path: &Path, w: u32, h: u32, data: &[f32], scale: Option<[f64; 3]>) {
        let file = std::fs::File::create(path).unwrap();
        let mut enc = TiffEncoder::new(file).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
        if let Some(s) = scale {
            img.encoder().write_tag(Tag::ModelPixelScaleTag, &s[..]).unwrap();
        }
        img.write_data(data).unwrap();
    }

    #[test]
    fn reads_values_and_pixel_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("dem.tif");
        write_tiff(&p, 3, 2, &[0.0, 1.5, 3.0, -2.0, 10.25, 7.0], Some([0.5, 0.5, 0.0]));
        let e = read_elevation(&p).unwrap();
        assert_eq!(e.grid.shape(), (3, 2));
        assert_eq!(
            e.grid.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            [0.0, 1.5, 3.0, -2.0, 10.25, 7.0].iter().map(|v: &f64| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(e.pixel_size_m, Some((0.5, 0.5)));
        let q = dir.path().join("plain.tiff");
        write_tiff(&q, 1, 1, &[4.0], None);
        assert_eq!(read_elevation(&q).unwrap().pixel_size_m, None);
    }

    #[test]
    fn reads_the_georeference() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("geo.tif");
        let file = std::fs::File::create(&p).unwrap();
        let mut enc = TiffEncoder::new(file).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(4, 3).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[0.5f64, 0.5, 0.0][..]).unwrap();
        // Raster point (1, 2) — a pixel corner, PixelIsArea — is UTM 15N (EPSG 32615) (480 010, 4 980 020).
        img.encoder().write_tag(Tag::ModelTiepointTag, &[1.0f64, 2.0, 0.0, 480_010.0, 4_980_020.0, 0.0][..]).unwrap();
        let keys: [u16; 12] = [1, 1, 0, 2, 1025, 0, 1, 1, 3072, 0, 1, 32615];
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &keys[..]).unwrap();
        img.write_data(&[0.0f32; 12]).unwrap();
        let g = read_elevation(&p).unwrap().georef.unwrap();
        assert_eq!(g.epsg, Some(32615));
        assert_eq!(g.top_left(), (480_009.5, 4_980_021.0));
        // The centre of cell (1, 2) of a 0.5 m grid: 0.25 m right of and below raster point (1, 2).
        assert_eq!(crs(&g, 0.5, 0.75, 1.25), (480_010.25, 4_980_019.75));
        // PixelIsPoint: the tiepoint is the pixel's centre, the corner half a pixel up and left.
        let q = dir.path().join("point.tif");
        let mut enc = TiffEncoder::new(std::fs::File::create(&q).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(1, 1).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[2.0f64, 2.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, 100.0, 200.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 1025, 0, 1, 2][..]).unwrap();
        img.write_data(&[0.0f32]).unwrap();
        let g = read_elevation(&q).unwrap().georef.unwrap();
        assert_eq!((g.top_left(), g.epsg), ((99.0, 201.0), None));
        // No tiepoint: no georeference.
        let plain = dir.path().join("plain.tif");
        write_tiff(&plain, 1, 1, &[1.0], Some([1.0, 1.0, 0.0]));
        assert_eq!(read_elevation(&plain).unwrap().georef, None);
    }

    #[test]
    fn malformed_tiffs_are_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.tif");
        std::fs::write(&p, b"II*\0 definitely not a tiff").unwrap();
        assert!(matches!(read_elevation(&p), Err(TerrainError::Tiff { .. })));
        let good = dir.path().join("good.tif");
        write_tiff(&good, 4, 4, &[1.0; 16], None);
        let bytes = std::fs::read(&good).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
        let e = read_elevation(&p).unwrap_err();
        assert!(matches!(e, TerrainError::Tiff { .. } | TerrainError::Io { .. }), "{e}");
        let nan = dir.path().join("nan.tif");
        write_tiff(&nan, 2, 2, &[1.0, 2.0, f32::NAN, 3.0], None);
        let e = read_elevation(&nan).unwrap_err();
        assert!(e.to_string().contains("line 2, column 1"), "{e}");
        let rgb = dir.path().join("rgb.tif");
        let mut enc = TiffEncoder::new(std::fs::File::create(&rgb).unwrap()).unwrap();
        enc.write_image::<colortype::RGB8>(1, 1, &[1, 2, 3]).unwrap();
        assert!(read_elevation(&rgb).unwrap_err().to_string().contains("one band"));
    }

    /// A one-band float32 TIFF with optional extra tags written by `tags`.
    fn write_tagged(
        path: &Path,
        w: u32,
        h: u32,
        data: &[f32],
        tags: impl FnOnce(&mut tiff::encoder::DirectoryEncoder<'_, std::fs::File, tiff::encoder::TiffKindStandard>),
    ) {
        let mut enc = TiffEncoder::new(std::fs::File::create(path).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
        tags(img.encoder());
        img.write_data(data).unwrap();
    }

    #[test]
    fn gdal_nodata_pixels_are_nan_and_counted() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("dem.tif");
        write_tagged(&p, 3, 1, &[10.0, -9999.0, 12.0], |e| e.write_tag(Tag::GdalNodata, "-9999").unwrap());
        let e = read_elevation(&p).unwrap();
        assert_eq!((e.nodata_cells, e.nodata.as_deref()), (1, Some("-9999")));
        assert!(e.grid.as_slice()[1].is_nan() && e.grid.as_slice()[0].to_bits() == 10.0f64.to_bits());
        let err = e.complete().unwrap_err().to_string();
        assert!(err.contains("1 nodata pixels") && err.contains("(1, 0)") && err.contains("-9999"), "{err}");
        // SRTM's -32768 in int16 and float32's lowest value as GDAL writes it.
        let q = dir.path().join("f32min.tif");
        write_tagged(&q, 2, 1, &[f32::MIN, 3.0], |e| e.write_tag(Tag::GdalNodata, "-3.4028234663852886e+38").unwrap());
        assert_eq!(read_elevation(&q).unwrap().nodata_cells, 1);
        // nan as nodata: NaN pixels are nodata, not an error.
        let n = dir.path().join("nan.tif");
        write_tagged(&n, 2, 1, &[f32::NAN, 3.0], |e| e.write_tag(Tag::GdalNodata, "nan").unwrap());
        assert_eq!(read_elevation(&n).unwrap().nodata_cells, 1);
        // Without a declaration, the same value is a height.
        let plain = dir.path().join("plain.tif");
        write_tagged(&plain, 1, 1, &[-9999.0], |_| {});
        assert_eq!(read_elevation(&plain).unwrap().complete().unwrap().as_slice(), &[-9999.0]);
    }

    #[test]
    fn geographic_and_feet_crs_are_refused_with_the_fix() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("srtm.tif");
        // GTModelType 2 (geographic), GeographicType 4326, pixel 1 arc-second.
        write_tagged(&p, 2, 2, &[0.0; 4], |e| {
            e.write_tag(Tag::ModelPixelScaleTag, &[0.000_277_777_8f64, 0.000_277_777_8, 0.0][..]).unwrap();
            e.write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 2, 1024, 0, 1, 2, 2048, 0, 1, 4326][..]).unwrap();
        });
        let err = read_elevation(&p).unwrap_err().to_string();
        assert!(err.contains("geographic CRS (EPSG:4326)") && err.contains("gdalwarp"), "{err}");
        let f = dir.path().join("feet.tif");
        write_tagged(&f, 1, 1, &[0.0], |e| {
            e.write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 2, 3072, 0, 1, 2227, 3076, 0, 1, 9003][..]).unwrap();
        });
        assert!(read_elevation(&f).unwrap_err().to_string().contains("feet"));
    }

    #[test]
    fn broken_pixel_scales_and_shears_are_refused_rotations_read() {
        let dir = tempfile::tempdir().unwrap();
        for scale in [[0.0f64, 1.0, 0.0], [-1.0, 1.0, 0.0], [f64::NAN, 1.0, 0.0]] {
            let p = dir.path().join("s.tif");
            write_tagged(&p, 1, 1, &[0.0], |e| e.write_tag(Tag::ModelPixelScaleTag, &scale[..]).unwrap());
            let err = read_elevation(&p).unwrap_err().to_string();
            assert!(err.contains("ModelPixelScaleTag"), "{scale:?}: {err}");
        }
        let r = dir.path().join("rot.tif");
        let sheared = [0.5f64, 0.1, 0.0, 100.0, 0.0, -0.5, 0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        write_tagged(&r, 1, 1, &[0.0], |e| e.write_tag(Tag::ModelTransformationTag, &sheared[..]).unwrap());
        assert!(read_elevation(&r).unwrap_err().to_string().contains("sheared"));
        let singular = [0.5f64, 0.5, 0.0, 100.0, 0.5, 0.5, 0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        write_tagged(&r, 1, 1, &[0.0], |e| e.write_tag(Tag::ModelTransformationTag, &singular[..]).unwrap());
        assert!(read_elevation(&r).unwrap_err().to_string().contains("invertible"));
        // Rotated by atan(0.2) (pixel sides perpendicular, 0.51 m long): read, its pixel (1, 0)
        // one side along (0.5, 0.1) from the corner.
        let rotated = [0.5f64, 0.1, 0.0, 100.0, 0.1, -0.5, 0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        write_tagged(&r, 1, 1, &[0.0], |e| e.write_tag(Tag::ModelTransformationTag, &rotated[..]).unwrap());
        let e = read_elevation(&r).unwrap();
        let side = 0.26f64.sqrt();
        assert!(e.pixel_size_m.is_some_and(|(sx, sy)| (sx - side).abs() < 1e-15 && (sy - side).abs() < 1e-15));
        let (x, y) = crs(&e.georef.unwrap(), side, side, 0.0);
        assert!((x - 100.5).abs() < 1e-9 && (y - 200.1).abs() < 1e-9, "({x}, {y})");
        // An axis-aligned transformation gives the pixel size and the corner.
        let a = dir.path().join("aligned.tif");
        let aligned = [0.5f64, 0.0, 0.0, 100.0, 0.0, -0.5, 0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        write_tagged(&a, 1, 1, &[0.0], |e| e.write_tag(Tag::ModelTransformationTag, &aligned[..]).unwrap());
        let e = read_elevation(&a).unwrap();
        assert_eq!(e.pixel_size_m, Some((0.5, 0.5)));
        let g = e.georef.unwrap();
        assert_eq!(g.top_left(), (100.0, 200.0));
    }

    #[test]
    fn second_pages_are_refused_and_unsupported_compression_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pages.tif");
        let mut enc = TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
        enc.write_image::<colortype::Gray32Float>(1, 1, &[1.0]).unwrap();
        enc.write_image::<colortype::Gray32Float>(1, 1, &[2.0]).unwrap();
        drop(enc);
        let err = read_elevation(&p).unwrap_err().to_string();
        assert!(err.contains("more than one image"), "{err}");
        // An overview after the first image is fine.
        let o = dir.path().join("cog.tif");
        let mut enc = TiffEncoder::new(std::fs::File::create(&o).unwrap()).unwrap();
        enc.write_image::<colortype::Gray32Float>(2, 2, &[1.0; 4]).unwrap();
        let mut ov = enc.new_image::<colortype::Gray32Float>(1, 1).unwrap();
        ov.encoder().write_tag(Tag::NewSubfileType, 1u32).unwrap();
        ov.write_data(&[1.0]).unwrap();
        drop(enc);
        assert_eq!(read_elevation(&o).unwrap().grid.shape(), (2, 2));
        let l = dir.path().join("lerc.tif");
        write_tagged(&l, 1, 1, &[0.0], |_| {});
        // Patch the Compression tag's value (1, none) to 34887 (LERC) in the written IFD.
        let mut bytes = std::fs::read(&l).unwrap();
        let ifd = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
        let n = u16::from_le_bytes(bytes[ifd..ifd + 2].try_into().unwrap()) as usize;
        let entry = (0..n).map(|k| ifd + 2 + 12 * k).find(|&e| bytes[e..e + 2] == 259u16.to_le_bytes()).unwrap();
        bytes[entry + 8..entry + 10].copy_from_slice(&34887u16.to_le_bytes());
        std::fs::write(&l, bytes).unwrap();
        let err = read_elevation(&l).unwrap_err().to_string();
        assert!(err.contains("LERC") && err.contains("gdal_translate"), "{err}");
    }
}
