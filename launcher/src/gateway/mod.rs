//! The gateway: one process per host of a multi-host run that bridges the run's services
//! between the host's iceoryx2 shared memory and Zenoh. Inside a host, data stays in shared
//! memory; between hosts it travels on Zenoh (TCP), and only through gateways.
//!
//! ```text
//!  actor host                                          learner host
//!  ──────────                                          ────────────
//!  actors ─ transitions, reports ─▶ gateway ══ up ══▶ gateway ─▶ learner
//!         (iceoryx2)               (actors)   Zenoh  (learner)   (iceoryx2)
//!  actors ◀─ progress, control, weights ─ gateway ◀══ down ══ gateway ◀─ learner
//! ```
//!
//! - On an actor host ([`actor_host`]) the gateway is, to the local actors, the learner: it
//!   subscribes to their transitions and reports and sends them up in batches of up to
//!   [`wire::MAX_FRAME_TRANSITIONS`]; it republishes the learner's progress, control and
//!   weights locally. It keeps every transition until the learner's progress acknowledges
//!   it, and resends what a broken link lost ([`outbox`]).
//! - On the learner host ([`learner_host`]) the gateway is, to the learner, more actors: it
//!   publishes what arrives from every actor host into the local services, and sends the
//!   learner's progress, control and weights down, each weights version once (Zenoh
//!   delivers it once per host, however many actors the host runs). It answers joins
//!   ([`hosts`]): run identity, wire version, actor indices, the run's configuration.
//!
//! A single-host run starts no gateway and opens no network port. The gateway stops when
//! its standard input closes: the launcher closes it once the others are done, and it
//! closes by itself if the launcher dies. A SIGINT or SIGTERM does not stop it: Ctrl-C,
//! `scancel` and systemd signal every process of a host at once, and a gateway that left
//! first cut the learner off from the actor hosts' goodbyes (it then waited 20 s for them);
//! the launcher, signalled too, stops the host's processes in order and the gateway last.

#[cfg(feature = "hosts")]
pub(crate) mod actor_host;
#[cfg(feature = "hosts")]
pub(crate) mod bench;
/// Without the `hosts` feature: the Zenoh link bench says which feature it needs.
#[cfg(not(feature = "hosts"))]
pub(crate) mod bench {
    /// Fails: no Zenoh in this build.
    pub fn transport(_count: usize) -> anyhow::Result<(f64, f64)> {
        crate::unbuilt::hosts().map(|()| (f64::NAN, f64::NAN))
    }
}
#[cfg(feature = "hosts")]
pub(crate) mod hosts;
#[cfg(feature = "hosts")]
pub(crate) mod learner_host;
// Without `hosts` only the supervisor reads the links file (`Links::load`).
#[cfg_attr(not(feature = "hosts"), allow(dead_code))]
pub(crate) mod links;
#[cfg(feature = "hosts")]
pub(crate) mod outbox;
pub mod wire;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;
use wire::Grant;
#[cfg(feature = "hosts")]
use {
    anyhow::anyhow,
    std::sync::Arc,
    std::sync::atomic::{AtomicBool, Ordering},
    std::time::Instant,
    wire::{JOIN_KEY, JoinReply, JoinRequest},
};

/// How long an actor host waits between attempts to reach its learner host.
#[cfg(feature = "hosts")]
const CONNECT_RETRY: Duration = Duration::from_millis(100);

/// A link is declared broken after this long without any message (Zenoh's lease); keep-alives
/// go out four times as often.
#[cfg(feature = "hosts")]
const LEASE_MS: u64 = 4000;

/// Which end of the link a gateway is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Side {
    /// On the learner host: listens.
    Learner,
    /// On an actor host: connects.
    Actors,
}

