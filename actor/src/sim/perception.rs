//! What each robot observes of the scene under `[observation]`: its lidar with noise and
//! dropouts, its own pose and velocity with noise, and the other agents (its edges) as shared
//! states or as its own lidar perceives them, late, noisy, with missing updates bridged by a
//! tracker. Pure and seeded: the same scene seed gives the same observations.
//!
//! With [`ObservationConfig::observes_exactly`] the scene never builds one of these, so the
//! paper's runs draw nothing more and stay bit-identical.
//!
//! **Shared edges** (the paper's source): another agent's state, `edge_latency_steps` old,
//! reaches the robot unless the update is lost (`edge_loss`); a received state carries
//! Gaussian noise on position, heading and velocities. **Perceived edges**: the robot sees
//! another agent only within its lidar's range and 180° field of view, in line of sight (three
//! rays, to the agent's centre and across its width, none blocked by an obstacle, a machine or
//! another agent's disc); it measures the agent's centre with the position noise and runs an
//! α–β tracker over those measurements for its velocity, heading (the direction of motion) and
//! turn rate. Either way an agent with no update at a step is moved on at its estimated
//! velocity and turn rate, and dropped after `track_timeout_steps` without one; an agent beyond
//! `perception_range_m` or outside `field_of_view_deg` is no edge.

use std::collections::VecDeque;

use nalgebra::{Point2, Vector2};
use yana_shared::config::{EdgeSource, ObservationConfig, SimConfig};
use yana_shared::features::relative_bearing;
use yana_shared::rng::Rng;
use yana_shared::state::{AgentRecord, EdgeKind, EgoView, StrangerRecord};

use super::robot::wrap_angle;
use super::world::{Obstacle, World};

/// The α–β tracker's gains for perceived agents: position, velocity.
const ALPHA: f32 = 0.5;
const BETA: f32 = 0.2;
/// Below this estimated speed, m/s, a perceived agent's heading is kept rather than taken from
/// its (noise-dominated) direction of motion.
const HEADING_FROM_MOTION_MPS: f32 = 0.05;
/// The lidar's field of view, degrees: the limit of perceived edges.
const LIDAR_FOV_DEG: f32 = 180.0;

/// Which agent of the scene an edge is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Robot `j` of the scene.
    Robot(usize),
    /// Machine or walker `k` of the scene's strangers (machinery first).
    Stranger(usize),
}

/// Another agent as a robot believes it: the pose and velocities of Eq. (6) in an
/// [`AgentRecord`]'s `x`, `y`, `heading`, `v_prev`, `omega_prev`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Believed {
    /// Which agent it is.
    pub source: Source,
    /// What it is (a robot tells a machine from a walker by its look, not its motion).
    pub kind: EdgeKind,
    /// What the robot believes of it.
    pub record: AgentRecord,
}

/// One robot's observation: its own record as its sensors give it, and the agents it believes
/// around it, robots in scene order then strangers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// Lidar, goal distance and bearing, last command as observed; `x`, `y`, `heading` its
    /// believed pose (the ego side of its edges).
    pub me: AgentRecord,
    /// The other agents it believes in.
    pub others: Vec<Believed>,
}

impl Observation {
    /// The observation as the transition carries it to the learner, and as the policy acts on
    /// it: its own record and each believed agent's pose and velocities.
    pub fn view(&self) -> EgoView {
        let mut v = EgoView { me: self.me, ..EgoView::default() };
        v.set_others(self.others.iter().map(|b| (&b.record, b.kind)));
        v
    }
}

