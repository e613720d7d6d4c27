//! Elevation grids from GeoTIFF (pure Rust, the `tiff` crate): a single-band image of any
//! integer or float sample type, pixel `(x, y)` = cell `(x, y)`, values in metres, with the pixel
//! size read from the GeoTIFF `ModelPixelScaleTag` (33550) when present.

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
    Ok(Elevation { grid: Grid::from_vec(w, h, values)?, pixel_size_m })
}

/// Reads an elevation grid from a GeoTIFF (`.tif`, `.tiff`) or a CSV grid (anything else).
pub fn read_elevation(path: &Path) -> Result<Elevation, TerrainError> {
    let is_tiff = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"));
    if is_tiff {
        read_elevation_geotiff(path)
    } else {
        Ok(Elevation { grid: crate::read_elevation_csv(path)?, pixel_size_m: None })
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
