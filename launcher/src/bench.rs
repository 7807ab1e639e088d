//! `launcher bench`: the numbers users choose an actor–learner system by, measured on the
//! machine at hand, each against a baseline run in the same invocation. Prints a table and
//! writes `bench.csv` (`name,value,unit`) and `bench.png`.
//!
//! 1. simulator: robot-steps/s on the calling thread (one core), random actions, and with the
//!    actor's real step (policy inference + exploration);
//! 2. transport: whole-scene transitions/s from 1, 2, 4 publisher processes into a replay
//!    buffer, lossless, zero-copy through iceoryx2; and the same traffic through a Unix domain
//!    socket with bincode, as the baseline; and from one publisher across a Zenoh link on
//!    loopback in the multi-host gateways' frames;
//! 3. learner: TD3 updates/s and ego samples/s at the default batch, achieved GFLOP/s, and
//!    burn's matrix-product rate in the same run;
//! 4. weight broadcast: latency from publishing a version to every actor process having
//!    adopted it (loaded into its policy), 1, 2, 4 actors;
//! 5. end to end: `launcher train --actors 1,2,4` with the rate limiter off for a fixed wall
//!    time: scene steps/s into replay, updates/s, CPU per process, policy lag.
//!
//! Every figure is a median over several runs (or, for latencies, over many versions). The
//! bench never asserts a time; `--quick` only checks that everything runs and is well-formed.

use crate::plot;
use anyhow::{Context, Result, anyhow, bail};
use std::io::{BufReader, BufWriter, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use yana_actor::bench::robot_steps_per_second;
use yana_actor::policy::Policy;
use yana_learner::bench::{matmul_gflops, median, random_scene, td3_update};
use yana_learner::replay::Replay;
use yana_shared::ipc::{self, ActorReport, Control, ReportKind, RunServices, WeightsHeader};
use yana_shared::model::NetConfig;
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;

/// Options of `launcher bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Tiny sizes: checks that every part runs and the output is well-formed (CI).
    #[arg(long)]
    pub quick: bool,
    /// Where `bench.csv` and `bench.png` go.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Seconds of each end-to-end training run.
    #[arg(long)]
    pub e2e_seconds: Option<f64>,
    /// Measure nothing: redraw `bench.png` from the `bench.csv` in `--out`.
    #[arg(long)]
    pub replot: bool,
    /// Only the replay journal's cost: the default configuration (rate limiter on, 2 actors)
    /// with `runner.replay_journal` on and off, interleaved, `--rounds` times each for
    /// `--e2e-seconds` (default 40); prints the medians and the cost in percent.
    #[arg(long)]
    pub journal: bool,
    /// Rounds of `--journal`'s A/B.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
}

/// Arguments of the internal publisher process of the transport bench.
#[derive(Debug, Clone, clap::Args)]
pub struct PublisherArgs {
    /// `shm` (iceoryx2) or `uds` (Unix socket + bincode).
    #[arg(long)]
    pub transport: String,
    /// iceoryx2 run id, or the socket path for `uds`.
    #[arg(long)]
    pub target: String,
    /// This publisher's index.
    #[arg(long)]
    pub actor_id: u32,
    /// Transitions to send.
    #[arg(long)]
    pub count: u64,
    /// Transitions per iceoryx2 sample.
    #[arg(long)]
    pub batch: usize,
}

/// Arguments of the internal actor process of the weights-latency bench.
#[derive(Debug, Clone, clap::Args)]
pub struct WeightsActorArgs {
    /// iceoryx2 run id.
    #[arg(long)]
    pub run_id: String,
    /// This actor's index.
    #[arg(long)]
    pub actor_id: u32,
}

struct Row {
    name: String,
    value: f64,
    unit: &'static str,
}

fn bench_id(tag: &str) -> String {
    format!("bench{tag}{:x}{:x}", std::process::id(), Instant::now().elapsed().subsec_nanos())
}

fn spawn_self(args: &[String]) -> Result<Child> {
    let exe = std::env::current_exe().context("own executable")?;
    Command::new(exe).args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::inherit()).spawn().context("spawn bench process")
}

/// `pubs` publisher processes of the transport bench, each sending `count` transitions.
fn spawn_publishers(transport: &str, target: &str, pubs: usize, count: u64, batch: usize) -> Result<Vec<Child>> {
    (0..pubs)
        .map(|i| {
            spawn_self(&[
                "bench-publisher".into(), "--transport".into(), transport.into(), "--target".into(), target.into(),
                "--actor-id".into(), i.to_string(), "--count".into(), count.to_string(), "--batch".into(), batch.to_string(),
            ])
        })
        .collect()
}

