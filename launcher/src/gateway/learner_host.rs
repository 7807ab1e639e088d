//! The learner host's gateway. Two threads, each with its own iceoryx2 node:
//!
//! - **up**: what actor hosts send (`yana/<run>/up/*`) into the local `transitions` and
//!   `reports` services, as if the remote actors were local ones; each frame's
//!   transitions before its reports, so the learner never sees a goodbye before the
//!   transitions that preceded it;
//! - **down**: the learner's progress (the latest, at most one per learner message),
//!   control, and each new weights version out to every host; it also answers joins
//!   ([`super::hosts`]) and requests for the latest weights, and logs hosts that come and go
//!   ([`super::links`]: `RUN_DIR/links.toml`, which the launcher's watchdog reads).

use super::hosts::{Hosts, Placement};
use super::links::{Change, Links, now_unix_ms};
use super::wire::{self, Down, Grant, JOIN_KEY, JoinReply, JoinRequest, Keys, Up};
use super::{GatewayArgs, Side, zenoh_config};
use anyhow::{Context, Result, anyhow};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use yana_shared::ipc::{self, MAX_TRANSITION_BATCH, RunServices};
use yana_shared::run::RunPaths;
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

/// Longest a wait lasts before a loop looks at its stop flag again.
const SLICE: Duration = Duration::from_millis(50);
/// Tests only (the `fault-injection` feature, which the test suite's launcher enables and a
/// release build of `launcher` does not): the learner host's gateway drops every Nth
/// transitions frame that arrives.
#[cfg(feature = "fault-injection")]
pub const DROP_FRAMES_ENV: &str = "YANA_FAULT_DROP_FRAMES";

/// Every how many frames of transitions the gateway drops, if fault injection asks it to.
fn drop_every() -> Option<u64> {
    #[cfg(feature = "fault-injection")]
    return std::env::var(DROP_FRAMES_ENV).ok().and_then(|v| v.parse().ok()).filter(|&n| n > 0);
    #[cfg(not(feature = "fault-injection"))]
    None
}

/// Runs the learner host's gateway until `stop`.
pub fn run(args: &GatewayArgs, stop: &Arc<AtomicBool>) -> Result<()> {
    ipc::quiet_logs();
    let paths = RunPaths::new(&args.run_dir);
    let config_toml = std::fs::read_to_string(paths.config()).with_context(|| format!("cannot read {}", paths.config().display()))?;
    let hosts_path = paths.hosts();
    let hosts = Hosts::load(&hosts_path, args.actors)?;
    let cfg = zenoh_config(Side::Learner, &args.endpoint, Duration::ZERO, &super::Security::of(args.tls.as_ref()))?;
    let session = zenoh::open(cfg).wait().map_err(|e| anyhow!("cannot listen on {}: {e}", args.endpoint))?;
    tracing::info!("run {} listening on {} for actor hosts", args.run_id, args.endpoint);
    let keys = Keys::new(&args.run_id);
    let _alive = session.liveliness().declare_token(keys.learner_alive()).wait().map_err(|e| anyhow!("declare liveliness: {e}"))?;

    let up = {
        let (session, keys, run_id, stop) = (session.clone(), keys.clone(), args.run_id.clone(), stop.clone());
        std::thread::Builder::new().name("gateway-up".into()).spawn(move || up_loop(&session, &keys, &run_id, &stop))?
    };
    let down = down_loop(&session, &keys, args, hosts, &hosts_path, &config_toml, stop);
    stop.store(true, Ordering::SeqCst);
    let up = up.join().map_err(|_| anyhow!("gateway up thread panicked"))?;
    let _ = session.close().wait();
    down.and(up)
}

/// Actor hosts → local services.
fn up_loop(session: &zenoh::Session, keys: &Keys, run_id: &str, stop: &AtomicBool) -> Result<()> {
    let node = ipc::node("gateway-up")?;
    let svc = RunServices::open(&node, run_id)?;
    let transitions = ipc::transition_publisher(&svc.transitions)?;
    let reports = ipc::report_publisher(&svc.reports)?;
    let wake_learner = ipc::wake_notifier(&svc.wake_learner)?;
    let sub = session.declare_subscriber(keys.up_all()).wait().map_err(|e| anyhow!("subscribe {}: {e}", keys.up_all()))?;
    let mut refused = 0u64;
    // Fault injection for the tests (docs/FAULTS.md): drop every Nth transitions frame, as a
    // link that breaks would, to exercise the actor hosts' resends.
    let drop_every = drop_every();
    let mut frames = 0u64;
    while !stop.load(Ordering::SeqCst) {
        let Some(sample) = sub.recv_timeout(SLICE).map_err(|e| anyhow!("receive: {e}"))? else { continue };
        let bytes = sample.payload().to_bytes();
        match wire::decode_exact::<Up>(&bytes, "up") {
            Ok(Up::Transitions(_)) if drop_every.is_some_and(|n| { frames += 1; frames % n == 0 }) => {
                tracing::warn!("dropped transitions frame {frames} (fault injection)");
                continue;
            }
            Ok(Up::Transitions(ts)) => {
                for chunk in ts.chunks(MAX_TRANSITION_BATCH) {
                    let s = transitions.loan_slice_uninit(chunk.len()).map_err(|e| anyhow!("loan: {e:?}"))?;
                    s.write_from_slice(chunk).send().map_err(|e| anyhow!("send transitions: {e:?}"))?;
                }
            }
            Ok(Up::Reports(rs)) => {
                for r in rs {
                    reports.send_copy(r).map_err(|e| anyhow!("send report: {e:?}"))?;
                }
            }
            Err(e) => {
                refused += 1;
                if refused.is_power_of_two() {
                    tracing::warn!("refused a frame from {} ({refused} so far): {e}", sample.key_expr());
                }
                continue;
            }
        }
        let _ = wake_learner.notify();
    }
    Ok(())
}

