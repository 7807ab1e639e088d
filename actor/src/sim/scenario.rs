//! Evaluation scenarios: a fixed room, optional obstacles and a list of robots with their
//! starts, headings and goals, read from TOML.
//!
//! ```toml
//! name = "head-on"
//! room_size = 10.0               # optional, metres; walls at ±room_size/2
//!
//! [[obstacles]]                  # optional, any number
//! kind = "box"                   # or "cylinder" with center and radius
//! center = [0.0, 3.0]
//! half_extents = [0.5, 0.25]
//! angle_deg = 30.0
//!
//! [[robots]]                     # 1..=12; a k-robot experiment uses the first k
//! start = [-2.0, 0.0]
//! heading_deg = 0.0              # optional: 0 = +x, counter-clockwise; absent = facing the goal
//! goal = [2.0, 0.0]
//!
//! [[machinery]]                  # optional; machinery and walkers 16 at most together
//! route = [[-4.0, 1.0], [4.0, 1.0]]  # waypoints, at least 2; starts at the first
//! mode = "back_and_forth"        # or "loop"
//! speed = 0.5                    # m/s
//! omega_max = 1.0                # optional, rad/s
//! wait_s = 1.0                   # optional: stands this long at each waypoint
//! footprint = { kind = "box", length = 0.8, width = 0.5 }   # or { kind = "disc", radius = 0.4 }
//!
//! [[walkers]]                    # optional
//! start = [0.0, -4.0]
//! goals = [[0.0, 4.0], [0.0, -4.0]]  # walked in order, then again from the first
//! speed = 1.0                    # m/s
//! sees_robots = false            # optional (default true): false ignores the robots
//! radius = 0.25                  # optional, metres
//! ```

use super::layout::{Layout, Spawn};
use super::machinery::MachinerySpec;
use super::robot::Pose;
use super::walkers::WalkerSpec;
use super::world::{Obstacle, ObstacleSpec, World};
use nalgebra::Point2;
use serde::Deserialize;
use std::path::Path;
use yana_shared::{MAX_AGENTS, MAX_STRANGERS};
use yana_shared::config::{RewardConfig, SimConfig};

/// One robot of a scenario file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotEntry {
    /// Start position (x, y) in metres.
    pub start: [f32; 2],
    /// Heading at the start in degrees (0 = +x, counter-clockwise); facing the goal if absent.
    pub heading_deg: Option<f32>,
    /// Goal position (x, y) in metres.
    pub goal: [f32; 2],
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A short name for tables and figures.
    pub name: String,
    /// Side of the square room, metres (default 10).
    #[serde(default = "default_room")]
    pub room_size: f32,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// The robots, in order.
    pub robots: Vec<RobotEntry>,
    /// Machinery on its routes (every experiment of the scenario has all of it).
    #[serde(default)]
    pub machinery: Vec<MachinerySpec>,
    /// Walkers (every experiment of the scenario has all of them).
    #[serde(default)]
    pub walkers: Vec<WalkerSpec>,
}

fn default_room() -> f32 {
    10.0
}

/// Why a scenario file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed TOML, an unknown key or a wrong type.
    #[error("scenario {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value that parses but cannot be simulated.
    #[error("scenario {path}: {entry}.{field}: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The entry, e.g. `robots[2]`.
        entry: String,
        /// The field, e.g. `start`.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
}

impl Scenario {
    /// A scenario that is exactly `layout` (a drawn random episode, say): its robots' starts,
    /// headings and goals, obstacles, machinery and walkers.
    pub fn of_layout(name: &str, layout: &Layout) -> Self {
        Self {
            name: name.into(),
            room_size: layout.room_size,
            obstacles: layout.obstacles.clone(),
            robots: layout
                .robots
                .iter()
                .map(|s| RobotEntry { start: [s.start.x, s.start.y], heading_deg: Some(s.start.heading.to_degrees()), goal: [s.goal.x, s.goal.y] })
                .collect(),
            machinery: layout.machinery.clone(),
            walkers: layout.walkers.clone(),
        }
    }

