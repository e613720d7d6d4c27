//! Elevation grids from GeoTIFF (pure Rust, the `tiff` crate): a single-band image of any
//! integer or float sample type, pixel `(x, y)` = cell `(x, y)`, values in metres, with the pixel
//! size read from the GeoTIFF `ModelPixelScaleTag` (33550) when present, and the georeference
//! (where the image lies in its coordinate reference system) from `ModelTiepointTag` (33922)
//! and the `GeoKeyDirectoryTag` (34735: raster type, EPSG code of the CRS) when present.

use std::path::Path;

use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

use crate::{Grid, TerrainError, ValueProblem};

/// An elevation grid and, if the file says, its pixel size `(x, y)` in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Elevation {
    /// Elevation per cell, metres (finite).
    pub grid: Grid<f64>,
    /// Pixel size from the GeoTIFF's `ModelPixelScaleTag`, metres, if present.
    pub pixel_size_m: Option<(f64, f64)>,
    /// Where the image lies in its CRS, if the file has a tiepoint and a pixel scale.
    pub georef: Option<GeoReference>,
}

/// A north-up GeoTIFF's placement: the CRS coordinates of the top-left corner of pixel (0, 0),
/// the pixel size in CRS units, and the CRS's EPSG code if the GeoKeys give one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoReference {
    /// CRS x (easting) of the top-left corner of pixel (0, 0).
    pub top_left_x: f64,
    /// CRS y (northing) of the top-left corner of pixel (0, 0).
    pub top_left_y: f64,
    /// Pixel size along x and y, CRS units (y grows north while rows grow south).
    pub pixel_size: (f64, f64),
    /// `ProjectedCSTypeGeoKey` (3072) or, failing that, `GeographicTypeGeoKey` (2048).
    pub epsg: Option<u16>,
}

impl GeoReference {
    /// CRS coordinates of a map-frame point (metres from the top-left corner of cell (0, 0),
    /// y down) on a grid of `cell_size_m` cells.
    pub fn map_to_crs(&self, x_m: f64, y_m: f64, cell_size_m: f64) -> (f64, f64) {
        let (sx, sy) = self.pixel_size;
        (self.top_left_x + x_m / cell_size_m * sx, self.top_left_y - y_m / cell_size_m * sy)
    }
}

/// The georeference of a decoded GeoTIFF, from its tiepoint, pixel scale and GeoKeys.
fn georeference<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    pixel_size: Option<(f64, f64)>,
) -> Option<GeoReference> {
    let (sx, sy) = pixel_size?;
    let tie = dec.get_tag_f64_vec(Tag::ModelTiepointTag).ok()?;
    let [i, j, _, x, y, ..] = tie[..] else { return None };
    if ![i, j, x, y].iter().all(|v| v.is_finite()) {
        return None;
    }
    // GeoKeyDirectory: a header of 4 shorts, then (key, location, count, value) per key.
    let keys = dec.get_tag_u16_vec(Tag::GeoKeyDirectoryTag).unwrap_or_default();
    let key = |id: u16| keys.get(4..).unwrap_or(&[]).chunks_exact(4).find(|k| k[0] == id && k[1] == 0).map(|k| k[3]);
    // Raster space: 1 PixelIsArea (the default: the tiepoint is a pixel's corner), 2 PixelIsPoint
    // (its centre).
    let half = if key(1025) == Some(2) { 0.5 } else { 0.0 };
    let epsg = key(3072).or_else(|| key(2048)).filter(|&c| c != 0 && c != 32767);
    Some(GeoReference { top_left_x: x - (i + half) * sx, top_left_y: y + (j + half) * sy, pixel_size: (sx, sy), epsg })
}

/// Reads an elevation GeoTIFF.
pub fn read_elevation_geotiff(path: &Path) -> Result<Elevation, TerrainError> {
    let bad = |message: String| TerrainError::Tiff { path: path.to_owned(), message };
    let file = std::fs::File::open(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    let mut dec = Decoder::new(std::io::BufReader::new(file)).map_err(|e| bad(e.to_string()))?;
    let (w, h) = dec.dimensions().map_err(|e| bad(e.to_string()))?;
    let colour = dec.colortype().map_err(|e| bad(e.to_string()))?;
    if !matches!(colour, tiff::ColorType::Gray(_)) {
        return Err(bad(format!("the image is {colour:?}; an elevation GeoTIFF must have one band")));
    }
    let pixel_size_m = dec.get_tag_f64_vec(Tag::ModelPixelScaleTag).ok().and_then(|v| {
        (v.len() >= 2 && v[0] > 0.0 && v[1] > 0.0 && v[0].is_finite() && v[1].is_finite()).then(|| (v[0], v[1]))
    });
    let georef = georeference(&mut dec, pixel_size_m);
    let values: Vec<f64> = match dec.read_image().map_err(|e| bad(e.to_string()))? {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
        other => return Err(bad(format!("unsupported sample type {:?}", std::mem::discriminant(&other)))),
    };
    let (w, h) = (w as usize, h as usize);
    if values.len() != w * h {
        return Err(bad(format!("{} samples for a {w}×{h} image", values.len())));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(TerrainError::BadValue {
            path: path.to_owned(),
            line: (i / w + 1) as u64,
            column: i % w + 1,
            value: values[i].to_string(),
            problem: if values[i].is_nan() { ValueProblem::NaN } else { ValueProblem::Infinite },
        });
    }
    Ok(Elevation { grid: Grid::from_vec(w, h, values)?, pixel_size_m, georef })
}

/// Reads an elevation grid from a GeoTIFF (`.tif`, `.tiff`) or a CSV grid (anything else).
pub fn read_elevation(path: &Path) -> Result<Elevation, TerrainError> {
    let is_tiff = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"));
    if is_tiff {
        read_elevation_geotiff(path)
    } else {
        Ok(Elevation { grid: crate::read_elevation_csv(path)?, pixel_size_m: None, georef: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
        assert_eq!((g.top_left_x, g.top_left_y), (480_009.5, 4_980_021.0));
        // The centre of cell (1, 2) of a 0.5 m grid: 0.25 m right of and below raster point (1, 2).
        assert_eq!(g.map_to_crs(0.75, 1.25, 0.5), (480_010.25, 4_980_019.75));
        // PixelIsPoint: the tiepoint is the pixel's centre, the corner half a pixel up and left.
        let q = dir.path().join("point.tif");
        let mut enc = TiffEncoder::new(std::fs::File::create(&q).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(1, 1).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[2.0f64, 2.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, 100.0, 200.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 1025, 0, 1, 2][..]).unwrap();
        img.write_data(&[0.0f32]).unwrap();
        let g = read_elevation(&q).unwrap().georef.unwrap();
        assert_eq!((g.top_left_x, g.top_left_y, g.epsg), (99.0, 201.0, None));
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
}
