//! `launcher train`: creates the run directory and the run's shared-memory services, starts
//! the learner, the evaluator and N actors as separate processes, restarts actors that die,
//! shows progress, and on Ctrl-C (SIGINT) or SIGTERM stops them all cleanly: the learner
//! checkpoints, every process removes its shared memory, and whatever a killed child left
//! behind is cleaned up.
//!
//! Supervision: every process is restarted when it fails (the learner from its latest
//! checkpoint), at most `runner.max_restarts` times per process within
//! `runner.restart_window_s`; past that the run stops with an error. A process that gives no
//! sign of life for `runner.heartbeat_timeout_s` (the learner: its progress messages, sent at
//! least every 250 ms; an actor: its reports, at least every second, judged only while the
//! learner is alive) is killed and restarted like a crashed one. Restarts back off: the
//! n-th within the window waits `runner.restart_backoff_s` × 2^(n−1), at most
//! `runner.restart_backoff_max_s`. A run whose scene steps and updates stand still for
//! `runner.progress_timeout_s` while every process is alive is stalled: the launcher logs the
//! rate limiter's state, restarts the side that is stuck, and stops the run with an error if
//! it stalls again without moving in between ([`watchdog`]). A learner that diverged
//! (non-finite loss or weights) is not restarted: the run stops with its error, and so does a
//! failure that would recur (a child's [`Exit::Recurring`]: no space, read-only, permission). The
//! evaluator is watched by its heartbeat reports like the others. See docs/FAULTS.md.

pub(crate) mod args;
pub(crate) mod supervisor;
pub(crate) mod watchdog;

use crate::gateway::{self, GatewayArgs};
use crate::overrides;
use args::{HostRole, TrainArgs};
use supervisor::{ChildExit, ChildProcess, Outcome, Processes, Role, Supervisor};
use anyhow::{Context, Result, anyhow, bail};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use yana_shared::config::RunConfig;
use yana_shared::exit::Exit;
use yana_shared::ipc::{self, Control, RunServices, StopReason};
use yana_shared::run::{RunPaths, write_atomic};

/// What one host of a run runs, and how its processes start.
struct Host {
    exe: PathBuf,
    paths: RunPaths,
    run_id: String,
    /// `Some(runner.learner_threads)` where the learner (and the evaluator) run here.
    learner_threads: Option<usize>,
    /// The gateway's arguments, on a host of a multi-host run.
    gateway: Option<GatewayArgs>,
    /// A Rerun viewer's gRPC address that actor 0 streams its scenes to (`--viewer`).
    viewer: Option<String>,
}

impl Host {
    /// The processes of a host start as this very executable.
    fn new(paths: RunPaths, run_id: String, learner_threads: Option<usize>, gateway: Option<GatewayArgs>) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the launcher's own executable")?;
        Ok(Self { exe, paths, run_id, learner_threads, gateway, viewer: None })
    }

    /// A command that starts this very executable, even where its file has since been
    /// replaced or deleted (a rebuild during a multi-seed run: each seed's processes, and
    /// every restart, are the binary the run began with). On Linux through `/proc/self/exe`,
    /// named as the executable in `ps`; elsewhere by its path.
    fn command(&self) -> Command {
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::process::CommandExt;
            let own = std::path::Path::new("/proc/self/exe");
            if own.exists() {
                let mut cmd = Command::new(own);
                cmd.arg0(&self.exe);
                return cmd;
            }
        }
        Command::new(&self.exe)
    }

    /// Whether the learner (and the evaluator) run here.
    fn learner(&self) -> bool {
        self.learner_threads.is_some()
    }
}

/// A fresh run id: seconds since the epoch and the launcher's pid, in hex.
pub fn new_run_id() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    format!("{secs:x}{:x}", std::process::id())
}

/// The recommended recipe, what a run without `--config` trains: the recipe that made
/// `results/models/yana` (`deploy/configs/recommended.toml`, built in).
pub const RECOMMENDED: &str = include_str!("../../../deploy/configs/recommended.toml");

/// [`RECOMMENDED`] as a configuration.
pub fn recommended() -> Result<RunConfig> {
    Ok(RunConfig::from_toml(RECOMMENDED, "the built-in recommended recipe (deploy/configs/recommended.toml)")?)
}

