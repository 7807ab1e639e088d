//! Every shared-memory service of a run, in one place: names, payload types, capacities.
//!
//! A run is isolated by its run id, which prefixes every service name
//! (`yana/<run id>/<service>`), so two runs on one machine never see each other. The launcher
//! creates every service first and holds it for the run's lifetime (so history such as the
//! latest weights survives any child's restart); actors and the learner open them with the
//! same settings through the functions below, which are the only place those settings live.
//!
//! | service | pattern | direction | payload | delivery |
//! |---|---|---|---|---|
//! | `transitions` | publish–subscribe | actors → learner | `[SceneTransition]` slices | lossless: no overflow, publishers wait |
//! | `reports` | publish–subscribe | actors → learner | [`ActorReport`] | lossless |
//! | `weights` | publish–subscribe | learner → actors, evaluator | `[u8]` flat f32 values ([`crate::flat_weights`]), [`WeightsHeader`] | latest wins, history 1 for late joiners |
//! | `progress` | publish–subscribe | learner → everyone | [`Progress`] | latest wins, history 1 |
//! | `control` | publish–subscribe | launcher, learner → everyone | [`Control`] | latest wins, history 1 |
//! | `wake/learner` | event | actors → learner | — | wakes the learner when data arrived |
//! | `wake/actors` | event | learner, launcher → actors | — | wakes actors on progress, weights, control |
//!
//! [`messages`] holds the payload types (what crosses: reports, progress, control, the
//! weights header), [`services`] the iceoryx2 settings and ports (how it crosses), [`unacked`]
//! what a sender keeps until the learner's progress acknowledges it.

pub mod messages;
pub mod services;
pub mod unacked;

pub use messages::*;
pub use services::*;
pub use unacked::Unacked;
