//! A multi-robot scene: the room, its robots, the machinery and walkers that share it, and
//! `step`, which turns every robot's action into the whole-scene transition of Eq. (1).
//!
//! Pure and deterministic: no clocks, no I/O; all randomness (layouts, optional lidar noise)
//! comes from the scene's own generator, seeded at construction, and what `[observation]`
//! adds (the robots' imperfect observations and actuation, [`super::perception`]) from a
//! stream of its own under the same seed.

use super::curriculum::Curriculum;
use super::layout::{Layout, LayoutError, random_episode};
use super::lidar::{Disc, scan};
use super::machinery::Machine;
use super::perception::{Observation, Perception, Truth};
use super::reward::{StepEvent, discomfort, intrusion, reward};
use super::robot::{Pose, Robot, Status, command_from_action, integrate};
use super::walkers::{self, Mover, Walker};
use super::world::{Obstacle, World};
use nalgebra::Vector2;
use yana_shared::config::{ObservationConfig, RewardConfig, RunConfig, SimConfig, StrangersConfig};
use yana_shared::features::retarget;
use yana_shared::rng::{Rng, Stream};
use yana_shared::state::{AgentRecord, SceneTransition, StrangerKind, StrangerRecord};
use yana_shared::{ACTION_DIM, MAX_AGENTS, MAX_STRANGERS, PREDICTION_HORIZONS_S};

/// A robot is "near" a walker (CrowdNav's discomfort) while the gap between their discs is
/// below this, metres.
pub const DISCOMFORT_M: f32 = 0.5;
/// What a walker that sees robots keeps beyond a robot's collision range, metres.
const WALKER_MARGIN_M: f32 = 0.05;

/// How one robot's episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Reached its goal.
    Goal,
    /// Collided.
    Collision,
    /// Still driving when the episode hit its step limit.
    Timeout,
}

/// What a robot collided with (every kind is the paper's collision in the reward).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CollisionKind {
    /// Another robot.
    Robot,
    /// A machine.
    Machinery,
    /// A walker.
    Walker,
    /// A wall or a static obstacle.
    Static,
}

impl CollisionKind {
    /// Every kind, in table order.
    pub const ALL: [CollisionKind; 4] = [CollisionKind::Robot, CollisionKind::Machinery, CollisionKind::Walker, CollisionKind::Static];

    /// Its name in tables.
    pub fn name(&self) -> &'static str {
        match self {
            CollisionKind::Robot => "robot",
            CollisionKind::Machinery => "machinery",
            CollisionKind::Walker => "walker",
            CollisionKind::Static => "static",
        }
    }
}

/// One robot's account of an episode so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotStats {
    /// Sum of its rewards.
    pub episode_return: f32,
    /// Steps it drove (including the step that ended its episode).
    pub steps: u32,
    /// Path length in metres.
    pub distance: f32,
    /// How it ended; `None` while still driving.
    pub ending: Option<Ending>,
    /// What it collided with, if its episode ended in a collision.
    pub collision: Option<CollisionKind>,
    /// The smallest gap between its disc and any machine's or walker's shape while it drove,
    /// metres (infinite in a scene without them).
    pub min_stranger_gap: f32,
    /// Steps it drove within [`DISCOMFORT_M`] of a walker.
    pub near_walker_steps: u32,
}

impl RobotStats {
    fn new() -> Self {
        Self { episode_return: 0.0, steps: 0, distance: 0.0, ending: None, collision: None, min_stranger_gap: f32::INFINITY, near_walker_steps: 0 }
    }
}

/// What one call to [`Scene::step`] produced.
#[derive(Clone, Debug)]
pub struct StepOutcome {
    /// The whole-scene transition, Eq. (1); its `meta` other than `n_agents` is left for the
    /// worker to stamp (actor id, policy version, sequence number).
    pub transition: SceneTransition,
    /// The event of each robot that drove in this step (`None` for robots already done).
    pub events: [Option<StepEvent>; MAX_AGENTS],
    /// The episode is over: every robot is done, or the step limit was hit.
    pub episode_over: bool,
}

/// A scene of robots in a room.
#[derive(Clone, Debug)]
pub struct Scene {
    sim: SimConfig,
    reward: RewardConfig,
    strangers: StrangersConfig,
    rng: Rng,
    curriculum: Curriculum,
    lidar_noise: f32,
    world: World,
    layout: Layout,
    robots: Vec<Robot>,
    records: Vec<AgentRecord>,
    machines: Vec<Machine>,
    walkers: Vec<Walker>,
    /// The walls and obstacles as the walkers' ORCA sees them.
    orca_obstacles: walkers::OrcaWorld,
    /// The machinery's footprints as they stand (for the lidar and collisions).
    machine_shapes: Vec<Obstacle>,
    /// The machinery, then the walkers, as the robots observe them.
    stranger_records: Vec<StrangerRecord>,
    stats: Vec<RobotStats>,
    step: u32,
    episodes: u64,
    /// The robots' observations and actuation under `[observation]`; `None` when they are
    /// the paper's (exact, at once), so that nothing more is drawn.
    perception: Option<Perception>,
    /// With `observation.control_delay_steps = 1`: each robot's command of the step before,
    /// executed this step.
    delayed: Vec<(f32, f32)>,
}

impl Scene {
    /// A scene with `cfg.sim.robots` robots whose episodes are drawn from `seed`; the first
    /// episode is drawn at once.
    pub fn new(cfg: &RunConfig, seed: u64) -> Result<Self, LayoutError> {
        let mut scene = Self::empty(cfg, seed);
        scene.reset()?;
        Ok(scene)
    }

