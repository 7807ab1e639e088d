//! A run directory: where every process of a run finds the configuration and writes its
//! results. Paths are defined here once.
//!
//! ```text
//! RUN_DIR/
//!   config.toml        the configuration in force (written by the launcher)
//!   run_id             the run's id, which names its shared-memory services
//!   metrics.csv        time_s,scene_steps,updates,name,value (learner)
//!   counts.csv         per actor: sent, received, lost (learner, at the end)
//!   eval.csv           one row per epoch evaluation (evaluator)
//!   checkpoint/        the latest learner checkpoint (learner.ckpt, learner_state.toml, replay.bin)
//!   best/              the actor weights of the best evaluation so far
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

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
    /// Evaluations per epoch.
    pub fn eval(&self) -> PathBuf {
        self.dir.join("eval.csv")
    }
    /// The latest learner checkpoint file.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint").join("learner.ckpt")
    }
    /// The best model's actor weights.
    pub fn best_actor(&self) -> PathBuf {
        self.dir.join("best").join("actor.bpk")
    }
    /// What the best model is (version, epoch, variant, evaluation), as TOML.
    pub fn best_info(&self) -> PathBuf {
        self.dir.join("best").join("model.toml")
    }
}

/// Writes `bytes` to `path` so that `path` holds either its old content or the new one, never
/// a part: write a temporary file beside it, fsync it, rename it over, fsync the directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Tells a child process that the launcher that started it is gone (killed with SIGKILL, say):
/// the child is then re-parented, and should stop cleanly rather than run on unsupervised.
#[derive(Clone, Copy, Debug)]
pub struct ParentWatch {
    parent: u32,
}

impl ParentWatch {
    /// Remembers the current parent.
    pub fn new() -> Self {
        Self { parent: std::os::unix::process::parent_id() }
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
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
