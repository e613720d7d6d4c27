//! ROS 2 messages in MCAP files for Foxglove, rerun and ROS tools (docs/ros2.md): the energy
//! estimate as `nav_msgs/msg/OccupancyGrid` and a path as `nav_msgs/msg/Path`, CDR-encoded
//! (little-endian, the encoding rosbag2 writes), with their `ros2msg` schemas, written with the
//! `mcap` crate. CDR is encoded here, by [`Cdr`]: it is a dozen lines for these fixed messages,
//! and the Rust CDR crates serialise through serde derives that would have to mirror each ROS
//! message anyway. Tests read the files back with the official Python `mcap` and
//! `mcap-ros2-support` packages and decode every field.

use std::collections::BTreeMap;
use std::io::Cursor;

use anyhow::{Context, Result, bail};
use terrawatt_terrain::{Cell, Grid};

/// A CDR (little-endian, XCDR1 "plain") encoder: the 4-byte encapsulation header, then fields
/// aligned to their size from the start of the payload.
pub struct Cdr {
    buf: Vec<u8>,
}

impl Default for Cdr {
    fn default() -> Self {
        Self::new()
    }
}

impl Cdr {
    /// An empty message (the encapsulation header `00 01 00 00`: CDR, little-endian).
    pub fn new() -> Self {
        Self { buf: vec![0x00, 0x01, 0x00, 0x00] }
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `uint16`.
    pub fn u16(&mut self, v: u16) {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `string`: length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) -> Result<()> {
        self.u32(u32::try_from(s.len() + 1).context("a string too long for CDR")?);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }

    /// The length of a sequence that follows.
    pub fn len(&mut self, n: usize) -> Result<()> {
        self.u32(u32::try_from(n).context("a sequence too long for CDR")?);
        Ok(())
    }

    /// `int8[]`.
    pub fn i8_sequence(&mut self, v: &[i8]) -> Result<()> {
        self.len(v.len())?;
        self.buf.extend(v.iter().map(|&b| b.to_le_bytes()[0]));
        Ok(())
    }

    /// `builtin_interfaces/Time` from nanoseconds.
    pub fn time(&mut self, nanos: u64) -> Result<()> {
        self.i32(
            i32::try_from(nanos / 1_000_000_000).context("a time past 2038 does not fit builtin_interfaces/Time")?,
        );
        self.u32(u32::try_from(nanos % 1_000_000_000).context("nanoseconds")?);
        Ok(())
    }

    /// `std_msgs/Header`.
    pub fn header(&mut self, nanos: u64, frame_id: &str) -> Result<()> {
        self.time(nanos)?;
        self.string(frame_id)
    }

    /// `geometry_msgs/Pose` at `(x, y, 0)` with heading `yaw` about z.
    pub fn pose(&mut self, x: f64, y: f64, yaw: f64) {
        for v in [x, y, 0.0] {
            self.f64(v);
        }
        let (s, c) = (0.5 * yaw).sin_cos();
        for v in [0.0, 0.0, s, c] {
            self.f64(v);
        }
    }

    /// The encoded message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

const SEPARATOR: &str = "================================================================================\n";

/// The `ros2msg` definitions this module writes, with their dependencies.
fn definition(name: &str) -> &'static str {
    match name {
        "nav_msgs/msg/OccupancyGrid" => "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data\n",
        "nav_msgs/msg/Path" => "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        "geometry_msgs/msg/PoseStamped" | "geometry_msgs/PoseStamped" => {
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
        }
        "std_msgs/Header" => "builtin_interfaces/Time stamp\nstring frame_id\n",
        "builtin_interfaces/Time" => "int32 sec\nuint32 nanosec\n",
        "nav_msgs/MapMetaData" => {
            "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"
        }
        "geometry_msgs/Pose" => "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        "geometry_msgs/Point" => "float64 x\nfloat64 y\nfloat64 z\n",
        "geometry_msgs/Quaternion" => "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
        "grid_map_msgs/msg/GridMap" => {
            "std_msgs/Header header\ngrid_map_msgs/GridMapInfo info\nstring[] layers\nstring[] basic_layers\nstd_msgs/Float32MultiArray[] data\nuint16 outer_start_index\nuint16 inner_start_index\n"
        }
        "grid_map_msgs/GridMapInfo" => {
            "float64 resolution\nfloat64 length_x\nfloat64 length_y\ngeometry_msgs/Pose pose\n"
        }
        "std_msgs/Float32MultiArray" => "std_msgs/MultiArrayLayout layout\nfloat32[] data\n",
        "std_msgs/MultiArrayLayout" => "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
        "std_msgs/MultiArrayDimension" => "string label\nuint32 size\nuint32 stride\n",
        _ => "",
    }
}