    /// A scene that starts at `layout` (an evaluation scenario), its generator seeded with
    /// `seed` and nothing drawn from it yet: unlike [`Scene::new`] then [`Scene::reset_to`],
    /// what it draws later (lidar noise) depends on `seed` alone, not on the training
    /// episodes `cfg` would draw (its robot count, obstacles, curriculum).
    pub fn with_layout(cfg: &RunConfig, layout: Layout, seed: u64) -> Self {
        let mut scene = Self::empty(cfg, seed);
        scene.reset_to(layout);
        scene
    }

    /// A scene of `cfg` with no episode yet.
    fn empty(cfg: &RunConfig, seed: u64) -> Self {
        Self {
            sim: cfg.sim.clone(),
            reward: cfg.reward.clone(),
            strangers: cfg.strangers.clone(),
            rng: Rng::new(seed),
            curriculum: Curriculum::new(&cfg.curriculum),
            lidar_noise: 0.0,
            world: World::new(cfg.sim.room_size),
            layout: Layout { room_size: cfg.sim.room_size, obstacles: Vec::new(), robots: Vec::new(), machinery: Vec::new(), walkers: Vec::new() },
            robots: Vec::new(),
            records: Vec::new(),
            machines: Vec::new(),
            walkers: Vec::new(),
            orca_obstacles: walkers::OrcaWorld::default(),
            machine_shapes: Vec::new(),
            stranger_records: Vec::new(),
            stats: Vec::new(),
            step: 0,
            episodes: 0,
            perception: (!cfg.observation.is_exact()).then(|| Perception::new(&cfg.observation, &cfg.sim, Rng::of(seed, Stream::Perception))),
            delayed: Vec::new(),
        }
    }

    /// What the robots observe and how they actuate (`[observation]`).
    pub fn observation_config(&self) -> Option<&ObservationConfig> {
        self.perception.as_ref().map(Perception::config)
    }

    /// Every robot's observation as of now, when `[observation]` makes them differ from the
    /// true records ([`Scene::records`]); `None` when they are the paper's.
    pub fn observations(&self) -> Option<&[Observation]> {
        self.perception.as_ref().filter(|p| !p.config().observes_exactly()).map(Perception::observations)
    }

    /// Adds zero-mean Gaussian noise of this standard deviation (metres) to every lidar value,
    /// drawn from the scene's generator: the seeded perturbation evaluations use.
    pub fn set_lidar_noise(&mut self, std_m: f32) {
        self.lidar_noise = std_m;
    }

    /// Starts a new random episode under the current curriculum, with machinery and walkers
    /// as `[strangers]` asks.
    pub fn reset(&mut self) -> Result<(), LayoutError> {
        let strangers = self.strangers.at_episode(self.episodes);
        let layout = random_episode(&self.sim, &strangers, self.curriculum.max_distance(), &mut self.rng)?;
        self.reset_to(layout);
        Ok(())
    }

    /// Goes on from where an earlier incarnation of this actor left its schedules
    /// ([`yana_shared::ipc::ActorSchedule`]): `episodes` finished (the walkers' density ramp
    /// counts them) and the curriculum at `max_goal_distance`; then draws a new episode under
    /// them in place of the one drawn at the start.
    pub fn resume_schedule(&mut self, episodes: u64, max_goal_distance: f32) -> Result<(), LayoutError> {
        self.episodes = episodes;
        self.curriculum.resume_at(max_goal_distance);
        self.reset()
    }

    /// Starts an episode from a given layout (an evaluation scenario). The number of robots is
    /// the layout's, up to [`MAX_AGENTS`], and of machinery and walkers together up to
    /// [`MAX_STRANGERS`].
    pub fn reset_to(&mut self, layout: Layout) {
        assert!(!layout.robots.is_empty() && layout.robots.len() <= MAX_AGENTS, "1..={MAX_AGENTS} robots");
        assert!(layout.machinery.len() + layout.walkers.len() <= MAX_STRANGERS, "at most {MAX_STRANGERS} machinery and walkers");
        self.world = layout.world();
        self.orca_obstacles = walkers::orca_obstacles(&self.world);
        self.machines = layout.machinery.iter().cloned().map(Machine::new).collect();
        self.walkers = layout.walkers.iter().cloned().map(Walker::new).collect();
        self.robots = layout
            .robots
            .iter()
            .map(|s| Robot { pose: s.start, goal: s.goal, last_command: (0.0, 0.0), status: Status::Driving })
            .collect();
        self.stats = vec![RobotStats::new(); self.robots.len()];
        self.layout = layout;
        self.step = 0;
        self.episodes += 1;
        self.delayed = vec![(0.0, 0.0); self.robots.len()];
        if let Some(p) = &mut self.perception {
            p.reset();
        }
        self.observe();
    }

    /// The records of Eq. (2) of every robot, as of now.
    pub fn records(&self) -> &[AgentRecord] {
        &self.records
    }

