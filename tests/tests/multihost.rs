//! Two hosts on one machine that share nothing but a network: each runs in its own network
//! namespace (a veth pair between them) and its own mount namespace with private
//! `/dev/shm` and `/tmp/iceoryx2`, so that data can cross only over Zenoh, through the
//! gateways. Needs root (CI runs as root) and iproute2 (`deploy/setup.sh` installs it).
//! Every host a test starts is stopped when the test ends, however it ends ([`HostProc`]).
//!
//! `YANA_RELINK_REPEAT=N` runs the reconnect drill N times in a row (issue #46 asks for 20).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};
use yana_tests::{exclusive, read_csv, root_or_skip, temp_dir};

/// A pair of network namespaces joined by a veth pair: `10.77.N.1` (learner host) and
/// `10.77.N.2` (actor host). Removed on drop.
struct Net {
    learner: String,
    actors: String,
    actor_if: String,
    learner_ip: String,
}

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("ip runs (install iproute2)");
    assert!(out.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr));
}

impl Net {
    /// Two namespaces linked by a veth pair, or `None` (with a message: the test is skipped)
    /// where this process is not root, which network namespaces need.
    fn new() -> Option<Self> {
        static N: AtomicU32 = AtomicU32::new(0);
        if !root_or_skip("the multi-host tests (network namespaces)") {
            return None;
        }
        let n = N.fetch_add(1, Ordering::SeqCst);
        let tag = format!("{}{n}", std::process::id() % 100_000);
        let net = Net { learner: format!("yl{tag}"), actors: format!("ya{tag}"), actor_if: format!("va{tag}"), learner_ip: format!("10.77.{n}.1") };
        let lif = format!("vl{tag}");
        ip(&["netns", "add", &net.learner]);
        ip(&["netns", "add", &net.actors]);
        ip(&["link", "add", &lif, "type", "veth", "peer", "name", &net.actor_if]);
        ip(&["link", "set", &lif, "netns", &net.learner]);
        ip(&["link", "set", &net.actor_if, "netns", &net.actors]);
        ip(&["-n", &net.learner, "addr", "add", &format!("{}/24", net.learner_ip), "dev", &lif]);
        ip(&["-n", &net.actors, "addr", "add", &format!("10.77.{n}.2/24"), "dev", &net.actor_if]);
        for (ns, dev) in [(&net.learner, &lif), (&net.actors, &net.actor_if)] {
            ip(&["-n", ns, "link", "set", dev, "up"]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        Some(net)
    }

    /// Takes the actor host's link down or up.
    fn link(&self, up: bool) {
        ip(&["-n", &self.actors, "link", "set", &self.actor_if, if up { "up" } else { "down" }]);
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for ns in [&self.learner, &self.actors] {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// A host's launcher, in a process group of its own with everything it started: dropped
/// (the test passed, failed or panicked), the whole group is stopped, SIGTERM first (a clean
/// stop), SIGKILL for what is left after [`HostProc::GRACE`]. A failed test used to leave
/// its actor host running, waiting for a learner host that was long gone (issue #46).
struct HostProc(Child);

impl HostProc {
    const GRACE: Duration = Duration::from_secs(10);

    fn try_wait(&mut self) -> Option<std::process::ExitStatus> {
        self.0.try_wait().expect("wait")
    }

    fn signal_group(&self, signal: &str) {
        let _ = Command::new("kill").args([signal, "--", &format!("-{}", self.0.id())]).stderr(Stdio::null()).status();
    }
}

impl Drop for HostProc {
    fn drop(&mut self) {
        if self.try_wait().is_none() {
            self.signal_group("-TERM");
            let deadline = Instant::now() + Self::GRACE;
            while self.try_wait().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        // The group's members outlive its leader (the shell) when it is killed: end them all.
        self.signal_group("-KILL");
        let _ = self.0.wait();
    }
}

/// The launcher in namespace `ns` with private shared memory; what iceoryx2 left behind there
/// when it exited is listed in `leftovers`.
fn launcher_in(ns: &str, leftovers: &Path, log: &Path, args: &[&str]) -> HostProc {
    launcher_in_env(ns, leftovers, log, args, &[])
}

fn launcher_in_env(ns: &str, leftovers: &Path, log: &Path, args: &[&str], env: &[(&str, &str)]) -> HostProc {
    std::fs::create_dir_all("/tmp/iceoryx2").expect("mount point");
    // The shell outlasts a SIGTERM to the group (`trap :`; the launcher, which stops cleanly
    // on it, does not inherit a handler), so that the launcher's status and what it left
    // behind are still reported.
    let script = format!(
        "trap : TERM INT; mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2 && \"$0\" \"$@\"; rc=$?; \
         find /dev/shm /tmp/iceoryx2 -type f ! -name '*.global_mgmt' > '{}'; exit $rc",
        leftovers.display()
    );
    let log = std::fs::File::create(log).expect("log");
    Command::new("ip")
        .args(["netns", "exec", ns, "unshare", "-m", "sh", "-c", &script, env!("CARGO_BIN_EXE_yana-test-launcher")])
        .args(args)
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(log.try_clone().expect("log"))
        .stderr(log)
        .process_group(0)
        .spawn()
        .map(HostProc)
        .expect("ip netns exec runs")
}

/// Waits for a host to exit; past `limit` the test fails (and the host is stopped with it).
fn wait(child: &mut HostProc, limit: Duration, what: &str, log: &Path) -> std::process::ExitStatus {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(s) = child.try_wait() {
            return s;
        }
        if Instant::now() > deadline {
            panic!("{what} did not finish within {limit:?}:\n{}", read(log));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

/// Waits until `path` exists and `pred` holds for its text.
fn wait_for(path: &Path, limit: Duration, pred: impl Fn(&str) -> bool) -> bool {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if pred(&read(path)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

const SMALL: [&str; 12] = [
    "--set", "train.steps_per_epoch=400",
    "--set", "runner.eval_episodes=1",
    "--set", "runner.select_episodes=4",
    "--set", "runner.end_check=false",
    "--set", "runner.weights_every=20",
    "--set", "rate.tolerance_steps=600",
];

struct Hosts {
    dir: PathBuf,
    learner_dir: PathBuf,
    actor_dir: PathBuf,
}

fn dirs(tag: &str) -> Hosts {
    let dir = temp_dir(tag);
    Hosts { learner_dir: dir.join("learner"), actor_dir: dir.join("actors"), dir }
}

#[test]
fn actors_on_another_host_train_over_zenoh_and_every_transition_crosses() {
    let _lock = exclusive();
    let Some(net) = Net::new() else { return };
    let d = dirs("multihost");
    // Mutual TLS: certificates of the run's CA for both hosts, and one of another CA.
    let certs = d.dir.join("certs");
    let make = |dir: &Path, hosts: &[&str]| {
        let out = Command::new("bash").arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/make-certs.sh")).arg(dir).args(hosts).output().expect("make-certs runs");
        assert!(out.status.success(), "make-certs: {}", String::from_utf8_lossy(&out.stderr));
    };
    make(&certs, &["learner", "hostb", "stranger"]);
    make(&d.dir.join("rogue"), &["rogue"]);
    let tls = |h: &str| certs.join(h).display().to_string();
    let (tls_learner, tls_hostb, tls_stranger) = (tls("learner"), tls("hostb"), tls("stranger"));
    let tls_rogue = d.dir.join("rogue/rogue").display().to_string();
    let listen = format!("tls/{}:7447", net.learner_ip);
    let (llog, alog, blog) = (d.dir.join("learner.log"), d.dir.join("actors.log"), d.dir.join("stranger.log"));
    let mut args = vec!["--role", "learner", "--listen", &listen, "--tls", &tls_learner, "--actors", "1", "--steps", "1600", "--quiet", "--run-dir"];
    let ld = d.learner_dir.display().to_string();
    args.push(&ld);
    args.extend(SMALL);
    // The learner host's gateway drops every 5th frame of transitions, as a breaking link
    // would: the actor host must send them again.
    let mut learner = launcher_in_env(&net.learner, &d.dir.join("learner.left"), &llog, &args, &[("YANA_FAULT_DROP_FRAMES", "5")]);

    // A host that asks for another run is refused, with the reason, and stops.
    let mut stranger = launcher_in(
        &net.actors,
        &d.dir.join("stranger.left"),
        &blog,
        &["--role", "actors", "--connect", &listen, "--tls", &tls_stranger, "--run", "not-this-run", "--actors", "1", "--quiet"],
    );
    let status = wait(&mut stranger, Duration::from_secs(90), "the refused host", &blog);
    assert!(!status.success(), "a host of another run was let in:\n{}", read(&blog));
    assert!(read(&blog).contains("refused this host") && read(&blog).contains("not run not-this-run"), "{}", read(&blog));
    let ad = d.actor_dir.display().to_string();
    let mut actors = launcher_in(
        &net.actors,
        &d.dir.join("actors.left"),
        &alog,
        &["--role", "actors", "--connect", &listen, "--tls", &tls_hostb, "--actors", "2", "--host", "hostb", "--quiet", "--run-dir", &ad],
    );
    // While the run goes on: a host whose certificate another CA signed never gets a
    // session, TLS refuses it.
    let rlog = d.dir.join("rogue.log");
    let mut rogue = launcher_in(
        &net.actors,
        &d.dir.join("rogue.left"),
        &rlog,
        &["--role", "actors", "--connect", &listen, "--tls", &tls_rogue, "--actors", "1", "--connect-timeout", "5", "--quiet"],
    );
    // Nor does one that speaks plain TCP to a TLS endpoint.
    let plain = format!("tcp/{}:7447", net.learner_ip);
    let plog = d.dir.join("plain.log");
    let mut plain_host = launcher_in(&net.actors, &d.dir.join("plain.left"), &plog, &["--role", "actors", "--connect", &plain, "--insecure", "--actors", "1", "--connect-timeout", "5", "--quiet"]);
    let status = wait(&mut rogue, Duration::from_secs(90), "the host with a foreign certificate", &rlog);
    assert!(!status.success() && read(&rlog).contains("cannot reach the learner host") && read(&rlog).contains("did the run's CA sign"), "a host with a foreign certificate:\n{}", read(&rlog));
    let status = wait(&mut plain_host, Duration::from_secs(90), "the plain-TCP host", &plog);
    assert!(!status.success() && read(&plog).contains("cannot reach the learner host"), "a plain-TCP host:\n{}", read(&plog));

    let ls = wait(&mut learner, Duration::from_secs(240), "the learner host", &llog);
    assert!(ls.success(), "learner host failed:\n{}", read(&llog));
    let as_ = wait(&mut actors, Duration::from_secs(90), "the actor host", &alog);
    assert!(as_.success(), "actor host failed:\n{}\n{}", read(&alog), read(&d.actor_dir.join("logs/gateway.log")));

    let dropped = read(&d.learner_dir.join("logs/gateway.log")).matches("dropped transitions frame").count();
    let gw = read(&d.actor_dir.join("logs/gateway.log"));
    assert!(dropped > 0 && gw.contains("unacknowledged transition(s) again"), "no frame was dropped and sent again ({dropped} dropped):\n{gw}");

    // Every transition of every actor, local and remote, arrived once (the drops were made
    // good by resends, and copies were not counted twice); the remote actors got
    // their indices from the join and adopted weights newer than the first.
    let counts = read_csv(&d.learner_dir.join("counts.csv"));
    let ids: Vec<&str> = counts.iter().map(|r| r["actor"].as_str()).collect();
    assert_eq!(ids, ["0", "1", "2"], "{counts:?}");
    for row in &counts {
        let (sent, received): (u64, u64) = (row["sent"].parse().expect("sent"), row["received"].parse().expect("received"));
        assert!(sent > 0, "actor {} sent nothing: {counts:?}", row["actor"]);
        assert_eq!(sent, received, "actor {} lost transitions: {counts:?}", row["actor"]);
        assert!(row["newest_policy_version"].parse::<u64>().expect("version") > 1, "actor {} kept the first weights: {counts:?}", row["actor"]);
    }
    let remote: u64 = counts[1..].iter().map(|r| r["received"].parse::<u64>().expect("received")).sum();
    assert!(remote > 0);
    assert!(read(&d.learner_dir.join("logs/gateway.log")).contains("host hostb joined with 2 actor(s): indices 1..3"));
    let grant = read(&d.actor_dir.join("grant.toml"));
    assert!(grant.contains("first_actor = 1"), "{grant}");
    // The actor host ran the learner host's configuration, with its own actor count.
    let cfg = read(&d.actor_dir.join("config.toml"));
    assert!(cfg.contains("steps_per_epoch = 400") && cfg.contains("actors = 2"), "{cfg}");
    // Neither host left shared memory behind.
    for left in ["learner.left", "actors.left", "stranger.left", "rogue.left", "plain.left"] {
        assert_eq!(read(&d.dir.join(left)).trim(), "", "{left}: iceoryx2 files left behind");
    }
    std::fs::remove_dir_all(&d.dir).ok();
}

/// A run whose learner host has no actors of its own (everything it trains on crosses the
/// link) and an actor host with 2 actors, started and trained until the first epoch closed.
struct RemoteRun {
    // Fields drop in order: the hosts stop before their network goes.
    learner: HostProc,
    actors: HostProc,
    net: Net,
    d: Hosts,
    llog: PathBuf,
    alog: PathBuf,
}

impl RemoteRun {
    fn start(tag: &str) -> Option<Self> {
        Self::start_with(tag, 2400, &[])
    }

    /// A run of `steps` scene steps, with more `--set`s for the learner host (the actor host
    /// takes its configuration from the learner host).
    fn start_with(tag: &str, steps: u32, sets: &[&str]) -> Option<Self> {
        let net = Net::new()?;
        let d = dirs(tag);
        let listen = format!("tcp/{}:7447", net.learner_ip);
        let (llog, alog) = (d.dir.join("learner.log"), d.dir.join("actors.log"));
        let ld = d.learner_dir.display().to_string();
        let steps = steps.to_string();
        let mut args = vec!["--role", "learner", "--listen", &listen, "--insecure", "--actors", "0", "--steps", &steps, "--quiet", "--run-dir", &ld];
        args.extend(SMALL);
        for set in sets {
            args.extend(["--set", set]);
        }
        let learner = launcher_in(&net.learner, &d.dir.join("learner.left"), &llog, &args);
        let ad = d.actor_dir.display().to_string();
        let host_args = ["--role", "actors", "--connect", &listen, "--insecure", "--actors", "2", "--host", "hostb", "--quiet", "--run-dir", &ad];
        let actors = launcher_in(&net.actors, &d.dir.join("actors.left"), &alog, &host_args);
        let run = Self { learner, actors, net, d, llog, alog };
        let metrics = run.d.learner_dir.join("metrics.csv");
        assert!(
            wait_for(&metrics, Duration::from_secs(120), |m| m.contains("charts/epoch")),
            "no epoch closed:\n{}\n{}",
            read(&run.llog),
            read(&run.d.actor_dir.join("logs/gateway.log"))
        );
        Some(run)
    }

    /// Waits for both hosts to finish successfully; the learner host's counts.csv.
    fn finish(&mut self) -> Vec<std::collections::HashMap<String, String>> {
        let ls = wait(&mut self.learner, Duration::from_secs(240), "the learner host", &self.llog);
        assert!(ls.success(), "learner host failed:\n{}", read(&self.llog));
        let as_ = wait(&mut self.actors, Duration::from_secs(90), "the actor host", &self.alog);
        assert!(as_.success(), "actor host failed:\n{}", read(&self.alog));
        for left in ["learner.left", "actors.left"] {
            assert_eq!(read(&self.d.dir.join(left)).trim(), "", "{left}: iceoryx2 files left behind");
        }
        read_csv(&self.d.learner_dir.join("counts.csv"))
    }
}

/// The lease after which both ends of a broken link drop the session (the gateway's
/// `LEASE_MS`).
const LEASE: Duration = Duration::from_secs(4);

impl RemoteRun {
    /// Cuts the actor host's link for `hold` at least, and until both ends have noticed (each
    /// after its lease), then restores it and waits until the actor host is trading again.
    fn cut(&self, hold: Duration, nth: usize) {
        let t = Instant::now();
        self.net.link(false);
        let gw_log = self.d.actor_dir.join("logs/gateway.log");
        let lgw_log = self.d.learner_dir.join("logs/gateway.log");
        let noticed = |log: &Path, what: &str| wait_for(log, Duration::from_secs(60), |t| t.matches(what).count() >= nth);
        assert!(noticed(&gw_log, "lost the learner host"), "cut {nth}: the actor host never noticed:\n{}", read(&gw_log));
        assert!(noticed(&lgw_log, "host hostb left or lost its link"), "cut {nth}: the learner host never noticed:\n{}", read(&lgw_log));
        std::thread::sleep(hold.saturating_sub(t.elapsed()));
        self.net.link(true);
        let back = Instant::now();
        // However long the cut, the host trades again within seconds of the link.
        assert!(
            wait_for(&gw_log, Duration::from_secs(20), |t| t.matches("the learner host is back").count() >= nth),
            "cut {nth} ({:.0} s): the link came back and the actor host did not:\n{}\n{}",
            t.elapsed().as_secs_f64(), read(&gw_log), read(&lgw_log)
        );
        eprintln!("cut {nth}: {:.1} s down, trading again {:.1} s after the link came back", back.duration_since(t).as_secs_f64(), back.elapsed().as_secs_f64());
    }
}

/// The reconnect drill: two cuts in one run, the first just past the lease, the second three
/// leases long; the run reaches its budget and nothing sent is lost.
fn relink_drill(round: u32) {
    let Some(mut run) = RemoteRun::start_with(&format!("relink{round}"), 4800, &[]) else { return };
    run.cut(Duration::ZERO, 1);
    run.cut(3 * LEASE, 2);
    let counts = run.finish();
    let gw = read(&run.d.actor_dir.join("logs/gateway.log"));
    // The run reached its budget, and nothing acknowledged or sent was lost: what the broken
    // link dropped was sent again, and the copies were not counted twice.
    assert_eq!(counts.len(), 2, "{counts:?}");
    let mut total = 0;
    for row in &counts {
        let (sent, received): (u64, u64) = (row["sent"].parse().expect("sent"), row["received"].parse().expect("received"));
        assert_eq!(sent, received, "actor {} lost transitions across the reconnects: {counts:?}\n{gw}", row["actor"]);
        total += received;
    }
    assert!(total >= 4800, "{total} transitions for a 4800-step budget");
    std::fs::remove_dir_all(&run.d.dir).ok();
}

#[test]
fn an_actor_host_that_loses_its_link_reconnects_and_the_run_completes() {
    let _lock = exclusive();
    let rounds: u32 = std::env::var("YANA_RELINK_REPEAT").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    for round in 0..rounds {
        let t = Instant::now();
        relink_drill(round);
        eprintln!("relink drill {} of {rounds} passed in {:.1} s", round + 1, t.elapsed().as_secs_f64());
    }
}

#[test]
fn a_host_whose_link_never_comes_back_is_named_and_both_hosts_stop_after_the_link_timeout() {
    let _lock = exclusive();
    let limit = 12;
    let sets = ["runner.progress_timeout_s=3".to_string(), format!("runner.link_lost_timeout_s={limit}")];
    let Some(mut run) = RemoteRun::start_with("nolink", 48_000, &sets.iter().map(String::as_str).collect::<Vec<_>>()) else { return };
    let t = Instant::now();
    run.net.link(false);
    // The actor host gives up on its learner host, says so, and exits non-zero.
    let status = wait(&mut run.actors, Duration::from_secs(90), "the actor host without its learner host", &run.alog);
    let (alog, gw) = (read(&run.alog), read(&run.d.actor_dir.join("logs/gateway.log")));
    assert_eq!(status.code(), Some(1), "{alog}\n{gw}");
    assert!(alog.contains("has been unreachable for") && alog.contains("runner.link_lost_timeout_s"), "{alog}");
    assert!(t.elapsed() >= Duration::from_secs(limit), "gave up after {:?}, before its {limit} s", t.elapsed());
    // The learner host, whose every step came from that host, names it as what the run waits
    // for (nothing of its own to restart), then stops too, its checkpoint kept.
    let status = wait(&mut run.learner, Duration::from_secs(120), "the learner host without its actor host", &run.llog);
    let llog = read(&run.llog);
    assert_eq!(status.code(), Some(1), "{llog}");
    assert!(llog.contains("the run waits for actor host hostb (lost its link") && llog.contains("nothing here to restart"), "{llog}");
    assert!(!llog.contains("restarting the actors"), "{llog}");
    assert!(llog.contains("the run stands still without actor host hostb") && llog.contains("--resume"), "{llog}");
    let links = read(&run.d.learner_dir.join("links.toml"));
    assert!(links.contains("name = \"hostb\"") && links.contains("sessions = []"), "{links}");
    for left in ["learner.left", "actors.left"] {
        assert_eq!(read(&run.d.dir.join(left)).trim(), "", "{left}: iceoryx2 files left behind");
    }
    std::fs::remove_dir_all(&run.d.dir).ok();
}

/// An actor host stopped (Ctrl-C, `scancel`) while its link is down: its actors' goodbyes,
/// said while the gateway had no session, wait for the next one and cross when the link comes
/// back, so the learner host knows those actors are done and what each sent: stopped next, it
/// does not wait out the goodbye timeout (20 s), and its counts are the goodbyes' (each sent
/// transition arrived). Before, a report said without a session was dropped: the CI run of
/// 2026-12-24 stopped 29.8 s after `scancel` when a link flapped as the job stopped.
#[test]
fn goodbyes_said_while_the_link_is_down_cross_when_it_comes_back() {
    let _lock = exclusive();
    let Some(mut run) = RemoteRun::start_with("goodbye", 48_000, &[]) else { return };
    let gw_log = run.d.actor_dir.join("logs/gateway.log");
    run.net.link(false);
    assert!(wait_for(&gw_log, Duration::from_secs(60), |t| t.contains("lost the learner host")), "never noticed the cut:\n{}", read(&gw_log));
    // Every process of the host at once, as scancel and Ctrl-C do; the actors say goodbye
    // and wait up to 5 s for the learner's count; the link comes back within that.
    run.actors.signal_group("-TERM");
    std::thread::sleep(Duration::from_secs(1));
    run.net.link(true);
    let status = wait(&mut run.actors, Duration::from_secs(60), "the actor host", &run.alog);
    assert_eq!(status.code(), Some(130), "{}\n{}", read(&run.alog), read(&gw_log));
    let t = Instant::now();
    run.learner.signal_group("-TERM");
    let status = wait(&mut run.learner, Duration::from_secs(60), "the learner host", &run.llog);
    let took = t.elapsed();
    assert_eq!(status.code(), Some(130), "{}", read(&run.llog));
    assert!(took < Duration::from_secs(12), "the learner host took {took:?} to stop: it waited for goodbyes\n{}\n{}", read(&run.llog), read(&gw_log));
    let counts = read_csv(&run.d.learner_dir.join("counts.csv"));
    assert_eq!(counts.len(), 2, "{counts:?}");
    for row in &counts {
        assert_eq!(row["sent"], row["received"], "actor {}: the goodbye's count did not arrive: {counts:?}\n{}", row["actor"], read(&gw_log));
        assert_eq!(row["lost"], "0", "{counts:?}");
    }
    eprintln!("learner host stopped {:.1} s after SIGTERM; {counts:?}", took.as_secs_f64());
    for left in ["learner.left", "actors.left"] {
        assert_eq!(read(&run.d.dir.join(left)).trim(), "", "{left}: iceoryx2 files left behind");
    }
    std::fs::remove_dir_all(&run.d.dir).ok();
}

#[test]
fn host_role_flags_are_checked_with_clear_errors() {
    let refused = |args: &[&str], needle: &str| {
        let t = Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher")).args(args).output().expect("launcher runs");
        let log = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?} must fail:\n{log}");
        assert!(log.contains(needle) && !log.contains("panicked"), "{args:?}: expected {needle:?} in:\n{log}");
        t.elapsed()
    };
    refused(&["--role", "actors"], "needs --connect");
    refused(&["--role", "learner"], "needs --listen");
    refused(&["--connect", "10.0.0.1:7447"], "--connect 10.0.0.1:7447: expected tcp/HOST:PORT");
    refused(&["--listen", "tcp/0.0.0.0:77777"], "--listen tcp/0.0.0.0:77777");
    refused(&["--connect", "tcp/10.0.0.1:7447", "--steps", "5"], "belong on the learner host");
    refused(&["--listen", "tcp/0.0.0.0:7447", "--host", "b"], "are for actor hosts");
    refused(&["--host", "b"], "add --connect");
    refused(&["--connect", "tcp/10.0.0.1:7447", "--host", "a/b"], "--host \"a/b\"");
    // Plain TCP only when asked for; TLS needs its certificates and tls/ endpoints.
    refused(&["--connect", "tcp/10.0.0.1:7447"], "needs --tls DIR");
    refused(&["--connect", "tls/10.0.0.1:7447", "--tls", "/nonexistent/tls"], "/nonexistent/tls/ca.pem");
    refused(&["--connect", "tcp/10.0.0.1:7447", "--tls", "/nonexistent/tls"], "--tls secures the link");
    refused(&["--tls", "/nonexistent/tls"], "go with --listen");
    // Nobody listens there: a clear error once the timeout has passed, not a hang.
    let took = refused(&["--connect", "tcp/127.0.0.1:1", "--insecure", "--connect-timeout", "2"], "cannot reach the learner host at tcp/127.0.0.1:1");
    assert!(took < Duration::from_secs(30), "{took:?}");
}

/// The pid of a process whose command line contains every one of `parts`.
fn find_process(parts: &[&str]) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.flatten().filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok()).find(|p| {
        std::fs::read(format!("/proc/{p}/cmdline"))
            .map(|c| {
                let c = String::from_utf8_lossy(&c).replace('\0', " ");
                parts.iter().all(|x| c.contains(x))
            })
            .unwrap_or(false)
    })
}

#[test]
fn an_actor_hosts_gateway_killed_mid_run_is_restarted_with_its_actors_and_the_run_completes() {
    let _lock = exclusive();
    let Some(mut run) = RemoteRun::start("gwkill") else { return };
    // The actor host's gateway (its pid is global: only the network and mounts are private).
    let ad = run.d.actor_dir.display().to_string();
    let gateway = find_process(&["gateway", "--side actors", &ad]).expect("the actor host's gateway runs");
    assert!(Command::new("kill").args(["-KILL", &gateway.to_string()]).status().expect("kill").success());
    let counts = run.finish();
    let log = read(&run.alog);
    assert!(log.contains("gateway exited with signal: 9") && log.contains("restarting this host's actors"), "{log}");
    // Both actors came back as new incarnations, and the run reached its budget on them.
    assert_eq!(counts.len(), 2, "{counts:?}");
    let mut total = 0;
    for row in &counts {
        assert_eq!(row["incarnation"], "65537", "{counts:?}");
        total += row["received"].parse::<u64>().expect("received");
    }
    assert!(total >= 2400, "{total} transitions for a 2400-step budget: {counts:?}");
    std::fs::remove_dir_all(&run.d.dir).ok();
}

/// SIGTERM to one thread of process `pid` (tgkill(2)): a signal to the process lands on
/// whichever thread the kernel picks, usually the main one; this reaches each in turn.
#[allow(unsafe_code)]
fn signal_thread(pid: u32, tid: u32) -> bool {
    // SAFETY: a raw syscall with integer arguments; it touches no memory of this process.
    unsafe { libc::syscall(libc::SYS_tgkill, pid as libc::c_long, tid as libc::c_long, libc::SIGTERM as libc::c_long) == 0 }
}

fn threads(pid: u32) -> Vec<(u32, String)> {
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return Vec::new() };
    dir.flatten()
        .filter_map(|e| {
            let tid = e.file_name().to_str()?.parse::<u32>().ok()?;
            let name = std::fs::read_to_string(e.path().join("comm")).unwrap_or_default().trim().to_string();
            Some((tid, name))
        })
        .collect()
}

#[test]
fn a_sigterm_on_any_thread_of_either_gateway_is_outlasted_and_the_run_completes() {
    let _lock = exclusive();
    let Some(mut run) = RemoteRun::start("gwsignal") else { return };
    // A gateway outlasts SIGINT/SIGTERM (`scancel` and Ctrl-C signal every process of a host;
    // its launcher stops it last). Each thread of both gateways gets one, its stdin reader
    // among them, which once took the interrupted read for the launcher closing its stdin.
    let (ld, ad) = (run.d.learner_dir.display().to_string(), run.d.actor_dir.display().to_string());
    let mut signalled = Vec::new();
    for (side, dir) in [("learner", &ld), ("actors", &ad)] {
        let pid = find_process(&["gateway", &format!("--side {side}"), dir]).unwrap_or_else(|| panic!("the {side} side's gateway runs"));
        let all = threads(pid);
        assert!(all.iter().any(|(_, n)| n == "gateway-stdin"), "{side}: no stdin thread among {all:?}");
        for (tid, name) in all {
            if signal_thread(pid, tid) {
                signalled.push(format!("{side}/{name}"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let counts = run.finish();
    let lgw = read(&run.d.learner_dir.join("logs/gateway.log"));
    assert_eq!(lgw.matches("listening on").count(), 1, "the learner host's gateway started again:\n{lgw}");
    for log in [&run.llog, &run.alog] {
        let text = read(log);
        assert!(!text.contains("exited with") && !text.contains("gateway restarted"), "a process left early:\n{text}");
    }
    assert_eq!(counts.len(), 2, "{counts:?}");
    for row in &counts {
        assert_eq!(row["incarnation"], "65536", "an actor was restarted: {counts:?}");
        assert_eq!(row["sent"], row["received"], "{counts:?}");
        assert_eq!(row["lost"], "0", "{counts:?}");
    }
    eprintln!("{} threads signalled ({}); {counts:?}", signalled.len(), signalled.join(" "));
    std::fs::remove_dir_all(&run.d.dir).ok();
}

