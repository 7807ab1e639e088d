//! Throughput of full TD3 updates at the paper's batch: 60 scenes × 3 robots = 180 ego samples.
//!
//! `cargo bench -p yana-learner --bench td3_update` prints, for rayon pools of 1 and 2 threads
//! (`YANA_BENCH_THREADS=1,2`), the learner's hand-derived update and the burn autodiff update it
//! replaced, interleaved in one run: ms/update, ego samples/s, achieved GFLOP/s and their
//! ratio (median of the rounds' ratios); then the matrix-product rates at the update's main
//! shape (the `gemm` crate directly on one thread, and burn's `matmul`) and burn's 512² and
//! 1024² rates, in the same run; then the time to adopt published weights into an inference
//! actor (burnpack record and flat weights). `YANA_BENCH_ROBOTS`, `YANA_BENCH_SCENES`, `YANA_BENCH_RUNS`
//! (rounds, default 5) and `YANA_BENCH_UPDATES` (per run, default 100) change the sizes.
//! `launcher bench` reports the same figures (`yana_learner::bench::learner_rows`).

use burn::tensor::Device;
use yana_learner::bench::{compare_paths, matmul_at_shape, matmul_gflops, weight_adoption_ms};

fn env(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    let robots = env("YANA_BENCH_ROBOTS", 3);
    let scenes = env("YANA_BENCH_SCENES", 60);
    let runs = env("YANA_BENCH_RUNS", 5);
    let per_run = env("YANA_BENCH_UPDATES", 100);
    let threads: Vec<usize> = std::env::var("YANA_BENCH_THREADS")
        .unwrap_or_else(|_| "1,2".into())
        .split(',')
        .filter_map(|t| t.trim().parse().ok())
        .collect();
    println!("TD3 update bench: {scenes} scenes x {robots} robots, median of {runs} interleaved rounds of {per_run} updates per path");
    println!("| threads | path | ms/update | updates/s | ego samples/s | GFLOP/s (update) | speed-up over burn |");
    println!("|---|---|---|---|---|---|---|");
    for &t in &threads {
        let r = compare_paths(t, robots, scenes, runs, per_run);
        for (name, u, x) in [("burn autodiff (reference)", r.burn, 1.0), ("hand-derived (learner)", r.dense, r.speedup)] {
            println!("| {t} | {name} | {:.2} | {:.1} | {:.0} | {:.1} | {x:.2}x |", u.ms_per_update, u.updates_per_s(), u.samples_per_s(), u.gflops());
        }
        eprintln!("({} ego samples per update, {:.2} MFLOP per ego sample, batch build {:.0} µs)", r.dense.samples, r.dense.flop_per_update / r.dense.samples as f64 / 1e6, r.dense.build_us);
    }
    let (direct, burn) = matmul_at_shape(180, 480, 300, runs.max(3));
    let device = Device::flex();
    let (mm_512, mm_1024) = (matmul_gflops(&device, 512, runs), matmul_gflops(&device, 1024, runs));
    println!();
    println!("| matmul [180,480]x[480,300] gemm, 1 thread | same, burn | burn 512² | burn 1024² |");
    println!("|---|---|---|---|");
    println!("| {direct:.1} GFLOP/s | {burn:.1} GFLOP/s | {mm_512:.1} GFLOP/s | {mm_1024:.1} GFLOP/s |");
    let (burnpack, flat, forward) = weight_adoption_ms(50);
    println!();
    println!("weight adoption + first forward pass of a 3-robot scene, p50 of 50: burnpack record {burnpack:.3} ms, flat weights {flat:.3} ms (the forward pass alone {forward:.3} ms)");
}
