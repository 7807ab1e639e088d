//! The layout of an episode: obstacles, robot starts and goals. Training draws a random one
//! every episode; an evaluation scenario gives a fixed one.

use super::robot::Pose;
use super::world::{Obstacle, ObstacleSpec, World};
use nalgebra::Point2;
use yana_shared::config::SimConfig;
use yana_shared::rng::Rng;

/// A goal is never drawn closer to its start than this many goal thresholds, so that no
/// episode is won by standing still.
const MIN_GOAL_DISTANCE_IN_THRESHOLDS: f32 = 2.0;
/// Draws of a whole layout before giving up.
const LAYOUT_ATTEMPTS: usize = 1000;
/// Draws of one start or goal within a layout before redrawing the obstacles.
const POINT_ATTEMPTS: usize = 200;

/// One robot's start pose and goal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spawn {
    /// Start pose.
    pub start: Pose,
    /// Goal position.
    pub goal: Point2<f32>,
}

/// Everything an episode starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Side of the square room in metres.
    pub room_size: f32,
    /// The obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// The robots, one spawn each.
    pub robots: Vec<Spawn>,
}

impl Layout {
    /// The room with its obstacles, ready for queries.
    pub fn world(&self) -> World {
        let mut w = World::new(self.room_size);
        w.obstacles = self.obstacles.iter().copied().map(Obstacle::new).collect();
        w
    }
}

/// No layout satisfying the clearances could be drawn: the room is too crowded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("could not place {robots} robots with their goals among {obstacles} obstacles in {attempts} attempts; lower sim.robots, sim.boxes, sim.cylinders or the clearances")]
pub struct LayoutError {
    /// Robots requested.
    pub robots: usize,
    /// Obstacles requested.
    pub obstacles: usize,
    /// Layouts tried.
    pub attempts: usize,
}

fn random_obstacle(sim: &SimConfig, rng: &mut Rng, is_box: bool) -> ObstacleSpec {
    let h = sim.room_size / 2.0;
    let center = [rng.range(-h, h), rng.range(-h, h)];
    if is_box {
        let [lo, hi] = sim.box_half_extent;
        ObstacleSpec::Box {
            center,
            half_extents: [rng.range(lo, hi), rng.range(lo, hi)],
            angle_deg: rng.range(0.0, 180.0),
        }
    } else {
        let [lo, hi] = sim.cylinder_radius;
        ObstacleSpec::Cylinder { center, radius: rng.range(lo, hi) }
    }
}

