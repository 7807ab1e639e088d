//! `launcher bench --observation`: what the imperfect world (`[observation]`) costs, each
//! beside the exact world in the same run: the simulator's robot-steps/s (realistic noise with
//! shared and with perceived edges), a transition's bytes (the shared-memory slot, and the
//! compact encoding the journal, the replay file and the Zenoh wire use, with and without the
//! robots' views), and the learner's update with the actor on observed inputs against the
//! paper's (interleaved, on 2 threads). Writes `bench-observation.csv`.

use super::{BenchArgs, Table, median};
use anyhow::{Context, Result};
use yana_learner::bench::{random_observed_scene, random_scene, td3_update_of};
use yana_learner::transition_codec::encoded_len;
use yana_shared::rng::Rng;
use yana_shared::state::{SceneTransition, StrangerKind, StrangerRecord};

/// A transition of 3 robots among 2 machines and 6 walkers, with or without views (each
/// robot believing in the 2 others and the 8 strangers).
fn shared_space(observed: bool) -> SceneTransition {
    let mut rng = Rng::new(7);
    let mut t = if observed { random_observed_scene(&mut rng, 3) } else { random_scene(&mut rng, 3) };
    t.meta.n_strangers = 8;
    for (j, s) in t.strangers.iter_mut().chain(t.next_strangers.iter_mut()).enumerate() {
        let kind = if j % 8 < 2 { StrangerKind::Machinery } else { StrangerKind::Walker };
        *s = StrangerRecord { x: j as f32 * 0.3, y: 1.0, kind: kind as u32, ..StrangerRecord::default() };
    }
    if observed {
        let strangers: Vec<_> = t.strangers[..8].iter().map(|s| (s.as_agent(), s.edge_kind())).collect();
        for v in t.views.views[..3].iter_mut().chain(t.views.next_views[..3].iter_mut()) {
            let mut others: Vec<_> = v.others().collect();
            others.extend_from_slice(&strangers);
            v.set_others(others.iter().map(|(r, k)| (r, *k)));
        }
    }
    t
}

/// `launcher bench --observation`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let (q, runs) = (a.quick, if a.quick { 1 } else { 5 });
    let mut t = Table::default();
    eprintln!("the imperfect world's costs, each beside the exact world's");
    super::sim::imperfect_rows(&mut t, q, runs.min(3));
    t.push("transition_slot_bytes", std::mem::size_of::<SceneTransition>() as f64, "bytes");
    for (name, observed) in [("exact", false), ("observed", true)] {
        t.push(format!("transition_encoded_bytes_3robots_2machinery_6walkers_{name}"), encoded_len(&shared_space(observed)) as f64, "bytes");
    }
    // The update on 2 threads, plain and with the actor on observed inputs, interleaved.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().context("a rayon pool")?;
    let per_run = if q { 3 } else { 100 };
    let (mut plain, mut observed, mut build) = (Vec::new(), Vec::new(), [Vec::new(), Vec::new()]);
    for _ in 0..runs {
        let p = pool.install(|| td3_update_of(3, 60, 1, per_run, false));
        let o = pool.install(|| td3_update_of(3, 60, 1, per_run, true));
        plain.push(p.samples_per_s());
        observed.push(o.samples_per_s());
        build[0].push(p.build_us);
        build[1].push(o.build_us);
    }
    let (plain, observed) = (median(plain), median(observed));
    t.push("learner_ego_samples_per_s_2thread_exact", plain, "ego samples/s");
    t.push("learner_ego_samples_per_s_2thread_observed", observed, "ego samples/s");
    t.push("learner_observed_over_exact", observed / plain, "x");
    let [b0, b1] = build;
    t.push("learner_batch_build_us_exact", median(b0), "us");
    t.push("learner_batch_build_us_observed", median(b1), "us");
    t.push("cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64, "cores");
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let csv = a.out.join("bench-observation.csv");
    t.write_csv(&csv)?;
    eprintln!("{}", csv.display());
    Ok(())
}
