//! The chaos soak: a real run (`launcher --actors 2`, separate processes over shared memory)
//! while its learner, evaluator and actors are killed (SIGKILL) and paused (SIGSTOP, then
//! SIGCONT, or left stopped for the launcher's heartbeat watch to find) at seeded random
//! times, some right after a checkpoint. Invariants:
//!
//! - the run completes, within a bound (no deadlock);
//! - no transition the learner took is lost: its final replay holds, for every actor
//!   incarnation, exactly the sequence numbers `0..k` once each (a learner crash that lost what
//!   it had acknowledged would leave a gap), and their number is the learner's `inserted`;
//! - the counters agree: `counts.csv`'s received sum to `inserted`, the budget's steps all
//!   arrived;
//! - no shared-memory file is left.
//!
//! About 2–3 minutes by default; `YANA_CHAOS_LONG=1` soaks for 30 minutes of faults
//! (`YANA_CHAOS_SECONDS` sets any length, `YANA_CHAOS_SEED` the seed). It prints how many
//! faults the run survived.

use std::collections::{BTreeMap, HashMap};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};
use yana_shared::rng::Rng;
use yana_shared::run::RunPaths;
use yana_tests::{IpcFiles, exclusive, read_csv, temp_dir};

/// The launcher's children that faults may hit, by role (`learner`, `evaluator`, `actor-i`).
fn targets(launcher: u32) -> Vec<(u32, String)> {
    yana_tests::children(launcher)
        .into_iter()
        .filter_map(|(p, cmd)| {
            let role = if cmd.contains(" learner ") {
                "learner".to_string()
            } else if cmd.contains(" evaluator ") {
                "evaluator".to_string()
            } else {
                format!("actor-{}", cmd.split("--actor-id ").nth(1)?.split(' ').next()?)
            };
            Some((p, role))
        })
        .collect()
}

fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill").args([sig, &pid.to_string()]).stderr(Stdio::null()).status();
}

