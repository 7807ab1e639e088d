//! The learner's counters at its last checkpoint, `checkpoint/learner_state.toml`, so that a
//! restarted learner keeps counting where it stopped: scene steps, epochs, the weights
//! version, the training time, and per actor index its transition counts and where its
//! schedules stood (episodes, goal distance, exploration noise: what its actor goes on from).
//!
//! ```toml
//! # learner counters at the last checkpoint
//! inserted = 1234
//! epoch = 1
//! weights_version = 3
//! time_s = 1.5
//! replay_saved_at = 1000
//!
//! [[actors]]
//! actor = 0
//! incarnation = 1
//! sent = 700
//! received = 698
//! rejected = 0
//! past_sent = 0
//! past_received = 0
//! newest_policy = 3
//! next_seq = 698
//! episodes = 12
//! max_goal_distance = 2.3
//! noise_std = 0.81
//! ```
//!
//! Read and written through serde: an unknown key, a missing one, a value of the wrong type,
//! an actor index out of range or given twice is an error naming the file and the field,
//! never a line skipped. `actors` may be absent (no actor sent anything yet).

use crate::arrivals::{ActorCounts, SeqSet};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use yana_shared::ipc::{ActorSchedule, MAX_ACTORS};
use yana_shared::run::write_atomic;

/// Counters of the learner that a restart must continue from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LearnerState {
    /// Scene steps inserted into replay.
    pub inserted: u64,
    /// Epochs closed.
    pub epoch: u32,
    /// Latest weights version broadcast.
    pub weights_version: u64,
    /// Seconds of training before this process started.
    pub time_s: f64,
    /// `inserted` when the replay file (`replay.bin`) was last written: it holds the
    /// transitions below this index, and the replay journal those from it on.
    pub replay_saved_at: u64,
}

/// The file: the counters, then one table per actor index that has counted anything.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateFile {
    inserted: u64,
    epoch: u32,
    weights_version: u64,
    time_s: f64,
    replay_saved_at: u64,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    actors: Vec<ActorEntry>,
}

/// One actor index's counts: the fields of [`ActorCounts`] a restart keeps.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActorEntry {
    actor: usize,
    incarnation: u32,
    sent: u64,
    received: u64,
    rejected: u64,
    past_sent: u64,
    past_received: u64,
    newest_policy: u64,
    next_seq: u64,
    /// [`ActorSchedule`]'s fields; absent in a file written before they were kept (an actor
    /// then starts its schedules afresh, as it did then).
    #[serde(default)]
    episodes: u64,
    #[serde(default)]
    max_goal_distance: f32,
    #[serde(default)]
    noise_std: f32,
}

/// Why the learner state could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LearnerStateError {
    /// Reading or writing failed.
    #[error("learner state {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed TOML, an unknown or missing key, or a value of the wrong type or range.
    #[error("learner state {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, which names the key and the line.
        message: String,
    },
    /// An actor entry that parses but cannot be: an index out of range or given twice.
    #[error("learner state {path}: {field}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `actors[2].actor`.
        field: String,
        /// What is wrong.
        problem: String,
    },
}

impl LearnerState {
    /// The TOML text of these counters and of every actor index in `counts` that counted
    /// anything.
    pub fn to_toml(&self, counts: &[ActorCounts]) -> String {
        let actors = counts
            .iter()
            .enumerate()
            .filter(|(_, c)| c.sent + c.received + c.past_sent + c.past_received + c.rejected > 0 || c.schedule.is_started())
            .map(|(actor, c)| ActorEntry {
                actor,
                incarnation: c.incarnation,
                sent: c.sent,
                received: c.received,
                rejected: c.rejected,
                past_sent: c.past_sent,
                past_received: c.past_received,
                newest_policy: c.newest_policy,
                next_seq: c.seqs.floor(),
                episodes: c.schedule.episodes,
                max_goal_distance: c.schedule.max_goal_distance,
                noise_std: c.schedule.noise_std,
            })
            .collect();
        let file = StateFile { inserted: self.inserted, epoch: self.epoch, weights_version: self.weights_version, time_s: self.time_s, replay_saved_at: self.replay_saved_at, actors };
        let body = toml::to_string(&file).expect("a learner state always serialises");
        format!("# learner counters at the last checkpoint\n{body}")
    }

