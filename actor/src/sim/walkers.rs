//! Walkers: pedestrians that walk from goal to goal and avoid each other with ORCA.
//!
//! Each walker is a disc (radius about 0.25 m) with a preferred speed; it heads for its next
//! goal and, on arriving, takes the next one of its list (a random layout draws a dozen, one
//! after the other, so the goal is in effect redrawn on arrival). Every step each walker asks
//! ORCA (the `dodgy_2d` crate, a port of RVO2; van den Berg et al. 2011) for the velocity
//! nearest its preferred one that avoids the other walkers, the machinery, the walls and the
//! obstacles for the next seconds. A walker that `sees_robots` also treats the robots as ORCA
//! agents, taking all of the avoiding on itself (robots do not run ORCA); one that does not
//! walks as if they were not there (CrowdNav's "invisible robot" setting), so avoiding it is
//! the robots' job. Walkers move holonomically: their heading is the direction they walk.

use super::world::{ObstacleSpec, World};
use dodgy_2d::{Agent, AvoidanceOptions, Obstacle as OrcaObstacle, Vec2};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// A walker is at its goal within this distance, metres.
const ARRIVED_M: f32 = 0.2;
/// ORCA looks this far ahead for other agents, seconds.
const TIME_HORIZON_S: f32 = 2.0;
/// ORCA looks this far ahead for walls and obstacles, seconds.
const OBSTACLE_HORIZON_S: f32 = 1.0;
/// Sides of the polygon a cylinder is to ORCA (its circumscribed polygon).
const CYLINDER_SIDES: usize = 8;
/// Agents farther than this are left out of a walker's ORCA problem, metres.
const NEIGHBOUR_RANGE_M: f32 = 4.0;
/// A walker whose ORCA velocity is below this share of its preferred one is blocked ...
const BLOCKED_SHARE: f32 = 0.3;
/// ... and asks again with its preferred velocity turned this far to its right, radians.
const SIDESTEP_RAD: f32 = 0.7;

fn default_radius() -> f32 {
    0.25
}

fn default_sees_robots() -> bool {
    true
}

/// A walker as a scenario file or a random layout describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkerSpec {
    /// Start `[x, y]`, metres.
    pub start: [f32; 2],
    /// Goals `[x, y]` in the order walked; after the last it starts over at the first.
    pub goals: Vec<[f32; 2]>,
    /// Preferred walking speed, m/s.
    pub speed: f32,
    /// Whether it avoids the robots (ORCA with the robots as agents) or ignores them.
    #[serde(default = "default_sees_robots")]
    pub sees_robots: bool,
    /// Radius of its disc, metres.
    #[serde(default = "default_radius")]
    pub radius: f32,
}

/// A walker in a running episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Walker {
    /// What it is.
    pub spec: WalkerSpec,
    /// Where it is.
    pub position: Point2<f32>,
    /// Its velocity of the last step, m/s.
    pub velocity: Vector2<f32>,
    /// The direction it walks (kept while it stands), radians.
    pub heading: f32,
    /// Its turn rate over the last step, rad/s.
    pub omega: f32,
    /// Index of the goal it walks to.
    goal: usize,
}

/// Another agent a walker may have to avoid: its disc and velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mover {
    /// Centre.
    pub position: Point2<f32>,
    /// Velocity, m/s.
    pub velocity: Vector2<f32>,
    /// Radius of a disc that contains it.
    pub radius: f32,
}

impl Walker {
    /// The walker at its start, facing its first goal.
    pub fn new(spec: WalkerSpec) -> Self {
        let position = Point2::from(spec.start);
        let to = Point2::from(spec.goals[0]) - position;
        Self { heading: to.y.atan2(to.x), velocity: Vector2::zeros(), omega: 0.0, goal: 0, position, spec }
    }

    /// The goal it walks to.
    pub fn goal(&self) -> Point2<f32> {
        Point2::from(self.spec.goals[self.goal])
    }

    fn agent(&self) -> Agent {
        Agent { position: v2(self.position.coords), velocity: v2(self.velocity), radius: self.spec.radius, avoidance_responsibility: 1.0 }
    }

    /// The velocity it would like: toward its goal at its speed, slowing in the last metre.
    fn preferred_velocity(&self) -> Vector2<f32> {
        let to = self.goal() - self.position;
        let d = to.norm();
        if d < 1e-6 { Vector2::zeros() } else { to * (self.spec.speed * d.min(1.0) / d) }
    }
}

/// A nalgebra vector as ORCA's (glam) vector.
pub fn v2(v: Vector2<f32>) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// The room's walls and obstacles as ORCA sees them.
#[derive(Clone, Debug)]
pub struct OrcaWorld {
    /// The room: a clockwise polygon, which keeps agents in.
    walls: OrcaObstacle,
    /// Each obstacle as a closed counter-clockwise polygon (cylinders as their circumscribed
    /// octagon), with the centre and radius of a circle that contains it.
    obstacles: Vec<(OrcaObstacle, Point2<f32>, f32)>,
}

