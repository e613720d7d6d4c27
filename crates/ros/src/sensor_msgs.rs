//! `sensor_msgs`: the battery's state, which carries the power a robot draws.

use crate::cdr::CdrReader;
use crate::error::Result;
use crate::std_msgs::read_header;

/// The leading fields of a `sensor_msgs/msg/BatteryState`: what terrawatt's telemetry needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryReading {
    /// The header's stamp, ns since the epoch.
    pub stamp_ns: u64,
    /// `voltage`, V.
    pub voltage_v: f64,
    /// `current`, A, as published (ROS reports a discharging battery's current as negative).
    pub current_a: f64,
}

/// Reads a `sensor_msgs/msg/BatteryState`'s header, voltage and current (`temperature`, which
/// lies between them, is read past; the fields after them are not read).
pub fn read_battery_state(r: &mut CdrReader<'_>) -> Result<BatteryReading> {
    let (stamp_ns, _frame) = read_header(r)?;
    let voltage_v = f64::from(r.f32()?);
    let _temperature = r.f32()?;
    let current_a = f64::from(r.f32()?);
    Ok(BatteryReading { stamp_ns, voltage_v, current_a })
}