    /// Parses the text of `path` (which only names it in errors), setting the counts of
    /// every actor index it lists in `counts` (which must have [`MAX_ACTORS`] entries, or as
    /// many as indices are allowed); indices it does not list are left as they are.
    pub fn from_toml(text: &str, path: &Path, counts: &mut [ActorCounts]) -> Result<Self, LearnerStateError> {
        let file: StateFile = toml::from_str(text).map_err(|e| LearnerStateError::Parse { path: path.to_path_buf(), message: e.to_string() })?;
        let invalid = |k: usize, field: &str, problem: String| LearnerStateError::Invalid { path: path.to_path_buf(), field: format!("actors[{k}].{field}"), problem };
        let mut seen = vec![false; counts.len()];
        for (k, a) in file.actors.iter().enumerate() {
            match seen.get_mut(a.actor) {
                None => return Err(invalid(k, "actor", format!("{} is not an actor index (0..{})", a.actor, counts.len()))),
                Some(true) => return Err(invalid(k, "actor", format!("actor {} is listed twice", a.actor))),
                Some(s) => *s = true,
            }
            for (name, v) in [("max_goal_distance", a.max_goal_distance), ("noise_std", a.noise_std)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(invalid(k, name, format!("must be finite and >= 0, got {v}")));
                }
            }
        }
        for a in &file.actors {
            counts[a.actor] = ActorCounts {
                seqs: SeqSet::from_floor(a.next_seq),
                incarnation: a.incarnation,
                sent: a.sent,
                received: a.received,
                rejected: a.rejected,
                past_sent: a.past_sent,
                past_received: a.past_received,
                newest_policy: a.newest_policy,
                schedule: ActorSchedule { episodes: a.episodes, max_goal_distance: a.max_goal_distance, noise_std: a.noise_std },
                ..ActorCounts::default()
            };
        }
        Ok(Self { inserted: file.inserted, epoch: file.epoch, weights_version: file.weights_version, time_s: file.time_s, replay_saved_at: file.replay_saved_at })
    }
}

/// Writes the counters and `counts` to `path` atomically.
pub fn save(path: &Path, state: &LearnerState, counts: &[ActorCounts]) -> Result<(), LearnerStateError> {
    let text = state.to_toml(counts);
    write_atomic(path, text.as_bytes()).map_err(|source| LearnerStateError::Io { path: path.to_path_buf(), source })
}

/// Reads `path` into the counters it returns and `counts`; `Ok(None)` if it does not exist.
pub fn load(path: &Path, counts: &mut [ActorCounts]) -> Result<Option<LearnerState>, LearnerStateError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(LearnerStateError::Io { path: path.to_path_buf(), source }),
    };
    LearnerState::from_toml(&text, path, counts).map(Some)
}

