//! How an episode ended, in the simulator's own numbers: written beside its recording
//! (`episode_NNN.json`) so that a reader of the `.rrd` can check it against the simulator.

use anyhow::{Context, Result};
use serde::Serialize;
use std::path::Path;
use yana_actor::sim::{Ending, Scene};

/// An episode at its end.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeSummary {
    /// The episode's number, from 1.
    pub episode: u64,
    /// Scene steps it took.
    pub steps: u32,
    /// Static obstacles in its room.
    pub obstacles: usize,
    /// Machines in it.
    pub machinery: usize,
    /// Walkers in it.
    pub walkers: usize,
    /// Each robot at the end, in robot order.
    pub robots: Vec<RobotEnd>,
}

/// A robot at the end of an episode.
#[derive(Clone, Debug, Serialize)]
pub struct RobotEnd {
    /// Position, metres.
    pub x: f32,
    /// Position, metres.
    pub y: f32,
    /// Heading, radians.
    pub heading: f32,
    /// `goal`, `collision` or `timeout`.
    pub ending: &'static str,
}

impl EpisodeSummary {
    /// The episode `scene` just finished, numbered `episode`.
    pub fn of(scene: &Scene, episode: u64) -> Self {
        let robots = scene
            .robots()
            .iter()
            .zip(scene.stats())
            .map(|(r, s)| RobotEnd {
                x: r.pose.x,
                y: r.pose.y,
                heading: r.pose.heading,
                ending: match s.ending {
                    Some(Ending::Goal) => "goal",
                    Some(Ending::Collision) => "collision",
                    Some(Ending::Timeout) | None => "timeout",
                },
            })
            .collect();
        Self {
            episode,
            steps: scene.episode_step(),
            obstacles: scene.world().obstacles.len(),
            machinery: scene.machines().len(),
            walkers: scene.walkers().len(),
            robots,
        }
    }

    /// Writes it as JSON to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self).context("serialise the episode summary")?;
        std::fs::write(path, json + "\n").with_context(|| format!("cannot write {}", path.display()))
    }
}
