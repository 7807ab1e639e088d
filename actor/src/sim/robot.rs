//! A differential-drive robot: unicycle kinematics, its command limits and its state.

use nalgebra::Point2;
use yana_shared::config::SimConfig;

/// A planar pose: position in metres, heading in radians counter-clockwise from +x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// World x.
    pub x: f32,
    /// World y.
    pub y: f32,
    /// Heading, wrapped into (−π, π].
    pub heading: f32,
}

impl Pose {
    /// Position as a point.
    pub fn position(&self) -> Point2<f32> {
        Point2::new(self.x, self.y)
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let mut a = a % TAU;
    if a > PI {
        a -= TAU;
    } else if a <= -PI {
        a += TAU;
    }
    a
}

/// Maps a normalised action in [−1, 1]² (the actor network's output, clamped) to the
/// physical command (v, ω) within the configured limits: −1 is the minimum, +1 the maximum.
pub fn command_from_action(action: [f32; 2], sim: &SimConfig) -> (f32, f32) {
    let lerp = |a: f32, lo: f32, hi: f32| lo + (a.clamp(-1.0, 1.0) + 1.0) * 0.5 * (hi - lo);
    (lerp(action[0], sim.v_min, sim.v_max), lerp(action[1], sim.omega_min, sim.omega_max))
}

/// The normalised action of a physical command (v, ω): the inverse of
/// [`command_from_action`], clamped to [−1, 1]² (a command beyond the limits is the limit). A
/// limit pair with no range (`v_min == v_max`) gives 0 for that component.
pub fn action_from_command(v: f32, omega: f32, sim: &SimConfig) -> [f32; 2] {
    let unlerp = |x: f32, lo: f32, hi: f32| if hi > lo { (2.0 * (x - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0) } else { 0.0 };
    [unlerp(v, sim.v_min, sim.v_max), unlerp(omega, sim.omega_min, sim.omega_max)]
}

/// Advances a pose by the command (v, ω) held for `dt` seconds, integrating the unicycle
/// exactly (along the arc of radius v/ω, a straight line when ω is zero).
pub fn integrate(p: Pose, v: f32, omega: f32, dt: f32) -> Pose {
    let heading = p.heading + omega * dt;
    let (x, y) = if omega.abs() < 1e-6 {
        let (s, c) = p.heading.sin_cos();
        (p.x + v * dt * c, p.y + v * dt * s)
    } else {
        let r = v / omega;
        let (s0, c0) = p.heading.sin_cos();
        let (s1, c1) = heading.sin_cos();
        (p.x + r * (s1 - s0), p.y - r * (c1 - c0))
    };
    Pose { x, y, heading: wrap_angle(heading) }
}

/// Where a robot is in its episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Still acting.
    Driving,
    /// Reached its goal; stays where it stopped.
    ReachedGoal,
    /// Collided; stays where it hit.
    Collided,
}

/// One robot of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Current pose.
    pub pose: Pose,
    /// Goal position.
    pub goal: Point2<f32>,
    /// The command (v, ω) executed in the last step; (0, 0) once the robot is done.
    pub last_command: (f32, f32),
    /// Episode status.
    pub status: Status,
}

impl Robot {
    /// Whether the robot still acts.
    pub fn is_driving(&self) -> bool {
        self.status == Status::Driving
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_map_onto_the_command_limits() {
        let sim = SimConfig::default();
        assert_eq!(command_from_action([-1.0, -1.0], &sim), (0.0, -1.0));
        assert_eq!(command_from_action([1.0, 1.0], &sim), (0.5, 1.0));
        assert_eq!(command_from_action([0.0, 0.0], &sim), (0.25, 0.0));
        assert_eq!(command_from_action([7.0, -3.0], &sim), (0.5, -1.0));
        // And back: a command's action maps onto the same command.
        for a in [[-1.0, -1.0], [0.3, -0.7], [1.0, 0.25]] {
            let (v, w) = command_from_action(a, &sim);
            let b = action_from_command(v, w, &sim);
            assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6, "{a:?} -> {b:?}");
        }
        assert_eq!(action_from_command(9.0, -4.0, &sim), [1.0, -1.0]);
    }

    #[test]
    fn unicycle_moves_straight_and_along_arcs() {
        let p = Pose { x: 1.0, y: 2.0, heading: std::f32::consts::FRAC_PI_2 };
        let q = integrate(p, 0.5, 0.0, 0.1);
        assert!((q.x - 1.0).abs() < 1e-6 && (q.y - 2.05).abs() < 1e-6);
        // A full circle of radius 0.5 returns to the start.
        let mut q = Pose { x: 0.0, y: 0.0, heading: 0.0 };
        let steps = (std::f32::consts::TAU / 0.1).round() as usize; // ω = 1 rad/s, dt = 0.1 s
        for _ in 0..steps {
            q = integrate(q, 0.5, 1.0, 0.1);
        }
        assert!(q.x.abs() < 0.02 && q.y.abs() < 0.02, "{q:?}");
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
    }
}