/// Arguments of the internal `gateway` subcommand.
#[derive(Clone, Debug, Args)]
pub struct GatewayArgs {
    /// Which end of the link.
    #[arg(long, value_enum)]
    pub side: Side,
    /// The run directory on this host.
    #[arg(long)]
    pub run_dir: PathBuf,
    /// The run id.
    #[arg(long)]
    pub run_id: String,
    /// Zenoh endpoint: where to listen (learner side) or whom to connect to (actor side),
    /// e.g. `tcp/0.0.0.0:7447`, `tcp/10.0.0.1:7447`.
    #[arg(long)]
    pub endpoint: String,
    /// This host's name in the run (actor side).
    #[arg(long, default_value = "")]
    pub host: String,
    /// This launch of the host (actor side).
    #[arg(long, default_value_t = 0)]
    pub launch: u64,
    /// Actors of this host (actor side), or of the learner host itself (learner side).
    #[arg(long, default_value_t = 0)]
    pub actors: u32,
    /// Mutual TLS with the certificates in this directory (see [`Security`]); absent: plain
    /// TCP (the launcher allows that only with `--insecure`).
    #[arg(long)]
    pub tls: Option<PathBuf>,
    /// Actor side: stop with [`yana_shared::exit::Exit::Unreachable`] once the learner host
    /// has been unreachable this long, seconds (the launcher passes
    /// `runner.link_lost_timeout_s`).
    #[arg(long, default_value_t = 600.0)]
    pub link_lost_timeout_s: f64,
}

/// How the link between hosts is secured.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Security {
    /// Mutual TLS: `ca.pem`, `host.pem` and `host.key` in the directory.
    Tls(PathBuf),
    /// Plain TCP, asked for with `--insecure`.
    Insecure,
}

impl Security {
    /// The security of a gateway's arguments.
    pub fn of(tls: Option<&PathBuf>) -> Self {
        tls.map_or(Security::Insecure, |d| Security::Tls(d.clone()))
    }

    /// The endpoint scheme this security speaks.
    pub fn scheme(&self) -> &'static str {
        match self {
            Security::Tls(_) => "tls",
            Security::Insecure => "tcp",
        }
    }

    /// Checks that a TLS directory holds readable certificates, for a clear error before
    /// Zenoh sees them.
    pub fn check(&self) -> Result<()> {
        if let Security::Tls(dir) = self {
            for f in TLS_FILES {
                let p = dir.join(f);
                let text = std::fs::read_to_string(&p).with_context(|| format!("--tls {}: cannot read {}", dir.display(), p.display()))?;
                if !text.contains("-----BEGIN ") {
                    bail!("--tls {}: {} is not a PEM file", dir.display(), p.display());
                }
            }
        }
        Ok(())
    }
}

/// The files of a `--tls` directory: the run's CA, this host's certificate, its key.
pub const TLS_FILES: [&str; 3] = ["ca.pem", "host.pem", "host.key"];

/// Runs a gateway until it is told to stop.
#[cfg(feature = "hosts")]
pub fn run(args: &GatewayArgs) -> Result<()> {
    // iceoryx2's SIGINT/SIGTERM handler (as in every other yana process): the signal is
    // caught, and this process goes on until its standard input closes (the module's doc).
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let stop = stop_flag();
    match args.side {
        Side::Learner => learner_host::run(args, &stop),
        Side::Actors => actor_host::run(args, &stop),
    }
}

/// Without the `hosts` feature there is no gateway: says which feature it needs.
#[cfg(not(feature = "hosts"))]
pub fn run(_args: &GatewayArgs) -> Result<()> {
    crate::unbuilt::hosts()
}

/// A flag that goes up when standard input closes (the launcher's way to stop a gateway,
/// and what happens when the launcher dies).
#[cfg(feature = "hosts")]
fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let spawned = std::thread::Builder::new().name("gateway-stdin".into()).spawn(move || {
        wait_for_eof(&mut std::io::stdin());
        s.store(true, Ordering::SeqCst);
    });
    if spawned.is_err() {
        // Without the thread nothing would ever stop this gateway but its launcher's SIGKILL.
        stop.store(true, Ordering::SeqCst);
    }
    stop
}

