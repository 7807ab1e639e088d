//! What one actor incarnation sent and the learner has not yet acknowledged, oldest first:
//! the one buffer behind both places that send again what a receiver lost (an actor to a
//! learner that took over from a crashed one, `actor::worker`; an actor host's gateway over a
//! broken link, `launcher::gateway::outbox`).
//!
//! The learner acknowledges with its [`Progress`]: once it has acknowledged incarnation `inc`
//! of actor `i` (`acked[i] == 1`, `incarnation[i] == inc`), `next_seq[i]` is one past the
//! highest sequence number it holds from it, so every transition below that has arrived (in its
//! journal, or lost for good across a link).

use std::collections::VecDeque;

use super::Progress;
use crate::state::SceneTransition;

/// Sent and not yet acknowledged transitions of actor `actor`, incarnation `incarnation`.
#[derive(Debug)]
pub struct Unacked {
    actor: usize,
    incarnation: u32,
    queue: VecDeque<SceneTransition>,
}

impl Unacked {
    /// Nothing pending yet for that actor incarnation.
    pub fn new(actor: usize, incarnation: u32) -> Self {
        Self { actor, incarnation, queue: VecDeque::new() }
    }

    /// The incarnation whose transitions these are.
    pub fn incarnation(&self) -> u32 {
        self.incarnation
    }

    /// Records transitions as sent, in sequence order.
    pub fn sent(&mut self, sent: impl IntoIterator<Item = SceneTransition>) {
        self.queue.extend(sent);
    }

    /// Whether `progress` speaks for this incarnation (the learner said hello back to it).
    pub fn is_acknowledged_by(&self, progress: &Progress) -> bool {
        progress.incarnation.get(self.actor) == Some(&self.incarnation) && progress.acked.get(self.actor).is_some_and(|&a| a != 0)
    }

    /// Drops what `progress` acknowledges; the number dropped. A progress of another
    /// incarnation, or one that has not acknowledged this one, drops nothing.
    pub fn acknowledge(&mut self, progress: &Progress) -> usize {
        if !self.is_acknowledged_by(progress) {
            return 0;
        }
        let floor = progress.next_seq[self.actor];
        let before = self.queue.len();
        while self.queue.front().is_some_and(|t| t.meta.seq < floor) {
            self.queue.pop_front();
        }
        before - self.queue.len()
    }

    /// The oldest unacknowledged sequence number, if any.
    pub fn oldest_seq(&self) -> Option<u64> {
        self.queue.front().map(|t| t.meta.seq)
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Everything held, oldest first, as one slice (to send again).
    pub fn as_slice(&mut self) -> &[SceneTransition] {
        self.queue.make_contiguous()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(seq: u64) -> SceneTransition {
        let mut t = SceneTransition::default();
        (t.meta.actor_id, t.meta.incarnation, t.meta.seq, t.meta.n_agents) = (2, 5, seq, 1);
        t
    }

    fn progress(inc: u32, acked: u8, next_seq: u64) -> Progress {
        let mut p = Progress::default();
        (p.incarnation[2], p.acked[2], p.next_seq[2]) = (inc, acked.into(), next_seq);
        p
    }

    #[test]
    fn only_this_incarnations_acknowledgement_drops_and_only_below_next_seq() {
        let mut u = Unacked::new(2, 5);
        u.sent((0..10).map(t));
        assert_eq!(u.acknowledge(&progress(4, 1, 8)), 0, "another incarnation's progress");
        assert_eq!(u.acknowledge(&progress(5, 0, 8)), 0, "not acknowledged yet");
        assert_eq!(u.acknowledge(&progress(5, 1, 4)), 4);
        assert_eq!((u.len(), u.oldest_seq()), (6, Some(4)));
        assert_eq!(u.as_slice().iter().map(|t| t.meta.seq).collect::<Vec<_>>(), (4..10).collect::<Vec<_>>());
        assert_eq!(u.acknowledge(&progress(5, 1, 100)), 6);
        assert!(u.is_empty() && u.oldest_seq().is_none());
    }
}