/// Fresh counts for every actor index a run can have.
pub fn fresh_counts() -> Vec<ActorCounts> {
    (0..MAX_ACTORS).map(|_| ActorCounts::default()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts() -> Vec<ActorCounts> {
        let mut c = fresh_counts();
        c[0] = ActorCounts { incarnation: 2, sent: 700, received: 698, rejected: 1, past_sent: 50, past_received: 49, newest_policy: 3, seqs: SeqSet::from_floor(698), ..ActorCounts::default() };
        c[5] = ActorCounts { incarnation: 1 << 16, sent: 9, received: 9, newest_policy: u64::MAX, seqs: SeqSet::from_floor(9), ..ActorCounts::default() };
        c[0].schedule = ActorSchedule { episodes: 12, max_goal_distance: 2.3, noise_std: 0.81 };
        // An index that reported an episode before it sent anything counts too.
        c[7].schedule = ActorSchedule { episodes: 1, max_goal_distance: 1.5, noise_std: 1.0 };
        c
    }

    #[test]
    fn round_trip_keeps_the_counters_and_every_actor_that_counted() {
        let dir = std::env::temp_dir().join(format!("yana-learner-state-{}", std::process::id()));
        let p = dir.join("learner_state.toml");
        let s = LearnerState { inserted: 1234, epoch: 2, weights_version: 17, time_s: 81.25, replay_saved_at: 1000 };
        save(&p, &s, &counts()).expect("save");
        let text = std::fs::read_to_string(&p).expect("read");
        assert!(text.contains("[[actors]]\nactor = 5\nincarnation = 65536\n"), "{text}");
        let mut back = fresh_counts();
        assert_eq!(load(&p, &mut back).expect("load"), Some(s));
        for (a, b) in back.iter().zip(counts()) {
            assert_eq!((a.incarnation, a.sent, a.received, a.rejected, a.past_sent, a.past_received, a.newest_policy, a.seqs.floor(), a.schedule),
                (b.incarnation, b.sent, b.received, b.rejected, b.past_sent, b.past_received, b.newest_policy, b.seqs.floor(), b.schedule));
        }
        // A file written before the schedules were kept loads, every schedule fresh.
        let old: String = text.lines().filter(|l| !["episodes", "max_goal_distance", "noise_std"].iter().any(|k| l.starts_with(k))).map(|l| format!("{l}\n")).collect();
        let mut back = fresh_counts();
        assert_eq!(LearnerState::from_toml(&old, &p, &mut back).expect("an old file loads"), s);
        assert!(back.iter().all(|c| !c.schedule.is_started()) && back[0].sent == 700);
        // Without actors (a run that has not heard from one yet), and the launcher's view.
        save(&p, &s, &fresh_counts()).expect("save");
        assert_eq!(load(&p, &mut fresh_counts()).expect("load"), Some(s));
        assert_eq!(load(&dir.join("missing.toml"), &mut fresh_counts()).expect("missing is no state"), None);
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn malformed_files_are_errors_naming_the_file_and_the_field() {
        let p = Path::new("/runs/r1/checkpoint/learner_state.toml");
        let head = "inserted = 1\nepoch = 1\nweights_version = 1\ntime_s = 1.0\nreplay_saved_at = 0\n";
        let actor = |extra: &str| format!("{head}[[actors]]\nactor = 3\nincarnation = 1\nsent = 1\nreceived = 1\nrejected = 0\npast_sent = 0\npast_received = 0\nnewest_policy = 0\nnext_seq = 1\n{extra}");
        for (text, field) in [
            ("inserted = 1\nepoch = 1\nweights_version = 1\nreplay_saved_at = 0\n".to_string(), "time_s"),
            ("inserted = 1\nepoch = 1\nweights_version = 1\ntime_s = 1.0\n".to_string(), "replay_saved_at"),
            (format!("{head}epochs = 3\n"), "epochs"),
            (head.replace("epoch = 1", "epoch = \"one\""), "epoch"),
            (head.replace("epoch = 1", "epoch = -1"), "epoch"),
            (head.replace(" = 1\nweights", " == 1\nweights"), "epoch"),
            (actor("sent_twice = 1\n"), "sent_twice"),
            (actor("").replace("next_seq = 1\n", ""), "next_seq"),
            (actor("").replace("incarnation = 1", "incarnation = 4294967296"), "incarnation"),
            (actor("").replace("actor = 3", "actor = 64"), "actors[0].actor"),
            (actor("noise_std = nan\n"), "actors[0].noise_std"),
            (actor("max_goal_distance = -1.0\n"), "actors[0].max_goal_distance"),
            (actor("episodes = -3\n"), "episodes"),
            (format!("{}{}", actor(""), actor("").trim_start_matches(head)), "actors[1].actor"),
            ("actor_0 = \"1 2 3 4 5 6 7 8\"\n".to_string(), "actor_0"),
        ] {
            let e = LearnerState::from_toml(&text, p, &mut fresh_counts()).expect_err(&text).to_string();
            assert!(e.contains("/runs/r1/checkpoint/learner_state.toml") && e.contains(field), "{text}\n=> {e}");
        }
    }
}
