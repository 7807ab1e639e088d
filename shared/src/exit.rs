//! Every exit status of yana's processes, in one table.
//!
//! The launcher, and the processes it starts (learner, evaluator, actors, gateway), tell what
//! kind of failure stopped them by their exit status; the supervisor reads it to decide
//! between restarting a process and stopping the run. Each status means one thing: the values
//! are distinct (tested), and docs/TRAINING.md's "Exit status" lists this table (tested too).

/// How a yana process ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Exit {
    /// The command did what it was asked (a training run finished or was continued to its end).
    Success,
    /// Any other failure, its causes printed.
    Failure,
    /// The learner met a non-finite loss or weight; nothing non-finite was broadcast or saved,
    /// and a restart would diverge again, so the run stops.
    Diverged,
    /// A process of a run met a failure a restart would meet again (no space left, a read-only
    /// file system, a permission denied): the run stops with what to fix.
    Recurring,
    /// An actor host's gateway was refused by the learner host (another run, another version):
    /// the actor host stops.
    Refused,
    /// An actor host's gateway could not reach its learner host for
    /// `runner.link_lost_timeout_s`: the actor host stops.
    Unreachable,
    /// Interrupted (Ctrl-C or SIGTERM; 128 + SIGINT, the shell's convention): every process
    /// stopped cleanly and `launcher --resume RUN_DIR` goes on.
    Interrupted,
}

impl Exit {
    /// Every status, in the order of the table.
    pub const ALL: [Exit; 7] = [Exit::Success, Exit::Failure, Exit::Diverged, Exit::Recurring, Exit::Refused, Exit::Unreachable, Exit::Interrupted];

    /// The process exit status.
    pub const fn code(self) -> i32 {
        match self {
            Exit::Success => 0,
            Exit::Failure => 1,
            Exit::Diverged => 3,
            Exit::Recurring => 4,
            Exit::Refused => 5,
            Exit::Unreachable => 6,
            Exit::Interrupted => 130,
        }
    }

    /// Whether a process's exit status `code` is this one.
    pub fn is(self, code: Option<i32>) -> bool {
        code == Some(self.code())
    }

    /// What the status means, one line (docs/TRAINING.md's table).
    pub const fn meaning(self) -> &'static str {
        match self {
            Exit::Success => "the command did what it was asked (a training run: its whole budget)",
            Exit::Failure => "any other failure, with its causes printed",
            Exit::Diverged => "the learner diverged (a non-finite loss; nothing non-finite was broadcast or saved; a restart would not help)",
            Exit::Recurring => "a run's own process met a failure a restart would meet again (no space, a read-only file system, a permission); the launcher then stops the run and exits 1",
            Exit::Refused => "an actor host's gateway was refused by the learner host (another run or version); the actor host then stops and exits 1",
            Exit::Unreachable => "an actor host's gateway could not reach its learner host for `runner.link_lost_timeout_s`; the actor host then stops and exits 1",
            Exit::Interrupted => "interrupted (Ctrl-C or SIGTERM): every process stopped cleanly; `launcher --resume RUN_DIR` goes on",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_has_a_value_of_its_own() {
        let codes: std::collections::BTreeSet<i32> = Exit::ALL.iter().map(|e| e.code()).collect();
        assert_eq!(codes.len(), Exit::ALL.len(), "two statuses share a value");
        for e in Exit::ALL {
            assert!(e.is(Some(e.code())) && !e.is(None));
            assert!(Exit::ALL.iter().filter(|o| o.is(Some(e.code()))).count() == 1);
        }
    }

    #[test]
    fn the_training_guide_lists_the_table() {
        let guide = include_str!("../../docs/TRAINING.md");
        for e in Exit::ALL {
            let row = format!("| {} | {} |", e.code(), e.meaning());
            assert!(guide.contains(&row), "docs/TRAINING.md's \"Exit status\" lacks the row\n{row}");
        }
    }
}
