//! Simulator throughput: robot-steps per second on one core, random actions, lidar included.
//!
//! `cargo bench -p yana-actor --bench sim` prints one table row per scene size, each the
//! median of several timed runs. Not a test: nothing here asserts a time.

use std::time::Instant;
use yana_actor::sim::Scene;
use yana_shared::config::RunConfig;
use yana_shared::rng::Rng;

fn robot_steps_per_second(robots: usize, scene_steps: usize, seed: u64) -> f64 {
    let mut cfg = RunConfig::default();
    cfg.sim.robots = robots;
    let mut scene = Scene::new(&cfg, seed).expect("layout");
    let mut rng = Rng::new(seed);
    let mut actions = vec![[0.0f32; 2]; robots];
    let mut driven = 0u64;
    let start = Instant::now();
    for _ in 0..scene_steps {
        for a in &mut actions {
            *a = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        }
        let out = scene.step(&actions);
        driven += robots as u64;
        if out.episode_over {
            scene.reset().expect("layout");
        }
        std::hint::black_box(&out.transition);
    }
    driven as f64 / start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (runs, steps) = if quick { (3, 2_000) } else { (7, 100_000) };
    println!("| robots per scene | robot-steps/s (median of {runs}) | scene steps/s | µs per robot-step |");
    println!("|---|---|---|---|");
    for robots in [1usize, 3, 8] {
        let m = median((0..runs).map(|r| robot_steps_per_second(robots, steps, 42 + r as u64)).collect());
        println!("| {robots} | {m:.0} | {:.0} | {:.2} |", m / robots as f64, 1e6 / m);
    }
}
