//! The supervisor of one host's processes: what it does when a child exits, hangs, or the run
//! stands still, as a type whose steps are methods with the clock passed in. It reaches its
//! children only through [`Processes`] and [`ChildProcess`], so the restart, hang, stall and
//! back-off policies are unit-tested with fake children and a fake clock (the tests below);
//! [`super`] drives it with real processes and the run's shared memory.
//!
//! One turn of the driver's loop: feed in what arrived ([`Supervisor::on_progress`],
//! [`Supervisor::on_report`], [`Supervisor::interrupt`]), then [`Supervisor::step`], which
//! watches heartbeats, watches progress, reaps exited children, starts the restarts whose
//! back-off has passed and settles how the run stops; [`Supervisor::status_line`] renders.

use super::watchdog::{self, Restart, RestartLimit, Stuck, Verdict, Watchdog};
use anyhow::Result;
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::exit::Exit;
use yana_shared::ipc::{self, ActorReport, Progress, StopReason};

/// How long children get to stop after the stop message before they are killed.
pub const STOP_GRACE: Duration = Duration::from_secs(60);
/// The learner counts as alive (so actors can be judged by their own heartbeats) while its
/// last progress message is at most this old: while the learner is down, actors block on
/// their lossless sends and cannot report.
pub const LEARNER_FRESH: Duration = Duration::from_secs(2);
/// The progress line's update rate is measured over this last stretch of time, so that it
/// falls to 0 within this long of the run standing still.
pub const RATE_WINDOW: Duration = Duration::from_secs(10);
/// The progress line says how long the run has stood still once nothing moved for this long.
pub const STILL_AFTER: Duration = Duration::from_secs(5);

/// A process of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// The TD3 learner.
    Learner,
    /// The per-epoch evaluator.
    Evaluator,
    /// The bridge to other hosts of a multi-host run.
    Gateway,
    /// Actor `i`.
    Actor(u32),
}

impl Role {
    /// Its name in logs and file names (`logs/<name>.log`).
    pub fn name(&self) -> String {
        match self {
            Role::Learner => "learner".into(),
            Role::Evaluator => "evaluator".into(),
            Role::Gateway => "gateway".into(),
            Role::Actor(i) => format!("actor-{i}"),
        }
    }
}

/// How a child exited.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChildExit {
    /// Its exit code; `None` when a signal ended it.
    pub code: Option<i32>,
    /// The status in words, for messages (e.g. `exit status: 1`).
    pub text: String,
}

impl ChildExit {
    /// Exited with status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }
}

impl From<std::process::ExitStatus> for ChildExit {
    fn from(s: std::process::ExitStatus) -> Self {
        Self { code: s.code(), text: s.to_string() }
    }
}

impl std::fmt::Display for ChildExit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// One started child, as the supervisor sees it.
pub trait ChildProcess {
    /// Its process id.
    fn id(&self) -> u32;
    /// Its exit, once it has exited (reaping it).
    fn try_wait(&mut self) -> Result<Option<ChildExit>>;
    /// Kills it (SIGKILL); it is reaped by a later [`ChildProcess::try_wait`].
    fn kill(&mut self);
    /// Kills it and waits for it.
    fn kill_and_wait(&mut self);
    /// Closes its standard input (the gateway stops when it closes).
    fn close_stdin(&mut self);
}

/// Where the supervisor's children come from, and how it talks to them all.
pub trait Processes {
    /// A started child.
    type Child: ChildProcess;
    /// Starts the process of `role`, as incarnation `incarnation` of it.
    fn spawn(&mut self, role: Role, incarnation: u32) -> Result<Self::Child>;
    /// A child exited with a failure and was reaped: its shared memory can go (which also
    /// releases the others' ports that were waiting on it).
    fn reaped(&mut self) -> Result<()>;
    /// Tells every process of the run to stop.
    fn send_stop(&mut self, reason: StopReason);
}

/// The limits of supervision, from `[runner]` (validated finite and at most a year).
#[derive(Clone, Debug)]
struct Limits {
    hang: Duration,
    window: Duration,
    max_restarts: usize,
    backoff_base: Duration,
    backoff_max: Duration,
    progress_timeout: Duration,
}

impl Limits {
    fn of(cfg: &RunConfig) -> Self {
        let secs = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::MAX);
        let r = &cfg.runner;
        Self {
            hang: secs(r.heartbeat_timeout_s),
            window: secs(r.restart_window_s),
            max_restarts: r.max_restarts as usize,
            backoff_base: secs(r.restart_backoff_s),
            backoff_max: secs(r.restart_backoff_max_s),
            progress_timeout: secs(r.progress_timeout_s),
        }
    }
}

/// One supervised role and its current child.
struct Proc<C> {
    role: Role,
    incarnation: u32,
    child: Option<C>,
    /// The gateway's standard input was closed by the supervisor (its exit is then expected).
    stdin_closed: bool,
    /// When the current child started, and when it last gave a sign of life.
    started: Instant,
    last_beat: Instant,
    /// Its restart limit: within the window, and in a row without progress.
    limit: RestartLimit,
    /// Killed by the supervisor to be restarted (not a failure of its own).
    forced_restart: bool,
    /// Exited, and to be started again at this time (the restart back-off).
    restart_at: Option<Instant>,
}

/// How a host's supervision ended.
#[derive(Debug)]
pub struct Outcome {
    /// The learner finished its budget (learner host).
    pub learner_done: bool,
    /// What went wrong, if the run stopped on a failure.
    pub failure: Option<String>,
    /// The failure was the learner's divergence (a non-finite loss), not a crash.
    pub diverged: bool,
    /// The run stopped because it was interrupted (Ctrl-C, SIGTERM).
    pub interrupted: bool,
}