fn wait_all(children: Vec<Child>) -> Result<()> {
    for mut c in children {
        let s = c.wait()?;
        if !s.success() {
            bail!("a bench process failed: {s}");
        }
    }
    Ok(())
}

/// The transition every transport bench sends (its sequence number set per message).
pub fn template() -> SceneTransition {
    random_scene(&mut Rng::new(3), 3)
}

/// The publisher side of the transport bench (a separate process).
pub fn publisher(a: &PublisherArgs) -> Result<()> {
    let mut t = template();
    t.meta.actor_id = a.actor_id;
    match a.transport.as_str() {
        "shm" => {
            ipc::quiet_logs();
            let node = ipc::node(&format!("bench-pub-{}", a.actor_id))?;
            let svc = RunServices::open(&node, &a.target)?;
            let publisher = ipc::transition_publisher(&svc.transitions)?;
            let reports = ipc::report_publisher(&svc.reports)?;
            let progress = ipc::progress_subscriber(&svc.progress)?;
            let wake = ipc::wake_notifier(&svc.wake_learner)?;
            let woken = ipc::wake_listener(&svc.wake_actors)?;
            let id = a.actor_id as usize;
            // The actors' handshake: hello until the receiver says it listens to us; at the
            // end, stay until it has received everything (our segment goes when we exit).
            let wait_for = |done: &dyn Fn(&yana_shared::ipc::Progress) -> bool, hello: bool| -> Result<()> {
                let deadline = Instant::now() + Duration::from_secs(60);
                loop {
                    let mut latest = None;
                    while let Some(p) = progress.receive().map_err(|e| anyhow!("{e:?}"))? {
                        latest = Some(*p);
                    }
                    if latest.as_ref().is_some_and(done) {
                        return Ok(());
                    }
                    if Instant::now() > deadline {
                        bail!("bench publisher {id}: no answer from the receiver");
                    }
                    if hello {
                        reports
                            .send_copy(ActorReport { kind: ReportKind::Hello as u32, actor_id: a.actor_id, ..ActorReport::default() })
                            .map_err(|e| anyhow!("{e:?}"))?;
                        let _ = wake.notify();
                    }
                    let _ = woken.timed_wait(|_| {}, Duration::from_millis(20));
                }
            };
            wait_for(&|p| p.acked[id] == 1, true)?;
            let mut sent = 0u64;
            while sent < a.count {
                let n = (a.count - sent).min(a.batch as u64) as usize;
                let sample = publisher.loan_slice_uninit(n).map_err(|e| anyhow!("loan: {e:?}"))?;
                let base = sent;
                let sample = sample.write_from_fn(|i| {
                    let mut x = t;
                    x.meta.seq = base + i as u64;
                    x
                });
                sample.send().map_err(|e| anyhow!("send: {e:?}"))?;
                sent += n as u64;
                let _ = wake.notify();
            }
            wait_for(&|p| p.received[id] >= sent, false)
        }
        "uds" => {
            let stream = UnixStream::connect(&a.target).with_context(|| format!("connect {}", a.target))?;
            let mut w = BufWriter::with_capacity(1 << 20, stream);
            let cfg = bincode::config::standard();
            let mut buf = vec![0u8; 4096];
            for seq in 0..a.count {
                t.meta.seq = seq;
                let n = bincode::serde::encode_into_slice(t, &mut buf, cfg).map_err(|e| anyhow!("encode: {e}"))?;
                w.write_all(&(n as u32).to_le_bytes())?;
                w.write_all(&buf[..n])?;
            }
            w.flush()?;
            Ok(())
        }
        other => bail!("--transport {other}: expected shm or uds"),
    }
}

