//! The learner process: ingests whole-scene transitions into replay, trains TD3 at the
//! configured update-to-step ratio, broadcasts actor weights, closes epochs (checkpoint and
//! weights for the evaluator), and ends the run. All side effects live here; the replay, the
//! batches and the TD3 update are pure.
//!
//! Faults: a learner started where a checkpoint exists resumes from it (networks, optimiser
//! state, counters, per-actor counts, and the replay buffer if one was saved), then reads the
//! replay journal's tail into replay and counts, so it has every transition it acknowledged
//! ([`crate::intake`]); a non-finite
//! loss or weight stops it with [`Diverged`] before anything non-finite is broadcast or
//! checkpointed; its progress message doubles as a heartbeat for the launcher; it stops
//! cleanly, with a checkpoint, when the launcher that started it dies.

use crate::arrivals::{self, ActorCounts, progress_message};
use crate::batch;
use crate::checkpoint;
use crate::intake::Intake;
use crate::learner_state;
use crate::rate_limit::{self, Counters};
use crate::metrics::Metrics;
use crate::replay::Replay;
use crate::replay_file;
use crate::td3::{Td3, Td3Error};
use anyhow::{Context, Result, anyhow};
use burn::tensor::Device;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::model::Actor;
use yana_shared::model_info::{load_actor, weights_dir};
use yana_shared::ipc::{self, Control, PROGRESS_HEARTBEAT_MS, Progress, ReportKind, RunServices, StopReason, WeightsHeader};
use iceoryx2::port::subscriber::Subscriber;
use yana_shared::rng::{Rng, Stream};
use yana_shared::run::{ParentWatch, RunPaths, write_atomic};
use yana_shared::state::SceneTransition;

/// Where the learner works.
#[derive(Clone, Debug)]
pub struct LearnerArgs {
    /// The run directory.
    pub run_dir: PathBuf,
    /// The run id (names the services).
    pub run_id: String,
}

/// Episodes the success and collision rates are averaged over.
const RATE_WINDOW: usize = 50;
/// How long the learner waits for the actors' goodbyes at the end of a run.
const GOODBYE_TIMEOUT: Duration = Duration::from_secs(20);
/// After every goodbye, how long the learner still waits for transitions an actor said it
/// sent and that have not arrived: an actor host's gateway sends again, after 1 s, what the
/// link lost (a run that ended 2 s after its remote host joined counted 8 of 34 as lost).
const RESEND_GRACE: Duration = Duration::from_secs(3);

/// Training produced a non-finite loss or weight. Nothing non-finite was broadcast, and the
/// last checkpoint (written before) is left as it was.
#[derive(Debug, thiserror::Error)]
#[error(
    "training diverged at update {update} (scene step {step}): {what}; no non-finite weights were broadcast and the last good checkpoint {} was kept",
    checkpoint.display()
)]
pub struct Diverged {
    /// The update that failed (counting from 1).
    pub update: u64,
    /// Scene steps in replay when it failed.
    pub step: u64,
    /// What was non-finite.
    pub what: String,
    /// The checkpoint that is kept.
    pub checkpoint: PathBuf,
}

pub use crate::learner_state::LearnerState;

/// The counters of a run's latest checkpoint, or `None` if it has none or it is malformed
/// ([`learner_state::load`] says why).
pub fn saved_state(paths: &RunPaths) -> Option<LearnerState> {
    learner_state::load(&paths.learner_state(), &mut learner_state::fresh_counts()).ok().flatten()
}

/// The learner's ports on the run's services.
struct Ports {
    node: iceoryx2::node::Node<ipc::Ipc>,
    transitions: Subscriber<ipc::Ipc, [SceneTransition], ()>,
    reports: Subscriber<ipc::Ipc, ipc::ActorReport, ()>,
    weights: iceoryx2::port::publisher::Publisher<ipc::Ipc, [u8], WeightsHeader>,
    progress: iceoryx2::port::publisher::Publisher<ipc::Ipc, Progress, ()>,
    control_pub: ipc::ControlPublisher,
    control_sub: Subscriber<ipc::Ipc, Control, ()>,
    wake_actors: ipc::WakeNotifier,
    wake_me: iceoryx2::port::listener::Listener<ipc::Ipc>,
}

