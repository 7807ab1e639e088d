//! The stranger shield: a safety filter between a policy and the wheels that keeps a robot
//! out of the way of what does not run its policy, the machinery and the walkers.
//!
//! The policy drives; the shield only steps in where the policy's command would, within
//! ORCA's look-ahead, bring the robot into a stranger's disc. Each step it takes the velocity
//! the robot's command gives (`v` along the heading after the step's turn) as ORCA's
//! preferred velocity and asks ORCA ([`crate::orca`], the same agents, discs and horizons as
//! the baseline) whether it avoids the strangers: a machine, which never yields, entirely by
//! the robot; a walker that sees robots reciprocally. Where it does, the policy's action goes
//! through unchanged, bit for bit: among robots alone this shield never acts, and a learned
//! policy there collides no more than ORCA and does not deadlock (RESULTS.md). With
//! [`Shield::with_robots`] (`[shield] robots`, the recommended model's) it asks the same of
//! every other robot, reciprocally, and then acts among robots too; with
//! [`Shield::with_room`] (`[shield] room`, the recommended model's too) it also asks whether the
//! command would, within ORCA's obstacle look-ahead, run into the room's walls and obstacles,
//! and steps in there as well (wherever it acts at all: with strangers, or with robots under
//! `robots`). Where it does not, the robot drives the velocity nearest the preferred one that avoids everyone, the
//! strangers, the other robots and the room's walls and obstacles (ORCA's answer with the
//! policy's wish for its goal), turning toward it within its limits as the ORCA baseline
//! does. (Resolving against the strangers alone pushed robots into walls and each other:
//! RESULTS.md, "The stranger shield".)
//!
//! It sees what the policy sees: the true state, or under `[observation]` each robot's
//! believed pose and the strangers it believes in. [`Shielded`] puts a controller behind it
//! (evaluations, `[shield] enabled`); the actors filter their explored actions with a bare
//! [`Shield`] under `[shield] in_training`. Outside a scene, [`Shield::filter_one`] filters one
//! robot's action among the strangers it is told of (the ROS 2 drive node, [`Disc`]s): with no
//! map of the room there, the velocity it steps in with avoids the strangers, the other robots
//! and what the robot's lidar sees ([`ScanWalls`]).

use crate::orca::{Avoid, Controller, Orca, velocity};
use crate::sim::Scene;
use crate::sim::robot::command_from_action;
use crate::sim::walkers::v2;
use dodgy_2d::{Agent, Obstacle};
use nalgebra::Vector2;
use std::borrow::Cow;
use yana_shared::ACTION_DIM;
use yana_shared::config::{RewardConfig, SimConfig};

/// A preferred velocity this close to ORCA's answer (m/s) is the policy's, unchanged.
const UNCHANGED_MPS: f32 = 1e-4;

/// The stranger shield: filters every robot's action of a scene.
pub struct Shield {
    orca: Orca,
    sim: SimConfig,
    counts: ShieldCounts,
    /// It steps in for the other robots too (`[shield] robots`).
    robots: bool,
    /// It steps in for the room's walls and obstacles too (`[shield] room`).
    room: bool,
}

/// A controller driven through the stranger shield.
pub struct Shielded<C> {
    inner: C,
    shield: Shield,
}

/// Something moving near a robot outside a scene: a machine or a person as a tracker or its own
/// odometry gives it (the drive node's `--strangers`, assumed never to yield), or another robot
/// (its `--neighbours`, which yield as this one does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Where it is, metres, in the robot's odometry frame.
    pub position: [f32; 2],
    /// How it moves, m/s, in that frame.
    pub velocity: [f32; 2],
    /// The disc it is kept out of, metres.
    pub radius: f32,
}

/// How often a shield stepped in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShieldCounts {
    /// Robot-steps of driving robots it filtered in scenes with strangers.
    pub steps: u64,
    /// Of those, the steps it replaced the policy's action.
    pub changed: u64,
}

