//! How a recording draws a scene: the choices a user makes on the command line.

/// Which robots' lidar rays a recording holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LidarRays {
    /// None.
    None,
    /// Robot 0's only (the ego robot).
    #[default]
    Ego,
    /// Every robot's.
    All,
}

/// What the recording draws with, beyond the frames themselves.
#[derive(Clone, Copy, Debug)]
pub struct SceneStyle {
    /// Radius of a robot's disc, metres (`sim.robot_radius`).
    pub robot_radius: f32,
    /// Which lidar rays to draw.
    pub lidar: LidarRays,
}

