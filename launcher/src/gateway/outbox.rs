//! An actor host's copy of every transition it sent to the learner host and the learner has
//! not yet acknowledged, so that what a broken link lost is sent again: one
//! [`yana_shared::ipc::Unacked`] per actor (the buffer the actors themselves keep for a learner
//! that takes over), and a retransmission timeout. Pure: the gateway feeds it what it sent and
//! the learner's progress, and asks it what is due again.
//!
//! The learner acknowledges with its progress: `next_seq[i]` is one past the highest
//! sequence number it received from actor `i`'s current incarnation, so every transition of
//! that incarnation below it has arrived. What stays unacknowledged for a retransmission
//! timeout is sent again, in order; the learner drops the copies of what it had already
//! (`seq < next_seq`), so a resend never counts twice. Nothing is resent before the learner
//! has acknowledged the actor's incarnation: it would count as another incarnation's.

use std::time::{Duration, Instant};
use yana_shared::ipc::{MAX_ACTORS, Progress, Unacked};
use yana_shared::state::SceneTransition;

/// Transitions of one actor incarnation, sent and not yet acknowledged.
#[derive(Debug)]
struct Pending {
    unacked: Unacked,
    /// Last time something was sent or acknowledged.
    last_activity: Instant,
}

/// Unacknowledged transitions of every actor of a host.
#[derive(Debug)]
pub struct Outbox {
    actors: Vec<Option<Pending>>,
    /// How long a transition may stay unacknowledged before it is sent again.
    rto: Duration,
    /// Transitions sent again so far.
    pub resent: u64,
}

impl Outbox {
    /// An empty outbox that resends after `rto` without an acknowledgement.
    pub fn new(rto: Duration) -> Self {
        Self { actors: (0..MAX_ACTORS).map(|_| None).collect(), rto, resent: 0 }
    }

    /// Records that `t` was sent at `now`. A transition of a new incarnation of its actor
    /// drops what the old one had pending: that incarnation is gone.
    pub fn sent(&mut self, t: &SceneTransition, now: Instant) {
        let actor = t.meta.actor_id as usize;
        let Some(slot) = self.actors.get_mut(actor) else { return };
        let fresh = || Pending { unacked: Unacked::new(actor, t.meta.incarnation), last_activity: now };
        let p = slot.get_or_insert_with(fresh);
        if p.unacked.incarnation() != t.meta.incarnation {
            *p = fresh();
        }
        p.unacked.sent([*t]);
        p.last_activity = now;
    }

    /// Drops what the learner's progress acknowledges.
    pub fn acknowledge(&mut self, progress: &Progress, now: Instant) {
        for p in self.actors.iter_mut().flatten() {
            if p.unacked.acknowledge(progress) > 0 {
                p.last_activity = now;
            }
        }
    }

    /// What is due to be sent again at `now` (oldest first, actor by actor), given the latest
    /// progress: every unacknowledged transition of an actor whose incarnation the learner
    /// acknowledges and that saw no activity for the retransmission timeout.
    pub fn due(&mut self, progress: &Progress, now: Instant) -> Vec<SceneTransition> {
        let mut out = Vec::new();
        for p in self.actors.iter_mut().flatten() {
            if p.unacked.is_empty() || !p.unacked.is_acknowledged_by(progress) {
                continue;
            }
            if now.duration_since(p.last_activity) >= self.rto {
                out.extend_from_slice(p.unacked.as_slice());
                p.last_activity = now;
            }
        }
        self.resent += out.len() as u64;
        out
    }

    /// Transitions held, all actors together.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.actors.iter().flatten().map(|p| p.unacked.len()).sum()
    }

    /// Whether nothing is held.
    #[cfg(test)]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(actor: u32, inc: u32, seq: u64) -> SceneTransition {
        let mut t = SceneTransition::default();
        (t.meta.actor_id, t.meta.incarnation, t.meta.seq, t.meta.n_agents) = (actor, inc, seq, 1);
        t
    }

    fn progress(actor: usize, inc: u32, next_seq: u64) -> Progress {
        let mut p = Progress::default();
        (p.incarnation[actor], p.acked[actor], p.next_seq[actor]) = (inc, 1, next_seq);
        p
    }

    #[test]
    fn acknowledged_transitions_go_and_the_rest_is_resent_after_the_timeout() {
        let t0 = Instant::now();
        let rto = Duration::from_secs(1);
        let mut o = Outbox::new(rto);
        for s in 0..10 {
            o.sent(&t(2, 5, s), t0);
        }
        o.acknowledge(&progress(2, 5, 4), t0);
        assert_eq!(o.len(), 6);
        // Not yet due; then due, in order; then not again until another timeout.
        assert!(o.due(&progress(2, 5, 4), t0 + rto / 2).is_empty());
        let again: Vec<u64> = o.due(&progress(2, 5, 4), t0 + rto).iter().map(|t| t.meta.seq).collect();
        assert_eq!(again, (4..10).collect::<Vec<_>>());
        assert!(o.due(&progress(2, 5, 4), t0 + rto + rto / 2).is_empty());
        assert_eq!(o.resent, 6);
        o.acknowledge(&progress(2, 5, 10), t0 + rto * 2);
        assert!(o.is_empty());
    }

    #[test]
    fn nothing_is_resent_for_an_incarnation_the_learner_has_not_acknowledged() {
        let t0 = Instant::now();
        let mut o = Outbox::new(Duration::from_millis(10));
        o.sent(&t(0, 7, 0), t0);
        let later = t0 + Duration::from_secs(1);
        assert!(o.due(&progress(0, 6, 0), later).is_empty(), "the learner still counts the old incarnation");
        assert!(o.due(&Progress::default(), later).is_empty(), "not acknowledged at all");
        // Another incarnation's acknowledgement does not drop this one's.
        o.acknowledge(&progress(0, 6, 100), later);
        assert_eq!(o.len(), 1);
        assert_eq!(o.due(&progress(0, 7, 0), later).len(), 1);
    }

    #[test]
    fn a_new_incarnation_drops_the_old_ones_pending_transitions() {
        let t0 = Instant::now();
        let mut o = Outbox::new(Duration::from_secs(1));
        for s in 0..5 {
            o.sent(&t(1, 0, s), t0);
        }
        o.sent(&t(1, 1, 0), t0);
        assert_eq!(o.len(), 1);
        // An actor index past the limit is ignored rather than a panic.
        o.sent(&t(MAX_ACTORS as u32, 0, 0), t0);
        assert_eq!(o.len(), 1);
    }
}