/// The configuration a `train` command line asks for, validated: `--config`, else the
/// recommended recipe.
pub fn config_from_args(args: &TrainArgs) -> Result<RunConfig> {
    let cfg = match args.config.as_deref() {
        Some(path) => RunConfig::load(path)?,
        None => recommended()?,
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

/// The keys `--set` may change on `--resume`: rates, regularisation, the episode mix and the
/// run's length, which change neither the networks nor the replay's layout.
/// Changing one mid-run is not the paper's schedule: the run's `resumes.log` records it.
pub const RESUME_SETTABLE: &[&str] = &[
    "td3.actor_lr",
    "td3.critic_lr",
    "td3.preactivation_l2",
    "sim.encounter_rate",
    "sim.robots_min",
    "runner.eval_episodes",
    "runner.select_candidates",
    "runner.select_episodes",
    "train.epochs",
    "train.total_steps",
];

/// The run directory and configuration of `--resume RUN_DIR`: its own config.toml with any
/// `--set` of [`RESUME_SETTABLE`] applied, and a checkpoint that loads (checked here, so that
/// a damaged one is one clear error rather than a learner that fails at every restart).
fn resume_config(dir: &Path, args: &TrainArgs) -> Result<RunConfig> {
    if args.config.is_some() || args.actors.is_some() || args.steps.is_some() || args.seed.is_some() || args.run_dir.is_some() {
        bail!("--resume {}: reuses that run's config.toml; --config, --actors, --steps, --seed and --run-dir cannot be combined with it (--set can, for {})", dir.display(), RESUME_SETTABLE.join(", "));
    }
    for o in &args.overrides {
        let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k).trim();
        if !RESUME_SETTABLE.contains(&key) {
            bail!("--resume {} --set {o:?}: {key} cannot change in a running run; only {} can", dir.display(), RESUME_SETTABLE.join(", "));
        }
    }
    let paths = RunPaths::new(dir);
    let cfg = RunConfig::load(&paths.config()).with_context(|| format!("--resume {}", dir.display()))?;
    let cfg = overrides::apply(&cfg, &args.overrides).with_context(|| format!("--resume {}", dir.display()))?;
    if paths.checkpoint().exists() {
        yana_learner::checkpoint::verify(&paths.checkpoint(), &cfg.td3).with_context(|| format!("--resume {}", dir.display()))?;
    }
    Ok(cfg)
}

/// A new run never goes on in another run's directory: its checkpoint and journal would be
/// taken for this run's, under a new run id.
fn refuse_existing_run(dir: &Path) -> Result<()> {
    let paths = RunPaths::new(dir);
    let marks = [paths.config(), paths.checkpoint_dir(), paths.metrics()];
    if let Some(found) = marks.iter().find(|p| p.exists()) {
        bail!(
            "--run-dir {}: holds a run already ({} exists); continue it with `launcher --resume {}`, or choose a new directory",
            dir.display(), found.display(), dir.display()
        );
    }
    Ok(())
}

/// Writes a resumed run's changed config.toml (atomically) and appends the change to its
/// `resumes.log`, so that the run directory says what it was trained with, and when.
fn record_resume_overrides(paths: &RunPaths, cfg: &RunConfig, launch: u32, overrides: &[String]) -> Result<()> {
    if overrides.is_empty() {
        return Ok(());
    }
    write_atomic(&paths.config(), cfg.to_toml().as_bytes()).with_context(|| format!("cannot write {}", paths.config().display()))?;
    let log = paths.resumes_log();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&log).with_context(|| format!("cannot append to {}", log.display()))?;
    // Where the change took effect: the steps of the checkpoint the run goes on from.
    let at = yana_learner::worker::saved_state(paths).map_or(0, |s| s.inserted);
    writeln!(f, "launch {launch}, from step {at}: --set {}", overrides.join(" --set ")).with_context(|| format!("cannot append to {}", log.display()))?;
    Ok(())
}

fn spawn(host: &Host, role: Role, incarnation: u32) -> Result<(Child, Option<ChildStdin>)> {
    let paths = &host.paths;
    let logs = paths.logs_dir();
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let log_path = paths.log(&role.name());
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path)
        .with_context(|| format!("cannot open {}", log_path.display()))?;
    let mut cmd = host.command();
    match role {
        Role::Learner => cmd.arg("learner"),
        Role::Evaluator => cmd.arg("evaluator"),
        Role::Actor(i) => {
            cmd.arg("actor").args(["--actor-id", &i.to_string(), "--incarnation", &incarnation.to_string()]);
            match &host.viewer {
                Some(addr) if i == 0 => cmd.args(["--viewer", addr]),
                _ => &mut cmd,
            }
        }
        Role::Gateway => {
            let g = host.gateway.as_ref().context("a gateway without gateway arguments")?;
            let side = match g.side {
                gateway::Side::Learner => "learner",
                gateway::Side::Actors => "actors",
            };
            cmd.arg("gateway").args(["--side", side, "--endpoint", &g.endpoint, "--host", &g.host])
                .args(["--launch", &g.launch.to_string(), "--actors", &g.actors.to_string()]);
            if let Some(t) = &g.tls {
                cmd.arg("--tls").arg(t);
            }
            cmd.args(["--link-lost-timeout-s", &g.link_lost_timeout_s.to_string()]);
            &mut cmd
        }
    };
    cmd.arg("--run-dir").arg(&paths.dir).args(["--run-id", &host.run_id]);
    // So that a child that starts after this launcher died still knows it is orphaned.
    cmd.env(yana_shared::run::PARENT_PID_ENV, std::process::id().to_string());
    cmd.env(yana_shared::log::FILTER_ENV, yana_shared::log::children_filter());
    if let (Role::Learner, Some(threads)) = (role, host.learner_threads) {
        // runner.learner_threads (learner/PERF.md measures 1 and 2); keeping glibc from
        // returning every large buffer to the OS saves about 1 ms per update.
        cmd.env("RAYON_NUM_THREADS", threads.to_string());
        cmd.env("GLIBC_TUNABLES", "glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=268435456");
    }
    // The gateway runs until its standard input closes; the others need none.
    cmd.stdin(if role == Role::Gateway { Stdio::piped() } else { Stdio::null() });
    cmd.stdout(log.try_clone()?).stderr(log);
    let mut child = cmd.spawn().with_context(|| format!("cannot start {} ({})", role.name(), host.exe.display()))?;
    let stdin = child.stdin.take();
    Ok((child, stdin))
}