/// The truth a step's observations are made from.
#[derive(Clone, Copy, Debug)]
pub struct Truth<'a> {
    /// Every robot's true record (exact lidar, true pose).
    pub robots: &'a [AgentRecord],
    /// Every robot's goal.
    pub goals: &'a [Point2<f32>],
    /// The machinery then the walkers.
    pub strangers: &'a [StrangerRecord],
    /// The radius of each stranger's disc for line of sight (a walker's radius; a machine's
    /// bounding radius).
    pub stranger_radii: &'a [f32],
    /// The machines' footprints as they stand (the first `machine_shapes.len()` strangers).
    pub machine_shapes: &'a [Obstacle],
    /// The room and its obstacles.
    pub world: &'a World,
    /// The robots' radius.
    pub robot_radius: f32,
}

/// One agent's track in one robot's belief.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Track {
    position: Vector2<f32>,
    velocity: Vector2<f32>,
    heading: f32,
    /// Speed along the heading and turn rate, as the edge carries them.
    v: f32,
    omega: f32,
    /// Steps since its last update.
    age: u32,
}

impl Track {
    /// Moves it on by `dt` at its velocity and turn rate.
    fn coast(&mut self, dt: f32) {
        self.position += self.velocity * dt;
        let turned = wrap_angle(self.heading + self.omega * dt);
        let (s, c) = turned.sin_cos();
        self.velocity = Vector2::new(c, s) * self.velocity.norm();
        self.heading = turned;
        self.age += 1;
    }

    fn record(&self) -> AgentRecord {
        AgentRecord { x: self.position.x, y: self.position.y, heading: self.heading, v_prev: self.v, omega_prev: self.omega, ..AgentRecord::default() }
    }
}

/// The true states of one step, for latency.
#[derive(Clone, Debug, Default)]
struct Snapshot {
    robots: Vec<AgentRecord>,
    strangers: Vec<StrangerRecord>,
}

/// The observations of every robot of a scene, step after step.
#[derive(Clone, Debug)]
pub struct Perception {
    /// The configured levels.
    base: ObservationConfig,
    /// This episode's levels: `base`, or `base` scaled by a factor drawn at the episode's
    /// start when its `level_range` is a range (domain randomisation).
    cfg: ObservationConfig,
    rng: Rng,
    dt: f32,
    lidar_range: f32,
    history: VecDeque<Snapshot>,
    /// `tracks[i][o]`: robot i's track of agent o (robots, then strangers).
    tracks: Vec<Vec<Option<Track>>>,
    observations: Vec<Observation>,
}

impl Perception {
    /// Observations under `cfg` for robots of `sim`, drawn from `rng`.
    pub fn new(cfg: &ObservationConfig, sim: &SimConfig, rng: Rng) -> Self {
        let mut p = Self { base: *cfg, cfg: *cfg, rng, dt: sim.dt, lidar_range: sim.lidar_range, history: VecDeque::new(), tracks: Vec::new(), observations: Vec::new() };
        p.draw_levels();
        p
    }

    /// Forgets the previous episode (no history, no tracks) and draws the next one's levels.
    pub fn reset(&mut self) {
        self.history.clear();
        self.tracks.clear();
        self.observations.clear();
        self.draw_levels();
    }

    /// This episode's levels: a factor of `level_range` (nothing drawn when it is one value;
    /// a factor of 1 gives the configured levels exactly).
    fn draw_levels(&mut self) {
        let [lo, hi] = self.base.level_range;
        let factor = if self.base.randomises() { self.rng.range(lo, hi) } else { lo };
        self.cfg = self.base.scaled(factor);
    }

    /// What it models in this episode (the configured levels, or this episode's draw).
    pub fn config(&self) -> &ObservationConfig {
        &self.cfg
    }

    /// The observations of the last [`Perception::observe`], one per robot.
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// The executed command for a commanded `(v, ω)`: gain and additive noise, within the
    /// robot's limits.
    pub fn actuate(&mut self, v: f32, omega: f32, sim: &SimConfig) -> (f32, f32) {
        let c = self.cfg;
        if c.actuation_gain_std == 0.0 && c.actuation_std == 0.0 {
            return (v, omega);
        }
        let v = v * (1.0 + c.actuation_gain_std * self.rng.normal()) + c.actuation_std * self.rng.normal();
        let omega = omega * (1.0 + c.actuation_gain_std * self.rng.normal()) + c.actuation_std * self.rng.normal();
        (v.clamp(sim.v_min, sim.v_max), omega.clamp(sim.omega_min, sim.omega_max))
    }

