//! Robot telemetry from a rosbag2 recording in MCAP (`terrawatt measure --bag`): the power
//! from `sensor_msgs/msg/BatteryState` (voltage × current; ROS reports a discharging battery's
//! current as negative) or from two `std_msgs/msg/Float32`/`Float64` topics, the pose from
//! `nav_msgs/msg/Odometry`, `geometry_msgs/msg/PoseStamped` or `/tf` (`tf2_msgs/msg/TFMessage`,
//! one parent → child transform), interpolated at the power samples. The result is the
//! telemetry of docs/formats.md (positions in the ROS world frame), which
//! `terrawatt_energy::telemetry` turns into measurements exactly as a CSV log.
//!
//! The file is read record by record (`mcap`'s linear reader, zstd-compressed chunks as rosbag2
//! writes them), every record's declared length bounded; only the leading fields terrawatt
//! needs are decoded, with bounds checks on every read.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use terrawatt_energy::telemetry::Sample;

use crate::cdr::CdrReader;
use crate::error::{Error, Result};
use crate::nav_msgs::read_stamped_position;
use crate::sensor_msgs::read_battery_state;
use crate::std_msgs::read_float;
use crate::tf2_msgs::read_tf_message;

/// The largest record accepted, bytes (a message of 256 MiB is far beyond any telemetry).
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// Which clock stamps a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// The message header's stamp (`Float32`/`Float64` have none: their log time is used).
    Header,
    /// The bag's log (receive) time.
    Log,
}

/// Where the power comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PowerSource {
    /// A `sensor_msgs/msg/BatteryState` topic.
    Battery(String),
    /// Voltage and current topics (`std_msgs/msg/Float32` or `Float64`); the voltage is
    /// interpolated at the current's samples.
    Separate {
        /// Voltage topic, V.
        voltage: String,
        /// Current topic, A.
        current: String,
    },
}

/// Where the pose comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PoseSource {
    /// An `nav_msgs/msg/Odometry` or `geometry_msgs/msg/PoseStamped` topic.
    Topic(String),
    /// The `/tf` (and `/tf_static`) transform from `parent` to `child`.
    Tf {
        /// Parent frame (e.g. `map`).
        parent: String,
        /// Child frame (e.g. `base_link`).
        child: String,
    },
}

/// How to read a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    /// The power.
    pub power: PowerSource,
    /// The pose.
    pub pose: PoseSource,
    /// The clock.
    pub clock: Clock,
    /// Whether a discharging battery reports a negative current (ROS's `BatteryState`
    /// convention; the default): the current drawn is then `−current`.
    pub discharge_negative: bool,
    /// Poses further apart in time than this do not interpolate a sample between them, s.
    pub max_gap_s: f64,
}

/// What was read, beside the samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BagReport {
    /// Power samples read.
    pub power_samples: usize,
    /// Poses read.
    pub poses: usize,
    /// Power samples outside the poses' time span or in a gap of the poses, dropped.
    pub without_pose: usize,
    /// Power samples with the same time as the one before, dropped.
    pub duplicate_times: usize,
}

/// One channel: topic, schema name, message encoding.
#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    schema: String,
    encoding: String,
}

