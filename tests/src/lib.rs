//! Helpers of yana's end-to-end tests: start the launcher, read a run directory, watch the
//! machine's iceoryx2 files; and the seeded fuzzing of the parsers of outside bytes ([`fuzz`]).

pub mod fuzz;

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::{Mutex, MutexGuard};

/// Whether this process is root; if not, says that the tests that need it (`why`: what for)
/// are skipped. CI runs as root.
pub fn root_or_skip(why: &str) -> bool {
    if !is_root() {
        eprintln!("SKIPPED: {why} need root (CI runs as root); uid {:?}", uid());
        return false;
    }
    true
}

/// Whether this process runs as root.
pub fn is_root() -> bool {
    uid().as_deref() == Some("0")
}

/// This process's real user id, from `/proc/self/status`.
fn uid() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status.lines().find(|l| l.starts_with("Uid:")).map(|l| l.split_whitespace().nth(1).unwrap_or("").to_string())
}

/// The tests that start whole runs share two cores: they run one at a time, each holding
/// this lock (their shared memory is apart, [`IpcFiles`]).
pub fn exclusive() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

/// The iceoryx2 files of one test: every process the test starts gets the prefix
/// (`YANA_IPC_PREFIX`), so the test sees exactly its own shared memory, never another test's
/// or another program's, and can check that none is left behind. Its files are removed when it
/// is dropped.
#[derive(Debug)]
pub struct IpcFiles {
    /// The prefix (`/dev/shm/iox2_<prefix>_*`, `/tmp/iceoryx2-<prefix>/`).
    pub prefix: String,
}

impl IpcFiles {
    /// A prefix of this test process and `tag`, with no files yet.
    pub fn new(tag: &str) -> Self {
        let tag: String = tag.chars().filter(|c| c.is_ascii_alphanumeric()).take(16).collect();
        let files = Self { prefix: format!("t{}{tag}", std::process::id()) };
        files.remove();
        files
    }

    /// `program` with this test's prefix in its environment.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> std::process::Command {
        let mut c = std::process::Command::new(program);
        c.env(yana_shared::ipc::IPC_PREFIX_ENV, &self.prefix);
        c
    }

    /// The iceoryx2 configuration of these files, for a node in the test process itself.
    pub fn config(&self) -> iceoryx2::prelude::Config {
        yana_shared::ipc::config_with_prefix(Some(&self.prefix)).expect("prefix")
    }

    fn root(&self) -> std::path::PathBuf {
        std::path::PathBuf::from(format!("/tmp/iceoryx2-{}", self.prefix))
    }

    /// Every file of this prefix, except iceoryx2's node counter (`*.global_mgmt`, persistent
    /// by design).
    pub fn files(&self) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        let shm = format!("iox2_{}_", self.prefix);
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(&shm) && !n.ends_with(".global_mgmt") {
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
        walk(&self.root(), &mut out);
        out
    }

    /// Fails the test if any file of this prefix is left.
    pub fn assert_none_left(&self) {
        let left = self.files();
        assert!(left.is_empty(), "shared-memory files left behind: {left:?}");
    }

    fn remove(&self) {
        let _ = std::fs::remove_dir_all(self.root());
        let shm = format!("iox2_{}_", self.prefix);
        for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with(&shm) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

impl Drop for IpcFiles {
    fn drop(&mut self) {
        self.remove();
    }
}

/// The progress messages of a run the test started, read in the test process itself through
/// the test's own iceoryx2 files: the way to wait for a state of the run (steps past a
/// checkpoint, an actor's handshake) rather than sleep and hope.
pub struct RunWatch {
    _node: iceoryx2::node::Node<yana_shared::ipc::Ipc>,
    _services: yana_shared::ipc::RunServices,
    progress: iceoryx2::port::subscriber::Subscriber<yana_shared::ipc::Ipc, yana_shared::ipc::Progress, ()>,
    latest: yana_shared::ipc::Progress,
}

impl RunWatch {
    /// Opens the progress of the run in `run_dir` (waits up to 60 s for its `run_id`).
    pub fn open(ipc: &IpcFiles, run_dir: &Path) -> Self {
        let id_file = run_dir.join("run_id");
        let t0 = std::time::Instant::now();
        let run_id = loop {
            if let Ok(id) = std::fs::read_to_string(&id_file) {
                break id;
            }
            assert!(t0.elapsed() < std::time::Duration::from_secs(60), "no {}", id_file.display());
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        yana_shared::ipc::quiet_logs();
        let node = yana_shared::ipc::node_in("test-watch", &ipc.config()).expect("node");
        let svc = yana_shared::ipc::RunServices::open(&node, &run_id).expect("the run's services");
        let progress = yana_shared::ipc::progress_subscriber(&svc.progress).expect("progress subscriber");
        Self { progress, _services: svc, _node: node, latest: yana_shared::ipc::Progress::default() }
    }

    /// The latest progress message.
    pub fn latest(&mut self) -> yana_shared::ipc::Progress {
        while let Ok(Some(s)) = self.progress.receive() {
            self.latest = *s;
        }
        self.latest
    }

    /// Waits up to `timeout` for a progress message that satisfies `f`; fails the test if none
    /// came.
    pub fn wait_for(&mut self, what: &str, timeout: std::time::Duration, mut f: impl FnMut(&yana_shared::ipc::Progress) -> bool) -> yana_shared::ipc::Progress {
        let t0 = std::time::Instant::now();
        loop {
            let p = self.latest();
            if f(&p) {
                return p;
            }
            assert!(t0.elapsed() < timeout, "timed out waiting for {what}; last progress: {p:?}");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

/// The child processes of `parent` (a launcher), each with its command line (arguments
/// joined by spaces).
pub fn children(parent: u32) -> Vec<(u32, String)> {
    let kids = std::fs::read_to_string(format!("/proc/{parent}/task/{parent}/children")).unwrap_or_default();
    kids.split_whitespace()
        .filter_map(|p| p.parse::<u32>().ok())
        .filter_map(|p| Some((p, String::from_utf8_lossy(&std::fs::read(format!("/proc/{p}/cmdline")).ok()?).replace('\0', " "))))
        .collect()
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
    yana_shared::csv_file::read(path).unwrap_or_else(|e| panic!("{e}")).maps()
}