impl<C: Controller> Shielded<C> {
    /// `inner` behind a shield for robots of `sim`'s limits that keep out of `reward.eta_c`
    /// (for strangers only).
    pub fn new(inner: C, sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self::behind(inner, Shield::new(sim, reward))
    }

    /// `inner` behind `shield` (e.g. [`Shield::of`] a run's config, or
    /// [`Shield::with_robots`]).
    pub fn behind(inner: C, shield: Shield) -> Self {
        Self { inner, shield }
    }

    /// How often its shield stepped in so far.
    pub fn counts(&self) -> ShieldCounts {
        self.shield.counts
    }
}

impl Shield {
    /// A shield for robots of `sim`'s limits that keep out of `reward.eta_c`.
    pub fn new(sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self { orca: Orca::new(sim, reward), sim: sim.clone(), counts: ShieldCounts::default(), robots: false, room: false }
    }

    /// The same shield, stepping in for the other robots too if `on` (`[shield] robots`): a
    /// robot whose command would run into another within ORCA's look-ahead takes its half of
    /// ORCA's reciprocal avoidance. Among robots alone it then acts too.
    pub fn with_robots(mut self, on: bool) -> Self {
        self.robots = on;
        self
    }

    /// The same shield, stepping in for the room too if `on` (`[shield] room`): where it acts
    /// at all, a command that would, within ORCA's obstacle look-ahead, run into a wall or an
    /// obstacle (in a scene its shapes; outside one what the lidar sees) is replaced as one
    /// that runs into a stranger is.
    pub fn with_room(mut self, on: bool) -> Self {
        self.room = on;
        self
    }

    /// The shield `cfg.shield` asks for, for `cfg`'s robots.
    pub fn of(cfg: &yana_shared::config::RunConfig) -> Self {
        Self::new(&cfg.sim, &cfg.reward).with_robots(cfg.shield.robots).with_room(cfg.shield.room)
    }

    /// How often it stepped in so far.
    pub fn counts(&self) -> ShieldCounts {
        self.counts
    }

    /// How often it stepped in since the last call (the counts start again from 0).
    pub fn take_counts(&mut self) -> ShieldCounts {
        std::mem::take(&mut self.counts)
    }

    /// `actions` (one per robot of `scene`) with every one that would run into a stranger
    /// replaced by ORCA's.
    pub fn filter(&mut self, scene: &Scene, mut actions: Vec<[f32; ACTION_DIM]>) -> Vec<[f32; ACTION_DIM]> {
        if scene.machines().is_empty() && scene.walkers().is_empty() && !self.robots {
            return actions;
        }
        let agents = self.orca.agents(scene);
        let avoid = if self.robots { Avoid::Everyone } else { Avoid::Strangers };
        for (i, a) in actions.iter_mut().enumerate() {
            let Some(s) = self.orca.surroundings(scene, &agents, i, avoid) else { continue };
            self.counts.steps += 1;
            let room = if self.room { self.orca.room_near(&s.me, scene.orca_world()) } else { Vec::new() };
            let Some((preferred, u)) = self.trigger(&s.me, s.heading, &s.neighbours, &room, *a) else { continue };
            // It steps in: the velocity that avoids everyone and the room, or where ORCA finds
            // none, the one that avoids the strangers.
            let all = self.orca.surroundings(scene, &agents, i, Avoid::Everyone).expect("a driving robot");
            let u = self.orca.avoid(&all.me, &all.neighbours, scene.orca_world(), preferred).unwrap_or(u);
            *a = self.orca.action_for(u, s.heading);
            self.counts.changed += 1;
        }
        actions
    }
}

