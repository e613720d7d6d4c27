//! ROS 2 data without a ROS installation: the CDR encoding, the message types terrawatt writes
//! and reads (one module per ROS package), MCAP files of them, and robot telemetry from rosbag2
//! recordings.
//!
//! - [`CdrWriter`] and [`CdrReader`] encode and decode CDR (XCDR1, the encoding of ROS 2's
//!   wire and of rosbag2's MCAP files); every read is bounds-checked.
//! - [`nav_msgs`], [`geometry_msgs`], [`grid_map_msgs`] encode the messages that show a map and a
//!   path to Nav2, RViz and Foxglove; [`sensor_msgs`], [`std_msgs`], [`tf2_msgs`] decode what a
//!   robot publishes about its power and pose. Only the fields terrawatt needs are decoded.
//! - [`schema`] gives the `ros2msg` text that an MCAP file stores beside each written type;
//!   [`McapFile`] writes the file.
//! - [`read_bag`] turns a rosbag2 recording (a file or a directory of MCAP files) into the
//!   telemetry samples of `terrawatt_energy::telemetry`, with a [`BagReport`] of what it
//!   dropped.
//! - [`GridPlacement`] says where a terrawatt map (rows down) lies in the ROS world frame
//!   (rows up).
//!
//! Errors are one [`Error`] enum that names the file, topic, message or field. The crate does
//! not speak DDS; it encodes and decodes the payloads that DDS (or a bag) carries.
//!
//! A map as an `OccupancyGrid` in an MCAP file, and its header read back:
//!
//! ```
//! use terrawatt_ros::{CdrReader, GridPlacement, McapFile, nav_msgs, std_msgs};
//! use terrawatt_terrain::Grid;
//!
//! let values = Grid::filled(4, 3, 50u8)?;
//! let frame = GridPlacement { resolution_m: 0.5, origin: (10.0, 20.0, 0.0), height: 3 };
//! let message = nav_msgs::occupancy_grid(&values, &frame, "map", 1_500_000_000)?;
//! let mut r = CdrReader::new(&message)?;
//! assert_eq!(std_msgs::read_header(&mut r)?, (1_500_000_000, "map".to_owned()));
//!
//! let mut file = McapFile::new()?;
//! file.write("/terrawatt/energy_mean", "nav_msgs/msg/OccupancyGrid", 0, &message)?;
//! let bytes = file.finish()?;
//! assert!(bytes.starts_with(b"\x89MCAP"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod bag;
mod cdr;
mod error;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod nav_msgs;
mod placement;
mod schema;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
mod writer;

pub use bag::{BagOptions, BagReport, Clock, MAX_RECORD_BYTES, PoseSource, PowerSource, read_bag};
pub use cdr::{CdrReader, CdrWriter};
pub use error::{Error, Result};
pub use placement::GridPlacement;
pub use schema::{WRITTEN_TYPES, schema};
pub use writer::McapFile;
