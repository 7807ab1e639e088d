//! Faults the system survives and bad input it refuses, end to end: each test starts the
//! launcher (as separate OS processes over shared memory), injects one fault, and checks the
//! run's outcome, its counts and that no shared memory is left behind. docs/FAULTS.md has the
//! table of what survives what, row by row backed by these tests.

use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::run::RunPaths;
use yana_tests::{IpcFiles, RunWatch, exclusive, is_root, read_csv, temp_dir};

fn launcher(ipc: &IpcFiles) -> Command {
    ipc.command(env!("CARGO_BIN_EXE_yana-test-launcher"))
}

/// A small budget: epochs of 400 scene steps, weights every 20 updates, quick hang detection.
const SMALL: [&str; 14] = [
    "--set", "train.steps_per_epoch=400",
    "--set", "runner.eval_episodes=1",
    "--set", "runner.select_episodes=4",
    "--set", "runner.end_check=false",
    "--set", "runner.weights_every=20",
    "--set", "rate.tolerance_steps=600",
    "--set", "runner.replay_checkpoint_every_epochs=1",
];

fn start(ipc: &IpcFiles, dir: &std::path::Path, steps: u64, extra: &[&str]) -> Child {
    launcher(ipc)
        .args(["--actors", "2", "--steps", &steps.to_string(), "--quiet", "--run-dir"])
        .arg(dir)
        .args(SMALL)
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher starts")
}

/// The launcher's children whose command line contains `role` (e.g. "learner", "actor --actor-id 0").
fn child_pid(launcher: u32, role: &str) -> Option<u32> {
    yana_tests::children(launcher).into_iter().find(|(_, cmd)| cmd.contains(role)).map(|(p, _)| p)
}

fn wait_until(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn signal(pid: u32, sig: &str) {
    assert!(Command::new("kill").args([sig, &pid.to_string()]).status().expect("kill").success());
}

fn finish(child: Child) -> (Output, String) {
    let out = child.wait_with_output().expect("launcher exits");
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, log)
}

fn counts(paths: &RunPaths) -> Vec<(u64, u64, u64, u64)> {
    read_csv(&paths.counts())
        .iter()
        .map(|r| (r["sent"].parse().expect("sent"), r["received"].parse().expect("received"), r["rejected"].parse().expect("rejected"), r["lost"].parse().expect("lost")))
        .collect()
}

fn final_updates(paths: &RunPaths) -> u64 {
    read_csv(&paths.metrics()).last().expect("metrics rows")["updates"].parse().expect("updates")
}

