//! `launcher bench --variants`: what a network variant costs the learner, beside the paper's
//! network in the same run: the TD3 update's ego samples/s with the edge embedder aggregating
//! by max and by attention (`td3.edge_attention`), interleaved run by run, on 2 threads, at
//! the paper's batch (60 scenes) of 3 and of 6 robots. Writes `bench-variants.csv`.

use super::{BenchArgs, Table, median};
use anyhow::{Context, Result};
use yana_learner::bench::td3_update_for;
use yana_shared::model::NetConfig;

/// `launcher bench --variants`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let (runs, per_run) = if a.quick { (1, 3) } else { (5, 60) };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().context("a rayon pool")?;
    let mut t = Table::default();
    eprintln!("the learner's update by network variant, each beside the paper's in the same run");
    let nets = [("max", NetConfig::new(true)), ("attention", NetConfig::with_edges(false, false, true))];
    for robots in [3, 6] {
        let mut rates = [Vec::new(), Vec::new()];
        for _ in 0..runs {
            for (r, (_, net)) in rates.iter_mut().zip(nets) {
                r.push(pool.install(|| td3_update_for(robots, 60, 1, per_run, false, net)).samples_per_s());
            }
        }
        let [max, attention] = rates.map(median);
        for ((name, _), v) in nets.iter().zip([max, attention]) {
            t.push(format!("learner_ego_samples_per_s_2thread_{robots}robots_{name}"), v, "ego samples/s");
        }
        t.push(format!("learner_attention_over_max_{robots}robots"), attention / max, "x");
    }
    t.push("cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64, "cores");
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let csv = a.out.join("bench-variants.csv");
    t.write_csv(&csv)?;
    eprintln!("{}", csv.display());
    Ok(())
}
