//! The ROS `map_server` format as a class/passability map: a YAML file naming an occupancy image
//! (PGM, or PNG) with its `resolution` (m/pixel), `origin` `[x, y, yaw]` (the pose of the image's
//! lower-left pixel in the world frame), `negate`, `occupied_thresh` and `free_thresh`.
//!
//! Rules (those of Nav2's `map_server`, `map_io.cpp`, documented in docs/formats.md): a
//! pixel's shade is `v/255`, `v` the mean of its gray (or R, G, B) samples — in `trinary` mode
//! with the alpha channel averaged in as well, as map_server does; its occupancy is
//! `p = 1 − shade` (`p = shade` with `negate: 1`).
//! - `mode: trinary` (the default): `p > occupied_thresh` is [`OCCUPIED`], `p < free_thresh` is
//!   [`FREE`], anything between is [`UNKNOWN`].
//! - `mode: scale`: a pixel that is not opaque is unknown; `p > occupied_thresh` is 100,
//!   `p < free_thresh` is 0, between is `rint((p − free)/(occupied − free) · 100)`.
//! - `mode: raw`: `round(shade · 255)`, the stored value; 0–100 is that value, above is unknown.
//!
//! In `scale` and `raw` modes the class id is the `OccupancyGrid` value map_server publishes:
//! 0–100, and [`SCALED_UNKNOWN`] (255, the byte of ROS's −1) for unknown.
//!
//! The YAML is read with `yaml-rust2`; a map file is a flat mapping, so anchors and aliases
//! (which expand exponentially: "billion laughs") are refused, and so is a file over 1 MiB.
//!
//! The class grid is the image as it is stored (row 0 at the top), so cell `(x, y)` is pixel
//! `(x, y)` and the cell size is the resolution. Positions convert between the ROS world frame
//! and terrawatt's map frame (origin at the top-left corner of cell (0, 0), y down) through
//! [`RosMap::frame`], one transform for both directions.

use std::path::{Path, PathBuf};

use yaml_rust2::{Yaml, YamlLoader};

use crate::{ClassId, Grid, TerrainError};

/// Class of a free pixel.
pub const FREE: ClassId = ClassId(0);
/// Class of an occupied pixel (impassable).
pub const OCCUPIED: ClassId = ClassId(1);
/// Class of a pixel of unknown occupancy.
pub const UNKNOWN: ClassId = ClassId(2);

/// Class of an unknown pixel in `scale` and `raw` modes (ROS's −1 as an unsigned byte).
pub const SCALED_UNKNOWN: ClassId = ClassId(255);

/// How map_server turns pixels into occupancy (the YAML's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RosMapMode {
    /// Free, occupied, unknown: classes [`FREE`], [`OCCUPIED`], [`UNKNOWN`].
    Trinary,
    /// Occupancy 0–100 scaled between the thresholds; class = the value, [`SCALED_UNKNOWN`].
    Scale,
    /// The stored value 0–100; class = the value, [`SCALED_UNKNOWN`] above 100.
    Raw,
}

/// A ROS map read from its YAML file.
#[derive(Debug, Clone, PartialEq)]
pub struct RosMap {
    /// Per pixel: [`FREE`], [`OCCUPIED`] or [`UNKNOWN`].
    pub classes: Grid<ClassId>,
    /// Metres per pixel (the cell size).
    pub resolution_m: f64,
    /// World pose `(x, y, yaw)` of the lower-left corner of the lower-left pixel (m, m, rad).
    pub origin: (f64, f64, f64),
    /// The image file the YAML names.
    pub image: PathBuf,
    /// The YAML's `mode`.
    pub mode: RosMapMode,
}

impl RosMap {
    /// The map frame's placement in the ROS world frame (`world_from_map` from the origin and
    /// yaw; its inverse for world → map).
    pub fn frame(&self) -> Result<crate::MapFrame, TerrainError> {
        #[allow(clippy::cast_precision_loss, reason = "image heights are small")]
        let height_m = self.classes.height() as f64 * self.resolution_m;
        crate::MapFrame::ros(self.origin, height_m)
    }
}