impl Ports {
    fn open(run_id: &str) -> Result<Self> {
        ipc::quiet_logs();
        let node = ipc::node("learner")?;
        let svc = RunServices::open(&node, run_id)?;
        Ok(Self {
            transitions: ipc::transition_subscriber(&svc.transitions)?,
            reports: ipc::report_subscriber(&svc.reports)?,
            weights: ipc::weights_publisher(&svc.weights)?,
            progress: ipc::progress_publisher(&svc.progress)?,
            control_pub: ipc::control_publisher(&svc.control)?,
            control_sub: ipc::control_subscriber(&svc.control)?,
            wake_actors: ipc::wake_notifier(&svc.wake_actors)?,
            wake_me: ipc::wake_listener(&svc.wake_learner)?,
            node,
        })
    }

    /// A signal to this process, the launcher gone, or the launcher's stop message.
    fn stop_requested(&self, parent: &ParentWatch) -> Result<bool> {
        let mut stop = self.node.wait(Duration::ZERO).is_err() || parent.parent_gone();
        while let Some(c) = self.control_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            stop |= c.stop != 0;
        }
        Ok(stop)
    }

    /// Sleeps until an actor wakes the learner, at most `d`.
    fn wait(&self, d: Duration) {
        let _ = self.wake_me.timed_wait(|_| {}, d);
    }
}

/// The success and collision rates over the last [`RATE_WINDOW`] episodes.
#[derive(Default)]
struct EpisodeWindow {
    /// (goals, collisions, robots) per episode, oldest first.
    last: VecDeque<(u32, u32, u32)>,
    /// Episodes reported in this learner's life.
    count: u32,
}

impl EpisodeWindow {
    fn push(&mut self, goals: u32, collisions: u32, robots: u32) {
        self.count += 1;
        if self.last.len() == RATE_WINDOW {
            self.last.pop_front();
        }
        self.last.push_back((goals, collisions, robots));
    }

    fn rates(&self) -> (f64, f64) {
        rates(&self.last)
    }
}

/// Everything the learner holds between the steps of its loop.
struct Learner {
    cfg: RunConfig,
    paths: RunPaths,
    td3: Td3,
    state: LearnerState,
    intake: Intake,
    metrics: Metrics,
    /// Replay sampling.
    rng: Rng,
    learner_id: u32,
    heartbeat: u32,
    last_progress: Instant,
    episodes: EpisodeWindow,
    /// Policy lag of the transitions taken since the last metrics row: (sum, count).
    lag: (u64, u64),
    /// When the last metrics row with rates was written, at which steps and updates.
    last_rates: (Instant, u64, u64),
    last_actor_loss: Option<f32>,
}

/// Runs the learner of a run until its budget is spent or it is told to stop.
pub fn run(args: &LearnerArgs) -> Result<()> {
    let parent = ParentWatch::new();
    let paths = RunPaths::new(&args.run_dir);
    let cfg = RunConfig::load(&paths.config())?;
    let ports = Ports::open(&args.run_id)?;
    let mut l = Learner::restore(cfg, paths)?;
    l.publish_weights(&ports, 0)?;
    let interrupted = loop {
        if ports.stop_requested(&parent)? {
            break true;
        }
        let acked_new = l.take_reports(&ports)?;
        if acked_new {
            // A restarted learner's versions count on from its checkpoint, below what the
            // actors may hold: they take the next weights they see after a new ack whatever
            // the version, and these are those.
            l.publish_weights(&ports, 0)?;
        }
        let arrived = l.take_transitions(&ports, true)?;
        l.close_epochs(&ports)?;
        let budget_spent = l.state.inserted >= l.total();
        let data_allows = rate_limit::may_update(&l.cfg.rate, l.counters());
        let updated = data_allows && l.train_step(&ports)?;
        // Group commit: what arrived is on disk before the progress below acknowledges it.
        l.intake.commit_if_due(!updated)?;
        if updated || arrived > 0 || acked_new || l.heartbeat_due() {
            l.send_progress(&ports, false)?;
        }
        // Done once every step of the budget arrived and (with the ratio enforced) every
        // update those steps allow was made.
        if budget_spent && (!l.cfg.rate.enabled || !data_allows) {
            break false;
        }
        if !updated {
            ports.wait(Duration::from_millis(50));
        }
    };
    l.finish(&ports, interrupted)
}

