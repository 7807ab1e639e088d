//! Measurements of the TD3 update, shared by `cargo bench -p yana-learner` and
//! `launcher bench`: updates/s and ego samples/s at a batch, the achieved GFLOP/s, and beside
//! it burn's own matrix-product rate on the same machine in the same run.

use crate::batch;
use crate::replay::Replay;
use crate::td3::Td3;
use burn::tensor::{Device, Distribution, Tensor};
use std::time::Instant;
use yana_shared::config::Td3Config;
use yana_shared::model::{DECODER_HIDDEN, EDGE_EMBED, EDGE_HIDDEN, NODE_EMBED};
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;
use yana_shared::{ACTION_DIM, EDGE_DIM, NODE_DIM};

/// The median of some measurements.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A scene transition of `n` agents with random, plausible values.
pub fn random_scene(rng: &mut Rng, n: usize) -> SceneTransition {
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
pub fn update_flop_per_sample(k: usize) -> f64 {
    let (a, c) = (forward_flop(k, false), forward_flop(k, true));
    a + 2.0 * c + 3.0 * 2.0 * c + 0.5 * (3.0 * a + 3.0 * c)
}

/// burn's n×n float matrix product rate on `device`, GFLOP/s, median of `runs`.
pub fn matmul_gflops(device: &Device, n: usize, runs: usize) -> f64 {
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

/// What [`td3_update`] measured.
#[derive(Clone, Copy, Debug)]
pub struct UpdateRate {
    /// Ego samples per update.
    pub samples: usize,
    /// Median milliseconds per update.
    pub ms_per_update: f64,
    /// FLOP of one update.
    pub flop_per_update: f64,
    /// Microseconds to sample and build one batch.
    pub build_us: f64,
}

impl UpdateRate {
    /// Updates per second.
    pub fn updates_per_s(&self) -> f64 {
        1e3 / self.ms_per_update
    }
    /// Ego samples per second through the update.
    pub fn samples_per_s(&self) -> f64 {
        self.samples as f64 * self.updates_per_s()
    }
    /// Achieved GFLOP/s.
    pub fn gflops(&self) -> f64 {
        self.flop_per_update / self.ms_per_update / 1e6
    }
}

/// Times full TD3 updates on batches of `scenes` scenes of `robots` robots: `runs` runs of
/// `per_run` updates after 20 warm-up updates; the median run counts.
pub fn td3_update(robots: usize, scenes: usize, runs: usize, per_run: usize) -> UpdateRate {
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
    let mut td3 = Td3::new(Td3Config { batch_scenes: scenes, ..Td3Config::default() }, 42, &device);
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
    let flop_per_update = update_flop_per_sample(robots.saturating_sub(1).max(1)) * samples as f64;
    UpdateRate { samples, ms_per_update: median(ms), flop_per_update, build_us }
}
