//! A run directory: where every process of a run finds the configuration and writes its
//! results. Paths are defined here once.
//!
//! ```text
//! RUN_DIR/
//!   config.toml        the configuration in force (written by the launcher)
//!   run_id             the run's id, which names its shared-memory services
//!   metrics.csv        time_s,scene_steps,updates,name,value (learner)
//!   counts.csv         per actor: sent, received, lost (learner, at the end)
//!   epochs.csv         one row per epoch's evaluation (evaluator; `eval.csv` in runs made
//!                      before 2026-12-19, still read and appended to when resumed)
//!   checkpoint/        the latest learner checkpoint: learner.ckpt, learner_state.toml (its
//!                      counters), replay.bin (the replay buffer, when saved), journal/ (every
//!                      transition acknowledged since)
//!   best/              the actor weights of the best evaluation so far (actor.bpk, model.toml);
//!                      after training, of the checkpoint chosen by the validation set
//!   snapshots/         the actor weights that closed each epoch (epoch-0001.bpk, ...)
//!   selection.csv      the checkpoint choice: each candidate's validation score (launcher)
//!   events.out.tfevents.*  the metrics as TensorBoard event files (learner)
//!   logs/<role>.log    each process's log lines (launcher)
//!   launches           how many times the run was launched (launcher)
//!   resumes.log        what each `--resume --set` changed (launcher)
//!   hosts.toml         the actor hosts that joined (a multi-host run's learner host)
//!   grant.toml         this host's place in a multi-host run (an actor host)
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The paths of a run directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunPaths {
    /// The directory itself.
    pub dir: PathBuf,
}

impl RunPaths {
    /// Paths under `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }
    /// The configuration in force.
    pub fn config(&self) -> PathBuf {
        self.dir.join("config.toml")
    }
    /// The run id.
    pub fn run_id(&self) -> PathBuf {
        self.dir.join("run_id")
    }
    /// Scalar metrics, long format.
    pub fn metrics(&self) -> PathBuf {
        self.dir.join("metrics.csv")
    }
    /// Transition counts per actor.
    pub fn counts(&self) -> PathBuf {
        self.dir.join("counts.csv")
    }
    /// The in-training evaluation, one row per epoch (not `launcher eval`'s `eval.csv` tables).
    /// A run directory made before the file had this name keeps its `eval.csv`, which is then
    /// the one read and appended to.
    pub fn epochs(&self) -> PathBuf {
        let (now, before) = (self.dir.join("epochs.csv"), self.dir.join("eval.csv"));
        if !now.exists() && before.is_file() { before } else { now }
    }
    /// The latest learner checkpoint file.
    pub fn checkpoint(&self) -> PathBuf {
        self.checkpoint_dir().join("learner.ckpt")
    }
    /// The best model's actor weights.
    pub fn best_actor(&self) -> PathBuf {
        self.best_dir().join("actor.bpk")
    }
    /// What the best model is (version, epoch, variant, evaluation), as TOML.
    pub fn best_info(&self) -> PathBuf {
        self.best_dir().join("model.toml")
    }
    /// The actor weights that closed epoch `epoch` (the learner's broadcast format).
    pub fn snapshot(&self, epoch: u32) -> PathBuf {
        self.snapshots_dir().join(format!("epoch-{epoch:04}.bpk"))
    }
    /// The checkpoint choice by the validation set: one row per candidate.
    pub fn selection(&self) -> PathBuf {
        self.dir.join("selection.csv")
    }
    /// The directory of the learner's checkpoint files.
    pub fn checkpoint_dir(&self) -> PathBuf {
        self.dir.join("checkpoint")
    }
    /// The learner's counters at its checkpoint.
    pub fn learner_state(&self) -> PathBuf {
        self.checkpoint_dir().join("learner_state.toml")
    }
    /// The replay buffer saved with a checkpoint.
    pub fn replay(&self) -> PathBuf {
        self.checkpoint_dir().join("replay.bin")
    }
    /// The replay journal: every transition acknowledged since the checkpoint.
    pub fn journal(&self) -> PathBuf {
        self.checkpoint_dir().join("journal")
    }
    /// The best model's directory (`actor.bpk`, `model.toml`).
    pub fn best_dir(&self) -> PathBuf {
        self.dir.join("best")
    }
    /// The directory of the epochs' closing weights.
    pub fn snapshots_dir(&self) -> PathBuf {
        self.dir.join("snapshots")
    }
    /// The directory of the processes' logs.
    pub fn logs_dir(&self) -> PathBuf {
        self.dir.join("logs")
    }
    /// The log of the process with role `role` (`learner`, `evaluator`, `actor-0`, ...).
    pub fn log(&self, role: &str) -> PathBuf {
        self.logs_dir().join(format!("{role}.log"))
    }
    /// How many times the run was launched.
    pub fn launches(&self) -> PathBuf {
        self.dir.join("launches")
    }
    /// What each `--resume --set` changed.
    pub fn resumes_log(&self) -> PathBuf {
        self.dir.join("resumes.log")
    }
    /// The actor hosts that joined a multi-host run (on its learner host).
    pub fn hosts(&self) -> PathBuf {
        self.dir.join("hosts.toml")
    }
    /// The actor hosts' links, as the learner host's gateway sees them (on its learner host).
    pub fn links(&self) -> PathBuf {
        self.dir.join("links.toml")
    }
    /// What the join granted this actor host.
    pub fn grant(&self) -> PathBuf {
        self.dir.join("grant.toml")
    }
    /// A TensorBoard event file of the run, named as TensorBoard expects.
    pub fn tensorboard_events(&self, secs: u64, host: &str, pid: u32) -> PathBuf {
        self.dir.join(format!("events.out.tfevents.{secs}.{host}.{pid}.yana"))
    }
}

