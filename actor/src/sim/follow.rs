//! A global path as the policy's goal: the next waypoint beyond a lookahead distance, as a
//! learned local planner is used on real robots (a reactive policy cannot find its way between
//! rooms alone). Pure: the ROS 2 drive node and `launcher eval --waypoints` feed it a path (a
//! `nav_msgs/Path`, or [`super::planner`]'s) and the robot's position.

/// The lookahead of `launcher eval --waypoints` and the drive node's default, metres.
pub const LOOKAHEAD_M: f32 = 1.0;

/// Follows one path: its waypoints in the world frame, and how far along the robot has come.
#[derive(Clone, Debug, PartialEq)]
pub struct PathFollower {
    waypoints: Vec<[f32; 2]>,
    /// Index of the waypoint the robot is nearest to (never goes back).
    progress: usize,
    lookahead: f32,
}

impl PathFollower {
    /// A follower of `waypoints` (at least one) with a lookahead of `lookahead` metres.
    pub fn new(waypoints: Vec<[f32; 2]>, lookahead: f32) -> Option<Self> {
        (!waypoints.is_empty() && lookahead >= 0.0).then_some(Self { waypoints, progress: 0, lookahead })
    }

    /// The path's last waypoint: the goal.
    pub fn goal(&self) -> [f32; 2] {
        *self.waypoints.last().expect("at least one waypoint")
    }

    /// The goal to give the policy with the robot at `p`: the first waypoint after the nearest
    /// one that lies at least the lookahead away, or the path's end.
    pub fn target(&mut self, p: [f32; 2]) -> [f32; 2] {
        let d = |w: &[f32; 2]| ((w[0] - p[0]).powi(2) + (w[1] - p[1]).powi(2)).sqrt();
        // Progress: the nearest waypoint from here on (a path that loops back on itself is
        // followed in order, not short-cut).
        let nearest = (self.progress..self.waypoints.len()).min_by(|&a, &b| d(&self.waypoints[a]).total_cmp(&d(&self.waypoints[b]))).unwrap_or(self.progress);
        self.progress = nearest;
        self.waypoints[nearest..].iter().find(|w| d(w) >= self.lookahead).copied().unwrap_or_else(|| self.goal())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped path: 0..4 m along x, then 0..4 m up y, a waypoint every 0.5 m.
    fn l_path() -> Vec<[f32; 2]> {
        let mut v: Vec<[f32; 2]> = (0..=8).map(|i| [i as f32 * 0.5, 0.0]).collect();
        v.extend((1..=8).map(|i| [4.0, i as f32 * 0.5]));
        v
    }

    #[test]
    fn the_target_is_the_first_waypoint_beyond_the_lookahead_and_the_end_at_last() {
        let mut f = PathFollower::new(l_path(), 1.2).expect("a path");
        assert_eq!(f.target([0.0, 0.0]), [1.5, 0.0]);
        assert_eq!(f.target([3.6, 0.1]), [4.0, 1.5], "around the corner: 1.2 m on along the path's waypoints");
        assert_eq!(f.target([4.0, 3.5]), [4.0, 4.0], "within the lookahead of the end: the goal");
        // It never goes back: from near the start again, the target stays at the progress made.
        assert_eq!(f.target([0.0, 0.0]), [4.0, 3.5]);
        assert!(PathFollower::new(vec![], 1.0).is_none());
        assert_eq!(PathFollower::new(vec![[1.0, 2.0]], 0.5).expect("one").target([0.0, 0.0]), [1.0, 2.0]);
    }
}
