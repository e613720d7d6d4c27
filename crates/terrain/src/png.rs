//! Class masks from PNG images, and the palette file that maps RGB colours to class ids.
//!
//! PNG modes (Pillow's names in brackets), decoded with the `png` crate without any expansion:
//! - grayscale of 1, 2, 4, 8 or 16 bits, with or without alpha (`1`, `L`, `LA`, `I;16`), and no
//!   palette file: the stored sample is the class id (a 1-bit mask is classes 0 and 1).
//! - indexed (`P`, the Pascal VOC / ADE20K / Cityscapes convention) and no palette file: the
//!   index is the class id, whatever colours the PNG's own palette shows.
//! - RGB or RGBA of 8 bits (`RGB`, `RGBA`, a segmentation network's colour output) needs a
//!   palette file; alpha is ignored; every pixel's colour must be listed in it.
//! - With a palette file, every 8-bit-or-less mode is looked up by the colour a viewer shows:
//!   a gray value `v` as `(v, v, v)` (scaled to 8 bits), an index as its PLTE colour. 16-bit
//!   modes with a palette file are refused.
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
    pub fn new(entries: Vec<PaletteEntry>) -> Result<Self, TerrainError> {
        let mut by_colour = HashMap::new();
        for e in &entries {
            let rgb = [e.r, e.g, e.b];
            if let Some(previous) = by_colour.insert(rgb, e.class)
                && previous != e.class
            {
                return Err(TerrainError::PaletteConflict { rgb, first: previous, second: e.class });
            }
        }
        Ok(Self { entries, by_colour })
    }

    /// Reads a palette CSV file (header `class,r,g,b`, optional `name`).
    pub fn read(path: &Path) -> Result<Self, TerrainError> {
        let bad = |line: u64, message: String| TerrainError::Palette { path: path.to_owned(), line, message };
        let mut rdr =
            csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_path(path).map_err(|e| {
                let message = e.to_string();
                match e.into_kind() {
                    csv::ErrorKind::Io(source) => TerrainError::Io { path: path.to_owned(), source },
                    _ => bad(0, message),
                }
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
        Self::new(entries).map_err(|e| bad(0, e.to_string()))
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
    use png::{BitDepth, ColorType};
    let png_error = |e: png::DecodingError| TerrainError::Png { path: path.to_owned(), message: decoder_message(&e) };
    let colour_error = |message: String| TerrainError::PngColour { path: path.to_owned(), message };
    let budget = usize::try_from(crate::limits::max_cells().saturating_mul(8)).unwrap_or(usize::MAX);
    let mut dec =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: budget.max(64 << 20) });
    dec.set_transformations(png::Transformations::IDENTITY);
    let mut reader = dec.read_info().map_err(png_error)?;
    let (colour, depth, plte) = {
        let info = reader.info();
        crate::limits::check_cells(path, u64::from(info.width), u64::from(info.height))?;
        (info.color_type, info.bit_depth, info.palette.as_ref().map(|p| p.to_vec()))
    };
    let mut buf = vec![0u8; reader.output_buffer_size().ok_or_else(|| colour_error("the image is too large".into()))?];
    let frame = reader.next_frame(&mut buf).map_err(png_error)?;
    let (width, height) = (frame.width as usize, frame.height as usize);
    let bits = depth as usize;
    let channels = match colour {
        ColorType::Grayscale | ColorType::Indexed => 1,
        ColorType::GrayscaleAlpha => 2,
        ColorType::Rgb => 3,
        ColorType::Rgba => 4,
    };
    // Sample `ch` of pixel `x` in row `y`, as stored.
    let sample = |x: usize, y: usize, ch: usize| -> u16 {
        let row = &buf[y * frame.line_size..(y + 1) * frame.line_size];
        let i = x * channels + ch;
        match depth {
            BitDepth::Sixteen => u16::from_be_bytes([row[2 * i], row[2 * i + 1]]),
            BitDepth::Eight => u16::from(row[i]),
            _ => {
                let bit = i * bits;
                let shift = 8 - bits - bit % 8;
                u16::from((row[bit / 8] >> shift) & ((1u8 << bits) - 1))
            }
        }
    };
    let pixels = || (0..height).flat_map(move |y| (0..width).map(move |x| (x, y)));
    let name = |c: ColorType| match c {
        ColorType::Grayscale => "grayscale",
        ColorType::GrayscaleAlpha => "grayscale with alpha",
        ColorType::Indexed => "indexed (palette)",
        ColorType::Rgb => "RGB",
        ColorType::Rgba => "RGBA",
    };
    let cells: Vec<ClassId> = match (palette, colour) {
        (None, ColorType::Grayscale | ColorType::GrayscaleAlpha | ColorType::Indexed) => {
            pixels().map(|(x, y)| ClassId(sample(x, y, 0))).collect()
        }
        (None, _) => {
            return Err(colour_error(format!(
                "the PNG is {} ({bits} bits per channel); a class mask without a palette file must be grayscale or indexed \
                 (pixel value = class id). Give a palette file (--palette, CSV class,r,g,b) to read an RGB segmentation",
                name(colour)
            )));
        }
        (Some(_), _) if depth == BitDepth::Sixteen => {
            return Err(colour_error(format!(
                "the PNG is {} with 16 bits per channel; a palette maps 8-bit colours, so save the mask with 8 bits per channel",
                name(colour)
            )));
        }
        (Some(palette), _) => {
            let scale = 255 / ((1u16 << bits) - 1);
            let plte = plte.unwrap_or_default();
            let colour_at = |x: usize, y: usize| -> [u8; 3] {
                let s = |ch| u8::try_from(sample(x, y, ch)).unwrap_or(u8::MAX);
                match colour {
                    ColorType::Grayscale | ColorType::GrayscaleAlpha => {
                        let v = u8::try_from(sample(x, y, 0) * scale).unwrap_or(u8::MAX);
                        [v, v, v]
                    }
                    ColorType::Indexed => {
                        let i = 3 * usize::from(sample(x, y, 0));
                        plte.get(i..i + 3).map_or([0, 0, 0], |c| [c[0], c[1], c[2]])
                    }
                    ColorType::Rgb | ColorType::Rgba => [s(0), s(1), s(2)],
                }
            };
            lookup_colours(pixels().map(|(x, y)| (x, y, colour_at(x, y))), width * height, palette, path)?
        }
    };
    Grid::from_vec(width, height, cells)
}