/// Which part of a run this command line asks this host to play, checked: `None` for a
/// single-host run.
fn host_role(args: &TrainArgs) -> Result<Option<HostRole>> {
    let role = args.role.or(if args.connect.is_some() {
        Some(HostRole::Actors)
    } else if args.listen.is_some() {
        Some(HostRole::Learner)
    } else {
        None
    });
    let actor_host_flags = args.host.is_some() || args.join_run.is_some() || args.connect_timeout.is_some();
    if role.is_none() && (args.tls.is_some() || args.insecure) {
        bail!("--tls and --insecure secure the link between hosts: they go with --listen (learner host) or --connect (actor host)");
    }
    if role.is_some() {
        crate::unbuilt::hosts()?;
    }
    let security = gateway::Security::of(args.tls.as_ref());
    match role {
        Some(HostRole::Actors) => {
            let Some(c) = &args.connect else { bail!("--role actors needs --connect tcp/LEARNER_HOST:PORT, the learner host's --listen endpoint") };
            gateway::check_endpoint("--connect", c, &security)?;
            if args.listen.is_some() {
                bail!("--listen is for the learner host; an actor host connects to it (--connect)");
            }
            if args.config.is_some() || args.steps.is_some() || args.seed.is_some() || !args.overrides.is_empty() || args.resume.is_some() {
                bail!("--config, --steps, --seed, --set and --resume belong on the learner host: an actor host runs the configuration of the run it joins");
            }
            if let Some(h) = &args.host {
                if !gateway::wire::valid_name(h) {
                    bail!("--host {h:?}: a host name is 1 to 64 letters, digits, '-', '_' or '.'");
                }
            }
            if let Some(t) = args.connect_timeout {
                if !(t > 0.0 && t.is_finite()) {
                    bail!("--connect-timeout {t}: must be a positive number of seconds");
                }
            }
        }
        Some(HostRole::Learner) => {
            let Some(l) = &args.listen else { bail!("--role learner needs --listen tcp/ADDRESS:PORT, where actor hosts join (e.g. tcp/0.0.0.0:7447)") };
            gateway::check_endpoint("--listen", l, &security)?;
            if args.connect.is_some() || actor_host_flags {
                bail!("--connect, --host, --run and --connect-timeout are for actor hosts (--role actors)");
            }
        }
        None if actor_host_flags => bail!("--host, --run and --connect-timeout are for actor hosts: add --connect tls/LEARNER_HOST:PORT"),
        None => {}
    }
    if role.is_some() {
        if args.tls.is_none() && !args.insecure {
            bail!("a run over several hosts needs --tls DIR (mutual TLS; deploy/make-certs.sh makes the certificates) or --insecure (plain TCP, unauthenticated: only on a network you trust entirely)");
        }
        security.check()?;
    }
    Ok(role)
}

/// Trains: the whole life of a run on this host, whichever part it plays.
pub fn train(args: &TrainArgs) -> Result<()> {
    match host_role(args)? {
        Some(HostRole::Actors) => actor_host(args),
        _ if !args.seeds.is_empty() => train_seeds(args),
        _ => learner_host(args).map(|_| ()),
    }
}

/// A run that ended without finishing its budget, and not on a crash: the launcher's exit
/// status tells which ([`RunStopped::exit`]).
#[derive(Debug, thiserror::Error)]
pub enum RunStopped {
    /// Ctrl-C or SIGTERM: every process stopped cleanly; `--resume` goes on.
    #[error("{0}")]
    Interrupted(String),
    /// The learner met a non-finite loss and stopped; restarting would not help.
    #[error("{0}")]
    Diverged(String),
}

impl RunStopped {
    /// The exit status ([`Exit::Interrupted`], [`Exit::Diverged`]).
    pub fn exit(&self) -> Exit {
        match self {
            RunStopped::Interrupted(_) => Exit::Interrupted,
            RunStopped::Diverged(_) => Exit::Diverged,
        }
    }
}

/// The directory of seed `seed` of a multi-seed run in `dir`.
pub fn seed_dir(dir: &Path, seed: u64) -> PathBuf {
    dir.join(format!("seed-{seed}"))
}

