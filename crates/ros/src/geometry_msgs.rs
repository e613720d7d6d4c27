//! `geometry_msgs`: poses in the plane (heading about z) and stamped poses.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::Result;
use crate::placement::GridPlacement;
use crate::std_msgs::write_header;
use terrawatt_terrain::Cell;

/// The `ros2msg` definitions of this package's types.
pub(crate) fn definition(name: &str) -> Option<&'static str> {
    Some(match name {
        "geometry_msgs/msg/PoseStamped" | "geometry_msgs/PoseStamped" => {
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
        }
        "geometry_msgs/Pose" => "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        "geometry_msgs/Point" => "float64 x\nfloat64 y\nfloat64 z\n",
        "geometry_msgs/Quaternion" => "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
        _ => return None,
    })
}

/// Writes a `geometry_msgs/Pose` at `(x, y, 0)` with heading `yaw` (rad) about z.
pub fn write_pose(w: &mut CdrWriter, x: f64, y: f64, yaw: f64) {
    for v in [x, y, 0.0] {
        w.f64(v);
    }
    let (s, c) = (0.5 * yaw).sin_cos();
    for v in [0.0, 0.0, s, c] {
        w.f64(v);
    }
}

/// Reads a `geometry_msgs/Pose` (or a `Transform`: a `Vector3`, then a `Quaternion`) and
/// returns its position's `(x, y)`; `z` and the orientation are read past.
pub fn read_position_xy(r: &mut CdrReader<'_>) -> Result<(f64, f64)> {
    let (x, y) = (r.f64()?, r.f64()?);
    for _ in 0..5 {
        r.f64()?;
    }
    Ok((x, y))
}

/// A `geometry_msgs/msg/PoseStamped` at the centre of `cell`, heading `yaw`.
pub fn pose_stamped(cell: Cell, yaw: f64, frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let mut w = CdrWriter::new();
    write_header(&mut w, nanos, frame_id)?;
    let (x, y) = frame.cell_centre(cell)?;
    write_pose(&mut w, x, y, yaw);
    Ok(w.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_reads_back_its_position() {
        let mut w = CdrWriter::new();
        write_pose(&mut w, 1.5, -2.0, 0.3);
        let b = w.finish();
        let (x, y) = read_position_xy(&mut CdrReader::new(&b).unwrap()).unwrap();
        assert_eq!((x.to_bits(), y.to_bits()), (1.5f64.to_bits(), (-2.0f64).to_bits()));
        // The quaternion of a heading about z: (0, 0, sin(yaw/2), cos(yaw/2)).
        let w_component = f64::from_le_bytes(b[b.len() - 8..].try_into().unwrap());
        assert!((w_component - 0.15f64.cos()).abs() < 1e-15);
    }
}
