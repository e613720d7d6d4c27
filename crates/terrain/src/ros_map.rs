//! The ROS `map_server` format as a class/passability map: a YAML file naming an occupancy image
//! (PGM, or PNG) with its `resolution` (m/pixel), `origin` `[x, y, yaw]` (the pose of the image's
//! lower-left pixel in the world frame), `negate`, `occupied_thresh` and `free_thresh`.
//!
//! Rules (those of `map_server`'s trinary mode, documented in docs/formats.md): a pixel's
//! occupancy is `p = (255 − v)/255` (`p = v/255` with `negate: 1`), `v` the gray value (the mean
//! of the channels of a colour image); `p > occupied_thresh` is [`OCCUPIED`], `p < free_thresh`
//! is [`FREE`], anything between is [`UNKNOWN`]. `mode: trinary` is the only mode accepted.
//!
//! The class grid is the image as it is stored (row 0 at the top), so cell `(x, y)` is pixel
//! `(x, y)` and the cell size is the resolution. Positions convert between the ROS world frame
//! and terrawatt's map frame (origin at the top-left corner of cell (0, 0), y down) with
//! [`RosMap::world_to_map_m`] and [`RosMap::map_to_world_m`].

use std::path::{Path, PathBuf};

use yaml_rust2::{Yaml, YamlLoader};

use crate::{ClassId, Grid, TerrainError};

/// Class of a free pixel.
pub const FREE: ClassId = ClassId(0);
/// Class of an occupied pixel (impassable).
pub const OCCUPIED: ClassId = ClassId(1);
/// Class of a pixel of unknown occupancy.
pub const UNKNOWN: ClassId = ClassId(2);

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
}

impl RosMap {
    /// Map-frame position (m) of a ROS world position.
    pub fn world_to_map_m(&self, wx: f64, wy: f64) -> (f64, f64) {
        let (ox, oy, yaw) = self.origin;
        let (dx, dy) = (wx - ox, wy - oy);
        let (s, c) = yaw.sin_cos();
        // Into the image's own axes (x right, y up from the lower-left corner), then flip y.
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        #[allow(clippy::cast_precision_loss, reason = "image heights are small")]
        let height_m = self.classes.height() as f64 * self.resolution_m;
        (u, height_m - v)
    }

    /// ROS world position of a map-frame position (m).
    pub fn map_to_world_m(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let (ox, oy, yaw) = self.origin;
        #[allow(clippy::cast_precision_loss, reason = "image heights are small")]
        let height_m = self.classes.height() as f64 * self.resolution_m;
        let (u, v) = (x_m, height_m - y_m);
        let (s, c) = yaw.sin_cos();
        (ox + c * u - s * v, oy + s * u + c * v)
    }
}

/// Reads a ROS `map_server` YAML file and the image it names (relative to the YAML's directory).
pub fn read_ros_map(path: &Path) -> Result<RosMap, TerrainError> {
    let bad = |message: String| TerrainError::RosMap { path: path.to_owned(), message };
    let text = std::fs::read_to_string(path).map_err(|source| TerrainError::Io { path: path.to_owned(), source })?;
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
    match &doc["mode"] {
        Yaml::BadValue => {}
        Yaml::String(m) if m == "trinary" => {}
        other => {
            return Err(bad(format!(
                "`mode` {} is not supported; only `trinary` (the default) maps to free/occupied/unknown",
                describe(other)
            )));
        }
    }
    let image_path = path.parent().unwrap_or(Path::new(".")).join(image);
    let bytes = std::fs::read(&image_path).map_err(|source| TerrainError::Io { path: image_path.clone(), source })?;
    let decoded = image::load_from_memory(&bytes)
        .map_err(|e| bad(format!("the image {} cannot be decoded: {e}", image_path.display())))?;
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let gray_only = matches!(decoded.color(), image::ColorType::L8 | image::ColorType::La8);
    let values: Vec<ClassId> = if gray_only {
        decoded.to_luma8().pixels().map(|p| classify(f64::from(p.0[0]), negate, free, occupied)).collect()
    } else {
        decoded
            .to_rgb8()
            .pixels()
            .map(|p| {
                let mean = (f64::from(p.0[0]) + f64::from(p.0[1]) + f64::from(p.0[2])) / 3.0;
                classify(mean, negate, free, occupied)
            })
            .collect()
    };
    let classes = Grid::from_vec(w, h, values)?;
    Ok(RosMap { classes, resolution_m, origin, image: image_path })
}

fn classify(v: f64, negate: bool, free: f64, occupied: f64) -> ClassId {
    let p = if negate { v / 255.0 } else { (255.0 - v) / 255.0 };
    if p > occupied {
        OCCUPIED
    } else if p < free {
        FREE
    } else {
        UNKNOWN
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
