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

impl<C: Controller + ?Sized> Controller for &mut C {
    fn drive(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        (**self).drive(scene)
    }

    fn drive_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        (**self).drive_toward(scene, targets)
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

    /// ORCA's disc for a robot: its collision range plus the margin, metres.
    pub(crate) fn radius(&self) -> f32 {
        self.radius
    }

    /// The normalised action that drives at the world-frame velocity `u` from `heading`.
    pub(crate) fn action_for(&self, u: Vector2<f32>, heading: f32) -> [f32; ACTION_DIM] {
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

/// What one robot's ORCA avoids: itself as an ORCA agent and the agents around it, from the
/// true state or, under `[observation]`, from what the robot observes.
pub(crate) struct Surroundings<'a> {
    /// The robot: its (believed) position and velocity, and ORCA's disc for it.
    pub me: Agent,
    /// Its (believed) heading.
    pub heading: f32,
    /// The agents it avoids.
    pub neighbours: Vec<Cow<'a, Agent>>,
}

/// Which agents [`Orca::surroundings`] gives a robot to avoid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Avoid {
    /// Every other agent: the other robots, the machinery and the walkers (ORCA).
    Everyone,
    /// Only the machinery and the walkers ([`crate::shield`]).
    Strangers,
}

/// A scene's agents as ORCA agents, built once for every robot's [`Orca::surroundings`].
pub(crate) struct OrcaAgents {
    robots: Vec<Agent>,
    /// The machinery, then the walkers: the order of the scene's stranger records.
    strangers: Vec<Agent>,
    machines: usize,
}

impl Orca {
    /// Every robot of `scene` and every machine and walker as ORCA agents: machinery with no
    /// responsibility (it never yields; a disc around its footprint), walkers reciprocal if
    /// they see robots, robots that are done standing still with none.
    pub(crate) fn agents(&self, scene: &Scene) -> OrcaAgents {
        let robots = scene
            .robots()
            .iter()
            .map(|r| Agent {
                position: v2(r.pose.position().coords),
                velocity: v2(velocity(r.pose.heading, r.last_command.0)),
                radius: self.sim.robot_radius,
                avoidance_responsibility: if r.is_driving() { 1.0 } else { 0.0 },
            })
            .collect();
        let machines = scene
            .machines()
            .iter()
            .map(|m| Agent { position: v2(m.pose.position().coords), velocity: v2(m.world_velocity()), radius: m.spec.footprint.bounding_radius(), avoidance_responsibility: 0.0 });
        let walkers = scene
            .walkers()
            .iter()
            .map(|w| Agent { position: v2(w.position.coords), velocity: v2(w.velocity), radius: w.spec.radius, avoidance_responsibility: if w.spec.sees_robots { 1.0 } else { 0.0 } });
        OrcaAgents { robots, strangers: machines.chain(walkers).collect(), machines: scene.machines().len() }
    }

    /// What robot `i` avoids (`None` while it is not driving): from the true state, or under
    /// `[observation]` from what it observes (its believed pose and the agents it believes
    /// in, late, noisy or missing alike; the agents' sizes stay known).
    pub(crate) fn surroundings<'a>(&self, scene: &Scene, agents: &'a OrcaAgents, i: usize, avoid: Avoid) -> Option<Surroundings<'a>> {
        let r = &scene.robots()[i];
        if !r.is_driving() {
            return None;
        }
        let with_robots = avoid == Avoid::Everyone;
        if let Some(observations) = scene.observations() {
            let o = &observations[i];
            let me = Agent { position: v2(Vector2::new(o.me.x, o.me.y)), velocity: v2(velocity(o.me.heading, o.me.v_prev)), radius: self.radius, avoidance_responsibility: 1.0 };
            let neighbours = o
                .others
                .iter()
                .filter_map(|b| {
                    let known = match b.source {
                        Source::Robot(j) if with_robots => &agents.robots[j],
                        Source::Robot(_) => return None,
                        Source::Stranger(k) => &agents.strangers[k],
                    };
                    let at = Vector2::new(b.record.x, b.record.y);
                    Some(Cow::Owned(Agent { position: v2(at), velocity: v2(velocity(b.record.heading, b.record.v_prev)), ..known.clone() }))
                })
                .collect();
            return Some(Surroundings { me, heading: o.me.heading, neighbours });
        }
        let me = Agent { radius: self.radius, avoidance_responsibility: 1.0, ..agents.robots[i].clone() };
        let robots = agents.robots.iter().enumerate().filter(move |&(j, _)| with_robots && j != i).map(|(_, a)| Cow::Borrowed(a));
        // Walkers before machinery, as ORCA's results were first measured.
        let (machines, walkers) = agents.strangers.split_at(agents.machines);
        let neighbours = robots.chain(walkers.iter().map(Cow::Borrowed)).chain(machines.iter().map(Cow::Borrowed)).collect();
        Some(Surroundings { me, heading: r.pose.heading, neighbours })
    }

    /// Every robot's action with robot i heading for `goals[i]`.
    fn drive_to(&mut self, scene: &Scene, goals: &[nalgebra::Point2<f32>]) -> Vec<[f32; ACTION_DIM]> {
        let agents = self.agents(scene);
        let world = scene.orca_world();
        (0..scene.robots().len())
            .map(|i| {
                let Some(s) = self.surroundings(scene, &agents, i, Avoid::Everyone) else { return [-1.0, 0.0] };
                let to_goal = goals[i] - nalgebra::Point2::new(s.me.position.x, s.me.position.y);
                let d = to_goal.norm();
                let preferred = if d < 1e-6 { Vector2::zeros() } else { to_goal * (self.sim.v_max * d.min(1.0) / d) };
                let u = self.avoid(&s.me, &s.neighbours, world, preferred).unwrap_or_else(Vector2::zeros);
                self.action_for(u, s.heading)
            })
            .collect()
    }

    /// ORCA's look-ahead and the margin it keeps from walls and obstacles.
    pub(crate) fn options(&self) -> AvoidanceOptions {
        AvoidanceOptions { obstacle_margin: self.radius, time_horizon: TIME_HORIZON_S, obstacle_time_horizon: OBSTACLE_HORIZON_S }
    }
}

/// The world-frame velocity of driving at `v` along `heading`.
pub(crate) fn velocity(heading: f32, v: f32) -> Vector2<f32> {
    let (s, c) = heading.sin_cos();
    Vector2::new(c, s) * v
}

impl Orca {
    /// The walls and the obstacles of `world` that `agent` could reach within ORCA's obstacle
    /// look-ahead.
    pub(crate) fn room_near<'w>(&self, agent: &Agent, world: &'w crate::sim::walkers::OrcaWorld) -> Vec<Cow<'w, dodgy_2d::Obstacle>> {
        let position = nalgebra::Point2::new(agent.position.x, agent.position.y);
        world.near(&position, self.sim.v_max * OBSTACLE_HORIZON_S + self.radius + 0.5)
    }

    /// ORCA's velocity nearest `preferred` for `agent` among `neighbours` and the walls and
    /// obstacles near it; `None` where ORCA gives no finite one.
    pub(crate) fn avoid(&self, agent: &Agent, neighbours: &[Cow<'_, Agent>], world: &crate::sim::walkers::OrcaWorld, preferred: Vector2<f32>) -> Option<Vector2<f32>> {
        let obstacles = self.room_near(agent, world);
        let u = agent.compute_avoiding_velocity(neighbours, &obstacles, v2(preferred), self.sim.v_max, self.sim.dt, &self.options());
        let u = Vector2::new(u.x, u.y);
        u.iter().all(|c| c.is_finite()).then_some(u)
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
