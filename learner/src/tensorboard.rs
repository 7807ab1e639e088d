//! TensorBoard event files: every scalar of `metrics.csv` also goes to
//! `RUN_DIR/events.out.tfevents.<secs>.<host>.<pid>.yana`, with the scene step as the step,
//! so `tensorboard --logdir runs` shows every run of a `runs/` folder side by side.
//!
//! The file is TensorFlow's record framing around `tensorboard.Event` protocol buffers:
//! each record is `length u64 LE, masked CRC-32C of the length, the bytes, masked CRC-32C of
//! the bytes`, the mask being `((crc >> 15) | (crc << 17)) + 0xa282ead8`. The first event
//! names the format (`brain.Event:2`); each scalar is an event with a summary holding one
//! value (`tag`, `simple_value`). Only the messages and fields TensorBoard's reader needs are
//! declared here (`prost`'s derive, field numbers of `tensorboard/compat/proto/event.proto`
//! and `summary.proto`). A resumed run writes a new file beside the old one: TensorBoard
//! reads them all.

use prost::Message;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// `tensorboard.Event`: the fields yana writes.
#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    /// Seconds since the epoch.
    #[prost(double, tag = "1")]
    wall_time: f64,
    /// The step (the run's scene steps).
    #[prost(int64, tag = "2")]
    step: i64,
    /// `brain.Event:2` in the first event of a file.
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    /// The scalars.
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
}

/// `tensorboard.Summary`.
#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

/// `tensorboard.Summary.Value` with a `simple_value`. The value is one of a `oneof`, so it
/// must be written even when it is 0 (a plain proto3 field would leave a 0 out, and
/// TensorBoard would then see a value of no kind and drop it): hence `optional`.
#[derive(Clone, PartialEq, prost::Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    (crc.rotate_right(15)).wrapping_add(0xa282_ead8)
}

/// Appends scalar events to one event file of a run directory.
pub struct EventWriter {
    out: BufWriter<File>,
    path: PathBuf,
    buf: Vec<u8>,
}

impl EventWriter {
    /// Creates a new event file in `dir` and writes its version event.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname").map(|h| h.trim().to_string()).unwrap_or_else(|_| "host".into());
        let path = yana_shared::run::RunPaths::new(dir).tensorboard_events(now.as_secs(), &host, std::process::id());
        let out = BufWriter::new(std::fs::OpenOptions::new().create(true).append(true).open(&path)?);
        let mut w = Self { out, path, buf: Vec::with_capacity(128) };
        w.write(&Event { wall_time: now.as_secs_f64(), step: 0, file_version: Some("brain.Event:2".into()), summary: None })?;
        Ok(w)
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// One scalar at `step`.
    pub fn scalar(&mut self, tag: &str, step: u64, value: f64) -> std::io::Result<()> {
        let wall_time = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default().as_secs_f64();
        let summary = Summary { value: vec![SummaryValue { tag: tag.to_string(), simple_value: Some(value as f32) }] };
        self.write(&Event { wall_time, step: step as i64, file_version: None, summary: Some(summary) })
    }

    fn write(&mut self, e: &Event) -> std::io::Result<()> {
        self.buf.clear();
        e.encode(&mut self.buf).map_err(std::io::Error::other)?;
        let len = (self.buf.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(&self.buf)?;
        self.out.write_all(&masked_crc(&self.buf).to_le_bytes())
    }

    /// Pushes buffered events to the file.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads the records back with the framing checked, for the round trip below.
    fn records(bytes: &[u8]) -> Vec<Event> {
        let mut out = Vec::new();
        let mut at = 0;
        while at < bytes.len() {
            let len_bytes = &bytes[at..at + 8];
            let len = u64::from_le_bytes(len_bytes.try_into().expect("8")) as usize;
            assert_eq!(u32::from_le_bytes(bytes[at + 8..at + 12].try_into().expect("4")), masked_crc(len_bytes));
            let data = &bytes[at + 12..at + 12 + len];
            assert_eq!(u32::from_le_bytes(bytes[at + 12 + len..at + 16 + len].try_into().expect("4")), masked_crc(data));
            out.push(Event::decode(data).expect("an event"));
            at += 16 + len;
        }
        out
    }

    #[test]
    fn events_are_framed_and_decode_to_what_was_written() {
        // CRC-32C of "123456789" is 0xE3069283 (the standard check value).
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
        let dir = std::env::temp_dir().join(format!("yana-tb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let mut w = EventWriter::create(&dir).expect("create");
        w.scalar("charts/SPS", 120, 151.5).expect("write");
        w.scalar("losses/critic_loss", 240, 0.25).expect("write");
        w.scalar("counts/rejected", 300, 0.0).expect("write");
        w.flush().expect("flush");
        let events = records(&std::fs::read(w.path()).expect("read"));
        assert_eq!(events.len(), 4);
        assert_eq!(events[0].file_version.as_deref(), Some("brain.Event:2"));
        let v = &events[2].summary.as_ref().expect("summary").value[0];
        assert_eq!((events[2].step, v.tag.as_str(), v.simple_value), (240, "losses/critic_loss", Some(0.25)));
        // A zero is written, not left out as a proto3 default would be.
        assert_eq!(events[3].summary.as_ref().expect("summary").value[0].simple_value, Some(0.0));
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
