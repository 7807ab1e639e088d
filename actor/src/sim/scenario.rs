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
//! [[robots]]                     # 1..=8; a k-robot experiment uses the first k
//! start = [-2.0, 0.0]
//! heading_deg = 0.0              # optional: 0 = +x, counter-clockwise; absent = facing the goal
//! goal = [2.0, 0.0]
//! ```

use super::layout::{Layout, Spawn};
use super::robot::Pose;
use super::world::{Obstacle, ObstacleSpec, World};
use nalgebra::Point2;
use serde::Deserialize;
use std::path::Path;
use yana_shared::MAX_AGENTS;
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
    }
}
