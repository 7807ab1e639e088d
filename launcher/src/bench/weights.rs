//! Weight broadcast: milliseconds from the learner publishing a version to every actor process
//! having adopted it (loaded into its policy), with 1, 2 and 4 actor processes.

use super::{Table, bench_id, percentile, spawn_self, wait_all};
use anyhow::{Result, anyhow, bail};
use std::time::{Duration, Instant};
use yana_actor::policy::Policy;
use yana_shared::ipc::{self, ActorReport, Control, ReportKind, RunServices, StopReason, WeightsHeader};
use yana_shared::model::NetConfig;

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
    let mut policy = Policy::new(NetConfig::new(true));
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
        // As the actor does: the newest sample, adopted straight from shared memory.
        let mut newest = None;
        while let Some(s) = weights.receive().map_err(|e| anyhow!("{e:?}"))? {
            if s.user_header().version > policy.version() {
                newest = Some((s.user_header().version, s));
            }
        }
        if let Some((v, sample)) = newest {
            policy.load(v, sample.payload())?;
            drop(sample);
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
    // The format the learner broadcasts: flat f32 weights (shared/src/flat_weights.rs).
    let bytes = yana_shared::flat_weights::encode_actor(&NetConfig::new(true).init_actor(&burn::tensor::Device::flex()));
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
        // Drain, then judge, then wait: judging before the drain (a `while` over the stale
        // counts) slept one more wait after the last report had come, which is what the
        // 12 ms of earlier sessions measured (three 4 ms kernel ticks of that wait's timeout).
        loop {
            drain(&mut seen)?;
            if seen.iter().all(|&s| s > v) {
                break;
            }
            if t0.elapsed() > Duration::from_secs(10) {
                bail!("weights bench: version {v} not adopted within 10 s");
            }
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(5));
        }
        lat.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let _ = control.send_copy(Control::stop(StopReason::Finished));
    let _ = wake_actors.notify();
    wait_all(children)?;
    Ok(lat)
}

/// Section 4 of the bench.
pub(super) fn rows(t: &mut Table, quick: bool) -> Result<()> {
    eprintln!("4. weight broadcast");
    for actors in [1usize, 2, 4] {
        let lat = weights_latency(actors, if quick { 3 } else { 100 })?;
        if actors == 1 {
            t.push("weights_latency_ms_p50", percentile(lat.clone(), 0.5), "ms");
            t.push("weights_latency_ms_p99", percentile(lat.clone(), 0.99), "ms");
        }
        t.push(format!("weights_latency_ms_p50_{actors}actors"), percentile(lat.clone(), 0.5), "ms");
        t.push(format!("weights_latency_ms_p99_{actors}actors"), percentile(lat, 0.99), "ms");
    }
    Ok(())
}
