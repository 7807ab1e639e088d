//! `launcher sim`: episodes driven by a hand-written controller, to see the simulator work.
//!
//! The controller turns towards the goal and slows down when the lidar sees something close
//! ahead; it is a sanity check of the scene, not a baseline. With `--record DIR`, every
//! episode becomes `DIR/episode_NNN.rrd` (see [`crate::record`]) and `DIR/episode_NNN.json`,
//! the simulator's own account of how it ended (steps, each robot's final pose and ending).

use crate::cli::SimArgs;
use crate::record::{RrdRecorder, SceneStyle, summary::EpisodeSummary};
use anyhow::{Context, Result};
use std::time::Instant;
use yana_actor::sim::{Ending, Scene};
use yana_shared::config::RunConfig;
use yana_actor::observer::SceneObserver;
use yana_shared::state::AgentRecord;

/// The normalised action of a go-to-goal controller with a crude brake.
fn controller(r: &AgentRecord) -> [f32; 2] {
    let heading_error = r.sin_theta.atan2(r.cos_theta);
    let ahead = r.lidar[7..13].iter().copied().fold(f32::INFINITY, f32::min);
    let speed = if heading_error.abs() > 0.6 || ahead < 0.7 { -0.6 } else { 1.0 };
    [speed, (2.0 * heading_error).clamp(-1.0, 1.0)]
}

/// Runs the episodes and prints one line per episode.
pub fn run(args: &SimArgs) -> Result<()> {
    let mut cfg = RunConfig::load_or_default(args.config.as_deref())?;
    if let Some(n) = args.robots {
        cfg.sim.robots = n;
        // n robots, every episode: fewer than the config's least is what was asked for.
        cfg.sim.robots_min = cfg.sim.robots_min.map(|m| m.min(n.max(1)));
    }
    if let Some(s) = args.seed {
        cfg.train.seed = s;
    }
    cfg.validate("command line").context("--robots/--seed")?;
    if args.ros2 {
        #[cfg(feature = "ros2")]
        return crate::ros2::sim_bridge::run(args, &cfg);
        #[cfg(not(feature = "ros2"))]
        return crate::unbuilt::ros2();
    }
    let mut recorder = match &args.record {
        Some(dir) => Some(RrdRecorder::per_episode(dir, SceneStyle { robot_radius: cfg.sim.robot_radius, lidar: args.lidar })?),
        None => None,
    };
    let mut scene = Scene::new(&cfg, cfg.train.seed)?;
    let start = Instant::now();
    let mut total_steps = 0u64;
    for episode in 1..=args.episodes {
        if episode > 1 {
            scene.reset()?;
        }
        if let Some(r) = recorder.as_mut() {
            r.episode_started(&scene);
        }
        loop {
            let actions: Vec<[f32; 2]> = scene.records().iter().map(controller).collect();
            total_steps += 1;
            let out = scene.step(&actions);
            if let Some(r) = recorder.as_mut() {
                r.stepped(&scene, &out);
            }
            if out.episode_over {
                break;
            }
        }
        if let (Some(r), Some(dir)) = (recorder.as_mut(), &args.record) {
            r.episode_ended(&scene);
            EpisodeSummary::of(&scene, u64::from(episode)).write(&dir.join(format!("episode_{episode:03}.json")))?;
        }
        let endings: Vec<String> = scene
            .stats()
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let e = match s.ending {
                    Some(Ending::Goal) => "goal",
                    Some(Ending::Collision) => "collision",
                    Some(Ending::Timeout) | None => "timeout",
                };
                format!("robot {i}: {e} after {} steps, {:.2} m, return {:.1}", s.steps, s.distance, s.episode_return)
            })
            .collect();
        println!("episode {episode} ({} scene steps): {}", scene.episode_step(), endings.join("; "));
    }
    println!(
        "{total_steps} scene steps of {} robots in {:.3} s",
        cfg.sim.robots,
        start.elapsed().as_secs_f64()
    );
    if let (Some(r), Some(dir)) = (recorder, &args.record) {
        let files = r.finish()?;
        eprintln!("sim: {} recordings in {} (open one with `rerun FILE.rrd`)", files.len(), dir.display());
    }
    Ok(())
}
