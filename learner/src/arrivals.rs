//! What arrived from each actor: counts per actor index and incarnation, and exactly-once
//! acceptance of transitions. Pure: the worker feeds it reports and transitions.
//!
//! Inside a host, transitions arrive once and in order. Between hosts a gateway may send
//! one again (a link broke before the learner acknowledged it, see the launcher's
//! `gateway::outbox`), and what was sent after a lost one may arrive before its resent copy.
//! So each incarnation keeps a [`SeqSet`] of the sequence numbers it received: a copy of one
//! in the set is dropped, a late one that fills a gap is taken. The set's floor (every
//! number below it arrived, or went to a learner that is gone) is the acknowledgement that
//! the progress message carries as `next_seq`.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};
use yana_shared::ipc::{ActorReport, ActorSchedule, Progress, ReportKind};
use yana_shared::state::SceneTransition;

/// Gaps a [`SeqSet`] keeps open at most, in sequence numbers past its floor: a transition
/// that far ahead of a gap declares the gap lost (its resend is not coming).
pub const MAX_REORDER: u64 = 1 << 16;

/// The sequence numbers received from one actor incarnation.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SeqSet {
    /// Every number below it was received (or given up).
    floor: u64,
    /// Numbers at or above the floor that were received, past a gap.
    above: BTreeSet<u64>,
}

impl SeqSet {
    /// A set whose numbers below `floor` count as received.
    pub fn from_floor(floor: u64) -> Self {
        Self { floor, above: BTreeSet::new() }
    }

    /// Every number below this was received (or given up).
    pub fn floor(&self) -> u64 {
        self.floor
    }

    /// Adds `seq`; false if it was there already.
    pub fn insert(&mut self, seq: u64) -> bool {
        if seq < self.floor {
            return false;
        }
        if seq == self.floor && self.above.is_empty() {
            // In order, the only case inside a host: no allocation.
            self.floor += 1;
            return true;
        }
        if !self.above.insert(seq) {
            return false;
        }
        self.settle();
        if seq.saturating_sub(self.floor) > MAX_REORDER {
            self.raise_floor(seq - MAX_REORDER);
        }
        true
    }

    /// Counts every number below `to` as received (what went to a learner that is gone).
    pub fn raise_floor(&mut self, to: u64) {
        if to > self.floor {
            self.floor = to;
            self.above = self.above.split_off(&to);
            self.settle();
        }
    }

    fn settle(&mut self) {
        while self.above.first() == Some(&self.floor) {
            self.above.pop_first();
            self.floor += 1;
        }
    }
}

/// Per actor index: what arrived from its current incarnation, and from earlier ones.
#[derive(Clone, Debug, Default)]
pub struct ActorCounts {
    /// The current incarnation.
    pub incarnation: u32,
    /// Whether the learner accepted its hello.
    pub acked: bool,
    /// Transitions of the current incarnation received (each once).
    pub received: u64,
    /// The count the actor last reported having sent.
    pub sent: u64,
    /// Whether it said goodbye.
    pub goodbye: bool,
    /// Transitions rejected by validation.
    pub rejected: u64,
    /// Newest policy version seen in this actor's transitions.
    pub newest_policy: u64,
    /// Sent and received of incarnations that ended before this one.
    pub past_sent: u64,
    /// See `past_sent`.
    pub past_received: u64,
    /// The sequence numbers of the current incarnation received.
    pub seqs: SeqSet,
    /// Copies of transitions that had arrived already (a gateway's resends), dropped.
    pub duplicates: u64,
    /// When this actor was last heard from (a report or a transition).
    pub last_seen: Option<Instant>,
    /// Where its schedules stood at its latest episode report, of this incarnation or an
    /// earlier one: what a new incarnation starts from.
    pub schedule: ActorSchedule,
}

/// An actor counts as live (for the actors' shares of the steps) while it was heard from
/// within this time and has not said goodbye.
pub const LIVE_WINDOW: Duration = Duration::from_secs(5);

/// The incarnation a new one replaced, and what it had sent and what had arrived of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Replaced {
    /// The old incarnation.
    pub incarnation: u32,
    /// What it reported having sent.
    pub sent: u64,
    /// What arrived of it.
    pub received: u64,
}

/// What a report changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reported {
    /// A new incarnation replaced the one counted before (its counts became history).
    pub replaced: Option<Replaced>,
    /// The actor's hello was accepted now: it needs the ack, and weights.
    pub acked: bool,
}