/// Writes `bytes` to `path` so that `path` holds either its old content or the new one, never
/// a part: see [`write_atomic_with`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// The one atomic writer of the project: creates `path`'s directory if missing, lets `write`
/// fill a temporary file beside `path` (stream through a `BufWriter` for large files, and
/// flush it), fsyncs the file, renames it over `path` and fsyncs the directory, so that a
/// crash or a full disk leaves either the old file or the new one. Any failure, the
/// directory's fsync included, is returned, and the temporary file is removed.
pub fn write_atomic_with<F>(path: &Path, write: F) -> std::io::Result<()>
where
    F: FnOnce(&mut std::fs::File) -> std::io::Result<()>,
{
    /// Tells apart the temporaries of two threads of one process writing the same file.
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.{}.tmp", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed)));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        // Make the rename itself durable.
        std::fs::File::open(dir)?.sync_all()
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Whether `e` is a failure that a restarted process would meet again at once: no space (or
/// quota) left, a read-only file system, a permission denied. Waiting would not help either
/// unless someone acts, so the run stops and says what to fix (docs/FAULTS.md).
pub fn is_recurring(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::{PermissionDenied, QuotaExceeded, ReadOnlyFilesystem, StorageFull};
    matches!(e.kind(), StorageFull | QuotaExceeded | ReadOnlyFilesystem | PermissionDenied)
        // ENOSPC, EDQUOT, EROFS, EACCES, EPERM, where the kind is not mapped.
        || matches!(e.raw_os_error(), Some(28 | 122 | 30 | 13 | 1))
}

/// The environment variable through which the launcher gives its children its pid, so that a
/// child that starts after the launcher already died (it is then a child of init from its
/// first instruction) still sees that it is orphaned.
pub const PARENT_PID_ENV: &str = "YANA_LAUNCHER_PID";

/// Tells a child process that the launcher that started it is gone (killed with SIGKILL, say):
/// the child is then re-parented, and should stop cleanly rather than run on unsupervised.
#[derive(Clone, Copy, Debug)]
pub struct ParentWatch {
    parent: u32,
}

impl ParentWatch {
    /// Watches the launcher named by [`PARENT_PID_ENV`], or else the current parent.
    pub fn new() -> Self {
        let named = std::env::var(PARENT_PID_ENV).ok().and_then(|v| v.parse().ok());
        Self { parent: named.unwrap_or_else(std::os::unix::process::parent_id) }
    }

    /// Whether the parent this watch was made under has died.
    pub fn parent_gone(&self) -> bool {
        std::os::unix::process::parent_id() != self.parent
    }
}

impl Default for ParentWatch {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_of_a_run_directory_is_named_once_and_in_the_layout() {
        let p = RunPaths::new("/r");
        let all = [
            p.config(), p.run_id(), p.metrics(), p.counts(), p.epochs(), p.checkpoint(), p.learner_state(), p.replay(), p.journal(),
            p.best_actor(), p.best_info(), p.snapshot(1), p.selection(), p.log("learner"), p.launches(), p.resumes_log(), p.hosts(),
            p.grant(), p.tensorboard_events(1, "h", 2),
        ];
        let distinct: std::collections::BTreeSet<_> = all.iter().collect();
        assert_eq!(distinct.len(), all.len(), "two files share a path");
        let layout = include_str!("run.rs").split("```").nth(1).expect("the layout block").to_string();
        for f in &all {
            assert!(f.starts_with("/r"), "{}", f.display());
            let name = f.file_name().and_then(|n| n.to_str()).expect("name");
            let stem = name.split('.').next().expect("stem");
            // A role's log is named by its pattern, `logs/<role>.log`.
            assert!(layout.contains(name) || (stem.len() > 3 && layout.contains(stem)) || name == "learner.log", "the layout does not name {name}");
        }
    }

    #[test]
    fn full_disks_read_only_systems_and_permissions_are_recurring_failures() {
        for code in [28, 122, 30, 13, 1] {
            assert!(is_recurring(&std::io::Error::from_raw_os_error(code)), "errno {code}");
        }
        for code in [2, 4, 5, 11, 32] {
            assert!(!is_recurring(&std::io::Error::from_raw_os_error(code)), "errno {code}");
        }
    }

    #[test]
    fn atomic_write_replaces_whole_files_and_leaves_no_temporaries() {
        let dir = std::env::temp_dir().join(format!("yana-atomic-{}", std::process::id()));
        let p = dir.join("sub").join("f.bin");
        write_atomic(&p, b"first").expect("write");
        write_atomic(&p, b"second").expect("rewrite");
        assert_eq!(std::fs::read(&p).expect("read"), b"second");
        let entries: Vec<_> = std::fs::read_dir(p.parent().expect("dir")).expect("ls").collect();
        assert_eq!(entries.len(), 1);
        // An unwritable target fails and leaves the good file alone.
        assert!(write_atomic(&dir.join("sub"), b"x").is_err(), "a directory cannot be replaced");
        assert_eq!(std::fs::read(&p).expect("read"), b"second");
        // A writer that fails half way (a full disk, say) leaves the old file and no temporary.
        let e = write_atomic_with(&p, |f| {
            f.write_all(b"par")?;
            Err(std::io::Error::other("disk full"))
        });
        assert_eq!(e.expect_err("must fail").to_string(), "disk full");
        assert_eq!(std::fs::read(&p).expect("read"), b"second");
        assert_eq!(std::fs::read_dir(p.parent().expect("dir")).expect("ls").count(), 1);
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