impl Shield {
    /// One robot's `action` through the shield outside a scene: the robot at `position`
    /// heading `heading` (radians), driving at `v_prev` (its last command, m/s), among
    /// `strangers`. `None` where the action goes through unchanged; else the action of the
    /// velocity nearest the policy's that avoids the strangers (there is no map of the room
    /// here to avoid too).
    pub fn filter_one(&mut self, position: [f32; 2], heading: f32, v_prev: f32, near: Near<'_>, action: [f32; ACTION_DIM]) -> Option<[f32; ACTION_DIM]> {
        if near.strangers.is_empty() && !(self.robots && !near.robots.is_empty()) {
            return None;
        }
        self.counts.steps += 1;
        let me = Agent { position: v2(Vector2::new(position[0], position[1])), velocity: v2(velocity(heading, v_prev)), radius: self.orca.radius(), avoidance_responsibility: 1.0 };
        let agent = |d: &Disc, responsibility: f32| Cow::Owned(Agent { position: v2(Vector2::new(d.position[0], d.position[1])), velocity: v2(Vector2::new(d.velocity[0], d.velocity[1])), radius: d.radius, avoidance_responsibility: responsibility });
        let mut neighbours: Vec<Cow<'_, Agent>> = near.strangers.iter().map(|d| agent(d, 0.0)).collect();
        if self.robots {
            neighbours.extend(near.robots.iter().map(|d| agent(d, 1.0)));
        }
        let room: &[Cow<'_, Obstacle>] = if self.room { &near.walls.0 } else { &[] };
        let (preferred, u) = self.trigger(&me, heading, &neighbours, room, action)?;
        // It steps in: the velocity that avoids the strangers, the other robots and what the
        // lidar sees, or where ORCA finds none, the one that avoids the strangers (and the
        // robots, if it steps in for them).
        if !self.robots {
            neighbours.extend(near.robots.iter().map(|d| agent(d, 1.0)));
        }
        let all = me.compute_avoiding_velocity(&neighbours, &near.walls.0, v2(preferred), self.sim.v_max, self.sim.dt, &self.orca.options());
        let all = Vector2::new(all.x, all.y);
        let u = if all.iter().all(|c| c.is_finite()) { all } else { u };
        self.counts.changed += 1;
        Some(self.orca.action_for(u, heading))
    }

    /// Whether the shield steps in for a robot (`me`, heading `heading`) whose policy chose
    /// `action` among `strangers` (and `room`, empty unless [`Shield::with_room`]): `None`
    /// where ORCA keeps the policy's velocity (within [`UNCHANGED_MPS`]); else that preferred
    /// velocity and ORCA's among them.
    fn trigger(&self, me: &Agent, heading: f32, strangers: &[Cow<'_, Agent>], room: &[Cow<'_, Obstacle>], action: [f32; ACTION_DIM]) -> Option<(Vector2<f32>, Vector2<f32>)> {
        if strangers.is_empty() {
            return None;
        }
        let (v, omega) = command_from_action(action, &self.sim);
        let heading = heading + omega * self.sim.dt;
        let preferred = Vector2::new(heading.cos(), heading.sin()) * v;
        let u = me.compute_avoiding_velocity(strangers, room, v2(preferred), self.sim.v_max, self.sim.dt, &self.orca.options());
        let u = Vector2::new(u.x, u.y);
        (u.iter().all(|c| c.is_finite()) && (u - preferred).norm() > UNCHANGED_MPS).then_some((preferred, u))
    }
}

/// What [`Shield::filter_one`] keeps a robot out of: the strangers (the shield steps in only
/// for them), and, when it does, the other robots and the walls as well.
#[derive(Clone, Copy, Debug)]
pub struct Near<'a> {
    /// The machines and people, which never yield.
    pub strangers: &'a [Disc],
    /// The other robots.
    pub robots: &'a [Disc],
    /// What the robot's lidar sees.
    pub walls: &'a ScanWalls,
}

