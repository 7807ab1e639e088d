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
use yana_shared::ipc::{self, Control, PROGRESS_HEARTBEAT_MS, Progress, ReportKind, RunServices, WeightsHeader};
use iceoryx2::port::subscriber::Subscriber;
use yana_shared::rng::Rng;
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

/// The learner's exit status when training diverged: the launcher ends the run rather than
/// restarting a learner that would diverge again.
pub const EXIT_DIVERGED: i32 = 3;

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

fn state_path(paths: &RunPaths) -> PathBuf {
    learner_state::path(paths)
}

/// The counters of a run's latest checkpoint, or `None` if it has none or it is malformed
/// ([`learner_state::load`] says why).
pub fn saved_state(paths: &RunPaths) -> Option<LearnerState> {
    learner_state::load(&state_path(paths), &mut learner_state::fresh_counts()).ok().flatten()
}

/// Where the replay buffer is checkpointed.
pub fn replay_path(paths: &RunPaths) -> PathBuf {
    paths.checkpoint().with_file_name("replay.bin")
}

/// Where the replay journal's segments are.
pub fn journal_dir(paths: &RunPaths) -> PathBuf {
    paths.checkpoint().with_file_name("journal")
}

/// Runs the learner of a run until its budget is spent or it is told to stop.
pub fn run(args: &LearnerArgs) -> Result<()> {
    let parent = ParentWatch::new();
    let paths = RunPaths::new(&args.run_dir);
    let cfg = RunConfig::load(&paths.config())?;
    ipc::quiet_logs();
    let node = ipc::node("learner")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let transitions = ipc::transition_subscriber(&svc.transitions)?;
    let reports = ipc::report_subscriber(&svc.reports)?;
    let weights_pub = ipc::weights_publisher(&svc.weights)?;
    let progress_pub = ipc::progress_publisher(&svc.progress)?;
    let control_pub = ipc::control_publisher(&svc.control)?;
    let control_sub = ipc::control_subscriber(&svc.control)?;
    let wake_actors = ipc::wake_notifier(&svc.wake_actors)?;
    let wake_me = ipc::wake_listener(&svc.wake_learner)?;

    let device = Device::flex();
    let ckpt = paths.checkpoint();
    let mut counts = learner_state::fresh_counts();
    let (mut td3, mut state) = if ckpt.exists() {
        let td3 = checkpoint::load(&ckpt, &cfg.td3, &device)?;
        // A checkpoint without its counters (a crash between the two writes) counts from zero.
        let state = learner_state::load(&state_path(&paths), &mut counts)?.unwrap_or_default();
        eprintln!("learner: resumed from {} at {} scene steps, {} updates", ckpt.display(), state.inserted, td3.updates());
        (td3, state)
    } else {
        (Td3::new(cfg.td3.clone(), cfg.train.seed, &device), LearnerState::default())
    };
    let mut metrics = Metrics::open(&paths.metrics(), state.time_s)
        .with_context(|| format!("cannot open {}", paths.metrics().display()))?;
    let replay_file = replay_path(&paths);
    let (replay, replay_saved_at) = if ckpt.exists() && replay_file.exists() {
        // A damaged replay file costs its transitions, not the run: start with an empty buffer
        // (and take from the journal what it still has).
        match replay_file::load(&replay_file, cfg.td3.replay_capacity) {
            Ok(r) => {
                eprintln!("learner: restored {} transitions into replay from {}", r.len(), replay_file.display());
                (r, state.replay_saved_at)
            }
            Err(e) => {
                eprintln!("learner: warning: {e}; starting with an empty replay buffer");
                (Replay::new(cfg.td3.replay_capacity), 0)
            }
        }
    } else {
        (Replay::new(cfg.td3.replay_capacity), 0)
    };
    let journal = cfg.runner.replay_journal.then(|| journal_dir(&paths));
    let commit_every = Duration::from_millis(cfg.runner.journal_commit_ms);
    let (mut intake, found) = Intake::restore(counts, state.inserted, replay, replay_saved_at, journal.as_deref(), commit_every)?;
    if found.records > 0 || found.torn_bytes > 0 || found.damage.is_some() {
        eprintln!(
            "learner: replay journal: {} records (steps {}..{}), {} taken into counts; {} torn bytes cut off{}",
            found.records, found.first.unwrap_or(0), found.end, intake.inserted - state.inserted, found.torn_bytes,
            found.damage.as_ref().map(|d| format!("; warning: damaged, read up to the damage: {d}")).unwrap_or_default()
        );
    }
    state.inserted = intake.inserted;
    let mut rng = Rng::stream(cfg.train.seed, 0x1ea2_0000 + td3.updates());
    let learner_id = std::process::id();
    let mut heartbeat = 0u32;
    let mut last_progress = Instant::now();
    let mut window: VecDeque<(u32, u32, u32)> = VecDeque::with_capacity(RATE_WINDOW);
    let mut episodes = 0u32;
    let total = cfg.train.total_steps();
    let ratio = cfg.rate.updates_per_step;
    let limiter = |td3: &Td3, intake: &Intake| Counters { updates: td3.updates(), inserted: intake.inserted, replay_len: intake.replay.len() as u64, total };
    let (mut lag_sum, mut lag_n) = (0u64, 0u64);
    let mut last_rates = (Instant::now(), state.inserted, td3.updates());
    let mut last_actor_loss = None;

    let diverged = |td3: &Td3, state: &LearnerState, what: String| Diverged { update: td3.updates() + 1, step: state.inserted, what, checkpoint: ckpt.clone() };
    let publish_weights = |td3: &Td3, state: &mut LearnerState, epoch: u32| -> Result<()> {
        if !td3.actor_is_finite() {
            return Err(diverged(td3, state, "the actor's weights are not finite".into()).into());
        }
        let bytes = td3.actor_weights_flat();
        state.weights_version += 1;
        let mut sample = weights_pub.loan_slice_uninit(bytes.len()).map_err(|e| anyhow!("loan weights: {e:?}"))?;
        *sample.user_header_mut() = WeightsHeader {
            version: state.weights_version,
            epoch,
            edge_embedder: cfg.td3.edge_embedder as u32,
            updates: td3.updates(),
        };
        sample.write_from_slice(&bytes).send().map_err(|e| anyhow!("send weights: {e:?}"))?;
        let _ = wake_actors.notify();
        Ok(())
    };
    // The networks first, then the counters: each file is replaced atomically, and a failed
    // write (full disk, unwritable directory) leaves the previous good one in place.
    // The journal is committed first (`for_checkpoint`): a checkpoint's counters must never
    // claim a transition the journal does not hold (a crash right after would lose it for
    // good, since its actor's resend would be taken for a copy).
    let save = |td3: &Td3, state: &mut LearnerState, intake: &mut Intake, with_replay: bool, elapsed: f64| -> Result<()> {
        if !td3.is_finite() {
            return Err(diverged(td3, state, "a network's weights are not finite".into()).into());
        }
        if let Some(dir) = ckpt.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let (counts, replay) = intake.for_checkpoint()?;
        if with_replay {
            replay_file::save(replay, &replay_file)?;
            state.replay_saved_at = state.inserted;
        }
        checkpoint::save(td3, &ckpt)?;
        let s = LearnerState { time_s: elapsed, ..*state };
        learner_state::save(&state_path(&paths), &s, counts)?;
        // The journal keeps what neither the replay file nor the ring's overwriting makes
        // useless (the counters just saved hold everything before it).
        let below = state.replay_saved_at.max(state.inserted.saturating_sub(cfg.td3.replay_capacity as u64)).min(state.inserted);
        intake.covered_below(below)?;
        Ok(())
    };
    let replay_every = cfg.runner.replay_checkpoint_every_epochs;

    publish_weights(&td3, &mut state, 0)?;
    let mut interrupted = false;
    loop {
        // Stop requests: a signal to this process, or the launcher's control message.
        if node.wait(Duration::ZERO).is_err() || parent.parent_gone() {
            interrupted = true;
        }
        while let Some(c) = control_sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            interrupted |= c.stop != 0;
        }
        if interrupted {
            break;
        }

        let mut acked_new = false;
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            let did = arrivals::report(&mut intake.counts, &r, Instant::now());
            if let Some(old) = did.replaced {
                eprintln!(
                    "learner: actor {} incarnation {} replaces incarnation {} (sent {}, received {})",
                    r.actor_id, r.incarnation, old.incarnation, old.sent, old.received
                );
            }
            acked_new |= did.acked;
            if r.kind() == Some(ReportKind::Episode) {
                episodes += 1;
                if window.len() == RATE_WINDOW {
                    window.pop_front();
                }
                window.push_back((r.goals, r.collisions, r.robots));
                let (st, up) = (state.inserted, td3.updates());
                metrics.log(st, up, "charts/episodic_return", (r.episode_return / r.robots.max(1) as f32) as f64)?;
                metrics.log(st, up, "charts/episode_steps", r.episode_steps as f64)?;
                metrics.log(st, up, "charts/max_goal_distance", r.max_goal_distance as f64)?;
                metrics.log(st, up, "charts/noise_std", r.noise_std as f64)?;
            }
        }

        if acked_new {
            // A restarted learner's versions count on from its checkpoint, below what the
            // actors may hold: they take the next weights they see after a new ack whatever
            // the version, and these are those.
            publish_weights(&td3, &mut state, 0)?;
        }

        let arrived = drain(&transitions, &mut intake, &mut state, |t, version| {
            lag_sum += version.saturating_sub(t.meta.policy_version);
            lag_n += 1;
        })?;

        // Close every epoch whose steps have all arrived and whose updates were made (a
        // restarted learner that took an epoch's steps from its journal makes them first).
        let updates_for = |steps: u64| if cfg.rate.enabled { (ratio * steps as f64) as u64 } else { 0 };
        while state.inserted >= (state.epoch as u64 + 1) * cfg.train.steps_per_epoch
            && state.epoch < cfg.train.epochs_total()
            && td3.updates() + cfg.rate.tolerance_steps >= updates_for(((state.epoch as u64 + 1) * cfg.train.steps_per_epoch).min(total))
        {
            state.epoch += 1;
            let (success, collision) = rates(&window);
            let (st, up) = (state.inserted, td3.updates());
            metrics.log(st, up, "charts/epoch", state.epoch as f64)?;
            metrics.log(st, up, "charts/success_rate", success)?;
            metrics.log(st, up, "charts/collision_rate", collision)?;
            let epoch = state.epoch;
            publish_weights(&td3, &mut state, epoch)?;
            let with_replay = replay_every > 0 && epoch.is_multiple_of(replay_every);
            save(&td3, &mut state, &mut intake, with_replay, metrics.elapsed())?;
            metrics.flush()?;
        }

        let budget_spent = state.inserted >= total;
        let data_allows = rate_limit::may_update(&cfg.rate, limiter(&td3, &intake));
        let mut updated = false;
        if data_allows {
            let mut sampled = Vec::with_capacity(cfg.td3.batch_scenes);
            intake.replay.sample(cfg.td3.batch_scenes, &mut rng, &mut sampled);
            let b = batch::build(&sampled);
            let stats = match td3.update(&b) {
                Ok(s) => s,
                Err(e @ Td3Error::NonFinite { .. }) => {
                    let err = diverged(&td3, &state, e.to_string());
                    eprintln!("learner: {err}");
                    let _ = metrics.log(state.inserted, td3.updates(), "errors/diverged_at_update", (td3.updates() + 1) as f64);
                    let _ = metrics.flush();
                    return Err(err.into());
                }
                Err(e) => return Err(anyhow!("update {} stopped: {e}", td3.updates() + 1)),
            };
            updated = true;
            if stats.actor_loss.is_some() {
                last_actor_loss = stats.actor_loss;
            }
            let up = td3.updates();
            if up % cfg.runner.weights_every == 0 {
                publish_weights(&td3, &mut state, 0)?;
            }
            if up % cfg.runner.metrics_every == 0 {
                let st = state.inserted;
                metrics.log(st, up, "losses/critic_loss", stats.critic_loss as f64)?;
                if let Some(a) = last_actor_loss {
                    metrics.log(st, up, "losses/actor_loss", a as f64)?;
                }
                metrics.log(st, up, "losses/q_mean", stats.q_mean as f64)?;
                metrics.log(st, up, "charts/ego_samples", stats.samples as f64)?;
                let dt = last_rates.0.elapsed().as_secs_f64().max(1e-9);
                metrics.log(st, up, "charts/SPS", (st - last_rates.1) as f64 / dt)?;
                metrics.log(st, up, "charts/updates_per_s", (up - last_rates.2) as f64 / dt)?;
                if lag_n > 0 {
                    metrics.log(st, up, "charts/policy_lag", lag_sum as f64 / lag_n as f64)?;
                }
                metrics.log(st, up, "charts/replay_size", intake.replay.len() as f64)?;
                last_rates = (Instant::now(), st, up);
                (lag_sum, lag_n) = (0, 0);
            }
        }
        // Group commit: what arrived is on disk before the progress below acknowledges it.
        intake.commit_if_due(!updated)?;
        let (success, collision) = rates(&window);
        let beat = last_progress.elapsed() >= Duration::from_millis(PROGRESS_HEARTBEAT_MS);
        let p = Progress {
            learner_id,
            heartbeat,
            updates: td3.updates(),
            inserted: state.inserted,
            step_ceiling: rate_limit::step_ceiling(&cfg.rate, limiter(&td3, &intake)),
            replay_len: intake.replay.len() as u64,
            total_steps: total,
            epoch: state.epoch + 1,
            episodes,
            success_rate: success as f32,
            collision_rate: collision as f32,
            weights_version: state.weights_version,
            ..Progress::default()
        };
        let p = intake.acknowledge(progress_message(p, &intake.counts, Instant::now()));
        if updated || arrived > 0 || acked_new || beat {
            progress_pub.send_copy(p).map_err(|e| anyhow!("send progress: {e:?}"))?;
            heartbeat = heartbeat.wrapping_add(1);
            last_progress = Instant::now();
            let _ = wake_actors.notify();
        }
        // Done once every step of the budget arrived and (with the ratio enforced) every
        // update those steps allow was made.
        if budget_spent && (!cfg.rate.enabled || !data_allows) {
            break;
        }
        if !updated {
            let _ = wake_me.timed_wait(|_| {}, Duration::from_millis(50));
        }
    }

    // End of the run: stop the actors, collect their goodbyes and last transitions, save.
    control_pub
        .send_copy(Control { stop: 1, reason: if interrupted { 2 } else { 1 } })
        .map_err(|e| anyhow!("send stop: {e:?}"))?;
    let _ = wake_actors.notify();
    let deadline = Instant::now() + GOODBYE_TIMEOUT;
    loop {
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            // Counts and goodbyes only: a hello this late is not acknowledged any more.
            if intake.counts.get(r.actor_id as usize).is_some_and(|c| c.incarnation == r.incarnation) && r.kind() != Some(ReportKind::Hello) {
                arrivals::report(&mut intake.counts, &r, Instant::now());
            }
        }
        drain(&transitions, &mut intake, &mut state, |_, _| {})?;
        intake.commit()?;
        // An actor flushes its transitions before its goodbye, so once every goodbye was seen
        // (reports are read before transitions) the drain above got the last of them; what
        // is still missing was lost (in flight to a learner that died, say).
        let all_done = intake.counts.iter().filter(|c| c.acked).all(|c| c.goodbye);
        let past_deadline = Instant::now() > deadline;
        if all_done || past_deadline || last_progress.elapsed() >= Duration::from_millis(PROGRESS_HEARTBEAT_MS) {
            // Still the launcher's heartbeat while the actors say goodbye, and at the end the
            // final counts each actor waits for before it exits.
            let p = Progress { learner_id, heartbeat, updates: td3.updates(), inserted: state.inserted, total_steps: total, epoch: state.epoch + 1, weights_version: state.weights_version, episodes, ..Progress::default() };
            let _ = progress_pub.send_copy(intake.acknowledge(progress_message(p, &intake.counts, Instant::now())));
            heartbeat = heartbeat.wrapping_add(1);
            last_progress = Instant::now();
        }
        if all_done || past_deadline {
            let _ = wake_actors.notify();
            break;
        }
        let _ = wake_me.timed_wait(|_| {}, Duration::from_millis(50));
    }
    if state.epoch < cfg.train.epochs_total() && !interrupted && state.inserted >= total {
        // A budget that is not a whole number of epochs: close the last, partial one.
        state.epoch += 1;
        let epoch = state.epoch;
        publish_weights(&td3, &mut state, epoch)?;
    }
    save(&td3, &mut state, &mut intake, replay_every > 0, metrics.elapsed())?;
    let counts = &intake.counts;
    write_counts(&paths, counts)?;
    let (st, up) = (state.inserted, td3.updates());
    let received: u64 = counts.iter().map(|c| c.received + c.past_received).sum();
    let sent: u64 = counts.iter().map(|c| c.sent + c.past_sent).sum();
    metrics.log(st, up, "counts/sent", sent as f64)?;
    metrics.log(st, up, "counts/received", received as f64)?;
    metrics.log(st, up, "counts/rejected", (counts.iter().map(|c| c.rejected).sum::<u64>() + intake.rejected_unknown) as f64)?;
    metrics.flush()?;
    eprintln!(
        "learner: {} after {st} scene steps and {up} updates; transitions sent {sent}, received {received}",
        if interrupted { "interrupted" } else { "done" }
    );
    Ok(())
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
    let mut text = String::from("actor,incarnation,sent,received,rejected,lost,newest_policy_version,duplicates\n");
    for (i, c) in counts.iter().enumerate().filter(|(_, c)| c.acked || c.past_sent + c.sent + c.received + c.past_received > 0) {
        let sent = c.sent + c.past_sent;
        let received = c.received + c.past_received;
        text += &format!("{i},{},{sent},{received},{},{},{},{}\n", c.incarnation, c.rejected, sent.saturating_sub(received), c.newest_policy, c.duplicates);
    }
    write_atomic(&paths.counts(), text.as_bytes()).with_context(|| format!("cannot write {}", paths.counts().display()))
}