/// Transitions/s from `pubs` publisher processes into a replay buffer over iceoryx2; checks
/// that every transition arrived, in order per publisher.
fn shm_transport(pubs: usize, count: u64, batch: usize) -> Result<f64> {
    ipc::quiet_logs();
    let id = bench_id("t");
    let node = ipc::node("bench-sub")?;
    let svc = RunServices::open(&node, &id)?;
    let sub = ipc::transition_subscriber(&svc.transitions)?;
    let reports = ipc::report_subscriber(&svc.reports)?;
    let progress = ipc::progress_publisher(&svc.progress)?;
    let wake = ipc::wake_listener(&svc.wake_learner)?;
    let wake_pubs = ipc::wake_notifier(&svc.wake_actors)?;
    let mut replay = Replay::new(100_000);
    let children = spawn_publishers("shm", &id, pubs, count, batch)?;
    let total = count * pubs as u64;
    let mut state = yana_shared::ipc::Progress::default();
    let mut got = 0u64;
    let mut first: Option<Instant> = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let mut any = false;
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            if let Some(a) = state.acked.get_mut(r.actor_id as usize) {
                *a = 1;
                any = true;
            }
        }
        while let Some(s) = sub.receive().map_err(|e| anyhow!("{e:?}"))? {
            first.get_or_insert_with(Instant::now);
            for t in s.payload() {
                let a = t.meta.actor_id as usize;
                if t.meta.seq != state.received[a] {
                    bail!("publisher {a}: transition {} arrived where {} was due", t.meta.seq, state.received[a]);
                }
                state.received[a] += 1;
                replay.push(*t);
            }
            got += s.payload().len() as u64;
            any = true;
        }
        if any {
            progress.send_copy(state).map_err(|e| anyhow!("{e:?}"))?;
            let _ = wake_pubs.notify();
        }
        if got >= total {
            break;
        }
        if !any {
            if Instant::now() > deadline {
                bail!("transport bench: {got} of {total} transitions after 120 s");
            }
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(10));
        }
    }
    let elapsed = first.map(|f| f.elapsed().as_secs_f64()).unwrap_or(f64::NAN);
    wait_all(children)?;
    Ok(total as f64 / elapsed)
}

/// The same traffic through a Unix domain socket, bincode-encoded, into a replay buffer.
fn uds_transport(pubs: usize, count: u64) -> Result<(f64, f64)> {
    let path = std::env::temp_dir().join(format!("{}.sock", bench_id("u")));
    let listener = UnixListener::bind(&path).with_context(|| format!("bind {}", path.display()))?;
    let children = spawn_publishers("uds", &path.display().to_string(), pubs, count, 1)?;
    let replay = std::sync::Mutex::new(Replay::new(100_000));
    let first = std::sync::Mutex::new(None::<Instant>);
    let bytes = std::sync::atomic::AtomicU64::new(0);
    let result: Result<u64> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..pubs)
            .map(|_| {
                let (stream, _) = listener.accept()?;
                let (replay, first, bytes) = (&replay, &first, &bytes);
                Ok(scope.spawn(move || -> Result<u64> {
                    let mut r = BufReader::with_capacity(1 << 20, stream);
                    let cfg = bincode::config::standard();
                    let mut len = [0u8; 4];
                    let mut buf = vec![0u8; 4096];
                    let mut n = 0u64;
                    let mut next = 0u64;
                    loop {
                        match r.read_exact(&mut len) {
                            Ok(()) => {}
                            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
                            Err(e) => return Err(e.into()),
                        }
                        first.lock().map_err(|_| anyhow!("lock"))?.get_or_insert_with(Instant::now);
                        let l = u32::from_le_bytes(len) as usize;
                        if l > buf.len() {
                            bail!("frame of {l} bytes");
                        }
                        r.read_exact(&mut buf[..l])?;
                        let (t, _): (SceneTransition, usize) = bincode::serde::decode_from_slice(&buf[..l], cfg).map_err(|e| anyhow!("decode: {e}"))?;
                        if t.meta.seq != next {
                            bail!("uds: transition {} arrived where {next} was due", t.meta.seq);
                        }
                        next += 1;
                        replay.lock().map_err(|_| anyhow!("lock"))?.push(t);
                        bytes.fetch_add(l as u64 + 4, std::sync::atomic::Ordering::Relaxed);
                        n += 1;
                    }
                    Ok(n)
                }))
            })
            .collect::<Result<Vec<_>>>()?;
        let mut total = 0;
        for h in handles {
            total += h.join().map_err(|_| anyhow!("reader panicked"))??;
        }
        Ok(total)
    });
    let _ = std::fs::remove_file(&path);
    let got = result?;
    wait_all(children)?;
    if got != count * pubs as u64 {
        bail!("uds: {got} of {} transitions", count * pubs as u64);
    }
    let elapsed = first.into_inner().map_err(|_| anyhow!("lock"))?.map(|f| f.elapsed().as_secs_f64()).unwrap_or(f64::NAN);
    let per = bytes.into_inner() as f64 / got as f64;
    Ok((got as f64 / elapsed, per))
}

