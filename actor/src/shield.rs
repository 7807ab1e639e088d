//! The stranger shield: a safety filter between a policy and the wheels that keeps a robot
//! out of the way of what does not run its policy, the machinery and the walkers.
//!
//! The policy drives; the shield only steps in where the policy's command would, within
//! ORCA's look-ahead, bring the robot into a stranger's disc. Each step it takes the velocity
//! the robot's command gives (`v` along the heading after the step's turn) as ORCA's
//! preferred velocity and asks ORCA ([`crate::orca`], the same agents, discs and horizons as
//! the baseline) whether it avoids the strangers: a machine, which never yields, entirely by
//! the robot; a walker that sees robots reciprocally. Where it does, the policy's action goes
//! through unchanged, bit for bit: among robots alone the shield never acts, and a learned
//! policy there collides no more than ORCA and does not deadlock (RESULTS.md). Where it does
//! not, the robot drives the velocity nearest the preferred one that avoids everyone, the
//! strangers, the other robots and the room's walls and obstacles (ORCA's answer with the
//! policy's wish for its goal), turning toward it within its limits as the ORCA baseline
//! does. (Resolving against the strangers alone pushed robots into walls and each other:
//! RESULTS.md, "The stranger shield".)
//!
//! It sees what the policy sees: the true state, or under `[observation]` each robot's
//! believed pose and the strangers it believes in. [`Shielded`] puts a controller behind it
//! (evaluations, `[shield] enabled`); the actors filter their explored actions with a bare
//! [`Shield`] under `[shield] in_training`. Outside a scene, [`Shield::filter_one`] filters one
//! robot's action among the [`Stranger`]s it is told of (the ROS 2 drive node): with no map of
//! the room there, the velocity it steps in with avoids the strangers only.

use crate::orca::{Avoid, Controller, Orca, velocity};
use crate::sim::Scene;
use crate::sim::robot::command_from_action;
use crate::sim::walkers::v2;
use dodgy_2d::Agent;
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
}

/// A controller driven through the stranger shield.
pub struct Shielded<C> {
    inner: C,
    shield: Shield,
}

/// A machine or a person near a robot, as a tracker or its own odometry gives it (the drive
/// node's `--strangers`): none is assumed to yield.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stranger {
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
    /// `inner` behind a shield for robots of `sim`'s limits that keep out of `reward.eta_c`.
    pub fn new(inner: C, sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self { inner, shield: Shield::new(sim, reward) }
    }

    /// How often its shield stepped in so far.
    pub fn counts(&self) -> ShieldCounts {
        self.shield.counts
    }
}

impl Shield {
    /// A shield for robots of `sim`'s limits that keep out of `reward.eta_c`.
    pub fn new(sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self { orca: Orca::new(sim, reward), sim: sim.clone(), counts: ShieldCounts::default() }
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
        if scene.machines().is_empty() && scene.walkers().is_empty() {
            return actions;
        }
        let agents = self.orca.agents(scene);
        for (i, a) in actions.iter_mut().enumerate() {
            let Some(s) = self.orca.surroundings(scene, &agents, i, Avoid::Strangers) else { continue };
            self.counts.steps += 1;
            let Some((preferred, u)) = self.trigger(&s.me, s.heading, &s.neighbours, *a) else { continue };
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
    pub fn filter_one(&mut self, position: [f32; 2], heading: f32, v_prev: f32, strangers: &[Stranger], action: [f32; ACTION_DIM]) -> Option<[f32; ACTION_DIM]> {
        if strangers.is_empty() {
            return None;
        }
        self.counts.steps += 1;
        let me = Agent { position: v2(Vector2::new(position[0], position[1])), velocity: v2(velocity(heading, v_prev)), radius: self.orca.radius(), avoidance_responsibility: 1.0 };
        let neighbours: Vec<Cow<'_, Agent>> = strangers
            .iter()
            .map(|s| Cow::Owned(Agent { position: v2(Vector2::new(s.position[0], s.position[1])), velocity: v2(Vector2::new(s.velocity[0], s.velocity[1])), radius: s.radius, avoidance_responsibility: 0.0 }))
            .collect();
        let (_, u) = self.trigger(&me, heading, &neighbours, action)?;
        self.counts.changed += 1;
        Some(self.orca.action_for(u, heading))
    }

    /// Whether the shield steps in for a robot (`me`, heading `heading`) whose policy chose
    /// `action` among `strangers`: `None` where ORCA keeps the policy's velocity (within
    /// [`UNCHANGED_MPS`]); else that preferred velocity and ORCA's among the strangers.
    fn trigger(&self, me: &Agent, heading: f32, strangers: &[Cow<'_, Agent>], action: [f32; ACTION_DIM]) -> Option<(Vector2<f32>, Vector2<f32>)> {
        if strangers.is_empty() {
            return None;
        }
        let (v, omega) = command_from_action(action, &self.sim);
        let heading = heading + omega * self.sim.dt;
        let preferred = Vector2::new(heading.cos(), heading.sin()) * v;
        let u = me.compute_avoiding_velocity(strangers, &[], v2(preferred), self.sim.v_max, self.sim.dt, &self.orca.options());
        let u = Vector2::new(u.x, u.y);
        (u.iter().all(|c| c.is_finite()) && (u - preferred).norm() > UNCHANGED_MPS).then_some((preferred, u))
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
    use crate::sim::{CollisionKind, Ending, Layout, Spawn};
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
            let stranger = Stranger { position: [m.pose.x, m.pose.y], velocity: [m.world_velocity().x, m.world_velocity().y], radius: m.spec.footprint.bounding_radius() };
            let alone = one.filter_one([r.pose.x, r.pose.y], r.pose.heading, r.last_command.0, &[stranger], wish[0]);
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
        let away = Stranger { position: [-3.0, 0.0], velocity: [-0.5, 0.0], radius: 0.25 };
        assert_eq!(one.filter_one([0.0, 0.0], 0.0, 0.5, &[away], [1.0, 0.0]), None);
        assert_eq!(one.filter_one([0.0, 0.0], 0.0, 0.5, &[], [1.0, 0.0]), None);
        // Head-on: it slows or turns.
        let coming = Stranger { position: [1.5, 0.0], velocity: [-0.5, 0.0], radius: 0.25 };
        let a = one.filter_one([0.0, 0.0], 0.0, 0.5, &[coming], [1.0, 0.0]).expect("it steps in");
        assert!(a != [1.0, 0.0], "{a:?}");
    }

    #[test]
    fn without_strangers_the_shield_changes_nothing() {
        let cfg = RunConfig::default();
        // Two robots head-on: they collide, and the shield leaves that to the policy.
        let layout = Layout { room_size: 10.0, obstacles: vec![], robots: vec![spawn(-3.0, 0.0, 0.0, 3.0, 0.0), spawn(3.0, 0.0, std::f32::consts::PI, -3.0, 0.0)], machinery: vec![], walkers: vec![] };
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
    }
}
