//! Class masks from PNG images, and the palette file that maps RGB colours to class ids.
//!
//! - An 8- or 16-bit grayscale PNG (with or without alpha) needs no palette: the gray value is
//!   the class id.
//! - An RGB or RGBA PNG (a segmentation network's colour output) needs a palette. Alpha is
//!   ignored. Every pixel's colour must be listed in the palette.
//! - With a palette, a grayscale pixel of value `v` is looked up as the colour `(v, v, v)`.
//!
//! The palette is a CSV file with the header `class,r,g,b` (any other column, e.g. `name`,
//! is allowed and kept as the class name if it is called `name`):
//!
//! ```text
//! class,name,r,g,b
//! 0,grass,0,128,0
//! 1,dirt,150,100,50
//! 2,corn,255,220,0
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use image::DynamicImage;
use serde::Deserialize;

use crate::{ClassId, Grid, TerrainError};

/// One row of a palette file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct PaletteEntry {
    /// The class id the colour stands for.
    pub class: ClassId,
    /// Optional human-readable class name.
    #[serde(default)]
    pub name: Option<String>,
    /// Red, 0–255.
    pub r: u8,
    /// Green, 0–255.
    pub g: u8,
    /// Blue, 0–255.
    pub b: u8,
}

/// A map from RGB colours to class ids.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Palette {
    entries: Vec<PaletteEntry>,
    by_colour: HashMap<[u8; 3], ClassId>,
}

impl Palette {
    /// A palette from entries; fails if one colour is listed for two different classes.
    pub fn new(entries: Vec<PaletteEntry>) -> Result<Self, String> {
        let mut by_colour = HashMap::new();
        for e in &entries {
            let rgb = [e.r, e.g, e.b];
            if let Some(previous) = by_colour.insert(rgb, e.class)
                && previous != e.class
            {
                return Err(format!(
                    "colour ({}, {}, {}) is listed for class {previous} and for class {}",
                    e.r, e.g, e.b, e.class
                ));
            }
        }
        Ok(Self { entries, by_colour })
    }

    /// Reads a palette CSV file (header `class,r,g,b`, optional `name`).
    pub fn read(path: &Path) -> Result<Self, TerrainError> {
        let bad = |line: u64, message: String| TerrainError::Palette { path: path.to_owned(), line, message };
        let mut rdr =
            csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_path(path).map_err(|e| match e
                .into_kind()
            {
                csv::ErrorKind::Io(source) => TerrainError::Io { path: path.to_owned(), source },
                other => bad(0, format!("{other:?}")),
            })?;
        let headers = rdr.headers().map_err(|e| bad(1, e.to_string()))?.clone();
        for required in ["class", "r", "g", "b"] {
            if !headers.iter().any(|h| h == required) {
                return Err(bad(
                    1,
                    format!("the header must name the columns class,r,g,b (optionally name); `{required}` is missing"),
                ));
            }
        }
        let mut entries = Vec::new();
        for row in rdr.deserialize::<PaletteEntry>() {
            let entry = row.map_err(|e| {
                let line = e.position().map_or(0, csv::Position::line);
                bad(line, format!("{e} (class is 0–65535, r, g and b are 0–255)"))
            })?;
            entries.push(entry);
        }
        if entries.is_empty() {
            return Err(bad(0, "the palette lists no colours".into()));
        }
        Self::new(entries).map_err(|m| bad(0, m))
    }

    /// The class of a colour, if listed.
    pub fn class_of(&self, rgb: [u8; 3]) -> Option<ClassId> {
        self.by_colour.get(&rgb).copied()
    }

    /// The rows of the palette, in file order.
    pub fn entries(&self) -> &[PaletteEntry] {
        &self.entries
    }
}