/// The supervisor of one host: its children, what it has heard from them, and how the run
/// is ending.
pub struct Supervisor<C> {
    procs: Vec<Proc<C>>,
    cfg: RunConfig,
    limits: Limits,
    /// The run directory: its `logs/` say why a child failed.
    paths: yana_shared::run::RunPaths,
    /// The learner (and the evaluator) run on this host.
    learner_host: bool,
    /// The learner's latest progress.
    progress: Progress,
    /// The first progress this supervisor saw, and when: rates and the ETA count from it, so
    /// that a resumed run does not credit this launch with the updates of earlier ones.
    first_seen: Option<(Instant, Progress)>,
    /// The learner's last sign of life: its own progress (learner host), or any progress the
    /// gateway brought (actor host).
    learner_beat: Instant,
    /// Actors are judged by their heartbeats only from this moment: the learner was alive.
    actors_judged_from: Instant,
    learner_was_fresh: bool,
    stall_watch: Watchdog,
    /// Per actor index, (incarnation, transitions it reported having sent): the in-flight
    /// count of a stall report.
    reported_sent: HashMap<u32, (u32, u64)>,
    /// Actor hosts of a multi-host run (on its learner host, [`Supervisor::on_links`]): how
    /// many have connected so far, and the lost ones with when they were lost.
    remote_hosts: usize,
    lost_hosts: Vec<(String, Instant)>,
    /// The learner's update count over the last [`RATE_WINDOW`] (the progress line's rate).
    recent: VecDeque<(Instant, u64)>,
    /// When the scene steps or the updates last moved.
    moved_at: Instant,
    /// Since when the run is stopping.
    stopping: Option<Instant>,
    /// The learner stopped on a divergence.
    diverged: bool,
    /// [`Supervisor::interrupt`] was called.
    interrupted: bool,
    learner_done: bool,
    failure: Option<String>,
    /// What the supervisor has to say, for the driver to print.
    messages: Vec<String>,
}

impl<C: ChildProcess> Supervisor<C> {
    /// Starts one child per `(role, first incarnation)` of `roles`.
    pub fn start<P: Processes<Child = C>>(procs: &mut P, cfg: &RunConfig, roles: &[(Role, u32)], learner_host: bool, dir: &Path, now: Instant) -> Result<Self> {
        let limits = Limits::of(cfg);
        let mut list = Vec::with_capacity(roles.len());
        for &(role, incarnation) in roles {
            list.push(Proc {
                role,
                incarnation,
                child: Some(procs.spawn(role, incarnation)?),
                stdin_closed: false,
                started: now,
                last_beat: now,
                limit: RestartLimit::new(limits.max_restarts, limits.window),
                forced_restart: false,
                restart_at: None,
            });
        }
        Ok(Self {
            procs: list,
            stall_watch: Watchdog::new(limits.progress_timeout, now),
            limits,
            cfg: cfg.clone(),
            paths: yana_shared::run::RunPaths::new(dir),
            learner_host,
            progress: Progress::default(),
            first_seen: None,
            learner_beat: now,
            actors_judged_from: now,
            learner_was_fresh: true,
            reported_sent: HashMap::new(),
            remote_hosts: 0,
            lost_hosts: Vec::new(),
            recent: VecDeque::new(),
            moved_at: now,
            stopping: None,
            diverged: false,
            interrupted: false,
            learner_done: false,
            failure: None,
            messages: Vec::new(),
        })
    }

    /// Whether any child runs or waits to be restarted: the driver loops while it does.
    pub fn running(&self) -> bool {
        self.procs.iter().any(|p| p.child.is_some() || p.restart_at.is_some())
    }

    /// Whether the run is stopping.
    #[cfg(test)]
    pub fn stopping(&self) -> bool {
        self.stopping.is_some()
    }

    /// What the supervisor said since the last call, oldest first.
    pub fn take_messages(&mut self) -> Vec<String> {
        std::mem::take(&mut self.messages)
    }

    /// How supervision ended.
    pub fn outcome(self) -> Outcome {
        Outcome { learner_done: self.learner_done, failure: self.failure, diverged: self.diverged, interrupted: self.interrupted }
    }

    fn say(&mut self, m: String) {
        self.messages.push(m);
    }

    fn log_of(&self, role: Role) -> PathBuf {
        self.paths.log(&role.name())
    }

    /// Ctrl-C or SIGTERM: every process is told to stop cleanly (once).
    pub fn interrupt<P: Processes<Child = C>>(&mut self, procs: &mut P, now: Instant) {
        if self.stopping.is_some() {
            return;
        }
        let what = if self.learner_host { "the run (checkpoint)" } else { "this host's actors" };
        self.say(format!("launcher: interrupted; stopping {what} (clean shutdown)"));
        procs.send_stop(StopReason::Interrupted);
        self.stopping = Some(now);
        self.interrupted = true;
    }

    /// A progress message: the learner's heartbeat, and the run's counters.
    pub fn on_progress(&mut self, s: Progress, now: Instant) {
        let fresh = if self.learner_host {
            let pid = self.procs.iter().find(|p| p.role == Role::Learner).and_then(|p| p.child.as_ref()).map(ChildProcess::id);
            Some(s.learner_id) == pid
        } else {
            s.heartbeat != self.progress.heartbeat || s.learner_id != self.progress.learner_id
        };
        if (s.inserted, s.updates) != (self.progress.inserted, self.progress.updates) {
            self.moved_at = now;
        }
        self.progress = s;
        self.first_seen.get_or_insert((now, s));
        if self.recent.back().is_none_or(|(t, _)| now.saturating_duration_since(*t) >= Duration::from_millis(500)) {
            self.recent.push_back((now, s.updates));
        }
        // Keep one sample at or before the window's start, so that the rate spans all of it.
        while self.recent.len() > 1 && self.recent.get(1).is_some_and(|(t, _)| now.saturating_duration_since(*t) >= RATE_WINDOW) {
            self.recent.pop_front();
        }
        if fresh {
            self.learner_beat = now;
            let beat = self.learner_beat;
            if let Some(p) = self.procs.iter_mut().find(|p| p.role == Role::Learner) {
                p.last_beat = p.last_beat.max(beat);
            }
        }
    }

    /// The actor hosts' links, as the learner host's gateway sees them (`links.toml`): how
    /// many hosts have connected so far, and the lost ones with how long they have been.
    pub fn on_links(&mut self, hosts: usize, lost: &[(String, Duration)], now: Instant) {
        self.remote_hosts = hosts;
        self.lost_hosts = lost.iter().map(|(h, d)| (h.clone(), now.checked_sub(*d).unwrap_or(now))).collect();
    }

    /// An actor's (or the evaluator's) report: its heartbeat, and what it has sent.
    pub fn on_report(&mut self, r: &ActorReport, now: Instant) {
        if r.actor_id == ipc::EVALUATOR_ID {
            if let Some(p) = self.procs.iter_mut().find(|p| p.role == Role::Evaluator) {
                p.last_beat = now;
            }
            return;
        }
        if let Some(p) = self.procs.iter_mut().find(|p| p.role == Role::Actor(r.actor_id) && p.incarnation == r.incarnation) {
            p.last_beat = now;
        }
        self.reported_sent.insert(r.actor_id, (r.incarnation, r.sent));
    }

