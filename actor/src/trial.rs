//! One evaluation trial of a scenario: every robot driven by the deterministic policy, up to
//! the step limit, with a seeded perturbation so that repeats differ (the paper's repeats
//! differed by ROS message timing; ours by this documented noise).
//!
//! Perturbation of repeat r: each robot's start moves by N(0, σ_pos²) along x and y and turns
//! by N(0, σ_heading²); every lidar value gets N(0, σ_lidar²) noise. All drawn from
//! `Rng::new(seed)`, so a trial is reproducible from its seed.

use crate::observer::SceneObserver;
use crate::orca::Controller;
use crate::sim::{CollisionKind, Ending, Layout, Scene};
use crate::sim::follow::{LOOKAHEAD_M, PathFollower};
use crate::sim::planner::Planner;
use yana_shared::config::RunConfig;
use yana_shared::rng::{Rng, Stream};

/// The seeded perturbation that makes repeats of a scenario differ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Standard deviation of the start position jitter along each axis, metres (2 cm).
    pub start_std_m: f32,
    /// Standard deviation of the start heading jitter, degrees (2°).
    pub heading_std_deg: f32,
    /// Standard deviation of the lidar noise, metres (1 cm).
    pub lidar_std_m: f32,
}

impl Default for Perturbation {
    fn default() -> Self {
        Self { start_std_m: 0.02, heading_std_deg: 2.0, lidar_std_m: 0.01 }
    }
}

/// What one trial did.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Each robot's positions, start first, one per step it drove.
    pub paths: Vec<Vec<[f32; 2]>>,
    /// Each robot's goal.
    pub goals: Vec<[f32; 2]>,
    /// How each robot's episode ended.
    pub endings: Vec<Ending>,
    /// Combined distance travelled by all robots, metres.
    pub distance: f32,
    /// Scene steps until the last robot finished (goal or collision), or the step limit.
    pub steps: u32,
    /// Robots that collided.
    pub collisions: u32,
    /// Robots that reached their goal.
    pub reached: u32,
    /// What each robot that collided collided with (`None` for the others).
    pub collided_with: Vec<Option<CollisionKind>>,
    /// Each robot's smallest gap to a machine or walker, metres (infinite without them).
    pub min_stranger_gap: Vec<f32>,
    /// Each robot's steps driven, and of those the steps within `DISCOMFORT_M` of a walker.
    pub near_walker: Vec<(u32, u32)>,
    /// Each machine's and walker's positions, one per step; machinery first.
    pub stranger_paths: Vec<StrangerPath>,
}

/// Where a machine or walker went in a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct StrangerPath {
    /// A machine (with its footprint's bounding radius) or a walker (with its radius).
    pub machinery: bool,
    /// The radius of a disc about it, metres.
    pub radius: f32,
    /// Positions, the start first.
    pub points: Vec<[f32; 2]>,
}

/// Runs `layout` once with the perturbation drawn from `seed`, every robot driven by
/// `controller` (a trained policy's deterministic action, or ORCA).
pub fn run_trial(controller: &mut dyn Controller, cfg: &RunConfig, layout: &Layout, seed: u64, p: &Perturbation) -> Trial {
    run_trial_observed(controller, cfg, layout, seed, p, None)
}

/// [`run_trial`], shown step by step to `observer` (a recording) when there is one; the trial
/// is the same with or without it.
pub fn run_trial_observed(
    controller: &mut dyn Controller,
    cfg: &RunConfig,
    layout: &Layout,
    seed: u64,
    p: &Perturbation,
    observer: Option<&mut dyn SceneObserver>,
) -> Trial {
    run_trial_guided(controller, cfg, layout, seed, p, observer, None)
}

