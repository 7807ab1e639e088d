//! An actor host's gateway. Two threads, each with its own iceoryx2 node, and one [`Link`]:
//!
//! - **link**: the Zenoh session to the learner host. When the learner host is lost (its
//!   liveliness token goes when the link's lease runs out, or nothing has come down for
//!   [`QUIET`]), the session is closed and a new one opened, tried until the learner host
//!   answers again or `--link-lost-timeout-s` (`runner.link_lost_timeout_s`) has passed; then
//!   the gateway stops with [`yana_shared::exit::Exit::Unreachable`] and its host with it. A
//!   new session, not Zenoh's own reconnect of the old one: after a lease ran out on both
//!   ends, Zenoh 1.10's client reconnected under the same ZID while the learner host was still
//!   closing that ZID's old transport ("Unable to find transport for link event"); the learner
//!   host saw this host's token again, and then both ends' puts blocked for good (issue #46,
//!   `results/multihost/relink/before-the-fix.txt`). A fresh session has a ZID of its own and
//!   declares everything anew, as at the first join.
//! - **up**: the local actors' transitions and reports, sent up in frames of up to
//!   [`MAX_FRAME_TRANSITIONS`] (transitions first, then the reports read before them, so a
//!   goodbye never overtakes its actor's last transitions); every transition stays in the
//!   [`Outbox`] until the learner's progress acknowledges it, and is sent again when it was
//!   not acknowledged within [`RTO`] (so what went out while there was no session goes again
//!   on the next one); a report waits for a session, and every goodbye goes again on each new
//!   session (one accepted by a session that was closing was lost with it); told to stop with
//!   goodbyes not yet said (the link down as the host stops), it waits up to
//!   [`GOODBYE_LINGER`] for a session to say them on, the down loop still connecting;
//! - **down**: the learner's progress, control and weights, republished locally (the weights
//!   service keeps the latest for actors that start later); on every new session it asks for
//!   the latest weights, and checks with the learner host that this host still belongs to
//!   its run: a learner host that now runs another run refuses it, and the gateway stops with
//!   [`yana_shared::exit::Exit::Refused`].

use super::outbox::Outbox;
use super::wire::{self, Down, JoinRequest, Keys, MAX_FRAME_TRANSITIONS, Up};
use super::{GatewayArgs, JoinError, LinkLost, Security, connect, join};
use anyhow::{Result, anyhow};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use yana_shared::ipc::{self, ActorReport, Progress, ReportKind, RunServices, WeightsHeader};
use iceoryx2::port::publisher::Publisher;
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

/// How long a gateway told to stop still waits for a session to say its actors' goodbyes on
/// (a link that is down as the host stops; well inside Slurm's default `KillWait` of 30 s).
const GOODBYE_LINGER: Duration = Duration::from_secs(10);

/// How long a sent transition may wait for the learner's acknowledgement before it is sent
/// again (the learner acknowledges within milliseconds while the link is up).
pub const RTO: Duration = Duration::from_secs(1);
/// Longest a wait lasts before a loop looks at its stop flag again.
const SLICE: Duration = Duration::from_millis(50);
/// How long a join (or rejoin check) waits for the learner host's answer.
const JOIN_TIMEOUT: Duration = Duration::from_secs(10);
/// A session over which nothing came down for this long is taken as lost, whatever its
/// liveliness says: the learner sends its progress at least every
/// [`ipc::PROGRESS_HEARTBEAT_MS`], and the learner host's gateway forwards it.
pub const QUIET: Duration = Duration::from_secs(20);

/// The current session to the learner host, shared by the two threads: `None` while a new
/// one is being opened. Each session has a number, counted from 1, so that the up thread
/// knows when to declare its publisher again.
#[derive(Default)]
struct Link {
    current: Mutex<Option<(u64, zenoh::Session)>>,
}

