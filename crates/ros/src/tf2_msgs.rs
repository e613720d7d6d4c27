//! `tf2_msgs`: the transforms on `/tf` and `/tf_static`.

use crate::cdr::CdrReader;
use crate::error::Result;
use crate::geometry_msgs::read_position_xy;
use crate::std_msgs::read_header;

/// One `geometry_msgs/TransformStamped` of a `tf2_msgs/msg/TFMessage`, in the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    /// The header's stamp, ns since the epoch.
    pub stamp_ns: u64,
    /// The parent frame (`header.frame_id`).
    pub parent: String,
    /// The child frame.
    pub child: String,
    /// The translation's x, m.
    pub x_m: f64,
    /// The translation's y, m.
    pub y_m: f64,
}

/// Reads every transform of a `tf2_msgs/msg/TFMessage`.
pub fn read_tf_message(r: &mut CdrReader<'_>) -> Result<Vec<Transform>> {
    let n = r.u32()?;
    // Not `with_capacity(n)`: the count is the sender's word, the reads below are bounded.
    let mut out = Vec::new();
    for _ in 0..n {
        let (stamp_ns, parent) = read_header(r)?;
        let child = r.string()?;
        let (x_m, y_m) = read_position_xy(r)?;
        out.push(Transform { stamp_ns, parent, child, x_m, y_m });
    }
    Ok(out)
}