/// The actor side of the weights-latency bench (a separate process): adopts every new
/// version into a real policy and reports it.
pub fn weights_actor(a: &WeightsActorArgs) -> Result<()> {
    ipc::quiet_logs();
    let node = ipc::node(&format!("bench-wa-{}", a.actor_id))?;
    let svc = RunServices::open(&node, &a.run_id)?;
    let weights = ipc::weights_subscriber(&svc.weights)?;
    let control = ipc::control_subscriber(&svc.control)?;
    let reports = ipc::report_publisher(&svc.reports)?;
    let wake_learner = ipc::wake_notifier(&svc.wake_learner)?;
    let wake = ipc::wake_listener(&svc.wake_actors)?;
    let mut policy = Policy::new(NetConfig { edge_embedder: true });
    let report = |v: u64| -> Result<()> {
        reports
            .send_copy(ActorReport { kind: ReportKind::Heartbeat as u32, actor_id: a.actor_id, policy_version: v, ..ActorReport::default() })
            .map_err(|e| anyhow!("{e:?}"))?;
        let _ = wake_learner.notify();
        Ok(())
    };
    let mut hello = Instant::now() - Duration::from_secs(1);
    loop {
        if control.receive().map_err(|e| anyhow!("{e:?}"))?.is_some_and(|c| c.stop != 0) || node.wait(Duration::ZERO).is_err() {
            return Ok(());
        }
        let mut newest: Option<(u64, Vec<u8>)> = None;
        while let Some(s) = weights.receive().map_err(|e| anyhow!("{e:?}"))? {
            if s.user_header().version > policy.version() {
                newest = Some((s.user_header().version, s.payload().to_vec()));
            }
        }
        if let Some((v, bytes)) = newest {
            policy.load(v, &bytes)?;
            report(v)?;
        } else if policy.version() == 0 && hello.elapsed() > Duration::from_millis(50) {
            report(0)?;
            hello = Instant::now();
        }
        let _ = wake.timed_wait(|_| {}, Duration::from_millis(20));
    }
}

/// Milliseconds from publishing each of `versions` weight versions to all `actors` processes
/// having adopted it.
fn weights_latency(actors: usize, versions: u64) -> Result<Vec<f64>> {
    ipc::quiet_logs();
    let id = bench_id("w");
    let node = ipc::node("bench-learner")?;
    let svc = RunServices::open(&node, &id)?;
    let publisher = ipc::weights_publisher(&svc.weights)?;
    let reports = ipc::report_subscriber(&svc.reports)?;
    let control = ipc::control_publisher(&svc.control)?;
    let wake_actors = ipc::wake_notifier(&svc.wake_actors)?;
    let wake = ipc::wake_listener(&svc.wake_learner)?;
    let bytes = NetConfig { edge_embedder: true }.init_actor(&burn::tensor::Device::flex()).to_bytes().map_err(|e| anyhow!("{e}"))?;
    let children = (0..actors)
        .map(|i| spawn_self(&["bench-weights-actor".into(), "--run-id".into(), id.clone(), "--actor-id".into(), i.to_string()]))
        .collect::<Result<Vec<_>>>()?;
    let mut seen = vec![0u64; actors];
    let drain = |seen: &mut Vec<u64>| -> Result<()> {
        while let Some(r) = reports.receive().map_err(|e| anyhow!("{e:?}"))? {
            if let Some(s) = seen.get_mut(r.actor_id as usize) {
                *s = (*s).max(r.policy_version + 1);
            }
        }
        Ok(())
    };
    let deadline = Instant::now() + Duration::from_secs(60);
    while seen.iter().any(|&s| s == 0) {
        drain(&mut seen)?;
        if Instant::now() > deadline {
            bail!("weights bench: actors did not come up");
        }
        let _ = wake.timed_wait(|_| {}, Duration::from_millis(20));
    }
    let mut lat = Vec::new();
    for v in 1..=versions {
        let mut s = publisher.loan_slice_uninit(bytes.len()).map_err(|e| anyhow!("{e:?}"))?;
        *s.user_header_mut() = WeightsHeader { version: v, epoch: 0, edge_embedder: 1, updates: 0 };
        let t0 = Instant::now();
        s.write_from_slice(&bytes).send().map_err(|e| anyhow!("{e:?}"))?;
        let _ = wake_actors.notify();
        while seen.iter().any(|&s| s < v + 1) {
            drain(&mut seen)?;
            if t0.elapsed() > Duration::from_secs(10) {
                bail!("weights bench: version {v} not adopted within 10 s");
            }
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(5));
        }
        lat.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let _ = control.send_copy(Control { stop: 1, reason: 1 });
    let _ = wake_actors.notify();
    wait_all(children)?;
    Ok(lat)
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// CPU seconds (user + system) a process has used so far.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn children_of(pid: u32) -> Vec<(u32, String)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    text.split_whitespace()
        .filter_map(|c| c.parse::<u32>().ok())
        .map(|c| {
            let cmd = std::fs::read(format!("/proc/{c}/cmdline")).unwrap_or_default();
            let args: Vec<String> = cmd.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
            let role = match args.get(1).map(String::as_str) {
                Some("actor") => format!("actor-{}", args.iter().position(|a| a == "--actor-id").and_then(|i| args.get(i + 1)).cloned().unwrap_or_default()),
                Some(r) => r.to_string(),
                None => "?".into(),
            };
            (c, role)
        })
        .collect()
}