/// A decoder's message with the `png` crate's Debug-formatted chunk types
/// (`ChunkType { type: IHDR, critical: true, … }`) shortened to their names (`IHDR`).
pub(crate) fn decoder_message(e: &dyn std::fmt::Display) -> String {
    let mut s = e.to_string();
    while let Some(i) = s.find("ChunkType { type: ") {
        let name_start = i + "ChunkType { type: ".len();
        let name_end = s[name_start..].find([',', ' ', '}']).map_or(s.len(), |j| name_start + j);
        let end = s[i..].find('}').map_or(s.len(), |j| i + j + 1);
        let name = s[name_start..name_end].to_owned();
        s.replace_range(i..end, &name);
    }
    s
}

fn lookup_colours(
    pixels: impl Iterator<Item = (usize, usize, [u8; 3])>,
    n: usize,
    palette: &Palette,
    path: &Path,
) -> Result<Vec<ClassId>, TerrainError> {
    let mut cells = Vec::with_capacity(n);
    let mut first_unknown: Option<(usize, usize, [u8; 3])> = None;
    let mut unknown = 0usize;
    for (x, y, rgb) in pixels {
        match palette.class_of(rgb) {
            Some(class) => cells.push(class),
            None => {
                unknown += 1;
                first_unknown.get_or_insert((x, y, rgb));
                cells.push(ClassId(0));
            }
        }
    }
    match first_unknown {
        None => Ok(cells),
        Some((x, y, rgb)) => Err(TerrainError::UnknownColour { path: PathBuf::from(path), x, y, rgb, count: unknown }),
    }
}