/// Whether the run in `paths` trained its whole budget (its last checkpoint says so).
fn run_finished(paths: &RunPaths) -> Result<bool> {
    let cfg = RunConfig::load(&paths.config())?;
    Ok(yana_learner::worker::saved_state(paths).is_some_and(|s| s.inserted >= cfg.train.total_steps() && s.epoch >= cfg.train.epochs_total()))
}

/// `--seeds`: each seed one after the other into `RUN_DIR/seed-K/`, finished ones skipped and
/// stopped ones resumed, so the same command goes on where a stopped study stood. An
/// interrupted seed stops the study (the next command resumes it).
fn train_seeds(args: &TrainArgs) -> Result<()> {
    let Some(dir) = args.run_dir.clone() else {
        bail!("--seeds {}: needs --run-dir DIR (each seed trains into DIR/seed-K)", args.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(","));
    };
    if args.role.is_some() || args.listen.is_some() || args.connect.is_some() {
        bail!("--seeds runs on one host; train a multi-host run one seed at a time with --seed");
    }
    let mut seen = std::collections::BTreeSet::new();
    if let Some(k) = args.seeds.iter().find(|k| !seen.insert(**k)) {
        bail!("--seeds: seed {k} is given twice");
    }
    for (i, &k) in args.seeds.iter().enumerate() {
        let sdir = seed_dir(&dir, k);
        let paths = RunPaths::new(&sdir);
        let finished = if paths.config().exists() {
            if run_finished(&paths)? {
                tracing::info!("seed {k} ({} of {}): finished already in {}; skipped", i + 1, args.seeds.len(), sdir.display());
                if !paths.selection().exists() {
                    select_best(&paths, &RunConfig::load(&paths.config())?)?;
                }
                continue;
            }
            tracing::info!("seed {k} ({} of {}): resuming {}", i + 1, args.seeds.len(), sdir.display());
            learner_host(&TrainArgs { resume: Some(sdir.clone()), quiet: args.quiet, ..TrainArgs::default() })
        } else {
            tracing::info!("seed {k} ({} of {}): training into {}", i + 1, args.seeds.len(), sdir.display());
            learner_host(&TrainArgs { seed: Some(k), seeds: Vec::new(), run_dir: Some(sdir.clone()), ..args.clone() })
        };
        let finished = match finished {
            Err(e) => match e.downcast::<RunStopped>() {
                Ok(RunStopped::Interrupted(m)) => {
                    return Err(RunStopped::Interrupted(format!("seed {k}: {m}; run the same command again to resume it and go on with the other seeds")).into());
                }
                Ok(other) => return Err(other.into()),
                Err(e) => return Err(e),
            },
            Ok(f) => f,
        };
        if !finished {
            bail!("seed {k} stopped before its budget; run the same command again to resume it and go on with the other seeds");
        }
    }
    tracing::info!("all {} seeds trained in {}", args.seeds.len(), dir.display());
    Ok(())
}

