//! Transport: whole-scene transitions/s from 1, 2, 4 publisher processes into a replay buffer,
//! lossless and zero-copy through iceoryx2; beside it, the baselines: the same traffic through
//! a Unix domain socket with bincode, and from one publisher across a Zenoh link on loopback in
//! the multi-host gateways' frames (`crate::gateway::bench`).

use super::{Table, bench_id, median, spawn_self, wait_all};
use anyhow::{Context, Result, anyhow, bail};
use std::io::{BufReader, BufWriter, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::Child;
use std::time::{Duration, Instant};
use yana_learner::bench::random_scene;
use yana_learner::replay::Replay;
use yana_shared::ipc::{self, ActorReport, ReportKind, RunServices};
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;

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

/// The transition every transport bench sends (its sequence number set per message).
pub fn template() -> SceneTransition {
    random_scene(&mut Rng::new(3), 3)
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
            let mut buf = vec![0u8; 2 * std::mem::size_of::<SceneTransition>()];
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
                    let mut buf = vec![0u8; 2 * std::mem::size_of::<SceneTransition>()];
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

/// Section 2 of the bench: iceoryx2 against the socket and Zenoh baselines.
pub(super) fn rows(t: &mut Table, quick: bool, runs: usize) -> Result<()> {
    eprintln!("2. transport, lossless, into a replay buffer");
    let bytes = std::mem::size_of::<SceneTransition>() as f64;
    t.push("transport_bytes_per_transition", bytes, "bytes");
    let count = if quick { 2_000 } else { 1_000_000 };
    let batch = ipc::MAX_TRANSITION_BATCH;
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
            t.push("socket_bytes_per_transition", uds_bytes, "bytes");
        }
        t.push(format!("transport_transitions_per_s_{pubs}pub"), shm, "transitions/s");
        t.push(format!("transport_gb_per_s_{pubs}pub"), shm * bytes / 1e9, "GB/s");
        t.push(format!("socket_transitions_per_s_{pubs}pub"), uds, "transitions/s");
    }
    t.push("transport_vs_socket_ratio_1pub", shm1 / uds1, "x");
    // Between hosts: the gateways' frames over Zenoh, loopback TCP, one publisher process
    // (a launcher built without the `hosts` feature has no Zenoh: no such rows).
    if !cfg!(feature = "hosts") {
        tracing::info!("no Zenoh rows: this launcher was built without the `hosts` feature");
        return Ok(());
    }
    let zcount = if quick { 2_000 } else { 200_000 };
    let z: Vec<(f64, f64)> = (0..runs.min(3)).map(|_| crate::gateway::bench::transport(zcount)).collect::<Result<Vec<_>>>()?;
    t.push("zenoh_bytes_per_transition", z[0].1, "bytes");
    let z = median(z.into_iter().map(|z| z.0).collect());
    t.push("zenoh_transitions_per_s_1pub", z, "transitions/s");
    t.push("zenoh_mb_per_s_1pub", z * bytes / 1e6, "MB/s");
    t.push("transport_vs_zenoh_ratio_1pub", shm1 / z, "x");
    Ok(())
}
