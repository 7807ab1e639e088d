//! Machinery: a loader or similar vehicle that follows its route and never yields.
//!
//! A machine drives a route of waypoints, in a loop or back and forth, with a differential
//! drive's limits: it turns toward its next waypoint at most `omega_max`, drives at its speed
//! when facing it and slows while it turns (so it stays on the route's lines), and optionally
//! waits at each waypoint (stop-and-go). It sees nobody: robots and walkers must keep out of
//! its way (the paper's "motion disagreements between it and a cleaning robot can be very
//! costly"). Its footprint, a box or a disc, is what lidars see and what a robot collides with.

use super::robot::{Pose, integrate, wrap_angle};
use super::world::{Obstacle, ObstacleSpec};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

/// Distance at which a waypoint counts as reached, metres.
const ARRIVED_M: f32 = 0.05;

/// The shape a machine occupies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Footprint {
    /// A box, `length` along the machine's heading and `width` across it, metres.
    Box {
        /// Along the heading.
        length: f32,
        /// Across the heading.
        width: f32,
    },
    /// A disc of this radius, metres.
    Disc {
        /// Radius.
        radius: f32,
    },
}

impl Footprint {
    /// Radius of the smallest circle about the centre that contains the footprint.
    pub fn bounding_radius(&self) -> f32 {
        match *self {
            Footprint::Box { length, width } => 0.5 * (length * length + width * width).sqrt(),
            Footprint::Disc { radius } => radius,
        }
    }

    /// The footprint placed at `pose`, as a shape for the lidar and collision queries.
    pub fn at(&self, pose: &Pose) -> Obstacle {
        Obstacle::new(match *self {
            Footprint::Box { length, width } => {
                ObstacleSpec::Box { center: [pose.x, pose.y], half_extents: [0.5 * length, 0.5 * width], angle_deg: pose.heading.to_degrees() }
            }
            Footprint::Disc { radius } => ObstacleSpec::Cylinder { center: [pose.x, pose.y], radius },
        })
    }

    /// Whether every size is positive and finite.
    pub fn is_valid(&self) -> bool {
        let ok = |v: f32| v.is_finite() && v > 0.0;
        match *self {
            Footprint::Box { length, width } => ok(length) && ok(width),
            Footprint::Disc { radius } => ok(radius),
        }
    }
}

/// How a machine goes through its route.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RouteMode {
    /// From the last waypoint back to the first, round and round.
    Loop,
    /// To the last waypoint, then back along the route to the first, and again.
    #[default]
    BackAndForth,
}

/// A machine as a scenario file or a random layout describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachinerySpec {
    /// Waypoints `[x, y]` in metres, at least two; the machine starts at the first, facing
    /// the second.
    pub route: Vec<[f32; 2]>,
    /// Loop or back and forth.
    #[serde(default)]
    pub mode: RouteMode,
    /// Driving speed, m/s.
    pub speed: f32,
    /// Turn-rate limit, rad/s.
    #[serde(default = "default_omega_max")]
    pub omega_max: f32,
    /// Its shape.
    pub footprint: Footprint,
    /// Seconds it stands at each waypoint before going on (0: it never stops).
    #[serde(default)]
    pub wait_s: f32,
}

fn default_omega_max() -> f32 {
    1.0
}

/// A machine in a running episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Machine {
    /// What it is.
    pub spec: MachinerySpec,
    /// Where it is.
    pub pose: Pose,
    /// Its command of the last step: (v, ω).
    pub velocity: (f32, f32),
    /// Index of the waypoint it drives to.
    target: usize,
    /// +1 forward along the route, −1 back (back and forth only).
    direction: i32,
    /// Seconds left to stand at the waypoint it reached.
    waiting: f32,
}

impl Machine {
    /// The machine at its route's first waypoint, facing the second.
    pub fn new(spec: MachinerySpec) -> Self {
        let (a, b) = (spec.route[0], spec.route[1]);
        let heading = (b[1] - a[1]).atan2(b[0] - a[0]);
        Self { pose: Pose { x: a[0], y: a[1], heading }, velocity: (0.0, 0.0), target: 1, direction: 1, waiting: 0.0, spec }
    }

    /// Its footprint where it is now.
    pub fn shape(&self) -> Obstacle {
        self.spec.footprint.at(&self.pose)
    }

    /// Its velocity vector in the world frame, m/s.
    pub fn world_velocity(&self) -> Vector2<f32> {
        let (s, c) = self.pose.heading.sin_cos();
        Vector2::new(c, s) * self.velocity.0
    }

