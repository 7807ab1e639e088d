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
//! believed pose and the strangers it believes in.

use crate::orca::{Avoid, Controller, Orca};
use crate::sim::Scene;
use crate::sim::robot::command_from_action;
use crate::sim::walkers::v2;
use nalgebra::Vector2;
use yana_shared::ACTION_DIM;
use yana_shared::config::{RewardConfig, SimConfig};

/// A preferred velocity this close to ORCA's answer (m/s) is the policy's, unchanged.
const UNCHANGED_MPS: f32 = 1e-4;

/// A controller driven through the stranger shield.
pub struct Shielded<C> {
    inner: C,
    orca: Orca,
    sim: SimConfig,
    /// Robot-steps the shield saw a stranger near and the robot-steps it changed.
    counts: ShieldCounts,
}

/// How often a shield stepped in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShieldCounts {
    /// Robot-steps of driving robots it filtered.
    pub steps: u64,
    /// Of those, the steps it replaced the policy's action.
    pub changed: u64,
}

impl<C: Controller> Shielded<C> {
    /// `inner` behind a shield for robots of `sim`'s limits that keep out of `reward.eta_c`.
    pub fn new(inner: C, sim: &SimConfig, reward: &RewardConfig) -> Self {
        Self { inner, orca: Orca::new(sim, reward), sim: sim.clone(), counts: ShieldCounts::default() }
    }

    /// How often it stepped in so far.
    pub fn counts(&self) -> ShieldCounts {
        self.counts
    }

    /// `actions` (one per robot of `scene`) with every one that would run into a stranger
    /// replaced by ORCA's.
    pub fn filter(&mut self, scene: &Scene, mut actions: Vec<[f32; ACTION_DIM]>) -> Vec<[f32; ACTION_DIM]> {
        if scene.machines().is_empty() && scene.walkers().is_empty() {
            return actions;
        }
        let agents = self.orca.agents(scene);
        let options = self.orca.options();
        for (i, a) in actions.iter_mut().enumerate() {
            let Some(s) = self.orca.surroundings(scene, &agents, i, Avoid::Strangers) else { continue };
            self.counts.steps += 1;
            if s.neighbours.is_empty() {
                continue;
            }
            let (v, omega) = command_from_action(*a, &self.sim);
            let heading = s.heading + omega * self.sim.dt;
            let preferred = Vector2::new(heading.cos(), heading.sin()) * v;
            let u = s.me.compute_avoiding_velocity(&s.neighbours, &[], v2(preferred), self.sim.v_max, self.sim.dt, &options);
            let u = Vector2::new(u.x, u.y);
            if !u.iter().all(|c| c.is_finite()) || (u - preferred).norm() <= UNCHANGED_MPS {
                continue;
            }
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

impl<C: Controller> Controller for Shielded<C> {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive(scene);
        self.filter(scene, a)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        let a = self.inner.drive_toward(scene, targets);
        self.filter(scene, a)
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
