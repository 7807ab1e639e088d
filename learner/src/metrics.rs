//! Scalar metrics of a run, in long format (`time_s,scene_steps,updates,name,value`), with
//! CleanRL's namespaced names (`charts/…`, `losses/…`, `counts/…`), and the same scalars as
//! TensorBoard events in the run directory ([`crate::tensorboard`]), the scene step as the
//! step.

use crate::tensorboard::EventWriter;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

/// Appends metric rows to a CSV file.
pub struct Metrics {
    out: BufWriter<File>,
    events: EventWriter,
    start: Instant,
    time_offset: f64,
}

impl Metrics {
    /// Opens (appending) or creates `path`; `time_offset` continues the clock of a resumed run.
    pub fn open(path: &Path, time_offset: f64) -> std::io::Result<Self> {
        let new = !path.exists() || std::fs::metadata(path)?.len() == 0;
        let mut out = BufWriter::new(std::fs::OpenOptions::new().create(true).append(true).open(path)?);
        if new {
            writeln!(out, "time_s,scene_steps,updates,name,value")?;
        }
        let events = EventWriter::create(path.parent().unwrap_or(Path::new(".")))?;
        Ok(Self { out, events, start: Instant::now(), time_offset })
    }

    /// Seconds since the run began.
    pub fn elapsed(&self) -> f64 {
        self.time_offset + self.start.elapsed().as_secs_f64()
    }

    /// One row.
    pub fn log(&mut self, scene_steps: u64, updates: u64, name: &str, value: f64) -> std::io::Result<()> {
        writeln!(self.out, "{:.3},{scene_steps},{updates},{name},{value}", self.elapsed())?;
        self.events.scalar(name, scene_steps, value)
    }

    /// Pushes buffered rows to the files.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()?;
        self.events.flush()
    }
}