    /// Makes every robot's observation of `truth`, one control step after the last.
    pub fn observe(&mut self, truth: &Truth<'_>) {
        let (n, m) = (truth.robots.len(), truth.strangers.len());
        // The oldest snapshot's buffers are reused for the newest once the history is full.
        let mut snap = if self.history.len() > self.cfg.edge_latency_steps as usize { self.history.pop_front().unwrap_or_default() } else { Snapshot::default() };
        snap.robots.clear();
        snap.robots.extend_from_slice(truth.robots);
        snap.strangers.clear();
        snap.strangers.extend_from_slice(truth.strangers);
        self.history.push_back(snap);
        if self.tracks.len() != n || self.tracks.first().is_some_and(|t| t.len() != n + m) {
            self.tracks = vec![vec![None; n + m]; n];
        }
        // Taken out for the loop (it reads the oldest snapshot while the tracks change), then
        // put back; last step's observation vectors are reused.
        let history = std::mem::take(&mut self.history);
        let seen = history.front().expect("just pushed");
        let mut observations = std::mem::take(&mut self.observations);
        observations.resize_with(n, Observation::default);
        for i in 0..n {
            let me = self.own_record(&truth.robots[i], truth.goals[i]);
            let ego = &truth.robots[i];
            let mut others = std::mem::take(&mut observations[i].others);
            others.clear();
            for o in 0..n + m {
                if o == i {
                    continue;
                }
                let (source, kind, state, radius) = if o < n {
                    (Source::Robot(o), EdgeKind::Robot, seen.robots.get(o).copied().unwrap_or(truth.robots[o]), truth.robot_radius)
                } else {
                    let k = o - n;
                    (Source::Stranger(k), truth.strangers[k].edge_kind(), seen.strangers.get(k).map_or(truth.strangers[k].as_agent(), StrangerRecord::as_agent), truth.stranger_radii[k])
                };
                let track = self.update(i, o, ego, &state, source, radius, truth);
                if let Some(t) = track {
                    others.push(Believed { source, kind, record: t.record() });
                }
            }
            observations[i] = Observation { me, others };
        }
        self.observations = observations;
        self.history = history;
    }

    /// Robot `i`'s own record as its sensors give it.
    fn own_record(&mut self, truth: &AgentRecord, goal: Point2<f32>) -> AgentRecord {
        let c = self.cfg;
        let mut r = *truth;
        for l in &mut r.lidar {
            if c.lidar_dropout > 0.0 && (self.rng.uniform() as f32) < c.lidar_dropout {
                *l = self.lidar_range;
            } else if c.lidar_std_m > 0.0 || c.lidar_bias_m != 0.0 {
                *l = (*l + c.lidar_bias_m + c.lidar_std_m * self.rng.normal()).clamp(0.0, self.lidar_range);
            }
        }
        if c.pose_std_m > 0.0 || c.heading_std_rad > 0.0 {
            r.x += c.pose_std_m * self.rng.normal();
            r.y += c.pose_std_m * self.rng.normal();
            r.heading = wrap_angle(r.heading + c.heading_std_rad * self.rng.normal());
            let (dx, dy) = (goal.x - r.x, goal.y - r.y);
            let (hs, hc) = r.heading.sin_cos();
            let (cos_t, sin_t) = relative_bearing(hc, hs, dx, dy);
            (r.goal_dist, r.cos_theta, r.sin_theta) = ((dx * dx + dy * dy).sqrt(), cos_t, sin_t);
        }
        if c.velocity_std > 0.0 {
            r.v_prev += c.velocity_std * self.rng.normal();
            r.omega_prev += c.velocity_std * self.rng.normal();
        }
        r
    }