/// Reads a class map from a CSV grid, a PNG mask, a ROS map or a numpy array, chosen by the
/// file extension (case-insensitive: `.png` is a PNG, `.yaml`/`.yml` a ROS `map_server` map
/// whose classes are [`crate::ros_map::FREE`], `OCCUPIED` and `UNKNOWN`; `.npy` an array of any
/// integer dtype, `.npz` its member `classes`; anything else is read as CSV).
pub fn read_class_map(path: &Path, palette: Option<&Palette>) -> Result<Grid<ClassId>, TerrainError> {
    let ext = |e: &str| path.extension().is_some_and(|x| x.eq_ignore_ascii_case(e));
    if ext("png") {
        read_class_png(path, palette)
    } else if ext("yaml") || ext("yml") {
        Ok(crate::read_ros_map(path)?.classes)
    } else {
        crate::read_grid(path, crate::CLASS_RULE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use image::DynamicImage;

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

    /// A PNG written with the `png` crate's encoder in any mode.
    fn encode(
        w: u32,
        h: u32,
        colour: png::ColorType,
        depth: png::BitDepth,
        plte: Option<&[u8]>,
        data: &[u8],
    ) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(colour);
            enc.set_depth(depth);
            if let Some(p) = plte {
                enc.set_palette(p.to_vec());
            }
            let mut wr = enc.write_header().unwrap();
            wr.write_image_data(data).unwrap();
        }
        out
    }

    fn classes(bytes: &[u8], palette: Option<&Palette>) -> Vec<u16> {
        decode_class_png(bytes, Path::new("m.png"), palette).unwrap().as_slice().iter().map(|c| c.0).collect()
    }

    #[test]
    fn one_bit_masks_are_zero_and_one() {
        // Pillow mode "1": 1 bit per pixel, packed MSB first; 10 pixels need 2 bytes per row.
        let bytes = encode(10, 1, png::ColorType::Grayscale, png::BitDepth::One, None, &[0b1010_0000, 0b0100_0000]);
        assert_eq!(classes(&bytes, None), vec![1, 0, 1, 0, 0, 0, 0, 0, 0, 1]);
        let bytes = encode(3, 1, png::ColorType::Grayscale, png::BitDepth::Four, None, &[0x3f, 0x20]);
        assert_eq!(classes(&bytes, None), vec![3, 15, 2]);
    }

    #[test]
    fn indexed_pngs_read_the_index_as_class() {
        // Pascal VOC style: index 0 background, 1 aeroplane… shown with colours from PLTE.
        let plte = [0, 0, 0, 128, 0, 0, 0, 128, 0];
        let bytes = encode(3, 1, png::ColorType::Indexed, png::BitDepth::Eight, Some(&plte), &[2, 0, 1]);
        assert_eq!(classes(&bytes, None), vec![2, 0, 1]);
        // With a palette file the PLTE colour is looked up instead.
        let p = Palette::new(vec![
            PaletteEntry { class: ClassId(7), name: None, r: 128, g: 0, b: 0 },
            PaletteEntry { class: ClassId(9), name: None, r: 0, g: 128, b: 0 },
            PaletteEntry { class: ClassId(4), name: None, r: 0, g: 0, b: 0 },
        ])
        .unwrap();
        assert_eq!(classes(&bytes, Some(&p)), vec![9, 4, 7]);
        let bytes = encode(4, 1, png::ColorType::Indexed, png::BitDepth::Two, Some(&plte), &[0b0001_1000]);
        assert_eq!(classes(&bytes, None), vec![0, 1, 2, 0]);
    }

    #[test]
    fn sixteen_bit_gray_is_the_stored_value() {
        let bytes = encode(2, 1, png::ColorType::Grayscale, png::BitDepth::Sixteen, None, &[0x01, 0x02, 0xff, 0xff]);
        assert_eq!(classes(&bytes, None), vec![258, 65535]);
    }

    #[test]
    fn chunk_types_are_named_not_debug_printed() {
        let m = decoder_message(&"Chunk length wrong: ChunkType { type: IHDR, critical: true, private: false }");
        assert_eq!(m, "Chunk length wrong: IHDR");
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
        assert!(matches!(e, TerrainError::PaletteConflict { rgb: [1, 1, 1], first: ClassId(0), second: ClassId(1) }));
        let e = e.to_string();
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
