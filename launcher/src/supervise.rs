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
//! it stalls again without moving in between ([`crate::watchdog`]). A learner that diverged
//! (non-finite loss or weights) is not restarted: the run stops with its error, and so does a
//! failure that would recur (a child's exit status 4: no space, read-only, permission). The
//! evaluator is watched by its heartbeat reports like the others. See docs/FAULTS.md.

use crate::cli::{HostRole, TrainArgs};
use crate::gateway::{self, GatewayArgs};
use crate::overrides;
use crate::watchdog::{self, Restart, RestartLimit, Stuck, Verdict, Watchdog};
use anyhow::{Context, Result, anyhow, bail};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use yana_shared::config::RunConfig;
use yana_shared::ipc::{self, Control, Progress, RunServices};
use yana_shared::run::{RunPaths, write_atomic};

/// How long children get to stop after the stop message before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(60);
/// The learner counts as alive (so actors can be judged by their own heartbeats) while its
/// last progress message is at most this old: while the learner is down, actors block on
/// their lossless sends and cannot report.
const LEARNER_FRESH: Duration = Duration::from_secs(2);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Learner,
    Evaluator,
    Gateway,
    Actor(u32),
}

impl Role {
    fn name(&self) -> String {
        match self {
            Role::Learner => "learner".into(),
            Role::Evaluator => "evaluator".into(),
            Role::Gateway => "gateway".into(),
            Role::Actor(i) => format!("actor-{i}"),
        }
    }
}

struct Proc {
    role: Role,
    incarnation: u32,
    child: Option<Child>,
    /// The gateway's standard input: closing it tells the gateway to stop.
    stdin: Option<ChildStdin>,
    /// When the current child started, and when it last gave a sign of life.
    started: Instant,
    last_beat: Instant,
    /// Its restart limit: within the window, and in a row without progress.
    limit: RestartLimit,
    /// Killed by the launcher to be restarted (not a failure of its own).
    forced_restart: bool,
    /// Exited, and to be started again at this time (the restart back-off).
    restart_at: Option<Instant>,
}

/// What one host of a run runs, and how its processes start.
struct Host {
    exe: PathBuf,
    paths: RunPaths,
    run_id: String,
    /// `Some(runner.learner_threads)` where the learner (and the evaluator) run here.
    learner_threads: Option<usize>,
    /// The gateway's arguments, on a host of a multi-host run.
    gateway: Option<GatewayArgs>,
}

impl Host {
    /// The processes of a host start as this very executable.
    fn new(paths: RunPaths, run_id: String, learner_threads: Option<usize>, gateway: Option<GatewayArgs>) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the launcher's own executable")?;
        Ok(Self { exe, paths, run_id, learner_threads, gateway })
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

/// The configuration a `train` command line asks for, validated.
pub fn config_from_args(args: &TrainArgs) -> Result<RunConfig> {
    let cfg = RunConfig::load_or_default(args.config.as_deref())?;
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
    "train.epochs",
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
    let marks = [paths.config(), paths.checkpoint().with_file_name(""), paths.metrics()];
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
    let log = paths.dir.join("resumes.log");
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&log).with_context(|| format!("cannot append to {}", log.display()))?;
    // Where the change took effect: the steps of the checkpoint the run goes on from.
    let at = yana_learner::worker::saved_state(paths).map_or(0, |s| s.inserted);
    writeln!(f, "launch {launch}, from step {at}: --set {}", overrides.join(" --set ")).with_context(|| format!("cannot append to {}", log.display()))?;
    Ok(())
}

fn spawn(host: &Host, role: Role, incarnation: u32) -> Result<(Child, Option<ChildStdin>)> {
    let paths = &host.paths;
    let logs = paths.dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let log_path = logs.join(format!("{}.log", role.name()));
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path)
        .with_context(|| format!("cannot open {}", log_path.display()))?;
    let mut cmd = Command::new(&host.exe);
    match role {
        Role::Learner => cmd.arg("learner"),
        Role::Evaluator => cmd.arg("evaluator"),
        Role::Actor(i) => cmd.arg("actor").args(["--actor-id", &i.to_string(), "--incarnation", &incarnation.to_string()]),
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
            &mut cmd
        }
    };
    cmd.arg("--run-dir").arg(&paths.dir).args(["--run-id", &host.run_id]);
    // So that a child that starts after this launcher died still knows it is orphaned.
    cmd.env(yana_shared::run::PARENT_PID_ENV, std::process::id().to_string());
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