impl Link {
    fn get(&self) -> Option<(u64, zenoh::Session)> {
        self.current.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    fn set(&self, link: Option<(u64, zenoh::Session)>) -> Option<(u64, zenoh::Session)> {
        std::mem::replace(&mut *self.current.lock().unwrap_or_else(|p| p.into_inner()), link)
    }
}

/// Runs an actor host's gateway until `stop`.
pub fn run(args: &GatewayArgs, stop: &Arc<AtomicBool>) -> Result<()> {
    ipc::quiet_logs();
    let link = Arc::new(Link::default());
    let latest = Arc::new(Mutex::new(Progress::default()));
    // The down loop (and the session) lasts until the up loop is done: after the launcher's
    // stop, the up loop may still need a session for the actors' goodbyes.
    let up_done = Arc::new(AtomicBool::new(false));
    let up = {
        let (link, args, stop, latest, up_done) = (link.clone(), args.clone(), stop.clone(), latest.clone(), up_done.clone());
        std::thread::Builder::new().name("gateway-up".into()).spawn(move || {
            let r = up_loop(&link, &args, &stop, &latest);
            up_done.store(true, Ordering::SeqCst);
            r
        })?
    };
    let down = down_loop(&link, args, &up_done, &latest);
    stop.store(true, Ordering::SeqCst);
    let up = up.join().map_err(|_| anyhow!("gateway up thread panicked"))?;
    if let Some((_, session)) = link.set(None) {
        let _ = session.close().wait();
    }
    down.and(up)
}

/// Local actors → the learner host.
fn up_loop(link: &Link, args: &GatewayArgs, stop: &AtomicBool, latest: &Mutex<Progress>) -> Result<()> {
    let node = ipc::node("gateway-up")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let transitions = ipc::transition_subscriber(&svc.transitions)?;
    let reports = ipc::report_subscriber(&svc.reports)?;
    let wake_me = ipc::wake_listener(&svc.wake_learner)?;
    let key = Keys::new(&args.run_id).up(&args.host);
    // The publisher of the current session, declared again on each new one.
    let mut publisher: Option<(u64, zenoh::pubsub::Publisher<'static>)> = None;
    let mut failed_on = 0u64;
    // Whether `up` went out on a session (a put without a session, or one that failed, did
    // not). Declares the publisher again when the session changed; `renewed` is set then.
    let mut send = |up: &Up, renewed: &mut bool| -> bool {
        let current = link.get();
        if current.as_ref().map(|(n, _)| *n) != publisher.as_ref().map(|(n, _)| *n) {
            publisher = current.and_then(|(n, session)| {
                let p = session.declare_publisher(key.clone()).congestion_control(CongestionControl::Block).wait();
                p.map_err(|e| tracing::warn!("declare publisher {key} on session {n}: {e}")).ok().map(|p| (n, p))
            });
            *renewed |= publisher.as_ref().is_some_and(|(n, _)| *n > 1);
        }
        let Some((n, p)) = publisher.as_ref() else { return false };
        match p.put(wire::encode(up)).wait() {
            Ok(()) => true,
            Err(e) => {
                if failed_on != *n {
                    tracing::warn!("cannot send up on session {n} ({e}); what it held goes again on the next");
                    failed_on = *n;
                }
                false
            }
        }
    };
    let mut outbox = Outbox::new(RTO);
    let mut batch = Vec::with_capacity(MAX_FRAME_TRANSITIONS);
    // Reports not yet out on a session: the actors send each one once.
    let mut said: Vec<ActorReport> = Vec::new();
    // Every goodbye sent so far (the latest per actor): a put accepted by a session that was
    // closing is lost with it, and the learner waits for an actor's goodbye to the end of the
    // run, so each goes again on every new session (the learner counts a goodbye once).
    let mut goodbyes: Vec<ActorReport> = Vec::new();
    let mut renewed = false;
    let mut stopping: Option<Instant> = None;
    let mut told_linger = false;
    loop {
        // Once told to stop, a last pass: the actors' goodbyes, published just before they
        // exited (and the launcher closed this gateway's input), still go up; with no session
        // to say them on, it waits for one (up to GOODBYE_LINGER, the down loop still
        // connecting), for the learner host waits for each actor's goodbye.
        let last = stop.load(Ordering::SeqCst);
        if last && stopping.is_none() {
            stopping = Some(Instant::now());
        }
        if !last || said.iter().any(|r| r.kind() == Some(ReportKind::Goodbye)) {
            let _ = wake_me.timed_wait(|_| {}, Duration::from_millis(20));
        }
        // Reports first, so that their transitions (published before them) are read below.
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            if r.kind() == Some(ReportKind::Goodbye) {
                goodbyes.retain(|g| g.actor_id != r.actor_id);
                goodbyes.push(*r);
            }
            said.push(*r);
        }
        let now = Instant::now();
        while let Some(s) = transitions.receive().map_err(|e| anyhow!("{e:?}"))? {
            for t in s.payload() {
                outbox.sent(t, now);
                batch.push(*t);
                if batch.len() == MAX_FRAME_TRANSITIONS {
                    send(&Up::Transitions(std::mem::take(&mut batch)), &mut renewed);
                }
            }
        }
        if !batch.is_empty() {
            send(&Up::Transitions(std::mem::take(&mut batch)), &mut renewed);
        }
        if std::mem::take(&mut renewed) {
            said.retain(|r| r.kind() != Some(ReportKind::Goodbye));
            said.extend_from_slice(&goodbyes);
        }
        if !said.is_empty() && send(&Up::Reports(said.clone()), &mut renewed) {
            said.clear();
        }
        let progress = *latest.lock().map_err(|_| anyhow!("progress lock poisoned"))?;
        outbox.acknowledge(&progress, now);
        let again = outbox.due(&progress, now);
        if !again.is_empty() {
            tracing::warn!("sending {} unacknowledged transition(s) again ({} in all so far)", again.len(), outbox.resent);
            for chunk in again.chunks(MAX_FRAME_TRANSITIONS) {
                send(&Up::Transitions(chunk.to_vec()), &mut renewed);
            }
        }
        if let Some(since) = stopping {
            let owed = said.iter().filter(|r| r.kind() == Some(ReportKind::Goodbye)).count();
            if owed == 0 {
                return Ok(());
            }
            if since.elapsed() >= GOODBYE_LINGER {
                tracing::warn!("stopping with {owed} actor goodbye(s) not said: no session to the learner host for {:.0} s (it waits for them until its goodbye timeout)", GOODBYE_LINGER.as_secs_f64());
                return Ok(());
            }
            if !std::mem::replace(&mut told_linger, true) {
                tracing::info!("told to stop with {owed} actor goodbye(s) not yet said (no session to the learner host): waiting up to {:.0} s for one", GOODBYE_LINGER.as_secs_f64());
            }
        }
    }
}

/// How one session ended.
enum Ended {
    /// The gateway was told to stop.
    Stopped,
    /// The learner host was lost, for this reason.
    Lost(String),
}

/// The learner host → local actors, over one session after another.
fn down_loop(link: &Link, args: &GatewayArgs, stop: &AtomicBool, latest: &Mutex<Progress>) -> Result<()> {
    let node = ipc::node("gateway-down")?;
    let svc = RunServices::open(&node, &args.run_id)?;
    let local = Local {
        progress: ipc::progress_publisher(&svc.progress)?,
        control: ipc::control_publisher(&svc.control)?,
        weights: ipc::weights_publisher(&svc.weights)?,
        wake_actors: ipc::wake_notifier(&svc.wake_actors)?,
    };
    let security = Security::of(args.tls.as_ref());
    let give_up = Duration::try_from_secs_f64(args.link_lost_timeout_s).unwrap_or(Duration::MAX);
    let request = JoinRequest { host: args.host.clone(), launch: args.launch, actors: args.actors, run_id: Some(args.run_id.clone()) };
    // The launcher joined already; the link may have gone since: the first session is
    // waited for like any other.
    let mut lost_since = Instant::now();
    let mut number = 0u64;
    while !stop.load(Ordering::SeqCst) {
        let deadline = lost_since.checked_add(give_up).unwrap_or(lost_since + Duration::from_secs(365 * 86400));
        let session = match connect(&args.endpoint, &security, deadline, stop) {
            Ok(s) => s,
            Err(_) if stop.load(Ordering::SeqCst) => break,
            Err(e) => return Err(LinkLost { endpoint: args.endpoint.clone(), for_s: lost_since.elapsed().as_secs_f64(), last: format!("{e:#}") }.into()),
        };
        // Still this run's host? A learner host that runs another run now refuses it.
        match join(&session, &args.endpoint, &request, JOIN_TIMEOUT) {
            Ok(_) => {}
            Err(e @ JoinError::Refused(_)) => {
                let _ = session.close().wait();
                return Err(e.into());
            }
            Err(e) => {
                tracing::warn!("rejoin check at {}: {e}; trying a new session", args.endpoint);
                let _ = session.close().wait();
                std::thread::sleep(super::CONNECT_RETRY);
                continue;
            }
        }
        number += 1;
        if number > 1 {
            tracing::info!("the learner host is back after {:.1} s (session {number}); run {} continues", lost_since.elapsed().as_secs_f64(), args.run_id);
        }
        link.set(Some((number, session.clone())));
        let ended = serve(&session, number, args, &local, stop, latest);
        if let Ok(Ended::Stopped) = ended {
            // The up loop is done; `run` closes the session after it, which flushes what that
            // loop put last.
            break;
        }
        link.set(None);
        let _ = session.close().wait();
        if let Ended::Lost(why) = ended? {
            lost_since = Instant::now();
            tracing::warn!(
                "lost the learner host at {} ({why}); opening a new session. The actors wait, and what they sent is kept until acknowledged; this host gives up after {:.0} s without it (runner.link_lost_timeout_s)",
                args.endpoint, give_up.as_secs_f64()
            );
        }
    }
    Ok(())
}

/// This host's side of the down services.
struct Local {
    progress: Publisher<ipc::Ipc, Progress, ()>,
    control: ipc::ControlPublisher,
    weights: Publisher<ipc::Ipc, [u8], WeightsHeader>,
    wake_actors: ipc::WakeNotifier,
}

impl Local {
    fn publish_weights(&self, h: &WeightsHeader, bytes: &[u8]) -> Result<()> {
        let mut s = self.weights.loan_slice_uninit(bytes.len()).map_err(|e| anyhow!("loan weights: {e:?}"))?;
        *s.user_header_mut() = *h;
        s.write_from_slice(bytes).send().map_err(|e| anyhow!("send weights: {e:?}"))?;
        let _ = self.wake_actors.notify();
        Ok(())
    }
}

/// Serves one session: declares this host's token (numbered by the session, so that the
/// learner host tells a new session from the one it lost) and the down subscriptions, fetches
/// the latest weights, then republishes what comes down until the learner host is lost or the
/// gateway is told to stop.
fn serve(session: &zenoh::Session, number: u64, args: &GatewayArgs, local: &Local, stop: &AtomicBool, latest: &Mutex<Progress>) -> Result<Ended> {
    let keys = Keys::new(&args.run_id);
    let _alive = session.liveliness().declare_token(keys.host_alive(&args.host, number)).wait().map_err(|e| anyhow!("declare liveliness: {e}"))?;
    let sub = session.declare_subscriber(keys.down_all()).wait().map_err(|e| anyhow!("subscribe {}: {e}", keys.down_all()))?;
    let learner = session.liveliness().declare_subscriber(keys.learner_alive()).history(true).wait().map_err(|e| anyhow!("liveliness: {e}"))?;
    let replies = session.get(keys.weights_latest()).timeout(JOIN_TIMEOUT).wait().map_err(|e| anyhow!("get weights: {e}"))?;
    if let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            let bytes = sample.payload().to_bytes();
            let (h, record) = wire::decode_weights(&bytes)?;
            local.publish_weights(&h, record)?;
        }
    }
    let mut last_heard = Instant::now();
    let mut refused = 0u64;
    while !stop.load(Ordering::SeqCst) {
        while let Ok(Some(s)) = learner.try_recv() {
            if s.kind() == SampleKind::Delete {
                return Ok(Ended::Lost("its liveliness token went: the link's lease ran out, or its gateway stopped".into()));
            }
        }
        if last_heard.elapsed() > QUIET {
            return Ok(Ended::Lost(format!("nothing came down for {:.0} s", QUIET.as_secs_f64())));
        }
        let Some(sample) = sub.recv_timeout(SLICE).map_err(|e| anyhow!("receive: {e}"))? else { continue };
        last_heard = Instant::now();
        let bytes = sample.payload().to_bytes();
        let key = sample.key_expr().as_str();
        let outcome = if key == keys.weights() {
            wire::decode_weights(&bytes).map_err(anyhow::Error::from).and_then(|(h, record)| local.publish_weights(&h, record))
        } else {
            match wire::decode_exact::<Down>(&bytes, "down") {
                Ok(Down::Progress(p)) => {
                    *latest.lock().map_err(|_| anyhow!("progress lock poisoned"))? = p;
                    local.progress.send_copy(p).map_err(|e| anyhow!("send progress: {e:?}")).map(|_| ())
                }
                Ok(Down::Control(c)) => local.control.send_copy(c).map_err(|e| anyhow!("send control: {e:?}")).map(|_| ()),
                Err(e) => Err(e.into()),
            }
        };
        match outcome {
            Ok(()) => {
                let _ = local.wake_actors.notify();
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
    Ok(Ended::Stopped)
}