struct E2e {
    steps_per_s: f64,
    updates_per_s: f64,
    policy_lag: f64,
    cpu: Vec<(String, f64)>,
}

/// A training run with the rate limiter off for `seconds`, then SIGINT. With `ingest_only`
/// the learner receives into replay but never updates (`rate.learning_starts` out of reach):
/// the actors' and the transport's own scaling, with the learner not the limit.
fn e2e(actors: usize, seconds: f64, ingest_only: bool) -> Result<E2e> {
    let mut sets = vec!["rate.enabled=false"];
    if ingest_only {
        sets.push("rate.learning_starts=1000000000");
    }
    e2e_with(actors, seconds, ingest_only, &sets)
}

/// A training run with `--set` of each of `sets` for `seconds` (after a warm-up), then SIGINT.
fn e2e_with(actors: usize, seconds: f64, ingest_only: bool, sets: &[&str]) -> Result<E2e> {
    let dir = std::env::temp_dir().join(bench_id("e"));
    let exe = std::env::current_exe()?;
    let mut child = Command::new(exe)
        .args(["train", "--actors", &actors.to_string(), "--steps", "1000000000", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(["--set", "train.steps_per_epoch=1000000000", "--set", "runner.metrics_every=20"])
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    let warm = (seconds * 0.25).max(1.0);
    std::thread::sleep(Duration::from_secs_f64(warm));
    let procs = children_of(child.id());
    let before: Vec<Option<f64>> = procs.iter().map(|(p, _)| cpu_seconds(*p)).collect();
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let span = t0.elapsed().as_secs_f64();
    let cpu = procs
        .iter()
        .zip(&before)
        .filter_map(|((p, role), b)| Some((role.clone(), (cpu_seconds(*p)? - (*b)?) / span)))
        .collect();
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let status = child.wait()?;
    if !status.success() {
        bail!("e2e run with {actors} actors failed ({status}); see {}", dir.join("logs").display());
    }
    let text = std::fs::read_to_string(dir.join("metrics.csv")).context("e2e metrics")?;
    let mut rows: Vec<(f64, String, f64)> = Vec::new();
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() == 5 {
            if let (Ok(t), Ok(v)) = (f[0].parse(), f[4].parse()) {
                rows.push((t, f[3].to_string(), v));
            }
        }
    }
    let series = |name: &str| -> Vec<f64> { rows.iter().filter(|r| r.1 == name && r.0 >= warm).map(|r| r.2).collect() };
    let pick = |name: &str| -> f64 {
        let s = series(name);
        if s.is_empty() { f64::NAN } else { median(s) }
    };
    let steps_per_s = if ingest_only {
        // No updates, so no per-update metrics: the scene-step counter of the per-episode rows,
        // from the first after the warm-up to the last before the stop.
        let eps: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .filter_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f.len() == 5 && f[3] == "charts/episodic_return").then(|| Some((f[0].parse().ok()?, f[1].parse().ok()?)))?
            })
            .filter(|(t, _)| *t >= warm)
            .collect();
        match (eps.first(), eps.last()) {
            (Some(a), Some(b)) if b.0 > a.0 => (b.1 - a.1) / (b.0 - a.0),
            // Too short a run for two episodes in the window (quick mode): the whole run.
            _ => {
                let last = rows.iter().rfind(|r| r.1 == "counts/received");
                last.map(|r| r.2 / r.0.max(1e-9)).unwrap_or(f64::NAN)
            }
        }
    } else {
        pick("charts/SPS")
    };
    let out = E2e { steps_per_s, updates_per_s: pick("charts/updates_per_s"), policy_lag: pick("charts/policy_lag"), cpu };
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| c.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()))
        .unwrap_or_else(|| "unknown".into())
}

