//! Robot telemetry from a rosbag2 recording in MCAP (docs/ros2.md, `terrawatt measure --bag`):
//! the power from `sensor_msgs/msg/BatteryState` (voltage × current; ROS reports a discharging
//! battery's current as negative) or from two `std_msgs/msg/Float32`/`Float64` topics, the pose
//! from `nav_msgs/msg/Odometry`, `geometry_msgs/msg/PoseStamped` or `/tf`
//! (`tf2_msgs/msg/TFMessage`, one parent → child transform), interpolated at the power samples.
//! The result is the telemetry of docs/formats.md (positions in the ROS world frame), which
//! `terrawatt_energy::telemetry` turns into measurements exactly as a CSV log.
//!
//! The file is read record by record (`mcap`'s linear reader, zstd-compressed chunks as rosbag2
//! writes them), every record's declared length bounded; the CDR payloads are decoded here
//! ([`CdrReader`]): only the leading fields terrawatt needs, with bounds checks on every read.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result, bail};
use terrawatt_energy::telemetry::Sample;

/// The largest record accepted, bytes (a message of 256 MiB is far beyond any telemetry).
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// A bounds-checked CDR reader (little- or big-endian, from the encapsulation header).
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole message (4-byte encapsulation header first).
    pub fn new(data: &'a [u8]) -> Result<Self> {
        let Some(header) = data.get(..4) else { bail!("a CDR message of {} bytes has no header", data.len()) };
        let little = match header[1] {
            0x00 | 0x02 => false,
            0x01 | 0x03 => true,
            other => bail!("unknown CDR encapsulation {other:#04x}"),
        };
        Ok(Self { data, pos: 4, little })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        // Alignment is relative to the payload (after the 4-byte header).
        while !(self.pos - 4).is_multiple_of(n.min(8)) {
            self.pos += 1;
        }
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let Some(end) = end else { bail!("the message ends at byte {} inside a field", self.data.len()) };
        let out = &self.data[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let b: [u8; N] = self.take(N)?.try_into().context("field width")?;
        Ok(b)
    }

    /// `uint32`.
    pub fn u32(&mut self) -> Result<u32> {
        let b = self.array::<4>()?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    /// `int32`.
    pub fn i32(&mut self) -> Result<i32> {
        let b = self.array::<4>()?;
        Ok(if self.little { i32::from_le_bytes(b) } else { i32::from_be_bytes(b) })
    }

    /// `float32`.
    pub fn f32(&mut self) -> Result<f32> {
        let b = self.array::<4>()?;
        Ok(if self.little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) })
    }

    /// `float64`.
    pub fn f64(&mut self) -> Result<f64> {
        let b = self.array::<8>()?;
        Ok(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    /// `string` (without its NUL).
    pub fn string(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        if n == 0 {
            return Ok(String::new());
        }
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let Some(end) = end else { bail!("a string of {n} bytes runs past the message's end") };
        let bytes = &self.data[self.pos..end - 1];
        self.pos = end;
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }

    /// `builtin_interfaces/Time` as nanoseconds (negative times refused).
    pub fn time_ns(&mut self) -> Result<u64> {
        let (sec, nanosec) = (self.i32()?, self.u32()?);
        let sec = u64::try_from(sec).context("a negative header stamp")?;
        Ok(sec * 1_000_000_000 + u64::from(nanosec))
    }

    /// `std_msgs/Header`: stamp (ns) and frame id.
    pub fn header(&mut self) -> Result<(u64, String)> {
        Ok((self.time_ns()?, self.string()?))
    }

    /// `geometry_msgs/Pose` (or `Transform`: a `Vector3` then a `Quaternion`): the position's
    /// `(x, y)`; `z` and the orientation are read past (the telemetry has no heading).
    pub fn position_xy(&mut self) -> Result<(f64, f64)> {
        let (x, y) = (self.f64()?, self.f64()?);
        for _ in 0..5 {
            self.f64()?;
        }
        Ok((x, y))
    }
}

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

/// Reads every message of `wanted` topics: `(topic, schema name, log time ns, CDR bytes)`, and
/// the list of the bag's topics and types (for error messages).
#[allow(clippy::type_complexity, reason = "one private reader")]
fn read_messages(path: &Path, wanted: &[&str]) -> Result<(Vec<(String, String, u64, Vec<u8>)>, Vec<(String, String)>)> {
    let mut file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let options =
        mcap::sans_io::linear_reader::LinearReaderOptions::default().with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = mcap::sans_io::linear_reader::LinearReader::new_with_options(options);
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.with_context(|| format!("{} is not a readable MCAP file", path.display()))? {
            mcap::sans_io::linear_reader::LinearReadEvent::ReadRequest(n) => {
                let buf = reader.insert(n);
                let read = file.read(buf).with_context(|| format!("reading {}", path.display()))?;
                reader.notify_read(read);
            }
            mcap::sans_io::linear_reader::LinearReadEvent::Record { data, opcode } => {
                match mcap::parse_record(opcode, data)
                    .with_context(|| format!("{}: a malformed record", path.display()))?
                {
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
                                bail!(
                                    "{}: topic {} is encoded as {:?}, not ROS 2's cdr",
                                    path.display(),
                                    c.topic,
                                    c.encoding
                                );
                            }
                            out.push((c.topic.clone(), c.schema.clone(), header.log_time, data.into_owned()));
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    let mut topics: Vec<(String, String)> = channels.into_values().map(|c| (c.topic, c.schema)).collect();
    topics.sort();
    topics.dedup();
    Ok((out, topics))
}

/// The MCAP files of a recording: the file itself, or in a rosbag2 directory (as `ros2 bag
/// record` writes it, `metadata.yaml` beside `NAME_0.mcap`, `NAME_1.mcap`, …) every `.mcap` in
/// name order. rosbag2's SQLite storage is refused with the command that converts it.
fn bag_files(path: &Path) -> Result<Vec<std::path::PathBuf>> {
    let convert = |what: &Path| {
        anyhow::anyhow!(
            "{} is rosbag2's SQLite storage, which terrawatt does not read; convert it to MCAP: `ros2 bag convert -i {} -o out.yaml` with out.yaml holding `output_bags: [{{uri: run_mcap, storage_id: mcap}}]`",
            what.display(),
            path.display()
        )
    };
    if path.is_dir() {
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(path)
            .with_context(|| format!("reading the bag directory {}", path.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        files.sort();
        let mcaps: Vec<std::path::PathBuf> =
            files.iter().filter(|f| f.extension().is_some_and(|e| e == "mcap")).cloned().collect();
        if mcaps.is_empty() {
            if let Some(db) = files.iter().find(|f| f.extension().is_some_and(|e| e == "db3")) {
                return Err(convert(db));
            }
            bail!("{} is a directory with no .mcap file; give a rosbag2 recording in MCAP", path.display());
        }
        return Ok(mcaps);
    }
    let mut head = [0u8; 16];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .with_context(|| format!("opening {}", path.display()))?;
    if head[..n].starts_with(b"SQLite format 3") || path.extension().is_some_and(|e| e == "db3") {
        return Err(convert(path));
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

/// Reads the telemetry of a bag: one sample per power sample that has a pose (module docs).
pub fn read_bag(path: &Path, options: &BagOptions) -> Result<(Vec<Sample>, BagReport)> {
    if !(options.max_gap_s.is_finite() && options.max_gap_s > 0.0) {
        bail!("the gap must be a positive number of seconds, got {}", options.max_gap_s);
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
            None => bail!("{}: no topic {topic}; {}", path.display(), listing()),
            Some(s) if accepted.contains(&s) => Ok(()),
            Some(s) => bail!("{}: topic {topic} is {s}, not {}; {}", path.display(), accepted.join(" or "), listing()),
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
    let mut poses: Vec<(u64, [f64; 2])> = Vec::new();
    let mut power: Vec<(u64, [f64; 2])> = Vec::new();
    let mut volts: Vec<(u64, [f64; 1])> = Vec::new();
    let mut amps: Vec<(u64, f64)> = Vec::new();
    for (i, (topic, schema, log, data)) in messages.iter().enumerate() {
        let what = || format!("{}: message {i} on {topic} ({schema})", path.display());
        let mut r = CdrReader::new(data).with_context(what)?;
        match schema.as_str() {
            "sensor_msgs/msg/BatteryState" => {
                let (h, _) = r.header().with_context(what)?;
                let voltage = f64::from(r.f32().with_context(what)?);
                let _temperature = r.f32().with_context(what)?;
                let current = f64::from(r.f32().with_context(what)?);
                let drawn = if options.discharge_negative { -current } else { current };
                power.push((stamp(*log, Some(h)), [voltage, drawn]));
            }
            "std_msgs/msg/Float32" | "std_msgs/msg/Float64" => {
                let v = if schema.ends_with("32") {
                    f64::from(r.f32().with_context(what)?)
                } else {
                    r.f64().with_context(what)?
                };
                let t = stamp(*log, None);
                if let PowerSource::Separate { voltage, .. } = &options.power
                    && topic == voltage
                {
                    volts.push((t, [v]));
                } else {
                    amps.push((t, if options.discharge_negative { -v } else { v }));
                }
            }
            "nav_msgs/msg/Odometry" | "geometry_msgs/msg/PoseStamped" => {
                let (h, _) = r.header().with_context(what)?;
                if schema == "nav_msgs/msg/Odometry" {
                    let _child = r.string().with_context(what)?;
                }
                let (x, y) = r.position_xy().with_context(what)?;
                poses.push((stamp(*log, Some(h)), [x, y]));
            }
            "tf2_msgs/msg/TFMessage" => {
                let PoseSource::Tf { parent, child } = &options.pose else { continue };
                let n = r.u32().with_context(what)?;
                for _ in 0..n {
                    let (h, frame) = r.header().with_context(what)?;
                    let child_frame = r.string().with_context(what)?;
                    let (x, y) = r.position_xy().with_context(what)?;
                    let norm = |f: &str| f.trim_start_matches('/').to_owned();
                    if norm(&frame) == norm(parent) && norm(&child_frame) == norm(child) {
                        poses.push((stamp(*log, Some(h)), [x, y]));
                    }
                }
            }
            _ => {}
        }
    }
    if let PowerSource::Separate { .. } = &options.power {
        volts.sort_by_key(|(t, _)| *t);
        amps.sort_by_key(|(t, _)| *t);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a positive gap in seconds")]
        let gap = (options.max_gap_s * 1e9) as u64;
        for &(t, a) in &amps {
            if let Some([v]) = interpolate(&volts, t, gap) {
                power.push((t, [v, a]));
            }
        }
    }
    if power.is_empty() {
        bail!("{}: no power samples on {}", path.display(), power_topics.join(" and "));
    }
    if poses.is_empty() {
        bail!(
            "{}: no poses ({}); {}",
            path.display(),
            match &options.pose {
                PoseSource::Topic(t) => format!("topic {t} is empty"),
                PoseSource::Tf { parent, child } => format!("no {parent} → {child} transform on /tf"),
            },
            listing()
        );
    }
    poses.sort_by_key(|(t, _)| *t);
    poses.dedup_by_key(|(t, _)| *t);
    power.sort_by_key(|(t, _)| *t);
    let mut report = BagReport { power_samples: power.len(), poses: poses.len(), ..BagReport::default() };
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a positive gap in seconds")]
    let gap_ns = (options.max_gap_s * 1e9) as u64;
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
    for s in &samples {
        if ![s.x_m, s.y_m, s.voltage_v, s.current_a].iter().all(|v| v.is_finite()) {
            bail!(
                "{}: a sample at {} s is not finite (pose {}, {}; {} V, {} A)",
                path.display(),
                s.t_s,
                s.x_m,
                s.y_m,
                s.voltage_v,
                s.current_a
            );
        }
    }
    Ok((samples, report))
}