    /// Robot `i`'s track of agent `o` after this step, given the agent's state as it reaches
    /// the robot (`state`, already `edge_latency_steps` old).
    #[allow(clippy::too_many_arguments)]
    fn update(&mut self, i: usize, o: usize, ego: &AgentRecord, state: &AgentRecord, source: Source, radius: f32, truth: &Truth<'_>) -> Option<Track> {
        let c = self.cfg;
        let rel = Vector2::new(state.x - ego.x, state.y - ego.y);
        let dist = rel.norm();
        let (cos_b, sin_b) = relative_bearing(ego.heading.cos(), ego.heading.sin(), rel.x, rel.y);
        let bearing_deg = sin_b.atan2(cos_b).to_degrees();
        let in_fov = |fov: f32| fov >= 360.0 || bearing_deg.abs() <= fov / 2.0;
        let gated = c.perception_range_m.is_some_and(|r| dist > r) || !in_fov(c.field_of_view_deg);
        let visible = match c.edges {
            EdgeSource::Shared => !gated,
            EdgeSource::Perceived => !gated && dist <= self.lidar_range + radius && in_fov(LIDAR_FOV_DEG) && line_of_sight(ego, state, radius, i, source, truth),
        };
        let lost = c.edge_loss > 0.0 && (self.rng.uniform() as f32) < c.edge_loss;
        let mut slot = self.tracks[i][o];
        if gated {
            self.tracks[i][o] = None;
            return None;
        }
        if visible && !lost {
            let dt = self.dt;
            let mut noisy = |x: f32, s: f32| if s > 0.0 { x + s * self.rng.normal() } else { x };
            let z = Vector2::new(noisy(state.x, c.edge_position_std_m), noisy(state.y, c.edge_position_std_m));
            let next = match c.edges {
                EdgeSource::Shared => {
                    let heading = if c.edge_heading_std_rad > 0.0 { wrap_angle(noisy(state.heading, c.edge_heading_std_rad)) } else { state.heading };
                    let v = noisy(state.v_prev, c.edge_velocity_std);
                    let omega = noisy(state.omega_prev, c.edge_velocity_std);
                    let (s, co) = heading.sin_cos();
                    Track { position: z, velocity: Vector2::new(co, s) * v, heading, v, omega, age: 0 }
                }
                EdgeSource::Perceived => match slot {
                    None => {
                        let heading = rel.y.atan2(rel.x);
                        Track { position: z, velocity: Vector2::zeros(), heading, v: 0.0, omega: 0.0, age: 0 }
                    }
                    Some(t) => {
                        // α–β over the measured centre; heading from the direction of motion.
                        let steps = (t.age + 1) as f32;
                        let predicted = t.position + t.velocity * (dt * steps);
                        let r = z - predicted;
                        let position = predicted + r * ALPHA;
                        let velocity = t.velocity + r * (BETA / (dt * steps));
                        let speed = velocity.norm();
                        let heading = if speed > HEADING_FROM_MOTION_MPS { velocity.y.atan2(velocity.x) } else { t.heading };
                        let omega = t.omega + BETA * (wrap_angle(heading - t.heading) / (dt * steps) - t.omega);
                        Track { position, velocity, heading, v: speed, omega, age: 0 }
                    }
                },
            };
            slot = Some(next);
        } else if let Some(t) = &mut slot {
            t.coast(self.dt);
            if t.age > c.track_timeout_steps {
                slot = None;
            }
        }
        self.tracks[i][o] = slot;
        slot
    }
}

