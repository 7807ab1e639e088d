//! The actor process: simulates its scene with the latest policy and publishes every
//! whole-scene transition. All side effects (shared memory, signals, time) live here; the
//! scene and the policy are pure.
//!
//! Life of an actor: open the run's services; say hello until the learner acknowledges this
//! incarnation (so that no transition is published before the learner listens to it); wait for
//! the first weights; then act, step, publish, throttled by the learner's progress, adopting
//! newer weights as they arrive, until told to stop; flush and say goodbye with the final count.
//!
//! Faults: the actor keeps every transition it sent until the learner acknowledges it
//! (`Progress.next_seq`: the learner has it in its journal on disk). When a restarted learner
//! takes over (its progress carries another `learner_id`) the actor says hello again, adopts
//! that learner's weights whatever their version, and sends again what the new learner lacks
//! of what it kept: a learner crash loses no transition. It stops when the launcher that
//! started it dies.

use crate::observer::SceneObserver;
use crate::policy::{Exploration, Policy};
use crate::shield::Shield;
use crate::sim::{Ending, Scene};
use anyhow::{Context, Result, bail};
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::ipc::{self, ActorReport, Progress, ReportKind, RunServices, Unacked};
use yana_shared::model::NetConfig;
use yana_shared::rng::{Rng, Stream};
use yana_shared::run::{ParentWatch, RunPaths};
use yana_shared::state::SceneTransition;

/// Who this actor is within its run.
#[derive(Clone, Debug)]
pub struct ActorArgs {
    /// The run directory (holds `config.toml`).
    pub run_dir: std::path::PathBuf,
    /// The run id (names the services).
    pub run_id: String,
    /// Index of this actor, 0-based.
    pub actor_id: u32,
    /// Restart count of this index: a fresh seed stream per incarnation.
    pub incarnation: u32,
}

/// How long to wait for the learner's hello acknowledgement before giving up.
const HELLO_TIMEOUT: Duration = Duration::from_secs(120);
/// Longest a blocking wait lasts before the loop looks at control and signals again.
const WAIT_SLICE: Duration = Duration::from_millis(50);
/// Longest an actor waits, after its goodbye, for the learner to have received everything.
const GOODBYE_WAIT: Duration = Duration::from_secs(5);
/// A heartbeat report goes out when nothing was reported for this long.
const HEARTBEAT: Duration = Duration::from_secs(1);

/// The seed of an actor incarnation's scene and exploration streams.
pub fn actor_seed(run_seed: u64, actor_id: u32, incarnation: u32) -> u64 {
    Rng::of(run_seed, Stream::Actor { actor_id, incarnation }).next_u64()
}

/// Runs the actor until the run stops. Returns an error if the run's services cannot be
/// opened, the learner never answers, or a send fails.
pub fn run(args: &ActorArgs) -> Result<()> {
    run_observed(args, None)
}