/// What a robot's lidar sees, as ORCA's obstacles: the end points of its beams in the world
/// frame, neighbouring ones joined where the robot could not pass between them (closer than
/// ORCA's disc across), solid on the side away from the robot; a lone end point is a small
/// square.
#[derive(Clone, Debug, Default)]
pub struct ScanWalls(Vec<Cow<'static, Obstacle>>);

/// Half the side of the square a lone beam end point becomes, metres.
const LONE_POINT_M: f32 = 0.02;

impl ScanWalls {
    /// The walls of a scan taken at `position` heading `heading`: `beams` are (angle from the
    /// heading, radians, counter-clockwise; range, metres); a beam at or beyond `cap` (no
    /// return) or not finite sees nothing. `disc` is the robot's disc across (a gap narrower is
    /// closed).
    pub fn from_beams(position: [f32; 2], heading: f32, beams: &[(f32, f32)], cap: f32, disc: f32) -> Self {
        let mut beams: Vec<(f32, f32)> = beams.iter().copied().filter(|(a, _)| a.is_finite()).collect();
        beams.sort_by(|x, y| x.0.total_cmp(&y.0));
        let ends: Vec<Option<dodgy_2d::Vec2>> = beams
            .iter()
            .map(|&(a, r)| (r.is_finite() && r < cap && r >= 0.0).then(|| dodgy_2d::Vec2::new(position[0] + r * (heading + a).cos(), position[1] + r * (heading + a).sin())))
            .collect();
        let mut out = Vec::new();
        let mut run: Vec<dodgy_2d::Vec2> = Vec::new();
        let close = |run: &mut Vec<dodgy_2d::Vec2>, out: &mut Vec<Cow<'static, Obstacle>>| {
            match run.len() {
                0 => {}
                1 => {
                    let p = run[0];
                    let h = LONE_POINT_M;
                    // Counter-clockwise: solid inside.
                    out.push(Cow::Owned(Obstacle::Closed { vertices: vec![p + dodgy_2d::Vec2::new(-h, -h), p + dodgy_2d::Vec2::new(h, -h), p + dodgy_2d::Vec2::new(h, h), p + dodgy_2d::Vec2::new(-h, h)] }));
                }
                // Left to right as the robot sees them: the robot on the clear (right) side.
                _ => out.push(Cow::Owned(Obstacle::Open { vertices: run.iter().rev().copied().collect() })),
            }
            run.clear();
        };
        for e in ends {
            match e {
                Some(p) if run.last().is_none_or(|q| (p - *q).length() < disc) => run.push(p),
                Some(p) => {
                    close(&mut run, &mut out);
                    run.push(p);
                }
                None => close(&mut run, &mut out),
            }
        }
        close(&mut run, &mut out);
        Self(out)
    }

    /// How many obstacles it holds.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl Shield {
    /// ORCA's disc for the robot across, metres: two walls closer than this leave it no way
    /// between them ([`ScanWalls::from_beams`]).
    pub fn disc_across(&self) -> f32 {
        2.0 * self.orca.radius()
    }
}

/// The disc the drive node keeps each stranger in by default (`--stranger-radius-m`), metres.
pub const NODE_STRANGER_RADIUS_M: f32 = 0.5;

/// A controller behind the drive node's shield, in a scene: each driving robot's action through
/// [`Shield::filter_one`] with what a node behind `--strangers` is given when `sim --ros2`
/// publishes the scene (`launcher/src/ros2/sim_bridge.rs`): every machine and walker a disc of
/// [`NODE_STRANGER_RADIUS_M`] where its record says it is, the other robots as theirs say, and
/// the walls the robot's lidar sees, one beam per sector at the sector's centre
/// (`launcher eval --model DIR+nodeshield`: what the node's shield would do, measured).
pub struct NodeShielded<C> {
    inner: C,
    shield: Shield,
}

impl<C: Controller> NodeShielded<C> {
    /// `inner` behind the drive node's shield for robots of `sim`'s limits that keep out of
    /// `reward.eta_c` (for strangers only).
    pub fn new(inner: C, sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self::behind(inner, Shield::new(sim, reward))
    }