/// Learner → actor hosts, joins, and the host register.
fn down_loop(
    session: &zenoh::Session,
    keys: &Keys,
    args: &GatewayArgs,
    mut hosts: Hosts,
    hosts_path: &std::path::Path,
    config_toml: &str,
    stop: &AtomicBool,
) -> Result<()> {
    let node = ipc::node("gateway-down")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let progress = ipc::progress_subscriber(&svc.progress)?;
    let control = ipc::control_subscriber(&svc.control)?;
    let weights = ipc::weights_subscriber(&svc.weights)?;
    let wake_me = ipc::wake_listener(&svc.wake_actors)?;
    let zerr = |what: String| move |e: zenoh::Error| anyhow!("{what}: {e}");
    let publisher = |key: String, cc: CongestionControl| {
        session.declare_publisher(key.clone()).congestion_control(cc).wait().map_err(zerr(format!("declare publisher {key}")))
    };
    // Progress may be dropped where a host's link is congested (or half closed, as a TLS link
    // can be for a moment while its client reconnects): each one supersedes the one before
    // and the next comes within a heartbeat, and a put that waits on one host's link holds
    // up the others' progress too. Control and weights wait: they come once.
    let progress_pub = publisher(keys.progress(), CongestionControl::Drop)?;
    let (control_pub, weights_pub) = (publisher(keys.control(), CongestionControl::Block)?, publisher(keys.weights(), CongestionControl::Block)?);
    let joins = session.declare_queryable(JOIN_KEY).wait().map_err(zerr(format!("declare queryable {JOIN_KEY}")))?;
    let latest_q = session.declare_queryable(keys.weights_latest()).wait().map_err(zerr("declare queryable weights/latest".into()))?;
    let hosts_alive = session.liveliness().declare_subscriber(keys.hosts_alive()).history(true).wait().map_err(zerr("liveliness".into()))?;
    // What an earlier gateway of this run knew; its sessions are gone with it (the tokens
    // still alive arrive again, from the subscriber's history).
    let links_path = RunPaths::new(&args.run_dir).links();
    let mut links = Links::load(&links_path).unwrap_or_else(|e| {
        tracing::warn!("{e:#}; starting a new one");
        Links::default()
    });
    links.forget_sessions(now_unix_ms());
    save_links(&links, &links_path);
    let mut latest_weights: Option<(u64, Vec<u8>)> = None;

    while !stop.load(Ordering::SeqCst) {
        let _ = wake_me.timed_wait(|_| {}, SLICE);
        // Only the newest of what arrived, and only if it is another version than the last
        // one sent: each version crosses once.
        let mut newest = None;
        while let Some(s) = weights.receive().map_err(|e| anyhow!("{e:?}"))? {
            newest = Some((s.user_header().version, wire::encode_weights(s.user_header(), s.payload())));
        }
        if let Some((version, frame)) = newest.filter(|(v, _)| latest_weights.as_ref().is_none_or(|(l, _)| l != v)) {
            weights_pub.put(frame.clone()).wait().map_err(zerr("put weights".into()))?;
            latest_weights = Some((version, frame));
        }
        let mut last = None;
        while let Some(p) = progress.receive().map_err(|e| anyhow!("{e:?}"))? {
            last = Some(*p);
        }
        if let Some(p) = last {
            progress_pub.put(wire::encode(&Down::Progress(p))).wait().map_err(zerr("put progress".into()))?;
        }
        while let Some(c) = control.receive().map_err(|e| anyhow!("{e:?}"))? {
            control_pub.put(wire::encode(&Down::Control(*c))).wait().map_err(zerr("put control".into()))?;
        }
        while let Ok(Some(q)) = joins.try_recv() {
            let payload = q.payload().map(|p| p.to_bytes().into_owned());
            let reply = answer_join(payload.as_deref(), &mut hosts, &args.run_id);
            match &reply {
                Answer::Admitted { host, actors, place } => {
                    hosts.save(hosts_path)?;
                    tracing::info!(
                        "host {host} {} with {actors} actor(s): indices {}..{}, incarnations from {}",
                        if place.new_launch { "joined" } else { "reconnected" }, place.first_actor, place.first_actor + actors, place.first_incarnation
                    );
                }
                Answer::Refused { host, why } => tracing::warn!("refused host {host}: {why}"),
            }
            let _ = q.reply(JOIN_KEY, wire::encode(&reply.reply(&args.run_id, config_toml))).wait();
        }
        while let Ok(Some(q)) = latest_q.try_recv() {
            if let Some((_, frame)) = latest_weights.as_ref() {
                let _ = q.reply(keys.weights_latest(), frame.clone()).wait();
            }
        }
        while let Ok(Some(s)) = hosts_alive.try_recv() {
            // yana/<run>/alive/host/<host>/<session>
            let mut parts = s.key_expr().as_str().rsplit('/');
            let (session, host) = (parts.next().unwrap_or("?").to_string(), parts.next().unwrap_or("?").to_string());
            let change = match s.kind() {
                SampleKind::Put => links.put(&host, &session, now_unix_ms()),
                SampleKind::Delete => links.delete(&host, &session, now_unix_ms()),
            };
            match change {
                Change::Connected => tracing::info!("host {host} is connected (its session {session})"),
                Change::Lost => tracing::info!("host {host} left or lost its link; the learner trains on what arrives"),
                Change::None => continue,
            }
            save_links(&links, &links_path);
        }
    }
    Ok(())
}