    /// Reads and checks a scenario file against the simulator's robot radius and the
    /// collision threshold (no robot may start in collision).
    pub fn load(path: &Path, sim: &SimConfig, reward: &RewardConfig) -> Result<Self, ScenarioError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read { path: shown.clone(), source })?;
        Self::parse(&text, &shown, sim, reward)
    }

    /// Parses and checks scenario text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str, sim: &SimConfig, reward: &RewardConfig) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse { path: origin.into(), message: e.to_string() })?;
        s.check(origin, sim, reward)?;
        Ok(s)
    }

    fn check(&self, origin: &str, sim: &SimConfig, reward: &RewardConfig) -> Result<(), ScenarioError> {
        let bad = |entry: String, field: &'static str, problem: String| Err(ScenarioError::Invalid { path: origin.into(), entry, field, problem });
        if !(self.room_size.is_finite() && self.room_size > 0.0) {
            return bad("scenario".into(), "room_size", format!("must be a positive number, got {}", self.room_size));
        }
        if self.robots.is_empty() || self.robots.len() > MAX_AGENTS {
            return bad("scenario".into(), "robots", format!("needs 1..={MAX_AGENTS} robots, got {}", self.robots.len()));
        }
        let mut world = World::new(self.room_size);
        for (i, o) in self.obstacles.iter().enumerate() {
            let ok = match o {
                ObstacleSpec::Box { center, half_extents, angle_deg } => {
                    center.iter().chain(half_extents).all(|v| v.is_finite()) && angle_deg.is_finite() && half_extents.iter().all(|&h| h > 0.0)
                }
                ObstacleSpec::Cylinder { center, radius } => center.iter().all(|v| v.is_finite()) && radius.is_finite() && *radius > 0.0,
            };
            if !ok {
                return bad(format!("obstacles[{i}]"), "half_extents", "sizes must be positive and every value finite".into());
            }
            world.obstacles.push(Obstacle::new(*o));
        }
        let r = sim.robot_radius;
        for (i, robot) in self.robots.iter().enumerate() {
            let entry = format!("robots[{i}]");
            let start = Point2::new(robot.start[0], robot.start[1]);
            let goal = Point2::new(robot.goal[0], robot.goal[1]);
            if !robot.start.iter().chain(&robot.goal).all(|v| v.is_finite()) || robot.heading_deg.is_some_and(|h| !h.is_finite()) {
                return bad(entry, "start", "every value must be finite".into());
            }
            if world.wall_distance(&start) < r {
                return bad(entry, "start", format!("({}, {}) is outside the room or within a robot radius of a wall", start.x, start.y));
            }
            if world.wall_distance(&goal) <= 0.0 {
                return bad(entry, "goal", format!("({}, {}) is outside the room (walls at ±{})", goal.x, goal.y, world.half));
            }
            if let Some(k) = world.obstacles.iter().position(|o| o.distance(&start) < reward.eta_c) {
                return bad(entry, "start", format!("({}, {}) is inside or within eta_c ({} m) of obstacles[{k}]", start.x, start.y, reward.eta_c));
            }
            if let Some(k) = world.obstacles.iter().position(|o| o.distance(&goal) <= 0.0) {
                return bad(entry, "goal", format!("({}, {}) is inside obstacles[{k}]", goal.x, goal.y));
            }
            for (j, other) in self.robots[..i].iter().enumerate() {
                let d = (Point2::new(other.start[0], other.start[1]) - start).norm();
                if d < r + reward.eta_c {
                    return bad(entry, "start", format!("overlaps robots[{j}] ({d:.2} m apart; at least {:.2} m needed)", r + reward.eta_c));
                }
            }
        }
        self.check_strangers(origin, sim, reward, &world)
    }

    fn check_strangers(&self, origin: &str, sim: &SimConfig, reward: &RewardConfig, world: &World) -> Result<(), ScenarioError> {
        let bad = |entry: String, field: &'static str, problem: String| Err(ScenarioError::Invalid { path: origin.into(), entry, field, problem });
        if self.machinery.len() + self.walkers.len() > MAX_STRANGERS {
            return bad("scenario".into(), "walkers", format!("machinery and walkers together must be at most {MAX_STRANGERS}, got {} + {}", self.machinery.len(), self.walkers.len()));
        }
        let inside = |p: &[f32; 2], margin: f32| p.iter().all(|v| v.is_finite()) && world.wall_distance(&Point2::new(p[0], p[1])) >= margin;
        let starts: Vec<Point2<f32>> = self.robots.iter().map(|r| Point2::new(r.start[0], r.start[1])).collect();
        let positive = |v: f32| v.is_finite() && v > 0.0;
        for (i, m) in self.machinery.iter().enumerate() {
            let entry = format!("machinery[{i}]");
            if m.route.len() < 2 {
                return bad(entry, "route", format!("needs at least 2 waypoints, got {}", m.route.len()));
            }
            if !m.footprint.is_valid() {
                return bad(entry, "footprint", "sizes must be positive and finite".into());
            }
            let bound = m.footprint.bounding_radius();
            if let Some(k) = m.route.iter().position(|p| !inside(p, 0.0)) {
                return bad(entry, "route", format!("waypoint {k} {:?} is outside the room (walls at ±{})", m.route[k], world.half));
            }
            if m.route.windows(2).any(|w| w[0] == w[1]) {
                return bad(entry, "route", "two waypoints in a row are the same point".into());
            }
            if !positive(m.speed) || !positive(m.omega_max) {
                return bad(entry, "speed", format!("speed and omega_max must be positive, got {} and {}", m.speed, m.omega_max));
            }
            if !(m.wait_s.is_finite() && m.wait_s >= 0.0) {
                return bad(entry, "wait_s", format!("must be non-negative, got {}", m.wait_s));
            }
            let first = Point2::new(m.route[0][0], m.route[0][1]);
            if let Some(j) = starts.iter().position(|s| (s - first).norm() < bound + sim.robot_radius + reward.eta_c) {
                return bad(entry, "route", format!("starts on robots[{j}]: its first waypoint is within {:.2} m of that robot's start", bound + sim.robot_radius + reward.eta_c));
            }
        }
        for (i, w) in self.walkers.iter().enumerate() {
            let entry = format!("walkers[{i}]");
            if !(positive(w.radius) && w.radius < 1.0) {
                return bad(entry, "radius", format!("must be in (0, 1) m, got {}", w.radius));
            }
            if !inside(&w.start, w.radius) {
                return bad(entry, "start", format!("{:?} is outside the room or within its radius of a wall", w.start));
            }
            if w.goals.is_empty() {
                return bad(entry, "goals", "needs at least one goal".into());
            }
            if let Some(k) = w.goals.iter().position(|g| !inside(g, 0.0)) {
                return bad(entry, "goals", format!("goal {k} {:?} is outside the room", w.goals[k]));
            }
            if !positive(w.speed) {
                return bad(entry, "speed", format!("must be positive, got {}", w.speed));
            }
            let start = Point2::new(w.start[0], w.start[1]);
            if let Some(k) = world.obstacles.iter().position(|o| o.distance(&start) < w.radius) {
                return bad(entry, "start", format!("{:?} is inside obstacles[{k}]", w.start));
            }
            if let Some(j) = starts.iter().position(|s| (s - start).norm() < w.radius + sim.robot_radius + reward.eta_c) {
                return bad(entry, "start", format!("starts on robots[{j}] (within {:.2} m of its start)", w.radius + sim.robot_radius + reward.eta_c));
            }
        }
        Ok(())
    }

    /// The layout of the first `robots` robots (all of them if `robots` is larger).
    pub fn layout(&self, robots: usize) -> Layout {
        Layout {
            room_size: self.room_size,
            obstacles: self.obstacles.clone(),
            robots: self
                .robots
                .iter()
                .take(robots)
                .map(|r| {
                    let heading = match r.heading_deg {
                        Some(h) => h.to_radians(),
                        None => (r.goal[1] - r.start[1]).atan2(r.goal[0] - r.start[0]),
                    };
                    Spawn {
                        start: Pose { x: r.start[0], y: r.start[1], heading: super::robot::wrap_angle(heading) },
                        goal: Point2::new(r.goal[0], r.goal[1]),
                    }
                })
                .collect(),
            machinery: self.machinery.clone(),
            walkers: self.walkers.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, "t.toml", &SimConfig::default(), &RewardConfig::default())
    }

    const GOOD: &str = r#"