/// Counts one report against its actor. A new incarnation of an actor index makes what
/// the old one sent and what arrived of it history. The same incarnation saying hello to a
/// restarted learner (counts restored from the checkpoint and the journal, not yet acked)
/// keeps its counts; it sends again what it still holds (from `resend_from` on), and what
/// below that never arrived counts as lost.
pub fn report(counts: &mut [ActorCounts], r: &ActorReport, now: Instant) -> Reported {
    let mut out = Reported::default();
    let Some(c) = counts.get_mut(r.actor_id as usize) else { return out };
    if r.incarnation != c.incarnation {
        out.replaced = Some(Replaced { incarnation: c.incarnation, sent: c.sent, received: c.received });
        *c = ActorCounts {
            incarnation: r.incarnation,
            // What arrived was sent, even if the old one died before reporting it.
            past_sent: c.past_sent + c.sent.max(c.received),
            past_received: c.past_received + c.received,
            rejected: c.rejected,
            duplicates: c.duplicates,
            newest_policy: c.newest_policy,
            schedule: c.schedule,
            ..ActorCounts::default()
        };
    }
    c.sent = c.sent.max(r.sent);
    c.last_seen = Some(now);
    match r.kind() {
        Some(ReportKind::Hello) if !c.acked => {
            c.acked = true;
            c.seqs.raise_floor(r.resend_from);
            out.acked = true;
        }
        Some(ReportKind::Goodbye) => c.goodbye = true,
        Some(ReportKind::Episode) => c.schedule = ActorSchedule::of(r),
        _ => {}
    }
    out
}

/// Counts a transition read back from the replay journal by a restarted learner, as
/// [`arrive`] counted it the first time: one of an incarnation newer than the counts' makes
/// the older one history, as that incarnation's hello did. Returns whether it goes into
/// replay (always, for a journal written by [`arrive`]'s accepted transitions).
pub fn recover(counts: &mut [ActorCounts], t: &SceneTransition, now: Instant) -> bool {
    if let Some(c) = counts.get(t.meta.actor_id as usize)
        && t.meta.incarnation > c.incarnation
    {
        let hello = ActorReport { kind: ReportKind::Hello as u32, actor_id: t.meta.actor_id, incarnation: t.meta.incarnation, ..ActorReport::default() };
        report(counts, &hello, now);
        // Not acknowledged by this learner yet: the actor must say hello to it.
        counts[t.meta.actor_id as usize].acked = false;
    }
    arrive(counts, t, now)
}

/// Counts one arriving transition against its actor and says whether it goes into replay:
/// a copy of one that arrived already is dropped, one that fails validation is rejected, a
/// late one from an incarnation that ended counts for that incarnation.
pub fn arrive(counts: &mut [ActorCounts], t: &SceneTransition, now: Instant) -> bool {
    let Some(c) = counts.get_mut(t.meta.actor_id as usize) else { return false };
    if t.meta.incarnation != c.incarnation {
        c.past_received += 1;
    } else if !c.seqs.insert(t.meta.seq) {
        c.duplicates += 1;
        return false;
    } else {
        c.received += 1;
        c.last_seen = Some(now);
    }
    if t.validate().is_err() {
        c.rejected += 1;
        return false;
    }
    c.newest_policy = c.newest_policy.max(t.meta.policy_version);
    true
}

