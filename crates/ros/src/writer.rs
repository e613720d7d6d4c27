//! MCAP files of ROS 2 messages, written with the `mcap` crate (profile `ros2`, CDR payloads,
//! `ros2msg` schemas): what Foxglove, rerun and `ros2 bag play` open.

use std::collections::BTreeMap;
use std::io::Cursor;

use crate::error::{Error, Result};
use crate::schema::schema;

/// An MCAP file in memory: ROS 2 messages on topics, each with its schema.
pub struct McapFile {
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    /// Per topic: the channel id and the next message's sequence number.
    channels: BTreeMap<String, (u16, u32)>,
}

impl std::fmt::Debug for McapFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapFile").field("channels", &self.channels).finish_non_exhaustive()
    }
}

impl McapFile {
    /// An empty file (no compression: the files are small and every reader opens them).
    pub fn new() -> Result<Self> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .create(Cursor::new(Vec::new()))
            .map_err(|source| Error::McapWrite { what: "starting the MCAP file", source })?;
        Ok(Self { writer, channels: BTreeMap::new() })
    }

    /// Writes one CDR message of type `schema_name` on `topic` at `nanos` (log and publish time).
    pub fn write(&mut self, topic: &str, schema_name: &str, nanos: u64, data: &[u8]) -> Result<()> {
        let write = |source| Error::McapWrite { what: "writing a message", source };
        let (channel_id, sequence) = match self.channels.get(topic) {
            Some(&entry) => entry,
            None => {
                let text = schema(schema_name).ok_or_else(|| Error::NoSchema(schema_name.to_owned()))?;
                let schema_id = self.writer.add_schema(schema_name, "ros2msg", text.as_bytes()).map_err(write)?;
                let id = self.writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new()).map_err(write)?;
                (id, 0)
            }
        };
        self.channels.insert(topic.to_owned(), (channel_id, sequence.wrapping_add(1)));
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader { channel_id, sequence, log_time: nanos, publish_time: nanos },
                data,
            )
            .map_err(write)
    }

    /// The file's bytes.
    pub fn finish(mut self) -> Result<Vec<u8>> {
        self.writer.finish().map_err(|source| Error::McapWrite { what: "finishing the MCAP file", source })?;
        Ok(self.writer.into_inner().into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_type_without_a_schema_is_refused() {
        let mut f = McapFile::new().unwrap();
        assert!(matches!(f.write("/x", "sensor_msgs/msg/Image", 0, &[]), Err(Error::NoSchema(_))));
        let bytes = f.finish().unwrap();
        assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "the MCAP magic");
    }
}
