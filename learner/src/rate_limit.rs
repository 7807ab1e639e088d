//! The rate limiter of the actor–learner loop, in one place: when the learner may update, and
//! how many scene steps it lets the actors produce. Pure: the worker feeds it counters, and
//! broadcasts the ceiling in its progress message (`Progress.step_ceiling`), from which each
//! live actor takes an equal share.
//!
//! The learner updates while `updates < ratio × inserted` (and replay holds
//! `learning_starts` scenes); the actors step while the steps inserted stay below
//! `updates / ratio + tolerance`. So neither side runs more than `tolerance` steps ahead.
//!
//! One case needs more: a learner restarted from a checkpoint whose replay buffer is short
//! (a replay file older than the checkpoint, or none) has made about as many updates as the
//! steps it counts, so the ratio lets the actors produce nothing, while the short buffer lets
//! the learner update nothing: a deadlock. The ceiling therefore always leaves room for the
//! steps that replay still lacks before learning can start.

use yana_shared::config::RateConfig;

/// The learner's counters the limiter looks at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// TD3 updates made (critic steps).
    pub updates: u64,
    /// Scene steps inserted into replay (this run, every launch of it).
    pub inserted: u64,
    /// Scene transitions the replay buffer holds now.
    pub replay_len: u64,
    /// Scene steps of the run's whole budget.
    pub total: u64,
}

/// Whether the learner may make one more update now.
pub fn may_update(rate: &RateConfig, c: Counters) -> bool {
    c.replay_len >= rate.learning_starts && (!rate.enabled || (c.updates as f64) < rate.updates_per_step * c.inserted.min(c.total) as f64)
}

/// Scene steps the learner lets into replay in all, so far: the actors together may bring
/// `step_ceiling − inserted` more (never more than the budget).
pub fn step_ceiling(rate: &RateConfig, c: Counters) -> u64 {
    if !rate.enabled {
        return c.total;
    }
    let by_updates = (c.updates as f64 / rate.updates_per_step).floor() as u64 + rate.tolerance_steps;
    // What replay lacks before the first update can be made, whatever the update count says.
    let to_start = c.inserted + rate.learning_starts.saturating_sub(c.replay_len);
    by_updates.max(to_start).min(c.total)
}

/// What the limiter is waiting for, in words, for the launcher's stall report.
pub fn waiting_for(rate: &RateConfig, c: Counters, in_flight: u64) -> String {
    let ceiling = step_ceiling(rate, c);
    let learner = if c.replay_len < rate.learning_starts {
        format!("the learner waits for replay to reach rate.learning_starts ({} of {})", c.replay_len, rate.learning_starts)
    } else if may_update(rate, c) {
        "the learner may update".to_string()
    } else {
        format!("the learner waits for steps ({} updates, ratio {} x {} inserted)", c.updates, rate.updates_per_step, c.inserted)
    };
    let actors = if c.inserted + in_flight < ceiling {
        format!("the actors may bring {} more steps (ceiling {ceiling}, inserted {}, in flight {in_flight})", ceiling - c.inserted - in_flight, c.inserted)
    } else {
        format!("the actors wait for updates (ceiling {ceiling}, inserted {}, in flight {in_flight})", c.inserted)
    };
    format!("{learner}; {actors}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate() -> RateConfig {
        RateConfig::default()
    }

    #[test]
    fn neither_side_runs_more_than_the_tolerance_ahead() {
        let r = rate();
        let c = Counters { updates: 0, inserted: 0, replay_len: 0, total: 500_000 };
        assert_eq!(step_ceiling(&r, c), r.tolerance_steps);
        assert!(!may_update(&r, c));
        let c = Counters { updates: 10_000, inserted: 10_200, replay_len: 10_200, total: 500_000 };
        assert!(may_update(&r, c));
        assert_eq!(step_ceiling(&r, c), 11_000);
        let c = Counters { updates: 10_200, ..c };
        assert!(!may_update(&r, c), "updates caught up with the steps");
        assert_eq!(step_ceiling(&r, Counters { updates: 499_900, inserted: 499_950, replay_len: 1000, total: 500_000 }), 500_000, "never past the budget");
        let off = RateConfig { enabled: false, ..rate() };
        assert_eq!(step_ceiling(&off, c), 500_000);
    }

    /// The hang of issue #19: a learner restarted from its epoch-1 checkpoint (5000 steps,
    /// 4000 updates) with an empty replay buffer.
    #[test]
    fn a_restarted_learner_with_a_short_replay_leaves_room_for_the_steps_learning_needs() {
        let r = rate();
        let mut c = Counters { updates: 4000, inserted: 5000, replay_len: 0, total: 20_000 };
        assert!(!may_update(&r, c));
        assert!(step_ceiling(&r, c) >= c.inserted + r.learning_starts, "the actors may bring what learning needs");
        // The actors bring those steps; then the learner can update, and the ratio takes over.
        c.inserted += r.learning_starts;
        c.replay_len += r.learning_starts;
        assert!(may_update(&r, c));
        assert_eq!(step_ceiling(&r, c), 5000.max(c.inserted));
        assert!(waiting_for(&r, Counters { replay_len: 10, ..c }, 0).contains("rate.learning_starts (10 of 500)"));
    }
}