/// Runs every bench and writes the table, CSV and plot.
pub fn run(a: &BenchArgs) -> Result<()> {
    if a.replot {
        return plot_scaling(&a.out.join("bench.csv"), &a.out.join("bench.png"));
    }
    if a.journal {
        return journal_cost(a);
    }
    let q = a.quick;
    let runs = if q { 1 } else { 5 };
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut rows: Vec<Row> = Vec::new();
    let push = |rows: &mut Vec<Row>, name: String, value: f64, unit: &'static str| {
        eprintln!("  {name:<44} {value:>14.1} {unit}");
        rows.push(Row { name, value, unit });
    };
    eprintln!("bench on {} ({cores} cores){}", cpu_model(), if q { ", quick mode" } else { "" });

    eprintln!("1. simulator, one thread");
    for robots in [1usize, 3, 8] {
        let steps = if q { 500 } else { 50_000 };
        let v = median((0..runs).map(|r| robot_steps_per_second(robots, steps, 42 + r as u64, false)).collect());
        push(&mut rows, format!("sim_robot_steps_per_s_{robots}robots"), v, "robot-steps/s");
        let isteps = if q { 20 } else { 1_000 };
        let v = median((0..runs).map(|r| robot_steps_per_second(robots, isteps, 42 + r as u64, true)).collect());
        push(&mut rows, format!("actor_robot_steps_per_s_{robots}robots"), v, "robot-steps/s");
    }

    eprintln!("2. transport, lossless, into a replay buffer");
    let bytes = std::mem::size_of::<SceneTransition>() as f64;
    push(&mut rows, "transport_bytes_per_transition".into(), bytes, "bytes");
    let count = if q { 2_000 } else { 1_000_000 };
    let batch = yana_shared::ipc::MAX_TRANSITION_BATCH;
    let mut shm1 = f64::NAN;
    let mut uds1 = f64::NAN;
    for pubs in [1usize, 2, 4] {
        let per = count / pubs as u64;
        let shm = median((0..runs.min(3)).map(|_| shm_transport(pubs, per, batch)).collect::<Result<Vec<_>>>()?);
        let uds: Vec<(f64, f64)> = (0..runs.min(3)).map(|_| uds_transport(pubs, per)).collect::<Result<Vec<_>>>()?;
        let uds_bytes = uds[0].1;
        let uds = median(uds.into_iter().map(|u| u.0).collect());
        if pubs == 1 {
            (shm1, uds1) = (shm, uds);
            push(&mut rows, "socket_bytes_per_transition".into(), uds_bytes, "bytes");
        }
        push(&mut rows, format!("transport_transitions_per_s_{pubs}pub"), shm, "transitions/s");
        push(&mut rows, format!("transport_gb_per_s_{pubs}pub"), shm * bytes / 1e9, "GB/s");
        push(&mut rows, format!("socket_transitions_per_s_{pubs}pub"), uds, "transitions/s");
    }
    push(&mut rows, "transport_vs_socket_ratio_1pub".into(), shm1 / uds1, "x");
    // Between hosts: the gateways' frames over Zenoh, loopback TCP, one publisher process.
    let zcount = if q { 2_000 } else { 200_000 };
    let z: Vec<(f64, f64)> = (0..runs.min(3)).map(|_| crate::gateway::bench::transport(zcount)).collect::<Result<Vec<_>>>()?;
    push(&mut rows, "zenoh_bytes_per_transition".into(), z[0].1, "bytes");
    let z = median(z.into_iter().map(|z| z.0).collect());
    push(&mut rows, "zenoh_transitions_per_s_1pub".into(), z, "transitions/s");
    push(&mut rows, "zenoh_mb_per_s_1pub".into(), z * bytes / 1e6, "MB/s");
    push(&mut rows, "transport_vs_zenoh_ratio_1pub".into(), shm1 / z, "x");

    eprintln!("3. learner");
    let r = td3_update(3, 60, runs, if q { 3 } else { 100 });
    push(&mut rows, "learner_updates_per_s".into(), r.updates_per_s(), "updates/s");
    push(&mut rows, "learner_ego_samples_per_s".into(), r.samples_per_s(), "ego samples/s");
    push(&mut rows, "learner_gflops".into(), r.gflops(), "GFLOP/s");
    let mm = matmul_gflops(&burn::tensor::Device::flex(), if q { 128 } else { 1024 }, runs);
    push(&mut rows, "matmul_gflops".into(), mm, "GFLOP/s");

    eprintln!("4. weight broadcast");
    for actors in [1usize, 2, 4] {
        let lat = weights_latency(actors, if q { 3 } else { 100 })?;
        if actors == 1 {
            push(&mut rows, "weights_latency_ms_p50".into(), percentile(lat.clone(), 0.5), "ms");
            push(&mut rows, "weights_latency_ms_p99".into(), percentile(lat.clone(), 0.99), "ms");
        }
        push(&mut rows, format!("weights_latency_ms_p50_{actors}actors"), percentile(lat.clone(), 0.5), "ms");
        push(&mut rows, format!("weights_latency_ms_p99_{actors}actors"), percentile(lat, 0.99), "ms");
    }

    eprintln!("5. end to end, rate limiter off ({cores} cores: learner, evaluator and actors share them)");
    let secs = a.e2e_seconds.unwrap_or(if q { 3.0 } else { 20.0 });
    for actors in [1usize, 2, 4] {
        let e = e2e(actors, secs, false)?;
        push(&mut rows, format!("e2e_scene_steps_per_s_actors_{actors}"), e.steps_per_s, "scene steps/s");
        push(&mut rows, format!("e2e_updates_per_s_actors_{actors}"), e.updates_per_s, "updates/s");
        push(&mut rows, format!("e2e_policy_lag_actors_{actors}"), e.policy_lag, "versions");
        for (role, c) in &e.cpu {
            push(&mut rows, format!("e2e_cpu_{role}_actors_{actors}"), c * 100.0, "% of a core");
        }
    }
    for actors in [1usize, 2] {
        let e = e2e(actors, secs, true)?;
        push(&mut rows, format!("e2e_ingest_only_scene_steps_per_s_actors_{actors}"), e.steps_per_s, "scene steps/s");
        for (role, c) in &e.cpu {
            push(&mut rows, format!("e2e_ingest_only_cpu_{role}_actors_{actors}"), c * 100.0, "% of a core");
        }
    }
    push(&mut rows, "cores".into(), cores as f64, "cores");

    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let mut csv = String::from("name,value,unit\n");
    for r in &rows {
        csv += &format!("{},{},{}\n", r.name, r.value, r.unit);
    }
    let csv_path = a.out.join("bench.csv");
    yana_shared::run::write_atomic(&csv_path, csv.as_bytes()).with_context(|| format!("cannot write {}", csv_path.display()))?;
    let png = a.out.join("bench.png");
    plot_scaling(&csv_path, &png)?;
    println!("| name | value | unit |\n|---|---|---|");
    for r in &rows {
        println!("| {} | {:.3} | {} |", r.name, r.value, r.unit);
    }
    eprintln!("bench: {} figures in {} and {}", rows.len(), csv_path.display(), png.display());
    Ok(())
}

