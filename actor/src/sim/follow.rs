//! A global path as the policy's goal: toward the next waypoint beyond a lookahead distance, as a
//! learned local planner is used on real robots (a reactive policy cannot find its way between
//! rooms alone). Pure: the ROS 2 drive node and `launcher eval --waypoints` feed it a path (a
//! `nav_msgs/Path`, or [`super::planner`]'s) and the robot's position.

/// The lookahead of `launcher eval --waypoints` and the drive node's default, metres.
pub const LOOKAHEAD_M: f32 = 1.0;

/// How far along the bearing of the steered-for waypoint the policy's goal lies at most,
/// metres (the path's end is nearer at the last). Chosen by validation among 1 m (the
/// waypoint itself), 1.5, 2, 2.5, 3, 5 m and the whole path still to go, on scenes of their own
/// (`deploy/scenarios-waypoints-validation/`, the recommended network alone, 20 repeats:
/// mean success minus collisions per robot 0.65, 0.82, **0.97**, 0.93, 0.92, 0.82, 0.52;
/// `results/waypoints/reach/validation.csv`), never the test scenes.
pub const TARGET_REACH_M: f32 = 2.0;

/// The distance between two points, metres.
fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Follows one path: its waypoints in the world frame, and how far along the robot has come.
#[derive(Clone, Debug, PartialEq)]
pub struct PathFollower {
    waypoints: Vec<[f32; 2]>,
    /// Index of the waypoint the robot is nearest to (never goes back).
    progress: usize,
    lookahead: f32,
    /// The policy's goal lies at most this far ([`TARGET_REACH_M`] by default).
    reach: f32,
}

impl PathFollower {
    /// A follower of `waypoints` (at least one) with a lookahead of `lookahead` metres.
    pub fn new(waypoints: Vec<[f32; 2]>, lookahead: f32) -> Option<Self> {
        (!waypoints.is_empty() && lookahead >= 0.0).then_some(Self { waypoints, progress: 0, lookahead, reach: TARGET_REACH_M })
    }

    /// The same follower with the policy's goal at most `reach` metres away (the validation
    /// of [`TARGET_REACH_M`] tried others: `launcher eval --waypoints --waypoint-reach-m`).
    pub fn with_reach(mut self, reach: f32) -> Self {
        self.reach = reach;
        self
    }

    /// The path's last waypoint: the goal.
    pub fn goal(&self) -> [f32; 2] {
        *self.waypoints.last().expect("at least one waypoint")
    }

    /// The goal to give the policy with the robot at `p`: toward the first waypoint after the
    /// nearest one that lies at least the lookahead away (or the path's end), as far away as
    /// the path still runs from here ([`PathFollower::waypoint`] plus the path beyond it), but
    /// no further than its reach ([`TARGET_REACH_M`] by default; never nearer than the waypoint).
    ///
    /// The policy learned its goal features (Eqs. 3–4: distance and bearing) from final goals
    /// only, where a goal 1 m away means "arrive and stop": given the waypoint itself, which
    /// a lookahead keeps about 1 m ahead, the network alone slowed and bunched up in a crowd
    /// (12-robot circle: success 0.96 heading straight, 0.00 on waypoints, issue #44). Given
    /// the whole distance still to go, it drove as if the goal were far in the bearing of the
    /// next waypoint and overshot the path's corners (u-turn and zigzag scenes: 0.00–0.50).
    pub fn target(&mut self, p: [f32; 2]) -> [f32; 2] {
        self.target_and_distance(p).0
    }

    /// How far the robot at `p` still has to go along the path: to the waypoint it steers for,
    /// then the path beyond it (Nav2's `distance_to_goal`).
    pub fn distance_to_goal(&mut self, p: [f32; 2]) -> f32 {
        self.target_and_distance(p).1
    }

