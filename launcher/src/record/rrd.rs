//! Recordings on disk: an observer that writes one `.rrd` file per episode (`launcher sim`) or
//! one for a whole trial (`launcher eval`).

use super::frame::{EpisodeFrame, StepFrame};
use super::scene_log::SceneLog;
use super::style::SceneStyle;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use yana_actor::observer::SceneObserver;
use yana_actor::sim::{Scene, StepOutcome};

/// Where the recordings go.
#[derive(Clone, Debug)]
enum Target {
    /// `DIR/episode_NNN.rrd`, one per episode, numbered from 1.
    PerEpisode(PathBuf),
    /// This one file, for the one episode observed.
    One(PathBuf),
}

/// Writes what it observes to `.rrd` files. Errors are kept and returned by [`Self::finish`]:
/// an observer cannot fail the scene it watches.
pub struct RrdRecorder {
    target: Target,
    style: SceneStyle,
    log: Option<(SceneLog, PathBuf)>,
    written: Vec<PathBuf>,
    error: Option<anyhow::Error>,
}

/// The path of episode `k`'s recording in `dir` (`episode_001.rrd` for the first).
pub fn episode_path(dir: &Path, k: u64) -> PathBuf {
    dir.join(format!("episode_{k:03}.rrd"))
}

impl RrdRecorder {
    /// One file per episode in `dir` (created if missing), `episode_001.rrd` first.
    pub fn per_episode(dir: &Path, style: SceneStyle) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("--record {}: cannot create the directory", dir.display()))?;
        Ok(Self::with(Target::PerEpisode(dir.to_path_buf()), style))
    }

    /// The one episode observed, into `file` (its directory must exist).
    pub fn one(file: PathBuf, style: SceneStyle) -> Result<Self> {
        Ok(Self::with(Target::One(file), style))
    }

    fn with(target: Target, style: SceneStyle) -> Self {
        Self { target, style, log: None, written: Vec::new(), error: None }
    }

    /// Closes the open recording and returns the files written, or the first error.
    pub fn finish(mut self) -> Result<Vec<PathBuf>> {
        self.close();
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.written),
        }
    }

    fn close(&mut self) {
        if let Some((log, path)) = self.log.take() {
            let flushed = log.stream().flush_blocking();
            self.keep(flushed.with_context(|| format!("cannot write {}", path.display())));
            self.written.push(path);
        }
    }

    fn keep<T>(&mut self, r: Result<T>) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }

    fn open(&mut self, episode: u64) -> Result<()> {
        let path = match &self.target {
            Target::PerEpisode(dir) => episode_path(dir, episode),
            Target::One(file) => file.clone(),
        };
        let id = path.file_stem().map_or_else(|| "yana".into(), |s| s.to_string_lossy().into_owned());
        let rec = re_sdk::RecordingStreamBuilder::new("yana")
            .recording_id(id)
            .save(&path)
            .with_context(|| format!("cannot create the recording {}", path.display()))?;
        self.log = Some((SceneLog::new(rec, self.style), path));
        Ok(())
    }
}

impl SceneObserver for RrdRecorder {
    fn episode_started(&mut self, scene: &Scene) {
        if matches!(self.target, Target::One(_)) && !self.written.is_empty() {
            return;
        }
        self.close();
        let episode = self.written.len() as u64 + 1;
        let logged = self.open(episode).and_then(|()| {
            let (log, path) = self.log.as_mut().context("no recording open")?;
            log.episode(&EpisodeFrame::of(scene), 0).with_context(|| format!("cannot log to {}", path.display()))
        });
        self.keep(logged);
    }

    fn stepped(&mut self, scene: &Scene, outcome: &StepOutcome) {
        if let Some((log, path)) = self.log.as_mut() {
            let r = log.step(&StepFrame::of(scene, Some(outcome)), i64::from(scene.episode_step())).with_context(|| format!("cannot log to {}", path.display()));
            self.keep(r);
        }
    }

    fn episode_ended(&mut self, _scene: &Scene) {
        if let Some((log, path)) = self.log.as_mut() {
            let r = log.trails().with_context(|| format!("cannot log to {}", path.display()));
            self.keep(r);
        }
        self.close();
    }
}
