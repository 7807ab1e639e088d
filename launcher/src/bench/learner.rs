//! Learner: TD3 updates/s and ego samples/s at the default batch (60 scenes of 3 robots), the
//! GFLOP/s they reach, and burn's own matrix-product rate in the same run as the ceiling; then
//! per thread count the hand-derived update beside burn's autodiff update (its baseline; only
//! in a launcher built with `--features reference`).

use super::Table;
use yana_learner::bench::{matmul_gflops, td3_update};

/// Section 3 of the bench.
pub(super) fn rows(t: &mut Table, quick: bool, runs: usize) {
    eprintln!("3. learner");
    let r = td3_update(3, 60, runs, if quick { 3 } else { 100 });
    t.push("learner_updates_per_s", r.updates_per_s(), "updates/s");
    t.push("learner_ego_samples_per_s", r.samples_per_s(), "ego samples/s");
    t.push("learner_gflops", r.gflops(), "GFLOP/s");
    let mm = matmul_gflops(&burn::tensor::Device::flex(), if quick { 128 } else { 1024 }, runs);
    t.push("matmul_gflops", mm, "GFLOP/s");
    // The hand-derived update beside burn's autodiff one, interleaved, on 1 and 2 threads;
    // the matrix product at the update's shape; weight adoption.
    for (name, value, unit) in yana_learner::bench::learner_rows(quick) {
        t.push(name, value, unit);
    }
}
