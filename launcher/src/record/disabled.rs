//! Stand-ins for the recorders when the `rerun` feature is off: constructing one fails with
//! [`super::available`]'s message.

use super::style::SceneStyle;
use anyhow::Result;
use std::path::{Path, PathBuf};
use yana_actor::observer::SceneObserver;
use yana_actor::sim::{Scene, StepOutcome};

/// Stands in for the `.rrd` writer; cannot be made.
pub struct RrdRecorder(());

impl RrdRecorder {
    /// Fails: no `rerun` feature.
    pub fn per_episode(_dir: &Path, _style: SceneStyle) -> Result<Self> {
        super::available().map(|()| Self(()))
    }

    /// Fails: no `rerun` feature.
    pub fn one(_file: PathBuf, _style: SceneStyle) -> Result<Self> {
        super::available().map(|()| Self(()))
    }

    /// Never reached.
    pub fn finish(self) -> Result<Vec<PathBuf>> {
        Ok(Vec::new())
    }
}

impl SceneObserver for RrdRecorder {
    fn episode_started(&mut self, _scene: &Scene) {}
    fn stepped(&mut self, _scene: &Scene, _outcome: &StepOutcome) {}
}

/// Stands in for the live viewer; cannot be made.
pub struct LiveViewer(());

impl LiveViewer {
    /// Fails: no `rerun` feature.
    pub fn connect(_addr: &str, _recording_id: &str, _style: SceneStyle) -> Result<Self> {
        super::available().map(|()| Self(()))
    }
}

impl SceneObserver for LiveViewer {
    fn episode_started(&mut self, _scene: &Scene) {}
    fn stepped(&mut self, _scene: &Scene, _outcome: &StepOutcome) {}
}