/// The learner's progress message: `base` with, per actor index, what arrived and where its
/// schedules stand, and the number of live actors.
pub fn progress_message(base: Progress, counts: &[ActorCounts], now: Instant) -> Progress {
    let mut p = base;
    for (i, c) in counts.iter().enumerate().take(p.received.len()) {
        (p.received[i], p.next_seq[i], p.incarnation[i], p.acked[i]) = (c.received, c.seqs.floor(), c.incarnation, c.acked as u8);
        p.schedule[i] = c.schedule;
    }
    p.actors = counts.iter().filter(|c| c.acked && !c.goodbye && c.last_seen.is_some_and(|t| now.duration_since(t) < LIVE_WINDOW)).count() as u32;
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use yana_shared::ipc::MAX_ACTORS;

    fn t(actor: u32, inc: u32, seq: u64) -> SceneTransition {
        let mut t = SceneTransition::default();
        (t.meta.actor_id, t.meta.incarnation, t.meta.seq, t.meta.n_agents) = (actor, inc, seq, 1);
        t
    }

    fn hello(actor: u32, inc: u32, sent: u64) -> ActorReport {
        ActorReport { kind: ReportKind::Hello as u32, actor_id: actor, incarnation: inc, sent, resend_from: sent, ..ActorReport::default() }
    }

    #[test]
    fn a_seq_set_takes_each_number_once_and_fills_gaps() {
        let mut s = SeqSet::default();
        assert!(s.insert(0) && s.insert(1));
        assert!(!s.insert(1), "a copy");
        // 2..4 lost on a link, 5 and 6 arrive first, then the resends of 2..=6.
        assert!(s.insert(5) && s.insert(6));
        assert_eq!(s.floor(), 2);
        let resent: Vec<bool> = (2..=6).map(|q| s.insert(q)).collect();
        assert_eq!(resent, [true, true, true, false, false]);
        assert_eq!(s.floor(), 7);
        assert!(s.above.is_empty());
    }

    #[test]
    fn a_gap_too_far_behind_is_given_up_and_a_raised_floor_drops_what_is_below() {
        let mut s = SeqSet::default();
        s.insert(0);
        assert!(s.insert(MAX_REORDER + 10));
        assert_eq!(s.floor(), 10, "the gap 1..=9 is given up");
        assert!(!s.insert(3));
        let mut s = SeqSet::from_floor(10);
        s.insert(12);
        s.raise_floor(12);
        assert_eq!(s.floor(), 13);
    }

    #[test]
    fn transitions_count_once_per_incarnation_and_late_ones_count_for_their_own() {
        let now = Instant::now();
        let mut counts: Vec<ActorCounts> = (0..MAX_ACTORS).map(|_| ActorCounts::default()).collect();
        assert!(report(&mut counts, &hello(3, 7, 0), now).acked);
        assert!(arrive(&mut counts, &t(3, 7, 0), now));
        assert!(arrive(&mut counts, &t(3, 7, 2), now));
        assert!(!arrive(&mut counts, &t(3, 7, 2), now), "a resent copy");
        assert!(arrive(&mut counts, &t(3, 7, 1), now), "a late one filling the gap");
        let p = progress_message(Progress::default(), &counts, now);
        assert_eq!((p.received[3], p.next_seq[3], p.incarnation[3], p.acked[3], p.actors), (3, 3, 7, 1, 1));
        assert_eq!(counts[3].duplicates, 1);
        // A new incarnation: the old one's counts become history, and a late transition of
        // the old one counts there rather than as the new one's.
        let r = report(&mut counts, &hello(3, 8, 0), now);
        assert_eq!(r, Reported { replaced: Some(Replaced { incarnation: 7, sent: 0, received: 3 }), acked: true });
        assert!(arrive(&mut counts, &t(3, 7, 3), now));
        assert!(arrive(&mut counts, &t(3, 8, 0), now));
        assert_eq!((counts[3].received, counts[3].past_received, counts[3].seqs.floor()), (1, 4, 1));
        // The same incarnation saying hello again (to a restarted learner) after sending 50,
        // of which it holds none any more: those below 50 that never arrived are lost.
        counts[3].acked = false;
        report(&mut counts, &hello(3, 8, 50), now);
        assert_eq!(counts[3].seqs.floor(), 50);
        assert!(arrive(&mut counts, &t(3, 8, 50), now));
        // Unknown actors and invalid transitions are not taken.
        assert!(!arrive(&mut counts, &t(MAX_ACTORS as u32, 0, 0), now));
        let mut bad = t(3, 8, 51);
        bad.meta.n_agents = 0;
        assert!(!arrive(&mut counts, &bad, now));
        assert_eq!(counts[3].rejected, 1);
        // A restarted learner reading its journal counts as the first learner did: from the
        // checkpoint's counts (incarnation 8 after one transition), the journal's records.
        let mut first: Vec<ActorCounts> = (0..MAX_ACTORS).map(|_| ActorCounts::default()).collect();
        let journal = [t(2, 0, 0), t(2, 0, 1), t(2, 1, 0), t(2, 0, 2), t(2, 1, 1)];
        report(&mut first, &hello(2, 0, 0), now);
        let mut at_ckpt = None;
        for (k, x) in journal.iter().enumerate() {
            if x.meta.incarnation == 1 && first[2].incarnation == 0 {
                report(&mut first, &hello(2, 1, 0), now);
            }
            assert!(arrive(&mut first, x, now));
            if k == 0 {
                at_ckpt = Some(first.clone());
            }
        }
        let mut again = at_ckpt.expect("checkpoint");
        again[2].acked = false;
        journal[1..].iter().for_each(|x| assert!(recover(&mut again, x, now)));
        let key = |c: &ActorCounts| (c.incarnation, c.received, c.past_received, c.past_sent, c.seqs.floor());
        assert_eq!(key(&again[2]), key(&first[2]));
        assert_eq!(key(&again[2]), (1, 2, 3, 2, 2));
        assert!(!again[2].acked, "the actor must say hello to the restarted learner");
        // An episode report moves the index's schedule; a new incarnation keeps it (it starts
        // from there) and the progress message carries it; other reports leave it.
        let episode = ActorReport { kind: ReportKind::Episode as u32, actor_id: 3, incarnation: 8, episodes: 41, max_goal_distance: 2.7, noise_std: 0.5, ..ActorReport::default() };
        report(&mut counts, &episode, now);
        report(&mut counts, &ActorReport { kind: ReportKind::Heartbeat as u32, ..episode }, now);
        report(&mut counts, &hello(3, 9, 0), now);
        let want = ActorSchedule { episodes: 41, max_goal_distance: 2.7, noise_std: 0.5 };
        assert_eq!(counts[3].schedule, want);
        assert_eq!(progress_message(Progress::default(), &counts, now).schedule[3], want);
        assert!(!progress_message(Progress::default(), &counts, now).schedule[2].is_started());
        // An actor not heard from within the live window does not count as live.
        let later = now + LIVE_WINDOW * 2;
        assert_eq!(progress_message(Progress::default(), &counts, later).actors, 0);
    }
}