fn mtime(p: &std::path::Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// The fewest faults a soak must have survived to mean anything.
const MIN_FAULTS: u32 = 5;

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

#[test]
fn chaos_soak_kills_and_pauses_every_process_and_the_run_loses_nothing() {
    let _lock = exclusive();
    let long = std::env::var("YANA_CHAOS_LONG").is_ok_and(|v| v == "1");
    let fault_seconds = env_u64("YANA_CHAOS_SECONDS").unwrap_or(if long { 1800 } else { 75 });
    let seed = env_u64("YANA_CHAOS_SEED").unwrap_or(19);
    // The 2-core machines here have run this at 100 to 500 scene steps per second under
    // faults (500 on 2026-12-24): 100 steps per second of faults, and never fewer than the
    // fastest takes for the default 75 s, then the run finishes on its own (and faults go on
    // past `fault_seconds` until there have been `MIN_FAULTS`).
    let steps = (fault_seconds * 100).max(22_500);
    let dir = temp_dir("chaos");
    let ipc = IpcFiles::new("chaos");
    let paths = RunPaths::new(&dir);
    let log_path = dir.with_extension("log");
    let log = std::fs::File::create(&log_path).expect("log");
    let mut run: Child = ipc
        .command(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["--actors", "2", "--steps", &steps.to_string(), "--quiet", "--run-dir"])
        .arg(&dir)
        .args([
            "--set", "train.steps_per_epoch=600",
            "--set", "runner.eval_episodes=1",
            "--set", "runner.select_episodes=4",
            "--set", "runner.end_check=false",
            "--set", "runner.weights_every=20",
            "--set", "runner.replay_checkpoint_every_epochs=3",
            "--set", "runner.heartbeat_timeout_s=4",
            "--set", "runner.max_restarts=1000",
            "--set", "runner.restart_window_s=1",
            "--set", "runner.restart_backoff_s=0.2",
            "--set", "runner.restart_backoff_max_s=1",
        ])
        .stdin(Stdio::null())
        .stdout(log.try_clone().expect("log"))
        .stderr(log)
        .spawn()
        .expect("launcher starts");
    let pid = run.id();
    let mut rng = Rng::new(seed);
    let started = Instant::now();
    // A process is a target only once it has lived a while: one killed while it creates its
    // iceoryx2 node can leave a half-made node behind (docs/FAULTS.md, Limits).
    let mut first_seen: HashMap<u32, Instant> = HashMap::new();
    let mut paused: Vec<(u32, Instant)> = Vec::new();
    let mut faults: BTreeMap<String, u32> = BTreeMap::new();
    let state_file = paths.learner_state();
    let mut last_ckpt = mtime(&state_file);
    let mut next_fault = started + Duration::from_secs(8);
    // A deadlock bound, far above what the steps take even on a slow machine.
    let deadline = started + Duration::from_secs(3 * fault_seconds + 600);
    let status = loop {
        if let Some(s) = run.try_wait().expect("wait") {
            break s;
        }
        assert!(Instant::now() < deadline, "the run did not finish within 3 x {fault_seconds} s of faults + 600 s: a deadlock?\n{}", std::fs::read_to_string(&log_path).unwrap_or_default());
        std::thread::sleep(Duration::from_millis(50));
        let now = Instant::now();
        // Paused processes are continued after a while (unless the launcher killed them).
        paused.retain(|&(p, until)| {
            if now >= until {
                signal(p, "-CONT");
                false
            } else {
                true
            }
        });
        let kids = targets(pid);
        for (p, _) in &kids {
            first_seen.entry(*p).or_insert(now);
        }
        let ripe: Vec<&(u32, String)> = kids.iter().filter(|(p, _)| now.duration_since(first_seen[p]) > Duration::from_secs(3) && !paused.iter().any(|(q, _)| q == p)).collect();
        // Faults for `fault_seconds`, and on past them until there have been enough to mean
        // anything, as long as the run lives.
        let enough = faults.values().sum::<u32>() >= MIN_FAULTS;
        if (enough && now.duration_since(started) > Duration::from_secs(fault_seconds)) || ripe.is_empty() {
            continue;
        }
        // Right after a checkpoint, now and then: kill the learner that just wrote it.
        let ckpt = mtime(&state_file);
        if ckpt != last_ckpt {
            last_ckpt = ckpt;
            if rng.uniform() < 0.3 {
                if let Some((p, _)) = ripe.iter().find(|(_, r)| r == "learner") {
                    signal(*p, "-KILL");
                    *faults.entry("learner SIGKILL after a checkpoint".into()).or_default() += 1;
                    next_fault = now + Duration::from_secs(4);
                }
            }
            continue;
        }
        if now < next_fault {
            continue;
        }
        let (p, role) = ripe[rng.below(ripe.len())];
        let kind = rng.below(10);
        if kind < 6 {
            signal(*p, "-KILL");
            *faults.entry(format!("{role} SIGKILL")).or_default() += 1;
        } else if kind < 9 {
            // Paused briefly: the process goes on; nothing must be lost or doubled.
            signal(*p, "-STOP");
            paused.push((*p, now + Duration::from_millis(300 + rng.below(2000) as u64)));
            *faults.entry(format!("{role} SIGSTOP, SIGCONT")).or_default() += 1;
        } else {
            // Paused for good: the heartbeat watch must find it, kill it and restart it.
            signal(*p, "-STOP");
            paused.push((*p, now + Duration::from_secs(30)));
            *faults.entry(format!("{role} SIGSTOP (hung)")).or_default() += 1;
        }
        next_fault = now + Duration::from_millis(2000 + rng.below(4000) as u64);
    };
    let text = std::fs::read_to_string(&log_path).unwrap_or_default();
    let total: u32 = faults.values().sum();
    eprintln!("chaos soak, seed {seed}: {total} faults in {:.0} s, survived: {faults:?}", started.elapsed().as_secs_f64());
    assert!(status.success(), "the run failed after {total} faults {faults:?}:\n{text}");
    assert!(total >= MIN_FAULTS, "too few faults to mean anything: {faults:?}");

    // No transition the learner took is lost, none is doubled.
    let cfg = yana_shared::config::RunConfig::load(&paths.config()).expect("config");
    let state = yana_learner::worker::saved_state(&paths).expect("learner state");
    let replay = yana_learner::replay_file::load(&paths.replay(), cfg.td3.replay_capacity).expect("final replay file");
    assert_eq!(replay.len() as u64, state.inserted, "replay holds every transition taken");
    let mut seqs: BTreeMap<(u32, u32), Vec<u64>> = BTreeMap::new();
    for t in replay.iter() {
        seqs.entry((t.meta.actor_id, t.meta.incarnation)).or_default().push(t.meta.seq);
    }
    for ((a, inc), mut s) in seqs {
        s.sort_unstable();
        let n = s.len() as u64;
        assert!(s.iter().copied().eq(0..n), "actor {a} incarnation {inc}: {n} transitions, not 0..{n} once each (first gap or copy near {:?})", s.iter().zip(0..).find(|(x, i)| **x != *i));
    }
    let rows = read_csv(&paths.counts());
    let received: u64 = rows.iter().map(|r| r["received"].parse::<u64>().expect("received")).sum();
    assert_eq!(received, state.inserted, "{rows:?}");
    assert!(state.inserted >= steps, "{} of {steps} steps", state.inserted);
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&log_path);
}