/// The saved actor `train.init_actor` names (a model directory, or a run directory's `best/`),
/// checked to be of the run's variant.
pub fn initial_actor(dir: &std::path::Path, cfg: &RunConfig) -> Result<Actor> {
    let weights = weights_dir(dir);
    let (actor, info) = load_actor(&weights).with_context(|| format!("train.init_actor = {}", dir.display()))?;
    let (saved, run) = (info.net_config(), yana_shared::model::NetConfig::from(&cfg.td3));
    if saved != run {
        let field = if saved.edge_embedder != run.edge_embedder {
            "td3.edge_embedder"
        } else if saved.edge_types != run.edge_types {
            "td3.edge_types"
        } else if saved.edge_prediction != run.edge_prediction {
            "td3.edge_prediction"
        } else {
            "td3.edge_attention"
        };
        return Err(anyhow!("train.init_actor = {}: {} is an actor {}, the run trains one {} ({field})", dir.display(), weights.join("actor.bpk").display(), saved.describe(), run.describe()));
    }
    Ok(actor)
}

impl Learner {
    /// A fresh learner, or the one of the run's latest checkpoint: networks, optimiser
    /// state, counters, per-actor counts, the replay buffer if one was saved, then the
    /// replay journal's tail into replay and counts.
    fn restore(cfg: RunConfig, paths: RunPaths) -> Result<Self> {
        let device = Device::flex();
        let ckpt = paths.checkpoint();
        let mut counts = learner_state::fresh_counts();
        let (td3, mut state) = if ckpt.exists() {
            let td3 = checkpoint::load(&ckpt, &cfg.td3, &device)?;
            // A checkpoint without its counters (a crash between the two writes) counts from zero.
            let state = learner_state::load(&paths.learner_state(), &mut counts)?.unwrap_or_default();
            tracing::info!("resumed from {} at {} scene steps, {} updates", ckpt.display(), state.inserted, td3.updates());
            (td3, state)
        } else {
            let mut td3 = Td3::new(cfg.td3.clone(), cfg.train.seed, &device);
            if let Some(dir) = &cfg.train.init_actor {
                td3.start_actor_from(&initial_actor(dir, &cfg)?);
                tracing::info!("the actor starts from {}; the critics learn alone for {} updates", dir.display(), cfg.td3.critic_warmup);
            }
            (td3, LearnerState::default())
        };
        let metrics = Metrics::open(&paths.metrics(), state.time_s).with_context(|| format!("cannot open {}", paths.metrics().display()))?;
        let replay_file = paths.replay();
        let (replay, replay_saved_at) = if ckpt.exists() && replay_file.exists() {
            // A damaged replay file costs its transitions, not the run: start with an empty buffer
            // (and take from the journal what it still has).
            match replay_file::load(&replay_file, cfg.td3.replay_capacity) {
                Ok(r) => {
                    tracing::info!("restored {} transitions into replay from {}", r.len(), replay_file.display());
                    (r, state.replay_saved_at)
                }
                Err(e) => {
                    tracing::warn!("{e}; starting with an empty replay buffer");
                    (Replay::new(cfg.td3.replay_capacity), 0)
                }
            }
        } else {
            (Replay::new(cfg.td3.replay_capacity), 0)
        };
        let journal = cfg.runner.replay_journal.then(|| paths.journal());
        let commit_every = Duration::from_millis(cfg.runner.journal_commit_ms);
        let (intake, found) = Intake::restore(counts, state.inserted, replay, replay_saved_at, journal.as_deref(), commit_every)?;
        if found.records > 0 || found.torn_bytes > 0 || found.damage.is_some() {
            tracing::info!(
                "replay journal: {} records (steps {}..{}), {} taken into counts; {} torn bytes cut off{}",
                found.records, found.first.unwrap_or(0), found.end, intake.inserted - state.inserted, found.torn_bytes,
                found.damage.as_ref().map(|d| format!("; warning: damaged, read up to the damage: {d}")).unwrap_or_default()
            );
        }
        state.inserted = intake.inserted;
        let rng = Rng::of(cfg.train.seed, Stream::ReplaySampling { from_update: td3.updates() });
        Ok(Self {
            last_rates: (Instant::now(), state.inserted, td3.updates()),
            cfg,
            paths,
            td3,
            state,
            intake,
            metrics,
            rng,
            learner_id: std::process::id(),
            heartbeat: 0,
            last_progress: Instant::now(),
            episodes: EpisodeWindow::default(),
            lag: (0, 0),
            last_actor_loss: None,
        })
    }