/// A single-host run, or the learner host of a multi-host one. Returns whether the learner
/// finished its budget (rather than being stopped).
fn learner_host(args: &TrainArgs) -> Result<bool> {
    let (cfg, dir) = match &args.resume {
        Some(d) => (resume_config(d, args)?, d.clone()),
        None => {
            let cfg = config_from_args(args)?;
            let dir = args.run_dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(new_run_id()));
            refuse_existing_run(&dir)?;
            if let Some(init) = &cfg.train.init_actor {
                yana_learner::worker::initial_actor(init, &cfg)?;
            }
            (cfg, dir)
        }
    };
    if cfg.runner.actors == 0 && args.listen.is_none() {
        bail!("runner.actors = 0: a single-host run needs at least one actor (0 is for a learner host whose actors join from other hosts: --role learner --listen tcp/0.0.0.0:7447)");
    }
    let run_id = new_run_id();
    let paths = RunPaths::new(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create run directory {}", dir.display()))?;
    if args.resume.is_none() {
        write_atomic(&paths.config(), cfg.to_toml().as_bytes()).with_context(|| format!("cannot write {}", paths.config().display()))?;
    }
    write_atomic(&paths.run_id(), run_id.as_bytes()).with_context(|| format!("cannot write {}", paths.run_id().display()))?;
    // Each launch of a run gets its own range of actor incarnations, so a resumed run's actors
    // draw fresh seed streams rather than replaying the first launch's.
    let launches_path = paths.launches();
    let launch: u32 = std::fs::read_to_string(&launches_path).ok().and_then(|t| t.trim().parse().ok()).unwrap_or(0);
    write_atomic(&launches_path, (launch + 1).to_string().as_bytes()).with_context(|| format!("cannot write {}", launches_path.display()))?;
    if args.resume.is_some() {
        record_resume_overrides(&paths, &cfg, launch + 1, &args.overrides)?;
    }
    let first_incarnation = launch << 16;

    let gateway = args.listen.as_ref().map(|l| GatewayArgs {
        side: gateway::Side::Learner,
        run_dir: dir.clone(),
        run_id: run_id.clone(),
        endpoint: l.clone(),
        host: String::new(),
        launch: 0,
        actors: cfg.runner.actors as u32,
        tls: args.tls.clone(),
        link_lost_timeout_s: cfg.runner.link_lost_timeout_s,
    });
    let mut host = Host::new(paths.clone(), run_id.clone(), Some(cfg.runner.learner_threads), gateway)?;
    if let Some(addr) = &args.viewer {
        crate::record::available().context("--viewer")?;
        host.viewer = Some(addr.clone());
        tracing::info!("actor 0 streams its scenes to the Rerun viewer at {addr}");
    }
    tracing::info!(
        "run {run_id} in {}{}: {} actor(s) x {} robots, {} scene steps, edge embedder {}{}{}{}",
        dir.display(), if args.resume.is_some() { " (resumed)" } else { "" }, cfg.runner.actors, cfg.sim.robots_label(), cfg.train.total_steps(),
        if cfg.td3.edge_embedder { "on (YANA)" } else { "off" },
        match (cfg.td3.edge_types, cfg.td3.edge_prediction) {
            (false, false) => "",
            (true, false) => ", edges typed robot / machine / walker",
            (false, true) => ", edges with predicted positions",
            (true, true) => ", edges typed robot / machine / walker, with predicted positions",
        },
        if cfg.td3.edge_attention { ", aggregated by attention" } else { "" },
        args.listen.as_ref().map(|l| format!("; actor hosts join at {l}")).unwrap_or_default()
    );
    let mut roles = vec![(Role::Learner, 0), (Role::Evaluator, 0)];
    if host.gateway.is_some() {
        roles.push((Role::Gateway, 0));
    }
    roles.extend((0..cfg.runner.actors as u32).map(|i| (Role::Actor(i), first_incarnation)));
    let started = Instant::now();
    let outcome = supervise(&host, &cfg, &roles, args.quiet)?;
    if let Some(f) = outcome.failure {
        if outcome.diverged {
            return Err(RunStopped::Diverged(format!("run {run_id} failed: {f}")).into());
        }
        bail!("run {run_id} failed: {f}");
    }
    // The learner exits 0 both when its budget is done and when it was told to stop: its last
    // checkpoint says which.
    let finished = outcome.learner_done && run_finished(&paths).unwrap_or(false);
    tracing::info!("run {run_id} {} in {:.1} s; results in {}", if finished { "finished" } else { "stopped" }, started.elapsed().as_secs_f64(), dir.display());
    if let Ok(c) = std::fs::read_to_string(paths.counts()) {
        tracing::info!("transitions per actor (counts.csv):\n{}", c.trim_end());
    }
    if let Some(w) = evaluation_warning(&paths) {
        tracing::warn!("{w}");
    }
    if finished {
        select_best(&paths, &cfg)?;
    }
    if let Ok(b) = std::fs::read_to_string(paths.best_info()) {
        let line: Vec<&str> = b.lines().filter(|l| !l.starts_with('#')).collect();
        tracing::info!("best model (best/): {}", line.join(", "));
        if finished && cfg.runner.end_check {
            crate::evaluate::check::after_run(&dir, &cfg)?;
        }
    }
    if outcome.interrupted && !finished {
        return Err(RunStopped::Interrupted(format!(
            "run {run_id} was interrupted and stopped cleanly; `launcher --resume {}` goes on from its last checkpoint",
            dir.display()
        ))
        .into());
    }
    Ok(finished)
}

/// The checkpoint choice by the validation set at the end of a finished run
/// ([`crate::evaluate::select`]); `runner.select_candidates = 0` keeps the evaluator's `best/`.
fn select_best(paths: &RunPaths, cfg: &RunConfig) -> Result<()> {
    if cfg.runner.select_candidates == 0 || cfg.runner.select_episodes == 0 {
        return Ok(());
    }
    let started = Instant::now();
    tracing::info!("choosing best/ by {} validation episodes per candidate ...", cfg.runner.select_episodes);
    match crate::evaluate::select::select(paths, cfg, cfg.runner.select_candidates, cfg.runner.select_episodes)? {
        Some(s) => tracing::info!("{} ({:.1} s; selection.csv)", s.describe(), started.elapsed().as_secs_f64()),
        None => tracing::warn!("no evaluated epoch has its weights in snapshots/: best/ is not chosen by validation (see {})", paths.log("evaluator").display()),
    }
    Ok(())
}

