//! yana's simulator: a walled 2D room with randomised boxes and cylinders, differential-drive
//! robots with 180° lidars, the reward of the paper, and the agents that are not learning:
//! machinery on its routes and walkers that avoid each other with ORCA. Deterministic for a seed and pure
//! (no clocks, no I/O), so that it can be tested exactly and run thousands of times faster
//! than real time.

pub mod crowd;
pub mod curriculum;
pub mod follow;
pub mod layout;
pub mod lidar;
pub mod machinery;
pub mod perception;
pub mod planner;
pub mod reward;
pub mod robot;
pub mod scenario;
pub mod scene;
pub mod walkers;
pub mod world;

pub use layout::{Layout, Spawn};
pub use robot::Pose;
pub use scene::{CollisionKind, Ending, Scene, StepOutcome};
pub use world::ObstacleSpec;