/// The replay journal's cost in a real run: the default configuration (rate limiter on, 2
/// actors, evaluator), journal on and off interleaved; a table of the medians.
fn journal_cost(a: &BenchArgs) -> Result<()> {
    let secs = a.e2e_seconds.unwrap_or(40.0);
    let (mut on, mut off) = (Vec::new(), Vec::new());
    eprintln!("journal A/B: {} rounds of {secs} s each way, rate limiter on, 2 actors, on {}", a.rounds, cpu_model());
    for round in 0..a.rounds.max(1) {
        for journal in [true, false] {
            let set = format!("runner.replay_journal={journal}");
            let e = e2e_with(2, secs, false, &[&set])?;
            eprintln!("  round {round}: journal {:<5} {:>7.1} updates/s {:>7.1} scene steps/s", journal, e.updates_per_s, e.steps_per_s);
            if journal { on.push(e) } else { off.push(e) }
        }
    }
    // The journal's own work, in this process: append 3-robot scenes and commit every 8 (what
    // arrives in one 50 ms commit interval at about 150 steps/s), beside one TD3 update.
    let jdir = std::env::temp_dir().join(bench_id("j"));
    let mut rng = Rng::new(7);
    let scenes: Vec<SceneTransition> = (0..4096).map(|_| random_scene(&mut rng, 3)).collect();
    let per_transition_us = median(
        (0..5)
            .map(|_| {
                let _ = std::fs::remove_dir_all(&jdir);
                let mut j = yana_learner::journal::Journal::open(&jdir, 0).expect("journal");
                let t0 = Instant::now();
                for (k, t) in scenes.iter().enumerate() {
                    j.append(t);
                    if k % 8 == 7 {
                        j.commit().expect("commit");
                    }
                }
                t0.elapsed().as_secs_f64() * 1e6 / scenes.len() as f64
            })
            .collect(),
    );
    let _ = std::fs::remove_dir_all(&jdir);
    let update_ms = td3_update(3, 60, 3, 20).ms_per_update;
    let med = |v: &[E2e], f: fn(&E2e) -> f64| median(v.iter().map(f).collect());
    let (u_on, u_off) = (med(&on, |e| e.updates_per_s), med(&off, |e| e.updates_per_s));
    let (s_on, s_off) = (med(&on, |e| e.steps_per_s), med(&off, |e| e.steps_per_s));
    println!("| name | value | unit |\n|---|---|---|");
    println!("| e2e_rate_limited_updates_per_s_journal_on | {u_on:.1} | updates/s |");
    println!("| e2e_rate_limited_updates_per_s_journal_off | {u_off:.1} | updates/s |");
    println!("| e2e_rate_limited_scene_steps_per_s_journal_on | {s_on:.1} | scene steps/s |");
    println!("| e2e_rate_limited_scene_steps_per_s_journal_off | {s_off:.1} | scene steps/s |");
    println!("| journal_cost_updates | {:.2} | % |", 100.0 * (1.0 - u_on / u_off));
    // Each round's pair ran back to back: the median of their ratios is the least noisy figure
    // on a machine whose speed drifts.
    let paired = median(on.iter().zip(&off).map(|(a, b)| a.updates_per_s / b.updates_per_s).collect());
    println!("| journal_cost_updates_paired_median | {:.2} | % |", 100.0 * (1.0 - paired));
    println!("| journal_append_commit_us_per_transition | {per_transition_us:.1} | µs (of which the sync is most) |");
    println!("| td3_update_ms | {update_ms:.2} | ms (one update per transition at ratio 1) |");
    println!("| journal_share_of_learner_time | {:.2} | % |", 100.0 * per_transition_us / (per_transition_us + 1e3 * update_ms));
    Ok(())
}

