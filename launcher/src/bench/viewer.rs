//! What the live viewer costs an actor: the actor's real step (policy inference, exploration,
//! 3 robots, one thread) with and without a [`LiveViewer`] streaming to a running Rerun
//! viewer, interleaved A/B rounds (20,000 scene steps each), medians and their ratio. Only with `--only viewer
//! --viewer ADDR` (it needs a viewer listening), so it is no part of the full table.

use super::{Table, median};
use crate::record::{LidarRays, LiveViewer, SceneStyle};
use anyhow::Result;
use yana_actor::bench::robot_steps_per_second_observed;
use yana_shared::config::RunConfig;

/// Rows `actor_robot_steps_per_s_3robots_plain`, `..._viewer` and `viewer_speed_ratio`.
pub(super) fn rows(t: &mut Table, quick: bool, runs: usize, addr: &str) -> Result<()> {
    eprintln!("viewer: the actor's step with and without streaming to {addr}");
    let steps = if quick { 300 } else { 20_000 };
    let style = SceneStyle { robot_radius: RunConfig::default().sim.robot_radius, lidar: LidarRays::Ego };
    let (mut plain, mut viewed, mut sent, mut dropped, mut skipped) = (Vec::new(), Vec::new(), 0, 0, 0);
    for r in 0..runs.max(3) {
        let seed = 42 + r as u64;
        plain.push(robot_steps_per_second_observed(3, 0, 0, steps, seed, true, None));
        let mut viewer = LiveViewer::connect(addr, &format!("bench-viewer-{r}"), style)?;
        // Connected (threads started, gRPC handshake done) before the clock starts.
        std::thread::sleep(std::time::Duration::from_millis(500));
        viewed.push(robot_steps_per_second_observed(3, 0, 0, steps, seed, true, Some(&mut viewer)));
        let c = viewer.close();
        (sent, dropped, skipped) = (sent + c.sent, dropped + c.dropped, skipped + c.skipped);
    }
    let (p, v) = (median(plain), median(viewed));
    t.push("actor_robot_steps_per_s_3robots_plain", p, "robot-steps/s");
    t.push("actor_robot_steps_per_s_3robots_viewer", v, "robot-steps/s");
    t.push("viewer_speed_ratio", v / p, "ratio");
    t.push("viewer_frames_sent", sent as f64, "frames");
    t.push("viewer_frames_dropped", dropped as f64, "frames");
    t.push("viewer_steps_skipped", skipped as f64, "steps");
    Ok(())
}