impl Default for OrcaWorld {
    fn default() -> Self {
        Self { walls: OrcaObstacle::Closed { vertices: Vec::new() }, obstacles: Vec::new() }
    }
}

impl OrcaWorld {
    /// The walls and the obstacles ORCA must consider for an agent at `p` that can cover
    /// `reach` metres within the obstacle horizon (the others cannot constrain it).
    pub fn near(&self, p: &Point2<f32>, reach: f32) -> Vec<Cow<'_, OrcaObstacle>> {
        let mut out = vec![Cow::Borrowed(&self.walls)];
        out.extend(self.obstacles.iter().filter(|(_, c, r)| (c - p).norm() < r + reach).map(|(o, _, _)| Cow::Borrowed(o)));
        out
    }
}

/// The room's walls and obstacles as ORCA sees them: each obstacle a closed counter-clockwise
/// polygon (cylinders as their circumscribed octagon), the room a clockwise one that keeps
/// walkers in.
pub fn orca_obstacles(world: &World) -> OrcaWorld {
    let h = world.half;
    let walls = OrcaObstacle::Closed { vertices: vec![Vec2::new(-h, -h), Vec2::new(-h, h), Vec2::new(h, h), Vec2::new(h, -h)] };
    let mut out = Vec::with_capacity(world.obstacles.len());
    for o in &world.obstacles {
        let vertices = match *o.spec() {
            ObstacleSpec::Box { center, half_extents, angle_deg } => {
                let (s, c) = angle_deg.to_radians().sin_cos();
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(a, b): &(f32, f32)| {
                        let (x, y) = (a * half_extents[0], b * half_extents[1]);
                        Vec2::new(center[0] + c * x - s * y, center[1] + s * x + c * y)
                    })
                    .collect()
            }
            ObstacleSpec::Cylinder { center, radius } => {
                let r = radius / (std::f32::consts::PI / CYLINDER_SIDES as f32).cos();
                (0..CYLINDER_SIDES)
                    .map(|k| {
                        let (s, c) = (k as f32 * std::f32::consts::TAU / CYLINDER_SIDES as f32).sin_cos();
                        Vec2::new(center[0] + r * c, center[1] + r * s)
                    })
                    .collect()
            }
        };
        let bound = o.bounding_radius() / (std::f32::consts::PI / CYLINDER_SIDES as f32).cos();
        out.push((OrcaObstacle::Closed { vertices }, o.center(), bound));
    }
    OrcaWorld { walls, obstacles: out }
}