/// What the end of a run says about its evaluations: epochs the evaluator missed, and a
/// `best/` that is missing or chosen without the last epochs.
fn evaluation_warning(paths: &RunPaths) -> Option<String> {
    let closed = yana_learner::worker::saved_state(paths)?.epoch;
    if closed == 0 {
        return None;
    }
    let rows = yana_actor::evaluator::eval_epochs(paths);
    let evaluated: std::collections::BTreeSet<u32> = rows.iter().filter(|r| !r.1).map(|r| r.0).collect();
    let mut missed: Vec<u32> = rows.iter().filter(|r| r.1).map(|r| r.0).collect();
    let unseen: Vec<u32> = (1..=closed).filter(|e| !evaluated.contains(e) && !missed.contains(e)).collect();
    missed.extend(unseen);
    missed.sort_unstable();
    let list = |v: &[u32]| v.iter().map(u32::to_string).collect::<Vec<_>>().join(", ");
    let mut out = Vec::new();
    if !missed.is_empty() {
        out.push(format!("{} of {closed} epochs were not evaluated (epochs {}; epochs.csv marks those it knew of as missed)", missed.len(), list(&missed)));
    }
    if !paths.best_info().exists() {
        out.push(format!("there is no best model: best/ is missing (see {})", paths.log("evaluator").display()));
    } else if missed.last() == Some(&closed) {
        let last_ok = evaluated.iter().next_back().map_or("none".to_string(), u32::to_string);
        out.push(format!("best/ is stale: chosen among evaluations up to epoch {last_ok}, not the last epoch {closed}"));
    }
    (!out.is_empty()).then(|| out.join("; "))
}

/// An actor host without the `hosts` feature: says which feature it needs.
#[cfg(not(feature = "hosts"))]
fn actor_host(_args: &TrainArgs) -> Result<()> {
    crate::unbuilt::hosts()
}

/// An actor host: joins the learner host's run, then runs a gateway and `--actors` actors
/// until the run ends (or Ctrl-C).
#[cfg(feature = "hosts")]
fn actor_host(args: &TrainArgs) -> Result<()> {
    use std::sync::atomic::AtomicBool;
    let endpoint = args.connect.clone().context("--connect")?;
    let host_name = args.host.clone().unwrap_or_else(gateway::default_host_name);
    let actors = args.actors.unwrap_or(RunConfig::default().runner.actors);
    if actors == 0 || actors > ipc::MAX_ACTORS {
        bail!("--actors {actors}: an actor host runs 1..={} actors", ipc::MAX_ACTORS);
    }
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0);
    let launch = nanos ^ ((std::process::id() as u64) << 40);
    let request = gateway::wire::JoinRequest { host: host_name.clone(), launch, actors: actors as u32, run_id: args.join_run.clone() };
    let timeout = Duration::from_secs_f64(args.connect_timeout.unwrap_or(60.0));
    let never = AtomicBool::new(false);
    let session = gateway::connect(&endpoint, &gateway::Security::of(args.tls.as_ref()), Instant::now() + timeout, &never)?;
    let grant = gateway::join(&session, &endpoint, &request, timeout)?;
    {
        use zenoh::Wait;
        let _ = session.close().wait();
    }
    let run_id = grant.run_id.clone();
    if !gateway::wire::valid_name(&run_id) {
        bail!("the learner host at {endpoint} granted run id {run_id:?}, which cannot name services or keys");
    }
    let mut cfg = RunConfig::from_toml(&grant.config_toml, "the learner host's config.toml")?;
    cfg.runner.actors = actors;
    let dir = args.run_dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{run_id}-{host_name}")));
    let paths = RunPaths::new(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create run directory {}", dir.display()))?;
    write_atomic(&paths.config(), cfg.to_toml().as_bytes()).with_context(|| format!("cannot write {}", paths.config().display()))?;
    write_atomic(&paths.run_id(), run_id.as_bytes()).with_context(|| format!("cannot write {}", paths.run_id().display()))?;
    gateway::save_grant(&dir, &grant, &host_name, &endpoint)?;
    tracing::info!(
        "host {host_name} joined run {run_id} at {endpoint}: actors {}..{} x {} robots; logs in {}",
        grant.first_actor, grant.first_actor + actors as u32, cfg.sim.robots_label(), dir.display()
    );
    let gateway = GatewayArgs {
        side: gateway::Side::Actors,
        run_dir: dir.clone(),
        run_id: run_id.clone(),
        endpoint,
        host: host_name.clone(),
        launch,
        actors: actors as u32,
        tls: args.tls.clone(),
        link_lost_timeout_s: cfg.runner.link_lost_timeout_s,
    };
    let host = Host::new(paths, run_id.clone(), None, Some(gateway))?;
    let mut roles = vec![(Role::Gateway, 0)];
    roles.extend((0..actors as u32).map(|i| (Role::Actor(grant.first_actor + i), grant.first_incarnation)));
    let started = Instant::now();
    let outcome = supervise(&host, &cfg, &roles, args.quiet)?;
    if let Some(f) = outcome.failure {
        bail!("host {host_name} of run {run_id} failed: {f}");
    }
    if outcome.interrupted {
        return Err(RunStopped::Interrupted(format!("host {host_name}'s part of run {run_id} was interrupted and stopped cleanly")).into());
    }
    tracing::info!("host {host_name}'s part of run {run_id} ended after {:.1} s; logs in {}", started.elapsed().as_secs_f64(), dir.display());
    Ok(())
}