    /// The robots.
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }

    /// The machinery and walkers as the robots observe them (machinery first), as of now.
    pub fn strangers(&self) -> &[StrangerRecord] {
        &self.stranger_records
    }

    /// The machinery.
    pub fn machines(&self) -> &[Machine] {
        &self.machines
    }

    /// The walkers.
    pub fn walkers(&self) -> &[Walker] {
        &self.walkers
    }

    /// The walls and obstacles of the current episode as ORCA sees them (built at each
    /// reset; the walkers and the ORCA baseline use it).
    pub fn orca_world(&self) -> &walkers::OrcaWorld {
        &self.orca_obstacles
    }

    /// The room and obstacles of the current episode.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The layout the current episode started from.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Each robot's account of the current episode.
    pub fn stats(&self) -> &[RobotStats] {
        &self.stats
    }

    /// Steps taken in the current episode.
    pub fn episode_step(&self) -> u32 {
        self.step
    }

    /// Episodes started so far, the current one included.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The goal-distance curriculum.
    pub fn curriculum(&self) -> &Curriculum {
        &self.curriculum
    }

    /// Whether every robot is done or the step limit is reached.
    pub fn episode_over(&self) -> bool {
        self.step >= self.sim.max_episode_steps || self.robots.iter().all(|r| !r.is_driving())
    }

    /// Advances every driving robot by its action (normalised, in [−1, 1]², clamped), then
    /// senses, detects goals and collisions and rewards, Eqs. (8)–(10). Robots already done
    /// ignore their action, stay where they are and keep being sensed and reported.
    ///
    /// `actions` holds at least one entry per robot. Call [`Self::reset`] once the outcome
    /// says the episode is over.
    pub fn step(&mut self, actions: &[[f32; ACTION_DIM]]) -> StepOutcome {
        let n = self.robots.len();
        assert!(actions.len() >= n, "one action per robot");
        debug_assert!(!self.episode_over(), "step after the episode ended");
        let mut t = SceneTransition::default();
        let m = self.stranger_records.len();
        (t.meta.n_agents, t.meta.n_strangers) = (n as u32, m as u32);
        t.state[..n].copy_from_slice(&self.records);
        t.strangers[..m].copy_from_slice(&self.stranger_records);
        // What the robots observed, where that is not the truth: the learner trains the actor
        // on it (the critics on the true states above).
        if let Some(obs) = self.observations() {
            t.views.observed = 1;
            for (v, o) in t.views.views.iter_mut().zip(obs) {
                *v = o.view();
            }
        }

        for (i, robot) in self.robots.iter_mut().enumerate() {
            if robot.is_driving() {
                let a = [actions[i][0].clamp(-1.0, 1.0), actions[i][1].clamp(-1.0, 1.0)];
                let (mut v, mut omega) = command_from_action(a, &self.sim);
                if let Some(p) = &mut self.perception {
                    if p.config().control_delay_steps > 0 {
                        (v, omega) = std::mem::replace(&mut self.delayed[i], (v, omega));
                    }
                    (v, omega) = p.actuate(v, omega, &self.sim);
                }
                let before = robot.pose.position();
                robot.pose = integrate(robot.pose, v, omega, self.sim.dt);
                robot.last_command = (v, omega);
                self.stats[i].distance += (robot.pose.position() - before).norm();
                t.action[i] = a;
            } else {
                robot.last_command = (0.0, 0.0);
                self.delayed[i] = (0.0, 0.0);
                t.completed[i] = 1;
            }
        }
        self.move_strangers();
        self.observe();

        let mut events = [None; MAX_AGENTS];
        for i in 0..n {
            if !self.robots[i].is_driving() {
                continue;
            }
            let rec = &self.records[i];
            let lidar_min = rec.lidar_min();
            let gaps = self.gaps(i);
            let event = if rec.goal_dist < self.sim.goal_threshold {
                StepEvent::Goal
            } else if lidar_min < self.reward.eta_c || gaps.overlapping() {
                StepEvent::Collision
            } else {
                StepEvent::Moving
            };
            let stats = &mut self.stats[i];
            stats.min_stranger_gap = stats.min_stranger_gap.min(gaps.machinery.min(gaps.walker));
            stats.near_walker_steps += u32::from(gaps.walker < DISCOMFORT_M);
            let (v, omega) = self.robots[i].last_command;
            let mut r = reward(&self.reward, event, v, omega, lidar_min);
            if event == StepEvent::Moving {
                r += discomfort(&self.reward, gaps.walker);
                if self.reward.intrusion_penalty > 0.0 {
                    r += intrusion(&self.reward, self.first_intrusion(i));
                }
            }
            t.reward[i] = r;
            let stats = &mut self.stats[i];
            stats.episode_return += r;
            stats.steps += 1;
            match event {
                StepEvent::Goal => {
                    self.robots[i].status = Status::ReachedGoal;
                    stats.ending = Some(Ending::Goal);
                    t.terminal[i] = 1;
                    self.curriculum.goal_reached();
                }
                StepEvent::Collision => {
                    self.robots[i].status = Status::Collided;
                    stats.ending = Some(Ending::Collision);
                    stats.collision = Some(gaps.nearest());
                    t.terminal[i] = 1;
                }
                StepEvent::Moving => {}
            }
            events[i] = Some(event);
        }
        self.step += 1;
        t.next_state[..n].copy_from_slice(&self.records);
        t.next_strangers[..m].copy_from_slice(&self.stranger_records);
        if let Some(obs) = self.observations() {
            for (v, o) in t.views.next_views.iter_mut().zip(obs) {
                *v = o.view();
            }
        }
        let episode_over = self.episode_over();
        if episode_over {
            for s in self.stats.iter_mut().filter(|s| s.ending.is_none()) {
                s.ending = Some(Ending::Timeout);
            }
        }
        StepOutcome { transition: t, events, episode_over }
    }

    /// The gaps between robot `i`'s disc and the nearest thing of each kind, metres
    /// (negative when they overlap; infinite when there is none of a kind).
    fn gaps(&self, i: usize) -> Gaps {
        let p = self.robots[i].pose.position();
        let r = self.sim.robot_radius;
        let min = |it: &mut dyn Iterator<Item = f32>| it.fold(f32::INFINITY, f32::min);
        Gaps {
            robot: min(&mut self.robots.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, o)| (o.pose.position() - p).norm() - 2.0 * r)),
            machinery: min(&mut self.machine_shapes.iter().map(|s| s.distance(&p) - r)),
            walker: min(&mut self.walkers.iter().map(|w| (w.position - p).norm() - r - w.spec.radius)),
            stat: self.world.clearance(&p) - r,
        }
    }

    /// The earliest horizon of [`PREDICTION_HORIZONS_S`] at which robot `i`'s disc where it
    /// is overlaps a machine's or walker's footprint where that one will be at its present
    /// velocity (the constant-velocity prediction of the edges); `None` if at none.
    fn first_intrusion(&self, i: usize) -> Option<usize> {
        let p = self.robots[i].pose.position();
        let r = self.sim.robot_radius;
        PREDICTION_HORIZONS_S.iter().position(|&h| {
            let machine = |m: &Machine| {
                let v = m.world_velocity() * h;
                let at = Pose { x: m.pose.x + v.x, y: m.pose.y + v.y, heading: m.pose.heading };
                m.spec.footprint.at(&at).distance(&p) < r
            };
            let walker = |w: &Walker| (w.position + w.velocity * h - p).norm() < r + w.spec.radius;
            self.machines.iter().any(machine) || self.walkers.iter().any(walker)
        })
    }

    /// Moves the machinery along its routes and the walkers by ORCA, seeing the robots where
    /// they are after their move (the walkers react to them, not the other way round).
    fn move_strangers(&mut self) {
        if self.machines.is_empty() && self.walkers.is_empty() {
            return;
        }
        let dt = self.sim.dt;
        for m in &mut self.machines {
            m.step(dt);
        }
        if !self.walkers.is_empty() {
            // A walker that sees a robot keeps out of the range its lidar calls a collision
            // (η_c from the robot's centre), with a little to spare.
            let keep_off = self.sim.robot_radius.max(self.reward.eta_c) + WALKER_MARGIN_M;
            let robots: Vec<Mover> = self
                .robots
                .iter()
                .map(|r| {
                    let (s, c) = r.pose.heading.sin_cos();
                    Mover { position: r.pose.position(), velocity: Vector2::new(c, s) * r.last_command.0, radius: keep_off }
                })
                .collect();
            let machines: Vec<Mover> = self
                .machines
                .iter()
                .map(|m| Mover { position: m.pose.position(), velocity: m.world_velocity(), radius: m.spec.footprint.bounding_radius() })
                .collect();
            walkers::step(&mut self.walkers, &robots, &machines, &self.orca_obstacles, dt);
        }
    }

    /// Recomputes every robot's record of Eq. (2) from the current poses, and the records of
    /// the machinery and walkers.
    fn observe(&mut self) {
        let n = self.robots.len();
        let mut discs = [Disc { center: nalgebra::Point2::origin(), radius: 0.0 }; MAX_AGENTS + MAX_STRANGERS];
        self.machine_shapes.clear();
        self.machine_shapes.extend(self.machines.iter().map(Machine::shape));
        self.stranger_records.clear();
        self.stranger_records.extend(self.machines.iter().map(|m| StrangerRecord {
            x: m.pose.x,
            y: m.pose.y,
            heading: m.pose.heading,
            v: m.velocity.0,
            omega: m.velocity.1,
            kind: StrangerKind::Machinery as u32,
        }));
        self.stranger_records.extend(self.walkers.iter().map(|w| StrangerRecord {
            x: w.position.x,
            y: w.position.y,
            heading: w.heading,
            v: w.velocity.norm(),
            omega: w.omega,
            kind: StrangerKind::Walker as u32,
        }));
        self.records.resize(n, AgentRecord::default());
        for i in 0..n {
            let mut k = 0;
            for (j, o) in self.robots.iter().enumerate() {
                if j != i {
                    discs[k] = Disc { center: o.pose.position(), radius: self.sim.robot_radius };
                    k += 1;
                }
            }
            for w in &self.walkers {
                discs[k] = Disc { center: w.position, radius: w.spec.radius };
                k += 1;
            }
            let robot = &self.robots[i];
            let Pose { x, y, heading } = robot.pose;
            let mut lidar = scan(&self.world, &self.machine_shapes, &discs[..k], robot.pose.position(), heading, self.sim.lidar_range);
            if self.lidar_noise > 0.0 {
                for l in &mut lidar {
                    *l = (*l + self.lidar_noise * self.rng.normal()).clamp(0.0, self.sim.lidar_range);
                }
            }
            let mut rec = AgentRecord { lidar, v_prev: robot.last_command.0, omega_prev: robot.last_command.1, x, y, heading, ..AgentRecord::default() };
            retarget(&mut rec, [robot.goal.x, robot.goal.y]);
            self.records[i] = rec;
        }
        if let Some(p) = self.perception.as_mut().filter(|p| !p.config().observes_exactly()) {
            let goals: Vec<_> = self.robots.iter().map(|r| r.goal).collect();
            let radii: Vec<f32> = self.machines.iter().map(|m| m.spec.footprint.bounding_radius()).chain(self.walkers.iter().map(|w| w.spec.radius)).collect();
            p.observe(&Truth {
                robots: &self.records,
                goals: &goals,
                strangers: &self.stranger_records,
                stranger_radii: &radii,
                machine_shapes: &self.machine_shapes,
                world: &self.world,
                robot_radius: self.sim.robot_radius,
            });
        }
    }
}

