//! End to end: `launcher train --actors 1,2,4` with the rate limiter off for a fixed wall time:
//! scene steps/s into replay, updates/s, CPU per process (from /proc), policy lag; and, as the
//! baseline of the actors' own scaling, the same runs with the learner only ingesting. Then
//! the default run a user starts (`--actors 2`, rate limiter on, evaluations every epoch) for
//! at least two minutes.

use super::{Table, bench_id, median};
use anyhow::{Context, Result, bail};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// CPU seconds (user + system) a process has used so far.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn children_of(pid: u32) -> Vec<(u32, String)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    text.split_whitespace()
        .filter_map(|c| c.parse::<u32>().ok())
        .map(|c| {
            let cmd = std::fs::read(format!("/proc/{c}/cmdline")).unwrap_or_default();
            let args: Vec<String> = cmd.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
            let role = match args.get(1).map(String::as_str) {
                Some("actor") => format!("actor-{}", args.iter().position(|a| a == "--actor-id").and_then(|i| args.get(i + 1)).cloned().unwrap_or_default()),
                Some(r) => r.to_string(),
                None => "?".into(),
            };
            (c, role)
        })
        .collect()
}

pub(super) struct E2e {
    pub(super) steps_per_s: f64,
    pub(super) updates_per_s: f64,
    pub(super) policy_lag: f64,
    /// Median ego samples per update batch (robots still driving in the replayed scenes).
    pub(super) ego_samples: f64,
    pub(super) cpu: Vec<(String, f64)>,
}

/// A training run with the rate limiter off for `seconds`, then SIGINT. With `ingest_only`
/// the learner receives into replay but never updates (`rate.learning_starts` out of reach):
/// the actors' and the transport's own scaling, with the learner not the limit.
fn e2e(actors: usize, seconds: f64, ingest_only: bool) -> Result<E2e> {
    let mut sets = vec!["rate.enabled=false"];
    if ingest_only {
        sets.push("rate.learning_starts=1000000000");
    }
    e2e_with(actors, seconds, ingest_only, &sets)
}

/// A training run with `--set` of each of `sets` for `seconds` (after a warm-up), then SIGINT.
pub(super) fn e2e_with(actors: usize, seconds: f64, ingest_only: bool, sets: &[&str]) -> Result<E2e> {
    let dir = std::env::temp_dir().join(bench_id("e"));
    let exe = std::env::current_exe()?;
    let mut child = Command::new(exe)
        .args(["train", "--actors", &actors.to_string(), "--steps", "1000000000", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(["--set", "train.steps_per_epoch=1000000000", "--set", "runner.metrics_every=20"])
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    let warm = (seconds * 0.25).max(1.0);
    std::thread::sleep(Duration::from_secs_f64(warm));
    let procs = children_of(child.id());
    let before: Vec<Option<f64>> = procs.iter().map(|(p, _)| cpu_seconds(*p)).collect();
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let span = t0.elapsed().as_secs_f64();
    let cpu = procs
        .iter()
        .zip(&before)
        .filter_map(|((p, role), b)| Some((role.clone(), (cpu_seconds(*p)? - (*b)?) / span)))
        .collect();
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let status = child.wait()?;
    // Stopped by the interrupt above: a clean stop exits 130.
    if status.code() != Some(yana_shared::exit::Exit::Interrupted.code()) && !status.success() {
        bail!("e2e run with {actors} actors failed ({status}); see {}", yana_shared::run::RunPaths::new(&dir).logs_dir().display());
    }
    let out = read_metrics(&dir, warm, ingest_only, cpu)?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

/// The rates of the run in `dir` from its `metrics.csv`, after `warm` seconds (medians).
pub(super) fn read_metrics(dir: &std::path::Path, warm: f64, ingest_only: bool, cpu: Vec<(String, f64)>) -> Result<E2e> {
    let table = yana_shared::csv_file::read(&yana_shared::run::RunPaths::new(dir).metrics()).context("e2e metrics")?;
    // (time_s, scene_steps, name, value) of every well-formed row.
    let all: Vec<(f64, f64, String, f64)> = table
        .rows
        .iter()
        .filter(|f| f.len() == 5)
        .filter_map(|f| Some((f[0].parse().ok()?, f[1].parse().ok()?, f[3].clone(), f[4].parse().ok()?)))
        .collect();
    let series = |name: &str| -> Vec<f64> { all.iter().filter(|r| r.2 == name && r.0 >= warm).map(|r| r.3).collect() };
    let pick = |name: &str| -> f64 {
        let s = series(name);
        if s.is_empty() { f64::NAN } else { median(s) }
    };
    let steps_per_s = if ingest_only {
        // No updates, so no per-update metrics: the scene-step counter of the per-episode rows,
        // from the first after the warm-up to the last before the stop.
        let eps: Vec<(f64, f64)> = all.iter().filter(|r| r.2 == "charts/episodic_return" && r.0 >= warm).map(|r| (r.0, r.1)).collect();
        match (eps.first(), eps.last()) {
            (Some(a), Some(b)) if b.0 > a.0 => (b.1 - a.1) / (b.0 - a.0),
            // Too short a run for two episodes in the window (quick mode): the whole run.
            _ => {
                let last = all.iter().rfind(|r| r.2 == "counts/received");
                last.map(|r| r.3 / r.0.max(1e-9)).unwrap_or(f64::NAN)
            }
        }
    } else {
        pick("charts/SPS")
    };
    Ok(E2e { steps_per_s, updates_per_s: pick("charts/updates_per_s"), policy_lag: pick("charts/policy_lag"), ego_samples: pick("charts/ego_samples"), cpu })
}

/// Section 5 of the bench.
pub(super) fn rows(t: &mut Table, quick: bool, seconds: Option<f64>, cores: usize) -> Result<()> {
    eprintln!("5. end to end, rate limiter off ({cores} cores: learner, evaluator and actors share them)");
    let secs = seconds.unwrap_or(if quick { 3.0 } else { 20.0 });
    for actors in [1usize, 2, 4] {
        let e = e2e(actors, secs, false)?;
        t.push(format!("e2e_scene_steps_per_s_actors_{actors}"), e.steps_per_s, "scene steps/s");
        t.push(format!("e2e_updates_per_s_actors_{actors}"), e.updates_per_s, "updates/s");
        t.push(format!("e2e_policy_lag_actors_{actors}"), e.policy_lag, "versions");
        for (role, c) in &e.cpu {
            t.push(format!("e2e_cpu_{role}_actors_{actors}"), c * 100.0, "% of a core");
        }
    }
    // What a user gets from `launcher --actors 2`: the default configuration, rate limiter on,
    // epochs of 5000 steps with their evaluations, for at least two minutes.
    let default_secs = if quick { 3.0 } else { secs.max(120.0) };
    let e = e2e_with(2, default_secs, false, &["train.steps_per_epoch=5000"])?;
    t.push("e2e_default_run_updates_per_s", e.updates_per_s, "updates/s");
    t.push("e2e_default_run_scene_steps_per_s", e.steps_per_s, "scene steps/s");
    t.push("e2e_default_run_seconds", default_secs, "s");
    for actors in [1usize, 2] {
        let e = e2e(actors, secs, true)?;
        t.push(format!("e2e_ingest_only_scene_steps_per_s_actors_{actors}"), e.steps_per_s, "scene steps/s");
        for (role, c) in &e.cpu {
            t.push(format!("e2e_ingest_only_cpu_{role}_actors_{actors}"), c * 100.0, "% of a core");
        }
    }
    Ok(())
}