    /// [`PathFollower::target`] and [`PathFollower::distance_to_goal`] from one step along
    /// the path.
    pub fn target_and_distance(&mut self, p: [f32; 2]) -> ([f32; 2], f32) {
        let (k, w) = self.advance(p);
        let near = dist(w, p);
        let to_go = near + self.beyond(k);
        if near < 1e-4 {
            return (w, to_go);
        }
        let scale = to_go.min(self.reach).max(near) / near;
        ([p[0] + (w[0] - p[0]) * scale, p[1] + (w[1] - p[1]) * scale], to_go)
    }

    /// The path's length from waypoint `k` to its end.
    fn beyond(&self, k: usize) -> f32 {
        self.waypoints[k..].windows(2).map(|s| dist(s[1], s[0])).sum()
    }

    /// The waypoint the robot at `p` steers for: the first after the nearest one that lies at
    /// least the lookahead away, or the path's end.
    pub fn waypoint(&mut self, p: [f32; 2]) -> [f32; 2] {
        self.advance(p).1
    }

    /// Progress to the nearest waypoint from here on (a path that loops back on itself is
    /// followed in order, not short-cut), and the steered-for waypoint with its index.
    fn advance(&mut self, p: [f32; 2]) -> (usize, [f32; 2]) {
        let d = |w: &[f32; 2]| dist(*w, p);
        let nearest = (self.progress..self.waypoints.len()).min_by(|&a, &b| d(&self.waypoints[a]).total_cmp(&d(&self.waypoints[b]))).unwrap_or(self.progress);
        self.progress = nearest;
        let last = self.waypoints.len() - 1;
        let k = (nearest..self.waypoints.len()).find(|&k| d(&self.waypoints[k]) >= self.lookahead).unwrap_or(last);
        (k, self.waypoints[k])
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
    fn the_waypoint_is_the_first_beyond_the_lookahead_and_the_end_at_last() {
        let mut f = PathFollower::new(l_path(), 1.2).expect("a path");
        assert_eq!(f.waypoint([0.0, 0.0]), [1.5, 0.0]);
        assert_eq!(f.waypoint([3.6, 0.1]), [4.0, 1.5], "around the corner: 1.2 m on along the path's waypoints");
        assert_eq!(f.waypoint([4.0, 3.5]), [4.0, 4.0], "within the lookahead of the end: the goal");
        // It never goes back: from near the start again, the waypoint stays at the progress made.
        assert_eq!(f.waypoint([0.0, 0.0]), [4.0, 3.5]);
        assert!(PathFollower::new(vec![], 1.0).is_none());
        assert_eq!(PathFollower::new(vec![[1.0, 2.0]], 0.5).expect("one").waypoint([0.0, 0.0]), [1.0, 2.0]);
    }

    #[test]
    fn the_target_lies_toward_the_waypoint_as_far_as_the_path_still_runs_up_to_the_reach() {
        let close = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
        let dist = |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert_eq!(TARGET_REACH_M, 2.0);
        let mut f = PathFollower::new(l_path(), 1.2).expect("a path");
        // At the start: toward (1.5, 0), 8 m of path to go: the reach.
        let t = f.target([0.0, 0.0]);
        assert!(close(t, [2.0, 0.0]), "{t:?}");
        // Past the corner's start: toward (4, 1.5), 1.55 + 2.5 m to go: the reach again.
        let (p, w) = ([3.6, 0.0], [4.0, 1.5]);
        let t = f.target(p);
        assert!((dist(t, p) - 2.0).abs() < 1e-4, "{t:?}");
        assert!(((t[0] - p[0]) * (w[1] - p[1]) - (t[1] - p[1]) * (w[0] - p[0])).abs() < 1e-4, "{t:?} is not toward {w:?}");
        // Toward (4, 3.5), 1.3 m away, 0.5 m of path beyond it: 1.8 m, short of the reach.
        let t = f.target([4.0, 2.2]);
        assert!(close(t, [4.0, 4.0]), "{t:?}");
        assert!((f.distance_to_goal([4.0, 2.2]) - 1.8).abs() < 1e-4);
        // Near the end: the goal itself.
        assert!(close(f.target([4.0, 3.5]), [4.0, 4.0]));
        assert!(close(f.target([4.0, 4.0]), [4.0, 4.0]), "on the goal");
    }
}
