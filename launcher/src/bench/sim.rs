//! Simulator: robot-steps/s on the calling thread (one core) with random actions, beside the
//! actor's real step (policy inference and exploration noise) as the figure a run gets.

use super::{Table, median};
use yana_actor::bench::robot_steps_per_second;

/// Section 1 of the bench: 1, 3 and 8 robots.
pub(super) fn rows(t: &mut Table, quick: bool, runs: usize) {
    eprintln!("1. simulator, one thread");
    for robots in [1usize, 3, 8] {
        let steps = if quick { 500 } else { 50_000 };
        let v = median((0..runs).map(|r| robot_steps_per_second(robots, steps, 42 + r as u64, false)).collect());
        t.push(format!("sim_robot_steps_per_s_{robots}robots"), v, "robot-steps/s");
        let isteps = if quick { 20 } else { 1_000 };
        let v = median((0..runs).map(|r| robot_steps_per_second(robots, isteps, 42 + r as u64, true)).collect());
        t.push(format!("actor_robot_steps_per_s_{robots}robots"), v, "robot-steps/s");
    }
}