    /// One turn: heartbeats, progress, exits, due restarts, and how the run stops.
    pub fn step<P: Processes<Child = C>>(&mut self, procs: &mut P, now: Instant) -> Result<()> {
        self.watch_heartbeats(now);
        self.watch_progress(now);
        self.reap(procs, now)?;
        self.restart_due(procs, now)?;
        self.settle(procs, now);
        Ok(())
    }

    /// Kills a child that gave no sign of life for `runner.heartbeat_timeout_s`; it is then
    /// restarted like a crashed one. Actors are judged only while the learner is alive.
    fn watch_heartbeats(&mut self, now: Instant) {
        let learner_fresh = if self.learner_host {
            self.procs.iter().any(|p| p.role == Role::Learner && p.child.is_some() && now.saturating_duration_since(p.last_beat) < LEARNER_FRESH)
        } else {
            now.saturating_duration_since(self.learner_beat) < LEARNER_FRESH
        };
        if learner_fresh && !self.learner_was_fresh {
            self.actors_judged_from = now;
        }
        self.learner_was_fresh = learner_fresh;
        if self.stopping.is_some() {
            return;
        }
        let mut hung = Vec::new();
        for p in self.procs.iter_mut() {
            let Some(child) = p.child.as_mut() else { continue };
            let since = match p.role {
                // The evaluator reports between evaluation episodes and while it waits.
                Role::Learner | Role::Evaluator => p.last_beat.max(p.started),
                Role::Actor(_) if learner_fresh => p.last_beat.max(p.started).max(self.actors_judged_from),
                _ => continue,
            };
            let quiet = now.saturating_duration_since(since);
            if quiet > self.limits.hang {
                child.kill();
                hung.push((p.role, quiet));
            }
        }
        for (role, quiet) in hung {
            self.say(format!(
                "launcher: {} sent no heartbeat for {:.1} s (runner.heartbeat_timeout_s = {}); killing it, to be restarted like a crashed one",
                role.name(), quiet.as_secs_f64(), self.cfg.runner.heartbeat_timeout_s
            ));
        }
    }

    /// The progress watchdog: a run standing still while every process is alive gets the
    /// stuck side restarted, and stops with an error if it stalls again without moving.
    fn watch_progress(&mut self, now: Instant) {
        if !self.learner_host || self.stopping.is_some() || self.learner_done {
            return;
        }
        let all_alive = self.first_seen.is_some() && self.procs.iter().all(|p| p.child.is_some());
        let progress = self.progress;
        let verdict = self.stall_watch.observe(progress.inserted, progress.updates, all_alive, now);
        if verdict == Verdict::Moving {
            return;
        }
        let in_flight: u64 = self
            .reported_sent
            .iter()
            .filter_map(|(&a, &(inc, sent))| {
                let i = a as usize;
                (i < ipc::MAX_ACTORS && progress.incarnation[i] == inc).then(|| sent.saturating_sub(progress.next_seq[i]))
            })
            .sum();
        let counters = yana_learner::rate_limit::Counters { updates: progress.updates, inserted: progress.inserted, replay_len: progress.replay_len, total: progress.total_steps };
        let (stuck, why) = watchdog::diagnose(&self.cfg.rate, counters, in_flight);
        self.say(format!(
            "launcher: no progress for {:.0} s (runner.progress_timeout_s) at {} scene steps, {} updates, every process alive: {why}",
            self.cfg.runner.progress_timeout_s, progress.inserted, progress.updates
        ));
        // The learner waits for steps while an actor host is lost: whatever the counts say of
        // the steps in flight, those of that host cannot arrive, and nothing on this host can
        // bring them. Say which host and since when, restart only this host's own actors (they
        // are stuck too, or the steps would move), and wait for the host, up to
        // runner.link_lost_timeout_s.
        let local = self.procs.iter().any(|p| matches!(p.role, Role::Actor(_)));
        if !self.lost_hosts.is_empty() && !yana_learner::rate_limit::may_update(&self.cfg.rate, counters) {
            let longest = self.lost_hosts.iter().map(|(_, t)| now.saturating_duration_since(*t)).max().unwrap_or_default();
            let hosts: Vec<String> = self.lost_hosts.iter().map(|(h, t)| format!("{h} (lost its link {} ago)", clock(now.saturating_duration_since(*t)))).collect();
            let limit = self.cfg.runner.link_lost_timeout_s;
            if longest.as_secs_f64() >= limit {
                self.failure.get_or_insert(format!(
                    "the run stands still without actor host {}: lost for longer than runner.link_lost_timeout_s = {limit} s; it stops (checkpoint, journal); `launcher --resume {}` goes on, and the host rejoins with its own command",
                    hosts.join(", "), self.paths.dir.display()
                ));
                return;
            }
            self.say(format!(
                "launcher: the run waits for actor host {}: its steps cannot come from this host{}; it stops if the host is still lost {limit} s after it went (runner.link_lost_timeout_s); see {}",
                hosts.join(", "),
                if local { ", so only this host's own actors are restarted" } else { ", which has no actors of its own: nothing here to restart" },
                self.paths.log("gateway").display()
            ));
            self.stall_watch.wait_out();
            if local {
                self.restart(|r| matches!(r, Role::Actor(_)));
            }
            return;
        }
        if verdict == Verdict::StalledAgain {
            self.failure.get_or_insert(format!(
                "the run stalled again at {} scene steps and {} updates after restarting the stuck side, with no progress in between ({why}); see the logs in {}",
                progress.inserted, progress.updates, self.paths.logs_dir().display()
            ));
            return;
        }
        // Steps that stand still with every actor host connected: the link may carry nothing
        // (a gateway that lost its routes), so the gateway is restarted with this host's actors.
        let gateway = self.remote_hosts > 0 && self.procs.iter().any(|p| p.role == Role::Gateway);
        let side = match stuck {
            Stuck::Learner => "learner",
            Stuck::Actors if gateway && local => "gateway and this host's actors",
            Stuck::Actors if gateway => "gateway (the actor hosts are connected but their steps do not arrive)",
            Stuck::Actors => "actors",
        };
        self.say(format!("launcher: restarting the {side} to get the run moving"));
        match stuck {
            Stuck::Learner => self.restart(|r| r == Role::Learner),
            Stuck::Actors => self.restart(|r| matches!(r, Role::Actor(_)) || (gateway && r == Role::Gateway)),
        }
    }

