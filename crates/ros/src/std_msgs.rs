//! `std_msgs` (and `builtin_interfaces/Time`, which every header carries): the header, the
//! scalar topics a robot may publish its voltage and current on, and the multi-array layout of
//! grid_map's layers.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::{Error, Result};

const NANOS_PER_SECOND: u64 = 1_000_000_000;

/// The `ros2msg` definitions of this package's types (and of `builtin_interfaces/Time`).
pub(crate) fn definition(name: &str) -> Option<&'static str> {
    Some(match name {
        "std_msgs/Header" => "builtin_interfaces/Time stamp\nstring frame_id\n",
        "builtin_interfaces/Time" => "int32 sec\nuint32 nanosec\n",
        "std_msgs/Float32MultiArray" => "std_msgs/MultiArrayLayout layout\nfloat32[] data\n",
        "std_msgs/MultiArrayLayout" => "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
        "std_msgs/MultiArrayDimension" => "string label\nuint32 size\nuint32 stride\n",
        _ => return None,
    })
}

/// Writes a `builtin_interfaces/Time` of `nanos` since the epoch.
pub fn write_time(w: &mut CdrWriter, nanos: u64) -> Result<()> {
    let sec = i32::try_from(nanos / NANOS_PER_SECOND).map_err(|_| Error::TimeOutOfRange { nanos })?;
    w.i32(sec);
    #[allow(clippy::cast_possible_truncation, reason = "a remainder below 10^9")]
    w.u32((nanos % NANOS_PER_SECOND) as u32);
    Ok(())
}

/// Writes a `std_msgs/Header`.
pub fn write_header(w: &mut CdrWriter, nanos: u64, frame_id: &str) -> Result<()> {
    write_time(w, nanos)?;
    w.string(frame_id)
}

/// Reads a `builtin_interfaces/Time` as nanoseconds since the epoch (negative times refused).
pub fn read_time_ns(r: &mut CdrReader<'_>) -> Result<u64> {
    let (sec, nanosec) = (r.i32()?, r.u32()?);
    let sec = u64::try_from(sec).map_err(|_| Error::NegativeStamp)?;
    Ok(sec * NANOS_PER_SECOND + u64::from(nanosec))
}

/// Reads a `std_msgs/Header`: the stamp (ns) and the frame id.
pub fn read_header(r: &mut CdrReader<'_>) -> Result<(u64, String)> {
    Ok((read_time_ns(r)?, r.string()?))
}

/// Reads the value of a `std_msgs/msg/Float32` (`wide == false`) or `Float64` message.
pub fn read_float(r: &mut CdrReader<'_>, wide: bool) -> Result<f64> {
    if wide { r.f64() } else { Ok(f64::from(r.f32()?)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_round_trip_and_refuse_what_time_cannot_hold() {
        let mut w = CdrWriter::new();
        write_header(&mut w, 12 * NANOS_PER_SECOND + 345, "map").unwrap();
        let b = w.finish();
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(read_header(&mut r).unwrap(), (12 * NANOS_PER_SECOND + 345, "map".to_owned()));
        let past_2038 = (1u64 << 31) * NANOS_PER_SECOND;
        assert!(matches!(write_time(&mut CdrWriter::new(), past_2038), Err(Error::TimeOutOfRange { .. })));
        let mut w = CdrWriter::new();
        w.i32(-1);
        w.u32(0);
        let b = w.finish();
        assert!(matches!(read_time_ns(&mut CdrReader::new(&b).unwrap()), Err(Error::NegativeStamp)));
    }
}