/// Reads `input` until it ends (or fails). A read interrupted by a signal is not an end:
/// `Stdin::read` returns `ErrorKind::Interrupted` when a SIGTERM lands on the reading thread
/// (iceoryx2's handler is installed without `SA_RESTART`), and a gateway that took that for
/// its launcher's word left its host first, the very thing it outlasts signals for (FAULTS.md:
/// a `scancel` once left the learner host's gateway stopped and 59 transitions unacknowledged).
#[cfg(feature = "hosts")]
fn wait_for_eof(input: &mut impl std::io::Read) {
    let mut sink = [0u8; 64];
    loop {
        match input.read(&mut sink) {
            Ok(0) => return,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
}

/// The Zenoh configuration of one end: TLS with mutual authentication (or, asked for, plain
/// TCP), no multicast or gossip scouting (hosts find each other by the endpoint they are
/// given, and a run never talks to strangers on the LAN), a short lease so that a broken link
/// is noticed within seconds.
///
/// With TLS each end presents its certificate and accepts only a peer whose certificate the
/// run's CA signed (`enable_mtls`). Host names are not checked against the certificates
/// (`verify_name_on_connect` off): hosts are often reached by address, and what admits a host
/// is the run's CA, whose key stays with whoever makes the certificates.
#[cfg(feature = "hosts")]
pub fn zenoh_config(side: Side, endpoint: &str, connect_timeout: Duration, security: &Security) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: String| c.insert_json5(k, &v).map_err(|e| anyhow!("zenoh config {k} = {v}: {e}"));
    let ep = serde_json_string(endpoint);
    if let Security::Tls(dir) = security {
        let path = |f: &str| serde_json_string(&dir.join(f).display().to_string());
        set(&mut c, "transport/link/tls/root_ca_certificate", path("ca.pem"))?;
        set(&mut c, "transport/link/tls/enable_mtls", "true".into())?;
        set(&mut c, "transport/link/tls/verify_name_on_connect", "false".into())?;
        let (key, cert) = match side {
            Side::Learner => ("listen_private_key", "listen_certificate"),
            Side::Actors => ("connect_private_key", "connect_certificate"),
        };
        set(&mut c, &format!("transport/link/tls/{key}"), path("host.key"))?;
        set(&mut c, &format!("transport/link/tls/{cert}"), path("host.pem"))?;
    }
    match side {
        Side::Learner => {
            set(&mut c, "mode", "\"peer\"".into())?;
            set(&mut c, "listen/endpoints", format!("[{ep}]"))?;
        }
        Side::Actors => {
            set(&mut c, "mode", "\"client\"".into())?;
            set(&mut c, "connect/endpoints", format!("[{ep}]"))?;
            set(&mut c, "connect/timeout_ms", connect_timeout.as_millis().to_string())?;
            set(&mut c, "connect/exit_on_failure", "true".into())?;
            // Zenoh's own retries within one open: its default first wait is 1 s, which an
            // actor host started beside its learner host spent on every join (issue #28).
            set(&mut c, "connect/retry", format!("{{ period_init_ms: {}, period_max_ms: 1000, period_increase_factor: 2 }}", CONNECT_RETRY.as_millis()))?;
        }
    }
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    set(&mut c, "scouting/gossip/enabled", "false".into())?;
    set(&mut c, "transport/link/tx/lease", LEASE_MS.to_string())?;
    Ok(c)
}

/// `s` as a JSON string literal.
#[cfg(feature = "hosts")]
fn serde_json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Checks an endpoint before Zenoh sees it, for a clear error: `tls/HOST:PORT` with TLS,
/// `tcp/HOST:PORT` with `--insecure`.
pub fn check_endpoint(flag: &str, endpoint: &str, security: &Security) -> Result<()> {
    let scheme = security.scheme();
    let Some((given, addr)) = endpoint.split_once('/') else {
        bail!("{flag} {endpoint}: expected {scheme}/HOST:PORT, e.g. {scheme}/0.0.0.0:7447");
    };
    if given != scheme {
        let why = match security {
            Security::Tls(_) => "--tls secures the link, so endpoints are tls/HOST:PORT".to_string(),
            Security::Insecure => "plain TCP (--insecure) has tcp/HOST:PORT endpoints; for tls/ give --tls DIR".to_string(),
        };
        bail!("{flag} {endpoint}: {why}");
    }
    let Some((host, port)) = addr.rsplit_once(':') else { bail!("{flag} {endpoint}: no port; expected {scheme}/HOST:PORT") };
    if host.is_empty() || port.parse::<u16>().is_err() {
        bail!("{flag} {endpoint}: expected {scheme}/HOST:PORT with a port in 0..=65535");
    }
    Ok(())
}

/// Opens a session to the learner host at `endpoint`, trying until `deadline` (or `stop`).
#[cfg(feature = "hosts")]
pub fn connect(endpoint: &str, security: &Security, deadline: Instant, stop: &AtomicBool) -> Result<zenoh::Session> {
    use zenoh::Wait;
    let mut said = false;
    loop {
        let cfg = zenoh_config(Side::Actors, endpoint, Duration::from_secs(2), security)?;
        match zenoh::open(cfg).wait() {
            Ok(s) => return Ok(s),
            Err(e) => {
                if Instant::now() >= deadline || stop.load(Ordering::SeqCst) {
                    let hint = match security {
                        Security::Tls(d) => format!(" (with --tls {}: is the learner host up, and did the run's CA sign {}?)", d.display(), d.join("host.pem").display()),
                        Security::Insecure => String::new(),
                    };
                    bail!("cannot reach the learner host at {endpoint}{hint}: {e}");
                }
                if !said {
                    tracing::info!("waiting for the learner host at {endpoint} ({e})");
                    said = true;
                }
                // A learner host that is starting listens within tens of milliseconds, and a
                // refused connection fails at once: retry soon, so that a host started beside
                // its learner host joins within a fraction of a second (issue #28).
                std::thread::sleep(CONNECT_RETRY);
            }
        }
    }
}

/// An actor host's gateway gave up on its learner host: unreachable for longer than
/// `runner.link_lost_timeout_s`. The gateway exits with [`yana_shared::exit::Exit::Unreachable`],
/// and its host stops.
#[derive(Debug, thiserror::Error)]
#[error(
    "the learner host at {endpoint} has been unreachable for {for_s:.0} s (runner.link_lost_timeout_s): this host stops, and what its actors sent that was not acknowledged is lost with it; if the run goes on, the same command rejoins it (last attempt: {last})"
)]
pub struct LinkLost {
    /// Where the learner host was.
    pub endpoint: String,
    /// How long it had been unreachable.
    pub for_s: f64,
    /// What the last attempt to reach it said.
    pub last: String,
}