    /// `inner` behind `shield` used as the drive node uses it.
    pub fn behind(inner: C, shield: Shield) -> Self {
        Self { inner, shield }
    }

    /// How often its shield stepped in so far.
    pub fn counts(&self) -> ShieldCounts {
        self.shield.counts
    }

    fn filter(&mut self, scene: &Scene, mut actions: Vec<[f32; ACTION_DIM]>) -> Vec<[f32; ACTION_DIM]> {
        let disc = |x: f32, y: f32, heading: f32, v: f32, radius: f32| Disc { position: [x, y], velocity: [v * heading.cos(), v * heading.sin()], radius };
        let strangers: Vec<Disc> = scene.strangers().iter().map(|s| disc(s.x, s.y, s.heading, s.v, NODE_STRANGER_RADIUS_M)).collect();
        if strangers.is_empty() && !self.shield.robots {
            return actions;
        }
        let records = scene.records();
        let sector = std::f32::consts::PI / yana_shared::LIDAR_SECTORS as f32;
        for (i, (a, r)) in actions.iter_mut().zip(scene.robots()).enumerate() {
            if !r.is_driving() {
                continue;
            }
            let robots: Vec<Disc> = records.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, o)| disc(o.x, o.y, o.heading, o.v_prev, self.shield.sim.robot_radius)).collect();
            let me = &records[i];
            let beams: Vec<(f32, f32)> = me.lidar.iter().enumerate().map(|(k, &d)| (-std::f32::consts::FRAC_PI_2 + sector * (k as f32 + 0.5), d)).collect();
            let walls = ScanWalls::from_beams([me.x, me.y], me.heading, &beams, self.shield.sim.lidar_range, self.shield.disc_across());
            if let Some(b) = self.shield.filter_one([me.x, me.y], me.heading, me.v_prev, Near { strangers: &strangers, robots: &robots, walls: &walls }, *a) {
                *a = b;
            }
        }
        actions
    }
}

impl<C: Controller> Controller for NodeShielded<C> {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive(scene);
        self.filter(scene, a)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive_toward(scene, targets);
        self.filter(scene, a)
    }
}

impl<C: Controller> Controller for Shielded<C> {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive(scene);
        self.shield.filter(scene, a)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive_toward(scene, targets);
        self.shield.filter(scene, a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::machinery::{Footprint, MachinerySpec, RouteMode};
    use crate::sim::Pose;
    use crate::sim::robot::{action_from_command, wrap_angle};
    use crate::sim::{CollisionKind, Ending, Layout, ObstacleSpec, Spawn};
    use nalgebra::Point2;
    use yana_shared::config::RunConfig;

    /// Turns toward its goal and drives at full speed, blind to everyone: a policy that
    /// needs a shield.
    struct Headlong(SimConfig);

    impl Controller for Headlong {
        fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
            let s = &self.0;
            scene
                .robots()
                .iter()
                .map(|r| {
                    let to = r.goal - r.pose.position();
                    let err = wrap_angle(to.y.atan2(to.x) - r.pose.heading);
                    action_from_command(s.v_max, (err / s.dt).clamp(s.omega_min, s.omega_max), s)
                })
                .collect()
        }
    }

    fn spawn(x: f32, y: f32, heading: f32, gx: f32, gy: f32) -> Spawn {
        Spawn { start: Pose { x, y, heading }, goal: Point2::new(gx, gy) }
    }

