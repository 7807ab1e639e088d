//! A global planner on the known static map: A* over a grid of the room, free where the
//! clearance to every wall and obstacle is at least the inflation (the robot's collision
//! distance `reward.eta_c` plus a margin), the path then shortened by line of sight and
//! resampled every [`SPACING_M`]. A learned policy is a local planner: it follows the next
//! waypoint beyond a lookahead where a straight line to the goal runs into a wall. Pure and
//! deterministic; moving agents (robots, machinery, walkers) are the policy's business.

use super::layout::Layout;
use nalgebra::Point2;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use yana_shared::config::RewardConfig;

/// The grid's cell side, metres.
pub const CELL_M: f32 = 0.1;
/// The spacing of the path's waypoints, metres.
pub const SPACING_M: f32 = 0.25;
/// Clearance kept beyond the collision distance where the map allows it, metres.
pub const MARGIN_M: f32 = 0.5;

/// The planner of one layout's static map.
#[derive(Clone, Debug)]
pub struct Planner {
    world: super::world::World,
    n: usize,
    /// Each cell's clearance, row-major from (−half, −half).
    clearance: Vec<f32>,
    collision_m: f32,
}

impl Planner {
    /// A planner of `layout`'s room and obstacles for robots that collide within
    /// `reward.eta_c` of a wall or obstacle.
    pub fn new(layout: &Layout, reward: &RewardConfig) -> Self {
        let world = layout.world();
        let n = ((2.0 * world.half) / CELL_M).ceil().max(1.0) as usize;
        let mut clearance = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                clearance[j * n + i] = world.clearance(&Self::centre_of(&world, i, j));
            }
        }
        Self { world, n, clearance, collision_m: reward.eta_c }
    }

    fn centre_of(world: &super::world::World, i: usize, j: usize) -> Point2<f32> {
        Point2::new(-world.half + (i as f32 + 0.5) * CELL_M, -world.half + (j as f32 + 0.5) * CELL_M)
    }

    fn cell(&self, p: [f32; 2]) -> (usize, usize) {
        let f = |x: f32| (((x + self.world.half) / CELL_M).floor().max(0.0) as usize).min(self.n - 1);
        (f(p[0]), f(p[1]))
    }

    /// Waypoints from `from` to `to` (the first beyond `from`, the last `to`), every
    /// [`SPACING_M`] or closer; `None` when no path keeps the collision distance.
    pub fn path(&self, from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        // The full margin where the map allows it, less where it does not.
        [self.collision_m + MARGIN_M, self.collision_m + MARGIN_M / 2.0, self.collision_m].into_iter().find_map(|inflation| self.path_with(from, to, inflation))
    }

    fn path_with(&self, from: [f32; 2], to: [f32; 2], inflation: f32) -> Option<Vec<[f32; 2]>> {
        let n = self.n;
        let (s, g) = (self.cell(from), self.cell(to));
        let idx = |c: (usize, usize)| c.1 * n + c.0;
        // The start and goal cells are free whatever their clearance (a robot starts where it
        // stands; a goal may lie near a wall).
        let free = |c: (usize, usize)| c == s || c == g || self.clearance[idx(c)] >= inflation;
        let h = |c: (usize, usize)| {
            let (dx, dy) = ((c.0 as f32 - g.0 as f32).abs(), (c.1 as f32 - g.1 as f32).abs());
            // Octile distance, in cells.
            dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)
        };
        let mut cost = vec![f32::INFINITY; n * n];
        let mut came = vec![usize::MAX; n * n];
        let mut open = BinaryHeap::new();
        cost[idx(s)] = 0.0;
        // Keys in micro-cells so that the heap orders integers (ties by index: deterministic).
        let key = |f: f32| (f * 1e6) as u64;
        open.push(Reverse((key(h(s)), idx(s))));
        while let Some(Reverse((_, k))) = open.pop() {
            let c = (k % n, k / n);
            if c == g {
                break;
            }
            for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
                let (x, y) = (c.0 as i64 + dx, c.1 as i64 + dy);
                if x < 0 || y < 0 || x >= n as i64 || y >= n as i64 {
                    continue;
                }
                let d = (x as usize, y as usize);
                // A diagonal step must not cut a blocked corner.
                if !free(d) || (dx != 0 && dy != 0 && !(free((x as usize, c.1)) && free((c.0, y as usize)))) {
                    continue;
                }
                let step = if dx != 0 && dy != 0 { std::f32::consts::SQRT_2 } else { 1.0 };
                let new = cost[k] + step;
                if new < cost[idx(d)] {
                    cost[idx(d)] = new;
                    came[idx(d)] = k;
                    open.push(Reverse((key(new + h(d)), idx(d))));
                }
            }
        }
        if !cost[idx(g)].is_finite() {
            return None;
        }
        let mut cells = vec![idx(g)];
        while let Some(&k) = cells.last() {
            if k == idx(s) {
                break;
            }
            cells.push(came[k]);
        }
        cells.reverse();
        let mut points: Vec<[f32; 2]> = cells.iter().map(|&k| {
            let p = Self::centre_of(&self.world, k % n, k / n);
            [p.x, p.y]
        }).collect();
        // The exact start and goal instead of their cells' centres.
        points[0] = from;
        *points.last_mut().expect("at least the goal") = to;
        Some(resample(&self.shortcut(&points, inflation), SPACING_M))
    }

    /// Whether the segment a–b keeps `inflation` from every wall and obstacle (sampled every
    /// half cell), its ends excepted within one cell.
    fn visible(&self, a: [f32; 2], b: [f32; 2], inflation: f32) -> bool {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let steps = (len / (CELL_M / 2.0)).ceil().max(1.0) as usize;
        (0..=steps).all(|k| {
            let t = k as f32 / steps as f32;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            let near_end = t * len < CELL_M || (1.0 - t) * len < CELL_M;
            near_end || self.world.clearance(&Point2::new(p[0], p[1])) >= inflation
        })
    }

    /// The path through as few of `points` as line of sight allows (greedy, from the start).
    fn shortcut(&self, points: &[[f32; 2]], inflation: f32) -> Vec<[f32; 2]> {
        let mut out = vec![points[0]];
        let mut i = 0;
        while i + 1 < points.len() {
            let j = (i + 1..points.len()).rev().find(|&j| self.visible(points[i], points[j], inflation)).unwrap_or(i + 1);
            out.push(points[j]);
            i = j;
        }
        out
    }
}