/// One message of a wanted topic.
#[derive(Debug, Clone)]
struct Message {
    topic: String,
    schema: String,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// A file's topics with their types.
type Topics = Vec<(String, String)>;

/// Reads every message of `wanted` topics, and the list of the file's topics and types (for
/// error messages).
fn read_messages(path: &Path, wanted: &[&str]) -> Result<(Vec<Message>, Topics)> {
    let io = |action| move |source| Error::Io { action, path: path.to_owned(), source };
    let mcap = |what| move |source| Error::Mcap { path: path.to_owned(), what, source };
    let mut file = std::fs::File::open(path).map_err(io("opening"))?;
    let options =
        mcap::sans_io::linear_reader::LinearReaderOptions::default().with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = mcap::sans_io::linear_reader::LinearReader::new_with_options(options);
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(mcap("is not a readable MCAP file"))? {
            mcap::sans_io::linear_reader::LinearReadEvent::ReadRequest(n) => {
                let buf = reader.insert(n);
                let read = file.read(buf).map_err(io("reading"))?;
                reader.notify_read(read);
            }
            mcap::sans_io::linear_reader::LinearReadEvent::Record { data, opcode } => {
                match mcap::parse_record(opcode, data).map_err(mcap(": a malformed record"))? {
                    mcap::records::Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    mcap::records::Record::Channel(c) => {
                        let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                        channels.insert(c.id, ChannelInfo { topic: c.topic, schema, encoding: c.message_encoding });
                    }
                    mcap::records::Record::Message { header, data } => {
                        if let Some(c) = channels.get(&header.channel_id)
                            && wanted.contains(&c.topic.as_str())
                        {
                            if c.encoding != "cdr" {
                                return Err(Error::NotCdr {
                                    path: path.to_owned(),
                                    topic: c.topic.clone(),
                                    encoding: c.encoding.clone(),
                                });
                            }
                            out.push(Message {
                                topic: c.topic.clone(),
                                schema: c.schema.clone(),
                                log_time_ns: header.log_time,
                                data: data.into_owned(),
                            });
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    let mut topics: Topics = channels.into_values().map(|c| (c.topic, c.schema)).collect();
    topics.sort();
    topics.dedup();
    Ok((out, topics))
}

/// The MCAP files of a recording: the file itself, or in a rosbag2 directory (as `ros2 bag
/// record` writes it, `metadata.yaml` beside `NAME_0.mcap`, `NAME_1.mcap`, …) every `.mcap` in
/// name order. rosbag2's SQLite storage is refused with the command that converts it.
fn bag_files(path: &Path) -> Result<Vec<PathBuf>> {
    let sqlite = |file: &Path| Error::Sqlite { file: file.to_owned(), bag: path.to_owned() };
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|source| Error::Io { action: "reading the bag directory", path: path.to_owned(), source })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        files.sort();
        let mcaps: Vec<PathBuf> =
            files.iter().filter(|f| f.extension().is_some_and(|e| e == "mcap")).cloned().collect();
        if mcaps.is_empty() {
            if let Some(db) = files.iter().find(|f| f.extension().is_some_and(|e| e == "db3")) {
                return Err(sqlite(db));
            }
            return Err(Error::NoMcap { path: path.to_owned() });
        }
        return Ok(mcaps);
    }
    let mut head = [0u8; 16];
    let n = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)).map_err(|source| Error::Io {
        action: "opening",
        path: path.to_owned(),
        source,
    })?;
    if head[..n].starts_with(b"SQLite format 3") || path.extension().is_some_and(|e| e == "db3") {
        return Err(sqlite(path));
    }
    Ok(vec![path.to_owned()])
}

/// Linear interpolation of `series` (sorted by time, ns) at `t`; `None` outside it or across a
/// gap longer than `max_gap_ns`.
fn interpolate<const N: usize>(series: &[(u64, [f64; N])], t: u64, max_gap_ns: u64) -> Option<[f64; N]> {
    let i = series.partition_point(|(ts, _)| *ts < t);
    let (t1, v1) = series.get(i)?;
    if *t1 == t {
        return Some(*v1);
    }
    let (t0, v0) = series.get(i.checked_sub(1)?)?;
    if t1 - t0 > max_gap_ns {
        return None;
    }
    #[allow(clippy::cast_precision_loss, reason = "nanosecond offsets within a gap of seconds")]
    let f = (t - t0) as f64 / (t1 - t0) as f64;
    let mut out = [0.0; N];
    for k in 0..N {
        out[k] = v0[k] + f * (v1[k] - v0[k]);
    }
    Some(out)
}

/// A frame id without its leading `/` (tf2 accepts both).
fn frame_name(f: &str) -> &str {
    f.trim_start_matches('/')
}

/// Reads the telemetry of a bag: one sample per power sample that has a pose (module docs).
pub fn read_bag(path: &Path, options: &BagOptions) -> Result<(Vec<Sample>, BagReport)> {
    if !(options.max_gap_s.is_finite() && options.max_gap_s > 0.0) {
        return Err(Error::Gap(options.max_gap_s));
    }
    let pose_topics: Vec<String> = match &options.pose {
        PoseSource::Topic(t) => vec![t.clone()],
        PoseSource::Tf { .. } => vec!["/tf".into(), "/tf_static".into()],
    };
    let power_topics: Vec<String> = match &options.power {
        PowerSource::Battery(t) => vec![t.clone()],
        PowerSource::Separate { voltage, current } => vec![voltage.clone(), current.clone()],
    };
    let wanted: Vec<&str> = pose_topics.iter().chain(&power_topics).map(String::as_str).collect();
    let mut messages = Vec::new();
    let mut topics = Vec::new();
    for file in bag_files(path)? {
        let (m, t) = read_messages(&file, &wanted)?;
        messages.extend(m);
        topics.extend(t);
    }
    topics.sort();
    topics.dedup();
    let listing = || {
        if topics.is_empty() {
            "the bag has no topics".to_owned()
        } else {
            format!(
                "the bag's topics: {}",
                topics.iter().map(|(t, s)| format!("{t} ({s})")).collect::<Vec<_>>().join(", ")
            )
        }
    };
    let type_of = |topic: &str| topics.iter().find(|(t, _)| t == topic).map(|(_, s)| s.as_str());
    let require = |topic: &str, accepted: &[&str]| -> Result<()> {
        match type_of(topic) {
            None => Err(Error::NoTopic { path: path.to_owned(), topic: topic.to_owned(), listing: listing() }),
            Some(s) if accepted.contains(&s) => Ok(()),
            Some(s) => Err(Error::WrongType {
                path: path.to_owned(),
                topic: topic.to_owned(),
                found: s.to_owned(),
                accepted: accepted.join(" or "),
                listing: listing(),
            }),
        }
    };
    for t in &power_topics {
        match &options.power {
            PowerSource::Battery(_) => require(t, &["sensor_msgs/msg/BatteryState"])?,
            PowerSource::Separate { .. } => require(t, &["std_msgs/msg/Float32", "std_msgs/msg/Float64"])?,
        }
    }
    match &options.pose {
        PoseSource::Topic(t) => require(t, &["nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"])?,
        PoseSource::Tf { .. } => require("/tf", &["tf2_msgs/msg/TFMessage"])?,
    }
    let stamp = |log: u64, header: Option<u64>| match options.clock {
        Clock::Header => header.unwrap_or(log),
        Clock::Log => log,
    };
    let drawn = |current: f64| if options.discharge_negative { -current } else { current };
    let mut poses: Vec<(u64, [f64; 2])> = Vec::new();
    let mut power: Vec<(u64, [f64; 2])> = Vec::new();
    let mut volts: Vec<(u64, [f64; 1])> = Vec::new();
    let mut amps: Vec<(u64, f64)> = Vec::new();
    for (index, m) in messages.iter().enumerate() {
        let mut decode = || -> Result<()> {
            let mut r = CdrReader::new(&m.data)?;
            let log = m.log_time_ns;
            match m.schema.as_str() {
                "sensor_msgs/msg/BatteryState" => {
                    let b = read_battery_state(&mut r)?;
                    power.push((stamp(log, Some(b.stamp_ns)), [b.voltage_v, drawn(b.current_a)]));
                }
                "std_msgs/msg/Float32" | "std_msgs/msg/Float64" => {
                    let v = read_float(&mut r, m.schema.ends_with("64"))?;
                    let t = stamp(log, None);
                    if let PowerSource::Separate { voltage, .. } = &options.power
                        && &m.topic == voltage
                    {
                        volts.push((t, [v]));
                    } else {
                        amps.push((t, drawn(v)));
                    }
                }
                "nav_msgs/msg/Odometry" | "geometry_msgs/msg/PoseStamped" => {
                    let (h, (x, y)) = read_stamped_position(&mut r, m.schema == "nav_msgs/msg/Odometry")?;
                    poses.push((stamp(log, Some(h)), [x, y]));
                }
                "tf2_msgs/msg/TFMessage" => {
                    let PoseSource::Tf { parent, child } = &options.pose else { return Ok(()) };
                    for t in read_tf_message(&mut r)? {
                        if frame_name(&t.parent) == frame_name(parent) && frame_name(&t.child) == frame_name(child) {
                            poses.push((stamp(log, Some(t.stamp_ns)), [t.x_m, t.y_m]));
                        }
                    }
                }
                _ => {}
            }
            Ok(())
        };
        decode().map_err(|source| Error::Message {
            path: path.to_owned(),
            index,
            topic: m.topic.clone(),
            schema: m.schema.clone(),
            source: Box::new(source),
        })?;
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a positive gap in seconds")]
    let gap_ns = (options.max_gap_s * 1e9) as u64;
    if let PowerSource::Separate { .. } = &options.power {
        volts.sort_by_key(|(t, _)| *t);
        amps.sort_by_key(|(t, _)| *t);
        for &(t, a) in &amps {
            if let Some([v]) = interpolate(&volts, t, gap_ns) {
                power.push((t, [v, a]));
            }
        }
    }
    if power.is_empty() {
        return Err(Error::NoPower { path: path.to_owned(), topics: power_topics.join(" and ") });
    }
    if poses.is_empty() {
        let why = match &options.pose {
            PoseSource::Topic(t) => format!("topic {t} is empty"),
            PoseSource::Tf { parent, child } => format!("no {parent} → {child} transform on /tf"),
        };
        return Err(Error::NoPoses { path: path.to_owned(), why, listing: listing() });
    }
    poses.sort_by_key(|(t, _)| *t);
    poses.dedup_by_key(|(t, _)| *t);
    power.sort_by_key(|(t, _)| *t);
    let mut report = BagReport { power_samples: power.len(), poses: poses.len(), ..BagReport::default() };
    let mut samples: Vec<Sample> = Vec::with_capacity(power.len());
    let mut last: Option<u64> = None;
    for &(t, [voltage_v, current_a]) in &power {
        if last == Some(t) {
            report.duplicate_times += 1;
            continue;
        }
        let Some([x_m, y_m]) = interpolate(&poses, t, gap_ns) else {
            report.without_pose += 1;
            continue;
        };
        last = Some(t);
        #[allow(clippy::cast_precision_loss, reason = "nanoseconds to seconds")]
        samples.push(Sample { t_s: t as f64 / 1e9, x_m, y_m, voltage_v, current_a });
    }
    if let Some(s) = samples.iter().find(|s| ![s.x_m, s.y_m, s.voltage_v, s.current_a].iter().all(|v| v.is_finite())) {
        return Err(Error::NotFinite {
            path: path.to_owned(),
            t_s: s.t_s,
            x_m: s.x_m,
            y_m: s.y_m,
            voltage_v: s.voltage_v,
            current_a: s.current_a,
        });
    }
    Ok((samples, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_stays_within_the_series_and_its_gaps() {
        let s = [(10, [0.0]), (20, [1.0]), (100, [2.0])];
        assert_eq!(interpolate(&s, 15, 50), Some([0.5]));
        assert_eq!(interpolate(&s, 20, 50), Some([1.0]));
        assert_eq!(interpolate(&s, 60, 50), None, "across a gap of 80 ns");
        assert_eq!(interpolate(&s, 5, 50), None, "before the series");
        assert_eq!(interpolate(&s, 101, 50), None, "after it");
    }

    #[test]
    fn a_missing_file_and_a_bad_gap_name_what_is_wrong() {
        let options = BagOptions {
            power: PowerSource::Battery("/battery".into()),
            pose: PoseSource::Topic("/odom".into()),
            clock: Clock::Header,
            discharge_negative: true,
            max_gap_s: 0.5,
        };
        let e = read_bag(Path::new("/nonexistent/run.mcap"), &options).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/run.mcap"), "{e}");
        let e = read_bag(Path::new("x.mcap"), &BagOptions { max_gap_s: f64::NAN, ..options }).unwrap_err();
        assert!(matches!(e, Error::Gap(g) if g.is_nan()), "{e}");
    }
}