    /// Kills the children of the roles `victim` picks, to be restarted at once (not counted
    /// as their failures).
    fn restart(&mut self, victim: impl Fn(Role) -> bool) {
        for p in self.procs.iter_mut() {
            if let (true, Some(c)) = (victim(p.role), p.child.as_mut()) {
                p.forced_restart = true;
                c.kill();
            }
        }
    }

    /// Reaps the children that exited and decides, for each, whether the run stops, or when
    /// it is restarted (the back-off).
    fn reap<P: Processes<Child = C>>(&mut self, procs: &mut P, now: Instant) -> Result<()> {
        let mut restart_actors = false;
        for i in 0..self.procs.len() {
            let Some(child) = self.procs[i].child.as_mut() else { continue };
            let Some(status) = child.try_wait()? else { continue };
            let p = &mut self.procs[i];
            p.child = None;
            let role = p.role;
            let closing = role == Role::Gateway && std::mem::take(&mut p.stdin_closed);
            let log = self.log_of(role);
            if role == Role::Learner && status.success() {
                self.learner_done = true;
                continue;
            }
            if role == Role::Gateway && (Exit::Refused.is(status.code) || Exit::Unreachable.is(status.code)) {
                let why = last_error_line(&log).unwrap_or_else(|| "the learner host refused this host, or could not be reached".into());
                self.failure.get_or_insert(format!("{why}; see {}", log.display()));
                continue;
            }
            if status.success() || closing || self.stopping.is_some() || self.learner_done {
                continue;
            }
            procs.reaped()?;
            if role == Role::Learner && Exit::Diverged.is(status.code) {
                let why = last_error_line(&log).unwrap_or_else(|| "training diverged".into());
                self.failure.get_or_insert(format!("the learner stopped: {why}; see {}", log.display()));
                self.diverged = true;
                continue;
            }
            // A failure that would recur (no space, read-only, permission; or the run directory
            // gone): restarting would only repeat it. The run stops with what to fix.
            let vanished = !self.paths.dir.exists();
            if Exit::Recurring.is(status.code) || vanished {
                let why = if vanished { format!("the run directory {} is gone", self.paths.dir.display()) } else { last_error_line(&log).unwrap_or_else(|| "a failure that would recur".into()) };
                self.failure.get_or_insert(format!(
                    "{} stopped ({status}): {why}; a restart would meet the same failure, so the run stops (fix it, e.g. free space, then `launcher --resume {}` continues from the last checkpoint and journal); see {}",
                    role.name(), self.paths.dir.display(), log.display()
                ));
                continue;
            }
            let mut nth = None;
            let p = &mut self.procs[i];
            if !std::mem::take(&mut p.forced_restart) {
                let why = || last_error_line(&log).map(|l| format!(" ({l})")).unwrap_or_default();
                match p.limit.failed(now, self.progress.inserted) {
                    Restart::Again(n) => nth = Some(n),
                    Restart::TooManyInWindow(n) => {
                        self.failure.get_or_insert(format!(
                            "{} failed ({status}){} after {n} restart(s) within {:.0} s, the limit (runner.max_restarts, runner.restart_window_s); see {}",
                            role.name(), why(), self.limits.window.as_secs_f64(), log.display()
                        ));
                        continue;
                    }
                    Restart::TooManyWithoutProgress(n) => {
                        self.failure.get_or_insert(format!(
                            "{} failed ({status}){} again after {n} restart(s) in a row with the run still at scene step {}, the limit (runner.max_restarts): another restart would not help; see {}",
                            role.name(), why(), self.progress.inserted, log.display()
                        ));
                        continue;
                    }
                }
            }
            if matches!(role, Role::Actor(_)) {
                p.incarnation += 1;
            }
            let delay = nth.map_or(Duration::ZERO, |n| watchdog::backoff(n, self.limits.backoff_base, self.limits.backoff_max));
            p.restart_at = Some(now + delay);
            let incarnation = p.incarnation;
            if let Some(n) = nth {
                self.say(format!(
                    "launcher: {} exited with {status}; restarting it in {:.1} s (incarnation {incarnation}, restart {n} of {} within {:.0} s)",
                    role.name(), delay.as_secs_f64(), self.limits.max_restarts, self.limits.window.as_secs_f64()
                ));
            }
            // An actor host's gateway held what its actors sent and the learner had not yet
            // acknowledged: that is gone with it, so its actors start over as new incarnations
            // (the learner counts the lost transitions as lost) rather than wait for it.
            restart_actors |= role == Role::Gateway && !self.learner_host;
        }
        if restart_actors {
            self.say("launcher: the gateway restarted; restarting this host's actors as new incarnations".into());
            for p in self.procs.iter_mut().filter(|p| matches!(p.role, Role::Actor(_))) {
                if let Some(c) = p.child.as_mut() {
                    p.forced_restart = true;
                    c.kill();
                }
            }
        }
        Ok(())
    }

    /// Starts the restarts whose back-off has passed (none once the run is stopping).
    fn restart_due<P: Processes<Child = C>>(&mut self, procs: &mut P, now: Instant) -> Result<()> {
        let ending = self.stopping.is_some() || self.learner_done;
        for p in self.procs.iter_mut() {
            let Some(at) = p.restart_at else { continue };
            if ending {
                p.restart_at = None;
            } else if now >= at {
                p.restart_at = None;
                p.child = Some(procs.spawn(p.role, p.incarnation)?);
                (p.started, p.last_beat) = (now, now);
            }
        }
        Ok(())
    }

