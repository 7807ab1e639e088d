//! ORCA as a method: the classical baseline of multi-robot navigation (van den Berg et al.
//! 2011, through `dodgy_2d`), weight-free, beside the trained policies in every table.
//!
//! Each driving robot asks ORCA for the velocity nearest its preferred one (straight to its
//! goal at `v_max`, slowing in the last metre) that avoids, for the next seconds, the other
//! robots (reciprocally: they run ORCA too), the walkers (reciprocally with those that see
//! robots, alone against those that do not), the machinery (alone: it never yields; a disc
//! around its footprint), the walls and the obstacles. Its own disc is the lidar's collision
//! range (η_c around its centre) plus a margin. The velocity is mapped to the robot's (v, ω)
//! within its limits: turn toward the velocity's direction as fast as allowed, drive at its
//! speed times the cosine of the heading error (nothing while it faces away).
//!
//! **Its privilege**: it sees the true positions and velocities of every agent, and the exact
//! shapes of the room and obstacles, where the policies see a 20-sector lidar and the edges.
//! That is the usual footing of the classical baseline (CrowdNav's ORCA rows too); tables say
//! so. Under `[observation]` it gets what the policies get instead: each robot's believed pose
//! and the agents it believes in, late, noisy or missing alike (the room's and obstacles'
//! shapes and the agents' sizes stay exact).

use crate::sim::Scene;
use crate::sim::perception::Source;
use crate::sim::walkers::v2;
use dodgy_2d::{Agent, AvoidanceOptions};
use nalgebra::Vector2;
use std::borrow::Cow;
use yana_shared::ACTION_DIM;
use yana_shared::config::{RewardConfig, SimConfig};

/// ORCA looks this far ahead for other agents, seconds.
const TIME_HORIZON_S: f32 = 2.0;
/// ORCA looks this far ahead for walls and obstacles, seconds.
const OBSTACLE_HORIZON_S: f32 = 1.0;
/// What a robot keeps beyond its collision range, metres.
const MARGIN_M: f32 = 0.05;

/// Something that drives every robot of a scene: a trained policy or ORCA.
pub trait Controller {
    /// The normalised action of every robot of `scene`, each in [−1, 1]².
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]>;

    /// The action of every robot heading for `targets[i]` (a global path's next waypoint,
    /// [`crate::sim::follow`]) instead of its goal; reaching the goal still ends its episode.
    /// By default the goals: a controller that cannot be guided ignores the targets.
    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        let _ = targets;
        self.drive(scene)
    }
}

impl Controller for crate::policy::Policy {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        self.act_in(scene)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        self.act_toward(scene, targets)
    }
}

/// The ORCA baseline for robots of `sim`'s limits.
#[derive(Clone, Debug)]
pub struct Orca {
    sim: SimConfig,
    /// The robot's disc for ORCA: its collision range plus [`MARGIN_M`].
    radius: f32,
}

impl Orca {
    /// ORCA driving robots with these limits, keeping out of `reward.eta_c`.
    pub fn new(sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self { sim: sim.clone(), radius: sim.robot_radius.max(reward.eta_c) + MARGIN_M }
    }

    /// The normalised action that drives at the world-frame velocity `u` from `heading`.
    fn action_for(&self, u: Vector2<f32>, heading: f32) -> [f32; ACTION_DIM] {
        let s = &self.sim;
        let speed = u.norm();
        let (v, omega) = if speed < 1e-4 {
            (0.0, 0.0)
        } else {
            let err = crate::sim::robot::wrap_angle(u.y.atan2(u.x) - heading);
            ((speed * err.cos().max(0.0)).clamp(s.v_min, s.v_max), (err / s.dt).clamp(s.omega_min, s.omega_max))
        };
        crate::sim::robot::action_from_command(v, omega, s)
    }
}

impl Controller for Orca {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        let goals: Vec<nalgebra::Point2<f32>> = scene.robots().iter().map(|r| r.goal).collect();
        self.drive_to(scene, &goals)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        let goals: Vec<nalgebra::Point2<f32>> = targets.iter().map(|t| nalgebra::Point2::new(t[0], t[1])).collect();
        self.drive_to(scene, &goals)
    }
}

