//! What the learner has taken in, and what it has acknowledged: exactly-once counts per
//! actor ([`arrivals`]), the replay buffer, and the replay journal that makes every taken
//! transition durable before the learner's progress acknowledges it.
//!
//! The order that makes a learner crash lose nothing acknowledged: a transition is counted,
//! pushed into replay and appended to the journal at once; the journal is synced at most every
//! `runner.journal_commit_ms` (group commit); only then do the per-actor floors it covers
//! become the acknowledgement (`Progress.next_seq`) that lets an actor forget them. A
//! checkpoint of the counters is written only after a commit, so it never claims a transition
//! the journal lacks (the chaos soak found that case: a learner killed right after an
//! epoch-end checkpoint lost the few transitions taken since the last commit, because their
//! actors' resends were then taken for copies).

use crate::arrivals::{self, ActorCounts};
use crate::journal::{self, Journal, JournalError, Recovered};
use crate::replay::Replay;
use std::path::Path;
use std::time::{Duration, Instant};
use yana_shared::ipc::{MAX_ACTORS, Progress};
use yana_shared::state::SceneTransition;

/// Counts, replay and journal of one learner process.
#[derive(Debug)]
pub struct Intake {
    /// Per actor index: what arrived from it.
    pub counts: Vec<ActorCounts>,
    /// The replay buffer.
    pub replay: Replay,
    /// Scene steps taken into replay, every launch of the run included (the journal's index).
    pub inserted: u64,
    /// Transitions whose actor index no run can have: rejected, counted here.
    pub rejected_unknown: u64,
    journal: Option<Journal>,
    /// Per actor index, (incarnation, floor) as of the last commit: what progress acknowledges.
    acked: Vec<(u32, u64)>,
    last_commit: Instant,
    commit_every: Duration,
}

impl Intake {
    /// An intake that goes on from a checkpoint's `counts` and `inserted`, a replay buffer
    /// restored from a replay file written at `replay_saved_at` steps (or an empty one: 0),
    /// and the journal in `journal_dir` (`None`: no journal). Reads the journal's tail into
    /// replay (records from `replay_saved_at` on) and into the counts (records from `inserted`
    /// on), then opens it for appending. Returns the intake and what reading found.
    pub fn restore(
        counts: Vec<ActorCounts>,
        inserted: u64,
        mut replay: Replay,
        replay_saved_at: u64,
        journal_dir: Option<&Path>,
        commit_every: Duration,
    ) -> Result<(Self, Recovered), JournalError> {
        let (mut counts, mut inserted) = (counts, inserted);
        let mut found = Recovered::default();
        let mut journal = None;
        if let Some(dir) = journal_dir {
            let now = Instant::now();
            found = journal::read(dir, |index, t| {
                if index >= replay_saved_at {
                    replay.push(t);
                }
                // Records the checkpoint's counters do not hold yet. (A journal that starts past
                // them lost records in between: they count as lost.)
                if index >= inserted && arrivals::recover(&mut counts, &t, now) {
                    inserted = index + 1;
                }
            })?;
            journal = Some(Journal::open(dir, inserted.max(found.end))?);
        }
        let mut intake = Self {
            counts,
            replay,
            inserted,
            rejected_unknown: 0,
            journal,
            acked: vec![(0, 0); MAX_ACTORS],
            last_commit: Instant::now(),
            commit_every,
        };
        intake.mark_acked();
        Ok((intake, found))
    }

    /// Takes one arriving transition: counted once, validated, into replay and the journal.
    /// Returns whether it was taken (not a copy, not rejected).
    pub fn take(&mut self, t: &SceneTransition, now: Instant) -> bool {
        if (t.meta.actor_id as usize) >= MAX_ACTORS {
            self.rejected_unknown += 1;
            return false;
        }
        if !arrivals::arrive(&mut self.counts, t, now) {
            return false;
        }
        if let Some(j) = self.journal.as_mut() {
            j.append(t);
        }
        self.replay.push(*t);
        self.inserted += 1;
        true
    }

    /// Syncs what was taken to the journal and acknowledges it, if the commit interval has
    /// passed or `now_anyway` (the learner is about to wait, or to stop).
    pub fn commit_if_due(&mut self, now_anyway: bool) -> Result<(), JournalError> {
        if now_anyway || self.last_commit.elapsed() >= self.commit_every {
            self.commit()?;
        }
        Ok(())
    }

    /// Syncs what was taken to the journal, then acknowledges it.
    pub fn commit(&mut self) -> Result<(), JournalError> {
        if let Some(j) = self.journal.as_mut() {
            j.commit()?;
        }
        self.mark_acked();
        self.last_commit = Instant::now();
        Ok(())
    }

    fn mark_acked(&mut self) {
        for (a, c) in self.acked.iter_mut().zip(&self.counts) {
            *a = (c.incarnation, c.seqs.floor());
        }
    }

    /// What a checkpoint writes, the counts and the replay buffer, after a commit: so that a
    /// checkpoint never claims a transition the journal does not hold.
    pub fn for_checkpoint(&mut self) -> Result<(&[ActorCounts], &Replay), JournalError> {
        self.commit()?;
        Ok((&self.counts, &self.replay))
    }

    /// `p` with the acknowledgements: per actor index, the floor on disk at the last commit
    /// (0 for an incarnation that has not had a commit yet).
    pub fn acknowledge(&self, mut p: Progress) -> Progress {
        for (i, &(inc, floor)) in self.acked.iter().enumerate().take(p.next_seq.len()) {
            p.next_seq[i] = if inc == p.incarnation[i] { floor.min(p.next_seq[i]) } else { 0 };
        }
        p
    }

