//! What a recording needs of a scene at one moment, copied out of it: plain data that a
//! background thread can draw while the scene steps on.

use yana_actor::sim::machinery::Footprint;
use yana_actor::sim::robot::Status;
use yana_actor::sim::{CollisionKind, ObstacleSpec, Pose, Scene, StepOutcome};
use yana_shared::LIDAR_SECTORS;

/// The scene as an episode starts: what stays put for the whole episode, and step 0.
#[derive(Clone, Debug)]
pub struct EpisodeFrame {
    /// The scene's episode count (1 for its first episode).
    pub episode: u64,
    /// Half the side of the square room, metres (walls at ±half).
    pub half: f32,
    /// The static obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// Each robot's goal.
    pub goals: Vec<[f32; 2]>,
    /// Each machine's route (its waypoints) and whether it loops.
    pub routes: Vec<(Vec<[f32; 2]>, bool)>,
    /// The scene at step 0.
    pub step: StepFrame,
}

/// The moving parts of a scene after a step (or at step 0).
#[derive(Clone, Debug)]
pub struct StepFrame {
    /// Steps taken in this episode.
    pub episode_step: u32,
    /// Each robot.
    pub robots: Vec<RobotFrame>,
    /// Each machine: its pose and footprint.
    pub machines: Vec<(Pose, Footprint)>,
    /// Each walker: position, heading (radians) and radius.
    pub walkers: Vec<([f32; 2], f32, f32)>,
    /// What happened in this step: robot index and what its episode ended with.
    pub events: Vec<(usize, Event)>,
}

/// A robot at one moment.
#[derive(Clone, Copy, Debug)]
pub struct RobotFrame {
    /// Where it stands.
    pub pose: Pose,
    /// Driving, at its goal, or collided.
    pub status: Status,
    /// Its 20 lidar sectors, metres, rightmost first (as in `AgentRecord::lidar`).
    pub lidar: [f32; LIDAR_SECTORS],
}

/// Something that ended a robot's episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// It reached its goal.
    Goal,
    /// It collided with a thing of this kind.
    Collision(CollisionKind),
}

impl EpisodeFrame {
    /// The scene as it stands after a reset.
    pub fn of(scene: &Scene) -> Self {
        let world = scene.world();
        Self {
            episode: scene.episodes(),
            half: world.half,
            obstacles: world.obstacles.iter().map(|o| *o.spec()).collect(),
            goals: scene.robots().iter().map(|r| [r.goal.x, r.goal.y]).collect(),
            routes: scene.machines().iter().map(|m| (m.spec.route.clone(), m.spec.mode == yana_actor::sim::machinery::RouteMode::Loop)).collect(),
            step: StepFrame::of(scene, None),
        }
    }
}

impl StepFrame {
    /// The moving parts of `scene` now; the events of `outcome` when it is the step just taken.
    pub fn of(scene: &Scene, outcome: Option<&StepOutcome>) -> Self {
        let events = outcome.map_or_else(Vec::new, |o| Self::events_of(scene, o));
        Self {
            episode_step: scene.episode_step(),
            robots: scene.robots().iter().zip(scene.records()).map(|(r, rec)| RobotFrame { pose: r.pose, status: r.status, lidar: rec.lidar }).collect(),
            machines: scene.machines().iter().map(|m| (m.pose, m.spec.footprint)).collect(),
            walkers: scene.walkers().iter().map(|w| ([w.position.x, w.position.y], w.heading, w.spec.radius)).collect(),
            events,
        }
    }
}

impl StepFrame {
    /// The goals and collisions of the step `outcome` reports.
    pub fn events_of(scene: &Scene, outcome: &StepOutcome) -> Vec<(usize, Event)> {
        use yana_actor::sim::reward::StepEvent;
        outcome
            .events
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e {
                Some(StepEvent::Goal) => Some((i, Event::Goal)),
                Some(StepEvent::Collision) => Some((i, Event::Collision(scene.stats()[i].collision.unwrap_or(CollisionKind::Static)))),
                _ => None,
            })
            .collect()
    }
}

/// The outline of a box (centre, half extents, rotation in radians) as a closed polygon.
pub fn box_outline(center: [f32; 2], half: [f32; 2], angle: f32) -> Vec<[f32; 2]> {
    let (s, c) = angle.sin_cos();
    let corners = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [1.0, 1.0]];
    corners
        .iter()
        .map(|[u, v]| {
            let (x, y) = (u * half[0], v * half[1]);
            [center[0] + c * x - s * y, center[1] + s * x + c * y]
        })
        .collect()
}

/// A circle as a closed polygon of 32 sides.
pub fn circle_outline(center: [f32; 2], radius: f32) -> Vec<[f32; 2]> {
    (0..=32)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 32.0;
            [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
        })
        .collect()
}

/// The outline of an obstacle.
pub fn obstacle_outline(o: &ObstacleSpec) -> Vec<[f32; 2]> {
    match *o {
        ObstacleSpec::Box { center, half_extents, angle_deg } => box_outline(center, half_extents, angle_deg.to_radians()),
        ObstacleSpec::Cylinder { center, radius } => circle_outline(center, radius),
    }
}

/// The outline of a machine's footprint at its pose.
pub fn footprint_outline(pose: &Pose, f: &Footprint) -> Vec<[f32; 2]> {
    match *f {
        Footprint::Box { length, width } => box_outline([pose.x, pose.y], [0.5 * length, 0.5 * width], pose.heading),
        Footprint::Disc { radius } => circle_outline([pose.x, pose.y], radius),
    }
}

/// The 20 lidar rays of a robot as segments from its centre, each along its sector's middle
/// direction and as long as the sector's reading.
pub fn lidar_rays(pose: &Pose, lidar: &[f32; LIDAR_SECTORS]) -> Vec<[[f32; 2]; 2]> {
    let sector = std::f32::consts::PI / LIDAR_SECTORS as f32;
    let o = pose.position();
    lidar
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let a = pose.heading - std::f32::consts::FRAC_PI_2 + (k as f32 + 0.5) * sector;
            [[o.x, o.y], [o.x + r * a.cos(), o.y + r * a.sin()]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotated_box_outline_has_its_corners_where_the_rotation_puts_them() {
        let p = box_outline([1.0, 0.0], [0.5, 0.1], std::f32::consts::FRAC_PI_2);
        assert_eq!(p.len(), 5);
        assert!((p[0][0] - 0.9).abs() < 1e-6 && (p[0][1] - 0.5).abs() < 1e-6, "{:?}", p[0]);
        assert_eq!(p[0], p[4], "closed");
    }

    #[test]
    fn the_middle_lidar_rays_point_along_the_heading() {
        let pose = Pose { x: 1.0, y: 2.0, heading: 0.0 };
        let rays = lidar_rays(&pose, &[2.0; LIDAR_SECTORS]);
        // Sectors 9 and 10 straddle the heading at ∓4.5°.
        let end = rays[10][1];
        assert!((end[0] - (1.0 + 2.0 * 4.5f32.to_radians().cos())).abs() < 1e-5);
        assert!(end[1] > 2.0 && rays[9][1][1] < 2.0);
        // Sector 0 is the rightmost: nearly straight to the right (−y).
        assert!(rays[0][1][1] < 0.05 && (rays[0][1][0] - 1.0).abs() < 0.2);
    }
}
