//! The layout of an episode: obstacles, robot starts and goals. Training draws a random one
//! every episode; an evaluation scenario gives a fixed one.

use super::machinery::{Footprint, MachinerySpec, RouteMode};
use super::robot::Pose;
use super::walkers::WalkerSpec;
use super::world::{Obstacle, ObstacleSpec, World};
use nalgebra::Point2;
use std::f32::consts::PI;
use yana_shared::config::{SimConfig, StrangersConfig};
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
    /// The machinery (none in the paper's scenes).
    pub machinery: Vec<MachinerySpec>,
    /// The walkers (none in the paper's scenes).
    pub walkers: Vec<WalkerSpec>,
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

/// Draws a random layout: obstacles anywhere in the room, then robots placed freely (the
/// paper's episodes) or, with probability `sim.encounter_rate`, on an encounter (see
/// [`encounter_spawns`]). Free placement: starts with `sim.start_clearance` of free space and
/// `sim.agent_spacing` between robots, then goals at most `max_goal_distance` from their starts
/// with `sim.goal_clearance` of free space, apart from each other and from the other robots'
/// starts. The robot count is `sim.robots`, or with `sim.robots_min` drawn uniformly from
/// `robots_min..=robots` once per layout. Deterministic in `rng`; with `encounter_rate` 0 (the
/// default) no draw is spent on the choice, so the stream is the one earlier runs used.
pub fn random_layout(sim: &SimConfig, max_goal_distance: f32, rng: &mut Rng) -> Result<Layout, LayoutError> {
    let robots = match sim.robot_counts() {
        (lo, hi) if lo < hi => lo + rng.below(hi - lo + 1),
        (_, hi) => hi,
    };
    let encounter = sim.encounter_rate > 0.0 && rng.uniform() < f64::from(sim.encounter_rate);
    let min_goal = (MIN_GOAL_DISTANCE_IN_THRESHOLDS * sim.goal_threshold).min(max_goal_distance);
    for _ in 0..LAYOUT_ATTEMPTS {
        let obstacles: Vec<_> = (0..sim.boxes + sim.cylinders)
            .map(|i| random_obstacle(sim, rng, i < sim.boxes))
            .collect();
        let mut layout = Layout { room_size: sim.room_size, obstacles, robots: Vec::new(), machinery: Vec::new(), walkers: Vec::new() };
        let world = layout.world();
        let spawns = if encounter {
            encounter_spawns(sim, &world, robots, max_goal_distance, rng)
        } else {
            free_spawns(sim, &world, robots, min_goal, max_goal_distance, rng)
        };
        if let Some(spawns) = spawns {
            layout.robots = spawns;
            return Ok(layout);
        }
    }
    Err(LayoutError { robots, obstacles: sim.boxes + sim.cylinders, attempts: LAYOUT_ATTEMPTS })
}

/// Goals drawn for a random walker: it takes the next on arriving at one, so in effect its
/// goal is redrawn on arrival (a 500-step episode at the fastest walker's pace needs fewer).
const WALKER_GOALS: usize = 12;
/// Free space a walker's start and goals keep from walls and obstacles beyond its radius, m.
const WALKER_CLEARANCE: f32 = 0.1;
/// Free space a machine's route keeps from walls and obstacles beyond its footprint, m.
const MACHINE_CLEARANCE: f32 = 0.1;
/// Extra distance between a machine's or walker's start and any robot's start, beyond their
/// radii, metres: nobody starts in or right next to a collision.
const STRANGER_START_GAP: f32 = 0.6;

/// A random episode as `sim` and `strangers` ask, goals at most `max_goal_distance` from their
/// starts: with probability `strangers.crowd_episodes` the crowd suite's
/// ([`super::crowd::crowd_layout`]: the scene's robot count, `strangers.crowd_walker_range()` walkers,
/// circle or square crossing at even odds), else a room of [`random_layout`] with
/// [`random_strangers`]. The crowd's draws are made only when the share is above 0, so that
/// every other config's episodes stay draw for draw. What training scenes and the episodes
/// drawn like them (in-training evaluation, validation) are.
pub fn random_episode(sim: &SimConfig, strangers: &StrangersConfig, max_goal_distance: f32, rng: &mut Rng) -> Result<Layout, LayoutError> {
    use super::crowd::{Crossing, crowd_layout};
    if strangers.crowd_episodes > 0.0 && rng.range(0.0, 1.0) < strangers.crowd_episodes {
        let (lo, hi) = sim.robot_counts();
        let robots = lo + rng.below(hi - lo + 1);
        let [wl, wh] = strangers.crowd_walker_range();
        let walkers = wl + rng.below(wh - wl + 1);
        let crossing = if rng.range(0.0, 1.0) < 0.5 { Crossing::Circle } else { Crossing::Square };
        return Ok(crowd_layout(sim.room_size, robots, walkers, crossing, rng));
    }
    let mut layout = random_layout(sim, max_goal_distance, rng)?;
    random_strangers(sim, strangers, &mut layout, rng);
    Ok(layout)
}

