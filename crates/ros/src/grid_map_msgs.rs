//! `grid_map_msgs`: several float layers over one map, as `grid_map_ros` converts them.

use terrawatt_terrain::{Cell, Grid};

use crate::cdr::CdrWriter;
use crate::error::{Error, Result, u32_of};
use crate::geometry_msgs::write_pose;
use crate::placement::GridPlacement;
use crate::std_msgs::write_header;

/// The `ros2msg` definitions of this package's types.
pub(crate) fn definition(name: &str) -> Option<&'static str> {
    Some(match name {
        "grid_map_msgs/msg/GridMap" => {
            "std_msgs/Header header\ngrid_map_msgs/GridMapInfo info\nstring[] layers\nstring[] basic_layers\nstd_msgs/Float32MultiArray[] data\nuint16 outer_start_index\nuint16 inner_start_index\n"
        }
        "grid_map_msgs/GridMapInfo" => {
            "float64 resolution\nfloat64 length_x\nfloat64 length_y\ngeometry_msgs/Pose pose\n"
        }
        _ => return None,
    })
}

/// A `grid_map_msgs/msg/GridMap` with one float layer per `(name, grid)` (NaN where a layer
/// has no value, grid_map's convention), in grid_map's layout: the pose is the map's centre;
/// the matrix has one row per cell along the map's x axis and one column per cell along its y,
/// index `(0, 0)` the cell of largest x and y, so terrawatt's cell `(cx, cy)` is
/// `(W − 1 − cx, cy)`; each layer a column-major `Float32MultiArray` with dimensions
/// `column_index` (size H, stride W·H) and `row_index` (size W, stride W), as
/// `grid_map_ros`'s converter writes them.
pub fn grid_map(layers: &[(&str, &Grid<f64>)], frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let Some((_, first)) = layers.first() else {
        return Err(Error::GridMapLayers("a grid map needs at least one layer"));
    };
    let (w, h) = first.shape();
    if layers.iter().any(|(_, g)| g.shape() != (w, h)) {
        return Err(Error::GridMapLayers("every layer of a grid map must have the same shape"));
    }
    let mut c = CdrWriter::new();
    write_header(&mut c, nanos, frame_id)?;
    #[allow(clippy::cast_precision_loss, reason = "map sizes are far below 2^52")]
    let (lx, ly) = (w as f64 * frame.resolution_m, h as f64 * frame.resolution_m);
    c.f64(frame.resolution_m);
    c.f64(lx);
    c.f64(ly);
    let (ox, oy, yaw) = frame.origin;
    let (s, co) = yaw.sin_cos();
    let (u, v) = (0.5 * lx, 0.5 * ly);
    write_pose(&mut c, ox + co * u - s * v, oy + s * u + co * v, yaw);
    c.len(layers.len())?;
    for (name, _) in layers {
        c.string(name)?;
    }
    c.len(0)?;
    c.len(layers.len())?;
    let (w32, h32) = (u32_of(w, "map width")?, u32_of(h, "map height")?);
    let cells = u32_of(w * h, "map size")?;
    for (_, g) in layers {
        c.len(2)?;
        c.string("column_index")?;
        c.u32(h32);
        c.u32(cells);
        c.string("row_index")?;
        c.u32(w32);
        c.u32(w32);
        c.u32(0);
        c.len(w * h)?;
        for cy in 0..h {
            for i in 0..w {
                #[allow(clippy::cast_possible_truncation, reason = "grid_map layers are float32")]
                c.f32(g[Cell::new(w - 1 - i, cy)] as f32);
            }
        }
    }
    c.u16(0);
    c.u16(0);
    Ok(c.finish())
}