/// The last line of a log that says what went wrong, for the launcher's own error.
fn last_error_line(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines().rev().find(|l| l.contains("error")).map(|l| l.trim().to_string())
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
        _ => learner_host(args),
    }
}

/// A single-host run, or the learner host of a multi-host one.
fn learner_host(args: &TrainArgs) -> Result<()> {
    let (cfg, dir) = match &args.resume {
        Some(d) => (resume_config(d, args)?, d.clone()),
        None => {
            let cfg = config_from_args(args)?;
            let dir = args.run_dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(new_run_id()));
            refuse_existing_run(&dir)?;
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
    let launches_path = dir.join("launches");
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
    });
    let host = Host::new(paths.clone(), run_id.clone(), Some(cfg.runner.learner_threads), gateway)?;
    eprintln!(
        "launcher: run {run_id} in {}{}: {} actor(s) x {} robots, {} scene steps, edge embedder {}{}",
        dir.display(), if args.resume.is_some() { " (resumed)" } else { "" }, cfg.runner.actors, cfg.sim.robots_label(), cfg.train.total_steps(),
        if cfg.td3.edge_embedder { "on (YANA)" } else { "off" },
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
        bail!("run {run_id} failed: {f}");
    }
    eprintln!("launcher: run {run_id} {} in {:.1} s; results in {}", if outcome.learner_done { "finished" } else { "stopped" }, started.elapsed().as_secs_f64(), dir.display());
    if let Ok(c) = std::fs::read_to_string(paths.counts()) {
        eprintln!("launcher: transitions per actor (counts.csv):\n{}", c.trim_end());
    }
    if let Ok(b) = std::fs::read_to_string(paths.best_info()) {
        let line: Vec<&str> = b.lines().filter(|l| !l.starts_with('#')).collect();
        eprintln!("launcher: best model (best/): {}", line.join(", "));
    }
    if let Some(w) = evaluation_warning(&paths) {
        eprintln!("launcher: warning: {w}");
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
        out.push(format!("{} of {closed} epochs were not evaluated (epochs {}; eval.csv marks those it knew of as missed)", missed.len(), list(&missed)));
    }
    if !paths.best_info().exists() {
        out.push(format!("there is no best model: best/ is missing (see {})", paths.dir.join("logs/evaluator.log").display()));
    } else if missed.last() == Some(&closed) {
        let last_ok = evaluated.iter().next_back().map_or("none".to_string(), u32::to_string);
        out.push(format!("best/ is stale: chosen among evaluations up to epoch {last_ok}, not the last epoch {closed}"));
    }
    (!out.is_empty()).then(|| out.join("; "))
}

/// An actor host: joins the learner host's run, then runs a gateway and `--actors` actors
/// until the run ends (or Ctrl-C).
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
    eprintln!(
        "launcher: host {host_name} joined run {run_id} at {endpoint}: actors {}..{} x {} robots; logs in {}",
        grant.first_actor, grant.first_actor + actors as u32, cfg.sim.robots_label(), dir.display()
    );
    let gateway = GatewayArgs { side: gateway::Side::Actors, run_dir: dir.clone(), run_id: run_id.clone(), endpoint, host: host_name.clone(), launch, actors: actors as u32, tls: args.tls.clone() };
    let host = Host::new(paths, run_id.clone(), None, Some(gateway))?;
    let mut roles = vec![(Role::Gateway, 0)];
    roles.extend((0..actors as u32).map(|i| (Role::Actor(grant.first_actor + i), grant.first_incarnation)));
    let started = Instant::now();
    let outcome = supervise(&host, &cfg, &roles, args.quiet)?;
    if let Some(f) = outcome.failure {
        bail!("host {host_name} of run {run_id} failed: {f}");
    }
    eprintln!("launcher: host {host_name}'s part of run {run_id} ended after {:.1} s; logs in {}", started.elapsed().as_secs_f64(), dir.display());
    Ok(())
}