/// Checks a bench CSV: the stable names are there, every value finite and non-negative.
pub fn check_csv(path: &Path) -> Result<()> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some("name,value,unit") {
        bail!("{}: header is not name,value,unit", path.display());
    }
    let mut names = std::collections::HashSet::new();
    for (i, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let v: f64 = f.get(1).and_then(|v| v.parse().ok()).ok_or_else(|| anyhow!("{}: line {}: no value", path.display(), i + 2))?;
        if f.len() != 3 || !v.is_finite() || v < 0.0 {
            bail!("{}: line {}: {l:?} is not name,finite value,unit", path.display(), i + 2);
        }
        names.insert(f[0].to_string());
    }
    for n in [
        "sim_robot_steps_per_s_3robots", "actor_robot_steps_per_s_3robots", "transport_transitions_per_s_1pub",
        "socket_transitions_per_s_1pub", "zenoh_transitions_per_s_1pub", "learner_ego_samples_per_s", "learner_gflops", "matmul_gflops",
        "weights_latency_ms_p50", "weights_latency_ms_p99", "e2e_scene_steps_per_s_actors_1", "e2e_scene_steps_per_s_actors_2",
    ] {
        if !names.contains(n) {
            bail!("{}: figure {n} is missing", path.display());
        }
    }
    Ok(())
}

/// `bench.png`: end-to-end speed-up over one actor, from a bench CSV. x = actors (1, 2, 4),
/// y = 0 to 2.5 with grid lines every 0.25; grey: ideal (y = x); blue: scene steps/s while
/// training; green: scene steps/s with the learner only ingesting; red: learner updates/s.
pub fn plot_scaling(csv: &Path, png: &Path) -> Result<()> {
    let text = std::fs::read_to_string(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let get = |name: &str| -> Option<f64> {
        text.lines().find_map(|l| l.strip_prefix(&format!("{name},"))?.split(',').next()?.parse().ok())
    };
    let speedup = |prefix: &str, actors: &[usize]| -> Vec<(f64, f64)> {
        let base = get(&format!("{prefix}1"));
        actors
            .iter()
            .filter_map(|&n| Some((n as f64, get(&format!("{prefix}{n}"))? / base?)))
            .collect()
    };
    let series = [
        ([160, 160, 160], vec![(1.0, 1.0), (2.0, 2.0), (2.5, 2.5)]),
        (plot::ROBOT_COLOURS[2], speedup("e2e_scene_steps_per_s_actors_", &[1, 2, 4])),
        (plot::ROBOT_COLOURS[1], speedup("e2e_ingest_only_scene_steps_per_s_actors_", &[1, 2])),
        (plot::ROBOT_COLOURS[0], speedup("e2e_updates_per_s_actors_", &[1, 2, 4])),
    ];
    plot::line_chart(png, &series, 0.0, 2.5).with_context(|| format!("cannot write {}", png.display()))
}