/// Draws a random layout: obstacles anywhere in the room, then starts with
/// `sim.start_clearance` of free space and `sim.agent_spacing` between robots, then goals at
/// most `max_goal_distance` from their starts with `sim.goal_clearance` of free space, apart
/// from each other and from the other robots' starts. The robot count is `sim.robots`, or with
/// `sim.robots_min` drawn uniformly from `robots_min..=robots` once per layout. Deterministic in
/// `rng`.
pub fn random_layout(sim: &SimConfig, max_goal_distance: f32, rng: &mut Rng) -> Result<Layout, LayoutError> {
    let robots = match sim.robot_counts() {
        (lo, hi) if lo < hi => lo + rng.below(hi - lo + 1),
        (_, hi) => hi,
    };
    let h = sim.room_size / 2.0;
    let min_goal = (MIN_GOAL_DISTANCE_IN_THRESHOLDS * sim.goal_threshold).min(max_goal_distance);
    'layout: for _ in 0..LAYOUT_ATTEMPTS {
        let obstacles: Vec<_> = (0..sim.boxes + sim.cylinders)
            .map(|i| random_obstacle(sim, rng, i < sim.boxes))
            .collect();
        let mut layout = Layout { room_size: sim.room_size, obstacles, robots: Vec::with_capacity(robots) };
        let world = layout.world();
        let spaced = |p: &Point2<f32>, others: &[Point2<f32>]| {
            others.iter().all(|q| (p - q).norm() >= sim.agent_spacing)
        };
        let mut starts: Vec<Pose> = Vec::with_capacity(robots);
        for _ in 0..robots {
            let found = (0..POINT_ATTEMPTS).find_map(|_| {
                let p = Point2::new(rng.range(-h, h), rng.range(-h, h));
                let heading = rng.range(-std::f32::consts::PI, std::f32::consts::PI);
                (world.clearance(&p) >= sim.start_clearance
                    && spaced(&p, &starts.iter().map(Pose::position).collect::<Vec<_>>()))
                .then_some(Pose { x: p.x, y: p.y, heading })
            });
            match found {
                Some(s) => starts.push(s),
                None => continue 'layout,
            }
        }
        for (i, start) in starts.iter().enumerate() {
            let found = (0..POINT_ATTEMPTS).find_map(|_| {
                let r = rng.range(min_goal, max_goal_distance);
                let (s, c) = rng.range(-std::f32::consts::PI, std::f32::consts::PI).sin_cos();
                let g = Point2::new(start.x + r * c, start.y + r * s);
                let others: Vec<_> = starts
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, p)| p.position())
                    .chain(layout.robots.iter().map(|s| s.goal))
                    .collect();
                (world.clearance(&g) >= sim.goal_clearance && spaced(&g, &others))
                .then_some(g)
            });
            match found {
                Some(goal) => layout.robots.push(Spawn { start: *start, goal }),
                None => continue 'layout,
            }
        }
        return Ok(layout);
    }
    Err(LayoutError { robots, obstacles: sim.boxes + sim.cylinders, attempts: LAYOUT_ATTEMPTS })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_obstacles_never_overlap_starts_or_goals() {
        let sim = SimConfig { robots: 4, ..SimConfig::default() };
        for seed in 0..500 {
            let mut rng = Rng::new(seed);
            let max_goal = 1.5 + (seed % 31) as f32 * 0.1;
            let l = random_layout(&sim, max_goal, &mut rng).expect("default room is not crowded");
            let w = l.world();
            assert_eq!(l.robots.len(), 4);
            for (i, s) in l.robots.iter().enumerate() {
                let p = s.start.position();
                assert!(w.clearance(&p) >= sim.start_clearance, "seed {seed}: start {i} too close");
                assert!(w.clearance(&s.goal) >= sim.goal_clearance, "seed {seed}: goal {i} too close");
                let d = (s.goal - p).norm();
                assert!(d <= max_goal + 1e-4 && d >= 0.6 - 1e-4, "seed {seed}: goal distance {d}");
                for (j, o) in l.robots.iter().enumerate().filter(|&(j, _)| j != i) {
                    assert!((o.start.position() - p).norm() >= sim.agent_spacing, "seed {seed}: starts {i},{j}");
                    assert!((o.goal - s.goal).norm() >= sim.agent_spacing, "seed {seed}: goals {i},{j}");
                    assert!((o.start.position() - s.goal).norm() >= sim.agent_spacing, "seed {seed}: goal {i} on start {j}");
                }
            }
        }
    }

    #[test]
    fn robots_min_draws_every_count_in_its_range_and_nothing_else() {
        let sim = SimConfig { robots: 4, robots_min: Some(2), ..SimConfig::default() };
        let mut seen = [0usize; 5];
        for seed in 0..600 {
            let l = random_layout(&sim, 4.5, &mut Rng::new(seed)).expect("layout");
            assert_eq!(random_layout(&sim, 4.5, &mut Rng::new(seed)).expect("layout"), l, "deterministic in the seed");
            seen[l.robots.len()] += 1;
        }
        assert_eq!((seen[0], seen[1]), (0, 0), "{seen:?}");
        for n in 2..=4 {
            assert!((150..=250).contains(&seen[n]), "each of 2, 3, 4 about a third of 600: {seen:?}");
        }
    }

    #[test]
    fn an_impossible_room_is_an_error_not_a_hang() {
        let sim = SimConfig { robots: 8, room_size: 3.0, box_half_extent: [0.2, 0.3], cylinder_radius: [0.2, 0.3], ..SimConfig::default() };
        assert!(random_layout(&sim, 1.5, &mut Rng::new(1)).is_err());
    }
}