/// [`run_trial_observed`]; with `waypoints` (`Some(reach)`), each robot follows a global path
/// on the static map ([`crate::sim::planner`]) from where it starts: the controller heads
/// toward the path's next waypoint beyond [`crate::sim::follow::LOOKAHEAD_M`], its goal at
/// most `reach` metres along that bearing ([`PathFollower::target`]; the default reach is
/// [`crate::sim::follow::TARGET_REACH_M`]), its goal still ending its episode. A robot with
/// no path keeps its goal.
pub fn run_trial_guided(
    controller: &mut dyn Controller,
    cfg: &RunConfig,
    layout: &Layout,
    seed: u64,
    p: &Perturbation,
    mut observer: Option<&mut dyn SceneObserver>,
    waypoints: Option<f32>,
) -> Trial {
    let mut rng = Rng::new(seed);
    let mut layout = layout.clone();
    for s in &mut layout.robots {
        s.start.x += p.start_std_m * rng.normal();
        s.start.y += p.start_std_m * rng.normal();
        s.start.heading = crate::sim::robot::wrap_angle(s.start.heading + p.heading_std_deg.to_radians() * rng.normal());
    }
    // The scene's own generator (the lidar noise) is seeded apart from the start jitter
    // above, and draws nothing before the trial: a trial depends on the layout, the seed and
    // the world's physics, never on the training episodes `cfg` describes.
    let mut scene = Scene::with_layout(cfg, layout, Rng::of(seed, Stream::TrialScene).next_u64());
    scene.set_lidar_noise(p.lidar_std_m);
    let mut paths: Vec<Vec<[f32; 2]>> = scene.robots().iter().map(|r| vec![[r.pose.x, r.pose.y]]).collect();
    let mut stranger_paths: Vec<StrangerPath> = scene
        .machines()
        .iter()
        .map(|m| StrangerPath { machinery: true, radius: m.spec.footprint.bounding_radius(), points: Vec::new() })
        .chain(scene.walkers().iter().map(|w| StrangerPath { machinery: false, radius: w.spec.radius, points: Vec::new() }))
        .collect();
    let mut record_strangers = |scene: &Scene| {
        for (path, s) in stranger_paths.iter_mut().zip(scene.strangers()) {
            path.points.push([s.x, s.y]);
        }
    };
    record_strangers(&scene);
    if let Some(o) = observer.as_deref_mut() {
        o.episode_started(&scene);
    }
    let mut followers: Option<Vec<PathFollower>> = waypoints.map(|reach| {
        let planner = Planner::new(scene.layout(), &cfg.reward);
        scene
            .robots()
            .iter()
            .map(|r| {
                let goal = [r.goal.x, r.goal.y];
                let path = planner.path([r.pose.x, r.pose.y], goal).unwrap_or_else(|| vec![goal]);
                PathFollower::new(path, LOOKAHEAD_M).expect("a path ends at the goal").with_reach(reach)
            })
            .collect()
    });
    while !scene.episode_over() {
        let actions = match followers.as_mut() {
            Some(f) => {
                let targets: Vec<[f32; 2]> = scene.robots().iter().zip(f.iter_mut()).map(|(r, f)| f.target([r.pose.x, r.pose.y])).collect();
                controller.drive_toward(&scene, &targets)
            }
            None => controller.drive(&scene),
        };
        let driving: Vec<bool> = scene.robots().iter().map(|r| r.is_driving()).collect();
        let outcome = scene.step(&actions);
        if let Some(o) = observer.as_deref_mut() {
            o.stepped(&scene, &outcome);
        }
        for (i, r) in scene.robots().iter().enumerate() {
            if driving[i] {
                paths[i].push([r.pose.x, r.pose.y]);
            }
        }
        record_strangers(&scene);
    }
    if let Some(o) = observer {
        o.episode_ended(&scene);
    }
    let stats = scene.stats();
    let endings: Vec<Ending> = stats.iter().map(|s| s.ending.unwrap_or(Ending::Timeout)).collect();
    Trial {
        goals: scene.robots().iter().map(|r| [r.goal.x, r.goal.y]).collect(),
        distance: stats.iter().map(|s| s.distance).sum(),
        steps: scene.episode_step(),
        collisions: endings.iter().filter(|e| **e == Ending::Collision).count() as u32,
        reached: endings.iter().filter(|e| **e == Ending::Goal).count() as u32,
        collided_with: stats.iter().map(|s| s.collision).collect(),
        min_stranger_gap: stats.iter().map(|s| s.min_stranger_gap).collect(),
        near_walker: stats.iter().map(|s| (s.steps, s.near_walker_steps)).collect(),
        stranger_paths,
        endings,
        paths,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Policy;
    use crate::sim::layout::Spawn;
    use crate::sim::robot::Pose;
    use nalgebra::Point2;
    use yana_shared::model::NetConfig;

    #[test]
    fn trials_are_reproducible_from_their_seed_and_repeats_differ() {
        let layout = Layout {
            room_size: 10.0,
            obstacles: vec![],
            robots: vec![
                Spawn { start: Pose { x: -2.0, y: 0.0, heading: 0.0 }, goal: Point2::new(2.0, 0.0) },
                Spawn { start: Pose { x: 2.0, y: 0.0, heading: std::f32::consts::PI }, goal: Point2::new(-2.0, 0.0) },
            ],
            machinery: vec![],
            walkers: vec![],
        };
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 40;
        let mut p = Policy::new(NetConfig::new(true));
        let a = run_trial(&mut p, &cfg, &layout, 1, &Perturbation::default());
        let b = run_trial(&mut p, &cfg, &layout, 1, &Perturbation::default());
        let c = run_trial(&mut p, &cfg, &layout, 2, &Perturbation::default());
        assert_eq!(a, b);
        assert_ne!(a.paths, c.paths);
        assert_eq!(a.paths.len(), 2);
        assert!(a.steps <= 40 && a.endings.len() == 2);
        let walked: f32 = a.paths.iter().map(|p| p.windows(2).map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt()).sum::<f32>()).sum();
        assert!((walked - a.distance).abs() < 1e-3, "the path adds up to the distance");
    }
}
