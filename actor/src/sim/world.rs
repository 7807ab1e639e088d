//! The room and its obstacles: static convex shapes and the geometric queries on them.
//!
//! The room is the square `[-half, half]²` bounded by four walls; each wall is treated as the
//! half-plane beyond it, so every static shape is convex. Obstacles are parry2d shapes placed
//! by an isometry. Convexity is what makes the lidar exact (see `lidar.rs`).

use nalgebra::{Isometry2, Point2, Vector2};
use parry2d::query::{PointQuery, Ray, RayCast};
use parry2d::shape::{Ball, Cuboid};
use serde::{Deserialize, Serialize};

/// An obstacle as it is described: in a scenario file or drawn for an episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A box: centre (m), half extents along its own axes (m), rotation (degrees, CCW).
    Box {
        /// Centre in world coordinates.
        center: [f32; 2],
        /// Half extents along the box's x and y axes.
        half_extents: [f32; 2],
        /// Rotation of the box in degrees, counter-clockwise.
        #[serde(default)]
        angle_deg: f32,
    },
    /// A cylinder (a disc in 2D): centre and radius in metres.
    Cylinder {
        /// Centre in world coordinates.
        center: [f32; 2],
        /// Radius.
        radius: f32,
    },
}

#[derive(Clone, Debug)]
enum Shape {
    Box(Cuboid),
    Disc(Ball),
}

/// A placed convex obstacle, ready for queries.
#[derive(Clone, Debug)]
pub struct Obstacle {
    spec: ObstacleSpec,
    pose: Isometry2<f32>,
    shape: Shape,
    /// Radius of the circle around `pose.translation` that contains the shape.
    bound: f32,
}

impl Obstacle {
    /// Builds the queryable obstacle from its description.
    pub fn new(spec: ObstacleSpec) -> Self {
        match spec {
            ObstacleSpec::Box { center, half_extents, angle_deg } => Self {
                spec,
                pose: Isometry2::new(Vector2::new(center[0], center[1]), angle_deg.to_radians()),
                shape: Shape::Box(Cuboid::new(Vector2::new(half_extents[0], half_extents[1]))),
                bound: Vector2::new(half_extents[0], half_extents[1]).norm(),
            },
            ObstacleSpec::Cylinder { center, radius } => Self {
                spec,
                pose: Isometry2::translation(center[0], center[1]),
                shape: Shape::Disc(Ball::new(radius)),
                bound: radius,
            },
        }
    }

    /// The description it was built from.
    pub fn spec(&self) -> &ObstacleSpec {
        &self.spec
    }

    /// Centre of the obstacle.
    pub fn center(&self) -> Point2<f32> {
        self.pose.translation.vector.into()
    }

    /// Radius of a circle about [`Self::center`] that contains the obstacle.
    pub fn bounding_radius(&self) -> f32 {
        self.bound
    }

    /// The point of the obstacle nearest to `p`, and whether `p` is inside it.
    pub fn nearest_point(&self, p: &Point2<f32>) -> (Point2<f32>, bool) {
        let local = self.pose.inverse_transform_point(p);
        let proj = match &self.shape {
            Shape::Box(c) => c.project_local_point(&local, true),
            Shape::Disc(b) => b.project_local_point(&local, true),
        };
        (self.pose.transform_point(&proj.point), proj.is_inside)
    }

    /// Distance from `p` to the obstacle's surface, 0 inside it.
    pub fn distance(&self, p: &Point2<f32>) -> f32 {
        let local = self.pose.inverse_transform_point(p);
        match &self.shape {
            Shape::Box(c) => c.distance_to_local_point(&local, true),
            Shape::Disc(b) => b.distance_to_local_point(&local, true),
        }
    }

    /// Distance along the unit direction `dir` from `origin` to the obstacle, if within `max`.
    pub fn cast_ray(&self, origin: &Point2<f32>, dir: &Vector2<f32>, max: f32) -> Option<f32> {
        let ray = Ray::new(
            self.pose.inverse_transform_point(origin),
            self.pose.inverse_transform_vector(dir),
        );
        match &self.shape {
            Shape::Box(c) => c.cast_local_ray(&ray, max, true),
            Shape::Disc(b) => b.cast_local_ray(&ray, max, true),
        }
    }
}

/// The walled room and the obstacles of one episode.
#[derive(Clone, Debug)]
pub struct World {
    /// Half the side of the square room: walls at x = ±half and y = ±half.
    pub half: f32,
    /// The obstacles inside it.
    pub obstacles: Vec<Obstacle>,
}

impl World {
    /// An empty room of side `size`.
    pub fn new(size: f32) -> Self {
        Self { half: size / 2.0, obstacles: Vec::new() }
    }

    /// Distance from `p` to the nearest wall (negative outside the room).
    pub fn wall_distance(&self, p: &Point2<f32>) -> f32 {
        (self.half - p.x.abs()).min(self.half - p.y.abs())
    }

    /// Distance from `p` to the nearest obstacle surface or wall (0 inside an obstacle).
    pub fn clearance(&self, p: &Point2<f32>) -> f32 {
        self.obstacles
            .iter()
            .map(|o| o.distance(p))
            .fold(self.wall_distance(p), f32::min)
    }

    /// Whether a disc of `radius` at `p` overlaps a wall or an obstacle.
    pub fn disc_overlaps(&self, p: &Point2<f32>, radius: f32) -> bool {
        self.wall_distance(p) < radius || self.obstacles.iter().any(|o| o.distance(p) < radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_queries_follow_its_rotation() {
        let o = Obstacle::new(ObstacleSpec::Box { center: [1.0, 0.0], half_extents: [0.5, 0.1], angle_deg: 90.0 });
        // Rotated by 90°, the box spans y in [-0.5, 0.5] and x in [0.9, 1.1].
        let d = o.distance(&Point2::new(0.0, 0.4));
        assert!((d - 0.9).abs() < 1e-5, "{d}");
        let t = o.cast_ray(&Point2::origin(), &Vector2::x(), 10.0).expect("hit");
        assert!((t - 0.9).abs() < 1e-5, "{t}");
        assert!(o.cast_ray(&Point2::origin(), &Vector2::y(), 10.0).is_none());
        assert!(o.nearest_point(&Point2::new(1.0, 0.0)).1, "centre is inside");
    }

    #[test]
    fn wall_distance_and_overlap() {
        let w = World::new(10.0);
        assert!((w.wall_distance(&Point2::new(4.5, 0.0)) - 0.5).abs() < 1e-6);
        assert!(w.disc_overlaps(&Point2::new(4.85, 0.0), 0.2));
        assert!(!w.disc_overlaps(&Point2::new(4.7, 0.0), 0.2));
    }
}