/// Reads a PNG class mask. Grayscale images need no palette; RGB(A) images need one.
pub fn read_class_png(path: &Path, palette: Option<&Palette>) -> Result<Grid<ClassId>, TerrainError> {
    let bytes = std::fs::read(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    decode_class_png(&bytes, path, palette)
}

/// Decodes a PNG class mask from bytes; `path` is used only in error messages.
pub fn decode_class_png(bytes: &[u8], path: &Path, palette: Option<&Palette>) -> Result<Grid<ClassId>, TerrainError> {
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| TerrainError::Png { path: path.to_owned(), message: e.to_string() })?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    let colour_error = |message: String| TerrainError::PngColour { path: path.to_owned(), message };
    let cells = match (palette, &image) {
        (None, DynamicImage::ImageLuma8(_) | DynamicImage::ImageLumaA8(_)) => {
            image.to_luma8().into_raw().into_iter().map(|v| ClassId(u16::from(v))).collect()
        }
        (None, DynamicImage::ImageLuma16(_) | DynamicImage::ImageLumaA16(_)) => {
            image.to_luma16().into_raw().into_iter().map(ClassId).collect()
        }
        (None, _) => {
            return Err(colour_error(format!(
                "the PNG is {:?}; a class mask without a palette must be grayscale (pixel value = class id). \
                 Give a palette file (class,r,g,b) to read an RGB segmentation",
                image.color()
            )));
        }
        (
            Some(_),
            DynamicImage::ImageRgb16(_)
            | DynamicImage::ImageRgba16(_)
            | DynamicImage::ImageLuma16(_)
            | DynamicImage::ImageLumaA16(_),
        ) => {
            return Err(colour_error(format!(
                "the PNG is {:?} (16 bits per channel); a palette maps 8-bit colours, so save the mask with 8 bits per channel",
                image.color()
            )));
        }
        (Some(palette), _) => lookup_colours(&image.to_rgb8(), palette, path)?,
    };
    Grid::from_vec(width, height, cells)
}

fn lookup_colours(rgb: &image::RgbImage, palette: &Palette, path: &Path) -> Result<Vec<ClassId>, TerrainError> {
    let mut cells = Vec::with_capacity(rgb.as_raw().len() / 3);
    let mut first_unknown: Option<(usize, usize, [u8; 3])> = None;
    let mut unknown = 0usize;
    for (x, y, pixel) in rgb.enumerate_pixels() {
        match palette.class_of(pixel.0) {
            Some(class) => cells.push(class),
            None => {
                unknown += 1;
                first_unknown.get_or_insert((x as usize, y as usize, pixel.0));
                cells.push(ClassId(0));
            }
        }
    }
    match first_unknown {
        None => Ok(cells),
        Some((x, y, rgb)) => Err(TerrainError::UnknownColour { path: PathBuf::from(path), x, y, rgb, count: unknown }),
    }
}