    /// A replay checkpoint (or the ring) now holds every record below `index`: the journal's
    /// segments below it are removed.
    pub fn covered_below(&mut self, index: u64) -> Result<usize, JournalError> {
        self.journal.as_mut().map_or(Ok(0), |j| j.remove_below(index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transition_codec::tests::random_transition;
    use yana_shared::ipc::{ActorReport, ReportKind};
    use yana_shared::rng::Rng;

    fn fresh() -> Vec<ActorCounts> {
        (0..MAX_ACTORS).map(|_| ActorCounts::default()).collect()
    }

    fn hello(actor: u32, inc: u32) -> ActorReport {
        ActorReport { kind: ReportKind::Hello as u32, actor_id: actor, incarnation: inc, ..ActorReport::default() }
    }

    fn from(actor: u32, inc: u32, seq: u64, rng: &mut Rng) -> SceneTransition {
        let mut t = random_transition(rng, seq);
        (t.meta.actor_id, t.meta.incarnation) = (actor, inc);
        t.completed.iter_mut().for_each(|c| *c = 0);
        t
    }

    /// A learner crash after a checkpoint: the restarted one has, from checkpoint + journal,
    /// exactly the replay and counts the first one had at its last commit, and acknowledges
    /// only what was committed.
    #[test]
    fn a_restarted_intake_has_everything_committed_and_acks_only_that() {
        let dir = std::env::temp_dir().join(format!("yana-intake-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut rng = Rng::new(5);
        let now = Instant::now();
        let (mut a, _) = Intake::restore(fresh(), 0, Replay::new(100), 0, Some(&dir), Duration::from_secs(3600)).expect("new");
        arrivals::report(&mut a.counts, &hello(0, 0), now);
        arrivals::report(&mut a.counts, &hello(1, 4), now);
        let mut checkpoint = None;
        for s in 0..40u64 {
            assert!(a.take(&from(0, 0, s, &mut rng), now));
            assert!(a.take(&from(1, 4, s, &mut rng), now));
            if s == 9 {
                a.commit().expect("commit");
                // The epoch-end checkpoint: counts and inserted, no replay file.
                checkpoint = Some((a.counts.clone(), a.inserted));
            }
            if s == 29 {
                a.commit().expect("commit");
            }
        }
        let p = a.acknowledge(arrivals::progress_message(Progress::default(), &a.counts, now));
        assert_eq!((p.next_seq[0], p.next_seq[1]), (30, 30), "acks only what was committed (40 taken)");
        assert!(!a.take(&from(0, 0, 5, &mut rng), now), "a copy is not taken again");
        // The learner dies here: records 30..40 were never acknowledged.
        let held: Vec<SceneTransition> = a.replay.iter().collect();
        drop(a);
        let (counts, inserted) = checkpoint.expect("checkpoint");
        let mut counts = counts;
        counts.iter_mut().for_each(|c| c.acked = false);
        let (b, found) = Intake::restore(counts, inserted, Replay::new(100), 0, Some(&dir), Duration::from_secs(3600)).expect("restore");
        assert_eq!((found.records, found.end, b.inserted), (60, 60, 60));
        let back: Vec<SceneTransition> = b.replay.iter().collect();
        assert_eq!(back[..], held[..60], "replay holds every committed transition, in order");
        assert_eq!((b.counts[0].received, b.counts[0].seqs.floor(), b.counts[1].received, b.counts[1].incarnation), (30, 30, 30, 4));
        let p = b.acknowledge(arrivals::progress_message(Progress::default(), &b.counts, now));
        assert_eq!((p.next_seq[0], p.next_seq[1]), (30, 30));
        // The actors send again what was not acknowledged; the copies of committed ones drop.
        let mut b = b;
        arrivals::report(&mut b.counts, &ActorReport { resend_from: 25, ..hello(0, 0) }, now);
        let mut rng2 = Rng::new(9);
        let taken = (25..40).filter(|&s| b.take(&from(0, 0, s, &mut rng2), now)).count();
        assert_eq!(taken, 10);
        assert_eq!(b.counts[0].received, 40);
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    /// The case the chaos soak found: transitions taken, then a checkpoint, then a crash
    /// before the next group commit. The checkpoint's counters hold them, so the journal must.
    #[test]
    fn a_checkpoint_never_claims_what_the_journal_lacks() {
        let dir = std::env::temp_dir().join(format!("yana-intake-ckpt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut rng = Rng::new(6);
        let now = Instant::now();
        let (mut a, _) = Intake::restore(fresh(), 0, Replay::new(100), 0, Some(&dir), Duration::from_secs(3600)).expect("new");
        arrivals::report(&mut a.counts, &hello(0, 0), now);
        (0..7).for_each(|s| assert!(a.take(&from(0, 0, s, &mut rng), now)));
        let (counts, _) = a.for_checkpoint().expect("checkpoint");
        let (counts, inserted) = (counts.to_vec(), a.inserted);
        a.take(&from(0, 0, 7, &mut rng), now);
        drop(a); // killed before the next commit
        let (b, found) = Intake::restore(counts, inserted, Replay::new(100), 0, Some(&dir), Duration::from_secs(3600)).expect("restore");
        assert_eq!((found.records, b.inserted, b.replay.len(), b.counts[0].seqs.floor()), (7, 7, 7, 7));
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