    /// A machine crossing the robot's way at 0.6 m/s, reaching its line as the robot does.
    fn crossing() -> Layout {
        let machine = MachinerySpec { route: vec![[0.0, -2.5], [0.0, 4.0]], mode: RouteMode::BackAndForth, speed: 0.6, omega_max: 1.0, footprint: Footprint::Disc { radius: 0.4 }, wait_s: 0.0 };
        Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-2.5, 0.0, 0.0, 3.0, 0.0)], machinery: vec![machine], walkers: vec![] }
    }

    fn run(controller: &mut dyn Controller, cfg: &RunConfig, layout: Layout) -> Vec<(Option<Ending>, Option<CollisionKind>)> {
        let mut scene = Scene::with_layout(cfg, layout, 1);
        while !scene.episode_over() {
            let a = controller.drive(&scene);
            scene.step(&a);
        }
        scene.stats().iter().map(|s| (s.ending, s.collision)).collect()
    }

    #[test]
    fn the_shield_keeps_a_headlong_robot_out_of_a_machines_way() {
        let cfg = RunConfig::default();
        let blind = run(&mut Headlong(cfg.sim.clone()), &cfg, crossing());
        assert_eq!(blind, vec![(Some(Ending::Collision), Some(CollisionKind::Machinery))], "without the shield it drives into the machine");
        let mut shielded = Shielded::new(Headlong(cfg.sim.clone()), &cfg.sim, &cfg.reward);
        let safe = run(&mut shielded, &cfg, crossing());
        assert_eq!(safe, vec![(Some(Ending::Goal), None)], "behind the shield it lets the machine pass and arrives");
        let c = shielded.counts();
        assert!(c.changed > 0 && c.changed < c.steps, "it stepped in on some steps, not all: {c:?}");
    }

    #[test]
    fn outside_a_scene_the_shield_steps_in_where_the_scene_shield_does() {
        // The crossing, the robot driving headlong: each step, the drive node's shield told of
        // the machine (its disc, its velocity) steps in exactly where the scene's does.
        let cfg = RunConfig::default();
        let mut scene = Scene::with_layout(&cfg, crossing(), 1);
        let mut inner = Headlong(cfg.sim.clone());
        let (mut shield, mut one) = (Shield::new(&cfg.sim, &cfg.reward), Shield::new(&cfg.sim, &cfg.reward));
        let mut stepped_in = 0;
        while !scene.episode_over() {
            let wish = inner.drive(&scene);
            let filtered = shield.filter(&scene, wish.clone());
            let (r, m) = (&scene.robots()[0], &scene.machines()[0]);
            let stranger = Disc { position: [m.pose.x, m.pose.y], velocity: [m.world_velocity().x, m.world_velocity().y], radius: m.spec.footprint.bounding_radius() };
            let alone = one.filter_one([r.pose.x, r.pose.y], r.pose.heading, r.last_command.0, Near { strangers: &[stranger], robots: &[], walls: &ScanWalls::default() }, wish[0]);
            assert_eq!(alone.is_some(), filtered[0] != wish[0], "step {}", scene.episode_step());
            if alone.is_some() {
                stepped_in += 1;
                assert_ne!(alone, Some(wish[0]));
            }
            scene.step(&filtered);
        }
        assert!(stepped_in > 0);
        assert_eq!(one.counts(), shield.counts());
        assert_eq!(scene.stats()[0].ending, Some(Ending::Goal));
        // Nobody near, or nobody at all: the action goes through.
        let open = ScanWalls::default();
        let away = [Disc { position: [-3.0, 0.0], velocity: [-0.5, 0.0], radius: 0.25 }];
        assert_eq!(one.filter_one([0.0, 0.0], 0.0, 0.5, Near { strangers: &away, robots: &[], walls: &open }, [1.0, 0.0]), None);
        assert_eq!(one.filter_one([0.0, 0.0], 0.0, 0.5, Near { strangers: &[], robots: &[], walls: &open }, [1.0, 0.0]), None);
        // Head-on: it slows or turns.
        let coming = [Disc { position: [1.5, 0.0], velocity: [-0.5, 0.0], radius: 0.25 }];
        let a = one.filter_one([0.0, 0.0], 0.0, 0.5, Near { strangers: &coming, robots: &[], walls: &open }, [1.0, 0.0]).expect("it steps in");
        assert!(a != [1.0, 0.0], "{a:?}");
    }

    /// A scan of 1° beams from −90° to 90° of a robot at the origin heading +x, with a wall
    /// along y = `wall_y` (< 0) from x = −1 to x = 3 and nothing else within `cap`.
    fn wall_scan(wall_y: f32, cap: f32) -> Vec<(f32, f32)> {
        (-90..=90)
            .map(|d| {
                let a = (d as f32).to_radians();
                let r = if a < -1e-3 { wall_y / a.sin() } else { f32::INFINITY };
                let x = r * a.cos();
                (a, if r < cap && (-1.0..=3.0).contains(&x) { r } else { f32::INFINITY })
            })
            .collect()
    }

    #[test]
    fn scan_walls_join_what_the_robot_cannot_pass_between_and_break_at_gaps() {
        let cap = 3.5;
        let wall = ScanWalls::from_beams([0.0, 0.0], 0.0, &wall_scan(-0.6, cap), cap, 0.8);
        assert_eq!(wall.len(), 1, "one wall, one polyline");
        let Obstacle::Open { vertices } = wall.0[0].as_ref() else { panic!("an open polyline") };
        assert!(vertices.iter().all(|v| (v.y + 0.6).abs() < 1e-4), "on the wall");
        assert!(vertices.first().unwrap().x > vertices.last().unwrap().x, "left to right as the robot sees it: the robot on the clear side");
        // A beam with no return in the middle, and a lone return: two polylines and a square.
        let mut beams = wall_scan(-0.6, cap);
        beams[40].1 = f32::INFINITY;
        beams.push((0.5, 2.0));
        let split = ScanWalls::from_beams([0.0, 0.0], 0.0, &beams, cap, 0.8);
        assert_eq!(split.len(), 3);
        assert!(matches!(split.0[2].as_ref(), Obstacle::Closed { .. }));
        assert!(ScanWalls::from_beams([0.0, 0.0], 0.0, &[(0.0, f32::INFINITY), (0.1, f32::NAN)], cap, 0.8).is_empty());
    }

    #[test]
    fn where_it_steps_in_outside_a_scene_it_keeps_off_the_wall_the_lidar_sees() {
        let cfg = RunConfig::default();
        let mut shield = Shield::new(&cfg.sim, &cfg.reward);
        // A person coming at the robot from ahead and a little to the left; a wall 0.6 m to
        // its right.
        let person = [Disc { position: [1.6, 0.3], velocity: [-0.6, -0.1], radius: 0.25 }];
        let walls = ScanWalls::from_beams([0.0, 0.0], 0.0, &wall_scan(-0.6, cfg.sim.lidar_range), cfg.sim.lidar_range, shield.disc_across());
        let open = ScanWalls::default();
        let blind = shield.filter_one([0.0, 0.0], 0.0, 0.5, Near { strangers: &person, robots: &[], walls: &open }, [1.0, 0.0]).expect("it steps in");
        let seeing = shield.filter_one([0.0, 0.0], 0.0, 0.5, Near { strangers: &person, robots: &[], walls: &walls }, [1.0, 0.0]).expect("it steps in");
        // Where each command takes the robot in ORCA's look-ahead.
        let toward = |a: [f32; ACTION_DIM]| {
            let (v, omega) = command_from_action(a, &cfg.sim);
            let h = omega * cfg.sim.dt;
            (v, h, 2.0 * v * h.sin())
        };
        let (b, s) = (toward(blind), toward(seeing));
        // Blind, it dodges right at speed, toward the wall; seeing the wall it slows and
        // turns no closer to it.
        assert!(b.0 > 0.2 && b.2 < 0.0, "blind: {b:?}");
        assert!(s.0 < b.0 && s.2 >= b.2, "seeing the wall: {s:?} (blind: {b:?})");
    }

    #[test]
    fn without_strangers_the_shield_changes_nothing() {
        let cfg = RunConfig::default();
        // Two robots head-on: they collide, and the shield leaves that to the policy.
        let layout = layout_head_on();
        let (mut plain, mut shielded) = (Scene::with_layout(&cfg, layout.clone(), 1), Scene::with_layout(&cfg, layout, 1));
        let mut inner = Headlong(cfg.sim.clone());
        let mut shield = Shielded::new(Headlong(cfg.sim.clone()), &cfg.sim, &cfg.reward);
        while !plain.episode_over() {
            let (a, b) = (inner.drive(&plain), shield.drive(&shielded));
            assert_eq!(a, b, "step {}", plain.episode_step());
            plain.step(&a);
            shielded.step(&b);
        }
        assert!(shielded.episode_over());
        assert_eq!(shield.counts().changed, 0);
        assert_eq!(plain.stats()[0].collision, Some(CollisionKind::Robot));
        // Stepping in for the robots too (`[shield] robots`), it keeps them apart.
        let mut both = Shielded::behind(Headlong(cfg.sim.clone()), Shield::new(&cfg.sim, &cfg.reward).with_robots(true));
        let endings = run(&mut both, &cfg, layout_head_on());
        assert!(endings.iter().all(|e| e.1.is_none()), "no collision: {endings:?}");
        assert!(both.counts().changed > 0);
    }

    #[test]
    fn stepping_in_for_the_room_keeps_a_headlong_robot_off_an_obstacle() {
        // A box across the robot's way to its goal and a machine far off in a corner: the
        // shield is on (a stranger is there) but never needs to act for the machine.
        let cfg = RunConfig::default();
        let corner = MachinerySpec { route: vec![[-4.2, 4.2], [-3.6, 4.2]], mode: RouteMode::BackAndForth, speed: 0.3, omega_max: 1.0, footprint: Footprint::Disc { radius: 0.3 }, wait_s: 0.0 };
        let wall = ObstacleSpec::Box { center: [0.0, 0.0], half_extents: [0.3, 1.5], angle_deg: 0.0 };
        let layout = Layout { room_size: 10.0, obstacles: vec![wall], robots: vec![spawn(-3.0, 0.0, 0.0, 3.0, 0.0)], machinery: vec![corner], walkers: vec![] };
        let mut strangers_only = Shielded::new(Headlong(cfg.sim.clone()), &cfg.sim, &cfg.reward);
        let hit = run(&mut strangers_only, &cfg, layout.clone());
        assert_eq!(hit, vec![(Some(Ending::Collision), Some(CollisionKind::Static))], "stepping in for strangers alone, it drives into the box");
        assert_eq!(strangers_only.counts().changed, 0, "the machine never came near");
        let mut room = Shielded::behind(Headlong(cfg.sim.clone()), Shield::new(&cfg.sim, &cfg.reward).with_room(true));
        let kept = run(&mut room, &cfg, layout);
        assert_eq!(kept[0].1, None, "stepping in for the room too, it keeps off the box: {kept:?}");
        assert!(room.counts().changed > 0);
        // Without a stranger in the scene the shield stays out, room or not.
        let alone = Layout { room_size: 10.0, obstacles: vec![wall], robots: vec![spawn(-3.0, 0.0, 0.0, 3.0, 0.0)], machinery: vec![], walkers: vec![] };
        let mut quiet = Shielded::behind(Headlong(cfg.sim.clone()), Shield::new(&cfg.sim, &cfg.reward).with_room(true));
        assert_eq!(run(&mut quiet, &cfg, alone)[0].1, Some(CollisionKind::Static));
        assert_eq!(quiet.counts().changed, 0);
    }

    fn layout_head_on() -> Layout {
        Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-3.0, 0.0, 0.0, 3.0, 0.0), spawn(3.0, 0.0, std::f32::consts::PI, -3.0, 0.0)], machinery: vec![], walkers: vec![] }
    }
}