/// Draws the episode's machinery and walkers into `layout` (after its robots, from the same
/// generator), as `cfg` asks: counts uniform in their ranges; each machine a back-and-forth
/// route of `machinery_waypoints` points whose segments clear every obstacle and wall, at a
/// speed and stop time drawn in their ranges; each walker a start and [`WALKER_GOALS`] goals in
/// free space, a preferred speed drawn in its range, and whether it sees robots with
/// probability `walkers_see_robots`. A stranger that cannot be placed in `POINT_ATTEMPTS` draws
/// is left out. Draws nothing, so the layouts stay the paper's, when `cfg` asks for none.
pub fn random_strangers(sim: &SimConfig, cfg: &StrangersConfig, layout: &mut Layout, rng: &mut Rng) {
    if !cfg.any() {
        return;
    }
    let count = |[lo, hi]: [usize; 2], rng: &mut Rng| lo + rng.below(hi - lo + 1);
    let (machines, walkers) = (count(cfg.machinery, rng), count(cfg.walkers, rng));
    let world = layout.world();
    let h = sim.room_size / 2.0;
    let robot_starts: Vec<Point2<f32>> = layout.robots.iter().map(|s| s.start.position()).collect();
    let footprint = Footprint::Box { length: cfg.machinery_size[0], width: cfg.machinery_size[1] };
    let bound = footprint.bounding_radius();
    let clear_segment = |a: Point2<f32>, b: Point2<f32>| {
        let steps = ((b - a).norm() / 0.1).ceil().max(1.0) as usize;
        (0..=steps).all(|k| world.clearance(&(a + (b - a) * (k as f32 / steps as f32))) >= bound + MACHINE_CLEARANCE)
    };
    for _ in 0..machines {
        let route = (0..POINT_ATTEMPTS).find_map(|_| {
            let mut route: Vec<Point2<f32>> = Vec::with_capacity(cfg.machinery_waypoints);
            for _ in 0..cfg.machinery_waypoints {
                let p = Point2::new(rng.range(-h, h), rng.range(-h, h));
                let ok = route.last().is_none_or(|&q| (p - q).norm() >= 2.0 * bound && clear_segment(q, p)) && world.clearance(&p) >= bound + MACHINE_CLEARANCE;
                if !ok {
                    return None;
                }
                route.push(p);
            }
            let start_gap = bound + sim.robot_radius + STRANGER_START_GAP;
            robot_starts.iter().all(|s| (s - route[0]).norm() >= start_gap).then_some(route)
        });
        let Some(route) = route else { continue };
        layout.machinery.push(MachinerySpec {
            route: route.iter().map(|p| [p.x, p.y]).collect(),
            mode: RouteMode::BackAndForth,
            speed: rng.range(cfg.machinery_speed[0], cfg.machinery_speed[1]),
            omega_max: cfg.machinery_omega_max,
            footprint,
            wait_s: rng.range(cfg.machinery_wait_s[0], cfg.machinery_wait_s[1]),
        });
    }
    let r = cfg.walker_radius;
    let machine_starts: Vec<Point2<f32>> = layout.machinery.iter().map(|m| Point2::from(m.route[0])).collect();
    let mut walker_starts: Vec<Point2<f32>> = Vec::new();
    for _ in 0..walkers {
        let free = |p: &Point2<f32>| world.clearance(p) >= r + WALKER_CLEARANCE;
        let start = (0..POINT_ATTEMPTS).find_map(|_| {
            let p = Point2::new(rng.range(-h, h), rng.range(-h, h));
            let apart = robot_starts.iter().all(|s| (s - p).norm() >= r + sim.robot_radius + STRANGER_START_GAP)
                && machine_starts.iter().all(|s| (s - p).norm() >= r + bound + STRANGER_START_GAP)
                && walker_starts.iter().all(|s| (s - p).norm() >= 2.0 * r + STRANGER_START_GAP);
            (free(&p) && apart).then_some(p)
        });
        let Some(start) = start else { continue };
        let goals: Option<Vec<[f32; 2]>> = (0..WALKER_GOALS)
            .map(|_| {
                (0..POINT_ATTEMPTS).find_map(|_| {
                    let p = Point2::new(rng.range(-h, h), rng.range(-h, h));
                    free(&p).then_some([p.x, p.y])
                })
            })
            .collect();
        let Some(goals) = goals else { continue };
        walker_starts.push(start);
        layout.walkers.push(WalkerSpec {
            start: [start.x, start.y],
            goals,
            speed: rng.range(cfg.walker_speed[0], cfg.walker_speed[1]),
            sees_robots: rng.uniform() < f64::from(cfg.walkers_see_robots),
            radius: r,
        });
    }
}

