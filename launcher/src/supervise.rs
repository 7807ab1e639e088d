//! `launcher train`: creates the run directory and the run's shared-memory services, starts
//! the learner, the evaluator and N actors as separate processes, restarts actors that die,
//! shows progress, and on Ctrl-C (SIGINT) or SIGTERM stops them all cleanly: the learner
//! checkpoints, every process removes its shared memory, and whatever a killed child left
//! behind is cleaned up.

use crate::cli::TrainArgs;
use crate::overrides;
use anyhow::{Context, Result, anyhow, bail};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use yana_shared::config::RunConfig;
use yana_shared::ipc::{self, Control, Progress, RunServices};
use yana_shared::run::{RunPaths, write_atomic};

/// Actor restarts allowed within [`RESTART_WINDOW`] before the run is given up.
const MAX_RESTARTS: usize = 5;
/// The window of [`MAX_RESTARTS`].
const RESTART_WINDOW: Duration = Duration::from_secs(60);
/// How long children get to stop after the stop message before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(60);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Learner,
    Evaluator,
    Actor(u32),
}

impl Role {
    fn name(&self) -> String {
        match self {
            Role::Learner => "learner".into(),
            Role::Evaluator => "evaluator".into(),
            Role::Actor(i) => format!("actor-{i}"),
        }
    }
}

struct Proc {
    role: Role,
    incarnation: u32,
    child: Option<Child>,
}

/// A fresh run id: seconds since the epoch and the launcher's pid, in hex.
pub fn new_run_id() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    format!("{secs:x}{:x}", std::process::id())
}

/// The configuration a `train` command line asks for, validated.
pub fn config_from_args(args: &TrainArgs) -> Result<RunConfig> {
    let cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    let mut cfg = overrides::apply(&cfg, &args.overrides)?;
    if let Some(n) = args.actors {
        cfg.runner.actors = n;
    }
    if let Some(s) = args.steps {
        cfg.train.total_steps = Some(s);
    }
    if let Some(s) = args.seed {
        cfg.train.seed = s;
    }
    cfg.validate("the command line (--actors, --steps, --seed)")?;
    Ok(cfg)
}

fn spawn(exe: &Path, paths: &RunPaths, run_id: &str, role: Role, incarnation: u32) -> Result<Child> {
    let logs = paths.dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let log_path = logs.join(format!("{}.log", role.name()));
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path)
        .with_context(|| format!("cannot open {}", log_path.display()))?;
    let mut cmd = Command::new(exe);
    match role {
        Role::Learner => cmd.arg("learner"),
        Role::Evaluator => cmd.arg("evaluator"),
        Role::Actor(i) => cmd.arg("actor").args(["--actor-id", &i.to_string(), "--incarnation", &incarnation.to_string()]),
    };
    cmd.arg("--run-dir").arg(&paths.dir).args(["--run-id", run_id]);
    if role == Role::Learner {
        // Measured in learner/PERF.md: a second burn thread gains nothing on the update (so
        // the core is better left to an actor), and keeping glibc from returning every large
        // buffer to the OS saves about 1 ms per update.
        cmd.env("RAYON_NUM_THREADS", "1");
        cmd.env("GLIBC_TUNABLES", "glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=268435456");
    }
    cmd.stdin(Stdio::null()).stdout(log.try_clone()?).stderr(log);
    cmd.spawn().with_context(|| format!("cannot start {} ({})", role.name(), exe.display()))
}