    fn total(&self) -> u64 {
        self.cfg.train.total_steps()
    }

    /// The rate limiter's view of the learner.
    fn counters(&self) -> Counters {
        Counters { updates: self.td3.updates(), inserted: self.intake.inserted, replay_len: self.intake.replay.len() as u64, total: self.total() }
    }

    fn diverged(&self, what: String) -> Diverged {
        Diverged { update: self.td3.updates() + 1, step: self.state.inserted, what, checkpoint: self.paths.checkpoint() }
    }

    /// Broadcasts the actor's weights as the next version (`epoch` > 0 for an epoch's
    /// closing weights, which the evaluator takes). Non-finite weights are never sent.
    fn publish_weights(&mut self, ports: &Ports, epoch: u32) -> Result<()> {
        if !self.td3.actor_is_finite() {
            return Err(self.diverged("the actor's weights are not finite".into()).into());
        }
        let bytes = self.td3.actor_weights_flat();
        self.state.weights_version += 1;
        let mut sample = ports.weights.loan_slice_uninit(bytes.len()).map_err(|e| anyhow!("loan weights: {e:?}"))?;
        *sample.user_header_mut() = WeightsHeader {
            version: self.state.weights_version,
            epoch,
            edge_embedder: self.cfg.td3.edge_embedder as u32,
            updates: self.td3.updates(),
        };
        sample.write_from_slice(&bytes).send().map_err(|e| anyhow!("send weights: {e:?}"))?;
        let _ = ports.wake_actors.notify();
        Ok(())
    }

    /// Checkpoints: the networks first, then the counters; each file is replaced atomically,
    /// and a failed write (full disk, unwritable directory) leaves the previous good one in
    /// place. The journal is committed first (`for_checkpoint`): a checkpoint's counters must
    /// never claim a transition the journal does not hold (a crash right after would lose it
    /// for good, since its actor's resend would be taken for a copy).
    fn save(&mut self, with_replay: bool) -> Result<()> {
        if !self.td3.is_finite() {
            return Err(self.diverged("a network's weights are not finite".into()).into());
        }
        let ckpt = self.paths.checkpoint();
        if let Some(dir) = ckpt.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let (counts, replay) = self.intake.for_checkpoint()?;
        if with_replay {
            replay_file::save(replay, &self.paths.replay())?;
            self.state.replay_saved_at = self.state.inserted;
        }
        checkpoint::save(&self.td3, &ckpt)?;
        let s = LearnerState { time_s: self.metrics.elapsed(), ..self.state };
        learner_state::save(&self.paths.learner_state(), &s, counts)?;
        // The journal keeps what neither the replay file nor the ring's overwriting makes
        // useless (the counters just saved hold everything before it).
        let state = &self.state;
        let below = state.replay_saved_at.max(state.inserted.saturating_sub(self.cfg.td3.replay_capacity as u64)).min(state.inserted);
        self.intake.covered_below(below)?;
        Ok(())
    }

