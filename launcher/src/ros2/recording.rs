//! What a node sent and received, as an MCAP file in the ROS 2 bag format: one channel per
//! topic (`/robot_1/scan`, ...), message encoding `cdr` (each payload the 4-byte CDR
//! encapsulation header and the little-endian CDR body, as on the wire), schema encoding
//! `ros2msg` ([`super::msgs::schema`]). `ros2 bag`, Foxglove and the Python `mcap-ros2-support`
//! reader open it. Log time: nanoseconds since the Unix epoch when the node took or sent the
//! message; publish time: the message's own stamp where it has one, else the log time.

use super::msgs::{RosMessage, schema};
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// An MCAP file being written.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<(&'static str, &'static str), u16>,
    channels: HashMap<String, u16>,
    sequence: u32,
    messages: u64,
}

/// The CDR encapsulation header of a little-endian plain-CDR payload (ROS 2's).
const CDR_LE: [u8; 4] = [0, 1, 0, 0];

/// The time now in nanoseconds since the Unix epoch.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// Appends `msg` on `topic` to `recorder`, if there is one, taken or sent now and stamped
/// `stamp` (now without one); a recording that fails is stopped with a warning (the node
/// goes on driving).
pub fn write_or_stop<M: RosMessage + Serialize>(recorder: &mut Option<Recorder>, topic: &str, msg: &M, stamp: Option<super::msgs::Time>) {
    if let Some(r) = recorder.as_mut() {
        let log = now_ns();
        if let Err(e) = r.write(topic, msg, log, stamp.map_or(log, |t| t.as_nanos())) {
            tracing::warn!("recording stopped: {e:#}");
            *recorder = None;
        }
    }
}

impl Recorder {
    /// Creates `path` (replacing a file there).
    pub fn create(path: &Path) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("--record {}: cannot create the file", path.display()))?;
        let writer = mcap::Writer::new(BufWriter::new(file)).with_context(|| format!("--record {}: cannot start an MCAP file", path.display()))?;
        Ok(Self { path: path.to_path_buf(), writer, schemas: HashMap::new(), channels: HashMap::new(), sequence: 0, messages: 0 })
    }

    /// Appends `msg` on `topic` (absolute, e.g. `/robot_1/cmd_vel`) taken or sent at
    /// `log_time_ns`, stamped `publish_time_ns`.
    pub fn write<M: RosMessage + Serialize>(&mut self, topic: &str, msg: &M, log_time_ns: u64, publish_time_ns: u64) -> Result<()> {
        let channel = match self.channels.get(topic) {
            Some(&c) => c,
            None => {
                let schema_id = match self.schemas.get(&M::TYPE) {
                    Some(&s) => s,
                    None => {
                        let name = format!("{}/msg/{}", M::TYPE.0, M::TYPE.1);
                        let s = self.writer.add_schema(&name, "ros2msg", schema::<M>().as_bytes()).with_context(|| format!("{}: schema {name}", self.path.display()))?;
                        self.schemas.insert(M::TYPE, s);
                        s
                    }
                };
                let c = self.writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new()).with_context(|| format!("{}: channel {topic}", self.path.display()))?;
                self.channels.insert(topic.to_string(), c);
                c
            }
        };
        let mut data = CDR_LE.to_vec();
        data.extend(cdr_encoding::to_vec::<M, byteorder::LittleEndian>(msg).with_context(|| format!("{}: encoding a message of {topic}", self.path.display()))?);
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: self.sequence, log_time: log_time_ns, publish_time: publish_time_ns };
        self.writer.write_to_known_channel(&header, &data).with_context(|| format!("{}: writing a message of {topic}", self.path.display()))?;
        self.messages += 1;
        Ok(())
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<u64> {
        self.writer.finish().with_context(|| format!("{}: cannot finish the MCAP file", self.path.display()))?;
        Ok(self.messages)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Twist, Vector3};

    #[test]
    fn a_recording_reads_back_with_its_schemas_channels_and_cdr_payloads() {
        let dir = std::env::temp_dir().join(format!("yana-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("r.mcap");
        let mut r = Recorder::create(&path).expect("create");
        let t = Twist { linear: Vector3 { x: 0.3, ..Default::default() }, angular: Vector3 { z: -0.2, ..Default::default() } };
        r.write("/robot_1/cmd_vel", &t, 5, 5).expect("write");
        r.write("/robot_1/cmd_vel", &t, 6, 6).expect("write");
        assert_eq!(r.finish().expect("finish"), 2);
        let bytes = std::fs::read(&path).expect("read");
        let messages: Vec<_> = mcap::MessageStream::new(&bytes).expect("mcap").collect::<Result<_, _>>().expect("messages");
        assert_eq!(messages.len(), 2);
        let m = &messages[1];
        assert_eq!((m.channel.topic.as_str(), m.channel.message_encoding.as_str(), m.log_time), ("/robot_1/cmd_vel", "cdr", 6));
        let schema = m.channel.schema.as_ref().expect("a schema");
        assert_eq!((schema.name.as_str(), schema.encoding.as_str()), ("geometry_msgs/msg/Twist", "ros2msg"));
        assert!(String::from_utf8_lossy(&schema.data).contains("MSG: geometry_msgs/Vector3\nfloat64 x"));
        assert_eq!(&m.data[..4], &CDR_LE);
        let back: Twist = cdr_encoding::from_bytes::<Twist, byteorder::LittleEndian>(&m.data[4..]).expect("decodes").0;
        assert_eq!(back, t);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
