//! Episodes for the Rerun viewer: `launcher sim --record DIR` and `launcher eval --record DIR`
//! write `.rrd` files ([`rrd`]), `launcher train --viewer ADDR` streams actor 0's scene to a
//! running viewer ([`live`]). Open a file with `rerun FILE.rrd` (`pip install rerun-sdk==0.36.3`).
//!
//! Entity paths (2D, metres, the room centred on the origin), on the `step` timeline (the
//! scene step: of the episode in a file, of the actor since it started in a live view) and
//! the `episode` timeline:
//!
//! | path | what | archetype |
//! |---|---|---|
//! | `world/room` | the four walls | `LineStrips2D` |
//! | `world/obstacles/{k}` | static obstacle k (box or cylinder outline) | `LineStrips2D` |
//! | `world/goals/{i}` | robot i's goal | `Points2D` |
//! | `world/robots/{i}` | robot i's position (disc of the robot's radius, label: index and status) | `Points2D` |
//! | `world/robots/{i}/heading` | its heading | `Arrows2D` |
//! | `world/robots/{i}/trail` | where it drove so far (every 5th step, at events and at the end) | `LineStrips2D` |
//! | `world/robots/{i}/lidar` | its 20 sector readings as rays (robot 0 only by default; `--lidar all/none`) | `LineStrips2D` |
//! | `world/machinery/{k}` | machine k's footprint at its pose | `LineStrips2D` |
//! | `world/machinery/{k}/route` | its route | `LineStrips2D` |
//! | `world/walkers/{k}` | walker k's disc | `LineStrips2D` |
//! | `world/walkers/{k}/heading` | its heading | `Arrows2D` |
//! | `world/collisions` | every collision of the episode so far (red markers) | `Points2D` |
//! | `events` | episode start, goals reached, collisions (what with, where) | `TextLog` |
//!
//! At each episode start `world` is cleared (recursively), so a live view never shows the
//! last episode's obstacles.
//!
//! Without the `rerun` cargo feature (off by default: `--features rerun`) the flags are
//! accepted and fail with a message saying how to rebuild.

// What a recording draws; without the `rerun` feature nothing draws it (yet it stays built,
// and tested with the feature).
#[cfg_attr(not(feature = "rerun"), allow(dead_code))]
pub mod frame;
#[cfg_attr(not(feature = "rerun"), allow(dead_code))]
pub mod style;
pub mod summary;

#[cfg(feature = "rerun")]
pub mod live;
#[cfg(feature = "rerun")]
pub mod rrd;
#[cfg(feature = "rerun")]
pub mod scene_log;

#[cfg(not(feature = "rerun"))]
mod disabled;
#[cfg(not(feature = "rerun"))]
pub use disabled::{LiveViewer, RrdRecorder};
#[cfg(feature = "rerun")]
pub use live::LiveViewer;
#[cfg(feature = "rerun")]
pub use rrd::RrdRecorder;
pub use style::{LidarRays, SceneStyle};

/// Whether this build can record (the `rerun` feature); an error saying so if not.
pub fn available() -> anyhow::Result<()> {
    crate::unbuilt::rerun()
}
