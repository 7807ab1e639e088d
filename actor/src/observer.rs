//! A window onto a scene as it runs: recordings and live viewers watch through it, so the
//! scene stays pure and this crate knows nothing of how (or whether) anything is drawn.
//!
//! The callers that drive a scene ([`crate::trial::run_trial_observed`],
//! [`crate::worker::run_observed`], `launcher sim`) call [`SceneObserver::episode_started`]
//! after every reset and [`SceneObserver::stepped`] after every step. An observer must be
//! cheap: it runs on the stepping thread.

use crate::sim::{Scene, StepOutcome};

/// Watches a scene episode by episode, step by step.
pub trait SceneObserver {
    /// A new episode began: `scene` stands at its step 0 (after `reset` or `reset_to`).
    fn episode_started(&mut self, scene: &Scene);
    /// `scene` took a step; `outcome` is what the step returned.
    fn stepped(&mut self, scene: &Scene, outcome: &StepOutcome);
    /// The episode that is running ended (its last step was passed to [`Self::stepped`]).
    fn episode_ended(&mut self, scene: &Scene) {
        let _ = scene;
    }
}