/// The children of this host, as the [`Supervisor`] reaches them: started as this very
/// executable, told to stop through the run's control service.
struct Live<'a> {
    host: &'a Host,
    control: &'a ipc::ControlPublisher,
    wake_actors: &'a ipc::WakeNotifier,
}

/// A child process, and the gateway's standard input (closing it tells the gateway to stop).
struct LiveChild {
    child: Child,
    stdin: Option<ChildStdin>,
}

impl ChildProcess for LiveChild {
    fn id(&self) -> u32 {
        self.child.id()
    }
    fn try_wait(&mut self) -> Result<Option<ChildExit>> {
        Ok(self.child.try_wait()?.map(ChildExit::from))
    }
    fn kill(&mut self) {
        let _ = self.child.kill();
    }
    fn kill_and_wait(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
    fn close_stdin(&mut self) {
        self.stdin = None;
    }
}

impl Processes for Live<'_> {
    type Child = LiveChild;
    fn spawn(&mut self, role: Role, incarnation: u32) -> Result<LiveChild> {
        let (child, stdin) = spawn(self.host, role, incarnation)?;
        Ok(LiveChild { child, stdin })
    }
    fn reaped(&mut self) -> Result<()> {
        ipc::clean_dead_nodes()?;
        Ok(())
    }
    fn send_stop(&mut self, reason: StopReason) {
        let _ = self.control.send_copy(Control::stop(reason));
        let _ = self.wake_actors.notify();
    }
}