/// [`run`], with every episode and step of this actor's scene shown to `observer` (a live
/// viewer) when there is one. The observer runs on the acting thread: it must be cheap.
pub fn run_observed(args: &ActorArgs, mut observer: Option<&mut dyn SceneObserver>) -> Result<()> {
    let paths = RunPaths::new(&args.run_dir);
    let cfg = RunConfig::load(&paths.config())?;
    ipc::quiet_logs();
    let node = ipc::node(&format!("actor-{}", args.actor_id))?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let transitions = ipc::transition_publisher(&svc.transitions)?;
    let reports = ipc::report_publisher(&svc.reports)?;
    let weights = ipc::weights_subscriber(&svc.weights)?;
    let progress_sub = ipc::progress_subscriber(&svc.progress)?;
    let control = ipc::control_subscriber(&svc.control)?;
    let wake_learner = ipc::wake_notifier(&svc.wake_learner)?;
    let wake_me = ipc::wake_listener(&svc.wake_actors)?;

    let seed = actor_seed(cfg.train.seed, args.actor_id, args.incarnation);
    let mut scene = Scene::new(&cfg, seed)?;
    let mut exploration = Exploration::new(&cfg.exploration, Rng::of(seed, Stream::Exploration));
    // `shield.in_training`: the robots explore behind the stranger shield.
    let mut shield = cfg.shield.in_training.then(|| Shield::of(&cfg));
    let mut policy = Policy::new(NetConfig::from(&cfg.td3));
    let mut report = ActorReport {
        actor_id: args.actor_id,
        incarnation: args.incarnation,
        robots: cfg.sim.robots as u32,
        ..ActorReport::default()
    };
    let send_report = |r: &ActorReport, kind: ReportKind| -> Result<()> {
        reports.send_copy(ActorReport { kind: kind as u32, ..*r }).map_err(|e| anyhow::anyhow!("send report: {e:?}"))?;
        let _ = wake_learner.notify();
        Ok(())
    };
    let parent = ParentWatch::new();
    let stop_requested = || -> Result<bool> {
        let mut stop = false;
        while let Some(c) = control.receive().map_err(|e| anyhow::anyhow!("{e:?}"))? {
            stop |= c.stop != 0;
        }
        Ok(stop || node.wait(Duration::ZERO).is_err() || parent.parent_gone())
    };
    let mut progress = Progress::default();
    let latest_progress = |p: &mut Progress| -> Result<()> {
        while let Some(s) = progress_sub.receive().map_err(|e| anyhow::anyhow!("{e:?}"))? {
            *p = *s;
        }
        Ok(())
    };

    // Hello until acknowledged: proves the learner's subscribers are connected to us. Returns
    // the acknowledging learner, or None when told to stop first.
    let id = args.actor_id as usize;
    let hello = report;
    let handshake = |progress: &mut Progress, sent: u64, resend_from: u64| -> Result<Option<u32>> {
        let started = Instant::now();
        loop {
            if stop_requested()? {
                return Ok(None);
            }
            send_report(&ActorReport { sent, resend_from, ..hello }, ReportKind::Hello)?;
            let _ = wake_me.timed_wait(|_| {}, Duration::from_millis(100));
            latest_progress(progress)?;
            if progress.acked[id] == 1 && progress.incarnation[id] == args.incarnation {
                return Ok(Some(progress.learner_id));
            }
            if started.elapsed() > HELLO_TIMEOUT {
                bail!("actor {}: the learner of run {} did not answer within {HELLO_TIMEOUT:?}", args.actor_id, args.run_id);
            }
        }
    };
    let Some(mut learner) = handshake(&mut progress, 0, 0)? else { return Ok(()) };
    // A restarted actor (a crash, or a resumed run) goes on with its index's schedules where
    // the learner last saw them, not from their start: the exploration noise, the goal
    // curriculum and the walkers' density ramp. A fresh index has none: nothing changes.
    let resumed = progress.schedule[id];
    if resumed.is_started() {
        exploration.resume_at(resumed.noise_std);
        scene.resume_schedule(resumed.episodes, resumed.max_goal_distance)?;
        tracing::info!(
            "actor {}: going on from episode {}, goal distance {:.2} m, noise std {:.3}",
            args.actor_id, resumed.episodes, resumed.max_goal_distance, resumed.noise_std
        );
    }
    if let Some(o) = observer.as_deref_mut() {
        o.episode_started(&scene);
    }

    let mut pending: Vec<SceneTransition> = Vec::with_capacity(cfg.runner.flush_steps);
    let mut sent = 0u64;
    // What the current learner acknowledged: every transition below its next_seq is in its
    // journal (or lost for good, a gap a network link left). In flight = sent - accounted.
    let accounted = |p: &Progress| if p.incarnation[id] == args.incarnation { p.next_seq[id] } else { 0 };
    // Sent and not yet acknowledged, oldest first: sent again to a learner that takes over.
    let mut unacked = Unacked::new(id, args.incarnation);
    // Weights above this version are adopted; reset when another learner takes over.
    let mut adopt_above = 0u64;
    let mut last_report = Instant::now();
    let publish = |batch: &[SceneTransition]| -> Result<()> {
        for chunk in batch.chunks(ipc::MAX_TRANSITION_BATCH) {
            let sample = transitions.loan_slice_uninit(chunk.len()).map_err(|e| anyhow::anyhow!("loan: {e:?}"))?;
            sample.write_from_slice(chunk).send().map_err(|e| anyhow::anyhow!("send transitions: {e:?}"))?;
        }
        let _ = wake_learner.notify();
        Ok(())
    };
    let flush = |pending: &mut Vec<SceneTransition>, sent: &mut u64, unacked: &mut Unacked| -> Result<()> {
        if pending.is_empty() {
            return Ok(());
        }
        publish(pending)?;
        *sent += pending.len() as u64;
        unacked.sent(pending.drain(..));
        Ok(())
    };

    loop {
        if stop_requested()? {
            break;
        }
        latest_progress(&mut progress)?;
        if progress.learner_id != learner && progress.learner_id != 0 {
            // A restarted learner: it has what its journal held; send again what it lacks.
            flush(&mut pending, &mut sent, &mut unacked)?;
            let resend_from = unacked.oldest_seq().unwrap_or(sent);
            tracing::info!("learner {} took over from {learner}; saying hello again", progress.learner_id);
            let Some(l) = handshake(&mut progress, sent, resend_from)? else { break };
            learner = l;
            adopt_above = 0;
            unacked.acknowledge(&progress);
            if let Some(from) = unacked.oldest_seq() {
                tracing::warn!("sending {} unacknowledged transitions again (from seq {from})", unacked.len());
                publish(unacked.as_slice())?;
            }
        } else if progress.learner_id == learner {
            unacked.acknowledge(&progress);
        }
        // Adopt the newest weights, if any arrived: straight from the shared-memory sample
        // (flat f32 weights copied into the tensors), no copy of the message in between.
        let mut newest = None;
        while let Some(s) = weights.receive().map_err(|e| anyhow::anyhow!("{e:?}"))? {
            let v = s.user_header().version;
            if v > adopt_above && newest.as_ref().is_none_or(|(n, _)| v >= *n) {
                newest = Some((v, s));
            }
        }
        if let Some((version, sample)) = newest {
            policy.load(version, sample.payload()).with_context(|| format!("actor {}", args.actor_id))?;
            adopt_above = version;
        }
        // Throttle: this actor's share of the steps the learner's rate limiter allows
        // (`Progress.step_ceiling`) that are neither in replay nor on their way there. Every
        // live actor of the run, on this host and others, takes an equal share.
        let n_actors = if progress.actors > 0 { progress.actors as f64 } else { cfg.runner.actors.max(1) as f64 };
        let share = (progress.step_ceiling.saturating_sub(progress.inserted) as f64 / n_actors).ceil() as u64;
        let in_flight = sent.saturating_sub(accounted(&progress));
        if policy.version() == 0 || in_flight + pending.len() as u64 >= share {
            flush(&mut pending, &mut sent, &mut unacked)?;
            if last_report.elapsed() > HEARTBEAT {
                send_report(&ActorReport { sent, ..report }, ReportKind::Heartbeat)?;
                last_report = Instant::now();
            }
            let _ = wake_me.timed_wait(|_| {}, WAIT_SLICE);
            continue;
        }

        let greedy = policy.act_in(&scene);
        let mut actions: Vec<[f32; 2]> = greedy.into_iter().map(|a| exploration.perturb(a)).collect();
        if let Some(s) = shield.as_mut() {
            actions = s.filter(&scene, actions);
        }
        exploration.step();
        let out = scene.step(&actions);
        if let Some(o) = observer.as_deref_mut() {
            o.stepped(&scene, &out);
        }
        let mut t = out.transition;
        t.meta.actor_id = args.actor_id;
        t.meta.incarnation = args.incarnation;
        t.meta.policy_version = policy.version();
        t.meta.seq = sent + pending.len() as u64;
        pending.push(t);
        if pending.len() >= cfg.runner.flush_steps {
            flush(&mut pending, &mut sent, &mut unacked)?;
        }
        if out.episode_over {
            flush(&mut pending, &mut sent, &mut unacked)?;
            let stats = scene.stats();
            report.sent = sent;
            report.episode_steps = scene.episode_step();
            report.goals = stats.iter().filter(|s| s.ending == Some(Ending::Goal)).count() as u32;
            report.collisions = stats.iter().filter(|s| s.ending == Some(Ending::Collision)).count() as u32;
            report.timeouts = stats.iter().filter(|s| s.ending == Some(Ending::Timeout)).count() as u32;
            report.episode_return = stats.iter().map(|s| s.episode_return).sum();
            report.max_goal_distance = scene.curriculum().max_distance();
            report.noise_std = exploration.noise_std();
            report.episodes = scene.episodes();
            report.policy_version = policy.version();
            if let Some(s) = shield.as_mut() {
                let c = s.take_counts();
                (report.shield_steps, report.shield_changed) = (c.steps as u32, c.changed as u32);
            }
            send_report(&report, ReportKind::Episode)?;
            last_report = Instant::now();
            if let Some(o) = observer.as_deref_mut() {
                o.episode_ended(&scene);
            }
            scene.reset()?;
            if let Some(o) = observer.as_deref_mut() {
                o.episode_started(&scene);
            }
        } else if last_report.elapsed() > HEARTBEAT {
            send_report(&ActorReport { sent: sent + pending.len() as u64, ..report }, ReportKind::Heartbeat)?;
            last_report = Instant::now();
        }
    }
    flush(&mut pending, &mut sent, &mut unacked)?;
    send_report(&ActorReport { sent, ..report }, ReportKind::Goodbye)?;
    // This process's shared-memory segment goes away when it exits: stay until the learner
    // has counted every transition sent to it (its progress says so), a learner took over,
    // or a few seconds passed.
    let deadline = Instant::now() + GOODBYE_WAIT;
    while Instant::now() < deadline {
        latest_progress(&mut progress)?;
        if progress.learner_id != learner || accounted(&progress) >= sent {
            break;
        }
        let _ = wake_me.timed_wait(|_| {}, WAIT_SLICE);
    }
    Ok(())
}