/// Reads a class map from a CSV grid, a PNG mask or a ROS map, chosen by the file extension
/// (case-insensitive: `.png` is a PNG, `.yaml`/`.yml` a ROS `map_server` map whose classes are
/// [`crate::ros_map::FREE`], `OCCUPIED` and `UNKNOWN`; anything else is read as CSV).
pub fn read_class_map(path: &Path, palette: Option<&Palette>) -> Result<Grid<ClassId>, TerrainError> {
    let ext = |e: &str| path.extension().is_some_and(|x| x.eq_ignore_ascii_case(e));
    if ext("png") {
        read_class_png(path, palette)
    } else if ext("yaml") || ext("yml") {
        Ok(crate::read_ros_map(path)?.classes)
    } else {
        crate::read_class_csv(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_bytes(image: DynamicImage) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        image.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    fn palette() -> Palette {
        Palette::new(vec![
            PaletteEntry { class: ClassId(0), name: Some("grass".into()), r: 0, g: 128, b: 0 },
            PaletteEntry { class: ClassId(5), name: None, r: 150, g: 100, b: 50 },
        ])
        .unwrap()
    }

    #[test]
    fn grayscale_value_is_class() {
        let img = image::GrayImage::from_raw(3, 2, vec![0, 1, 2, 7, 8, 255]).unwrap();
        let g = decode_class_png(&png_bytes(img.into()), Path::new("m.png"), None).unwrap();
        assert_eq!(g.shape(), (3, 2));
        assert_eq!(g.as_slice().iter().map(|c| c.0).collect::<Vec<_>>(), vec![0, 1, 2, 7, 8, 255]);
    }

    #[test]
    fn rgb_through_palette() {
        let img = image::RgbImage::from_raw(2, 1, vec![0, 128, 0, 150, 100, 50]).unwrap();
        let g = decode_class_png(&png_bytes(img.into()), Path::new("m.png"), Some(&palette())).unwrap();
        assert_eq!(g.as_slice(), &[ClassId(0), ClassId(5)]);
    }

    #[test]
    fn rgb_without_palette_is_rejected() {
        let img = image::RgbImage::from_raw(1, 1, vec![1, 2, 3]).unwrap();
        let e = decode_class_png(&png_bytes(img.into()), Path::new("m.png"), None).unwrap_err();
        assert!(matches!(e, TerrainError::PngColour { .. }), "{e}");
        assert!(e.to_string().contains("palette"), "{e}");
    }

    #[test]
    fn unknown_colour_names_pixel() {
        let img = image::RgbImage::from_raw(2, 2, vec![0, 128, 0, 0, 128, 0, 0, 128, 0, 9, 9, 9]).unwrap();
        let e = decode_class_png(&png_bytes(img.into()), Path::new("m.png"), Some(&palette())).unwrap_err();
        assert!(matches!(e, TerrainError::UnknownColour { x: 1, y: 1, rgb: [9, 9, 9], count: 1, .. }), "{e}");
    }

    #[test]
    fn not_a_png_is_rejected() {
        let e = decode_class_png(b"0,1\n1,0\n", Path::new("m.png"), None).unwrap_err();
        assert!(matches!(e, TerrainError::Png { .. }), "{e}");
        let mut truncated = png_bytes(image::GrayImage::new(4, 4).into());
        truncated.truncate(truncated.len() / 2);
        let e = decode_class_png(&truncated, Path::new("m.png"), None).unwrap_err();
        assert!(matches!(e, TerrainError::Png { .. }), "{e}");
    }

    #[test]
    fn conflicting_palette_is_rejected() {
        let e = Palette::new(vec![
            PaletteEntry { class: ClassId(0), name: None, r: 1, g: 1, b: 1 },
            PaletteEntry { class: ClassId(1), name: None, r: 1, g: 1, b: 1 },
        ])
        .unwrap_err();
        assert!(e.contains("class 0") && e.contains("class 1"), "{e}");
    }

    fn palette_file(text: &str) -> Result<Palette, TerrainError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("palette.csv");
        std::fs::write(&p, text).unwrap();
        Palette::read(&p)
    }

    #[test]
    fn palette_file_reading() {
        let p = palette_file("class,name,r,g,b\n0,grass,0,128,0\n2,corn,255,220,0\n").unwrap();
        assert_eq!(p.class_of([255, 220, 0]), Some(ClassId(2)));
        assert_eq!(p.entries()[0].name.as_deref(), Some("grass"));
        let p = palette_file("r,g,b,class\n1,2,3,4\n").unwrap();
        assert_eq!(p.class_of([1, 2, 3]), Some(ClassId(4)));
    }

    #[test]
    fn malformed_palettes_are_rejected() {
        let cases = [
            ("class,r,g\n0,1,2\n", "`b` is missing"),
            ("class,r,g,b\n0,1,2,300\n", "line 2"),
            ("class,r,g,b\n0,1,2,3\n1,x,2,3\n", "line 3"),
            ("class,r,g,b\n", "no colours"),
            ("class,r,g,b\n-1,1,2,3\n", "line 2"),
        ];
        for (text, needle) in cases {
            let e = palette_file(text).unwrap_err();
            assert!(e.to_string().contains(needle), "{text:?}: {e}");
        }
    }
}