    /// Takes the actors' reports: hellos (acknowledged), counts, goodbyes, and finished
    /// episodes (metrics). Returns whether a new actor incarnation was acknowledged.
    fn take_reports(&mut self, ports: &Ports) -> Result<bool> {
        let mut acked_new = false;
        while let Some(r) = ports.reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            let did = arrivals::report(&mut self.intake.counts, &r, Instant::now());
            if let Some(old) = did.replaced {
                tracing::info!(
                    "actor {} incarnation {} replaces incarnation {} (sent {}, received {})",
                    r.actor_id, r.incarnation, old.incarnation, old.sent, old.received
                );
            }
            acked_new |= did.acked;
            if r.kind() == Some(ReportKind::Episode) {
                self.episodes.push(r.goals, r.collisions, r.robots);
                let (st, up) = (self.state.inserted, self.td3.updates());
                let m = &mut self.metrics;
                m.log(st, up, "charts/episodic_return", (r.episode_return / r.robots.max(1) as f32) as f64)?;
                m.log(st, up, "charts/episodic_length", r.episode_steps as f64)?;
                m.log(st, up, "charts/max_goal_distance", r.max_goal_distance as f64)?;
                m.log(st, up, "charts/noise_std", r.noise_std as f64)?;
                if r.shield_steps > 0 {
                    // `shield.in_training`: the share of robot-steps near strangers whose
                    // explored action the shield replaced.
                    m.log(st, up, "charts/shield_changed", f64::from(r.shield_changed) / f64::from(r.shield_steps))?;
                }
            }
        }
        Ok(acked_new)
    }

    /// Takes the transitions that arrived (counting their policy lag if `lag`). Returns how
    /// many were taken.
    fn take_transitions(&mut self, ports: &Ports, lag: bool) -> Result<u64> {
        let (sum, n) = &mut self.lag;
        drain(&ports.transitions, &mut self.intake, &mut self.state, |t, version| {
            if lag {
                *sum += version.saturating_sub(t.meta.policy_version);
                *n += 1;
            }
        })
    }

    /// Closes every epoch whose steps have all arrived and whose updates were made (a
    /// restarted learner that took an epoch's steps from its journal makes them first):
    /// its metrics, its weights for the evaluator, a checkpoint.
    fn close_epochs(&mut self, ports: &Ports) -> Result<()> {
        let cfg = &self.cfg;
        let (per_epoch, epochs, total) = (cfg.train.steps_per_epoch, cfg.train.epochs_total(), self.total());
        let (ratio, enabled, tolerance) = (cfg.rate.updates_per_step, cfg.rate.enabled, cfg.rate.tolerance_steps);
        let replay_every = cfg.runner.replay_checkpoint_every_epochs;
        let updates_for = |steps: u64| if enabled { (ratio * steps as f64) as u64 } else { 0 };
        while self.state.inserted >= (self.state.epoch as u64 + 1) * per_epoch
            && self.state.epoch < epochs
            && self.td3.updates() + tolerance >= updates_for(((self.state.epoch as u64 + 1) * per_epoch).min(total))
        {
            self.state.epoch += 1;
            let (success, collision) = self.episodes.rates();
            let (st, up, epoch) = (self.state.inserted, self.td3.updates(), self.state.epoch);
            self.metrics.log(st, up, "charts/epoch", epoch as f64)?;
            self.metrics.log(st, up, "charts/success_rate", success)?;
            self.metrics.log(st, up, "charts/collision_rate", collision)?;
            self.publish_weights(ports, epoch)?;
            self.save(replay_every > 0 && epoch.is_multiple_of(replay_every))?;
            self.metrics.flush()?;
        }
        Ok(())
    }

    /// One TD3 update on a batch sampled from replay, then the weights and metrics it is due.
    /// Returns whether it updated (always, unless it fails).
    fn train_step(&mut self, ports: &Ports) -> Result<bool> {
        let mut sampled = Vec::with_capacity(self.cfg.td3.batch_scenes);
        self.intake.replay.sample(self.cfg.td3.batch_scenes, &mut self.rng, &mut sampled);
        let b = batch::build(&sampled, yana_shared::model::NetConfig::from(&self.cfg.td3));
        let observed = b.observed.is_some();
        let stats = match self.td3.update(&b) {
            Ok(s) => s,
            Err(e @ Td3Error::NonFinite { .. }) => {
                let err = self.diverged(e.to_string());
                tracing::error!("{err}");
                let _ = self.metrics.log(self.state.inserted, self.td3.updates(), "errors/diverged_at_update", (self.td3.updates() + 1) as f64);
                let _ = self.metrics.flush();
                return Err(err.into());
            }
            Err(e) => return Err(anyhow!("update {} stopped: {e}", self.td3.updates() + 1)),
        };
        if stats.actor_loss.is_some() {
            self.last_actor_loss = stats.actor_loss;
        }
        let up = self.td3.updates();
        if up % self.cfg.runner.weights_every == 0 {
            self.publish_weights(ports, 0)?;
        }
        if up % self.cfg.runner.metrics_every == 0 {
            let st = self.state.inserted;
            let m = &mut self.metrics;
            m.log(st, up, "losses/critic_loss", stats.critic_loss as f64)?;
            if let Some(a) = self.last_actor_loss {
                m.log(st, up, "losses/actor_loss", a as f64)?;
            }
            m.log(st, up, "losses/q_mean", stats.q_mean as f64)?;
            m.log(st, up, "losses/qf1_loss", stats.qf_loss[0] as f64)?;
            m.log(st, up, "losses/qf2_loss", stats.qf_loss[1] as f64)?;
            m.log(st, up, "losses/qf1_values", stats.qf_values[0] as f64)?;
            m.log(st, up, "losses/qf2_values", stats.qf_values[1] as f64)?;
            m.log(st, up, "charts/ego_samples", stats.samples as f64)?;
            // 1 where the actor trained on what the robots observed ([observation]), 0 on the truth.
            m.log(st, up, "charts/actor_on_observations", f64::from(u8::from(observed)))?;
            let (since, st0, up0) = self.last_rates;
            let dt = since.elapsed().as_secs_f64().max(1e-9);
            m.log(st, up, "charts/SPS", (st - st0) as f64 / dt)?;
            m.log(st, up, "charts/updates_per_s", (up - up0) as f64 / dt)?;
            if self.lag.1 > 0 {
                m.log(st, up, "charts/policy_lag", self.lag.0 as f64 / self.lag.1 as f64)?;
            }
            m.log(st, up, "charts/replay_size", self.intake.replay.len() as f64)?;
            self.last_rates = (Instant::now(), st, up);
            self.lag = (0, 0);
        }
        Ok(true)
    }

    fn heartbeat_due(&self) -> bool {
        self.last_progress.elapsed() >= Duration::from_millis(PROGRESS_HEARTBEAT_MS)
    }

    /// The progress message: the learner's counters, the actors' step ceiling, the episode
    /// rates, and per actor what it may drop (the durable floors). While `finishing`, the
    /// ceiling is 0: no new steps once the run stops.
    fn progress(&self, finishing: bool) -> Progress {
        let (success, collision) = self.episodes.rates();
        let p = Progress {
            learner_id: self.learner_id,
            heartbeat: self.heartbeat,
            updates: self.td3.updates(),
            inserted: self.state.inserted,
            step_ceiling: if finishing { 0 } else { rate_limit::step_ceiling(&self.cfg.rate, self.counters()) },
            replay_len: self.intake.replay.len() as u64,
            total_steps: self.total(),
            epoch: self.state.epoch + 1,
            episodes: self.episodes.count,
            success_rate: success as f32,
            collision_rate: collision as f32,
            weights_version: self.state.weights_version,
            ..Progress::default()
        };
        self.intake.acknowledge(progress_message(p, &self.intake.counts, Instant::now()))
    }

    /// Sends the progress message (also the launcher's heartbeat) and wakes the actors.
    fn send_progress(&mut self, ports: &Ports, finishing: bool) -> Result<()> {
        ports.progress.send_copy(self.progress(finishing)).map_err(|e| anyhow!("send progress: {e:?}"))?;
        self.heartbeat = self.heartbeat.wrapping_add(1);
        self.last_progress = Instant::now();
        let _ = ports.wake_actors.notify();
        Ok(())
    }

    /// The end of the run: stops the actors, collects their goodbyes and last transitions,
    /// closes a last partial epoch, checkpoints and writes `counts.csv`.
    fn finish(mut self, ports: &Ports, interrupted: bool) -> Result<()> {
        if self.state.epoch < self.cfg.train.epochs_total() && !interrupted && self.state.inserted >= self.total() {
            // A budget that is not a whole number of epochs (a run shorter than one epoch,
            // say): close the last, partial one. Before the stop below, so that the evaluator
            // has these weights when it hears the run is over, and evaluates them first.
            self.state.epoch += 1;
            let epoch = self.state.epoch;
            self.publish_weights(ports, epoch)?;
        }
        ports
            .control_pub
            .send_copy(Control::stop(if interrupted { StopReason::Interrupted } else { StopReason::Finished }))
            .map_err(|e| anyhow!("send stop: {e:?}"))?;
        let _ = ports.wake_actors.notify();
        let deadline = Instant::now() + GOODBYE_TIMEOUT;
        let mut goodbyes_at = None;
        loop {
            while let Some(r) = ports.reports.receive().map_err(|e| anyhow!("{e:?}"))? {
                // Counts and goodbyes only: a hello this late is not acknowledged any more.
                if self.intake.counts.get(r.actor_id as usize).is_some_and(|c| c.incarnation == r.incarnation) && r.kind() != Some(ReportKind::Hello) {
                    arrivals::report(&mut self.intake.counts, &r, Instant::now());
                }
            }
            self.take_transitions(ports, false)?;
            self.intake.commit()?;
            // An actor flushes its transitions before its goodbye, so once every goodbye was
            // seen (reports are read before transitions) the drain above got the last of them;
            // what is still missing was lost (in flight to a learner that died, say), unless it
            // comes from another host, whose gateway sends again what its link lost: that is
            // waited for a moment more (RESEND_GRACE).
            let acked = || self.intake.counts.iter().filter(|c| c.acked);
            let goodbyes = acked().all(|c| c.goodbye);
            let complete = acked().all(|c| c.received + c.rejected >= c.sent);
            goodbyes_at = if goodbyes { goodbyes_at.or_else(|| Some(Instant::now())) } else { None };
            let all_done = goodbyes_at.is_some_and(|t| complete || t.elapsed() >= RESEND_GRACE);
            let past_deadline = Instant::now() > deadline;
            if all_done || past_deadline || self.heartbeat_due() {
                // Still the launcher's heartbeat while the actors say goodbye, and at the end
                // the final counts each actor waits for before it exits.
                let _ = self.send_progress(ports, true);
            }
            if all_done || past_deadline {
                break;
            }
            ports.wait(Duration::from_millis(50));
        }
        self.save(self.cfg.runner.replay_checkpoint_every_epochs > 0)?;
        let counts = &self.intake.counts;
        write_counts(&self.paths, counts)?;
        let (st, up) = (self.state.inserted, self.td3.updates());
        let received: u64 = counts.iter().map(|c| c.received + c.past_received).sum();
        let sent: u64 = counts.iter().map(|c| c.sent + c.past_sent).sum();
        let rejected = counts.iter().map(|c| c.rejected).sum::<u64>() + self.intake.rejected_unknown;
        self.metrics.log(st, up, "counts/sent", sent as f64)?;
        self.metrics.log(st, up, "counts/received", received as f64)?;
        self.metrics.log(st, up, "counts/rejected", rejected as f64)?;
        self.metrics.flush()?;
        tracing::info!(
            "{} after {st} scene steps and {up} updates; transitions sent {sent}, received {received}",
            if interrupted { "interrupted" } else { "done" }
        );
        Ok(())
    }
}

