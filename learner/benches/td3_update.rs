//! Throughput of full TD3 updates at the paper's batch: 60 scenes × 3 robots = 180 ego samples.
//!
//! `cargo bench -p yana-learner --bench td3_update` (set `RAYON_NUM_THREADS=1` for one thread;
//! `YANA_BENCH_ROBOTS` and `YANA_BENCH_SCENES` change the batch). Prints a table: updates/s,
//! ego samples/s, achieved GFLOP/s, and beside them burn's own matrix-product rate measured in
//! the same run. Medians over several runs. `launcher bench` reports the same figures.

use burn::tensor::Device;
use yana_learner::bench::{matmul_gflops, td3_update};

fn env(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    let robots = env("YANA_BENCH_ROBOTS", 3);
    let scenes = env("YANA_BENCH_SCENES", 60);
    let runs = env("YANA_BENCH_RUNS", 5);
    let per_run = env("YANA_BENCH_UPDATES", 100);
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    let r = td3_update(robots, scenes, runs, per_run);
    let device = Device::flex();
    let (mm_512, mm_1024) = (matmul_gflops(&device, 512, runs), matmul_gflops(&device, 1024, runs));
    println!("TD3 update bench: {scenes} scenes x {robots} robots = {} ego samples, threads {threads}", r.samples);
    println!("| ms/update | updates/s | ego samples/s | GFLOP/s (update) | matmul 512² GFLOP/s | matmul 1024² GFLOP/s | batch build µs |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {:.2} | {:.1} | {:.0} | {:.1} | {mm_512:.1} | {mm_1024:.1} | {:.0} |",
        r.ms_per_update, r.updates_per_s(), r.samples_per_s(), r.gflops(), r.build_us
    );
    println!("({:.2} MFLOP per ego sample per update; median of {runs} runs of {per_run} updates)", r.flop_per_update / r.samples as f64 / 1e6);
}