impl Orca {
    /// Every robot's action with robot i heading for `goals[i]`.
    fn drive_to(&mut self, scene: &Scene, goals: &[nalgebra::Point2<f32>]) -> Vec<[f32; ACTION_DIM]> {
        let robots = scene.robots();
        let velocity = |heading: f32, v: f32| {
            let (s, c) = heading.sin_cos();
            Vector2::new(c, s) * v
        };
        let me = |i: usize| {
            let r = &robots[i];
            Agent { position: v2(r.pose.position().coords), velocity: v2(velocity(r.pose.heading, r.last_command.0)), radius: self.radius, avoidance_responsibility: 1.0 }
        };
        // Robots that are done stand still and take no part in avoiding.
        let others: Vec<Agent> = (0..robots.len())
            .map(|j| Agent { avoidance_responsibility: if robots[j].is_driving() { 1.0 } else { 0.0 }, radius: self.sim.robot_radius, ..me(j) })
            .collect();
        let walkers: Vec<Agent> = scene
            .walkers()
            .iter()
            .map(|w| Agent { position: v2(w.position.coords), velocity: v2(w.velocity), radius: w.spec.radius, avoidance_responsibility: if w.spec.sees_robots { 1.0 } else { 0.0 } })
            .collect();
        let machines: Vec<Agent> = scene
            .machines()
            .iter()
            .map(|m| Agent { position: v2(m.pose.position().coords), velocity: v2(m.world_velocity()), radius: m.spec.footprint.bounding_radius(), avoidance_responsibility: 0.0 })
            .collect();
        let world = scene.orca_world();
        let options = AvoidanceOptions { obstacle_margin: self.radius, time_horizon: TIME_HORIZON_S, obstacle_time_horizon: OBSTACLE_HORIZON_S };
        if let Some(observations) = scene.observations() {
            // Under `[observation]`: from what each robot observes, as the policies do (its
            // believed pose and the agents it believes in); the shapes' sizes stay known.
            let strangers: Vec<(f32, f32)> = machines.iter().chain(&walkers).map(|a| (a.radius, a.avoidance_responsibility)).collect();
            return (0..robots.len())
                .map(|i| {
                    let (r, o) = (&robots[i], &observations[i]);
                    if !r.is_driving() {
                        return [-1.0, 0.0];
                    }
                    let position = Vector2::new(o.me.x, o.me.y);
                    let agent = Agent { position: v2(position), velocity: v2(velocity(o.me.heading, o.me.v_prev)), radius: self.radius, avoidance_responsibility: 1.0 };
                    let neighbours: Vec<Cow<'_, Agent>> = o
                        .others
                        .iter()
                        .map(|b| {
                            let (radius, avoidance_responsibility) = match b.source {
                                Source::Robot(j) => (self.sim.robot_radius, if robots[j].is_driving() { 1.0 } else { 0.0 }),
                                Source::Stranger(k) => strangers[k],
                            };
                            let at = Vector2::new(b.record.x, b.record.y);
                            Cow::Owned(Agent { position: v2(at), velocity: v2(velocity(b.record.heading, b.record.v_prev)), radius, avoidance_responsibility })
                        })
                        .collect();
                    let u = self.avoid(&agent, &neighbours, world, goals[i] - nalgebra::Point2::from(position), &nalgebra::Point2::from(position), &options);
                    self.action_for(u, o.me.heading)
                })
                .collect();
        }
        (0..robots.len())
            .map(|i| {
                let r = &robots[i];
                if !r.is_driving() {
                    return [-1.0, 0.0];
                }
                let agent = me(i);
                let neighbours: Vec<Cow<'_, Agent>> = others
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, a)| Cow::Borrowed(a))
                    .chain(walkers.iter().map(Cow::Borrowed))
                    .chain(machines.iter().map(Cow::Borrowed))
                    .collect();
                let u = self.avoid(&agent, &neighbours, world, goals[i] - r.pose.position(), &r.pose.position(), &options);
                self.action_for(u, r.pose.heading)
            })
            .collect()
    }
}