/// The true line of sight from robot `i` (`ego`) to an agent at `target` of `radius`: three rays
/// (its centre, and either side at 0.8 of its radius), at least one unblocked by an obstacle,
/// a machine or another agent's disc.
fn line_of_sight(ego: &AgentRecord, target: &AgentRecord, radius: f32, i: usize, source: Source, truth: &Truth<'_>) -> bool {
    let origin = Point2::new(ego.x, ego.y);
    let centre = Point2::new(target.x, target.y);
    let to = centre - origin;
    let d = to.norm();
    if d < 1e-6 {
        return true;
    }
    let perp = Vector2::new(-to.y, to.x) / d;
    [0.0f32, 0.8, -0.8].iter().any(|&side| {
        let aim = centre + perp * (side * radius);
        let ray = aim - origin;
        let len = ray.norm();
        // The agent's surface along this ray: in front of its centre by about its radius.
        let reach = (if side == 0.0 { len - radius } else { len - 0.4 * radius }).max(0.0);
        let dir = ray / len;
        !blocked(&origin, &dir, reach, i, source, truth)
    })
}

/// Whether something other than robot `i` and the target blocks the ray from `origin` along
/// `dir` before `reach`.
fn blocked(origin: &Point2<f32>, dir: &Vector2<f32>, reach: f32, i: usize, target: Source, truth: &Truth<'_>) -> bool {
    if truth.world.obstacles.iter().any(|o| o.cast_ray(origin, dir, reach).is_some_and(|t| t < reach)) {
        return true;
    }
    let disc = |c: Point2<f32>, r: f32| ray_disc(origin, dir, &c, r).is_some_and(|t| t < reach);
    for (j, r) in truth.robots.iter().enumerate() {
        if j != i && target != Source::Robot(j) && disc(Point2::new(r.x, r.y), truth.robot_radius) {
            return true;
        }
    }
    let machines = truth.machine_shapes.len();
    for (k, s) in truth.strangers.iter().enumerate() {
        if target == Source::Stranger(k) {
            continue;
        }
        let hit = if k < machines { truth.machine_shapes[k].cast_ray(origin, dir, reach).is_some_and(|t| t < reach) } else { disc(Point2::new(s.x, s.y), truth.stranger_radii[k]) };
        if hit {
            return true;
        }
    }
    false
}

