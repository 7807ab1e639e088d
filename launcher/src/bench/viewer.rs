//! What the live viewer costs an actor: the actor's real step (policy inference, exploration,
//! 3 robots, one thread) with and without a [`LiveViewer`] streaming to a running Rerun
//! viewer, interleaved A/B rounds, medians and their ratio. Only with `--only viewer
//! --viewer ADDR` (it needs a viewer listening), so it is no part of the full table.
//!
//! Two measures. The speed ratio (steps a second with the viewer over without) is what a user
//! sees, but on a small machine it mostly measures what else is running: the viewer's threads
//! and the viewer process take the other core, or, when that core is busy, the actor's. The
//! CPU share does not depend on the load: the CPU time the viewer adds to the actor's process
//! (its drawing thread and the Rerun SDK's batcher and gRPC threads: the process's CPU time,
//! terminated threads included, minus the actor thread's, less the same difference without a
//! viewer) over the actor thread's own CPU time. At most that much of the actor's speed is at
//! stake where every core is busy.

use super::{Table, median};
use crate::record::{LidarRays, LiveViewer, SceneStyle};
use anyhow::{Context, Result};
use yana_actor::bench::robot_steps_per_second_observed;
use yana_shared::config::RunConfig;

/// The process's CPU time so far (all its threads, terminated ones included), seconds:
/// `utime + stime` of `/proc/self/stat`, in the kernel's 100 Hz user ticks.
fn process_cpu_s() -> Result<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").context("/proc/self/stat")?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = stat.rsplit_once(')').map(|(_, r)| r).context("/proc/self/stat: no command name")?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).context("/proc/self/stat: utime/stime");
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name's ')'.
    Ok((ticks(11)? + ticks(12)?) / 100.0)
}

/// The calling thread's CPU time so far, seconds (`/proc/thread-self/schedstat`, ns).
fn thread_cpu_s() -> Result<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").context("/proc/thread-self/schedstat")?;
    let ns: f64 = s.split_whitespace().next().and_then(|v| v.parse().ok()).context("/proc/thread-self/schedstat: run time")?;
    Ok(ns / 1e9)
}

/// The process's and the calling thread's CPU clocks at a moment, to measure a stretch by.
struct CpuMark {
    process: f64,
    thread: f64,
}

impl CpuMark {
    fn now() -> Result<Self> {
        Ok(Self { process: process_cpu_s()?, thread: thread_cpu_s()? })
    }

    /// The calling thread's CPU seconds since the mark.
    fn thread_s(&self) -> Result<f64> {
        Ok(thread_cpu_s()? - self.thread)
    }

    /// The CPU seconds of the process's other threads since the mark, given the calling
    /// thread's own, `thread_s`.
    fn others_s(&self, thread_s: f64) -> Result<f64> {
        Ok((process_cpu_s()? - self.process - thread_s).max(0.0))
    }
}

/// Rows `actor_robot_steps_per_s_3robots_plain`, `..._viewer`, `viewer_speed_ratio` and
/// `viewer_cpu_share`, and the frames sent, dropped and skipped.
pub(super) fn rows(t: &mut Table, quick: bool, runs: usize, addr: &str) -> Result<()> {
    eprintln!("viewer: the actor's step with and without streaming to {addr}");
    let steps = if quick { 300 } else { 60_000 };
    let style = SceneStyle { robot_radius: RunConfig::default().sim.robot_radius, lidar: LidarRays::Ego };
    let (mut plain, mut viewed, mut shares) = (Vec::new(), Vec::new(), Vec::new());
    let (mut sent, mut dropped, mut skipped) = (0, 0, 0);
    for r in 0..runs.max(3) {
        let seed = 42 + r as u64;
        let mark = CpuMark::now()?;
        let p = robot_steps_per_second_observed(3, 0, 0, steps, seed, true, None);
        let p_other = mark.others_s(mark.thread_s()?)?;
        let mut viewer = LiveViewer::connect(addr, &format!("bench-viewer-{r}"), style)?;
        // Connected (threads started, gRPC handshake done) before the clock starts.
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mark = CpuMark::now()?;
        let v = robot_steps_per_second_observed(3, 0, 0, steps, seed, true, Some(&mut viewer));
        let actor = mark.thread_s()?;
        // Closing (the last frames' encoding and send) inside the measurement.
        let c = viewer.close();
        let v_other = mark.others_s(actor)?;
        (sent, dropped, skipped) = (sent + c.sent, dropped + c.dropped, skipped + c.skipped);
        eprintln!("  round {r}: {p:.0} / {v:.0} robot-steps/s plain / viewed; other threads {p_other:.3} / {v_other:.3} s CPU beside the actor's {actor:.3} s");
        plain.push(p);
        viewed.push(v);
        shares.push((v_other - p_other).max(0.0) / actor.max(1e-9));
    }
    let ratios: Vec<f64> = viewed.iter().zip(&plain).map(|(v, p)| v / p).collect();
    t.push("actor_robot_steps_per_s_3robots_plain", median(plain), "robot-steps/s");
    t.push("actor_robot_steps_per_s_3robots_viewer", median(viewed), "robot-steps/s");
    t.push("viewer_speed_ratio", median(ratios), "ratio");
    t.push("viewer_cpu_share", median(shares), "ratio");
    t.push("viewer_frames_sent", sent as f64, "frames");
    t.push("viewer_frames_dropped", dropped as f64, "frames");
    t.push("viewer_steps_skipped", skipped as f64, "steps");
    Ok(())
}