impl Orca {
    /// ORCA's velocity for `agent` at `position`, `to_goal` from its goal, among `neighbours`
    /// and the obstacles near it (zero where ORCA gives no finite one).
    fn avoid(&self, agent: &Agent, neighbours: &[Cow<'_, Agent>], world: &crate::sim::walkers::OrcaWorld, to_goal: Vector2<f32>, position: &nalgebra::Point2<f32>, options: &AvoidanceOptions) -> Vector2<f32> {
        let d = to_goal.norm();
        let preferred = if d < 1e-6 { Vector2::zeros() } else { to_goal * (self.sim.v_max * d.min(1.0) / d) };
        let obstacles = world.near(position, self.sim.v_max * OBSTACLE_HORIZON_S + self.radius + 0.5);
        let u = agent.compute_avoiding_velocity(neighbours, &obstacles, v2(preferred), self.sim.v_max, self.sim.dt, options);
        let u = Vector2::new(u.x, u.y);
        if u.iter().all(|c| c.is_finite()) { u } else { Vector2::zeros() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::robot::Pose;
    use crate::sim::{Ending, Layout, Spawn};
    use nalgebra::Point2;
    use yana_shared::config::RunConfig;

    fn run(layout: Layout, steps: usize) -> Scene {
        let cfg = RunConfig::default();
        let mut scene = Scene::new(&cfg, 0).expect("layout");
        scene.reset_to(layout);
        let mut orca = Orca::new(&cfg.sim, &cfg.reward);
        for _ in 0..steps {
            if scene.episode_over() {
                break;
            }
            let a = orca.drive(&scene);
            scene.step(&a);
        }
        scene
    }

    #[test]
    fn orca_drives_a_robot_to_its_goal_and_two_past_each_other() {
        let spawn = |x: f32, h: f32, gx: f32| Spawn { start: Pose { x, y: 0.0, heading: h }, goal: Point2::new(gx, 0.05) };
        let lone = run(Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-3.0, 0.0, 3.0)], machinery: vec![], walkers: vec![] }, 500);
        assert_eq!(lone.stats()[0].ending, Some(Ending::Goal));
        let pair = run(Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-3.0, 0.0, 3.0), spawn(3.0, std::f32::consts::PI, -3.0)], machinery: vec![], walkers: vec![] }, 500);
        let endings: Vec<_> = pair.stats().iter().map(|s| s.ending).collect();
        assert_eq!(endings, vec![Some(Ending::Goal), Some(Ending::Goal)], "head-on, both arrive");
    }

    #[test]
    fn under_noise_orca_drives_from_what_each_robot_observes() {
        let spawn = |x: f32, h: f32, gx: f32| Spawn { start: Pose { x, y: 0.0, heading: h }, goal: Point2::new(gx, 0.05) };
        let layout = Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-3.0, 0.0, 3.0), spawn(3.0, std::f32::consts::PI, -3.0)], machinery: vec![], walkers: vec![] };
        let drive = |observation: yana_shared::config::ObservationConfig| {
            let cfg = RunConfig { observation, ..RunConfig::default() };
            let mut scene = Scene::with_layout(&cfg, layout.clone(), 3);
            let mut orca = Orca::new(&cfg.sim, &cfg.reward);
            let first = orca.drive(&scene);
            while !scene.episode_over() {
                let a = orca.drive(&scene);
                scene.step(&a);
            }
            (first, scene.stats().iter().map(|s| s.ending).collect::<Vec<_>>())
        };
        let (exact, endings) = drive(Default::default());
        assert_eq!(endings, vec![Some(Ending::Goal), Some(Ending::Goal)]);
        // Its own pose as a localiser gives it (2 cm, 0.02 rad): ORCA still brings both home.
        let pose_noise = yana_shared::config::ObservationConfig { pose_std_m: 0.02, heading_std_rad: 0.02, ..Default::default() };
        let (noisy, endings) = drive(pose_noise);
        assert_eq!(endings, vec![Some(Ending::Goal), Some(Ending::Goal)], "head-on with a noisy own pose, both arrive");
        assert_ne!(exact, noisy, "the noisy pose changes ORCA's first command");
    }

    #[test]
    fn the_action_mapping_inverts_the_robot_command() {
        let cfg = RunConfig::default();
        let orca = Orca::new(&cfg.sim, &cfg.reward);
        let a = orca.action_for(Vector2::new(0.25, 0.0), 0.0);
        let (v, omega) = crate::sim::robot::command_from_action(a, &cfg.sim);
        assert!((v - 0.25).abs() < 1e-5 && omega.abs() < 1e-5, "{v} {omega}");
        let a = orca.action_for(Vector2::new(0.0, 0.3), 0.0);
        let (v, omega) = crate::sim::robot::command_from_action(a, &cfg.sim);
        assert!(v.abs() < 1e-5 && (omega - cfg.sim.omega_max).abs() < 1e-5, "turns in place toward a velocity at 90°: {v} {omega}");
    }
}