/// The full `ros2msg` schema of a message: its definition, then each dependency after a line of
/// `=` and `MSG: package/Type`, as rosbag2 writes them.
pub fn schema(name: &str) -> String {
    let deps: &[&str] = match name {
        "nav_msgs/msg/OccupancyGrid" => &[
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "nav_msgs/MapMetaData",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ],
        "nav_msgs/msg/Path" => &[
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/PoseStamped",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ],
        "geometry_msgs/msg/PoseStamped" => &[
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ],
        "grid_map_msgs/msg/GridMap" => &[
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "grid_map_msgs/GridMapInfo",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "std_msgs/Float32MultiArray",
            "std_msgs/MultiArrayLayout",
            "std_msgs/MultiArrayDimension",
        ],
        _ => &[],
    };
    let mut s = definition(name).to_owned();
    for d in deps {
        s.push_str(SEPARATOR);
        s.push_str("MSG: ");
        s.push_str(d);
        s.push('\n');
        s.push_str(definition(d));
    }
    s
}

/// Where a map lies in the ROS world frame: its cell size and the world pose `(x, y, yaw)` of
/// the lower-left corner of its lower-left cell (a map_server origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPlacement {
    /// Metres per cell.
    pub resolution_m: f64,
    /// World pose of the lower-left corner.
    pub origin: (f64, f64, f64),
    /// Rows of the map (to flip terrawatt's rows, which run down, into ROS's, which run up).
    pub height: usize,
}

impl GridPlacement {
    /// The map frame's placement in the world ([`terrawatt_terrain::MapFrame::ros`]).
    pub fn frame(&self) -> Result<terrawatt_terrain::MapFrame> {
        #[allow(clippy::cast_precision_loss, reason = "map sizes are far below 2^52")]
        Ok(terrawatt_terrain::MapFrame::ros(self.origin, self.height as f64 * self.resolution_m)?)
    }

    /// The world positions of cells' centres.
    pub fn cell_centres(&self, cells: &[Cell]) -> Result<Vec<(f64, f64)>> {
        let frame = self.frame()?;
        Ok(cells
            .iter()
            .map(|&cell| {
                let p = frame.to_world(terrawatt_terrain::cell_centre_m(cell, self.resolution_m));
                (p.x, p.y)
            })
            .collect())
    }
}

/// A `nav_msgs/msg/OccupancyGrid` of `values` (0–100; anything above is unknown, −1), row 0 of
/// the message the map's bottom row.
pub fn occupancy_grid(values: &Grid<u8>, frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let (w, h) = values.shape();
    let mut c = Cdr::new();
    c.header(nanos, frame_id)?;
    c.time(nanos)?;
    #[allow(clippy::cast_possible_truncation, reason = "OccupancyGrid's resolution is a float32")]
    c.f32(frame.resolution_m as f32);
    c.u32(u32::try_from(w).context("map width")?);
    c.u32(u32::try_from(h).context("map height")?);
    c.pose(frame.origin.0, frame.origin.1, frame.origin.2);
    let mut data = Vec::with_capacity(w * h);
    for y in (0..h).rev() {
        data.extend(values.row(y).iter().map(|&v| i8::try_from(v).ok().filter(|&v| v <= 100).unwrap_or(-1)));
    }
    c.i8_sequence(&data)?;
    Ok(c.finish())
}