/// The gaps of one robot to the nearest thing of each kind ([`Scene::gaps`]).
struct Gaps {
    robot: f32,
    machinery: f32,
    walker: f32,
    stat: f32,
}

impl Gaps {
    fn overlapping(&self) -> bool {
        self.robot < 0.0 || self.machinery < 0.0 || self.walker < 0.0 || self.stat < 0.0
    }

    /// The kind of the nearest thing: what a collision is blamed on.
    fn nearest(&self) -> CollisionKind {
        [(self.robot, CollisionKind::Robot), (self.machinery, CollisionKind::Machinery), (self.walker, CollisionKind::Walker), (self.stat, CollisionKind::Static)]
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(CollisionKind::Static, |(_, k)| k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::layout::random_layout;
    use crate::sim::layout::Spawn;
    use crate::sim::machinery::MachinerySpec;
    use crate::sim::walkers::WalkerSpec;
    use crate::sim::world::ObstacleSpec;
    use nalgebra::Point2;
    use std::f32::consts::PI;
    use yana_shared::LIDAR_SECTORS;

    const FAST: [f32; 2] = [1.0, 0.0]; // v = 0.5 m/s, ω = 0: 5 cm per step
    const STILL: [f32; 2] = [-1.0, 0.0]; // v = 0, ω = 0

    fn scene_with(robots: &[(f32, f32, f32, f32, f32)], obstacles: Vec<ObstacleSpec>) -> Scene {
        let mut s = Scene::new(&RunConfig::default(), 0).expect("default layout");
        let robots = robots
            .iter()
            .map(|&(x, y, h, gx, gy)| Spawn { start: Pose { x, y, heading: h }, goal: Point2::new(gx, gy) })
            .collect();
        s.reset_to(Layout { room_size: 10.0, obstacles, robots, machinery: Vec::new(), walkers: Vec::new() });
        s
    }

    #[test]
    fn reaching_the_goal_ends_the_robot_with_r_g() {
        let mut s = scene_with(&[(0.0, 0.0, 0.0, 0.33, 0.0), (-3.0, 3.0, 0.0, 3.0, 3.0)], vec![]);
        let out = s.step(&[FAST, STILL]);
        assert_eq!(out.events[0], Some(StepEvent::Goal));
        assert_eq!(out.transition.reward[0], 100.0);
        assert_eq!((out.transition.terminal[0], out.transition.completed[0]), (1, 0));
        assert_eq!(out.events[1], Some(StepEvent::Moving));
        assert_eq!(out.transition.terminal[1], 0);
        assert!(!out.episode_over);
        assert_eq!(s.stats()[0].ending, Some(Ending::Goal));
        // The curriculum grew by one increment.
        assert!((s.curriculum().max_distance() - 1.6).abs() < 1e-6);
    }

    #[test]
    fn lidar_below_eta_c_is_a_collision_with_r_c() {
        // Facing the wall x = 5 from 0.38 m: after 5 cm the lidar reads 0.33 < 0.35.
        let mut s = scene_with(&[(4.62, 0.0, 0.0, 2.0, 0.0)], vec![]);
        let out = s.step(&[FAST]);
        assert_eq!(out.events[0], Some(StepEvent::Collision));
        assert_eq!(out.transition.reward[0], -100.0);
        assert_eq!(out.transition.terminal[0], 1);
        assert!(out.episode_over, "its only robot is done");
        // An obstacle works the same way.
        let mut s = scene_with(&[(0.0, 0.0, 0.0, -2.0, 0.0)], vec![ObstacleSpec::Cylinder { center: [0.88, 0.0], radius: 0.5 }]);
        assert_eq!(s.step(&[FAST]).events[0], Some(StepEvent::Collision));
    }

    #[test]
    fn a_disc_overlap_the_lidar_cannot_see_is_a_collision_too() {
        // Robot 1 drives into robot 0 from behind; robot 0's lidar faces away.
        let mut s = scene_with(&[(0.0, 0.0, 0.0, 3.0, 3.0), (-0.43, 0.0, 0.0, -3.0, -3.0)], vec![]);
        let out = s.step(&[STILL, FAST]);
        assert!(s.records()[0].lidar_min() > 0.35);
        assert_eq!(out.events[0], Some(StepEvent::Collision), "overlap counts for robot 0");
        assert_eq!(out.events[1], Some(StepEvent::Collision));
    }

    #[test]
    fn moving_freely_earns_the_immediate_reward() {
        let mut s = scene_with(&[(0.0, 0.0, 0.0, -3.0, 0.0)], vec![]);
        let out = s.step(&[[1.0, 0.5]]); // v = 0.5, ω = 0.5, nothing within 1.35 m
        assert_eq!(out.events[0], Some(StepEvent::Moving));
        assert!((out.transition.reward[0] - (0.5 - 0.5 * 0.5)).abs() < 1e-6);
        assert_eq!(out.transition.action[0], [1.0, 0.5]);
        assert_eq!((out.transition.next_state[0].v_prev, out.transition.next_state[0].omega_prev), (0.5, 0.5));
    }

    #[test]
    fn done_robots_stay_act_no_more_and_are_still_seen() {
        // Robot 0 reaches its goal right ahead of robot 1, which faces it from 2 m.
        let mut s = scene_with(&[(0.0, 0.0, 0.0, 0.33, 0.0), (2.5, 0.0, std::f32::consts::PI, 2.5, 3.0)], vec![]);
        s.step(&[FAST, STILL]);
        let parked = s.robots()[0].pose;
        for _ in 0..5 {
            let out = s.step(&[FAST, STILL]);
            let t = out.transition;
            assert_eq!(s.robots()[0].pose, parked, "a done robot does not move");
            assert_eq!((t.completed[0], t.terminal[0], t.reward[0], t.action[0]), (1, 0, 0.0, [0.0, 0.0]));
            assert_eq!(out.events[0], None);
            assert_eq!(t.meta.n_agents, 2, "still reported");
            assert_eq!((t.next_state[0].v_prev, t.next_state[0].omega_prev), (0.0, 0.0));
            // Robot 1 sees the parked robot ahead: its front sectors read 2.5 − 0.05 − 0.2.
            let l = t.next_state[1].lidar;
            assert!((l[9] - 2.25).abs() < 1e-3 && (l[10] - 2.25).abs() < 1e-3, "{l:?}");
            // And gets its edge features from the stored records.
            let mut edges = Vec::new();
            yana_shared::features::ego_sample(&t.next_state[..2], &[], 1, &mut edges);
            assert_eq!(edges.len(), 1);
            assert!((edges[0][2] - 2.45).abs() < 1e-4 && edges[0][0] == 0.0, "{:?}", edges[0]);
        }
    }

    #[test]
    fn an_episode_ends_at_the_step_limit_without_a_terminal_flag() {
        let mut s = scene_with(&[(0.0, 0.0, 0.0, 3.0, 3.0)], vec![]);
        for k in 1..=500 {
            let out = s.step(&[STILL]);
            assert_eq!(out.transition.terminal[0], 0);
            assert_eq!(out.episode_over, k == 500, "step {k}");
        }
        assert_eq!(s.stats()[0].ending, Some(Ending::Timeout));
    }

    fn rollout(seed: u64, steps: usize) -> Vec<SceneTransition> {
        rollout_with(&RunConfig::default(), seed, steps)
    }

    fn rollout_with(cfg: &RunConfig, seed: u64, steps: usize) -> Vec<SceneTransition> {
        let mut s = Scene::new(cfg, seed).expect("layout");
        let mut policy = Rng::new(seed ^ 0xabc);
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            let actions: Vec<[f32; 2]> = (0..3).map(|_| [policy.range(-1.0, 1.0), policy.range(-1.0, 1.0)]).collect();
            let o = s.step(&actions);
            out.push(o.transition);
            if o.episode_over {
                s.reset().expect("layout");
            }
        }
        out
    }

    #[test]
    fn the_same_seed_gives_identical_episodes_and_another_seed_differs() {
        let a = rollout(11, 3000);
        let b = rollout(11, 3000);
        let c = rollout(12, 3000);
        assert!(a.iter().zip(&b).all(|(x, y)| x == y), "same seed, same transitions");
        // Bit-identical, not merely equal: compare raw f32 bits of every record.
        let bits = |t: &SceneTransition| t.next_state.iter().flat_map(|r| r.lidar.iter().chain([&r.x, &r.y, &r.heading])).map(|v| v.to_bits()).collect::<Vec<_>>();
        assert!(a.iter().zip(&b).all(|(x, y)| bits(x) == bits(y)));
        assert!(a.iter().zip(&c).any(|(x, y)| x != y));
    }

    /// A run config whose episodes hold machinery and walkers.
    fn shared_space() -> RunConfig {
        let mut cfg = RunConfig::default();
        (cfg.strangers.machinery, cfg.strangers.walkers) = ([1, 2], [2, 6]);
        cfg
    }

    #[test]
    fn scenes_with_machinery_and_walkers_are_deterministic_and_carry_them() {
        let cfg = shared_space();
        let a = rollout_with(&cfg, 21, 2000);
        let b = rollout_with(&cfg, 21, 2000);
        assert!(a.iter().zip(&b).all(|(x, y)| x == y), "same seed, same transitions, strangers included");
        assert!(a.iter().all(|t| t.validate().is_ok()));
        assert!(a.iter().all(|t| (3..=8).contains(&t.n_strangers())), "1-2 machines and 2-6 walkers in every scene");
        let moved = a.iter().filter(|t| (0..t.n_strangers()).any(|j| (t.next_strangers[j].x, t.next_strangers[j].y) != (t.strangers[j].x, t.strangers[j].y))).count();
        assert!(moved > 1900, "they move: {moved} of 2000 steps");
        assert!(a.iter().zip(&rollout_with(&cfg, 22, 2000)).any(|(x, y)| x != y));
        // Without them, episodes are the paper's, draw for draw: the scene's layouts are the
        // ones `random_layout` alone draws from the scene's seed (no draws for strangers).
        let plain = rollout(11, 500);
        assert!(plain.iter().all(|t| t.n_strangers() == 0));
        let cfg = RunConfig::default();
        let mut scene = Scene::new(&cfg, 11).expect("layout");
        let mut rng = Rng::new(11);
        for _ in 0..5 {
            let alone = random_layout(&cfg.sim, scene.curriculum().max_distance(), &mut rng).expect("layout");
            assert_eq!(scene.layout(), &alone);
            scene.reset().expect("layout");
        }
        // With a [strangers] section that asks for none, the same.
        let mut none = RunConfig::default();
        (none.strangers.walker_speed, none.strangers.machinery_waypoints) = ([0.7, 0.9], 3);
        assert_eq!(rollout_with(&none, 11, 500), plain);
    }

    #[test]
    fn the_density_curriculum_grows_the_crowd_over_a_scenes_first_episodes() {
        let mut cfg = RunConfig::default();
        (cfg.strangers.walkers, cfg.strangers.walkers_ramp_episodes) = ([1, 12], 20);
        let mut scene = Scene::new(&cfg, 5).expect("layout");
        let mut counts = Vec::new();
        for _ in 0..60 {
            counts.push(scene.layout().walkers.len());
            scene.reset().expect("layout");
        }
        for (e, &n) in counts.iter().enumerate() {
            let bound = if e >= 20 { 12 } else { 1 + (11 * e).div_ceil(20) };
            assert!((1..=bound).contains(&n), "episode {e}: {n} walkers, at most {bound}");
        }
        assert_eq!(counts[0], 1, "the first episode has the range's low end");
        assert!(counts[20..].iter().any(|&n| n > 9), "after the ramp the whole range: {counts:?}");
        // Off, the first episodes already draw from the whole range.
        cfg.strangers.walkers_ramp_episodes = 0;
        let mut scene = Scene::new(&cfg, 5).expect("layout");
        let first: Vec<usize> = (0..20).map(|_| { let n = scene.layout().walkers.len(); scene.reset().expect("layout"); n }).collect();
        assert!(first.iter().any(|&n| n > 6), "{first:?}");
    }

    #[test]
    fn a_resumed_scene_goes_on_with_its_ramp_and_curriculum_where_they_stood() {
        let mut cfg = RunConfig::default();
        (cfg.strangers.walkers, cfg.strangers.walkers_ramp_episodes) = ([1, 12], 200);
        let goal_distances = |scene: &Scene| scene.layout().robots.iter().map(|r| (r.goal - r.start.position()).norm()).fold(0.0f32, f32::max);
        // A fresh scene's first episodes hold one or two walkers, their goals within 1.5 m.
        let mut fresh = Scene::new(&cfg, 5).expect("layout");
        let mut first = Vec::new();
        for _ in 0..10 {
            first.push(fresh.layout().walkers.len());
            assert!(goal_distances(&fresh) <= 1.5 + 1e-4, "{}", goal_distances(&fresh));
            fresh.reset().expect("layout");
        }
        assert!(first.iter().all(|&n| n <= 2), "{first:?}");
        // Resumed after 200 episodes with the curriculum at 4 m: the whole range, goals farther.
        let mut resumed = Scene::new(&cfg, 5).expect("layout");
        resumed.resume_schedule(200, 4.0).expect("layout");
        assert_eq!((resumed.episodes(), resumed.curriculum().max_distance()), (201, 4.0));
        let (mut walkers, mut far) = (Vec::new(), 0.0f32);
        for _ in 0..10 {
            walkers.push(resumed.layout().walkers.len());
            far = far.max(goal_distances(&resumed));
            resumed.reset().expect("layout");
        }
        assert!(walkers.iter().any(|&n| n > 6), "{walkers:?}");
        assert!(far > 1.5, "goals beyond the fresh curriculum's 1.5 m: {far}");
    }

    /// The first `episodes` layouts of a training scene of `cfg` with 2-4 robots and seed 8,
    /// split into crowd episodes (an empty room) and rooms.
    fn crowds_and_rooms(cfg: &mut RunConfig, episodes: usize) -> (Vec<Layout>, Vec<Layout>) {
        (cfg.sim.robots, cfg.sim.robots_min) = (4, Some(2));
        let mut scene = Scene::new(cfg, 8).expect("layout");
        let layouts: Vec<Layout> = (0..episodes).map(|_| { let l = scene.layout().clone(); scene.reset().expect("layout"); l }).collect();
        layouts.into_iter().partition(|l| l.obstacles.is_empty())
    }

    #[test]
    fn crowd_episodes_draw_their_own_walkers_range() {
        let mut cfg = RunConfig::default();
        (cfg.strangers.walkers, cfg.strangers.crowd_walkers, cfg.strangers.crowd_episodes) = ([0, 2], Some([10, 12]), 0.5);
        let (crowds, rooms) = crowds_and_rooms(&mut cfg, 100);
        for l in &crowds {
            assert!((10..=12).contains(&l.walkers.len()), "a crowd episode holds crowd_walkers: {}", l.walkers.len());
        }
        for l in &rooms {
            assert!(l.walkers.len() <= 2, "a room holds walkers: {}", l.walkers.len());
        }
        assert!(crowds.len() > 20 && rooms.len() > 20, "{} crowds, {} rooms", crowds.len(), rooms.len());
    }

    #[test]
    fn a_share_of_training_episodes_is_the_crowd_suites() {
        use crate::sim::crowd::CROWD_RADIUS_M;
        let mut cfg = RunConfig::default();
        (cfg.strangers.walkers, cfg.strangers.crowd_episodes) = ([3, 10], 0.5);
        let (crowds, rooms) = crowds_and_rooms(&mut cfg, 200);
        for l in &crowds {
            assert!(l.machinery.is_empty() && (3..=10).contains(&l.walkers.len()) && (2..=4).contains(&l.robots.len()), "{l:?}");
            for r in &l.robots {
                let (start, goal) = (r.start.position(), r.goal);
                assert!((start.coords.norm() - CROWD_RADIUS_M).abs() < 1e-4 && (goal.coords + start.coords).norm() < 1e-4, "on the circle, bound for the opposite point");
            }
        }
        assert!((70..=130).contains(&crowds.len()), "about half of 200 episodes are crowds: {} ({} rooms)", crowds.len(), rooms.len());
        // The same seed, the same episodes.
        let mut again = Scene::new(&cfg, 8).expect("layout");
        let mut first = Scene::new(&cfg, 8).expect("layout");
        for _ in 0..20 {
            assert_eq!(again.layout(), first.layout());
            again.reset().expect("layout");
            first.reset().expect("layout");
        }
    }

    fn strangers_scene(machinery: Vec<MachinerySpec>, walkers: Vec<WalkerSpec>) -> Scene {
        let mut s = Scene::new(&RunConfig::default(), 0).expect("default layout");
        let robots = vec![Spawn { start: Pose { x: -2.0, y: 0.0, heading: 0.0 }, goal: Point2::new(3.0, 0.0) }];
        s.reset_to(Layout { room_size: 10.0, obstacles: vec![], robots, machinery, walkers });
        s
    }

    #[test]
    fn the_intrusion_penalty_charges_standing_in_a_strangers_predicted_way() {
        // A blind walker 3 m ahead walks at 1 m/s into a robot standing still: the step's
        // reward loses 2 once the walker's 2 s prediction covers the robot, 4 at 1 s, and
        // nothing before (between the two horizons' discs, nothing too); off, or with the
        // walker going away, nothing at all.
        let rewards = |penalty: f32, goal: [f32; 2]| -> Vec<f32> {
            let mut s = strangers_scene(vec![], vec![WalkerSpec { start: [1.0, 0.0], goals: vec![goal], speed: 1.0, sees_robots: false, radius: 0.25 }]);
            s.reward.intrusion_penalty = penalty;
            let mut out = Vec::new();
            while !s.episode_over() && out.len() < 60 {
                let o = s.step(&[STILL]);
                out.push(o.transition.reward[0]);
            }
            out
        };
        let (off, on) = (rewards(0.0, [-4.0, 0.0]), rewards(8.0, [-4.0, 0.0]));
        assert_eq!(off.len(), on.len(), "the penalty changes no motion");
        let diff: Vec<f32> = off.iter().zip(&on).map(|(a, b)| b - a).collect();
        let first = |d: f32| diff.iter().position(|&x| (x - d).abs() < 1e-4);
        let (two, four) = (first(-2.0).expect("the 2 s prediction"), first(-4.0).expect("the 1 s prediction"));
        assert!(two > 0 && two < four, "2 s before 1 s: {diff:?}");
        assert!(diff[..two].iter().all(|&x| x == 0.0) && diff.iter().all(|&x| [0.0, -2.0, -4.0].iter().any(|d| (x - d).abs() < 1e-4)), "{diff:?}");
        let (away_off, away_on) = (rewards(0.0, [4.0, 0.0]), rewards(8.0, [4.0, 0.0]));
        assert_eq!(away_off, away_on, "a walker going away is in nobody's way");
        // A loader driving at the robot: its box where it will be, not a disc.
        use crate::sim::machinery::{Footprint, RouteMode};
        let loader = MachinerySpec { route: vec![[1.0, 0.0], [-4.0, 0.0]], mode: RouteMode::BackAndForth, speed: 0.5, omega_max: 1.0, footprint: Footprint::Box { length: 0.8, width: 0.5 }, wait_s: 0.0 };
        let mut s = strangers_scene(vec![loader], vec![]);
        let mut horizons = Vec::new();
        while !s.episode_over() && horizons.len() < 60 {
            s.step(&[STILL]);
            horizons.push(s.first_intrusion(0));
        }
        let (two, one) = (horizons.iter().position(|&k| k == Some(1)), horizons.iter().position(|&k| k == Some(0)));
        assert!(matches!((two, one), (Some(a), Some(b)) if 0 < a && a < b), "{horizons:?}");
    }

    fn run(s: &mut Scene, action: [f32; 2], steps: usize) -> Option<CollisionKind> {
        for _ in 0..steps {
            if s.episode_over() {
                break;
            }
            s.step(&[action]);
        }
        s.stats()[0].collision
    }

    #[test]
    fn the_lidar_sees_machinery_and_walkers_and_collisions_are_told_apart() {
        use crate::sim::machinery::{Footprint, RouteMode};
        // A loader parked across the robot's path (its route is short and it waits).
        let loader = MachinerySpec { route: vec![[0.0, 0.0], [0.0, 0.01]], mode: RouteMode::BackAndForth, speed: 0.1, omega_max: 1.0, footprint: Footprint::Box { length: 0.8, width: 0.5 }, wait_s: 100.0 };
        let s = strangers_scene(vec![loader.clone()], vec![]);
        let ahead = s.records()[0].lidar[LIDAR_SECTORS / 2];
        assert!((ahead - 1.75).abs() < 0.05, "the loader's side is 1.75 m ahead: {ahead}");
        assert_eq!(s.strangers().len(), 1);
        assert_eq!(s.strangers()[0].kind, StrangerKind::Machinery as u32);
        let mut s = strangers_scene(vec![loader], vec![]);
        assert_eq!(run(&mut s, FAST, 100), Some(CollisionKind::Machinery));
        // A walker that ignores robots, walking into the robot.
        let blind = WalkerSpec { start: [0.0, 0.0], goals: vec![[-4.0, 0.0]], speed: 1.0, sees_robots: false, radius: 0.25 };
        let mut s = strangers_scene(vec![], vec![blind.clone()]);
        assert_eq!(run(&mut s, STILL, 100), Some(CollisionKind::Walker));
        assert!(s.stats()[0].near_walker_steps > 0 && s.stats()[0].min_stranger_gap < 0.5);
        // One that sees robots walks round a robot standing still.
        let mut s = strangers_scene(vec![], vec![WalkerSpec { sees_robots: true, ..blind }]);
        assert_eq!(run(&mut s, STILL, 100), None);
        assert!(s.stats()[0].min_stranger_gap > 0.0, "kept clear: {}", s.stats()[0].min_stranger_gap);
        assert!(s.walkers()[0].position.x < -2.5, "and walked on past it: {:?}", s.walkers()[0].position);
        // The wall, and another robot.
        let mut s = scene_with(&[(-2.0, 0.0, PI, 3.0, 0.0)], vec![]);
        assert_eq!(run(&mut s, FAST, 200), Some(CollisionKind::Static));
        let mut s = scene_with(&[(0.0, 0.0, 0.0, 4.0, 0.0), (0.6, 0.0, PI, -4.0, 0.0)], vec![]);
        s.step(&[FAST, FAST]);
        assert_eq!(s.stats()[0].collision, Some(CollisionKind::Robot));
    }
}