/// Whether `p` keeps `sim.agent_spacing` from every point of `others`.
fn spaced(sim: &SimConfig, p: &Point2<f32>, others: impl IntoIterator<Item = Point2<f32>>) -> bool {
    others.into_iter().all(|q| (p - q).norm() >= sim.agent_spacing)
}

/// The paper's placement: starts anywhere with a random heading, each goal in a random
/// direction from its start. `None` when some point cannot be placed in `POINT_ATTEMPTS`.
fn free_spawns(
    sim: &SimConfig,
    world: &World,
    robots: usize,
    min_goal: f32,
    max_goal: f32,
    rng: &mut Rng,
) -> Option<Vec<Spawn>> {
    let h = sim.room_size / 2.0;
    let mut starts: Vec<Pose> = Vec::with_capacity(robots);
    for _ in 0..robots {
        let start = (0..POINT_ATTEMPTS).find_map(|_| {
            let p = Point2::new(rng.range(-h, h), rng.range(-h, h));
            let heading = rng.range(-PI, PI);
            (world.clearance(&p) >= sim.start_clearance && spaced(sim, &p, starts.iter().map(Pose::position)))
                .then_some(Pose { x: p.x, y: p.y, heading })
        })?;
        starts.push(start);
    }
    let mut spawns: Vec<Spawn> = Vec::with_capacity(robots);
    for (i, start) in starts.iter().enumerate() {
        let goal = (0..POINT_ATTEMPTS).find_map(|_| {
            let r = rng.range(min_goal, max_goal);
            let (s, c) = rng.range(-PI, PI).sin_cos();
            let g = Point2::new(start.x + r * c, start.y + r * s);
            let others = starts.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, p)| p.position());
            (world.clearance(&g) >= sim.goal_clearance && spaced(sim, &g, others.chain(spawns.iter().map(|s| s.goal))))
                .then_some(g)
        })?;
        spawns.push(Spawn { start: *start, goal });
    }
    Some(spawns)
}

/// The meeting point of an encounter keeps this far from the walls, metres.
const ENCOUNTER_WALL_MARGIN: f32 = 1.5;
/// Shortest approach to the meeting point, and shortest way on past it, metres.
const ENCOUNTER_MIN_LEG: f32 = 0.5;
/// A start heading is off the straight line to the goal by at most this, radians (30°).
const ENCOUNTER_HEADING_SPREAD: f32 = PI / 6.0;
/// Share of encounters that are synchronised: every robot's approach is one common distance
/// times a factor in `1 ± ENCOUNTER_SYNC_SPREAD`, so that they reach the meeting point
/// together, the near-symmetric standoffs (*yield*, *head-on*) that need a convention of who
/// gives way. The others draw their approaches apart.
const ENCOUNTER_SYNC_SHARE: f64 = 0.5;
/// Spread of a synchronised encounter's approaches around their common distance.
const ENCOUNTER_SYNC_SPREAD: f32 = 0.2;
/// Slack on the ring diameter of [`encounter_min_path`], so that random directions fit.
const ENCOUNTER_RING_SLACK: f32 = 1.25;

/// The shortest path limit an encounter of `robots` can be drawn with: `2 · robots` starts and
/// goals around the meeting point, `sim.agent_spacing` apart, need a ring of at least this
/// diameter (times `ENCOUNTER_RING_SLACK`). Early in the curriculum, when the goal distance
/// limit is below it, encounters use it instead.
pub fn encounter_min_path(sim: &SimConfig, robots: usize) -> f32 {
    let points = 2 * robots.max(1);
    ENCOUNTER_RING_SLACK * sim.agent_spacing / (PI / points as f32).sin()
}

