//! The crate's one error type.

use std::path::PathBuf;

/// What went wrong encoding, decoding, writing or reading ROS 2 data. Every variant names the
/// value, field, file or topic it is about; I/O and MCAP failures keep their cause as
/// [`std::error::Error::source`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A CDR message shorter than its 4-byte encapsulation header.
    #[error("a CDR message of {len} bytes has no header")]
    NoHeader {
        /// The message's length, bytes.
        len: usize,
    },
    /// An encapsulation kind other than plain CDR (big- or little-endian).
    #[error("unknown CDR encapsulation {0:#04x}")]
    Encapsulation(u8),
    /// The message ends inside a field.
    #[error("the message ends at byte {len} inside a field")]
    Truncated {
        /// The message's length, bytes.
        len: usize,
    },
    /// A string's declared length runs past the message's end.
    #[error("a string of {len} bytes runs past the message's end")]
    StringPastEnd {
        /// The declared length, bytes.
        len: usize,
    },
    /// A header stamp before 1970.
    #[error("a negative header stamp")]
    NegativeStamp,
    /// A length or count that does not fit CDR's `uint32`.
    #[error("{what} of {value} does not fit a CDR uint32")]
    TooLarge {
        /// What was counted (`a string's length`, `map width`, …).
        what: &'static str,
        /// The value.
        value: u64,
    },
    /// A time that `builtin_interfaces/Time` (signed 32-bit seconds) cannot hold.
    #[error("a time of {nanos} ns (past 2038) does not fit builtin_interfaces/Time")]
    TimeOutOfRange {
        /// The time, nanoseconds since the epoch.
        nanos: u64,
    },
    /// A grid map with no layer, or with layers of different shapes.
    #[error("{0}")]
    GridMapLayers(&'static str),
    /// The map's placement in the world is not a valid frame.
    #[error("the map's placement in the world")]
    Frame(#[source] terrawatt_terrain::TerrainError),
    /// A message type this crate has no schema for.
    #[error("no schema for {0}")]
    NoSchema(String),
    /// The MCAP writer failed.
    #[error("{what}")]
    McapWrite {
        /// What was being written.
        what: &'static str,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// A file could not be opened or read.
    #[error("{action} {}", path.display())]
    Io {
        /// `opening`, `reading`, `reading the bag directory`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not MCAP, or one of its records is malformed.
    #[error("{} {what}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// `is not a readable MCAP file` or `: a malformed record`.
        what: &'static str,
        /// The reader's error.
        #[source]
        source: mcap::McapError,
    },
    /// A wanted topic is not CDR-encoded.
    #[error("{}: topic {topic} is encoded as {encoding:?}, not ROS 2's cdr", path.display())]
    NotCdr {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its message encoding.
        encoding: String,
    },
    /// rosbag2's SQLite storage, which is not read; the message says how to convert it.
    #[error(
        "{} is rosbag2's SQLite storage, which terrawatt does not read; convert it to MCAP: `ros2 bag convert -i {} -o out.yaml` with out.yaml holding `output_bags: [{{uri: run_mcap, storage_id: mcap}}]`",
        file.display(),
        bag.display()
    )]
    Sqlite {
        /// The SQLite file.
        file: PathBuf,
        /// The bag as given.
        bag: PathBuf,
    },
    /// A bag directory without an `.mcap` file.
    #[error("{} is a directory with no .mcap file; give a rosbag2 recording in MCAP", path.display())]
    NoMcap {
        /// The directory.
        path: PathBuf,
    },
    /// A non-positive or non-finite interpolation gap.
    #[error("the gap must be a positive number of seconds, got {0}")]
    Gap(f64),
    /// A topic the options name is not in the bag.
    #[error("{}: no topic {topic}; {listing}", path.display())]
    NoTopic {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The bag's topics and types.
        listing: String,
    },
    /// A topic of another type than the options need.
    #[error("{}: topic {topic} is {found}, not {accepted}; {listing}", path.display())]
    WrongType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type in the bag.
        found: String,
        /// The accepted types, `A or B`.
        accepted: String,
        /// The bag's topics and types.
        listing: String,
    },
    /// A message that does not decode as its type.
    #[error("{}: message {index} on {topic} ({schema})", path.display())]
    Message {
        /// The bag.
        path: PathBuf,
        /// The message's index among the wanted ones.
        index: usize,
        /// Its topic.
        topic: String,
        /// Its type.
        schema: String,
        /// What was wrong.
        #[source]
        source: Box<Error>,
    },
    /// No power samples on the power topics.
    #[error("{}: no power samples on {topics}", path.display())]
    NoPower {
        /// The bag.
        path: PathBuf,
        /// The topics, `A and B`.
        topics: String,
    },
    /// No poses from the pose source.
    #[error("{}: no poses ({why}); {listing}", path.display())]
    NoPoses {
        /// The bag.
        path: PathBuf,
        /// Which topic or transform was empty.
        why: String,
        /// The bag's topics and types.
        listing: String,
    },
    /// A sample with a non-finite value.
    #[error("{}: a sample at {t_s} s is not finite (pose {x_m}, {y_m}; {voltage_v} V, {current_a} A)", path.display())]
    NotFinite {
        /// The bag.
        path: PathBuf,
        /// The sample's time, s.
        t_s: f64,
        /// Its x, m.
        x_m: f64,
        /// Its y, m.
        y_m: f64,
        /// Its voltage, V.
        voltage_v: f64,
        /// Its current, A.
        current_a: f64,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A `usize` as a CDR `uint32`, or [`Error::TooLarge`] naming `what`.
pub(crate) fn u32_of(value: usize, what: &'static str) -> Result<u32> {
    u32::try_from(value).map_err(|_| Error::TooLarge { what, value: value as u64 })
}