/// A map_server map in `mode: raw` (docs/ros2.md): the YAML text naming `image_name` (beside
/// it), and the 8-bit binary PGM of `values` — the `OccupancyGrid` values map_server will
/// publish, `0..=100`, or 255 for unknown (−1) — row 0 at the top, as map_server stores the
/// image's top row last in the grid. `origin` is the world pose `(x, y, yaw)` of the lower-left
/// corner of the lower-left pixel. Written by `image`'s PNM encoder; read back by
/// [`read_ros_map`] (and by Nav2's map_server, which ignores the thresholds in raw mode but
/// requires them).
pub fn raw_map_files(
    values: &Grid<u8>,
    image_name: &str,
    resolution_m: f64,
    origin: (f64, f64, f64),
) -> Result<(String, Vec<u8>), TerrainError> {
    let bad = |message: String| TerrainError::RosMap { path: PathBuf::from(image_name), message };
    if !(resolution_m.is_finite() && resolution_m > 0.0) {
        return Err(bad(format!("the resolution must be a positive number of metres, got {resolution_m}")));
    }
    if ![origin.0, origin.1, origin.2].iter().all(|v| v.is_finite()) {
        return Err(bad(format!("the origin must be finite, got {origin:?}")));
    }
    if image_name.is_empty() || image_name.contains(['\n', '"', '\\']) {
        return Err(bad("the image name must be a plain file name".into()));
    }
    let (w, h) = values.shape();
    let (w32, h32) = (u32::try_from(w), u32::try_from(h));
    let (Ok(w32), Ok(h32)) = (w32, h32) else {
        return Err(bad(format!("a {w}×{h} map is too large for an image")));
    };
    use image::ImageEncoder as _;
    let mut pgm = Vec::new();
    image::codecs::pnm::PnmEncoder::new(&mut pgm)
        .with_subtype(image::codecs::pnm::PnmSubtype::Graymap(image::codecs::pnm::SampleEncoding::Binary))
        .write_image(values.as_slice(), w32, h32, image::ExtendedColorType::L8)
        .map_err(|e| bad(format!("encoding the PGM: {e}")))?;
    let yaml = format!(
        "image: \"{image_name}\"\nmode: raw\nresolution: {resolution_m:?}\norigin: [{:?}, {:?}, {:?}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
        origin.0, origin.1, origin.2
    );
    Ok((yaml, pgm))
}

