//! Simulator: robot-steps/s on the calling thread (one core) with random actions, beside the
//! actor's real step (policy inference and exploration noise) as the figure a run gets, and a
//! shared space of 3 robots, 2 machines and 6 walkers, in the exact world and in imperfect ones.

use super::{Table, median};
use yana_actor::bench::{robot_steps_per_second, robot_steps_per_second_among, robot_steps_per_second_imperfect};
use yana_shared::config::{EdgeSource, ObservationConfig};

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
    // A shared space: 3 robots among 2 machines and 6 walkers (ORCA for every walker).
    let steps = if quick { 500 } else { 50_000 };
    let v = median((0..runs).map(|r| robot_steps_per_second_among(3, 2, 6, steps, 42 + r as u64, false)).collect());
    t.push("sim_robot_steps_per_s_3robots_2machinery_6walkers", v, "robot-steps/s");
    imperfect_rows(t, quick, runs);
}

/// The shared space's scenes in the exact world and in imperfect ones.
pub(super) fn imperfect_rows(t: &mut Table, quick: bool, runs: usize) {
    let steps = if quick { 500 } else { 50_000 };
    // The same scenes in an imperfect world (`[observation]`): the realistic level with shared
    // edges, and with perceived edges (line of sight and a tracker for every pair), beside the
    // exact world in the same run.
    let realistic = ObservationConfig::realistic();
    let perceived = ObservationConfig { edges: EdgeSource::Perceived, ..realistic };
    for (name, observation) in [("exact", ObservationConfig::default()), ("realistic", realistic), ("perceived", perceived)] {
        let v = median((0..runs).map(|r| robot_steps_per_second_imperfect(3, 2, 6, steps, 42 + r as u64, observation)).collect());
        t.push(format!("sim_robot_steps_per_s_3robots_2machinery_6walkers_{name}"), v, "robot-steps/s");
    }
}
