//! An actor host's gateway. Two threads, each with its own iceoryx2 node:
//!
//! - **up**: the local actors' transitions and reports, sent up in frames of up to
//!   [`MAX_FRAME_TRANSITIONS`] (transitions first, then the reports read before them, so a
//!   goodbye never overtakes its actor's last transitions); every transition stays in the
//!   [`Outbox`] until the learner's progress acknowledges it, and is sent again when it was
//!   not acknowledged within [`RTO`];
//! - **down**: the learner's progress, control and weights, republished locally (the weights
//!   service keeps the latest for actors that start later); on (re)connecting it asks for the
//!   latest weights, and checks with the learner host that this host still belongs to its
//!   run: a learner host that now runs another run refuses it, and the gateway stops with
//!   [`yana_shared::exit::Exit::Refused`].

use super::outbox::Outbox;
use super::wire::{self, Down, JoinRequest, Keys, MAX_FRAME_TRANSITIONS, Up};
use super::{GatewayArgs, JoinError, connect, join};
use anyhow::{Result, anyhow};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use yana_shared::ipc::{self, Progress, RunServices, WeightsHeader};
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

/// How long a sent transition may wait for the learner's acknowledgement before it is sent
/// again (the learner acknowledges within milliseconds while the link is up).
pub const RTO: Duration = Duration::from_secs(1);
/// Longest a wait lasts before a loop looks at its stop flag again.
const SLICE: Duration = Duration::from_millis(50);
/// How long a join (or rejoin check) waits for the learner host's answer.
const JOIN_TIMEOUT: Duration = Duration::from_secs(10);

/// Runs an actor host's gateway until `stop`.
pub fn run(args: &GatewayArgs, stop: &Arc<AtomicBool>) -> Result<()> {
    ipc::quiet_logs();
    // The launcher joined already; the link may have gone since, so wait for it however long.
    let session = connect(&args.endpoint, &super::Security::of(args.tls.as_ref()), Instant::now() + Duration::from_secs(365 * 86400), stop)?;
    let request = JoinRequest { host: args.host.clone(), launch: args.launch, actors: args.actors, run_id: Some(args.run_id.clone()) };
    join(&session, &args.endpoint, &request, JOIN_TIMEOUT)?;
    let keys = Keys::new(&args.run_id);
    let _alive = session.liveliness().declare_token(keys.host_alive(&args.host)).wait().map_err(|e| anyhow!("declare liveliness: {e}"))?;
    let latest = Arc::new(Mutex::new(Progress::default()));
    let up = {
        let (session, keys, args, stop, latest) = (session.clone(), keys.clone(), args.clone(), stop.clone(), latest.clone());
        std::thread::Builder::new().name("gateway-up".into()).spawn(move || up_loop(&session, &keys, &args, &stop, &latest))?
    };
    let down = down_loop(&session, &keys, args, &request, stop, &latest);
    stop.store(true, Ordering::SeqCst);
    let up = up.join().map_err(|_| anyhow!("gateway up thread panicked"))?;
    let _ = session.close().wait();
    down.and(up)
}

/// Local actors → the learner host.
fn up_loop(session: &zenoh::Session, keys: &Keys, args: &GatewayArgs, stop: &AtomicBool, latest: &Mutex<Progress>) -> Result<()> {
    let node = ipc::node("gateway-up")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let transitions = ipc::transition_subscriber(&svc.transitions)?;
    let reports = ipc::report_subscriber(&svc.reports)?;
    let wake_me = ipc::wake_listener(&svc.wake_learner)?;
    let key = keys.up(&args.host);
    let publisher = session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| anyhow!("declare publisher {key}: {e}"))?;
    let send = |up: &Up| publisher.put(wire::encode(up)).wait().map_err(|e| anyhow!("put {key}: {e}"));
    let mut outbox = Outbox::new(RTO);
    let mut batch = Vec::with_capacity(MAX_FRAME_TRANSITIONS);
    let mut said = Vec::new();
    while !stop.load(Ordering::SeqCst) && node.wait(Duration::ZERO).is_ok() {
        let _ = wake_me.timed_wait(|_| {}, Duration::from_millis(20));
        // Reports first, so that their transitions (published before them) are read below.
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            said.push(*r);
        }
        let now = Instant::now();
        while let Some(s) = transitions.receive().map_err(|e| anyhow!("{e:?}"))? {
            for t in s.payload() {
                outbox.sent(t, now);
                batch.push(*t);
                if batch.len() == MAX_FRAME_TRANSITIONS {
                    send(&Up::Transitions(std::mem::take(&mut batch)))?;
                }
            }
        }
        if !batch.is_empty() {
            send(&Up::Transitions(std::mem::take(&mut batch)))?;
        }
        if !said.is_empty() {
            send(&Up::Reports(std::mem::take(&mut said)))?;
        }
        let progress = *latest.lock().map_err(|_| anyhow!("progress lock poisoned"))?;
        outbox.acknowledge(&progress, now);
        let again = outbox.due(&progress, now);
        if !again.is_empty() {
            tracing::warn!("sending {} unacknowledged transition(s) again ({} in all so far)", again.len(), outbox.resent);
            for chunk in again.chunks(MAX_FRAME_TRANSITIONS) {
                send(&Up::Transitions(chunk.to_vec()))?;
            }
        }
    }
    Ok(())
}

