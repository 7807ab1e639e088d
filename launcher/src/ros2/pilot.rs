//! The drive node's decisions, pure: from the newest messages to one command per control
//! period. No DDS, no clock: the node ([`super::drive`]) feeds it what arrives with the time
//! it arrived, and publishes what [`Pilot::poll`] returns.
//!
//! What the policy sees is built the way the simulator builds it (`shared/src/features.rs`):
//! - **node** (Eq. 5): the 20 sectors of the newest `scan` ([`super::scan`]); the distance and
//!   the bearing (cos, sin) from the `odom` pose to the goal, or to the path's next waypoint
//!   beyond the lookahead ([`yana_actor::sim::follow`]); the last command this node sent (the
//!   simulator's v_{t−1}, ω_{t−1}: what was executed);
//! - **edges** (Eq. 6): each neighbour's `odom` pose and twist (`linear.x`, `angular.z`: the
//!   paper's shared states), one edge per neighbour heard from within `neighbour_timeout_s`.
//!
//! Behind the stranger shield ([`Pilot::with_shield`], a model evaluated behind it): each
//! stranger's `odom` (a machine's own, or a tracker's for a person) and each person of the
//! newest `people_msgs/People` ([`Pilot::people`]), heard from within `neighbour_timeout_s`,
//! is a disc of `stranger_radius_m` that yields to nobody; where the
//! policy's command would run into one within ORCA's look-ahead, the command is ORCA's velocity
//! nearest it that avoids the strangers, the neighbours and what the scan sees
//! ([`yana_actor::shield::Shield::filter_one`]: the node has no map of the room; the scan's
//! beams, joined where the robot could not pass between them, are its walls).
//!
//! Frames: the goal or path may be in another frame than the odometry (a path in `map`, the
//! robot's and its neighbours' odometry in `odom`): every pose is brought into the goal's frame
//! through the transforms heard on `/tf` and `/tf_static` ([`super::tf`]) when the command is
//! decided. A transform that is missing, or that stopped arriving, stops the robot (zero, every
//! scan, [`Why::NoTransform`]) until it is back. Frames of the same name, or a message that
//! names none, need no transform.
//!
//! When it acts: on a new scan, once the robot's own odometry of that time has arrived (or
//! `sync_wait_s` after the scan, with the newest odometry), at most once per 0.9 control
//! periods by the scans' stamps (a faster lidar is thinned to the policy's rate). A scan with
//! the stamp of the one last acted on gets the same command again (a simulator that resends a
//! step whose answer it missed). When it stops: the final goal within `sim.goal_threshold`
//! (zero, every scan); no scan or no odometry for `timeout_s` once it has driven (zero, once
//! per control period, until they are back). Without a goal it sends nothing (one zero if it
//! was moving).

use yana_actor::sim::follow::PathFollower;
use super::msgs::{LaserScan, Odometry, Path, People, PoseStamped, TFMessage};
use super::tf::{Planar, TfBuffer, TfError};
use super::scan::{Scan, ScanError, beams, sectors};
use yana_actor::policy::Policy;
use yana_actor::shield::{Disc, Near, ScanWalls, Shield};
use yana_actor::sim::robot::command_from_action;
use yana_shared::config::SimConfig;
use yana_shared::features::{Edge, edge_features, node_features, retarget};
use yana_shared::state::{AgentRecord, EdgeKind};
use yana_shared::LIDAR_SECTORS;

/// The drive node's parameters (`launcher drive`'s flags), beside the model's `sim` limits.
#[derive(Clone, Debug, PartialEq)]
pub struct PilotConfig {
    /// The model's simulator settings: control period `dt`, v and ω limits, `lidar_range`
    /// (the sectors' cap), `goal_threshold`.
    pub sim: SimConfig,
    /// No scan or no odometry for this long (seconds) stops the robot.
    pub timeout_s: f64,
    /// A neighbour not heard from for this long (seconds) is no longer an edge.
    pub neighbour_timeout_s: f64,
    /// A path's waypoint is the policy's goal once it lies this far ahead, metres.
    pub lookahead_m: f32,
    /// How long a scan waits for the robot's own odometry of its time, seconds.
    pub sync_wait_s: f64,
    /// Behind the shield: the disc each stranger is kept out of, metres.
    pub stranger_radius_m: f32,
    /// A transform from `/tf` is good for this long after it arrived, seconds.
    pub tf_timeout_s: f64,
}

impl PilotConfig {
    /// The defaults of `launcher drive` for a model's `sim` settings.
    pub fn new(sim: SimConfig) -> Self {
        Self { sim, timeout_s: 0.5, neighbour_timeout_s: 1.0, lookahead_m: 1.0, sync_wait_s: 0.05, stranger_radius_m: yana_actor::shield::NODE_STRANGER_RADIUS_M, tf_timeout_s: 1.0 }
    }
}

