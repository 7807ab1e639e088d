//! The 180° lidar: 20 values, each the exact minimum range over its 9° sector.
//!
//! A real scan of hundreds of beams binned by minimum can still miss a thin cylinder between
//! two beams; a sampled simulation of it would miss it too. This lidar does not sample. For a
//! convex shape S and a sector W (a wedge of 9° < 180°, so convex too), the sector's reading is
//! `min |q − p|` over `q ∈ S ∩ W`. Distance to a point is convex, so either S's globally nearest
//! point lies inside W, and it is the minimum, or the minimum lies on W's boundary, i.e. on one
//! of the sector's two edge rays, where it is the ray's first hit. So each sector reading is the
//! minimum over every shape of (its nearest point, if that point lies in the sector) and (the
//! first hits of the sector's two edge rays). Every shape in yana is convex: boxes, cylinders,
//! robot discs and the four walls (each the half-plane beyond it). The result is what an
//! infinitely dense scan would report, with 21 ray casts per shape at most and usually far
//! fewer: rays outside a shape's angular extent are not cast at all.
//!
//! Index 0 is the rightmost sector (−90°..−81° from the heading), index 19 the leftmost
//! (81°..90°). Readings are capped at the range. A sensor inside a shape reads 0 everywhere.

use super::world::{Obstacle, World};
use nalgebra::{Point2, Vector2};
use parry2d::query::Ray;
use parry2d::query::details::ray_toi_with_ball;
use std::f32::consts::{FRAC_PI_2, PI, TAU};
use yana_shared::LIDAR_SECTORS;

const N: usize = LIDAR_SECTORS;
const SECTOR: f32 = PI / N as f32;

/// A disc seen by the lidar: another robot or a walker.
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    /// Centre.
    pub center: Point2<f32>,
    /// Radius.
    pub radius: f32,
}

struct Scan {
    origin: Point2<f32>,
    heading: f32,
    dirs: [Vector2<f32>; N + 1],
    out: [f32; N],
    range: f32,
}

impl Scan {
    /// Edge ray `j` (0..=N) hit something at distance `t`: it bounds sectors j−1 and j.
    fn ray_hit(&mut self, j: usize, t: f32) {
        if j > 0 {
            self.out[j - 1] = self.out[j - 1].min(t);
        }
        if j < N {
            self.out[j] = self.out[j].min(t);
        }
    }

    /// A shape's nearest point `q` at distance `dist`: counts for the sector that contains it.
    fn nearest(&mut self, q: &Point2<f32>, dist: f32) {
        let rel = self.relative_angle(q - self.origin);
        if (0.0..=PI).contains(&rel) {
            let k = ((rel / SECTOR) as usize).min(N - 1);
            self.out[k] = self.out[k].min(dist);
        }
    }

    /// Angle of `v` from the first edge ray (heading − 90°), wrapped into [−π/2, 3π/2) so the
    /// discontinuity sits straight behind the sensor, away from the field of view.
    fn relative_angle(&self, v: Vector2<f32>) -> f32 {
        let mut rel = v.y.atan2(v.x) - (self.heading - FRAC_PI_2);
        while rel < -FRAC_PI_2 {
            rel += TAU;
        }
        while rel >= 3.0 * FRAC_PI_2 {
            rel -= TAU;
        }
        rel
    }

    /// The edge rays that can hit a shape contained in the circle (`center`, `bound`).
    fn rays_towards(&self, center: &Point2<f32>, bound: f32) -> std::ops::RangeInclusive<usize> {
        let c = center - self.origin;
        let cd = c.norm();
        if cd <= bound {
            return 0..=N;
        }
        let half_span = (bound / cd).asin() + 1e-4;
        let rel = self.relative_angle(c);
        let lo = ((rel - half_span) / SECTOR).ceil().max(0.0);
        let hi = ((rel + half_span) / SECTOR).floor().min(N as f32);
        if lo > hi {
            #[allow(clippy::reversed_empty_ranges)]
            return 1..=0;
        }
        lo as usize..=hi as usize
    }
}