name = "two"
[[obstacles]]
kind = "cylinder"
center = [0.0, 3.0]
radius = 0.5
[[robots]]
start = [-2.0, 0.0]
heading_deg = 0.0
goal = [2.0, 0.0]
[[robots]]
start = [0.0, -2.0]
goal = [0.0, 2.0]
"#;

    #[test]
    fn a_good_file_gives_its_layout_with_headings_towards_the_goal_by_default() {
        let s = parse(GOOD).expect("good");
        let l = s.layout(2);
        assert_eq!(l.robots.len(), 2);
        assert_eq!(l.robots[0].start.heading, 0.0);
        assert!((l.robots[1].start.heading - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(s.layout(1).robots.len(), 1);
        assert_eq!(l.obstacles.len(), 1);
    }

    #[test]
    fn bad_files_name_the_file_the_entry_and_the_field() {
        let e = parse("name = \"x\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 0.0]\nspeed = 3\n").unwrap_err().to_string();
        assert!(e.contains("t.toml") && e.contains("speed"), "{e}");
        let e = parse("name = \"x\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [6.0, 0.0]\n").unwrap_err().to_string();
        assert!(e.contains("t.toml: robots[0].goal") && e.contains("outside"), "{e}");
        let e = parse("name = \"x\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 0.0]\n[[robots]]\nstart = [0.1, 0.0]\ngoal = [-1.0, 0.0]\n").unwrap_err().to_string();
        assert!(e.contains("robots[1].start") && e.contains("overlaps robots[0]"), "{e}");
        let e = parse("name = \"x\"\n[[obstacles]]\nkind = \"box\"\ncenter = [0.0, 0.0]\nhalf_extents = [1.0, 1.0]\n[[robots]]\nstart = [0.5, 0.0]\ngoal = [3.0, 0.0]\n").unwrap_err().to_string();
        assert!(e.contains("robots[0].start") && e.contains("obstacles[0]"), "{e}");
        let e = parse("name = \"x\"\nrobots = []\n").unwrap_err().to_string();
        assert!(e.contains("scenario.robots"), "{e}");
        let e = Scenario::load(Path::new("/no/such.toml"), &SimConfig::default(), &RewardConfig::default()).unwrap_err().to_string();
        assert!(e.contains("/no/such.toml"), "{e}");
        let robot = "[[robots]]\nstart = [-3.0, -3.0]\ngoal = [3.0, -3.0]\n";
        let loader = |route: &str, rest: &str| format!("name = \"x\"\n{robot}[[machinery]]\nroute = {route}\nspeed = 0.5\nfootprint = {{ kind = \"box\", length = 0.8, width = 0.5 }}\n{rest}");
        assert!(parse(&loader("[[-4.0, 1.0], [4.0, 1.0]]", "")).is_ok());
        for (text, says) in [
            (loader("[[-4.0, 1.0]]", ""), "machinery[0].route"),
            (loader("[[-4.0, 1.0], [6.0, 1.0]]", ""), "machinery[0].route"),
            (loader("[[-3.0, -3.0], [3.0, 1.0]]", ""), "machinery[0].route: starts on robots[0]"),
            (loader("[[-4.0, 1.0], [4.0, 1.0]]", "wait_s = -1.0\n"), "machinery[0].wait_s"),
            (loader("[[-4.0, 1.0], [4.0, 1.0]]", "mode = \"zigzag\"\n"), "zigzag"),
            (format!("name = \"x\"\n{robot}[[machinery]]\nroute = [[0.0, 0.0], [1.0, 0.0]]\nspeed = 0.5\nfootprint = {{ kind = \"disc\", radius = 0.0 }}\n"), "machinery[0].footprint"),
            (format!("name = \"x\"\n{robot}[[walkers]]\nstart = [0.0, 0.0]\ngoals = []\nspeed = 1.0\n"), "walkers[0].goals"),
            (format!("name = \"x\"\n{robot}[[walkers]]\nstart = [0.0, 0.0]\ngoals = [[1.0, 1.0]]\nspeed = -1.0\n"), "walkers[0].speed"),
            (format!("name = \"x\"\n{robot}[[walkers]]\nstart = [-3.1, -3.0]\ngoals = [[1.0, 1.0]]\nspeed = 1.0\n"), "walkers[0].start: starts on robots[0]"),
            (format!("name = \"x\"\n{robot}[[walkers]]\nstart = [0.0, 4.9]\ngoals = [[1.0, 1.0]]\nspeed = 1.0\n"), "walkers[0].start"),
        ] {
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains("t.toml") && e.contains(says), "{says}: {e}");
        }
    }
}
