//! The Zenoh link's share of `launcher bench`: whole-scene transitions/s from a publisher
//! process to this one over Zenoh on loopback TCP, in the gateways' own frames
//! ([`wire::Up::Transitions`] of up to [`wire::MAX_FRAME_TRANSITIONS`], bincode), decoded
//! and pushed into a replay buffer, every transition checked to arrive once and in order.
//! What it leaves out of a real two-host run: iceoryx2 on both ends (measured by the
//! shared-memory transport bench beside it) and a real network.

use super::wire::{self, Keys, MAX_FRAME_TRANSITIONS, Up};
use super::{Side, zenoh_config};
use anyhow::{Context, Result, anyhow, bail};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use yana_learner::replay::Replay;
use yana_shared::state::SceneTransition;
use zenoh::Wait;
use zenoh::qos::CongestionControl;

/// Arguments of the internal publisher process of the Zenoh bench.
#[derive(Debug, Clone, clap::Args)]
pub struct ZenohPublisherArgs {
    /// The receiver's endpoint.
    #[arg(long)]
    pub endpoint: String,
    /// Transitions to send.
    #[arg(long)]
    pub count: u64,
}

const RUN: &str = "bench";

/// The publisher process: connects, waits until the receiver's subscriber matches, sends.
pub fn publisher(a: &ZenohPublisherArgs, template: SceneTransition) -> Result<()> {
    let session = zenoh::open(zenoh_config(Side::Actors, &a.endpoint, Duration::from_secs(10), &super::Security::Insecure)?).wait().map_err(|e| anyhow!("connect {}: {e}", a.endpoint))?;
    let key = Keys::new(RUN).up("pub");
    let publisher = session.declare_publisher(key).congestion_control(CongestionControl::Block).wait().map_err(|e| anyhow!("{e}"))?;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !publisher.matching_status().wait().map_err(|e| anyhow!("{e}"))?.matching() {
        if Instant::now() > deadline {
            bail!("zenoh bench publisher: no subscriber matched within 30 s");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut sent = 0u64;
    while sent < a.count {
        let n = (a.count - sent).min(MAX_FRAME_TRANSITIONS as u64);
        let batch: Vec<SceneTransition> = (0..n)
            .map(|i| {
                let mut t = template;
                t.meta.seq = sent + i;
                t
            })
            .collect();
        publisher.put(wire::encode(&Up::Transitions(batch))).wait().map_err(|e| anyhow!("put: {e}"))?;
        sent += n;
    }
    // Stay until the receiver has it all (it closes the link when done).
    let deadline = Instant::now() + Duration::from_secs(60);
    while publisher.matching_status().wait().map_err(|e| anyhow!("{e}"))?.matching() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// Transitions/s and wire bytes per transition over Zenoh on loopback, `count` transitions.
pub fn transport(count: u64) -> Result<(f64, f64)> {
    let port = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).context("find a free port")?.port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let session = zenoh::open(zenoh_config(Side::Learner, &endpoint, Duration::ZERO, &super::Security::Insecure)?).wait().map_err(|e| anyhow!("listen {endpoint}: {e}"))?;
    let sub = session.declare_subscriber(Keys::new(RUN).up_all()).wait().map_err(|e| anyhow!("{e}"))?;
    let exe = std::env::current_exe().context("own executable")?;
    let mut child = Command::new(exe)
        .args(["bench-zenoh-publisher", "--endpoint", &endpoint, "--count", &count.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .context("spawn zenoh bench publisher")?;
    let mut replay = Replay::new(100_000);
    let (mut got, mut bytes) = (0u64, 0u64);
    // Timed from the first frame's arrival: what came in it is not counted.
    let mut first: Option<(Instant, u64)> = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    while got < count {
        if Instant::now() > deadline {
            let _ = child.kill();
            bail!("zenoh bench: {got} of {count} transitions after 120 s");
        }
        let Some(sample) = sub.recv_timeout(Duration::from_millis(100)).map_err(|e| anyhow!("{e}"))? else { continue };
        let frame = sample.payload().to_bytes();
        bytes += frame.len() as u64;
        let Up::Transitions(ts) = wire::decode_exact::<Up>(&frame, "up")? else { bail!("zenoh bench: a frame without transitions") };
        first.get_or_insert((Instant::now(), ts.len() as u64));
        for t in ts {
            if t.meta.seq != got {
                bail!("zenoh bench: transition {} arrived where {got} was due", t.meta.seq);
            }
            replay.push(t);
            got += 1;
        }
    }
    let (t0, untimed) = first.context("zenoh bench: nothing arrived")?;
    let rate = (count - untimed) as f64 / t0.elapsed().as_secs_f64();
    drop(sub);
    let _ = session.close().wait();
    let status = child.wait()?;
    if !status.success() {
        bail!("zenoh bench publisher failed: {status}");
    }
    Ok((rate, bytes as f64 / count as f64))
}