/// Scans from `origin` facing `heading` (radians, world frame) in `world` among moving
/// `shapes` (machinery footprints) and `discs` (other robots, walkers).
pub fn scan(world: &World, shapes: &[Obstacle], discs: &[Disc], origin: Point2<f32>, heading: f32, range: f32) -> [f32; N] {
    let mut dirs = [Vector2::zeros(); N + 1];
    for (j, d) in dirs.iter_mut().enumerate() {
        let (s, c) = (heading - FRAC_PI_2 + j as f32 * SECTOR).sin_cos();
        *d = Vector2::new(c, s);
    }
    let mut s = Scan { origin, heading, dirs, out: [range; N], range };

    // Walls: four half-planes. Nearest points are the feet of the perpendiculars.
    let h = world.half;
    if world.wall_distance(&origin) <= 0.0 {
        return [0.0; N];
    }
    for (q, dist) in [
        (Point2::new(h, origin.y), h - origin.x),
        (Point2::new(-h, origin.y), h + origin.x),
        (Point2::new(origin.x, h), h - origin.y),
        (Point2::new(origin.x, -h), h + origin.y),
    ] {
        if dist < range {
            s.nearest(&q, dist);
        }
    }
    for j in 0..=N {
        let d = s.dirs[j];
        let tx = if d.x > 1e-9 { (h - origin.x) / d.x } else if d.x < -1e-9 { (-h - origin.x) / d.x } else { f32::INFINITY };
        let ty = if d.y > 1e-9 { (h - origin.y) / d.y } else if d.y < -1e-9 { (-h - origin.y) / d.y } else { f32::INFINITY };
        let t = tx.min(ty);
        if t < range {
            s.ray_hit(j, t);
        }
    }

    for o in world.obstacles.iter().chain(shapes) {
        let (q, inside) = o.nearest_point(&origin);
        if inside {
            return [0.0; N];
        }
        let dist = (q - origin).norm();
        if dist >= s.range {
            continue;
        }
        s.nearest(&q, dist);
        for j in s.rays_towards(&o.center(), o.bounding_radius()) {
            if let Some(t) = o.cast_ray(&origin, &s.dirs[j], s.range) {
                s.ray_hit(j, t);
            }
        }
    }

    for disc in discs {
        let c = disc.center - origin;
        let cd = c.norm();
        if cd <= disc.radius {
            return [0.0; N];
        }
        let dist = cd - disc.radius;
        if dist >= s.range {
            continue;
        }
        s.nearest(&(origin + c * (dist / cd)), dist);
        for j in s.rays_towards(&disc.center, disc.radius) {
            let ray = Ray::new(origin, s.dirs[j]);
            if let (_, Some(t)) = ray_toi_with_ball(&disc.center, disc.radius, &ray, true) {
                if t < s.range {
                    s.ray_hit(j, t);
                }
            }
        }
    }
    s.out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::{Obstacle, ObstacleSpec};

    fn room() -> World {
        World::new(10.0)
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-4
    }

    #[test]
    fn facing_a_wall_at_a_known_distance() {
        let l = scan(&room(), &[], &[], Point2::new(2.0, 0.0), 0.0, 10.0);
        // The two sectors around the heading see the wall x = 5 at 3 m.
        assert!(close(l[9], 3.0) && close(l[10], 3.0), "{l:?}");
        // Sector 0 (−90°..−81°) sees the wall y = −5 straight down at 5 m.
        assert!(close(l[0], 5.0), "{l:?}");
        // Sector 4 spans −54°..−45°: no wall's nearest point lies in it, so its reading is the
        // nearer of its edge rays' hits on x = 5 (3 m ahead) and y = −5 (5 m to the right).
        let edge = |deg: f32| (5.0 / deg.to_radians().sin()).min(3.0 / deg.to_radians().cos());
        let want = edge(54.0).min(edge(45.0));
        assert!(close(l[4], want), "{} vs {want}", l[4]);
    }

    #[test]
    fn sector_order_runs_from_right_to_left() {
        // An obstacle 1 m to the robot's left (heading +x, so left is +y).
        let mut w = room();
        w.obstacles.push(Obstacle::new(ObstacleSpec::Cylinder { center: [0.0, 1.2], radius: 0.2 }));
        let l = scan(&w, &[], &[], Point2::origin(), 0.0, 10.0);
        assert!(close(l[19], 1.0), "{l:?}");
        assert!(l[0] > 4.9, "{l:?}");
        // Turn the robot around: the obstacle is now on its right.
        let l = scan(&w, &[], &[], Point2::origin(), PI, 10.0);
        assert!(close(l[0], 1.0), "{l:?}");
    }

    #[test]
    fn a_thin_cylinder_between_edge_rays_is_still_seen() {
        // Radius 5 cm at 3 m, centred at 4.5°: both edge rays of sector 10 (0° and 9°) miss it.
        let a = 4.5f32.to_radians();
        let mut w = room();
        w.obstacles.push(Obstacle::new(ObstacleSpec::Cylinder { center: [3.0 * a.cos(), 3.0 * a.sin()], radius: 0.05 }));
        assert!(w.obstacles[0].cast_ray(&Point2::origin(), &Vector2::x(), 10.0).is_none());
        let l = scan(&w, &[], &[], Point2::origin(), 0.0, 10.0);
        assert!(close(l[10], 2.95), "{l:?}");
        assert!(close(l[9], 5.0) && close(l[11], 5.0 / 9f32.to_radians().cos()), "{l:?}");
    }

    #[test]
    fn another_robot_is_seen() {
        let d = Disc { center: Point2::new(0.0, -2.0), radius: 0.2 };
        let l = scan(&room(), &[], &[d], Point2::origin(), 0.0, 10.0);
        assert!(close(l[0], 1.8), "{l:?}");
        // A robot straddling two sectors: the edge ray at 0° passes through its centre.
        let d = Disc { center: Point2::new(2.0, 0.0), radius: 0.2 };
        let l = scan(&room(), &[], &[d], Point2::origin(), 0.0, 10.0);
        assert!(close(l[9], 1.8) && close(l[10], 1.8), "{l:?}");
        // Behind the sensor it is not seen.
        let d = Disc { center: Point2::new(-1.0, 0.0), radius: 0.2 };
        let l = scan(&room(), &[], &[d], Point2::origin(), 0.0, 10.0);
        assert!(l.iter().all(|&v| v > 4.9), "{l:?}");
    }

    #[test]
    fn readings_are_capped_at_the_range() {
        let w = World::new(40.0);
        let l = scan(&w, &[], &[], Point2::origin(), 0.3, 10.0);
        assert!(l.iter().all(|&v| v == 10.0), "{l:?}");
        let l = scan(&room(), &[], &[], Point2::origin(), 0.0, 2.0);
        assert!(l.iter().all(|&v| v == 2.0), "{l:?}");
    }

    #[test]
    fn a_moving_shape_reads_as_the_same_static_obstacle() {
        let loader = Obstacle::new(ObstacleSpec::Box { center: [1.5, 0.3], half_extents: [0.4, 0.25], angle_deg: 35.0 });
        let mut w = room();
        let moving = scan(&w, std::slice::from_ref(&loader), &[], Point2::origin(), 0.2, 10.0);
        w.obstacles.push(loader);
        assert_eq!(moving, scan(&w, &[], &[], Point2::origin(), 0.2, 10.0));
        assert!(moving.iter().any(|&v| v < 1.5), "the loader is seen: {moving:?}");
    }

    #[test]
    fn exact_minimum_matches_a_very_dense_scan() {
        // Cross-check against 9,000 sampled rays per sector on a cluttered scene.
        let mut w = room();
        w.obstacles.push(Obstacle::new(ObstacleSpec::Box { center: [2.0, 1.0], half_extents: [0.5, 0.3], angle_deg: 30.0 }));
        w.obstacles.push(Obstacle::new(ObstacleSpec::Cylinder { center: [-1.0, 2.5], radius: 0.4 }));
        w.obstacles.push(Obstacle::new(ObstacleSpec::Box { center: [0.5, -2.0], half_extents: [0.2, 0.7], angle_deg: -10.0 }));
        let discs = [Disc { center: Point2::new(1.5, -0.5), radius: 0.2 }];
        for (ox, oy, hd) in [(0.0f32, 0.0f32, 0.3f32), (-2.0, -1.0, 1.2), (3.0, -3.0, 2.5), (-4.0, 4.0, -0.7)] {
            let origin = Point2::new(ox, oy);
            let l = scan(&w, &[], &discs, origin, hd, 10.0);
            for k in 0..N {
                let mut best = 10.0f32;
                for i in 0..=9000 {
                    let a = hd - FRAC_PI_2 + (k as f32 + i as f32 / 9000.0) * SECTOR;
                    let d = Vector2::new(a.cos(), a.sin());
                    let mut t = 10.0f32;
                    for o in &w.obstacles {
                        if let Some(h) = o.cast_ray(&origin, &d, 10.0) {
                            t = t.min(h);
                        }
                    }
                    for disc in &discs {
                        if let (_, Some(h)) = ray_toi_with_ball(&disc.center, disc.radius, &Ray::new(origin, d), true) {
                            t = t.min(h);
                        }
                    }
                    let tx = if d.x > 0.0 { (5.0 - ox) / d.x } else { (-5.0 - ox) / d.x };
                    let ty = if d.y > 0.0 { (5.0 - oy) / d.y } else { (-5.0 - oy) / d.y };
                    best = best.min(t.min(tx).min(ty));
                }
                // The exact minimum is never above the sampled one, and at most a hair below.
                assert!(l[k] <= best + 1e-4 && l[k] > best - 2e-3, "origin {origin:?} sector {k}: {} vs {best}", l[k]);
            }
        }
    }
}