/// Distance along the unit `dir` from `origin` to a disc, if the ray meets it (0 from inside).
fn ray_disc(origin: &Point2<f32>, dir: &Vector2<f32>, centre: &Point2<f32>, radius: f32) -> Option<f32> {
    let oc = origin - centre;
    let b = oc.dot(dir);
    let c = oc.norm_squared() - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let disc = b * b - c;
    if disc < 0.0 || b > 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::layout::{Layout, Spawn};
    use crate::sim::robot::Pose;
    use crate::sim::world::ObstacleSpec;
    use crate::sim::Scene;
    use yana_shared::config::RunConfig;
    use yana_shared::features::{edge_features, edges_of, node_features};

    /// Three robots: 0 at the origin facing +x, 1 ahead of it at 3 m, 2 behind it at 2 m.
    fn layout(obstacles: Vec<ObstacleSpec>) -> Layout {
        let spawn = |x: f32, y: f32, heading: f32| Spawn { start: Pose { x, y, heading }, goal: Point2::new(x, 4.0) };
        Layout { room_size: 10.0, obstacles, robots: vec![spawn(0.0, 0.0, 0.0), spawn(3.0, 0.0, std::f32::consts::PI), spawn(-2.0, 0.0, 0.0)], machinery: vec![], walkers: vec![] }
    }

    fn scene(observation: ObservationConfig, seed: u64, obstacles: Vec<ObstacleSpec>) -> Scene {
        let cfg = RunConfig { observation, ..RunConfig::default() };
        Scene::with_layout(&cfg, layout(obstacles), seed)
    }

    /// Steps every robot forward slowly.
    fn drive(s: &mut Scene, steps: usize) {
        for _ in 0..steps {
            s.step(&[[-0.5, 0.1], [-0.5, -0.1], [-0.5, 0.0]]);
        }
    }

    fn edges_seen(s: &Scene, i: usize) -> Vec<Source> {
        s.observations().expect("observed")[i].others.iter().map(|b| b.source).collect()
    }

    #[test]
    fn the_paper_s_world_builds_no_observations_and_a_zero_level_gives_the_true_features() {
        assert!(scene(ObservationConfig::default(), 1, vec![]).observations().is_none());
        // Non-exact in form (a range no edge reaches), nothing drawn: the paper's features.
        let mut s = scene(ObservationConfig { perception_range_m: Some(1e6), ..Default::default() }, 1, vec![]);
        drive(&mut s, 5);
        let mut want = Vec::new();
        for (i, o) in s.observations().expect("observed").iter().enumerate() {
            assert_eq!(node_features(&o.me), node_features(&s.records()[i]));
            edges_of(s.records(), s.strangers(), i, &mut want);
            let got: Vec<_> = o.others.iter().map(|b| edge_features(&o.me, &b.record, b.kind)).collect();
            assert_eq!(got, want, "robot {i}");
        }
    }

    #[test]
    fn a_seeded_level_is_deterministic_and_another_seed_differs() {
        let run = |seed| {
            let mut s = scene(ObservationConfig::realistic(), seed, vec![]);
            let mut all = Vec::new();
            for _ in 0..20 {
                drive(&mut s, 1);
                all.push(s.observations().expect("observed").to_vec());
            }
            (all, s.robots().iter().map(|r| r.pose).collect::<Vec<_>>())
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3).0, run(4).0);
    }

    #[test]
    fn each_knob_changes_what_it_should_and_nothing_else() {
        let observed = |c: ObservationConfig| {
            let mut s = scene(c, 5, vec![]);
            drive(&mut s, 3);
            (s.observations().expect("observed")[0].clone(), s.records()[0], s.records()[1])
        };
        let base = ObservationConfig { perception_range_m: Some(1e6), ..Default::default() };
        // Lidar noise: the lidar, nothing else.
        let (o, me, _) = observed(ObservationConfig { lidar_std_m: 0.05, ..base });
        assert_ne!(o.me.lidar, me.lidar);
        assert_eq!(AgentRecord { lidar: me.lidar, ..o.me }, me);
        assert_eq!(o.others.len(), 2);
        // Dropouts read as the range cap.
        let (o, _, _) = observed(ObservationConfig { lidar_dropout: 1.0, ..base });
        assert!(o.me.lidar.iter().all(|&l| l == RunConfig::default().sim.lidar_range));
        // Own pose noise: the pose, the goal's distance and bearing; not the lidar.
        let (o, me, _) = observed(ObservationConfig { pose_std_m: 0.05, heading_std_rad: 0.05, ..base });
        assert_eq!(o.me.lidar, me.lidar);
        assert!(o.me.x != me.x && o.me.heading != me.heading && o.me.goal_dist != me.goal_dist);
        assert_eq!((o.me.v_prev, o.me.omega_prev), (me.v_prev, me.omega_prev));
        // Edge noise: the others' positions, not their headings or velocities, not the ego.
        let (o, me, other) = observed(ObservationConfig { edge_position_std_m: 0.1, ..base });
        assert_eq!(o.me, me);
        let b = o.others[0].record;
        assert!(b.x != other.x && b.y != other.y);
        assert_eq!((b.heading, b.v_prev, b.omega_prev), (other.heading, other.v_prev, other.omega_prev));
    }

    #[test]
    fn edges_arrive_late_by_the_latency() {
        let mut s = scene(ObservationConfig { edge_latency_steps: 2, ..Default::default() }, 1, vec![]);
        let mut truth = vec![s.records()[1]];
        for _ in 0..6 {
            drive(&mut s, 1);
            truth.push(s.records()[1]);
            let b = s.observations().expect("observed")[0].others[0].record;
            let then = truth[truth.len().saturating_sub(3)];
            assert_eq!((b.x, b.y, b.heading), (then.x, then.y, then.heading));
        }
    }

    #[test]
    fn lost_updates_coast_then_drop_and_a_range_keeps_far_agents_out() {
        // Every update lost: nobody is ever known.
        let mut s = scene(ObservationConfig { edge_loss: 1.0, ..Default::default() }, 1, vec![]);
        drive(&mut s, 3);
        assert!(s.observations().expect("observed").iter().all(|o| o.others.is_empty()));
        // Robot 1 (3 m ahead) is beyond 2.5 m; robot 2 (2 m behind) within.
        let s = scene(ObservationConfig { perception_range_m: Some(2.5), ..Default::default() }, 1, vec![]);
        assert_eq!(edges_seen(&s, 0), vec![Source::Robot(2)]);
        // A field of view of 90° ahead: only robot 1.
        let s = scene(ObservationConfig { field_of_view_deg: 90.0, ..Default::default() }, 1, vec![]);
        assert_eq!(edges_seen(&s, 0), vec![Source::Robot(1)]);
        // A track without updates moves on at its velocity, then goes after the timeout.
        let mut p = Perception::new(&ObservationConfig { edge_loss: 0.5, track_timeout_steps: 3, ..Default::default() }, &RunConfig::default().sim, Rng::new(1));
        p.tracks = vec![vec![None, Some(Track { position: Vector2::new(1.0, 0.0), velocity: Vector2::new(0.5, 0.0), heading: 0.0, v: 0.5, omega: 0.0, age: 0 })]];
        let mut t = p.tracks[0][1].expect("track");
        t.coast(0.1);
        assert!((t.position.x - 1.05).abs() < 1e-6 && t.age == 1);
    }

    #[test]
    fn a_perceived_agent_is_seen_only_in_line_of_sight_within_the_lidar_s_view() {
        let perceived = ObservationConfig { edges: EdgeSource::Perceived, ..Default::default() };
        // Robot 1 ahead is seen; robot 2 behind is outside the lidar's 180°.
        let s = scene(perceived, 1, vec![]);
        assert_eq!(edges_seen(&s, 0), vec![Source::Robot(1)]);
        assert_eq!(edges_seen(&s, 1), vec![Source::Robot(0)], "robot 2 stands behind robot 0, hidden by it");
        // A box between robots 0 and 1 hides each from the other.
        let wall = ObstacleSpec::Box { center: [1.5, 0.0], half_extents: [0.1, 0.6], angle_deg: 0.0 };
        let s = scene(perceived, 1, vec![wall]);
        assert!(edges_seen(&s, 0).is_empty());
        assert!(edges_seen(&s, 1).is_empty());
        // Seen, the tracker follows its centre closely and finds its speed.
        let mut s = scene(perceived, 1, vec![]);
        drive(&mut s, 10);
        let b = s.observations().expect("observed")[0].others[0];
        let truth = s.records()[1];
        assert!((b.record.x - truth.x).abs() < 0.05 && (b.record.y - truth.y).abs() < 0.05, "{b:?} vs {truth:?}");
        let (v, _) = crate::sim::robot::command_from_action([-0.5, -0.1], &RunConfig::default().sim);
        assert!((b.record.v_prev - v).abs() < 0.3 * v, "tracked speed {} for {v}", b.record.v_prev);
    }

    #[test]
    fn a_delayed_command_is_executed_one_step_late() {
        let mut s = scene(ObservationConfig { control_delay_steps: 1, ..Default::default() }, 1, vec![]);
        let start = s.robots()[0].pose;
        s.step(&[[1.0, 0.0]; 3]);
        assert_eq!(s.robots()[0].pose, start, "the first step executes the command before it: none");
        s.step(&[[1.0, 0.0]; 3]);
        assert!(s.robots()[0].pose.x > start.x);
        assert!(s.observations().is_none(), "actuation alone changes no observation");
    }
}