/// Writes `links.toml`; a failure is logged, not fatal: the file serves the watchdog's words.
fn save_links(links: &Links, path: &std::path::Path) {
    if let Err(e) = links.save(path) {
        tracing::warn!("{e:#}");
    }
}

/// What the learner host makes of one join request.
#[derive(Debug, PartialEq)]
pub enum Answer {
    /// The host may join, at `place`.
    Admitted {
        /// Its name.
        host: String,
        /// Its actors.
        actors: u32,
        /// Where they go.
        place: Placement,
    },
    /// The host may not join.
    Refused {
        /// Its name, if the request could be read.
        host: String,
        /// Why not.
        why: String,
    },
}

impl Answer {
    /// The reply that goes back to the host.
    pub fn reply(&self, run_id: &str, config_toml: &str) -> JoinReply {
        match self {
            Answer::Admitted { place, .. } => JoinReply::Accepted(Grant {
                run_id: run_id.to_string(),
                first_actor: place.first_actor,
                first_incarnation: place.first_incarnation,
                config_toml: config_toml.to_string(),
            }),
            Answer::Refused { why, .. } => JoinReply::Refused(why.clone()),
        }
    }
}

/// Answers a join request (the query's payload): the wire version, the run, room for the
/// host's actors.
pub fn answer_join(payload: Option<&[u8]>, hosts: &mut Hosts, run_id: &str) -> Answer {
    let req = match payload.map(|p| wire::decode_exact::<JoinRequest>(p, "join request")) {
        Some(Ok(req)) => req,
        Some(Err(e)) => return Answer::Refused { host: "?".into(), why: e.to_string() },
        None => return Answer::Refused { host: "?".into(), why: "a join request without a payload".into() },
    };
    match hosts.join(&req, run_id) {
        Ok(place) => Answer::Admitted { host: req.host, actors: req.actors, place },
        Err(why) => Answer::Refused { host: req.host, why },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_of_another_version_or_run_are_refused_and_good_ones_placed() {
        let mut hosts = Hosts::new(1);
        let req = JoinRequest { host: "b".into(), launch: 1, actors: 2, run_id: None };
        let mut frame = wire::encode(&req);
        let a = answer_join(Some(&frame), &mut hosts, "run1");
        assert!(matches!(a, Answer::Admitted { place: Placement { first_actor: 1, .. }, .. }), "{a:?}");
        assert!(matches!(a.reply("run1", "[sim]"), JoinReply::Accepted(Grant { ref run_id, .. }) if run_id == "run1"));
        let next = wire::WIRE_VERSION + 1;
        frame[4..8].copy_from_slice(&next.to_le_bytes());
        let Answer::Refused { why, .. } = answer_join(Some(&frame), &mut hosts, "run1") else { panic!("version {next} admitted") };
        assert!(why.contains(&format!("wire version {next}")), "{why}");
        let other = wire::encode(&JoinRequest { run_id: Some("run0".into()), ..req });
        let Answer::Refused { why, .. } = answer_join(Some(&other), &mut hosts, "run1") else { panic!("other run admitted") };
        assert!(why.contains("not run run0"), "{why}");
        assert!(matches!(answer_join(None, &mut hosts, "run1"), Answer::Refused { .. }));
    }
}
