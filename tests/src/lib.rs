//! Helpers of yana's end-to-end tests: start the launcher, read a run directory, watch the
//! machine's iceoryx2 files; and the seeded fuzzing of the parsers of outside bytes ([`fuzz`]).

pub mod fuzz;

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::{Mutex, MutexGuard};

/// The tests that start whole runs compare the machine's shared-memory files before and after,
/// so they must not overlap: each holds this lock while it runs.
pub fn exclusive() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

/// Every iceoryx2 file on this machine: `/dev/shm/iox2_*` and everything under
/// `/tmp/iceoryx2`. iceoryx2's machine-wide node counter (`*.global_mgmt`) is left out: it is
/// persistent by design and shared by every iceoryx2 process.
pub fn iceoryx_files() -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("iox2_") && !n.ends_with(".global_mgmt") {
                out.insert(format!("/dev/shm/{n}"));
            }
        }
    }
    fn walk(p: &Path, out: &mut BTreeSet<String>) {
        if let Ok(rd) = std::fs::read_dir(p) {
            for e in rd.flatten() {
                let path = e.path();
                if path.is_dir() {
                    walk(&path, out);
                } else {
                    out.insert(path.display().to_string());
                }
            }
        }
    }
    walk(Path::new("/tmp/iceoryx2"), &mut out);
    out
}

/// A fresh, empty directory under the system's temp dir.
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("yana-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The rows of a CSV file as maps from column name to value.
pub fn read_csv(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or_default().split(',').map(String::from).collect();
    lines
        .map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect())
        .collect()
}