/// A `grid_map_msgs/msg/GridMap` with one float layer per `(name, grid)` (NaN where a layer
/// has no value, grid_map's convention), in grid_map's layout: the pose is the map's centre;
/// the matrix has one row per cell along the map's x axis and one column per cell along its y,
/// index `(0, 0)` the cell of largest x and y, so terrawatt's cell `(cx, cy)` is
/// `(W − 1 − cx, cy)`; each layer a column-major `Float32MultiArray` with dimensions
/// `column_index` (size H, stride W·H) and `row_index` (size W, stride W), as
/// `grid_map_ros`'s converter writes them.
pub fn grid_map(layers: &[(&str, &Grid<f64>)], frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let Some((_, first)) = layers.first() else { bail!("a grid map needs at least one layer") };
    let (w, h) = first.shape();
    if layers.iter().any(|(_, g)| g.shape() != (w, h)) {
        bail!("every layer of a grid map must have the same shape");
    }
    let mut c = Cdr::new();
    c.header(nanos, frame_id)?;
    #[allow(clippy::cast_precision_loss, reason = "map sizes are far below 2^52")]
    let (lx, ly) = (w as f64 * frame.resolution_m, h as f64 * frame.resolution_m);
    c.f64(frame.resolution_m);
    c.f64(lx);
    c.f64(ly);
    let (ox, oy, yaw) = frame.origin;
    let (s, co) = yaw.sin_cos();
    let (u, v) = (0.5 * lx, 0.5 * ly);
    c.pose(ox + co * u - s * v, oy + s * u + co * v, yaw);
    c.len(layers.len())?;
    for (name, _) in layers {
        c.string(name)?;
    }
    c.len(0)?;
    c.len(layers.len())?;
    let (w32, h32) = (u32::try_from(w).context("map width")?, u32::try_from(h).context("map height")?);
    for (_, g) in layers {
        c.len(2)?;
        c.string("column_index")?;
        c.u32(h32);
        c.u32(w32.checked_mul(h32).context("map size")?);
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

/// The heading at each of `points`: towards the next point, the last one along its incoming
/// move (0 for a single point).
fn headings(points: &[(f64, f64)]) -> Vec<f64> {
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
    let mut c = Cdr::new();
    c.header(nanos, frame_id)?;
    c.len(cells.len())?;
    let points = frame.cell_centres(cells)?;
    for (&(x, y), yaw) in points.iter().zip(headings(&points)) {
        c.header(nanos, frame_id)?;
        c.pose(x, y, yaw);
    }
    Ok(c.finish())
}

/// A `geometry_msgs/msg/PoseStamped` at the centre of `cell` heading `yaw`.
pub fn pose_stamped(cell: Cell, yaw: f64, frame: &GridPlacement, frame_id: &str, nanos: u64) -> Result<Vec<u8>> {
    let mut c = Cdr::new();
    c.header(nanos, frame_id)?;
    let (x, y) = frame.cell_centres(&[cell])?[0];
    c.pose(x, y, yaw);
    Ok(c.finish())
}

/// One episode of the online loop as messages on a time axis (the robot takes one second per
/// move): at every replan the planning map (`OccupancyGrid` of J/m on one scale for the whole
/// episode), the plan and the trajectory so far (`Path`); at every move the robot's pose
/// (`PoseStamped`). Topics `{prefix}/planning_map`, `{prefix}/plan`, `{prefix}/trajectory`,
/// `{prefix}/pose`. `episode` must have been run with snapshots recorded.
pub fn write_episode(
    file: &mut McapFile,
    prefix: &str,
    episode: &terrawatt_nav::Episode,
    frame: &GridPlacement,
) -> Result<()> {
    const SECOND: u64 = 1_000_000_000;
    let spans =
        episode.snapshots.iter().filter_map(|s| terrawatt_energy::occupancy::OccupancyScale::spanning(&s.costs));
    let Some(scale) = spans.reduce(|a, b| terrawatt_energy::occupancy::OccupancyScale {
        lo_j_per_m: a.lo_j_per_m.min(b.lo_j_per_m),
        hi_j_per_m: a.hi_j_per_m.max(b.hi_j_per_m),
    }) else {
        bail!("{prefix}: the episode has no planning maps (run it with snapshots recorded)");
    };
    let at = |step: usize| -> Result<u64> {
        u64::try_from(step)
            .ok()
            .and_then(|s| s.checked_mul(SECOND))
            .context("an episode too long for nanosecond stamps")
    };
    for s in &episode.snapshots {
        let t = at(s.at_step)?;
        let values = scale.values(&s.costs)?;
        file.write(
            &format!("{prefix}/planning_map"),
            "nav_msgs/msg/OccupancyGrid",
            t,
            &occupancy_grid(&values, frame, "map", t)?,
        )?;
        if s.plan.len() > 1 {
            file.write(&format!("{prefix}/plan"), "nav_msgs/msg/Path", t, &path(&s.plan, frame, "map", t)?)?;
        }
        let so_far = &episode.cells[..=s.at_step.min(episode.cells.len().saturating_sub(1))];
        file.write(&format!("{prefix}/trajectory"), "nav_msgs/msg/Path", t, &path(so_far, frame, "map", t)?)?;
    }
    let points = frame.cell_centres(&episode.cells)?;
    for (step, (&cell, yaw)) in episode.cells.iter().zip(headings(&points)).enumerate() {
        let t = at(step)?;
        file.write(
            &format!("{prefix}/pose"),
            "geometry_msgs/msg/PoseStamped",
            t,
            &pose_stamped(cell, yaw, frame, "map", t)?,
        )?;
    }
    Ok(())
}

/// An MCAP file in memory: ROS 2 messages on topics, each with its schema.
pub struct McapFile {
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    /// Per topic: the channel id and the next message's sequence number.
    channels: BTreeMap<String, (u16, u32)>,
}

impl McapFile {
    /// An empty file (profile `ros2`, no compression: the files are small and every reader
    /// opens them).
    pub fn new() -> Result<Self> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .create(Cursor::new(Vec::new()))
            .context("starting the MCAP file")?;
        Ok(Self { writer, channels: BTreeMap::new() })
    }

    /// Writes one CDR message of type `schema_name` on `topic` at `nanos` (log and publish time).
    pub fn write(&mut self, topic: &str, schema_name: &str, nanos: u64, data: &[u8]) -> Result<()> {
        let (channel_id, sequence) = match self.channels.get(topic) {
            Some(&entry) => entry,
            None => {
                let text = schema(schema_name);
                if text.is_empty() {
                    bail!("no schema for {schema_name}");
                }
                let schema_id = self.writer.add_schema(schema_name, "ros2msg", text.as_bytes())?;
                let id = self.writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new())?;
                (id, 0)
            }
        };
        self.channels.insert(topic.to_owned(), (channel_id, sequence.wrapping_add(1)));
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id, sequence, log_time: nanos, publish_time: nanos },
            data,
        )?;
        Ok(())
    }

    /// The file's bytes.
    pub fn finish(mut self) -> Result<Vec<u8>> {
        self.writer.finish().context("finishing the MCAP file")?;
        Ok(self.writer.into_inner().into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every schema defines its message and every message type its fields use, once.
    #[test]
    fn schemas_are_closed_over_their_field_types() {
        for name in [
            "nav_msgs/msg/OccupancyGrid",
            "nav_msgs/msg/Path",
            "geometry_msgs/msg/PoseStamped",
            "grid_map_msgs/msg/GridMap",
        ] {
            let text = schema(name);
            let parts: Vec<&str> = text.split(SEPARATOR).collect();
            assert!(!parts[0].is_empty(), "{name}: no definition");
            let mut defined: Vec<String> = Vec::new();
            for p in &parts[1..] {
                let first = p.lines().next().unwrap_or("");
                let dep = first.strip_prefix("MSG: ").unwrap_or_else(|| panic!("{name}: {first:?}"));
                assert!(!p.lines().nth(1).unwrap_or("").is_empty(), "{name}: {dep} has no definition");
                assert!(!defined.contains(&dep.to_owned()), "{name}: {dep} twice");
                defined.push(dep.to_owned());
            }
            for p in &parts {
                for line in p.lines().filter(|l| !l.starts_with("MSG: ")) {
                    let ty = line.split_whitespace().next().unwrap_or("").trim_end_matches("[]");
                    if ty.contains('/') {
                        assert!(defined.iter().any(|d| d == ty), "{name}: {ty} is used but not defined");
                    }
                }
            }
        }
    }

    #[test]
    fn cdr_aligns_fields_from_the_payload_start() {
        let mut c = Cdr::new();
        c.u16(1);
        c.f64(2.0);
        c.string("ab").unwrap();
        c.u32(3);
        let b = c.finish();
        assert_eq!(&b[..4], &[0, 1, 0, 0], "CDR little-endian encapsulation");
        assert_eq!(&b[4..6], &1u16.to_le_bytes());
        assert_eq!(&b[12..20], &2f64.to_le_bytes(), "the float64 at payload offset 8");
        assert_eq!(&b[20..27], &[3, 0, 0, 0, b'a', b'b', 0], "length with the NUL, the bytes, the NUL");
        assert_eq!(&b[28..32], &3u32.to_le_bytes(), "the uint32 aligned to 4 after the string");
    }
}