/// `corners` resampled: points every `spacing` along each segment, each corner kept, the
/// first corner (the start) left out.
fn resample(corners: &[[f32; 2]], spacing: f32) -> Vec<[f32; 2]> {
    let mut out = Vec::new();
    for w in corners.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let k = (len / spacing).ceil().max(1.0) as usize;
        out.extend((1..=k).map(|i| {
            let t = i as f32 / k as f32;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::ObstacleSpec;

    fn wall_layout() -> Layout {
        // A 10 m room split by a wall along x = 0 from y = −5 to y = 2: the way round is the
        // gap at the top.
        Layout {
            room_size: 10.0,
            obstacles: vec![ObstacleSpec::Box { center: [0.0, -1.5], half_extents: [0.15, 3.5], angle_deg: 0.0 }],
            robots: Vec::new(),
            machinery: Vec::new(),
            walkers: Vec::new(),
        }
    }

    #[test]
    fn a_path_goes_round_a_wall_keeping_its_clearance_and_an_open_room_is_a_straight_line() {
        let layout = wall_layout();
        let reward = RewardConfig::default();
        let p = Planner::new(&layout, &reward);
        let path = p.path([-2.0, -2.0], [2.0, -2.0]).expect("a way round");
        assert_eq!(*path.last().expect("goal"), [2.0, -2.0]);
        assert!(path.iter().any(|w| w[1] > 2.0), "it goes through the gap above the wall: {path:?}");
        let world = layout.world();
        for w in &path {
            assert!(world.clearance(&Point2::new(w[0], w[1])) >= reward.eta_c, "{w:?} too close");
        }
        for s in path.windows(2) {
            assert!(((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt() <= SPACING_M + 1e-4);
        }
        // Deterministic.
        assert_eq!(p.path([-2.0, -2.0], [2.0, -2.0]), Some(path));
        // Nothing in the way: one straight line, resampled.
        let open = Layout { obstacles: Vec::new(), ..wall_layout() };
        let straight = Planner::new(&open, &reward).path([-2.0, 0.0], [2.0, 0.0]).expect("a path");
        assert!(straight.iter().all(|w| w[1].abs() < 1e-5), "{straight:?}");
        assert_eq!(straight.len(), 16);
        // A goal walled in has no path.
        let closed = Layout { obstacles: vec![ObstacleSpec::Box { center: [0.0, 0.0], half_extents: [0.15, 5.0], angle_deg: 0.0 }], ..wall_layout() };
        assert_eq!(Planner::new(&closed, &reward).path([-2.0, 0.0], [2.0, 0.0]), None);
    }
}