/// The learner host → local actors.
fn down_loop(session: &zenoh::Session, keys: &Keys, args: &GatewayArgs, request: &JoinRequest, stop: &AtomicBool, latest: &Mutex<Progress>) -> Result<()> {
    let node = ipc::node("gateway-down")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let progress_pub = ipc::progress_publisher(&svc.progress)?;
    let control_pub = ipc::control_publisher(&svc.control)?;
    let weights_pub = ipc::weights_publisher(&svc.weights)?;
    let wake_actors = ipc::wake_notifier(&svc.wake_actors)?;
    let sub = session.declare_subscriber(keys.down_all()).wait().map_err(|e| anyhow!("subscribe {}: {e}", keys.down_all()))?;
    let learner = session.liveliness().declare_subscriber(keys.learner_alive()).history(true).wait().map_err(|e| anyhow!("liveliness: {e}"))?;
    let publish_weights = |h: &WeightsHeader, bytes: &[u8]| -> Result<()> {
        let mut s = weights_pub.loan_slice_uninit(bytes.len()).map_err(|e| anyhow!("loan weights: {e:?}"))?;
        *s.user_header_mut() = *h;
        s.write_from_slice(bytes).send().map_err(|e| anyhow!("send weights: {e:?}"))?;
        let _ = wake_actors.notify();
        Ok(())
    };
    let fetch_latest_weights = || -> Result<()> {
        let replies = session.get(keys.weights_latest()).timeout(JOIN_TIMEOUT).wait().map_err(|e| anyhow!("get weights: {e}"))?;
        if let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                let bytes = sample.payload().to_bytes();
                let (h, record) = wire::decode_weights(&bytes)?;
                publish_weights(&h, record)?;
            }
        }
        Ok(())
    };
    fetch_latest_weights()?;
    let mut connected = true;
    let mut refused = 0u64;
    while !stop.load(Ordering::SeqCst) && node.wait(Duration::ZERO).is_ok() {
        while let Ok(Some(s)) = learner.try_recv() {
            match s.kind() {
                SampleKind::Delete => {
                    connected = false;
                    tracing::warn!("lost the learner host at {}; the actors wait, and what they sent is kept until acknowledged", args.endpoint);
                }
                SampleKind::Put if !connected => {
                    connected = true;
                    match join(session, &args.endpoint, request, JOIN_TIMEOUT) {
                        Ok(_) => tracing::info!("the learner host is back; run {} continues", args.run_id),
                        Err(e @ JoinError::Refused(_)) => return Err(e.into()),
                        Err(e) => tracing::warn!("rejoin check: {e}"),
                    }
                    fetch_latest_weights()?;
                }
                SampleKind::Put => {}
            }
        }
        let Some(sample) = sub.recv_timeout(SLICE).map_err(|e| anyhow!("receive: {e}"))? else { continue };
        let bytes = sample.payload().to_bytes();
        let key = sample.key_expr().as_str();
        let outcome = if key == keys.weights() {
            wire::decode_weights(&bytes).map_err(anyhow::Error::from).and_then(|(h, record)| publish_weights(&h, record))
        } else {
            match wire::decode_exact::<Down>(&bytes, "down") {
                Ok(Down::Progress(p)) => {
                    *latest.lock().map_err(|_| anyhow!("progress lock poisoned"))? = p;
                    progress_pub.send_copy(p).map_err(|e| anyhow!("send progress: {e:?}")).map(|_| ())
                }
                Ok(Down::Control(c)) => control_pub.send_copy(c).map_err(|e| anyhow!("send control: {e:?}")).map(|_| ()),
                Err(e) => Err(e.into()),
            }
        };
        match outcome {
            Ok(()) => {
                let _ = wake_actors.notify();
            }
            Err(e) if e.downcast_ref::<wire::WireError>().is_some() => {
                refused += 1;
                if refused.is_power_of_two() {
                    tracing::warn!("refused a frame on {key} ({refused} so far): {e}");
                }
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}
