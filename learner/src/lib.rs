//! The learning core of yana, as pure code the learner process drives: a replay buffer of
//! whole-scene transitions ([`replay`]), their expansion into batches of ego samples
//! ([`batch`]), the TD3 update ([`td3`], over the hand-derived passes of [`dense`]; the burn
//! autodiff version it is checked against, `reference`, is compiled only in tests and with the
//! `reference` feature) and checkpoints ([`checkpoint`]). No IPC, no clocks.
//! The process around them — ingest, rate limiting, weight broadcasts, epochs, metrics — is
//! [`worker`].

pub mod adam;
pub mod arrivals;
pub mod batch;
pub mod bench;
pub mod checkpoint;
pub mod dense;
pub mod learner_state;
pub mod intake;
pub mod journal;
pub mod metrics;
pub mod rate_limit;
#[cfg(any(test, feature = "reference"))]
pub mod reference;
pub mod replay;
pub mod replay_file;
pub mod td3;
pub mod tensorboard;
pub mod transition_codec;
pub mod worker;