/// How a host's supervision ended.
struct Outcome {
    /// The learner finished its budget (learner host).
    learner_done: bool,
    /// What went wrong, if the run stopped on a failure.
    failure: Option<String>,
}

/// Starts `roles` on `host` and supervises them until all have exited: restarts, hangs,
/// signals, the end of the run.
fn supervise(host: &Host, cfg: &RunConfig, roles: &[(Role, u32)], quiet: bool) -> Result<Outcome> {
    ipc::quiet_logs();
    let cleaned = ipc::clean_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("launcher: removed the shared memory of {cleaned} dead process(es) of earlier runs");
    }
    let node = ipc::node("launcher")?;
    let svc = RunServices::open(&node, &host.run_id)?;
    let control = ipc::control_publisher(&svc.control)?;
    let progress_sub = ipc::progress_subscriber(&svc.progress)?;
    let report_sub = ipc::report_subscriber(&svc.reports)?;
    let wake_actors = ipc::wake_notifier(&svc.wake_actors)?;
    let dir = &host.paths.dir;

    // Validated finite and at most a year (config.rs); a bad value is a clear error there.
    let secs = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::MAX);
    let now = Instant::now();
    let mut procs: Vec<Proc> = roles
        .iter()
        .map(|&(role, incarnation)| Proc {
            role,
            incarnation,
            child: None,
            stdin: None,
            started: now,
            last_beat: now,
            limit: RestartLimit::new(cfg.runner.max_restarts as usize, secs(cfg.runner.restart_window_s)),
            forced_restart: false,
            restart_at: None,
        })
        .collect();
    for p in &mut procs {
        let (child, stdin) = spawn(host, p.role, p.incarnation)?;
        (p.child, p.stdin) = (Some(child), stdin);
    }

    let hang = secs(cfg.runner.heartbeat_timeout_s);
    let window = secs(cfg.runner.restart_window_s);
    let (backoff_base, backoff_max) = (secs(cfg.runner.restart_backoff_s), secs(cfg.runner.restart_backoff_max_s));
    let mut stall_watch = Watchdog::new(secs(cfg.runner.progress_timeout_s), Instant::now());
    // Per actor index, (incarnation, transitions it reported having sent): the in-flight
    // count of a stall report.
    let mut reported_sent: std::collections::HashMap<u32, (u32, u64)> = std::collections::HashMap::new();
    let max_restarts = cfg.runner.max_restarts as usize;
    let tty = std::io::stderr().is_terminal() && !quiet;
    let mut last_line = Instant::now();
    let mut progress = Progress::default();
    // The first progress this launcher saw, and when: rates and the ETA count from it, so
    // that a resumed run does not credit this launch with the updates of earlier ones.
    let mut first_seen: Option<(Instant, Progress)> = None;
    let mut stopping: Option<Instant> = None;
    let mut learner_done = false;
    let mut failure: Option<String> = None;
    // The learner's last sign of life: its own progress here, or (on an actor host) any
    // progress the gateway brought.
    let mut learner_beat = Instant::now();
    // Actors are judged by their heartbeats only from this moment: the learner was alive.
    let mut actors_judged_from = Instant::now();
    let mut learner_was_fresh = true;
    let send_stop = |reason: u32| {
        let _ = control.send_copy(Control { stop: 1, reason });
        let _ = wake_actors.notify();
    };

    while procs.iter().any(|p| p.child.is_some() || p.restart_at.is_some()) {
        if node.wait(Duration::from_millis(100)).is_err() && stopping.is_none() {
            if tty {
                eprintln!();
            }
            eprintln!("launcher: interrupted; stopping {} (clean shutdown)", if host.learner() { "the run (checkpoint)" } else { "this host's actors" });
            send_stop(2);
            stopping = Some(Instant::now());
        }
        // Signs of life: the learner's progress (its heartbeat), the actors' reports.
        let learner_pid = procs.iter().find(|p| p.role == Role::Learner).and_then(|p| p.child.as_ref()).map(Child::id);
        while let Some(s) = progress_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            let fresh = if host.learner() { Some(s.learner_id) == learner_pid } else { s.heartbeat != progress.heartbeat || s.learner_id != progress.learner_id };
            progress = *s;
            first_seen.get_or_insert((Instant::now(), progress));
            if fresh {
                learner_beat = Instant::now();
            }
        }
        if let Some(p) = procs.iter_mut().find(|p| p.role == Role::Learner) {
            p.last_beat = p.last_beat.max(learner_beat);
        }
        while let Some(r) = report_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            if r.actor_id == ipc::EVALUATOR_ID {
                if let Some(p) = procs.iter_mut().find(|p| p.role == Role::Evaluator) {
                    p.last_beat = Instant::now();
                }
                continue;
            }
            if let Some(p) = procs.iter_mut().find(|p| p.role == Role::Actor(r.actor_id) && p.incarnation == r.incarnation) {
                p.last_beat = Instant::now();
            }
            reported_sent.insert(r.actor_id, (r.incarnation, r.sent));
        }
        let learner_fresh = if host.learner() {
            procs.iter().any(|p| p.role == Role::Learner && p.child.is_some() && p.last_beat.elapsed() < LEARNER_FRESH)
        } else {
            learner_beat.elapsed() < LEARNER_FRESH
        };
        if learner_fresh && !learner_was_fresh {
            actors_judged_from = Instant::now();
        }
        learner_was_fresh = learner_fresh;
        if stopping.is_none() {
            for p in procs.iter_mut() {
                let Some(child) = p.child.as_mut() else { continue };
                let since = match p.role {
                    // The evaluator reports between evaluation episodes and while it waits.
                    Role::Learner | Role::Evaluator => p.last_beat.max(p.started),
                    Role::Actor(_) if learner_fresh => p.last_beat.max(p.started).max(actors_judged_from),
                    _ => continue,
                };
                if since.elapsed() > hang {
                    eprintln!(
                        "launcher: {} sent no heartbeat for {:.1} s (runner.heartbeat_timeout_s = {}); killing it, to be restarted like a crashed one",
                        p.role.name(), since.elapsed().as_secs_f64(), cfg.runner.heartbeat_timeout_s
                    );
                    let _ = child.kill();
                }
            }
        }
        if host.learner() && stopping.is_none() && !learner_done {
            let all_alive = first_seen.is_some() && procs.iter().all(|p| p.child.is_some());
            let verdict = stall_watch.observe(progress.inserted, progress.updates, all_alive, Instant::now());
            if verdict != Verdict::Moving {
                let in_flight: u64 = reported_sent
                    .iter()
                    .filter_map(|(&a, &(inc, sent))| {
                        let i = a as usize;
                        (i < ipc::MAX_ACTORS && progress.incarnation[i] == inc).then(|| sent.saturating_sub(progress.next_seq[i]))
                    })
                    .sum();
                let counters = yana_learner::rate_limit::Counters { updates: progress.updates, inserted: progress.inserted, replay_len: progress.replay_len, total: progress.total_steps };
                let (stuck, why) = watchdog::diagnose(&cfg.rate, counters, in_flight);
                if tty {
                    eprintln!();
                }
                eprintln!(
                    "launcher: no progress for {:.0} s (runner.progress_timeout_s) at {} scene steps, {} updates, every process alive: {why}",
                    cfg.runner.progress_timeout_s, progress.inserted, progress.updates
                );
                if verdict == Verdict::StalledAgain {
                    failure.get_or_insert(format!(
                        "the run stalled again at {} scene steps and {} updates after restarting the stuck side, with no progress in between ({why}); see the logs in {}",
                        progress.inserted, progress.updates, dir.join("logs").display()
                    ));
                } else {
                    let victims: Vec<&mut Proc> = match stuck {
                        Stuck::Learner => procs.iter_mut().filter(|p| p.role == Role::Learner).collect(),
                        Stuck::Actors => procs.iter_mut().filter(|p| matches!(p.role, Role::Actor(_))).collect(),
                    };
                    eprintln!("launcher: restarting the {} to get the run moving", if stuck == Stuck::Learner { "learner" } else { "actors" });
                    for p in victims {
                        if let Some(c) = p.child.as_mut() {
                            p.forced_restart = true;
                            let _ = c.kill();
                        }
                    }
                }
            }
        }
        let mut restart_actors = false;
        for p in procs.iter_mut() {
            let Some(child) = p.child.as_mut() else { continue };
            let Some(status) = child.try_wait()? else { continue };
            p.child = None;
            let closing = p.role == Role::Gateway && p.stdin.is_none();
            p.stdin = None;
            let log = dir.join(format!("logs/{}.log", p.role.name()));
            if p.role == Role::Learner && status.success() {
                learner_done = true;
                continue;
            }
            if p.role == Role::Gateway && status.code() == Some(gateway::EXIT_REFUSED) {
                let why = last_error_line(&log).unwrap_or_else(|| "the learner host refused this host".into());
                failure.get_or_insert(format!("{why}; see {}", log.display()));
                continue;
            }
            if status.success() || closing || stopping.is_some() || learner_done {
                continue;
            }
            // Reaped; now its shared memory can go, which also releases the others' ports
            // that were waiting on it.
            ipc::clean_dead_nodes()?;
            if p.role == Role::Learner && status.code() == Some(yana_learner::worker::EXIT_DIVERGED) {
                let why = last_error_line(&log).unwrap_or_else(|| "training diverged".into());
                failure.get_or_insert(format!("the learner stopped: {why}; see {}", log.display()));
                continue;
            }
            // A failure that would recur (no space, read-only, permission; or the run directory
            // gone): restarting would only repeat it. The run stops with what to fix.
            let vanished = !dir.exists();
            if status.code() == Some(yana_shared::run::EXIT_RECURRING) || vanished {
                let why = if vanished { format!("the run directory {} is gone", dir.display()) } else { last_error_line(&log).unwrap_or_else(|| "a failure that would recur".into()) };
                failure.get_or_insert(format!(
                    "{} stopped ({status}): {why}; a restart would meet the same failure, so the run stops (fix it, e.g. free space, then `launcher --resume {}` continues from the last checkpoint and journal); see {}",
                    p.role.name(), dir.display(), log.display()
                ));
                continue;
            }
            let now = Instant::now();
            let mut nth = None;
            if !std::mem::take(&mut p.forced_restart) {
                let why = || last_error_line(&log).map(|l| format!(" ({l})")).unwrap_or_default();
                match p.limit.failed(now, progress.inserted) {
                    Restart::Again(n) => nth = Some(n),
                    Restart::TooManyInWindow(n) => {
                        failure.get_or_insert(format!(
                            "{} failed ({status}){} after {n} restart(s) within {:.0} s, the limit (runner.max_restarts, runner.restart_window_s); see {}",
                            p.role.name(), why(), window.as_secs_f64(), log.display()
                        ));
                        continue;
                    }
                    Restart::TooManyWithoutProgress(n) => {
                        failure.get_or_insert(format!(
                            "{} failed ({status}){} again after {n} restart(s) in a row with the run still at scene step {}, the limit (runner.max_restarts): another restart would not help; see {}",
                            p.role.name(), why(), progress.inserted, log.display()
                        ));
                        continue;
                    }
                }
            }
            if matches!(p.role, Role::Actor(_)) {
                p.incarnation += 1;
            }
            let delay = nth.map_or(Duration::ZERO, |n| watchdog::backoff(n, backoff_base, backoff_max));
            if let Some(n) = nth {
                eprintln!(
                    "launcher: {} exited with {status}; restarting it in {:.1} s (incarnation {}, restart {n} of {max_restarts} within {:.0} s)",
                    p.role.name(), delay.as_secs_f64(), p.incarnation, window.as_secs_f64()
                );
            }
            // An actor host's gateway held what its actors sent and the learner had not yet
            // acknowledged: that is gone with it, so its actors start over as new incarnations
            // (the learner counts the lost transitions as lost) rather than wait for it.
            restart_actors |= p.role == Role::Gateway && !host.learner();
            p.restart_at = Some(now + delay);
        }
        // Restarts whose back-off has passed (none once the run is stopping).
        for p in procs.iter_mut() {
            let Some(at) = p.restart_at else { continue };
            if stopping.is_some() || learner_done {
                p.restart_at = None;
            } else if Instant::now() >= at {
                p.restart_at = None;
                let (c, stdin) = spawn(host, p.role, p.incarnation)?;
                (p.child, p.stdin) = (Some(c), stdin);
                let now = Instant::now();
                (p.started, p.last_beat) = (now, now);
            }
        }
        if restart_actors {
            eprintln!("launcher: the gateway restarted; restarting this host's actors as new incarnations");
            for p in procs.iter_mut().filter(|p| matches!(p.role, Role::Actor(_))) {
                if let Some(c) = p.child.as_mut() {
                    p.forced_restart = true;
                    let _ = c.kill();
                }
            }
        }
        if failure.is_some() && stopping.is_none() {
            send_stop(3);
            stopping = Some(Instant::now());
        }
        if learner_done && stopping.is_none() {
            stopping = Some(Instant::now());
        }
        // The gateway goes last: once every other process here is gone (the learner has had
        // every remote goodbye; this host's actors have had their counts acknowledged).
        if procs.iter().filter(|p| p.role != Role::Gateway).all(|p| p.child.is_none() && p.restart_at.is_none()) {
            for p in procs.iter_mut().filter(|p| p.role == Role::Gateway) {
                p.stdin = None;
            }
            stopping.get_or_insert_with(Instant::now);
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
        if tty || last_line.elapsed() > Duration::from_secs(10) {
            let since = first_seen.map(|(t, p)| (p, t.elapsed()));
            let line = status_line(&progress, since, cfg);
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
    Ok(Outcome { learner_done, failure })
}

/// The progress line. `since` is the first progress of this launch and the time since it:
/// the update rate and the ETA are measured over that stretch, not from the run's step 0.
fn status_line(p: &Progress, since: Option<(Progress, Duration)>, cfg: &RunConfig) -> String {
    let total = cfg.train.total_steps().max(1);
    let frac = (p.inserted as f64 / total as f64).min(1.0);
    let width = 24;
    let filled = (frac * width as f64) as usize;
    let (rate, eta) = match since {
        Some((p0, dt)) if dt.as_secs_f64() > 0.0 => {
            let secs = dt.as_secs_f64();
            let steps_rate = p.inserted.saturating_sub(p0.inserted) as f64 / secs;
            let left = total.saturating_sub(p.inserted) as f64;
            (p.updates.saturating_sub(p0.updates) as f64 / secs, if steps_rate > 0.0 { left / steps_rate } else { f64::NAN })
        }
        _ => (0.0, f64::NAN),
    };
    let eta = if eta.is_finite() { format!("{}m{:02}s", (eta / 60.0) as u64, (eta % 60.0) as u64) } else { "--".into() };
    format!(
        "[{}{}] {}/{} steps | epoch {}/{} | {:.0} upd/s | success {:.2} | collisions {:.2} | ETA {eta}",
        "#".repeat(filled), ".".repeat(width - filled), p.inserted, total, p.epoch.min(cfg.train.epochs_total()), cfg.train.epochs_total(),
        rate, p.success_rate, p.collision_rate
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_run_counts_its_rate_and_eta_from_this_launch() {
        let cfg = RunConfig::default();
        let total = cfg.train.total_steps();
        let at = |inserted: u64, updates: u64| Progress { inserted, updates, epoch: 2, ..Progress::default() };
        // Resumed at 80 % of the run; 1000 steps and 1000 updates in the 10 s since.
        let (p0, p) = (at(total * 4 / 5, total * 4 / 5), at(total * 4 / 5 + 1000, total * 4 / 5 + 1000));
        let line = status_line(&p, Some((p0, Duration::from_secs(10))), &cfg);
        assert!(line.contains("| 100 upd/s |"), "{line}");
        let left_s = (total - p.inserted) / 100;
        assert!(line.contains(&format!("ETA {}m{:02}s", left_s / 60, left_s % 60)), "{line}");
        let line = status_line(&p, None, &cfg);
        assert!(line.contains("| 0 upd/s |") && line.contains("ETA --"), "{line}");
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
