//! The map frame and the world frames it is placed in.
//!
//! The **map frame** is the frame of every position in this workspace: metres from the top-left
//! corner of cell (0, 0), `x` along the columns, `y` down along the rows (cell `(x, y)` has its
//! centre at `((x + ½)·s, (y + ½)·s)` for cells of side `s`). A [`MapFrame`] is the affine
//! transform `world_from_map` into a world frame — a ROS map's world frame (from its origin and
//! yaw), or a GeoTIFF's CRS (from its tiepoint and pixel scale, or its ModelTransformationTag,
//! rotated rasters included) — with its inverse `map_from_world` computed once from it, so the
//! two directions cannot drift apart.

use nalgebra::{Matrix3, Point2};

use crate::TerrainError;

/// A position in metres (in the map frame unless said otherwise).
pub type Point = Point2<f64>;

/// The transform `world_from_map` between the map frame and a world frame, and its inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapFrame {
    world_from_map: Matrix3<f64>,
    map_from_world: Matrix3<f64>,
}

impl MapFrame {
    /// A frame from the matrix of `world_from_map` (homogeneous, last row `0 0 1`): finite,
    /// affine and invertible, else [`TerrainError::BadFrame`].
    pub fn from_world_from_map(world_from_map: Matrix3<f64>) -> Result<Self, TerrainError> {
        let bad = |what: &'static str| TerrainError::BadFrame { what };
        if !world_from_map.iter().all(|v| v.is_finite()) {
            return Err(bad("its entries must be finite"));
        }
        #[allow(clippy::float_cmp, reason = "an affine transform has exactly 0 0 1 in its last row")]
        if world_from_map.row(2).iter().copied().ne([0.0, 0.0, 1.0]) {
            return Err(bad("it must be affine (last row 0 0 1)"));
        }
        let linear = world_from_map.fixed_view::<2, 2>(0, 0);
        let scale = linear.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if linear.determinant().abs() <= 1e-12 * scale * scale {
            return Err(bad("it must be invertible (its axes are parallel or zero)"));
        }
        let map_from_world = world_from_map.try_inverse().ok_or(bad("it must be invertible"))?;
        Ok(Self { world_from_map, map_from_world })
    }

    /// The frame of a ROS `map_server` map: `origin` is the world pose `(x, y, yaw)` of the
    /// lower-left corner of the image's lower-left pixel, `height_m` the image's height in
    /// metres (map-frame `y` runs down from the top row, the image's own `v` up from the bottom).
    pub fn ros(origin: (f64, f64, f64), height_m: f64) -> Result<Self, TerrainError> {
        let (ox, oy, yaw) = origin;
        let (s, c) = yaw.sin_cos();
        // world = o + R(yaw)·(x, H − y).
        Self::from_world_from_map(Matrix3::new(c, s, ox - s * height_m, s, -c, oy + c * height_m, 0.0, 0.0, 1.0))
    }

    /// The frame of a raster whose pixel `(i, j)` (column, row; `(0, 0)` the top-left corner of
    /// the top-left pixel) lies at `(a·i + b·j + d, e·i + f·j + h)` in the world, on a grid of
    /// `cell_size_m` cells (pixel = map-frame metres / cell size). `[a, b, d, e, f, h]` is a
    /// GeoTIFF's ModelTransformationTag's first two rows (GDAL's geotransform, reordered).
    pub fn raster(pixel_to_world: [f64; 6], cell_size_m: f64) -> Result<Self, TerrainError> {
        let cell_size_m = crate::check_cell_size(cell_size_m)?;
        let [a, b, d, e, f, h] = pixel_to_world;
        let k = cell_size_m.recip();
        Self::from_world_from_map(Matrix3::new(a * k, b * k, d, e * k, f * k, h, 0.0, 0.0, 1.0))
    }

    /// The matrix of `world_from_map`.
    pub fn world_from_map(&self) -> &Matrix3<f64> {
        &self.world_from_map
    }

    /// The matrix of `map_from_world`, its inverse.
    pub fn map_from_world(&self) -> &Matrix3<f64> {
        &self.map_from_world
    }

    /// A map-frame point in the world frame.
    pub fn to_world(&self, p: Point) -> Point {
        self.world_from_map.transform_point(&p)
    }

    /// A world point in the map frame.
    pub fn to_map(&self, p: Point) -> Point {
        self.map_from_world.transform_point(&p)
    }

    /// The world length of one map-frame metre along `x` and along `y` (1 and 1 for a frame
    /// in metres; a CRS in other units gives other values).
    pub fn scale(&self) -> (f64, f64) {
        let m = &self.world_from_map;
        (m[(0, 0)].hypot(m[(1, 0)]), m[(0, 1)].hypot(m[(1, 1)]))
    }

    /// Whether the map frame's axes stay perpendicular in the world (no shear), within `1e-9`
    /// of their lengths.
    pub fn is_orthogonal(&self) -> bool {
        let m = &self.world_from_map;
        let (sx, sy) = self.scale();
        (m[(0, 0)] * m[(0, 1)] + m[(1, 0)] * m[(1, 1)]).abs() <= 1e-9 * sx * sy
    }
}