/// Reads a ROS `map_server` YAML file and the image it names (relative to the YAML's directory).
pub fn read_ros_map(path: &Path) -> Result<RosMap, TerrainError> {
    let bad = |message: String| TerrainError::RosMap { path: path.to_owned(), message };
    let bytes = std::fs::read(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
    if bytes.len() > 1 << 20 {
        return Err(bad(format!("the file is {} bytes; a map YAML is a few lines (at most 1 MiB)", bytes.len())));
    }
    let text = String::from_utf8(bytes).map_err(|_| bad("the file is not UTF-8 text".into()))?;
    let mut parser = yaml_rust2::parser::Parser::new_from_str(&text);
    loop {
        match parser.next_token() {
            Ok((yaml_rust2::Event::StreamEnd, _)) => break,
            Ok((yaml_rust2::Event::Alias(_), mark)) => {
                return Err(bad(format!(
                    "line {}: YAML aliases (*name) are not accepted in a map file (they can expand without bound)",
                    mark.line()
                )));
            }
            Ok(_) => {}
            Err(e) => return Err(bad(format!("not valid YAML: {e}"))),
        }
    }
    let docs = YamlLoader::load_from_str(&text).map_err(|e| bad(format!("not valid YAML: {e}")))?;
    let doc = match docs.as_slice() {
        [d] if d.is_hash() => d,
        [] => return Err(bad("the file is empty; a map needs `image`, `resolution` and `origin`".into())),
        [_] => return Err(bad("the document is not a mapping of keys to values".into())),
        _ => return Err(bad(format!("{} YAML documents; a map file holds one", docs.len()))),
    };
    let number = |key: &str, v: &Yaml| -> Result<f64, TerrainError> {
        #[allow(clippy::cast_precision_loss, reason = "YAML integers in map files are small")]
        let x = v.as_f64().or_else(|| v.as_i64().map(|i| i as f64));
        match x {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(bad(format!("`{key}` must be a finite number, got {}", describe(v)))),
        }
    };
    let required = |key: &str| -> Result<&Yaml, TerrainError> {
        let v = &doc[key];
        if v.is_badvalue() { Err(bad(format!("the key `{key}` is missing"))) } else { Ok(v) }
    };
    let optional = |key: &str, default: f64| -> Result<f64, TerrainError> {
        let v = &doc[key];
        if v.is_badvalue() { Ok(default) } else { number(key, v) }
    };
    let image = required("image")?
        .as_str()
        .ok_or_else(|| bad(format!("`image` must be a file name, got {}", describe(&doc["image"]))))?;
    let resolution_m = number("resolution", required("resolution")?)?;
    if resolution_m <= 0.0 {
        return Err(bad(format!("`resolution` must be > 0 m/pixel, got {resolution_m}")));
    }
    let origin_v = required("origin")?;
    let origin = match origin_v.as_vec().map(Vec::as_slice) {
        Some([x, y, yaw]) => (number("origin[0]", x)?, number("origin[1]", y)?, number("origin[2]", yaw)?),
        _ => return Err(bad(format!("`origin` must be a list [x, y, yaw], got {}", describe(origin_v)))),
    };
    let negate = match &doc["negate"] {
        Yaml::BadValue => false,
        Yaml::Integer(0) | Yaml::Boolean(false) => false,
        Yaml::Integer(1) | Yaml::Boolean(true) => true,
        other => return Err(bad(format!("`negate` must be 0 or 1, got {}", describe(other)))),
    };
    let occupied = optional("occupied_thresh", 0.65)?;
    let free = optional("free_thresh", 0.196)?;
    if !(0.0..=1.0).contains(&free) || !(0.0..=1.0).contains(&occupied) || free > occupied {
        return Err(bad(format!(
            "thresholds must satisfy 0 <= free_thresh <= occupied_thresh <= 1, got free_thresh {free}, occupied_thresh {occupied}"
        )));
    }
    let mode = match &doc["mode"] {
        Yaml::BadValue => RosMapMode::Trinary,
        Yaml::String(m) if m == "trinary" => RosMapMode::Trinary,
        Yaml::String(m) if m == "scale" => RosMapMode::Scale,
        Yaml::String(m) if m == "raw" => RosMapMode::Raw,
        other => {
            return Err(bad(format!("`mode` {} is not one of trinary, scale, raw", describe(other))));
        }
    };
    let image_path = path.parent().unwrap_or(Path::new(".")).join(image);
    let bytes = std::fs::read(&image_path).map_err(|source| TerrainError::Io { path: image_path.clone(), source })?;
    let decoded = image::load_from_memory(&bytes).map_err(|e| {
        bad(format!("the image {} cannot be decoded: {}", image_path.display(), crate::png::decoder_message(&e)))
    })?;
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    crate::limits::check_cells(&image_path, w as u64, h as u64)?;
    let has_alpha = decoded.color().has_alpha();
    let rule = Thresholds { negate, free, occupied, mode };
    let values: Vec<ClassId> = decoded
        .to_rgba8()
        .pixels()
        .map(|p| {
            let [r, g, b, a] = p.0.map(f64::from);
            // map_server averages the colour samples, and in trinary mode the alpha as well.
            let mean = if has_alpha && mode == RosMapMode::Trinary { (r + g + b + a) / 4.0 } else { (r + g + b) / 3.0 };
            rule.classify(mean / 255.0, has_alpha && p.0[3] != 255)
        })
        .collect();
    let classes = Grid::from_vec(w, h, values)?;
    Ok(RosMap { classes, resolution_m, origin, image: image_path, mode })
}

/// map_server's thresholds and mode.
struct Thresholds {
    negate: bool,
    free: f64,
    occupied: f64,
    mode: RosMapMode,
}

impl Thresholds {
    /// The class of a pixel of brightness `shade` in [0, 1] (`translucent`: alpha below opaque).
    fn classify(&self, shade: f64, translucent: bool) -> ClassId {
        let p = if self.negate { shade } else { 1.0 - shade };
        match self.mode {
            RosMapMode::Trinary => {
                if p > self.occupied {
                    OCCUPIED
                } else if p < self.free {
                    FREE
                } else {
                    UNKNOWN
                }
            }
            RosMapMode::Scale => {
                if translucent {
                    SCALED_UNKNOWN
                } else if p > self.occupied {
                    ClassId(100)
                } else if p < self.free {
                    ClassId(0)
                } else {
                    // In [0, 100] by the two tests above.
                    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "in 0..=100")]
                    let v = ((p - self.free) / (self.occupied - self.free) * 100.0).round_ties_even() as u16;
                    ClassId(v.min(100))
                }
            }
            RosMapMode::Raw => {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "in 0..=255")]
                let v = (shade * 255.0).round() as u16;
                if v <= 100 { ClassId(v) } else { SCALED_UNKNOWN }
            }
        }
    }
}

fn describe(v: &Yaml) -> String {
    match v {
        Yaml::Real(s) | Yaml::String(s) => format!("{s:?}"),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Array(a) => format!("a list of {}", a.len()),
        Yaml::Hash(_) => "a mapping".into(),
        Yaml::Null => "nothing (null)".into(),
        _ => "an unsupported value".into(),
    }
}