/// Takes every transition waiting on `sub` into `intake` (counted once, validated, into
/// replay and the journal), calls `taken(t, weights_version)` for each one taken, and brings
/// `state.inserted` up to date. Returns how many were taken.
fn drain(
    sub: &Subscriber<ipc::Ipc, [SceneTransition], ()>,
    intake: &mut Intake,
    state: &mut LearnerState,
    mut taken: impl FnMut(&SceneTransition, u64),
) -> Result<u64> {
    let mut n = 0;
    while let Some(sample) = sub.receive().map_err(|e| anyhow!("{e:?}"))? {
        let now = Instant::now();
        for t in sample.payload() {
            if intake.take(t, now) {
                taken(t, state.weights_version);
                n += 1;
            }
        }
    }
    state.inserted = intake.inserted;
    Ok(n)
}

fn rates(window: &VecDeque<(u32, u32, u32)>) -> (f64, f64) {
    let robots: u32 = window.iter().map(|w| w.2).sum();
    if robots == 0 {
        return (0.0, 0.0);
    }
    let goals: u32 = window.iter().map(|w| w.0).sum();
    let collisions: u32 = window.iter().map(|w| w.1).sum();
    (goals as f64 / robots as f64, collisions as f64 / robots as f64)
}

fn write_counts(paths: &RunPaths, counts: &[ActorCounts]) -> Result<()> {
    let rows = counts.iter().enumerate().filter(|(_, c)| c.acked || c.past_sent + c.sent + c.received + c.past_received > 0).map(|(i, c)| {
        let sent = c.sent + c.past_sent;
        let received = c.received + c.past_received;
        [i as u64, u64::from(c.incarnation), sent, received, c.rejected, sent.saturating_sub(received), c.newest_policy, c.duplicates].map(|v| v.to_string()).to_vec()
    });
    let text = yana_shared::csv_file::to_string(&["actor", "incarnation", "sent", "received", "rejected", "lost", "newest_policy_version", "duplicates"], rows);
    write_atomic(&paths.counts(), text.as_bytes()).with_context(|| format!("cannot write {}", paths.counts().display()))
}
