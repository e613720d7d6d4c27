//! CDR, the encoding of ROS 2 messages on the wire and in rosbag2's MCAP files: a 4-byte
//! encapsulation header (`00 01 00 00` for plain little-endian CDR, XCDR1), then each field
//! aligned to its own size (at most 8) from the start of the payload. Strings are a `uint32`
//! length that counts the terminating NUL, the bytes and the NUL; sequences are a `uint32`
//! count and the elements.
//!
//! Encoded here rather than through a serde-based CDR crate: the messages terrawatt speaks are
//! fixed, and a serde derive would have to mirror each ROS message anyway.

use crate::error::{Error, Result, u32_of};

/// A CDR encoder (little-endian, XCDR1 "plain").
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// An empty message: the encapsulation header `00 01 00 00` (CDR, little-endian).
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
        self.u32(u32_of(s.len() + 1, "a string's length")?);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }

    /// The length of a sequence whose elements follow.
    pub fn len(&mut self, n: usize) -> Result<()> {
        self.u32(u32_of(n, "a sequence's length")?);
        Ok(())
    }

    /// `int8[]`.
    pub fn i8_sequence(&mut self, v: &[i8]) -> Result<()> {
        self.len(v.len())?;
        self.buf.extend(v.iter().map(|&b| b.to_le_bytes()[0]));
        Ok(())
    }

    /// The encoded message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// A bounds-checked CDR decoder (little- or big-endian, as the encapsulation header says).
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole message (the 4-byte encapsulation header first).
    pub fn new(data: &'a [u8]) -> Result<Self> {
        let Some(header) = data.get(..4) else { return Err(Error::NoHeader { len: data.len() }) };
        let little = match header[1] {
            0x00 | 0x02 => false,
            0x01 | 0x03 => true,
            other => return Err(Error::Encapsulation(other)),
        };
        Ok(Self { data, pos: 4, little })
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N]> {
        // Alignment is relative to the payload (after the 4-byte header).
        while !(self.pos - 4).is_multiple_of(N.min(8)) {
            self.pos += 1;
        }
        let bytes = self
            .pos
            .checked_add(N)
            .and_then(|end| self.data.get(self.pos..end))
            .and_then(|b| <[u8; N]>::try_from(b).ok())
            .ok_or(Error::Truncated { len: self.data.len() })?;
        self.pos += N;
        Ok(bytes)
    }

    /// `uint32`.
    pub fn u32(&mut self) -> Result<u32> {
        let b = self.take::<4>()?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    /// `int32`.
    pub fn i32(&mut self) -> Result<i32> {
        let b = self.take::<4>()?;
        Ok(if self.little { i32::from_le_bytes(b) } else { i32::from_be_bytes(b) })
    }

    /// `float32`.
    pub fn f32(&mut self) -> Result<f32> {
        let b = self.take::<4>()?;
        Ok(if self.little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) })
    }

    /// `float64`.
    pub fn f64(&mut self) -> Result<f64> {
        let b = self.take::<8>()?;
        Ok(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    /// `string`, without its NUL (invalid UTF-8 replaced).
    pub fn string(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        if n == 0 {
            return Ok(String::new());
        }
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let Some(end) = end else { return Err(Error::StringPastEnd { len: n }) };
        let bytes = &self.data[self.pos..end - 1];
        self.pos = end;
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_align_from_the_payload_start() {
        let mut c = CdrWriter::new();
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

    #[test]
    fn the_reader_reads_what_the_writer_wrote() {
        let mut c = CdrWriter::new();
        c.u16(7);
        c.f64(-2.5);
        c.string("map").unwrap();
        c.i32(-4);
        c.f32(1.5);
        let b = c.finish();
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.take::<2>().unwrap(), 7u16.to_le_bytes());
        assert_eq!(r.f64().unwrap().to_bits(), (-2.5f64).to_bits());
        assert_eq!(r.string().unwrap(), "map");
        assert_eq!(r.i32().unwrap(), -4);
        assert_eq!(r.f32().unwrap().to_bits(), 1.5f32.to_bits());
        assert!(matches!(r.u32(), Err(Error::Truncated { len }) if len == b.len()));
    }

    #[test]
    fn malformed_messages_are_errors() {
        assert!(matches!(CdrReader::new(&[0, 1]), Err(Error::NoHeader { len: 2 })));
        assert!(matches!(CdrReader::new(&[0, 9, 0, 0]), Err(Error::Encapsulation(9))));
        let mut big_endian = CdrReader::new(&[0, 0, 0, 0, 0, 0, 0, 5]).unwrap();
        assert_eq!(big_endian.u32().unwrap(), 5);
        let mut long_string = CdrReader::new(&[0, 1, 0, 0, 200, 0, 0, 0, b'a']).unwrap();
        assert!(matches!(long_string.string(), Err(Error::StringPastEnd { len: 200 })));
    }
}