/// Advances every walker by `dt` seconds: ORCA velocities computed from the positions and
/// velocities at the start of the step (so the order of walkers does not matter), then each
/// walker moves, and takes its next goal on arrival.
pub fn step(walkers: &mut [Walker], robots: &[Mover], machines: &[Mover], world: &OrcaWorld, dt: f32) {
    let agents: Vec<Agent> = walkers.iter().map(Walker::agent).collect();
    // Robots and machinery do not take part in ORCA: the walkers do all of the avoiding.
    let passive = |m: &Mover| Agent { position: v2(m.position.coords), velocity: v2(m.velocity), radius: m.radius, avoidance_responsibility: 0.0 };
    let machines: Vec<Agent> = machines.iter().map(passive).collect();
    let robots: Vec<Agent> = robots.iter().map(passive).collect();
    let near = |a: &Agent, b: &Agent| (a.position - b.position).length() < NEIGHBOUR_RANGE_M + a.radius + b.radius;
    let new_velocities: Vec<Vector2<f32>> = walkers
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let me = &agents[i];
            let mut neighbours: Vec<Cow<'_, Agent>> = Vec::with_capacity(agents.len() + machines.len() + robots.len());
            neighbours.extend(agents.iter().enumerate().filter(|&(j, a)| j != i && near(me, a)).map(|(_, a)| Cow::Borrowed(a)));
            neighbours.extend(machines.iter().filter(|a| near(me, a)).map(Cow::Borrowed));
            if w.spec.sees_robots {
                neighbours.extend(robots.iter().filter(|a| near(me, a)).map(Cow::Borrowed));
            }
            let options = AvoidanceOptions { obstacle_margin: w.spec.radius, time_horizon: TIME_HORIZON_S, obstacle_time_horizon: OBSTACLE_HORIZON_S };
            let obstacles = world.near(&w.position, w.spec.speed * OBSTACLE_HORIZON_S + w.spec.radius + 0.5);
            let orca = |pref: Vector2<f32>| {
                let v = me.compute_avoiding_velocity(&neighbours, &obstacles, v2(pref), w.spec.speed, dt, &options);
                Vector2::new(v.x, v.y)
            };
            let pref = w.preferred_velocity();
            let mut v = orca(pref);
            // ORCA stalls in exact symmetry (someone standing dead ahead): a blocked walker
            // steps aside to its right, as people do, and goes on from there.
            if v.norm() < BLOCKED_SHARE * pref.norm() {
                v = orca(nalgebra::Rotation2::new(-SIDESTEP_RAD) * pref);
            }
            if v.iter().all(|c| c.is_finite()) { v } else { Vector2::zeros() }
        })
        .collect();
    for (w, v) in walkers.iter_mut().zip(new_velocities) {
        w.position += v * dt;
        let heading = if v.norm() > 1e-3 { v.y.atan2(v.x) } else { w.heading };
        w.omega = super::robot::wrap_angle(heading - w.heading) / dt;
        (w.heading, w.velocity) = (heading, v);
        if (w.goal() - w.position).norm() < ARRIVED_M {
            w.goal = (w.goal + 1) % w.spec.goals.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walker(start: [f32; 2], goal: [f32; 2]) -> Walker {
        Walker::new(WalkerSpec { start, goals: vec![goal, start], speed: 1.0, sees_robots: true, radius: 0.25 })
    }

    fn min_gap(walkers: &[Walker]) -> f32 {
        let mut m = f32::MAX;
        for i in 0..walkers.len() {
            for j in i + 1..walkers.len() {
                m = m.min((walkers[i].position - walkers[j].position).norm() - 0.5);
            }
        }
        m
    }

    #[test]
    fn walkers_reach_their_goals_and_turn_back() {
        let world = World::new(10.0);
        let obstacles = orca_obstacles(&world);
        let mut w = vec![walker([-3.0, 0.0], [3.0, 0.0])];
        let mut reached = false;
        for _ in 0..200 {
            step(&mut w, &[], &[], &obstacles, 0.1);
            assert!(w[0].velocity.norm() <= 1.0 + 1e-4, "never above its speed");
            reached |= (w[0].position - Point2::new(3.0, 0.0)).norm() < ARRIVED_M;
        }
        assert!(reached, "got to its goal");
        assert_eq!(w[0].goal(), Point2::new(-3.0, 0.0), "and took the next one");
    }

    #[test]
    fn walkers_meeting_head_on_pass_each_other_without_touching() {
        let world = World::new(10.0);
        let obstacles = orca_obstacles(&world);
        let mut w = vec![walker([-3.0, 0.0], [3.0, 0.0]), walker([3.0, 0.1], [-3.0, 0.0]), walker([0.0, -3.2], [0.0, 3.0]), walker([0.1, 3.3], [0.0, -3.0])];
        let mut gap = f32::MAX;
        let mut across = [false; 4];
        for _ in 0..150 {
            step(&mut w, &[], &[], &obstacles, 0.1);
            gap = gap.min(min_gap(&w));
            for (a, x) in across.iter_mut().zip(&w) {
                *a |= x.goal != 0;
            }
        }
        assert!(gap > -0.02, "ORCA keeps four crossing walkers apart: closest gap {gap} m");
        assert_eq!(across, [true; 4], "and every one got across to its goal");
    }

    #[test]
    fn a_walker_that_sees_robots_steps_aside_and_one_that_does_not_walks_into_it() {
        let world = World::new(10.0);
        let obstacles = orca_obstacles(&world);
        let robot = Mover { position: Point2::new(0.0, 0.0), velocity: Vector2::zeros(), radius: 0.2 };
        for sees in [true, false] {
            let mut w = vec![walker([-3.0, 0.0], [3.0, 0.0])];
            w[0].spec.sees_robots = sees;
            let mut closest = f32::MAX;
            for _ in 0..80 {
                step(&mut w, &[robot], &[], &obstacles, 0.1);
                closest = closest.min((w[0].position - robot.position).norm());
            }
            if sees {
                assert!(closest > 0.43, "kept clear of the robot: {closest}");
            } else {
                assert!(closest < 0.1, "walked through where the robot is: {closest}");
            }
        }
    }

    #[test]
    fn walkers_stay_inside_the_room_and_out_of_obstacles() {
        let mut world = World::new(6.0);
        world.obstacles.push(super::super::world::Obstacle::new(ObstacleSpec::Box { center: [0.0, 0.0], half_extents: [0.5, 1.5], angle_deg: 20.0 }));
        world.obstacles.push(super::super::world::Obstacle::new(ObstacleSpec::Cylinder { center: [0.0, 2.2], radius: 0.4 }));
        let obstacles = orca_obstacles(&world);
        let mut w = vec![walker([-2.5, 0.0], [2.5, 0.2]), walker([2.5, -0.3], [-2.5, 0.0])];
        for _ in 0..400 {
            step(&mut w, &[], &[], &obstacles, 0.1);
            for x in &w {
                let clear = world.clearance(&x.position) - x.spec.radius;
                assert!(clear > -0.03, "a walker overlaps a wall or obstacle by {clear} m at {:?}", x.position);
            }
        }
    }
}