/// Trains: the whole life of a run.
pub fn train(args: &TrainArgs) -> Result<()> {
    let cfg = config_from_args(args)?;
    let run_id = new_run_id();
    let dir = args.run_dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(&run_id));
    let paths = RunPaths::new(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create run directory {}", dir.display()))?;
    write_atomic(&paths.config(), cfg.to_toml().as_bytes()).with_context(|| format!("cannot write {}", paths.config().display()))?;
    write_atomic(&paths.run_id(), run_id.as_bytes()).with_context(|| format!("cannot write {}", paths.run_id().display()))?;

    ipc::quiet_logs();
    let cleaned = ipc::clean_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("launcher: removed the shared memory of {cleaned} dead process(es) of earlier runs");
    }
    let node = ipc::node("launcher")?;
    let svc = RunServices::open(&node, &run_id)?;
    let control = ipc::control_publisher(&svc.control)?;
    let progress_sub = ipc::progress_subscriber(&svc.progress)?;
    let wake_actors = svc.wake_actors.notifier_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let exe = std::env::current_exe().context("cannot find the launcher's own executable")?;

    eprintln!(
        "launcher: run {run_id} in {}: {} actor(s) x {} robots, {} scene steps, edge embedder {}",
        dir.display(), cfg.runner.actors, cfg.sim.robots, cfg.train.total_steps(), if cfg.td3.edge_embedder { "on (YANA)" } else { "off" }
    );
    let mut procs = vec![Proc { role: Role::Learner, incarnation: 0, child: None }, Proc { role: Role::Evaluator, incarnation: 0, child: None }];
    procs.extend((0..cfg.runner.actors as u32).map(|i| Proc { role: Role::Actor(i), incarnation: 0, child: None }));
    for p in &mut procs {
        p.child = Some(spawn(&exe, &paths, &run_id, p.role, p.incarnation)?);
    }

    let tty = std::io::stderr().is_terminal() && !args.quiet;
    let started = Instant::now();
    let mut last_line = Instant::now();
    let mut progress = Progress::default();
    let mut restarts: Vec<Instant> = Vec::new();
    let mut stopping: Option<Instant> = None;
    let mut learner_done = false;
    let mut failure: Option<String> = None;
    let send_stop = |reason: u32| {
        let _ = control.send_copy(Control { stop: 1, reason });
        let _ = wake_actors.notify();
    };

    while procs.iter().any(|p| p.child.is_some()) {
        if node.wait(Duration::from_millis(100)).is_err() && stopping.is_none() {
            if tty {
                eprintln!();
            }
            eprintln!("launcher: interrupted; stopping the run (checkpoint, clean shutdown)");
            send_stop(2);
            stopping = Some(Instant::now());
        }
        for p in procs.iter_mut() {
            let Some(child) = p.child.as_mut() else { continue };
            let Some(status) = child.try_wait()? else { continue };
            p.child = None;
            match p.role {
                Role::Learner if status.success() => learner_done = true,
                Role::Learner => {
                    failure.get_or_insert(format!("the learner exited with {status}; see {}", dir.join("logs/learner.log").display()));
                }
                Role::Actor(i) if !status.success() && stopping.is_none() && !learner_done => {
                    let now = Instant::now();
                    restarts.retain(|t| now.duration_since(*t) < RESTART_WINDOW);
                    if restarts.len() >= MAX_RESTARTS {
                        failure.get_or_insert(format!("actor {i} failed ({status}) after {MAX_RESTARTS} restarts within {RESTART_WINDOW:?}; see {}", dir.join(format!("logs/actor-{i}.log")).display()));
                        continue;
                    }
                    restarts.push(now);
                    ipc::clean_dead_nodes()?;
                    p.incarnation += 1;
                    eprintln!("launcher: actor {i} exited with {status}; starting incarnation {}", p.incarnation);
                    p.child = Some(spawn(&exe, &paths, &run_id, p.role, p.incarnation)?);
                }
                Role::Evaluator if !status.success() => {
                    eprintln!("launcher: the evaluator exited with {status}; see {}", dir.join("logs/evaluator.log").display());
                }
                _ => {}
            }
        }
        if failure.is_some() && stopping.is_none() {
            send_stop(3);
            stopping = Some(Instant::now());
        }
        if learner_done && stopping.is_none() {
            stopping = Some(Instant::now());
        }
        if let Some(t) = stopping {
            if t.elapsed() > STOP_GRACE {
                for p in procs.iter_mut() {
                    if let Some(mut c) = p.child.take() {
                        eprintln!("launcher: {} did not stop within {STOP_GRACE:?}; killing it", p.role.name());
                        let _ = c.kill();
                        let _ = c.wait();
                    }
                }
            }
        }
        while let Some(s) = progress_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            progress = *s;
        }
        if tty || last_line.elapsed() > Duration::from_secs(10) {
            let line = status_line(&progress, &cfg, started.elapsed());
            if tty {
                eprint!("\r{line}\x1b[K");
            } else {
                eprintln!("{line}");
            }
            last_line = Instant::now();
        }
    }
    if tty {
        eprintln!();
    }
    ipc::clean_dead_nodes()?;
    drop((control, progress_sub, wake_actors, svc, node));
    if let Some(f) = failure {
        bail!("run {run_id} failed: {f}");
    }
    eprintln!("launcher: run {run_id} {} in {:.1} s; results in {}", if learner_done { "finished" } else { "stopped" }, started.elapsed().as_secs_f64(), dir.display());
    if let Ok(c) = std::fs::read_to_string(paths.counts()) {
        eprintln!("launcher: transitions per actor (counts.csv):\n{}", c.trim_end());
    }
    if let Ok(b) = std::fs::read_to_string(paths.best_info()) {
        let line: Vec<&str> = b.lines().filter(|l| !l.starts_with('#')).collect();
        eprintln!("launcher: best model (best/): {}", line.join(", "));
    }
    Ok(())
}

fn status_line(p: &Progress, cfg: &RunConfig, elapsed: Duration) -> String {
    let total = cfg.train.total_steps().max(1);
    let frac = (p.inserted as f64 / total as f64).min(1.0);
    let width = 24;
    let filled = (frac * width as f64) as usize;
    let secs = elapsed.as_secs_f64().max(1e-3);
    let eta = if frac > 0.0 { secs * (1.0 - frac) / frac } else { f64::NAN };
    let eta = if eta.is_finite() { format!("{}m{:02}s", (eta / 60.0) as u64, (eta % 60.0) as u64) } else { "--".into() };
    format!(
        "[{}{}] {}/{} steps | epoch {}/{} | {:.0} upd/s | success {:.2} | collisions {:.2} | ETA {eta}",
        "#".repeat(filled), ".".repeat(width - filled), p.inserted, total, p.epoch.min(cfg.train.epochs_total()), cfg.train.epochs_total(),
        p.updates as f64 / secs, p.success_rate, p.collision_rate
    )
}