#[test]
fn actor_killed_with_sigkill_is_restarted_and_the_run_completes_with_counts() {
    let _lock = exclusive();
    let dir = temp_dir("kill-actor");
    let ipc = IpcFiles::new("kill-actor");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 1200, &[]);
    let pid = child.id();
    wait_until("the first checkpoint", Duration::from_secs(120), || paths.checkpoint().exists());
    let actor = child_pid(pid, "--actor-id 0").expect("actor 0 runs");
    signal(actor, "-KILL");
    let (out, log) = finish(child);
    assert!(out.status.success(), "launcher after an actor's SIGKILL:\n{log}");
    assert!(log.contains("actor-0 exited with signal: 9") && log.contains("incarnation 1"), "{log}");
    let rows = read_csv(&paths.counts());
    let a0 = rows.iter().find(|r| r["actor"] == "0").expect("actor 0 row");
    assert_eq!(a0["incarnation"], "1", "{a0:?}");
    let (sent, received): (u64, u64) = (a0["sent"].parse().expect("sent"), a0["received"].parse().expect("received"));
    // The dead incarnation's transitions count too: what it delivered stays in replay,
    // what was in flight when it died is lost.
    assert!(sent >= received && received > 0, "{a0:?}");
    assert_eq!(a0["lost"].parse::<u64>().expect("lost"), sent - received);
    let total: u64 = counts(&paths).iter().map(|c| c.1).sum();
    assert!(total >= 1200, "{total}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn learner_killed_with_sigkill_restarts_from_its_checkpoint_and_journal_and_loses_nothing() {
    let _lock = exclusive();
    let dir = temp_dir("kill-learner");
    let ipc = IpcFiles::new("kill-learner");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 1600, &[]);
    let pid = child.id();
    let mut watch = RunWatch::open(&ipc, &dir);
    wait_until("the first checkpoint", Duration::from_secs(120), || yana_learner::worker::saved_state(&paths).is_some());
    // Killed once it has taken steps past that checkpoint: only its journal has them.
    let at_ckpt = yana_learner::worker::saved_state(&paths).expect("state").inserted;
    watch.wait_for("steps past the checkpoint", Duration::from_secs(120), |p| p.inserted > at_ckpt + 150);
    drop(watch);
    let learner = child_pid(pid, " learner ").expect("learner runs");
    signal(learner, "-KILL");
    let (out, log) = finish(child);
    assert!(out.status.success(), "launcher after the learner's SIGKILL:\n{log}");
    assert!(log.contains("learner exited with signal: 9") && log.contains("restarting it"), "{log}");
    let llog = std::fs::read_to_string(dir.join("logs/learner.log")).expect("learner log");
    // Counters continue from the checkpoint, and the replay buffer came back with it.
    let resumed = llog.lines().find(|l| l.contains("resumed from")).unwrap_or_else(|| panic!("{llog}"));
    let at: u64 = resumed.split(" at ").nth(1).and_then(|r| r.split(' ').next()).and_then(|n| n.parse().ok()).expect("steps");
    assert!(at >= 400, "{resumed}");
    assert!(llog.contains("restored") && llog.contains("transitions into replay"), "{llog}");
    // ... and the journal gave it what arrived after the checkpoint.
    assert!(llog.contains("replay journal:") && llog.contains("taken into counts"), "{llog}");
    // Both actors said hello again and their transitions were counted by the new learner.
    for i in 0..2 {
        let alog = std::fs::read_to_string(dir.join(format!("logs/actor-{i}.log"))).expect("actor log");
        assert!(alog.contains("saying hello again"), "actor {i}: {alog}");
    }
    let cfg = RunConfig::load(&paths.config()).expect("config");
    let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("checkpoint loads");
    assert!(td3.updates() >= at.saturating_sub(600) && td3.updates() == final_updates(&paths), "{}", td3.updates());
    let state = yana_learner::worker::saved_state(&paths).expect("learner state");
    assert!(state.inserted >= 1600, "{state:?}");
    // Nothing was lost: what the actors had in flight to the dead learner they sent again,
    // and what it had taken was in its journal.
    for (sent, received, _, lost) in counts(&paths) {
        assert!(received > 0 && sent == received && lost == 0, "sent {sent}, received {received}, lost {lost}");
    }
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn non_finite_losses_stop_the_learner_keep_the_good_checkpoint_and_fail_the_run() {
    let _lock = exclusive();
    let dir = temp_dir("nan");
    let ipc = IpcFiles::new("nan");
    let paths = RunPaths::new(&dir);
    // A learning rate this large makes the weights infinite within a few updates.
    let out = launcher(&ipc)
        .args(["--actors", "1", "--steps", "2000", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(SMALL)
        .args(["--set", "td3.critic_lr=1e30", "--set", "td3.actor_lr=1e30"])
        .output()
        .expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    // A diverged run has an exit status of its own (Exit::Diverged, 3).
    assert_eq!(out.status.code(), Some(yana_shared::exit::Exit::Diverged.code()), "{log}");
    assert!(log.contains("diverged at update") && log.contains("scene step") && !log.contains("restarting it"), "{log}");
    // No checkpoint was written with non-finite weights: either none exists yet, or it loads
    // and is finite.
    if paths.checkpoint().exists() {
        let cfg = RunConfig::load(&paths.config()).expect("config");
        let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("loads");
        assert!(td3.is_finite());
    }
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hung_actor_is_killed_after_the_heartbeat_timeout_and_restarted() {
    let _lock = exclusive();
    let dir = temp_dir("hang");
    let ipc = IpcFiles::new("hang");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 1200, &["--set", "runner.heartbeat_timeout_s=3"]);
    let pid = child.id();
    wait_until("the first checkpoint", Duration::from_secs(120), || paths.checkpoint().exists());
    let actor = child_pid(pid, "--actor-id 1").expect("actor 1 runs");
    signal(actor, "-STOP");
    let (out, log) = finish(child);
    assert!(out.status.success(), "launcher after a hung actor:\n{log}");
    assert!(log.contains("actor-1 sent no heartbeat") && log.contains("actor-1 exited with signal: 9"), "{log}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn launcher_killed_with_sigkill_leaves_files_the_next_start_removes_and_resume_continues() {
    let _lock = exclusive();
    let dir = temp_dir("kill-launcher");
    let ipc = IpcFiles::new("kill-launcher");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 1200, &[]);
    wait_until("the first checkpoint", Duration::from_secs(120), || paths.checkpoint().exists());
    let pid = child.id();
    let kids: Vec<u32> = ["learner", "evaluator", "--actor-id 0", "--actor-id 1"].iter().filter_map(|r| child_pid(pid, r)).collect();
    signal(pid, "-KILL");
    let _ = finish(child);
    // The children notice that their launcher is gone and stop cleanly (the learner with a
    // checkpoint); the launcher's own shared memory stays behind.
    wait_until("the orphaned children to stop", Duration::from_secs(60), || kids.iter().all(|k| !std::path::Path::new(&format!("/proc/{k}")).exists() || std::fs::read_to_string(format!("/proc/{k}/stat")).map(|s| s.contains(") Z")).unwrap_or(true)));
    // Its files stay behind until some iceoryx2 process cleans dead nodes: the resumed
    // launcher does at start (or any other process creating a node on this machine, first).
    let resumed = launcher(&ipc).arg("--resume").arg(&dir).arg("--quiet").output().expect("resume runs");
    let log = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "resume:\n{log}");
    assert!(log.contains("(resumed)"), "{log}");
    let llog = std::fs::read_to_string(dir.join("logs/learner.log")).expect("learner log");
    assert!(llog.contains("resumed from"), "{llog}");
    let total: u64 = counts(&paths).iter().map(|c| c.1).sum();
    assert!(total >= 400, "{total}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn restart_limit_stops_the_run_with_a_clear_error() {
    let _lock = exclusive();
    let dir = temp_dir("restart-limit");
    let ipc = IpcFiles::new("restart-limit");
    let child = start(&ipc, &dir, 1_000_000, &["--set", "runner.max_restarts=1"]);
    let pid = child.id();
    let mut watch = RunWatch::open(&ipc, &dir);
    for incarnation in 0..2 {
        // Not while it creates its iceoryx2 node: a process killed in the middle of that
        // leaves a half-made node that no one can identify as dead (see docs/FAULTS.md). Once
        // the learner acknowledged this incarnation's hello, it is well past that.
        watch.wait_for("actor 0's handshake", Duration::from_secs(120), |p| p.acked[0] == 1 && p.incarnation[0] == incarnation);
        let a = child_pid(pid, &format!("--actor-id 0 --incarnation {incarnation}")).expect("actor 0");
        signal(a, "-KILL");
        wait_until("actor 0 reaped", Duration::from_secs(30), || child_pid(pid, "--actor-id 0") != Some(a));
    }
    drop(watch);
    let (out, log) = finish(child);
    assert!(!out.status.success(), "{log}");
    assert!(log.contains("actor-0 failed") && log.contains("runner.max_restarts"), "{log}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_transitions_are_rejected_and_counted_and_shared_memory_is_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let _lock = exclusive();
    let dir = temp_dir("bad-msg");
    let ipc = IpcFiles::new("bad-msg");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 1200, &[]);
    let pid = child.id();
    wait_until("the first checkpoint", Duration::from_secs(120), || paths.checkpoint().exists());
    // Every file of the run is readable and writable by its owner only.
    for f in &ipc.files() {
        if let Ok(m) = std::fs::metadata(f) {
            assert_eq!(m.permissions().mode() & 0o077, 0, "{f} is accessible to others: {:o}", m.permissions().mode());
        }
    }
    // No process of the run listens on a network port.
    let ours: Vec<u32> = std::iter::once(pid).chain(["learner", "evaluator", "--actor-id 0", "--actor-id 1"].iter().filter_map(|r| child_pid(pid, r))).collect();
    let mut sockets = std::collections::BTreeSet::new();
    for p in &ours {
        for fd in std::fs::read_dir(format!("/proc/{p}/fd")).into_iter().flatten().flatten() {
            if let Ok(t) = std::fs::read_link(fd.path()) {
                if let Some(i) = t.to_string_lossy().strip_prefix("socket:[") {
                    sockets.insert(i.trim_end_matches(']').to_string());
                }
            }
        }
    }
    for table in ["tcp", "tcp6", "udp", "udp6"] {
        for line in std::fs::read_to_string(format!("/proc/net/{table}")).unwrap_or_default().lines().skip(1) {
            let inode = line.split_whitespace().nth(9).unwrap_or("");
            assert!(!sockets.contains(inode), "a run process has a {table} socket: {line}");
        }
    }
    // Publish bad transitions on the run's service, as a rogue or broken actor would.
    let run_id = std::fs::read_to_string(paths.run_id()).expect("run id");
    yana_shared::ipc::quiet_logs();
    let node = yana_shared::ipc::node_in("faults-test", &ipc.config()).expect("node");
    let svc = yana_shared::ipc::transitions(&node, &run_id).expect("service");
    let publisher = yana_shared::ipc::transition_publisher(&svc).expect("publisher");
    let mut nan = yana_shared::state::SceneTransition::default();
    nan.meta.actor_id = 5;
    nan.meta.n_agents = 1;
    nan.reward[0] = f32::NAN;
    let mut crowd = nan;
    crowd.reward[0] = 0.0;
    crowd.meta.n_agents = yana_shared::MAX_AGENTS as u32 + 1;
    crowd.meta.seq = 1;
    let mut inf = crowd;
    inf.meta.n_agents = 1;
    inf.meta.seq = 2;
    inf.state[0].x = f32::INFINITY;
    // The last is a copy of the one before (same actor, incarnation and sequence number): it
    // is dropped as a duplicate, not counted twice. iceoryx2 drops what a new publisher sends
    // before the learner's subscriber has connected to it: sent again until the learner's
    // progress shows it arrived (a dropped sample never arrived, so nothing is doubled).
    let mut watch = RunWatch::open(&ipc, &dir);
    let t0 = std::time::Instant::now();
    loop {
        publisher.loan_slice_uninit(4).expect("loan").write_from_slice(&[nan, crowd, inf, inf]).send().expect("send");
        let arrived = (0..50).any(|_| {
            std::thread::sleep(Duration::from_millis(20));
            watch.latest().received[5] > 0
        });
        if arrived {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "the learner never took the rogue transitions");
    }
    drop((watch, publisher, svc, node));
    let (out, log) = finish(child);
    assert!(out.status.success(), "{log}");
    let row = read_csv(&paths.counts()).into_iter().find(|r| r["actor"] == "5").expect("a row for the rogue sender");
    assert_eq!((row["received"].as_str(), row["rejected"].as_str(), row["duplicates"].as_str()), ("3", "3", "1"), "{row:?}");
    let rejected = read_csv(&paths.metrics()).into_iter().rev().find(|r| r["name"] == "counts/rejected").expect("counts/rejected");
    assert_eq!(rejected["value"], "3");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_that_stands_still_is_reported_and_its_stuck_side_restarted() {
    let _lock = exclusive();
    let dir = temp_dir("stall");
    let ipc = IpcFiles::new("stall");
    // Both actors paused for good (SIGSTOP), their heartbeat watch out of reach: every process
    // is alive and nothing moves. The watchdog must see it, say why, and restart the actors.
    let child = start(&ipc, &dir, 1600, &["--set", "runner.heartbeat_timeout_s=3600", "--set", "runner.progress_timeout_s=4"]);
    let pid = child.id();
    let mut watch = RunWatch::open(&ipc, &dir);
    watch.wait_for("training under way", Duration::from_secs(120), |p| p.updates > 100 && p.acked[0] == 1 && p.acked[1] == 1);
    drop(watch);
    let actors: Vec<u32> = ["--actor-id 0", "--actor-id 1"].iter().map(|r| child_pid(pid, r).expect("actor")).collect();
    actors.iter().for_each(|a| signal(*a, "-STOP"));
    let (out, log) = finish(child);
    assert!(out.status.success(), "the stalled run did not recover:\n{log}");
    assert!(log.contains("no progress for 4 s (runner.progress_timeout_s)") && log.contains("every process alive"), "{log}");
    assert!(log.contains("the actors may bring") && log.contains("restarting the actors to get the run moving"), "{log}");
    for (sent, received, _, _) in counts(&RunPaths::new(&dir)) {
        assert!(received > 0 && sent >= received, "{sent} {received}");
    }
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_full_disk_stops_the_run_instead_of_restarting_into_it() {
    let _lock = exclusive();
    if !is_root() {
        eprintln!("SKIPPED: a small tmpfs as the run directory needs root");
        return;
    }
    let mnt = temp_dir("full-disk");
    let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", "size=6m", "tmpfs"]).arg(&mnt).status().expect("mount runs");
    assert!(mounted.success(), "mount a 6 MB tmpfs");
    let dir = mnt.join("run");
    let ipc = IpcFiles::new("full-disk");
    let t0 = Instant::now();
    let (out, log) = finish(start(&ipc, &dir, 12_000, &[]));
    let took = t0.elapsed();
    let _ = Command::new("umount").arg(&mnt).status();
    assert_eq!(out.status.code(), Some(1), "a full disk must fail the run:\n{log}");
    // Stopped at once, or after the restarts in a row without progress: never a loop.
    let restarts = log.matches("learner exited with").count();
    assert!(restarts <= 5, "{restarts} learner restarts into a full disk:\n{log}");
    assert!(
        log.contains("a restart would meet the same failure") || log.contains("another restart would not help"),
        "the run should say why it stopped:\n{log}"
    );
    assert!(took < Duration::from_secs(300), "{took:?}");
    // Each error line names its cause once (issue #28: "No space left on device (os error
    // 28): No space left on device (os error 28)"), the children's logs too.
    let logs: String = std::fs::read_dir(dir.join("logs")).map(|d| d.flatten().map(|e| std::fs::read_to_string(e.path()).unwrap_or_default()).collect()).unwrap_or_default();
    for line in log.lines().chain(logs.lines()).filter(|l| l.contains("error")) {
        assert!(line.matches("(os error 28)").count() <= 1, "a cause printed twice: {line}");
    }
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&mnt);
}

#[test]
fn an_error_names_its_cause_once() {
    // Issue #28: "No such file or directory (os error 2): No such file or directory (os error 2)".
    let ipc = IpcFiles::new("cause-once");
    for args in [&["export-model", "--run-dir", "/nonexistent/run", "--out", "/nonexistent/out"][..], &["select", "--run-dir", "/nonexistent/run"]] {
        let out = launcher(&ipc).args(args).output().expect("launcher runs");
        let log = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}:\n{log}");
        let line = log.lines().find(|l| l.starts_with("error: ")).unwrap_or_else(|| panic!("{args:?}: no error line:\n{log}"));
        assert!(line.contains("/nonexistent/run"), "{line}");
        assert_eq!(line.matches("(os error 2)").count(), 1, "{args:?}: the cause once: {line}");
    }
}

#[test]
fn a_stopped_evaluator_is_found_restarted_and_its_missed_epochs_reported() {
    let _lock = exclusive();
    let dir = temp_dir("stop-evaluator");
    let ipc = IpcFiles::new("stop-evaluator");
    let paths = RunPaths::new(&dir);
    let child = start(&ipc, &dir, 2400, &["--set", "runner.heartbeat_timeout_s=3"]);
    let pid = child.id();
    let mut watch = RunWatch::open(&ipc, &dir);
    watch.wait_for("training under way", Duration::from_secs(120), |p| p.updates > 50);
    drop(watch);
    let evaluator = child_pid(pid, " evaluator ").expect("evaluator runs");
    signal(evaluator, "-STOP");
    let (out, log) = finish(child);
    assert!(out.status.success(), "{log}");
    assert!(log.contains("evaluator sent no heartbeat") && log.contains("evaluator exited with signal: 9"), "the stopped evaluator went unnoticed:\n{log}");
    // Every closed epoch has a row: evaluated, or marked missed; and the launcher says which
    // were missed, if any.
    let rows = read_csv(&paths.epochs());
    let epochs: Vec<u32> = rows.iter().map(|r| r["epoch"].parse().expect("epoch")).collect();
    assert_eq!(epochs, (1..=epochs.len() as u32).collect::<Vec<_>>(), "rows in epoch order, none twice: {rows:?}");
    let missed = rows.iter().filter(|r| r["status"] == "missed").count();
    if missed > 0 || epochs.len() < 6 {
        assert!(log.contains("epochs were not evaluated"), "missed evaluations must be reported:\n{log}");
    }
    assert!(paths.best_info().exists(), "{log}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

fn refused(args: &[&str], needles: &[&str]) {
    let ipc = IpcFiles::new("refused");
    let out = launcher(&ipc).args(args).output().expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} must fail:\n{log}");
    assert!(!log.contains("panicked"), "{args:?} panicked:\n{log}");
    for n in needles {
        assert!(log.contains(n), "{args:?}: the error should name {n:?}:\n{log}");
    }
}

#[test]
fn bad_configs_are_clear_errors_naming_the_file_or_flag_and_the_field() {
    let dir = temp_dir("bad-config");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p.display().to_string()
    };
    let unknown = write("unknown.toml", "[sim]\nrobotz = 3\n");
    refused(&["--config", &unknown], &["unknown.toml", "robotz"]);
    let typ = write("type.toml", "[td3]\nbatch_scenes = \"many\"\n");
    refused(&["--config", &typ], &["type.toml", "batch_scenes"]);
    let neg = write("negative.toml", "[td3]\nbatch_scenes = -1\n");
    refused(&["--config", &neg], &["negative.toml", "batch_scenes"]);
    let v = write("v.toml", "[sim]\nv_min = 1.0\nv_max = 0.5\n");
    refused(&["--config", &v], &["v.toml", "sim.v_min"]);
    refused(&["--config", "/nonexistent/yana.toml"], &["/nonexistent/yana.toml"]);
    refused(&["--actors", "0"], &["runner.actors"]);
    refused(&["--set", "sim.robots=13"], &["sim.robots"]);
    refused(&["--set", "runner.restart_window_s=0"], &["runner.restart_window_s"]);
    refused(&["--set", "runner.heartbeat_timeout_s=inf"], &["runner.heartbeat_timeout_s", "finite"]);
    refused(&["--set", "td3.tau=nan"], &["td3.tau", "finite"]);
    // A run directory that holds a run already: --resume it, or choose another.
    let old = dir.join("old-run");
    std::fs::create_dir_all(&old).expect("mkdir");
    std::fs::write(old.join("config.toml"), RunConfig::default().to_toml()).expect("config");
    refused(&["--steps", "10", "--run-dir", &old.display().to_string()], &["--run-dir", "holds a run already", "--resume"]);
    refused(&["--resume", "/nonexistent/run"], &["--resume", "/nonexistent/run/config.toml"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_checkpoints_on_resume_are_clear_errors_naming_the_file() {
    let dir = temp_dir("bad-ckpt");
    let paths = RunPaths::new(&dir);
    let cfg = RunConfig::default();
    std::fs::write(paths.config(), cfg.to_toml()).expect("config");
    let ckpt = paths.checkpoint();
    std::fs::create_dir_all(ckpt.parent().expect("dir")).expect("mkdir");
    let td3 = yana_learner::td3::Td3::new(cfg.td3.clone(), 1, &burn::tensor::Device::flex());
    yana_learner::checkpoint::save(&td3, &ckpt).expect("save");
    let good = std::fs::read(&ckpt).expect("read");
    let d = dir.display().to_string();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", good[..good.len() / 2].to_vec(), "truncated"),
        ("version", { let mut b = good.clone(); b[8] = 9; b }, "format version 9"),
        ("random", (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect(), "not a yana checkpoint"),
    ];
    for (name, bytes, needle) in cases {
        std::fs::write(&ckpt, &bytes).expect("write");
        refused(&["--resume", &d], &["learner.ckpt", needle]);
        let _ = name;
    }
    std::fs::write(&ckpt, &good).expect("write");
    std::fs::write(paths.config(), RunConfig { td3: yana_shared::config::Td3Config { edge_embedder: false, ..cfg.td3.clone() }, ..cfg.clone() }.to_toml()).expect("config");
    refused(&["--resume", &d], &["learner.ckpt", "edge_embedder"]);
    refused(&["--resume", &d, "--actors", "3"], &["--resume", "--actors"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_scenarios_and_model_files_are_clear_errors() {
    let dir = temp_dir("bad-scenario");
    let model = dir.join("model");
    std::fs::create_dir_all(&model).expect("mkdir");
    let net = yana_shared::model::NetConfig::new(true);
    let bytes = net.init_actor(&burn::tensor::Device::flex()).to_bytes().expect("bytes");
    std::fs::write(model.join("actor.bpk"), &bytes).expect("weights");
    std::fs::write(model.join("model.toml"), "edge_embedder = true\n").expect("info");
    let m = model.display().to_string();
    let scen = |name: &str, text: &str| {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).expect("mkdir");
        std::fs::write(d.join("s.toml"), text).expect("write");
        d.display().to_string()
    };
    let robot = |s: [f32; 2], g: [f32; 2]| format!("[[robots]]\nstart = [{}, {}]\ngoal = [{}, {}]\n", s[0], s[1], g[0], g[1]);
    let overlap = scen("overlap", &format!("name = \"o\"\n{}{}", robot([0.0, 0.0], [3.0, 3.0]), robot([0.1, 0.0], [-3.0, -3.0])));
    refused(&["eval", "--model", &m, "--scenarios", &overlap, "--robots", "2", "--repeats", "1"], &["s.toml", "robots[1]", "start", "overlaps"]);
    let inside = scen("inside", &format!("name = \"i\"\n{}[[obstacles]]\nkind = \"cylinder\"\ncenter = [0.0, 0.0]\nradius = 0.5\n", robot([0.0, 0.0], [3.0, 3.0])));
    let out = launcher(&IpcFiles::new("inside")).args(["eval", "--model", &m, "--scenarios", &inside, "--robots", "1", "--repeats", "1"]).output().expect("runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && log.contains("s.toml") && (log.contains("obstacles[0]") || log.contains("obstacles")), "{log}");
    let outside = scen("outside", &format!("name = \"g\"\n{}", robot([0.0, 0.0], [30.0, 0.0])));
    refused(&["eval", "--model", &m, "--scenarios", &outside, "--robots", "1", "--repeats", "1"], &["s.toml", "robots[0]", "goal", "outside the room"]);
    // A truncated model file.
    std::fs::write(model.join("actor.bpk"), &bytes[..bytes.len() / 3]).expect("truncate");
    refused(&["eval", "--model", &m, "--scenarios", &outside, "--robots", "1"], &["actor.bpk"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_run_directory_is_a_clear_error() {
    let dir = temp_dir("unwritable");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a directory").expect("write");
    let run = file.join("run");
    refused(&["--steps", "10", "--run-dir", &run.display().to_string()], &["cannot create run directory", "a-file/run"]);
    let _ = std::fs::remove_dir_all(&dir);
}