/// Why a command is what it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Why {
    /// The policy's action.
    Driving,
    /// The stranger shield's: the policy's would have run into a stranger.
    Shielded,
    /// Within `goal_threshold` of the final goal: stopped.
    GoalReached,
    /// No goal (or an empty path): stopped.
    NoGoal,
    /// No scan for longer than the timeout: stopped.
    NoScan,
    /// No odometry for longer than the timeout: stopped.
    NoOdom,
    /// A pose cannot be had in the goal's frame (a transform missing or stale): stopped
    /// ([`Pilot::tf_problem`] says which).
    NoTransform,
}

/// One command to publish on `cmd_vel`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Linear velocity, m/s (within the model's limits).
    pub v: f32,
    /// Angular velocity, rad/s (within the model's limits).
    pub omega: f32,
    /// Why.
    pub why: Why,
    /// Edges the policy saw (neighbours heard from recently).
    pub edges: usize,
}

/// A message the pilot cannot use; the node drops it with a warning.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MessageError {
    /// A value that must be finite is not.
    #[error("{topic}: {field} is not finite ({value})")]
    NotFinite {
        /// The topic.
        topic: &'static str,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A scan whose geometry cannot be mapped to sectors.
    #[error("scan: {0}")]
    Scan(#[from] ScanError),
    /// A transform that is not finite.
    #[error("{0}")]
    Tf(#[from] TfError),
}

/// A pose and twist from odometry, with its stamp and arrival.
#[derive(Clone, Copy, Debug)]
struct Odom {
    x: f32,
    y: f32,
    yaw: f32,
    v: f32,
    omega: f32,
    stamp: f64,
    received: f64,
    /// Its frame: an index into [`Pilot`]'s frame names.
    frame: usize,
}

impl Odom {
    /// The same pose and twist in the frame `t` takes its frame to.
    fn moved(&self, t: &Planar) -> Odom {
        let [x, y] = t.apply([f64::from(self.x), f64::from(self.y)]);
        Odom { x: x as f32, y: y as f32, yaw: (f64::from(self.yaw) + t.yaw) as f32, ..*self }
    }
}

fn read_odom(o: &Odometry, topic: &'static str, received: f64, frame: usize) -> Result<Odom, MessageError> {
    let p = &o.pose.pose;
    let t = &o.twist.twist;
    let check = |field: &'static str, value: f64| if value.is_finite() { Ok(value) } else { Err(MessageError::NotFinite { topic, field, value }) };
    let yaw = check("pose.orientation", p.orientation.yaw())?;
    Ok(Odom {
        x: check("pose.position.x", p.position.x)? as f32,
        y: check("pose.position.y", p.position.y)? as f32,
        yaw: yaw as f32,
        v: check("twist.linear.x", t.linear.x)? as f32,
        omega: check("twist.angular.z", t.angular.z)? as f32,
        stamp: o.header.stamp.as_secs(),
        received,
        frame,
    })
}

fn read_point(p: &super::msgs::Pose, topic: &'static str) -> Result<[f32; 2], MessageError> {
    for (field, value) in [("pose.position.x", p.position.x), ("pose.position.y", p.position.y)] {
        if !value.is_finite() {
            return Err(MessageError::NotFinite { topic, field, value });
        }
    }
    Ok([p.position.x as f32, p.position.y as f32])
}

/// Where the robot is sent.
#[derive(Clone, Debug)]
enum Goal {
    Point([f32; 2]),
    Path(PathFollower),
}

#[derive(Clone, Copy, Debug)]
struct PendingScan {
    sectors: [f32; LIDAR_SECTORS],
    stamp: f64,
    received: f64,
}

/// The drive node's state between messages.
pub struct Pilot {
    cfg: PilotConfig,
    policy: Policy,
    own: Option<Odom>,
    neighbours: Vec<Option<Odom>>,
    scan: Option<PendingScan>,
    last_scan: Option<f64>,
    goal: Option<Goal>,
    /// The goal's (or path's) frame.
    goal_frame: String,
    /// Every frame an odometry message has named (an `Odom` holds its index).
    frames: Vec<String>,
    tf: TfBuffer,
    /// Why the last command was [`Why::NoTransform`].
    tf_problem: Option<String>,
    /// From the robot to the goal, along the path, at the last command, metres.
    to_goal: Option<f32>,
    /// The last command sent and the scan stamp it answered.
    last: Option<(Command, f64)>,
    /// When a stop for a stale input was last sent (arrival-time clock).
    last_stop: Option<f64>,
    edges: Vec<Edge>,
    /// Behind the shield: it, the strangers' latest odometry, the newest scan's beams.
    shield: Option<Shield>,
    strangers: Vec<Option<Odom>>,
    /// Behind the shield: the people of the newest `People` message.
    people: Vec<Option<Odom>>,
    beams: Vec<(f32, f32)>,
}

impl Pilot {
    /// A pilot driving with `policy`, taking edges from `neighbours` robots (their indices
    /// are those of [`Pilot::neighbour_odom`]).
    pub fn new(cfg: PilotConfig, policy: Policy, neighbours: usize) -> Self {
        let tf = TfBuffer::new(cfg.tf_timeout_s);
        Self {
            cfg,
            policy,
            own: None,
            neighbours: vec![None; neighbours],
            scan: None,
            last_scan: None,
            goal: None,
            goal_frame: String::new(),
            frames: Vec::new(),
            tf,
            tf_problem: None,
            to_goal: None,
            last: None,
            last_stop: None,
            edges: Vec::new(),
            shield: None,
            strangers: Vec::new(),
            people: Vec::new(),
            beams: Vec::new(),
        }
    }

    /// The same pilot behind the stranger `shield`, told of `strangers` strangers (their
    /// indices are those of [`Pilot::stranger_odom`]).
    pub fn with_shield(mut self, shield: Shield, strangers: usize) -> Self {
        self.shield = Some(shield);
        self.strangers = vec![None; strangers];
        self
    }

    /// How often its shield stepped in (zero without one).
    pub fn shield_counts(&self) -> yana_actor::shield::ShieldCounts {
        self.shield.as_ref().map(Shield::counts).unwrap_or_default()
    }

    /// Its parameters.
    pub fn config(&self) -> &PilotConfig {
        &self.cfg
    }

    fn frame_index(&mut self, name: &str) -> usize {
        let name = name.trim_start_matches('/');
        match self.frames.iter().position(|f| f == name) {
            Some(i) => i,
            None => {
                self.frames.push(name.to_string());
                self.frames.len() - 1
            }
        }
    }

    /// The robot's own odometry, arrived at `now` (seconds, any monotonic clock).
    pub fn odom(&mut self, o: &Odometry, now: f64) -> Result<(), MessageError> {
        let frame = self.frame_index(&o.header.frame_id);
        self.own = Some(read_odom(o, "odom", now, frame)?);
        Ok(())
    }

    /// Transforms from `/tf` (`is_static`: `/tf_static`), arrived at `now`; one that is not
    /// finite is dropped (the error), the others kept.
    pub fn tf(&mut self, m: &TFMessage, is_static: bool, now: f64) -> Result<(), MessageError> {
        Ok(self.tf.insert(m, is_static, now)?)
    }

    /// Why the last command stopped the robot for a transform, if it did.
    pub fn tf_problem(&self) -> Option<&str> {
        self.tf_problem.as_deref()
    }

    /// From the robot to the final goal at the last command (along the path: to the
    /// waypoint steered for, then the path beyond it), metres.
    pub fn distance_to_goal(&self) -> Option<f32> {
        self.to_goal
    }

    /// No goal any more (a canceled or finished `follow_path` goal): a moving robot gets one
    /// stop, then nothing.
    pub fn clear_goal(&mut self) {
        self.goal = None;
        self.to_goal = None;
    }

    /// Neighbour `i`'s odometry, arrived at `now`.
    pub fn neighbour_odom(&mut self, i: usize, o: &Odometry, now: f64) -> Result<(), MessageError> {
        let frame = self.frame_index(&o.header.frame_id);
        let n = read_odom(o, "neighbour odom", now, frame)?;
        if let Some(slot) = self.neighbours.get_mut(i) {
            *slot = Some(n);
        }
        Ok(())
    }

    /// Stranger `i`'s odometry, arrived at `now`.
    pub fn stranger_odom(&mut self, i: usize, o: &Odometry, now: f64) -> Result<(), MessageError> {
        let frame = self.frame_index(&o.header.frame_id);
        let n = read_odom(o, "stranger odom", now, frame)?;
        if let Some(slot) = self.strangers.get_mut(i) {
            *slot = Some(n);
        }
        Ok(())
    }

    /// A people tracker's newest `People`, arrived at `now`: each person is a stranger for the
    /// shield (its velocity as a heading and a speed), in place of the previous message's.
    /// One whose position or velocity is not finite makes the message an error (dropped).
    pub fn people(&mut self, m: &People, now: f64) -> Result<(), MessageError> {
        let frame = self.frame_index(&m.header.frame_id);
        let stamp = m.header.stamp.as_secs();
        let mut out = Vec::with_capacity(m.people.len());
        for p in &m.people {
            for (field, value) in [("position.x", p.position.x), ("position.y", p.position.y), ("velocity.x", p.velocity.x), ("velocity.y", p.velocity.y)] {
                if !value.is_finite() {
                    return Err(MessageError::NotFinite { topic: "people", field, value });
                }
            }
            let (vx, vy) = (p.velocity.x, p.velocity.y);
            out.push(Some(Odom { x: p.position.x as f32, y: p.position.y as f32, yaw: vy.atan2(vx) as f32, v: vx.hypot(vy) as f32, omega: 0.0, stamp, received: now, frame }));
        }
        self.people = out;
        Ok(())
    }

    /// A new goal (replaces any goal or path).
    pub fn goal(&mut self, g: &PoseStamped) -> Result<(), MessageError> {
        self.goal = Some(Goal::Point(read_point(&g.pose, "goal")?));
        self.goal_frame = g.header.frame_id.trim_start_matches('/').to_string();
        Ok(())
    }

    /// A new global path (replaces any goal or path); an empty path clears the goal.
    pub fn path(&mut self, p: &Path) -> Result<(), MessageError> {
        let waypoints = p.poses.iter().map(|w| read_point(&w.pose, "path")).collect::<Result<Vec<_>, _>>()?;
        self.goal = PathFollower::new(waypoints, self.cfg.lookahead_m).map(Goal::Path);
        self.goal_frame = p.header.frame_id.trim_start_matches('/').to_string();
        Ok(())
    }

    /// A scan, arrived at `now`: acted on by the next [`Pilot::poll`].
    pub fn scan(&mut self, s: &LaserScan, now: f64) -> Result<(), MessageError> {
        let scan = Scan { angle_min: s.angle_min, angle_increment: s.angle_increment, range_min: s.range_min, range_max: s.range_max, ranges: &s.ranges };
        let sectors = sectors(&scan, self.cfg.sim.lidar_range)?;
        if self.shield.is_some() {
            self.beams = beams(&scan, self.cfg.sim.lidar_range);
        }
        self.scan = Some(PendingScan { sectors, stamp: s.header.stamp.as_secs(), received: now });
        self.last_scan = Some(now);
        Ok(())
    }

    /// The command to send now, if any.
    pub fn poll(&mut self, now: f64) -> Option<Command> {
        if let Some(c) = self.stale(now) {
            return c;
        }
        let scan = self.scan?;
        if let Some((c, stamp)) = self.last
            && scan.stamp == stamp
        {
            self.scan = None;
            return Some(c);
        }
        let own = match self.own {
            Some(o) if o.stamp >= scan.stamp - 1e-9 => o,
            _ if now - scan.received < self.cfg.sync_wait_s => return None,
            Some(o) => o,
            None => return None,
        };
        self.scan = None;
        if let Some((_, stamp)) = self.last
            && scan.stamp - stamp < 0.9 * f64::from(self.cfg.sim.dt)
            && scan.stamp > stamp
        {
            return None;
        }
        let command = self.decide(&scan, &own, now);
        match command {
            Some(c) => self.last = Some((c, scan.stamp)),
            None => {
                // No goal: nothing to send, but a robot that was moving gets one stop.
                let moving = self.last.is_some_and(|(c, _)| c.v != 0.0 || c.omega != 0.0);
                if moving {
                    let stop = Command { v: 0.0, omega: 0.0, why: Why::NoGoal, edges: 0 };
                    self.last = Some((stop, scan.stamp));
                    return Some(stop);
                }
            }
        }
        command
    }

    /// A stop for an input that stopped arriving: `Some(Some(stop))` to send, `Some(None)` to
    /// send nothing this time, `None` when both inputs are fresh (or it has never driven).
    fn stale(&mut self, now: f64) -> Option<Option<Command>> {
        self.last?;
        let old = |t: Option<f64>| t.is_none_or(|t| now - t > self.cfg.timeout_s);
        let why = if old(self.last_scan) {
            Why::NoScan
        } else if old(self.own.map(|o| o.received)) {
            Why::NoOdom
        } else {
            self.last_stop = None;
            return None;
        };
        if self.last_stop.is_some_and(|t| now - t < f64::from(self.cfg.sim.dt)) {
            return Some(None);
        }
        self.last_stop = Some(now);
        let stop = Command { v: 0.0, omega: 0.0, why, edges: 0 };
        if let Some((_, stamp)) = self.last {
            self.last = Some((stop, stamp));
        }
        Some(Some(stop))
    }

    /// The policy's command for `scan` with the robot at `own`; `None` without a goal.
    fn decide(&mut self, scan: &PendingScan, own: &Odom, now: f64) -> Option<Command> {
        self.goal.as_ref()?;
        // Every pose in the goal's frame; one that cannot be had there stops the robot.
        let placed = self.in_goal_frame(own, now);
        let (own, neighbours, strangers) = match placed {
            Ok(all) => {
                self.tf_problem = None;
                all
            }
            Err(e) => {
                self.tf_problem = Some(e.to_string());
                return Some(Command { v: 0.0, omega: 0.0, why: Why::NoTransform, edges: 0 });
            }
        };
        let own = &own;
        let p = [own.x, own.y];
        let (target, goal, to_go) = match self.goal.as_mut()? {
            Goal::Point(g) => (*g, *g, ((g[0] - p[0]).powi(2) + (g[1] - p[1]).powi(2)).sqrt()),
            Goal::Path(f) => {
                let (target, to_go) = f.target_and_distance(p);
                (target, f.goal(), to_go)
            }
        };
        self.to_goal = Some(to_go);
        if ((goal[0] - p[0]).powi(2) + (goal[1] - p[1]).powi(2)).sqrt() < self.cfg.sim.goal_threshold {
            return Some(Command { v: 0.0, omega: 0.0, why: Why::GoalReached, edges: 0 });
        }
        let me = self.record(&scan.sectors, own, target);
        self.edges.clear();
        // Those not heard from within neighbour_timeout_s are None already (in_goal_frame).
        for n in neighbours.iter().flatten() {
            let other = AgentRecord { x: n.x, y: n.y, heading: n.yaw, v_prev: n.v, omega_prev: n.omega, ..AgentRecord::default() };
            // Its neighbours are the team's robots, publishing their odometry.
            self.edges.push(edge_features(&me, &other, EdgeKind::Robot));
        }
        let mut action = self.policy.act_one(&node_features(&me), &self.edges);
        let mut why = Why::Driving;
        if let Some(shield) = self.shield.as_mut() {
            let discs = |list: &[Option<Odom>], radius: f32| -> Vec<Disc> {
                list.iter()
                    .flatten()
                    .map(|s| Disc { position: [s.x, s.y], velocity: [s.v * s.yaw.cos(), s.v * s.yaw.sin()], radius })
                    .collect()
            };
            let strangers = discs(&strangers, self.cfg.stranger_radius_m);
            let robots = discs(&neighbours, self.cfg.sim.robot_radius);
            if !strangers.is_empty() || !robots.is_empty() {
                let walls = ScanWalls::from_beams(p, own.yaw, &self.beams, self.cfg.sim.lidar_range, shield.disc_across());
                if let Some(a) = shield.filter_one(p, own.yaw, me.v_prev, Near { strangers: &strangers, robots: &robots, walls: &walls }, action) {
                    (action, why) = (a, Why::Shielded);
                }
            }
        }
        let (v, omega) = command_from_action(action, &self.cfg.sim);
        Some(Command { v, omega, why, edges: self.edges.len() })
    }

    /// The robot, its neighbours and the strangers in the goal's frame at `now`.
    #[allow(clippy::type_complexity)]
    fn in_goal_frame(&self, own: &Odom, now: f64) -> Result<(Odom, Vec<Option<Odom>>, Vec<Option<Odom>>), TfError> {
        let place = |o: &Odom| -> Result<Odom, TfError> {
            let t = self.tf.lookup(&self.goal_frame, &self.frames[o.frame], now)?;
            Ok(if t == Planar::IDENTITY { *o } else { o.moved(&t) })
        };
        // Only those the command uses: neighbours and strangers heard from recently.
        let recent = |list: &[Option<Odom>]| -> Result<Vec<Option<Odom>>, TfError> {
            list.iter().map(|n| n.filter(|n| now - n.received <= self.cfg.neighbour_timeout_s).map(|n| place(&n)).transpose()).collect()
        };
        let mut strangers = recent(&self.strangers)?;
        strangers.extend(recent(&self.people)?);
        Ok((place(own)?, recent(&self.neighbours)?, strangers))
    }

    /// The robot's record as the simulator would hold it: sectors, the goal's distance and
    /// bearing from the pose, the last command sent, the pose.
    fn record(&self, sectors: &[f32; LIDAR_SECTORS], own: &Odom, target: [f32; 2]) -> AgentRecord {
        let (v_prev, omega_prev) = self.last.map_or((0.0, 0.0), |(c, _)| (c.v, c.omega));
        let mut me = AgentRecord { lidar: *sectors, v_prev, omega_prev, x: own.x, y: own.y, heading: own.yaw, ..AgentRecord::default() };
        retarget(&mut me, target);
        me
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Header, Time};
    use yana_shared::features::{ego_sample, relative_bearing};
    use yana_shared::model::NetConfig;

    fn odom(x: f64, y: f64, yaw: f64, v: f64, w: f64, t: f64) -> Odometry {
        Odometry::planar(Time::from_secs(t), "odom", "", x, y, yaw, v, w)
    }

    /// One beam per sector at its centre: the sectors are the ranges.
    fn scan(ranges: [f32; LIDAR_SECTORS], t: f64) -> LaserScan {
        LaserScan::of_sectors(Header { stamp: Time::from_secs(t), frame_id: "base_scan".into() }, &ranges, 0.05, 10.0, 0.0)
    }

    fn goal(x: f64, y: f64) -> PoseStamped {
        PoseStamped::at(Header::default(), x, y)
    }

    /// The recommended model's weights (committed).
    fn weights() -> Vec<u8> {
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../results/models/yana/actor.bpk")).expect("results/models/yana/actor.bpk")
    }

    fn policy() -> Policy {
        let mut p = Policy::new(NetConfig::new(true));
        p.load(1, &weights()).expect("the recommended model loads");
        p
    }

    #[test]
    fn it_acts_as_the_simulator_would_on_the_same_robot_and_neighbours() {
        let sim = SimConfig::default();
        let mut reference = policy();
        let mut p = Pilot::new(PilotConfig::new(sim.clone()), policy(), 2);
        let lidar: [f32; LIDAR_SECTORS] = std::array::from_fn(|i| 0.5 + 0.2 * i as f32);
        p.goal(&goal(3.0, 1.0)).expect("goal");
        p.neighbour_odom(0, &odom(1.0, 0.5, 2.0, 0.3, -0.2, 0.0), 0.0).expect("n0");
        p.neighbour_odom(1, &odom(-1.0, 2.0, -1.0, 0.1, 0.4, 0.0), 0.0).expect("n1");
        p.odom(&odom(0.2, -0.3, 0.7, 0.0, 0.0, 0.0), 0.0).expect("odom");
        p.scan(&scan(lidar, 0.0), 0.0).expect("scan");
        let c = p.poll(0.001).expect("a command");
        assert_eq!((c.why, c.edges), (Why::Driving, 2));
        // The same scene as the simulator's records: ego first, its edges from the others.
        let (dx, dy) = (3.0f32 - 0.2, 1.0f32 + 0.3);
        let (s, co) = 0.7f32.sin_cos();
        let (ct, st) = relative_bearing(co, s, dx, dy);
        let ego = AgentRecord { lidar, goal_dist: (dx * dx + dy * dy).sqrt(), cos_theta: ct, sin_theta: st, x: 0.2, y: -0.3, heading: 0.7, ..Default::default() };
        let n0 = AgentRecord { x: 1.0, y: 0.5, heading: 2.0, v_prev: 0.3, omega_prev: -0.2, ..Default::default() };
        let n1 = AgentRecord { x: -1.0, y: 2.0, heading: -1.0, v_prev: 0.1, omega_prev: 0.4, ..Default::default() };
        let mut edges = Vec::new();
        let node = ego_sample(&[ego, n0, n1], &[], 0, &mut edges);
        let (v, w) = command_from_action(reference.act_one(&node, &edges), &sim);
        assert!((c.v - v).abs() < 1e-5 && (c.omega - w).abs() < 1e-5, "{c:?} vs ({v}, {w})");
        // The next scan's node features carry this command as the previous one.
        p.odom(&odom(0.2, -0.3, 0.7, 0.0, 0.0, 0.1), 0.1).expect("odom");
        p.scan(&scan(lidar, 0.1), 0.1).expect("scan");
        let ego2 = AgentRecord { v_prev: c.v, omega_prev: c.omega, ..ego };
        let node2 = ego_sample(&[ego2, n0, n1], &[], 0, &mut edges);
        let (v2, w2) = command_from_action(reference.act_one(&node2, &edges), &sim);
        let c2 = p.poll(0.101).expect("a command");
        assert!((c2.v - v2).abs() < 1e-5 && (c2.omega - w2).abs() < 1e-5);
    }

    #[test]
    fn behind_the_shield_a_stranger_in_the_way_changes_the_command_and_one_out_of_date_does_not() {
        let sim = SimConfig::default();
        let reward = yana_shared::config::RewardConfig::default();
        let drive = |shielded: bool, stranger_heard: f64| {
            let mut p = Pilot::new(PilotConfig::new(sim.clone()), policy(), 0);
            if shielded {
                p = p.with_shield(Shield::new(&sim, &reward), 1);
            }
            p.goal(&goal(3.0, 0.0)).expect("goal");
            // A person coming head-on at 0.5 m/s, 1.2 m ahead, as its tracker says.
            p.stranger_odom(0, &odom(1.2, 0.0, std::f64::consts::PI, 0.5, 0.0, stranger_heard), stranger_heard).expect("stranger");
            p.odom(&odom(0.0, 0.0, 0.0, 0.5, 0.0, 5.0), 5.0).expect("odom");
            p.scan(&scan([5.0; LIDAR_SECTORS], 5.0), 5.0).expect("scan");
            let c = p.poll(5.001).expect("a command");
            (c, p.shield_counts())
        };
        let (alone, none) = drive(false, 5.0);
        assert_eq!((alone.why, none.steps), (Why::Driving, 0));
        let (shielded, counts) = drive(true, 5.0);
        assert_eq!((shielded.why, counts.steps, counts.changed), (Why::Shielded, 1, 1), "{shielded:?}");
        assert!(shielded.v < alone.v || (shielded.omega - alone.omega).abs() > 1e-3, "{shielded:?} against {alone:?}");
        assert_eq!(shielded.edges, 0, "a stranger is not an edge");
        // Heard from 2 s ago (more than neighbour_timeout_s): not there any more.
        let (stale, counts) = drive(true, 3.0);
        assert_eq!((stale, counts.steps), (alone, 0));
        // Stepping in for the robots too: a neighbour coming head-on, no stranger told of.
        let mut p = Pilot::new(PilotConfig::new(sim.clone()), policy(), 1).with_shield(Shield::new(&sim, &reward).with_robots(true), 0);
        p.goal(&goal(3.0, 0.0)).expect("goal");
        p.neighbour_odom(0, &odom(1.2, 0.0, std::f64::consts::PI, 0.5, 0.0, 5.0), 5.0).expect("neighbour");
        p.odom(&odom(0.0, 0.0, 0.0, 0.5, 0.0, 5.0), 5.0).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 5.0), 5.0).expect("scan");
        let c = p.poll(5.001).expect("a command");
        assert_eq!((c.why, c.edges, p.shield_counts().changed), (Why::Shielded, 1, 1), "{c:?}");
    }

    #[test]
    fn a_person_from_a_people_tracker_is_a_stranger_in_the_goal_frame_through_tf() {
        use crate::ros2::msgs::{People, Person, Point, Quaternion, TFMessage, Transform, TransformStamped, Vector3};
        let sim = SimConfig::default();
        let reward = yana_shared::config::RewardConfig::default();
        let drive = |people: Option<People>| {
            let mut p = Pilot::new(PilotConfig::new(sim.clone()), policy(), 0).with_shield(Shield::new(&sim, &reward), 0);
            // The goal in map; map→odom a quarter turn about the origin; the robot at odom's
            // origin facing odom's −y, which is map's +x, toward the goal.
            let tf = TransformStamped { header: Header { frame_id: "map".into(), ..Default::default() }, child_frame_id: "odom".into(), transform: Transform { translation: Vector3::default(), rotation: Quaternion::from_yaw(std::f64::consts::FRAC_PI_2) } };
            p.tf(&TFMessage { transforms: vec![tf] }, false, 5.0).expect("tf");
            p.goal(&PoseStamped::at(Header { frame_id: "map".into(), ..Default::default() }, 3.0, 0.0)).expect("goal");
            if let Some(m) = &people {
                p.people(m, 5.0).expect("people");
            }
            let mut o = odom(0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.5, 0.0, 5.0);
            o.header.frame_id = "odom".into();
            p.odom(&o, 5.0).expect("odom");
            p.scan(&scan([5.0; LIDAR_SECTORS], 5.0), 5.0).expect("scan");
            let c = p.poll(5.001).expect("a command");
            (c, p.shield_counts())
        };
        let (alone, none) = drive(None);
        assert_eq!((alone.why, none.steps), (Why::Driving, 0), "{alone:?}");
        // A person 1.2 m ahead in map, coming head-on at 0.5 m/s, as a tracker says in map.
        let person = Person { name: "p1".into(), position: Point { x: 1.2, y: 0.0, z: 0.0 }, velocity: Point { x: -0.5, y: 0.0, z: 0.0 }, reliability: 0.9, ..Default::default() };
        let m = People { header: Header { frame_id: "map".into(), ..Default::default() }, people: vec![person.clone()] };
        let (shielded, counts) = drive(Some(m));
        assert_eq!((shielded.why, counts.changed), (Why::Shielded, 1), "{shielded:?}");
        // The same person said in odom (map's (1.2, 0) is odom's (0, −1.2)): the same command.
        let in_odom = Person { position: Point { x: 0.0, y: -1.2, z: 0.0 }, velocity: Point { x: 0.0, y: 0.5, z: 0.0 }, ..person };
        let (again, _) = drive(Some(People { header: Header { frame_id: "odom".into(), ..Default::default() }, people: vec![in_odom.clone()] }));
        assert!((again.v - shielded.v).abs() < 1e-4 && (again.omega - shielded.omega).abs() < 1e-4, "{again:?} vs {shielded:?}");
        // Not finite: dropped as an error.
        let mut p = Pilot::new(PilotConfig::new(sim.clone()), policy(), 0);
        let bad = Person { velocity: Point { x: f64::NAN, y: 0.0, z: 0.0 }, ..in_odom };
        assert!(matches!(p.people(&People { people: vec![bad], ..Default::default() }, 1.0), Err(MessageError::NotFinite { topic: "people", .. })));
    }

    #[test]
    fn it_waits_for_its_odometry_and_thins_a_fast_lidar_and_repeats_a_resent_scan() {
        let mut p = Pilot::new(PilotConfig::new(SimConfig::default()), policy(), 0);
        p.goal(&goal(3.0, 0.0)).expect("goal");
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 0.1), 0.1).expect("scan");
        assert_eq!(p.poll(0.11), None, "the odometry of 0.1 s has not come yet");
        let c = p.poll(0.16).expect("after sync_wait it acts on the newest odometry");
        assert_eq!(c.why, Why::Driving);
        p.scan(&scan([5.0; LIDAR_SECTORS], 0.1), 0.17).expect("the same scan again");
        assert_eq!(p.poll(0.17), Some(c), "a resent scan gets the same answer");
        // A 40 Hz lidar: scans 25 ms apart are thinned to the 0.1 s control period.
        let mut sent = 0;
        for k in 1..=8 {
            let t = 0.1 + 0.025 * k as f64;
            p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, t), t).expect("odom");
            p.scan(&scan([5.0; LIDAR_SECTORS], t), t).expect("scan");
            sent += usize::from(p.poll(t).is_some());
        }
        assert_eq!(sent, 2, "0.2 s of 40 Hz scans: two commands");
    }

    #[test]
    fn it_stops_at_the_goal_when_inputs_go_stale_and_without_a_goal_and_drops_bad_messages() {
        let mut p = Pilot::new(PilotConfig::new(SimConfig::default()), policy(), 1);
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 0.0), 0.0).expect("scan");
        assert_eq!(p.poll(0.0), None, "no goal, never moved: nothing to send");
        assert_eq!(p.poll(2.0), None, "and no watchdog before it has driven");
        p.goal(&goal(2.0, 0.0)).expect("goal");
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 0.1), 2.0).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 0.1), 2.0).expect("scan");
        assert_eq!(p.poll(2.0).expect("drives").why, Why::Driving);
        // The scans stop: a zero command once the timeout has passed, then once a period.
        assert_eq!(p.poll(2.4), None);
        let stop = p.poll(2.6).expect("stale scan");
        assert_eq!((stop.v, stop.omega, stop.why), (0.0, 0.0, Why::NoScan));
        assert_eq!(p.poll(2.65), None);
        assert_eq!(p.poll(2.71).map(|c| c.why), Some(Why::NoScan));
        // Back, and at the goal: stopped there.
        p.odom(&odom(1.85, 0.0, 0.0, 0.0, 0.0, 3.0), 3.0).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 3.0), 3.0).expect("scan");
        let at_goal = p.poll(3.0).expect("a command");
        assert_eq!((at_goal.v, at_goal.omega, at_goal.why), (0.0, 0.0, Why::GoalReached));
        // Malformed messages are errors (the node drops them) and change nothing.
        let mut bad = odom(f64::NAN, 0.0, 0.0, 0.0, 0.0, 3.1);
        assert!(matches!(p.odom(&bad, 3.1), Err(MessageError::NotFinite { field: "pose.position.x", .. })));
        bad = odom(0.0, 0.0, 0.0, f64::INFINITY, 0.0, 3.1);
        assert!(p.neighbour_odom(0, &bad, 3.1).is_err());
        let mut s = scan([5.0; LIDAR_SECTORS], 3.1);
        s.angle_increment = 0.0;
        assert!(matches!(p.scan(&s, 3.1), Err(MessageError::Scan(_))));
        assert!(p.goal(&goal(f64::NAN, 0.0)).is_err());
        // An empty path clears the goal: a moving robot gets one stop, then nothing.
        p.goal(&goal(5.0, 0.0)).expect("goal");
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 3.2), 3.2).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 3.2), 3.2).expect("scan");
        assert_eq!(p.poll(3.2).map(|c| c.why), Some(Why::Driving));
        p.path(&Path::default()).expect("empty path");
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 3.3), 3.3).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 3.3), 3.3).expect("scan");
        assert_eq!(p.poll(3.3).map(|c| c.why), Some(Why::NoGoal));
        p.odom(&odom(0.0, 0.0, 0.0, 0.0, 0.0, 3.4), 3.4).expect("odom");
        p.scan(&scan([5.0; LIDAR_SECTORS], 3.4), 3.4).expect("scan");
        assert_eq!(p.poll(3.4), None);
    }
}
