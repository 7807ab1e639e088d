//! Throughput of full TD3 updates at the paper's batch: 60 scenes × 3 robots = 180 ego samples.
//!
//! `cargo bench -p yana-learner --bench td3_update` (set `RAYON_NUM_THREADS=1` for one thread;
//! `YANA_BENCH_ROBOTS` and `YANA_BENCH_SCENES` change the batch). Prints a table: updates/s,
//! ego samples/s, achieved GFLOP/s, and beside them burn's own matrix-product rate measured in
//! the same run. Medians over several runs.

use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use yana_learner::batch;
use yana_learner::replay::Replay;
use yana_learner::td3::Td3;
use yana_shared::config::Td3Config;
use yana_shared::model::{DECODER_HIDDEN, EDGE_EMBED, EDGE_HIDDEN, NODE_EMBED};
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;
use yana_shared::{ACTION_DIM, EDGE_DIM, NODE_DIM};

fn env(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn random_scene(rng: &mut Rng, n: usize) -> SceneTransition {
    let mut t = SceneTransition::default();
    t.meta.n_agents = n as u32;
    for i in 0..n {
        for rec in [&mut t.state[i], &mut t.next_state[i]] {
            rec.lidar.iter_mut().for_each(|l| *l = rng.range(0.2, 10.0));
            rec.goal_dist = rng.range(0.0, 5.0);
            let th = rng.range(-3.1, 3.1);
            (rec.sin_theta, rec.cos_theta) = th.sin_cos();
            rec.v_prev = rng.range(0.0, 0.5);
            rec.omega_prev = rng.range(-1.0, 1.0);
            rec.x = rng.range(-5.0, 5.0);
            rec.y = rng.range(-5.0, 5.0);
            rec.heading = rng.range(-3.1, 3.1);
        }
        t.action[i] = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        t.reward[i] = rng.range(-1.0, 1.0);
        t.terminal[i] = u8::from(rng.uniform() < 0.02);
    }
    t
}

/// Multiply–adds ×2 of one forward pass of one network (actor or one critic) per ego sample
/// with `k` other agents.
fn forward_flop(k: usize, critic: bool) -> f64 {
    let edges = 2 * k * (EDGE_DIM * EDGE_HIDDEN + EDGE_HIDDEN * EDGE_EMBED);
    let node = 2 * NODE_DIM * NODE_EMBED;
    let hidden = 2 * (NODE_EMBED + EDGE_EMBED) * DECODER_HIDDEN;
    let out = if critic { 2 * ACTION_DIM * DECODER_HIDDEN + 2 * DECODER_HIDDEN } else { 2 * DECODER_HIDDEN * ACTION_DIM };
    (edges + node + hidden + out) as f64
}

/// FLOP per ego sample of one update, averaged over the critic-only and critic+actor steps:
/// target actor and twin target critics forward; twin critics forward + backward (backward ≈
/// 2 × forward); every 2nd step actor forward + backward and Q1 forward + backward.
fn update_flop_per_sample(k: usize) -> f64 {
    let (a, c) = (forward_flop(k, false), forward_flop(k, true));
    a + 2.0 * c + 3.0 * 2.0 * c + 0.5 * (3.0 * a + 3.0 * c)
}

fn matmul_gflops(device: &Device, n: usize, runs: usize) -> f64 {
    let a = Tensor::<2>::random([n, n], Distribution::Default, device);
    let b = Tensor::<2>::random([n, n], Distribution::Default, device);
    let mut rates = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let reps = 10;
        for _ in 0..reps {
            let c = a.clone().matmul(b.clone());
            let _ = c.into_data();
        }
        rates.push(2.0 * (n * n * n * reps) as f64 / t.elapsed().as_secs_f64() / 1e9);
    }
    median(rates)
}

fn main() {
    let robots = env("YANA_BENCH_ROBOTS", 3);
    let scenes = env("YANA_BENCH_SCENES", 60);
    let runs = env("YANA_BENCH_RUNS", 5);
    let per_run = env("YANA_BENCH_UPDATES", 100);
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    let device = Device::flex();

    let mut rng = Rng::new(42);
    let mut replay = Replay::new(10_000);
    for _ in 0..2_000 {
        replay.push(random_scene(&mut rng, robots));
    }
    let mut sampled = Vec::new();
    let batches: Vec<_> = (0..32)
        .map(|_| {
            replay.sample(scenes, &mut rng, &mut sampled);
            batch::build(&sampled)
        })
        .collect();
    let t = Instant::now();
    for _ in 0..200 {
        replay.sample(scenes, &mut rng, &mut sampled);
        std::hint::black_box(batch::build(&sampled));
    }
    let build_us = t.elapsed().as_secs_f64() / 200.0 * 1e6;

    let mut td3 = Td3::new(Td3Config::default(), 42, &device);
    for b in batches.iter().take(20) {
        td3.update(b).expect("finite warm-up update");
    }
    let samples = batches[0].len();
    let mut ms = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        for i in 0..per_run {
            td3.update(&batches[i % batches.len()]).expect("finite update");
        }
        ms.push(t.elapsed().as_secs_f64() * 1e3 / per_run as f64);
    }
    let ms = median(ms);
    let flop = update_flop_per_sample(robots.saturating_sub(1).max(1)) * samples as f64;
    let mm_512 = matmul_gflops(&device, 512, runs);
    let mm_1024 = matmul_gflops(&device, 1024, runs);

    println!("TD3 update bench: {scenes} scenes x {robots} robots = {samples} ego samples, threads {threads}");
    println!("| ms/update | updates/s | ego samples/s | GFLOP/s (update) | matmul 512² GFLOP/s | matmul 1024² GFLOP/s | batch build µs |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {ms:.2} | {:.1} | {:.0} | {:.1} | {mm_512:.1} | {mm_1024:.1} | {build_us:.0} |",
        1e3 / ms,
        samples as f64 * 1e3 / ms,
        flop / ms / 1e6,
    );
    println!("({:.2} MFLOP per ego sample per update; median of {runs} runs of {per_run} updates)", flop / samples as f64 / 1e6);
}