/// Why a join did not succeed.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// The learner host said no, and why.
    #[error("the learner host refused this host: {0}")]
    Refused(String),
    /// No learner host answered.
    #[error("no learner host answered the join at {endpoint} within {timeout:?} (is `launcher --role learner --listen ...` running there?)")]
    NoAnswer {
        /// Where it was asked.
        endpoint: String,
        /// How long it waited.
        timeout: Duration,
    },
    /// An answer that is not a join reply of this version.
    #[error("the learner host's answer: {0}")]
    Wire(#[from] wire::WireError),
    /// Zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Asks the learner host behind `session` to admit `req`, until it answers or `timeout` has
/// passed. A learner host that is starting may be reachable a moment before it answers joins
/// (its session opens before its join queryable is declared): a query that no one answered
/// is asked again, so an actor host started beside its learner host does not fail at once.
#[cfg(feature = "hosts")]
pub fn join(session: &zenoh::Session, endpoint: &str, req: &JoinRequest, timeout: Duration) -> Result<Grant, JoinError> {
    use zenoh::Wait;
    let deadline = Instant::now() + timeout;
    loop {
        let wait = deadline.saturating_duration_since(Instant::now()).clamp(Duration::from_millis(100), Duration::from_secs(2));
        let replies = session
            .get(JOIN_KEY)
            .payload(wire::encode(req))
            .timeout(wait)
            .wait()
            .map_err(|e| JoinError::Zenoh(e.to_string()))?;
        // The first reply decides (one learner host answers a join; a second join of the same
        // launch is a reconnect, placed the same way).
        if let Ok(reply) = replies.recv() {
            let bytes = match reply.result() {
                Ok(sample) => sample.payload().to_bytes().into_owned(),
                Err(e) => e.payload().to_bytes().into_owned(),
            };
            return match wire::decode_exact::<JoinReply>(&bytes, "join reply")? {
                JoinReply::Accepted(g) => Ok(g),
                JoinReply::Refused(why) => Err(JoinError::Refused(why)),
            };
        }
        if Instant::now() >= deadline {
            return Err(JoinError::NoAnswer { endpoint: endpoint.to_string(), timeout });
        }
        std::thread::sleep(CONNECT_RETRY);
    }
}

/// A name for this host: the kernel's host name, made fit for a key expression.
pub fn default_host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let name: String = raw.trim().chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' { c } else { '-' }).take(64).collect();
    if name.is_empty() { "host".into() } else { name }
}