/// Not in the paper: an encounter, where every robot's straight path to its goal runs through
/// one meeting point. The paper's free placement rarely puts two robots on crossing paths at
/// close range, which is what the head-on, crossing and *yield* scenarios test.
///
/// The meeting point is drawn in the room, at least `ENCOUNTER_WALL_MARGIN` from the walls.
/// With `limit = max(max_goal, encounter_min_path)`, each robot draws a direction, an approach
/// to the point in `[ENCOUNTER_MIN_LEG, limit − ENCOUNTER_MIN_LEG]`, a way on past it in
/// `[ENCOUNTER_MIN_LEG, limit − approach]`, and a heading within `ENCOUNTER_HEADING_SPREAD` of
/// its goal. In a share `ENCOUNTER_SYNC_SHARE` of encounters the approaches are one common
/// distance ± `ENCOUNTER_SYNC_SPREAD` (robots arrive together); in the others each is drawn on
/// its own, so robots arrive in turn, as in *yield*, where two cross near the point and two
/// arrive later. Clearances and spacing are
/// those of the free placement. `None` when some robot cannot be placed in `POINT_ATTEMPTS`.
pub fn encounter_spawns(sim: &SimConfig, world: &World, robots: usize, max_goal: f32, rng: &mut Rng) -> Option<Vec<Spawn>> {
    let m = (sim.room_size / 2.0 - ENCOUNTER_WALL_MARGIN).max(0.0);
    let meet = Point2::new(rng.range(-m, m), rng.range(-m, m));
    let limit = max_goal.max(encounter_min_path(sim, robots));
    let (lo, hi) = (ENCOUNTER_MIN_LEG, limit - ENCOUNTER_MIN_LEG);
    let common = (rng.uniform() < ENCOUNTER_SYNC_SHARE).then(|| {
        let (s_lo, s_hi) = (1.0 - ENCOUNTER_SYNC_SPREAD, 1.0 + ENCOUNTER_SYNC_SPREAD);
        rng.range(lo / s_lo, (hi / s_hi).max(lo / s_lo))
    });
    let mut spawns: Vec<Spawn> = Vec::with_capacity(robots);
    for _ in 0..robots {
        let spawn = (0..POINT_ATTEMPTS).find_map(|_| {
            let (s, c) = rng.range(-PI, PI).sin_cos();
            let dir = nalgebra::Vector2::new(c, s);
            let a = match common {
                Some(c) => c * rng.range(1.0 - ENCOUNTER_SYNC_SPREAD, 1.0 + ENCOUNTER_SYNC_SPREAD),
                None => rng.range(lo, hi),
            };
            let b = rng.range(ENCOUNTER_MIN_LEG, limit - a);
            let off = rng.range(-ENCOUNTER_HEADING_SPREAD, ENCOUNTER_HEADING_SPREAD);
            let heading = (s.atan2(c) + off + PI).rem_euclid(2.0 * PI) - PI;
            let (p, g) = (meet - a * dir, meet + b * dir);
            let starts = spawns.iter().map(|s| s.start.position());
            let ok = world.clearance(&p) >= sim.start_clearance
                && world.clearance(&g) >= sim.goal_clearance
                && spaced(sim, &p, starts.clone().chain(spawns.iter().map(|s| s.goal)))
                && spaced(sim, &g, starts.chain(spawns.iter().map(|s| s.goal)));
            ok.then_some(Spawn { start: Pose { x: p.x, y: p.y, heading }, goal: g })
        })?;
        spawns.push(spawn);
    }
    Some(spawns)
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

    /// The point where the straight paths of spawns `a` and `b` cross, if they are not parallel.
    fn crossing(a: &Spawn, b: &Spawn) -> Option<Point2<f32>> {
        let (p, r) = (a.start.position(), a.goal - a.start.position());
        let (q, s) = (b.start.position(), b.goal - b.start.position());
        let den = r.x * s.y - r.y * s.x;
        (den.abs() > 1e-3).then(|| p + r * (((q - p).x * s.y - (q - p).y * s.x) / den))
    }

    /// Whether all robots' straight paths run through the point where the first two cross
    /// (within 1 cm).
    fn is_encounter(l: &Layout) -> bool {
        let Some(m) = crossing(&l.robots[0], &l.robots[1]) else { return false };
        l.robots.iter().all(|s| {
            let (p, d) = (s.start.position(), s.goal - s.start.position());
            let t = (m - p).dot(&d) / d.norm_squared();
            (0.0..=1.0).contains(&t) && (p + d * t - m).norm() < 0.01
        })
    }

    #[test]
    fn encounters_cross_at_one_point_with_the_free_placements_clearances() {
        let sim = SimConfig { robots: 4, robots_min: Some(2), encounter_rate: 1.0, ..SimConfig::default() };
        for seed in 0..300 {
            let max_goal = 1.5 + (seed % 31) as f32 * 0.1;
            let l = random_layout(&sim, max_goal, &mut Rng::new(seed)).unwrap_or_else(|e| panic!("seed {seed}, max_goal {max_goal}: {e}"));
            assert_eq!(random_layout(&sim, max_goal, &mut Rng::new(seed)).expect("layout"), l, "deterministic in the seed");
            assert!(is_encounter(&l), "seed {seed}: {l:?}");
            let w = l.world();
            for (i, s) in l.robots.iter().enumerate() {
                let p = s.start.position();
                assert!(w.clearance(&p) >= sim.start_clearance && w.clearance(&s.goal) >= sim.goal_clearance, "seed {seed}");
                let path = s.goal - p;
                let limit = max_goal.max(encounter_min_path(&sim, l.robots.len()));
                assert!(path.norm() <= limit + 1e-4, "seed {seed}: path {} > {limit}", path.norm());
                let off = (s.start.heading - path.y.atan2(path.x) + PI).rem_euclid(2.0 * PI) - PI;
                assert!(off.abs() <= ENCOUNTER_HEADING_SPREAD + 1e-4, "seed {seed}: heading {off} off the goal");
                for o in l.robots.iter().take(i) {
                    for (x, y) in [(p, o.start.position()), (p, o.goal), (s.goal, o.start.position()), (s.goal, o.goal)] {
                        assert!((x - y).norm() >= sim.agent_spacing, "seed {seed}: robots {i} too close");
                    }
                }
            }
        }
    }

    #[test]
    fn about_half_of_the_encounters_are_synchronised() {
        let sim = SimConfig { robots: 4, encounter_rate: 1.0, ..SimConfig::default() };
        let (s_lo, s_hi) = (1.0 - ENCOUNTER_SYNC_SPREAD, 1.0 + ENCOUNTER_SYNC_SPREAD);
        let sync = (0..400)
            .filter(|&seed| {
                let l = random_layout(&sim, 4.5, &mut Rng::new(seed)).expect("layout");
                let m = crossing(&l.robots[0], &l.robots[1]).expect("an encounter's paths cross");
                let a: Vec<f32> = l.robots.iter().map(|s| (m - s.start.position()).norm()).collect();
                let (min, max) = a.iter().fold((f32::MAX, 0.0f32), |(lo, hi), &x| (lo.min(x), hi.max(x)));
                max / min <= s_hi / s_lo + 1e-3
            })
            .count();
        // Synchronised ones always pass; four independent approaches rarely fall that close.
        assert!((180..=300).contains(&sync), "about half of 400, plus a few independent: {sync}");
    }

    #[test]
    fn encounter_rate_sets_the_share_of_encounters() {
        let half = SimConfig { encounter_rate: 0.5, ..SimConfig::default() };
        let n = (0..400).filter(|&seed| is_encounter(&random_layout(&half, 4.5, &mut Rng::new(seed)).expect("layout"))).count();
        assert!((150..=250).contains(&n), "about half of 400 are encounters: {n}");
        let free = (0..400).filter(|&seed| is_encounter(&random_layout(&SimConfig::default(), 4.5, &mut Rng::new(seed)).expect("layout"))).count();
        assert!(free < 10, "the paper's free placement rarely makes three paths meet: {free}");
    }

    #[test]
    fn an_impossible_room_is_an_error_not_a_hang() {
        let sim = SimConfig { robots: 8, room_size: 3.0, box_half_extent: [0.2, 0.3], cylinder_radius: [0.2, 0.3], ..SimConfig::default() };
        assert!(random_layout(&sim, 1.5, &mut Rng::new(1)).is_err());
    }
}