    /// How the run stops: on a failure every process is told to; once the learner is done
    /// the rest follow; the gateway goes last; past [`STOP_GRACE`] the stragglers are killed.
    fn settle<P: Processes<Child = C>>(&mut self, procs: &mut P, now: Instant) {
        if self.failure.is_some() && self.stopping.is_none() {
            procs.send_stop(StopReason::Failed);
            self.stopping = Some(now);
        }
        if self.learner_done && self.stopping.is_none() {
            self.stopping = Some(now);
        }
        // The gateway goes last: once every other process here is gone (the learner has had
        // every remote goodbye; this host's actors have had their counts acknowledged).
        if self.procs.iter().filter(|p| p.role != Role::Gateway).all(|p| p.child.is_none() && p.restart_at.is_none()) {
            for p in self.procs.iter_mut().filter(|p| p.role == Role::Gateway) {
                if let (false, Some(c)) = (p.stdin_closed, p.child.as_mut()) {
                    c.close_stdin();
                    p.stdin_closed = true;
                }
            }
            self.stopping.get_or_insert(now);
        }
        if self.stopping.is_some_and(|t| now.saturating_duration_since(t) > STOP_GRACE) {
            let mut killed = Vec::new();
            for p in self.procs.iter_mut() {
                if let Some(mut c) = p.child.take() {
                    c.kill_and_wait();
                    killed.push(p.role);
                }
            }
            for role in killed {
                self.say(format!("launcher: {} did not stop within {STOP_GRACE:?}; killing it", role.name()));
            }
        }
    }

    /// The progress line. The update rate and the ETA are measured from the first progress
    /// of this launch, not from the run's step 0.
    pub fn status_line(&self, now: Instant) -> String {
        let rate = match self.recent.front() {
            Some(&(t, u)) if now.saturating_duration_since(t) > Duration::ZERO => self.progress.updates.saturating_sub(u) as f64 / now.saturating_duration_since(t).as_secs_f64(),
            _ => 0.0,
        };
        let still = now.saturating_duration_since(self.moved_at);
        let pace = Pace { launch: self.first_seen.map(|(t, p)| (p, now.saturating_duration_since(t))), rate, still_for: (self.first_seen.is_some() && still >= STILL_AFTER).then_some(still) };
        status_line(&self.progress, &pace, &self.cfg)
    }
}

/// The last line of a log that says what went wrong, for the launcher's own error.
fn last_error_line(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines().rev().find(|l| l.contains("error")).map(|l| l.trim().to_string())
}

/// A duration as `1h02m03s`, `2m05s` or `45s`.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
    }
}

/// The pace of a run, as the progress line tells it.
struct Pace {
    /// The first progress of this launch and the time since it: the ETA is measured over that
    /// stretch, not from the run's step 0.
    launch: Option<(Progress, Duration)>,
    /// Updates per second over the last [`RATE_WINDOW`].
    rate: f64,
    /// How long nothing has moved, once that is at least [`STILL_AFTER`].
    still_for: Option<Duration>,
}