/// Starts `roles` on `host` and supervises them until all have exited: restarts, hangs,
/// signals, the end of the run. The policy is the [`Supervisor`]'s; this loop feeds it what
/// arrives on the run's services and prints what it says.
fn supervise(host: &Host, cfg: &RunConfig, roles: &[(Role, u32)], quiet: bool) -> Result<Outcome> {
    ipc::quiet_logs();
    let cleaned = ipc::clean_dead_nodes()?;
    if cleaned > 0 {
        tracing::warn!("removed the shared memory of {cleaned} dead process(es) of earlier runs");
    }
    let node = ipc::node("launcher")?;
    let svc = RunServices::open(&node, &host.run_id)?;
    let control = ipc::control_publisher(&svc.control)?;
    let progress_sub = ipc::progress_subscriber(&svc.progress)?;
    let report_sub = ipc::report_subscriber(&svc.reports)?;
    let wake_actors = ipc::wake_notifier(&svc.wake_actors)?;
    let mut live = Live { host, control: &control, wake_actors: &wake_actors };
    let mut sup = Supervisor::start(&mut live, cfg, roles, host.learner(), &host.paths.dir, Instant::now())?;

    let tty = std::io::stderr().is_terminal() && !quiet;
    let mut last_line = Instant::now();
    // A learner host of a multi-host run: its gateway's view of the actor hosts' links.
    let links = (host.learner() && host.gateway.is_some()).then(|| host.paths.links());
    let mut links_read = Instant::now();
    while sup.running() {
        if let Some(path) = links.as_ref().filter(|_| links_read.elapsed() >= Duration::from_secs(1)) {
            links_read = Instant::now();
            match gateway::links::Links::load(path) {
                Ok(l) => sup.on_links(l.host.len(), &l.lost(gateway::links::now_unix_ms()), Instant::now()),
                Err(e) => tracing::debug!("{e:#}"),
            }
        }
        if node.wait(Duration::from_millis(100)).is_err() {
            sup.interrupt(&mut live, Instant::now());
        }
        // Signs of life: the learner's progress (its heartbeat), the actors' reports.
        while let Some(s) = progress_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            sup.on_progress(*s, Instant::now());
        }
        while let Some(r) = report_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            sup.on_report(&r, Instant::now());
        }
        sup.step(&mut live, Instant::now())?;
        let said = sup.take_messages();
        if tty && !said.is_empty() {
            eprintln!();
        }
        for m in said {
            tracing::warn!("{}", m.strip_prefix("launcher: ").unwrap_or(&m));
        }
        if tty || last_line.elapsed() > Duration::from_secs(10) {
            let line = sup.status_line(Instant::now());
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
    drop((control, progress_sub, report_sub, wake_actors, svc, node));
    Ok(sup.outcome())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_without_a_config_trains_the_recipe_of_the_recommended_model() {
        let cfg = config_from_args(&TrainArgs::default()).expect("the built-in recipe");
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/models/yana/config.toml");
        let mut model = RunConfig::load(std::path::Path::new(path)).expect("results/models/yana/config.toml");
        // The recommended model is one seed of the recipe; the recipe's own seed is the default.
        model.train.seed = cfg.train.seed;
        assert_eq!(cfg, model, "deploy/configs/recommended.toml is not the recipe of results/models/yana");
        assert_ne!(cfg, RunConfig::default(), "the paper's Table 3 is one --config away, not the default");
        let paper = RunConfig::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/configs/paper.toml"))).expect("paper.toml");
        assert_eq!(paper, RunConfig::default());
    }

    #[test]
    fn a_run_starts_from_a_saved_actor_of_its_own_variant_and_names_the_field_otherwise() {
        let models = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../results/models"));
        let mut cfg = recommended().expect("the built-in recipe");
        cfg.train.init_actor = Some(models.join("yana"));
        let actor = yana_learner::worker::initial_actor(&models.join("yana"), &cfg).expect("results/models/yana starts a YANA run");
        let weights = std::fs::read(models.join("yana/actor.bpk")).expect("actor.bpk");
        let saved = yana_shared::flat_weights::load_any(yana_shared::model::NetConfig::new(true).init_actor(&burn::tensor::Device::flex()), &weights).expect("loads");
        assert_eq!(yana_shared::flat_weights::encode_actor(&actor), yana_shared::flat_weights::encode_actor(&saved));
        for (dir, want) in [("yanna", "td3.edge_embedder"), ("none", "model.toml")] {
            let e = format!("{:#}", yana_learner::worker::initial_actor(&models.join(dir), &cfg).expect_err("refused"));
            assert!(e.contains("train.init_actor") && e.contains(want), "{e}");
        }
        // Nor does a run with edge types start from an actor without them.
        cfg.td3.edge_types = true;
        let e = format!("{:#}", yana_learner::worker::initial_actor(&models.join("yana"), &cfg).expect_err("refused"));
        assert!(e.contains("td3.edge_types") && e.contains("with the edge embedder and edge types"), "{e}");
    }

    #[test]
    fn a_run_trains_in_an_imperfect_world_and_a_bad_level_names_its_field() {
        let args = |sets: &[&str]| TrainArgs { overrides: sets.iter().map(|s| s.to_string()).collect(), ..TrainArgs::default() };
        let cfg = config_from_args(&args(&["observation.edge_loss=0.1", "observation.edges=\"perceived\"", "observation.level_range=[0.0, 2.5]"])).expect("trains");
        assert_eq!((cfg.observation.edge_loss, cfg.observation.level_range), (0.1, [0.0, 2.5]));
        let e = format!("{:#}", config_from_args(&args(&["observation.edge_loss=1.5"])).expect_err("refused"));
        assert!(e.contains("observation.edge_loss") && e.contains("--set"), "{e}");
    }

    #[test]
    fn resume_takes_the_settable_keys_records_them_and_refuses_the_rest() {
        let dir = std::env::temp_dir().join(format!("yana-resume-set-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let paths = RunPaths::new(&dir);
        write_atomic(&paths.config(), RunConfig::default().to_toml().as_bytes()).expect("config");
        let args = |sets: &[&str]| TrainArgs { resume: Some(dir.clone()), overrides: sets.iter().map(|s| s.to_string()).collect(), ..TrainArgs::default() };

        let cfg = resume_config(&dir, &args(&["td3.actor_lr=1e-4", "sim.encounter_rate = 0.5", "train.epochs=130"])).expect("settable");
        assert_eq!((cfg.td3.actor_lr, cfg.sim.encounter_rate, cfg.train.epochs), (1e-4, 0.5, 130));
        record_resume_overrides(&paths, &cfg, 2, &["td3.actor_lr=1e-4".into(), "sim.encounter_rate = 0.5".into()]).expect("recorded");
        assert_eq!(RunConfig::load(&paths.config()).expect("rewritten"), cfg);
        let log = std::fs::read_to_string(dir.join("resumes.log")).expect("log");
        assert_eq!(log, "launch 2, from step 0: --set td3.actor_lr=1e-4 --set sim.encounter_rate = 0.5\n");
        // With a checkpoint, the step it goes on from (read as the learner reads it).
        write_atomic(&dir.join("checkpoint").join("learner_state.toml"), b"inserted = 1234\nepoch = 1\nweights_version = 3\ntime_s = 1.5\nreplay_saved_at = 0\n").expect("state");
        record_resume_overrides(&paths, &cfg, 3, &["train.epochs=130".into()]).expect("recorded");
        let log = std::fs::read_to_string(dir.join("resumes.log")).expect("log");
        assert!(log.ends_with("launch 3, from step 1234: --set train.epochs=130\n"), "{log}");

        let before = std::fs::read(paths.config()).expect("config");
        let e = format!("{:#}", resume_config(&dir, &args(&["td3.edge_embedder=false"])).unwrap_err());
        assert!(e.contains("td3.edge_embedder cannot change") && e.contains("td3.actor_lr"), "{e}");
        let e = format!("{:#}", resume_config(&dir, &args(&["sim.encounter_rate=2"])).unwrap_err());
        assert!(e.contains("sim.encounter_rate"), "{e}");
        let e = format!("{:#}", resume_config(&dir, &TrainArgs { seed: Some(1), ..args(&[]) }).unwrap_err());
        assert!(e.contains("--seed"), "{e}");
        assert_eq!(std::fs::read(paths.config()).expect("config"), before, "a refused resume changes nothing");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
