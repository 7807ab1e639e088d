//! Simulator and acting throughput, shared by `cargo bench -p yana-actor` and
//! `launcher bench`: robot-steps per second on the calling thread, random actions or the
//! actor's real step (policy inference plus exploration), lidar included.

use crate::policy::{Exploration, Policy};
use crate::sim::Scene;
use std::time::Instant;
use yana_shared::config::{ObservationConfig, RunConfig};
use yana_shared::model::NetConfig;
use yana_shared::rng::Rng;

/// Robot-steps per second of `scene_steps` steps of an `robots`-robot scene (resetting as
/// episodes end); with `inference`, every step's actions come from the actor network plus
/// exploration, as in an actor process.
pub fn robot_steps_per_second(robots: usize, scene_steps: usize, seed: u64, inference: bool) -> f64 {
    robot_steps_per_second_among(robots, 0, 0, scene_steps, seed, inference)
}

/// [`robot_steps_per_second`] in scenes that also hold `machinery` machines and `walkers`
/// walkers (ORCA among them included), every episode.
pub fn robot_steps_per_second_among(robots: usize, machinery: usize, walkers: usize, scene_steps: usize, seed: u64, inference: bool) -> f64 {
    robot_steps_per_second_observed(robots, machinery, walkers, scene_steps, seed, inference, None)
}

/// [`robot_steps_per_second_among`] with every episode and step shown to `observer` (a
/// recording or a live viewer), as an actor with one would: what watching costs.
pub fn robot_steps_per_second_observed(
    robots: usize,
    machinery: usize,
    walkers: usize,
    scene_steps: usize,
    seed: u64,
    inference: bool,
    observer: Option<&mut dyn crate::observer::SceneObserver>,
) -> f64 {
    let mut cfg = RunConfig::default();
    cfg.sim.robots = robots;
    (cfg.strangers.machinery, cfg.strangers.walkers) = ([machinery; 2], [walkers; 2]);
    steps_per_second(&cfg, scene_steps, seed, inference, observer)
}

/// [`robot_steps_per_second_among`] with random actions, every robot observing under
/// `observation` (noise, latency, losses, perceived edges: what `[observation]` costs).
pub fn robot_steps_per_second_imperfect(robots: usize, machinery: usize, walkers: usize, scene_steps: usize, seed: u64, observation: ObservationConfig) -> f64 {
    let mut cfg = RunConfig { observation, ..RunConfig::default() };
    cfg.sim.robots = robots;
    (cfg.strangers.machinery, cfg.strangers.walkers) = ([machinery; 2], [walkers; 2]);
    steps_per_second(&cfg, scene_steps, seed, false, None)
}

fn steps_per_second(cfg: &RunConfig, scene_steps: usize, seed: u64, inference: bool, mut observer: Option<&mut dyn crate::observer::SceneObserver>) -> f64 {
    let robots = cfg.sim.robots;
    let mut scene = Scene::new(cfg, seed).expect("layout");
    let mut rng = Rng::new(seed);
    let mut policy = inference.then(|| Policy::new(NetConfig::new(true)));
    let mut exploration = Exploration::new(&cfg.exploration, Rng::new(seed ^ 1));
    let mut actions = vec![[0.0f32; 2]; robots];
    let start = Instant::now();
    if let Some(o) = observer.as_deref_mut() {
        o.episode_started(&scene);
    }
    for _ in 0..scene_steps {
        match policy.as_mut() {
            Some(p) => {
                for (a, g) in actions.iter_mut().zip(p.act_in(&scene)) {
                    *a = exploration.perturb(g);
                }
                exploration.step();
            }
            None => {
                for a in &mut actions {
                    *a = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
                }
            }
        }
        let out = scene.step(&actions);
        if let Some(o) = observer.as_deref_mut() {
            o.stepped(&scene, &out);
        }
        if out.episode_over {
            if let Some(o) = observer.as_deref_mut() {
                o.episode_ended(&scene);
            }
            scene.reset().expect("layout");
            if let Some(o) = observer.as_deref_mut() {
                o.episode_started(&scene);
            }
        }
        std::hint::black_box(&out.transition);
    }
    (scene_steps * robots) as f64 / start.elapsed().as_secs_f64()
}