/// The progress line: the current update rate, and while the run stands still, for how long
/// (and no ETA).
fn status_line(p: &Progress, pace: &Pace, cfg: &RunConfig) -> String {
    let total = cfg.train.total_steps().max(1);
    let frac = (p.inserted as f64 / total as f64).min(1.0);
    let width = 24;
    let filled = (frac * width as f64) as usize;
    let eta = match pace.launch {
        Some((p0, dt)) if dt.as_secs_f64() > 0.0 && pace.still_for.is_none() => {
            let steps_rate = p.inserted.saturating_sub(p0.inserted) as f64 / dt.as_secs_f64();
            if steps_rate > 0.0 { total.saturating_sub(p.inserted) as f64 / steps_rate } else { f64::NAN }
        }
        _ => f64::NAN,
    };
    let eta = if eta.is_finite() { clock(Duration::from_secs_f64(eta)) } else { "--".into() };
    let still = pace.still_for.map(|d| format!(", standing still for {}", clock(d))).unwrap_or_default();
    format!(
        "[{}{}] {}/{} steps | epoch {}/{} | {:.0} upd/s{still} | success {:.2} | collisions {:.2} | ETA {eta}",
        "#".repeat(filled), ".".repeat(width - filled), p.inserted, total, p.epoch.min(cfg.train.epochs_total()), cfg.train.epochs_total(),
        pace.rate, p.success_rate, p.collision_rate
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    /// What the fake children have done, shared by the fakes and the test.
    #[derive(Default)]
    struct World {
        next_pid: u32,
        /// (role, incarnation, pid) of every start, in order.
        spawned: Vec<(Role, u32, u32)>,
        /// pid → the exit it will report at its next `try_wait`.
        exits: HashMap<u32, ChildExit>,
        killed: Vec<u32>,
        stdin_closed: Vec<u32>,
        stops: Vec<StopReason>,
        reaped: usize,
    }

    struct Fakes(Rc<RefCell<World>>);

    struct FakeChild {
        pid: u32,
        world: Rc<RefCell<World>>,
    }

    impl ChildProcess for FakeChild {
        fn id(&self) -> u32 {
            self.pid
        }
        fn try_wait(&mut self) -> Result<Option<ChildExit>> {
            Ok(self.world.borrow_mut().exits.remove(&self.pid))
        }
        fn kill(&mut self) {
            let mut w = self.world.borrow_mut();
            w.killed.push(self.pid);
            w.exits.entry(self.pid).or_insert(ChildExit { code: None, text: "signal: 9 (SIGKILL)".into() });
        }
        fn kill_and_wait(&mut self) {
            self.kill();
        }
        fn close_stdin(&mut self) {
            self.world.borrow_mut().stdin_closed.push(self.pid);
        }
    }

    impl Processes for Fakes {
        type Child = FakeChild;
        fn spawn(&mut self, role: Role, incarnation: u32) -> Result<FakeChild> {
            let mut w = self.0.borrow_mut();
            w.next_pid += 1;
            let pid = w.next_pid;
            w.spawned.push((role, incarnation, pid));
            Ok(FakeChild { pid, world: self.0.clone() })
        }
        fn reaped(&mut self) -> Result<()> {
            self.0.borrow_mut().reaped += 1;
            Ok(())
        }
        fn send_stop(&mut self, reason: StopReason) {
            self.0.borrow_mut().stops.push(reason);
        }
    }

    /// A supervisor of fake children on a fake clock (`t(s)` is `s` seconds after the start).
    struct Harness {
        world: Rc<RefCell<World>>,
        fakes: Fakes,
        sup: Supervisor<FakeChild>,
        t0: Instant,
    }

    fn cfg() -> RunConfig {
        let mut cfg = RunConfig::default();
        let r = &mut cfg.runner;
        (r.heartbeat_timeout_s, r.max_restarts, r.restart_window_s) = (10.0, 3, 300.0);
        (r.restart_backoff_s, r.restart_backoff_max_s, r.progress_timeout_s) = (0.5, 30.0, 120.0);
        cfg
    }

    impl Harness {
        fn new(cfg: &RunConfig, roles: &[(Role, u32)], learner_host: bool) -> Self {
            let world = Rc::new(RefCell::new(World::default()));
            let mut fakes = Fakes(world.clone());
            let t0 = Instant::now();
            let sup = Supervisor::start(&mut fakes, cfg, roles, learner_host, &std::env::temp_dir(), t0).expect("start");
            Self { world, fakes, sup, t0 }
        }

        /// A single-host run: learner, evaluator, two actors.
        fn single_host() -> Self {
            Self::new(&cfg(), &[(Role::Learner, 0), (Role::Evaluator, 0), (Role::Actor(0), 0), (Role::Actor(1), 0)], true)
        }

        fn t(&self, s: f64) -> Instant {
            self.t0 + Duration::from_secs_f64(s)
        }

        fn pid(&self, role: Role) -> u32 {
            self.world.borrow().spawned.iter().rev().find(|s| s.0 == role).map(|s| s.2).expect("started")
        }

        fn starts(&self, role: Role) -> Vec<u32> {
            self.world.borrow().spawned.iter().filter(|s| s.0 == role).map(|s| s.1).collect()
        }

        fn exit(&self, role: Role, code: i32) {
            let pid = self.pid(role);
            self.world.borrow_mut().exits.insert(pid, ChildExit { code: Some(code), text: format!("exit status: {code}") });
        }

        fn step(&mut self, s: f64) {
            let now = self.t(s);
            self.sup.step(&mut self.fakes, now).expect("step");
        }

        /// Every child beats at `s`: the learner's progress moves to `steps`, each actor reports.
        fn beat(&mut self, s: f64, steps: u64) {
            let now = self.t(s);
            let learner_id = self.pid(Role::Learner);
            let p = Progress { learner_id, inserted: steps, updates: steps / 2, replay_len: steps, total_steps: 1 << 30, heartbeat: steps as u32, ..Progress::default() };
            self.sup.on_progress(p, now);
            for (role, inc, _) in self.world.borrow().spawned.clone() {
                if let Role::Actor(a) = role {
                    self.sup.on_report(&ActorReport { actor_id: a, incarnation: inc, ..ActorReport::default() }, now);
                }
            }
            self.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, now);
        }
    }

    #[test]
    fn a_crashed_actor_is_restarted_after_a_growing_back_off_as_a_new_incarnation() {
        let mut h = Harness::single_host();
        h.beat(0.1, 10);
        h.exit(Role::Actor(1), 1);
        h.step(1.0);
        assert_eq!(h.starts(Role::Actor(1)), vec![0], "not before its back-off (0.5 s)");
        h.step(1.4);
        assert_eq!(h.starts(Role::Actor(1)), vec![0]);
        h.step(1.5);
        assert_eq!(h.starts(Role::Actor(1)), vec![0, 1], "restarted once the back-off passed, as incarnation 1");
        assert_eq!(h.world.borrow().reaped, 1, "its shared memory was cleaned up");
        // The second failure within the window waits twice as long.
        h.beat(2.0, 20);
        h.exit(Role::Actor(1), 1);
        h.step(3.0);
        h.step(3.9);
        assert_eq!(h.starts(Role::Actor(1)).len(), 2);
        h.step(4.0);
        assert_eq!(h.starts(Role::Actor(1)), vec![0, 1, 2]);
        assert!(h.sup.take_messages().iter().any(|m| m.contains("actor-1 exited with exit status: 1; restarting it in 1.0 s")));
        assert!(h.sup.running() && !h.sup.stopping() && h.world.borrow().stops.is_empty());
        assert_eq!(h.starts(Role::Actor(0)), vec![0], "the other actor is untouched");
    }

    #[test]
    fn too_many_restarts_within_the_window_stop_the_run_with_the_reason() {
        let mut h = Harness::single_host();
        let mut t = 0.0;
        for i in 0..3 {
            h.beat(t, 100 * (i + 1));
            h.exit(Role::Learner, 1);
            h.step(t + 0.1);
            t += 60.0;
            h.step(t);
        }
        assert_eq!(h.starts(Role::Learner).len(), 4, "three restarts allowed (runner.max_restarts)");
        h.beat(t, 1000);
        h.exit(Role::Learner, 1);
        h.step(t + 1.0);
        assert_eq!(h.world.borrow().stops, vec![StopReason::Failed]);
        assert!(h.sup.stopping());
        h.step(t + 100.0);
        assert_eq!(h.starts(Role::Learner).len(), 4, "no fourth restart");
        let outcome = h.sup.outcome();
        let f = outcome.failure.expect("a failure");
        assert!(f.contains("learner failed (exit status: 1) after 3 restart(s) within 300 s"), "{f}");
    }

    #[test]
    fn restarts_in_a_row_without_progress_stop_the_run_even_inside_the_window() {
        let mut cfg = cfg();
        cfg.runner.restart_window_s = 1.0;
        let mut h = Harness::new(&cfg, &[(Role::Learner, 0), (Role::Actor(0), 0)], true);
        h.beat(0.0, 500);
        let mut t = 0.0;
        for _ in 0..3 {
            h.exit(Role::Actor(0), 1);
            t += 100.0;
            h.step(t);
            h.step(t + 50.0);
        }
        assert_eq!(h.starts(Role::Actor(0)).len(), 4);
        h.exit(Role::Actor(0), 1);
        h.step(t + 100.0);
        let f = h.sup.outcome().failure.expect("a failure");
        assert!(f.contains("again after 3 restart(s) in a row with the run still at scene step 500"), "{f}");
    }

    #[test]
    fn a_silent_child_is_killed_and_restarted_but_actors_are_not_judged_while_the_learner_is_down() {
        let mut h = Harness::single_host();
        h.beat(0.0, 1);
        // Only the learner and evaluator keep beating; the actors fall silent.
        for s in 1..=9u32 {
            let now = h.t(f64::from(s));
            let id = h.pid(Role::Learner);
            h.sup.on_progress(Progress { learner_id: id, inserted: 2, heartbeat: s, ..Progress::default() }, now);
            h.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, now);
            h.step(f64::from(s));
        }
        assert!(h.world.borrow().killed.is_empty(), "9 s of silence is within the 10 s timeout");
        let now = h.t(10.5);
        let id = h.pid(Role::Learner);
        h.sup.on_progress(Progress { learner_id: id, inserted: 2, heartbeat: 10, ..Progress::default() }, now);
        h.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, now);
        h.step(10.5);
        let a0 = h.world.borrow().spawned.iter().find(|s| s.0 == Role::Actor(0)).expect("actor 0").2;
        assert!(h.world.borrow().killed.contains(&a0), "a silent actor is killed once the learner is alive");
        assert!(h.sup.take_messages().iter().any(|m| m.contains("actor-0 sent no heartbeat for 10.5 s")));

        // With the learner silent too, actors are not judged: they block on lossless sends.
        let mut h = Harness::single_host();
        for s in 1..=30 {
            h.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, h.t(f64::from(s)));
            h.step(f64::from(s) * 0.3);
        }
        let killed: Vec<u32> = h.world.borrow().killed.clone();
        assert!(killed.is_empty(), "no one judged within 9 s: {killed:?}");
        h.step(10.5);
        assert_eq!(h.world.borrow().killed, vec![h.pid(Role::Learner)], "only the silent learner is killed");
    }

    #[test]
    fn a_stalled_run_restarts_the_stuck_side_then_fails_if_it_stalls_again() {
        let mut h = Harness::single_host();
        // Past learning_starts, the learner may update: it is the stuck side.
        let steps = RunConfig::default().rate.learning_starts as u64 * 2;
        let beat_all = |h: &mut Harness, s: f64| {
            h.beat(s, steps);
            h.step(s);
        };
        for s in 0..=119 {
            beat_all(&mut h, f64::from(s));
        }
        assert!(h.world.borrow().killed.is_empty());
        beat_all(&mut h, 121.0);
        let learner = h.world.borrow().spawned[0].2;
        assert_eq!(h.world.borrow().killed, vec![learner], "the learner is restarted");
        h.step(121.1);
        assert_eq!(h.starts(Role::Learner).len(), 2, "at once: a forced restart has no back-off");
        let msgs = h.sup.take_messages();
        assert!(msgs.iter().any(|m| m.contains("no progress for 120 s")) && msgs.iter().any(|m| m.contains("restarting the learner")), "{msgs:?}");
        for s in 122..=250 {
            beat_all(&mut h, f64::from(s));
        }
        assert_eq!(h.world.borrow().stops, vec![StopReason::Failed]);
        let f = h.sup.outcome().failure.expect("a failure");
        assert!(f.contains("the run stalled again"), "{f}");
    }

    #[test]
    fn recurring_and_diverged_failures_stop_the_run_without_a_restart() {
        for (role, code, says) in [
            (Role::Actor(0), Exit::Recurring.code(), "a restart would meet the same failure"),
            (Role::Learner, Exit::Diverged.code(), "the learner stopped"),
        ] {
            let mut h = Harness::single_host();
            h.beat(0.0, 5);
            h.exit(role, code);
            h.step(1.0);
            h.step(100.0);
            assert_eq!(h.starts(role).len(), 1, "{role:?} is not restarted");
            assert_eq!(h.world.borrow().stops, vec![StopReason::Failed]);
            let f = h.sup.outcome().failure.expect("a failure");
            assert!(f.contains(says), "{f}");
        }
    }

    #[test]
    fn a_gateway_that_meets_a_full_disk_is_not_reported_as_refused() {
        // Issue #28: the two statuses were both 4, so this read "refused by the learner host".
        for (code, says, not) in [
            (Exit::Recurring.code(), "a restart would meet the same failure", "refused"),
            (Exit::Refused.code(), "refused", "a restart would meet the same failure"),
        ] {
            let mut h = Harness::new(&cfg(), &[(Role::Gateway, 0), (Role::Actor(4), 7)], false);
            h.exit(Role::Gateway, code);
            h.step(1.0);
            h.step(100.0);
            assert_eq!(h.starts(Role::Gateway).len(), 1, "the gateway is not restarted");
            let f = h.sup.outcome().failure.expect("a failure");
            assert!(f.contains(says) && !f.contains(not), "{f}");
        }
    }

    #[test]
    fn the_end_of_the_run_stops_everyone_kills_stragglers_after_the_grace_and_the_gateway_goes_last() {
        let mut h = Harness::new(&cfg(), &[(Role::Learner, 0), (Role::Gateway, 0), (Role::Actor(0), 0)], true);
        h.beat(0.0, 5);
        h.exit(Role::Learner, 0);
        h.step(1.0);
        assert!(h.sup.stopping(), "the learner finished: the run stops");
        assert!(h.world.borrow().stdin_closed.is_empty(), "the gateway waits for the actor");
        h.exit(Role::Actor(0), 0);
        h.step(2.0);
        let gateway = h.pid(Role::Gateway);
        assert_eq!(h.world.borrow().stdin_closed, vec![gateway], "then the gateway is told to stop");
        assert!(h.sup.running());
        h.step(30.0);
        assert!(h.world.borrow().killed.is_empty());
        h.step(62.0);
        assert_eq!(h.world.borrow().killed, vec![gateway], "past the grace it is killed");
        assert!(!h.sup.running());
        assert_eq!(h.starts(Role::Actor(0)).len(), 1, "nothing restarted while stopping");
        let o = h.sup.outcome();
        assert!(o.learner_done && o.failure.is_none());
    }

    #[test]
    fn an_interrupt_stops_cleanly_and_nothing_is_restarted() {
        let mut h = Harness::single_host();
        h.beat(0.0, 5);
        let (t1, t2) = (h.t(1.0), h.t(1.1));
        h.sup.interrupt(&mut h.fakes, t1);
        h.sup.interrupt(&mut h.fakes, t2);
        assert_eq!(h.world.borrow().stops, vec![StopReason::Interrupted], "said once");
        h.exit(Role::Actor(0), 1);
        h.exit(Role::Actor(1), 0);
        h.exit(Role::Evaluator, 0);
        h.exit(Role::Learner, 0);
        h.step(2.0);
        h.step(20.0);
        assert!(!h.sup.running());
        assert_eq!(h.world.borrow().spawned.len(), 4, "no restarts");
        assert!(h.sup.outcome().failure.is_none());
    }

    #[test]
    fn a_restarted_gateway_on_an_actor_host_restarts_its_actors_as_new_incarnations() {
        let mut h = Harness::new(&cfg(), &[(Role::Gateway, 0), (Role::Actor(4), 7), (Role::Actor(5), 7)], false);
        h.exit(Role::Gateway, 1);
        h.step(1.0);
        let killed = h.world.borrow().killed.clone();
        assert_eq!(killed.len(), 2, "both actors killed: {killed:?}");
        h.step(1.1);
        assert_eq!(h.starts(Role::Actor(4)), vec![7, 8]);
        assert_eq!(h.starts(Role::Actor(5)), vec![7, 8]);
        h.step(1.5);
        assert_eq!(h.starts(Role::Gateway).len(), 2, "the gateway after its own back-off");
        assert!(h.sup.outcome().failure.is_none());
    }

    #[test]
    fn a_resumed_run_counts_its_eta_from_this_launch() {
        let cfg = RunConfig::default();
        let total = cfg.train.total_steps();
        let at = |inserted: u64, updates: u64| Progress { inserted, updates, epoch: 2, ..Progress::default() };
        // Resumed at 80 % of the run; 1000 steps in the 10 s since.
        let (p0, p) = (at(total * 4 / 5, total * 4 / 5), at(total * 4 / 5 + 1000, total * 4 / 5 + 1000));
        let line = status_line(&p, &Pace { launch: Some((p0, Duration::from_secs(10))), rate: 100.0, still_for: None }, &cfg);
        assert!(line.contains("| 100 upd/s |"), "{line}");
        let left_s = (total - p.inserted) / 100;
        assert!(line.contains(&format!("ETA {}", clock(Duration::from_secs(left_s)))), "{line}");
        let line = status_line(&p, &Pace { launch: None, rate: 0.0, still_for: None }, &cfg);
        assert!(line.contains("| 0 upd/s |") && line.contains("ETA --"), "{line}");
        assert_eq!((clock(Duration::from_secs(45)), clock(Duration::from_secs(125)), clock(Duration::from_secs(3723))), ("45s".into(), "2m05s".into(), "1h02m03s".into()));
    }

    #[test]
    fn the_progress_line_shows_the_current_rate_and_how_long_the_run_has_stood_still() {
        // Issue #46: during a stall the line kept an average since the launch, decaying from
        // 68 to 3 upd/s.
        let mut h = Harness::single_host();
        let id = h.pid(Role::Learner);
        let at = |s: f64, n: u64| (Progress { learner_id: id, inserted: n, updates: n, heartbeat: (s * 4.0) as u32, total_steps: 1 << 30, ..Progress::default() }, s);
        for i in 0..=40 {
            let (p, s) = at(f64::from(i) * 0.5, 34 * i as u64);
            h.sup.on_progress(p, h.t(s));
        }
        let line = h.sup.status_line(h.t(20.0));
        assert!(line.contains("| 68 upd/s |") && !line.contains("standing still") && !line.contains("ETA --"), "{line}");
        // Then nothing moves, while the learner keeps beating.
        for i in 41..=290 {
            let (p, s) = at(f64::from(i) * 0.5, 34 * 40);
            h.sup.on_progress(p, h.t(s));
        }
        let line = h.sup.status_line(h.t(145.0));
        assert!(line.contains("| 0 upd/s, standing still for 2m05s |") && line.contains("ETA --"), "{line}");
        let line = h.sup.status_line(h.t(23.0));
        assert!(line.contains("upd/s |"), "3 s without a move is not yet standing still: {line}");
    }

    /// Progress of a run whose learner has used its updates and waits for steps the actors
    /// may bring: the actors' side is stuck.
    fn waiting_for_steps(learner_id: u32, heartbeat: u32) -> Progress {
        Progress { learner_id, inserted: 2000, updates: 2000, replay_len: 2000, total_steps: 1 << 30, heartbeat, ..Progress::default() }
    }

    #[test]
    fn a_learner_host_whose_only_actor_host_is_lost_names_it_waits_and_stops_after_the_link_timeout() {
        let mut cfg = cfg();
        (cfg.runner.progress_timeout_s, cfg.runner.link_lost_timeout_s) = (10.0, 35.0);
        let mut h = Harness::new(&cfg, &[(Role::Learner, 0), (Role::Evaluator, 0), (Role::Gateway, 0)], true);
        let mut lost_at = None;
        for s in 0..=80u32 {
            let now = h.t(f64::from(s));
            let id = h.pid(Role::Learner);
            h.sup.on_progress(waiting_for_steps(id, s), now);
            h.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, now);
            // Host b is lost from t = 3 s on.
            let lost: Vec<(String, Duration)> = if s >= 3 { vec![("b".into(), Duration::from_secs(u64::from(s - 3)))] } else { vec![] };
            h.sup.on_links(1, &lost, now);
            h.step(f64::from(s));
            let said = h.sup.take_messages();
            assert!(!said.iter().any(|m| m.contains("restarting the")), "at {s} s: {said:?}");
            if let Some(m) = said.iter().find(|m| m.contains("waits for actor host")) {
                assert!(m.contains("b (lost its link") && m.contains("no actors of its own: nothing here to restart") && m.contains("runner.link_lost_timeout_s"), "{m}");
                lost_at.get_or_insert(s);
            }
            if h.sup.stopping() {
                break;
            }
        }
        assert_eq!(lost_at, Some(10), "named at the first stall");
        assert!(h.world.borrow().killed.is_empty(), "nothing was restarted");
        assert_eq!(h.world.borrow().stops, vec![StopReason::Failed], "stopped once b was lost past the limit");
        let f = h.sup.outcome().failure.expect("a failure");
        assert!(f.contains("without actor host b") && f.contains("runner.link_lost_timeout_s = 35") && f.contains("--resume"), "{f}");
    }

    #[test]
    fn a_stall_with_every_actor_host_connected_restarts_the_gateway() {
        let mut h = Harness::new(&cfg(), &[(Role::Learner, 0), (Role::Evaluator, 0), (Role::Gateway, 0)], true);
        let gateway = h.pid(Role::Gateway);
        for s in 0..=121u32 {
            let now = h.t(f64::from(s));
            let id = h.pid(Role::Learner);
            h.sup.on_progress(waiting_for_steps(id, s), now);
            h.sup.on_report(&ActorReport { actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() }, now);
            h.sup.on_links(1, &[], now);
            h.step(f64::from(s));
        }
        assert_eq!(h.world.borrow().killed, vec![gateway], "the gateway, not the learner");
        let msgs = h.sup.take_messages();
        assert!(msgs.iter().any(|m| m.contains("restarting the gateway (the actor hosts are connected but their steps do not arrive)")), "{msgs:?}");
        assert_eq!(h.starts(Role::Gateway).len(), 2, "restarted at once");
    }
}