    /// Advances it by `dt` seconds along its route.
    pub fn step(&mut self, dt: f32) {
        if self.waiting > 0.0 {
            self.waiting = (self.waiting - dt).max(0.0);
            self.velocity = (0.0, 0.0);
            return;
        }
        let goal = Point2::from(self.spec.route[self.target]);
        let to = goal - self.pose.position();
        let dist = to.norm();
        if dist < ARRIVED_M {
            self.next_waypoint();
            self.velocity = (0.0, 0.0);
            return;
        }
        let err = wrap_angle(to.y.atan2(to.x) - self.pose.heading);
        let omega = (err / dt).clamp(-self.spec.omega_max, self.spec.omega_max);
        // A turn this slight is driving straight: the arc formula of `integrate` loses its
        // precision as ω goes to 0 (radius v/ω times a difference of sines).
        let omega = if omega.abs() < 1e-3 { 0.0 } else { omega };
        // Full speed when facing the waypoint, none beyond 90°, and never past it.
        let v = (self.spec.speed * err.cos().max(0.0)).min(dist / dt);
        self.pose = integrate(self.pose, v, omega, dt);
        self.velocity = (v, omega);
    }

    fn next_waypoint(&mut self) {
        let n = self.spec.route.len();
        self.waiting = self.spec.wait_s;
        match self.spec.mode {
            RouteMode::Loop => self.target = (self.target + 1) % n,
            RouteMode::BackAndForth => {
                if (self.direction > 0 && self.target == n - 1) || (self.direction < 0 && self.target == 0) {
                    self.direction = -self.direction;
                }
                self.target = (self.target as i32 + self.direction) as usize;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loader(route: Vec<[f32; 2]>, mode: RouteMode, wait_s: f32) -> Machine {
        Machine::new(MachinerySpec { route, mode, speed: 0.5, omega_max: 1.0, footprint: Footprint::Box { length: 0.8, width: 0.5 }, wait_s })
    }

    #[test]
    fn a_machine_drives_its_route_back_and_forth_within_its_limits() {
        let mut m = loader(vec![[-2.0, 0.0], [2.0, 0.0]], RouteMode::BackAndForth, 0.0);
        let mut xs = Vec::new();
        for _ in 0..400 {
            let before = m.pose;
            m.step(0.1);
            let moved = (m.pose.position() - before.position()).norm();
            assert!(moved <= 0.5 * 0.1 + 1e-4, "at most its speed: {moved}");
            assert!(wrap_angle(m.pose.heading - before.heading).abs() <= 0.1 + 1e-5, "at most ω_max");
            xs.push(m.pose.x);
        }
        let max = xs.iter().copied().fold(f32::MIN, f32::max);
        let min = xs.iter().copied().fold(f32::MAX, f32::min);
        assert!(max > 1.95 && max < 2.01, "reaches the far end: {max}");
        assert!(min < -1.95, "and comes back: {min}");
        assert!(xs.iter().all(|x| (-2.01..=2.01).contains(x)));
    }

    #[test]
    fn a_looping_machine_goes_round_and_waits_at_each_waypoint() {
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut m = loader(square.clone(), RouteMode::Loop, 1.0);
        let mut visited = Vec::new();
        let mut stopped_steps = 0;
        for _ in 0..600 {
            m.step(0.1);
            if m.velocity == (0.0, 0.0) {
                stopped_steps += 1;
            }
            if let Some(i) = square.iter().position(|w| (Point2::from(*w) - m.pose.position()).norm() < ARRIVED_M) {
                if visited.last() != Some(&i) {
                    visited.push(i);
                }
            }
        }
        assert!(visited.len() >= 5 && visited[..5] == [1, 2, 3, 0, 1], "in order, round the loop: {visited:?}");
        assert!(stopped_steps >= 5 * 10, "stood about 1 s at each waypoint: {stopped_steps} steps");
    }

    #[test]
    fn the_footprint_is_placed_and_turned_with_the_machine() {
        let mut m = loader(vec![[0.0, 0.0], [0.0, 3.0]], RouteMode::BackAndForth, 0.0);
        assert!((m.pose.heading - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        m.step(0.1);
        let shape = m.shape();
        // 0.8 m long along +y: a point 0.35 m ahead is inside, 0.35 m to the side is not.
        let c = m.pose.position();
        assert_eq!(shape.distance(&(c + Vector2::new(0.0, 0.35))), 0.0);
        assert!(shape.distance(&(c + Vector2::new(0.35, 0.0))) > 0.05);
        assert!((Footprint::Box { length: 0.8, width: 0.6 }.bounding_radius() - 0.5).abs() < 1e-6);
    }
}
