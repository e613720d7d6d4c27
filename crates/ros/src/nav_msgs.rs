//! `nav_msgs`: occupancy grids (the energy map as Nav2's static layer reads it), paths, and
//! the odometry a robot's pose may come from.

use terrawatt_terrain::{Cell, Grid};

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::{Result, u32_of};
use crate::geometry_msgs::{read_position_xy, write_pose};
use crate::placement::GridPlacement;
use crate::std_msgs::{read_header, write_header, write_time};

/// The `ros2msg` definitions of this package's types.
pub(crate) fn definition(name: &str) -> Option<&'static str> {
    Some(match name {
        "nav_msgs/msg/OccupancyGrid" => "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data\n",
        "nav_msgs/msg/Path" => "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        "nav_msgs/MapMetaData" => {
            "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"
        }
        _ => return None,
    })
}

/// A `nav_msgs/msg/OccupancyGrid` of `values` (0–100; anything above is unknown, −1), row 0 of
/// the message the map's bottom row.
pub fn occupancy_grid(values: &Grid<u8>, frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let (w, h) = values.shape();
    let mut c = CdrWriter::new();
    write_header(&mut c, nanos, frame_id)?;
    write_time(&mut c, nanos)?;
    #[allow(clippy::cast_possible_truncation, reason = "OccupancyGrid's resolution is a float32")]
    c.f32(frame.resolution_m as f32);
    c.u32(u32_of(w, "map width")?);
    c.u32(u32_of(h, "map height")?);
    write_pose(&mut c, frame.origin.0, frame.origin.1, frame.origin.2);
    let mut data = Vec::with_capacity(w * h);
    for y in (0..h).rev() {
        data.extend(values.row(y).iter().map(|&v| i8::try_from(v).ok().filter(|&v| v <= 100).unwrap_or(-1)));
    }
    c.i8_sequence(&data)?;
    Ok(c.finish())
}

/// The heading at each of `points`: towards the next point, the last one along its incoming
/// move (0 for a single point).
pub fn headings(points: &[(f64, f64)]) -> Vec<f64> {
    (0..points.len())
        .map(|i| {
            let (a, b) = match (i.checked_sub(1), points.get(i + 1)) {
                (_, Some(&next)) => (points[i], next),
                (Some(prev), None) => (points[prev], points[i]),
                (None, None) => return 0.0,
            };
            (b.1 - a.1).atan2(b.0 - a.0)
        })
        .collect()
}

/// A `nav_msgs/msg/Path` through the centres of `cells`, each pose heading to the next cell.
pub fn path(cells: &[Cell], frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let mut c = CdrWriter::new();
    write_header(&mut c, nanos, frame_id)?;
    c.len(cells.len())?;
    let points = frame.cell_centres(cells)?;
    for (&(x, y), yaw) in points.iter().zip(headings(&points)) {
        write_header(&mut c, nanos, frame_id)?;
        write_pose(&mut c, x, y, yaw);
    }
    Ok(c.finish())
}

/// Reads the header stamp (ns) and the position's `(x, y)` of a `nav_msgs/msg/Odometry`
/// (`odometry == true`, whose child frame id follows the header) or of a
/// `geometry_msgs/msg/PoseStamped`.
pub fn read_stamped_position(r: &mut CdrReader<'_>, odometry: bool) -> Result<(u64, (f64, f64))> {
    let (stamp, _frame) = read_header(r)?;
    if odometry {
        let _child = r.string()?;
    }
    Ok((stamp, read_position_xy(r)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_point_to_the_next_point_and_the_last_along_its_move() {
        let h = headings(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]);
        assert_eq!(h.len(), 3);
        assert!(h[0].abs() < 1e-15);
        assert!((h[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((h[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(headings(&[(3.0, 4.0)]), vec![0.0]);
    }
}
