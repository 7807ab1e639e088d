//! Scalar metrics of a run, in long format (`time_s,scene_steps,updates,name,value`), with
//! CleanRL's namespaced names (`charts/…`, `losses/…`, `counts/…`), and the same scalars as
//! TensorBoard events in the run directory ([`crate::tensorboard`]), the scene step as the
//! step.

use crate::tensorboard::EventWriter;
use std::path::Path;
use std::time::Instant;
use yana_shared::csv_file::{Appender, CsvError};

/// The columns of `metrics.csv`.
pub const METRICS_HEADER: [&str; 5] = ["time_s", "scene_steps", "updates", "name", "value"];

/// Appends metric rows to a CSV file.
pub struct Metrics {
    out: Appender,
    events: EventWriter,
    start: Instant,
    time_offset: f64,
}

fn io(e: CsvError) -> std::io::Error {
    match e {
        CsvError::Io { source, .. } => source,
        other => std::io::Error::other(other.to_string()),
    }
}

impl Metrics {
    /// Opens (appending) or creates `path`; `time_offset` continues the clock of a resumed run.
    /// A row that a killed learner left half-written is dropped first, so rows never join.
    pub fn open(path: &Path, time_offset: f64) -> std::io::Result<Self> {
        let out = Appender::open(path, &METRICS_HEADER).map_err(io)?;
        let events = EventWriter::create(path.parent().unwrap_or(Path::new(".")))?;
        Ok(Self { out, events, start: Instant::now(), time_offset })
    }

    /// Seconds since the run began.
    pub fn elapsed(&self) -> f64 {
        self.time_offset + self.start.elapsed().as_secs_f64()
    }

    /// One row.
    pub fn log(&mut self, scene_steps: u64, updates: u64, name: &str, value: f64) -> std::io::Result<()> {
        self.out.write([format!("{:.3}", self.elapsed()), scene_steps.to_string(), updates.to_string(), name.to_string(), value.to_string()]).map_err(io)?;
        self.events.scalar(name, scene_steps, value)
    }

    /// Pushes buffered rows to the files.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush().map_err(io)?;
        self.events.flush()
    }
}
