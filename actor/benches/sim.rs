//! Simulator throughput: robot-steps per second on one core, random actions, lidar included,
//! and with the actor's real step (policy inference plus exploration).
//!
//! `cargo bench -p yana-actor --bench sim` prints one table row per scene size, each the
//! median of several timed runs. Not a test: nothing here asserts a time.

use yana_actor::bench::{robot_steps_per_second, robot_steps_per_second_among};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (runs, steps, inf_steps) = if quick { (3, 2_000, 50) } else { (7, 100_000, 2_000) };
    println!("| robots per scene | robot-steps/s, random actions (median of {runs}) | µs per robot-step | robot-steps/s with inference |");
    println!("|---|---|---|---|");
    for robots in [1usize, 3, 8] {
        let m = median((0..runs).map(|r| robot_steps_per_second(robots, steps, 42 + r as u64, false)).collect());
        let i = median((0..runs).map(|r| robot_steps_per_second(robots, inf_steps, 42 + r as u64, true)).collect());
        println!("| {robots} | {m:.0} | {:.2} | {i:.0} |", 1e6 / m);
    }
    let m = median((0..runs).map(|r| robot_steps_per_second_among(3, 2, 6, steps, 42 + r as u64, false)).collect());
    let i = median((0..runs).map(|r| robot_steps_per_second_among(3, 2, 6, inf_steps, 42 + r as u64, true)).collect());
    println!("| 3, among 2 machines and 6 walkers | {m:.0} | {:.2} | {i:.0} |", 1e6 / m);
}