/// Writes what `grant` gave this host, for the record (and the gateway's rejoin check).
pub fn save_grant(run_dir: &std::path::Path, grant: &Grant, host: &str, endpoint: &str) -> Result<()> {
    #[derive(serde::Serialize)]
    struct Record<'a> {
        run_id: &'a str,
        host: &'a str,
        learner: &'a str,
        first_actor: u32,
        first_incarnation: u32,
    }
    let record = Record { run_id: &grant.run_id, host, learner: endpoint, first_actor: grant.first_actor, first_incarnation: grant.first_incarnation };
    let text = format!("# this host's place in a multi-host run (written by the launcher at join)\n{}", toml::to_string(&record)?);
    let p = yana_shared::run::RunPaths::new(run_dir).grant();
    yana_shared::run::write_atomic(&p, text.as_bytes()).with_context(|| format!("cannot write {}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked_with_a_clear_message() {
        let tls = Security::Tls("/etc/yana/tls".into());
        check_endpoint("--listen", "tcp/0.0.0.0:7447", &Security::Insecure).expect("ok");
        check_endpoint("--connect", "tcp/[::1]:7447", &Security::Insecure).expect("ok");
        check_endpoint("--connect", "tls/10.0.0.1:7447", &tls).expect("ok");
        for bad in ["0.0.0.0:7447", "udp/1.2.3.4:1", "tcp/1.2.3.4", "tcp/:7447", "tcp/h:99999", "tls/1.2.3.4:7447"] {
            let e = check_endpoint("--connect", bad, &Security::Insecure).unwrap_err().to_string();
            assert!(e.starts_with("--connect "), "{e}");
        }
        let e = check_endpoint("--connect", "tcp/10.0.0.1:7447", &tls).unwrap_err().to_string();
        assert!(e.contains("--tls secures the link"), "{e}");
        let e = Security::Tls("/nonexistent/tls".into()).check().unwrap_err().to_string();
        assert!(e.contains("/nonexistent/tls/ca.pem"), "{e}");
    }

    #[test]
    #[cfg(feature = "hosts")]
    fn configs_build_for_both_sides() {
        zenoh_config(Side::Learner, "tcp/127.0.0.1:0", Duration::ZERO, &Security::Insecure).expect("learner");
        zenoh_config(Side::Actors, "tcp/127.0.0.1:7447", Duration::from_secs(1), &Security::Insecure).expect("actors");
        zenoh_config(Side::Actors, "tls/127.0.0.1:7447", Duration::from_secs(1), &Security::Tls("/etc/yana/tls".into())).expect("tls");
        assert_eq!(serde_json_string("a\"b"), "\"a\\\"b\"");
    }

    /// Stdin as a signal leaves it: bytes, a read interrupted by SIGTERM, more bytes, the end.
    #[cfg(feature = "hosts")]
    struct Interrupted(Vec<std::io::Result<usize>>, usize);

    #[cfg(feature = "hosts")]
    impl std::io::Read for Interrupted {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            self.1 += 1;
            if self.0.is_empty() { Ok(0) } else { self.0.remove(0) }
        }
    }

    #[test]
    #[cfg(feature = "hosts")]
    fn a_read_interrupted_by_a_signal_is_not_the_end_of_stdin() {
        use std::io::{Error, ErrorKind};
        let mut input = Interrupted(vec![Ok(3), Err(Error::from(ErrorKind::Interrupted)), Err(Error::from(ErrorKind::Interrupted)), Ok(1)], 0);
        wait_for_eof(&mut input);
        assert_eq!(input.1, 5, "read on through both interruptions to the end");
        let mut broken = Interrupted(vec![Err(Error::from(ErrorKind::BrokenPipe)), Ok(1)], 0);
        wait_for_eof(&mut broken);
        assert_eq!(broken.1, 1, "any other error ends it");
    }
}
