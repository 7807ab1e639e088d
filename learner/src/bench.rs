//! Measurements of the TD3 update, shared by `cargo bench -p yana-learner` and
//! `launcher bench`: updates/s and ego samples/s at a batch, the achieved GFLOP/s, and beside
//! it burn's own matrix-product rate on the same machine in the same run; the hand-derived
//! update ([`crate::td3`]) beside the burn autodiff one it replaced (`crate::reference`, with
//! the `reference` feature), interleaved, on a thread pool of a chosen size (`compare_paths`,
//! [`learner_rows`]).

use crate::batch::{self, EgoBatch};
use crate::dense::gemm::{matmul, MatMut, MatRef, Write};
#[cfg(feature = "reference")]
use crate::reference::BurnTd3;
use crate::replay::Replay;
use crate::td3::Td3;
use burn::tensor::{Device, Distribution, Tensor};
use std::time::Instant;
use yana_shared::config::Td3Config;
use yana_shared::model::{NetConfig, DECODER_HIDDEN, EDGE_EMBED, EDGE_HIDDEN, NODE_EMBED};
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

/// [`random_scene`] with every robot's views of s and s' set, as a run under `[observation]`
/// sends it: each robot's own record moved by a little noise, and the other robots it believes
/// in, as noisy poses.
pub fn random_observed_scene(rng: &mut Rng, n: usize) -> SceneTransition {
    let mut t = random_scene(rng, n);
    t.views.observed = 1;
    for i in 0..n {
        for (records, view) in [(&t.state, &mut t.views.views[i]), (&t.next_state, &mut t.views.next_views[i])] {
            view.me = records[i];
            view.me.lidar.iter_mut().for_each(|l| *l += rng.range(-0.02, 0.02));
            let mut others: Vec<_> = records[..n].iter().enumerate().filter(|&(j, _)| j != i).map(|(_, r)| *r).collect();
            others.iter_mut().for_each(|r| r.x += rng.range(-0.1, 0.1));
            view.set_others(others.iter().map(|r| (r, yana_shared::state::EdgeKind::Robot)));
        }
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

/// `count` batches of `scenes` random scenes of `robots` robots, and the microseconds to
/// sample and build one.
fn batches(robots: usize, scenes: usize, count: usize) -> (Vec<EgoBatch>, f64) {
    batches_of(robots, scenes, count, false)
}

fn batches_of(robots: usize, scenes: usize, count: usize, observed: bool) -> (Vec<EgoBatch>, f64) {
    batches_for(robots, scenes, count, observed, yana_shared::model::NetConfig::new(true))
}

fn batches_for(robots: usize, scenes: usize, count: usize, observed: bool, net: NetConfig) -> (Vec<EgoBatch>, f64) {
    let mut rng = Rng::new(42);
    let mut replay = Replay::new(10_000);
    for _ in 0..2_000 {
        replay.push(if observed { random_observed_scene(&mut rng, robots) } else { random_scene(&mut rng, robots) });
    }
    let mut sampled = Vec::new();
    let batches: Vec<_> = (0..count)
        .map(|_| {
            replay.sample(scenes, &mut rng, &mut sampled);
            batch::build(&sampled, net)
        })
        .collect();
    let t = Instant::now();
    for _ in 0..200 {
        replay.sample(scenes, &mut rng, &mut sampled);
        std::hint::black_box(batch::build(&sampled, net));
    }
    (batches, t.elapsed().as_secs_f64() / 200.0 * 1e6)
}

/// Milliseconds per update of `per_run` updates of `update` over `batches`.
fn time_run(batches: &[EgoBatch], per_run: usize, mut update: impl FnMut(&EgoBatch)) -> f64 {
    let t = Instant::now();
    for i in 0..per_run {
        update(&batches[i % batches.len()]);
    }
    t.elapsed().as_secs_f64() * 1e3 / per_run as f64
}

/// Times full TD3 updates (the learner's, [`Td3`]) on batches of `scenes` scenes of `robots`
/// robots: `runs` runs of `per_run` updates after 20 warm-up updates; the median run counts.
/// Runs on the calling thread's rayon pool (`RAYON_NUM_THREADS`).
pub fn td3_update(robots: usize, scenes: usize, runs: usize, per_run: usize) -> UpdateRate {
    td3_update_of(robots, scenes, runs, per_run, false)
}

/// [`td3_update`] on batches whose scenes carry the robots' views (`observed`), so that the
/// actors train on observations and the critics on the true states; or on plain ones.
pub fn td3_update_of(robots: usize, scenes: usize, runs: usize, per_run: usize, observed: bool) -> UpdateRate {
    td3_update_for(robots, scenes, runs, per_run, observed, NetConfig::new(true))
}

/// [`td3_update_of`] for the networks of `net` (a variant of the edge embedder: edge types,
/// predicted positions, attention), on batches built for them.
pub fn td3_update_for(robots: usize, scenes: usize, runs: usize, per_run: usize, observed: bool, net: NetConfig) -> UpdateRate {
    let (batches, build_us) = batches_for(robots, scenes, 32, observed, net);
    let cfg = Td3Config {
        batch_scenes: scenes,
        edge_embedder: net.edge_embedder,
        edge_types: net.edge_types,
        edge_prediction: net.edge_prediction,
        edge_attention: net.edge_attention,
        ..Td3Config::default()
    };
    let mut td3 = Td3::new(cfg, 42, &Device::flex());
    for b in batches.iter().take(20) {
        td3.update(b).expect("finite warm-up update");
    }
    let ms = (0..runs).map(|_| time_run(&batches, per_run, |b| { std::hint::black_box(td3.update(b).expect("finite update")); })).collect();
    let samples = batches[0].len();
    let flop_per_update = update_flop_per_sample(robots.saturating_sub(1).max(1)) * samples as f64;
    UpdateRate { samples, ms_per_update: median(ms), flop_per_update, build_us }
}

/// The hand-derived update beside burn's autodiff one, measured in one interleaved run.
#[cfg(feature = "reference")]
#[derive(Clone, Copy, Debug)]
pub struct PathRates {
    /// Threads of the pool both ran on.
    pub threads: usize,
    /// The learner's update ([`Td3`]).
    pub dense: UpdateRate,
    /// The burn autodiff update it replaced ([`BurnTd3`]).
    pub burn: UpdateRate,
    /// Median over the rounds of burn's time over the dense time, each round's pair run back
    /// to back (the least noisy figure on a machine whose speed drifts).
    pub speedup: f64,
}

/// Both updates on a rayon pool of `threads` threads, interleaved: `runs` rounds, each one
/// run of `per_run` updates of the burn path then one of the dense path, after 20 warm-up
/// updates of each; medians over the rounds.
#[cfg(feature = "reference")]
pub fn compare_paths(threads: usize, robots: usize, scenes: usize, runs: usize, per_run: usize) -> PathRates {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
    let (batches, build_us) = batches(robots, scenes, 32);
    pool.install(|| {
        let cfg = Td3Config { batch_scenes: scenes, ..Td3Config::default() };
        let mut dense = Td3::new(cfg.clone(), 42, &Device::flex());
        let mut burn = BurnTd3::new(cfg, 42, &Device::flex());
        for b in batches.iter().take(20) {
            dense.update(b).expect("finite warm-up update");
            burn.update(b).expect("finite warm-up update");
        }
        let (mut d, mut r) = (Vec::new(), Vec::new());
        for _ in 0..runs {
            r.push(time_run(&batches, per_run, |b| { std::hint::black_box(burn.update(b).expect("finite update")); }));
            d.push(time_run(&batches, per_run, |b| { std::hint::black_box(dense.update(b).expect("finite update")); }));
        }
        let samples = batches[0].len();
        let flop_per_update = update_flop_per_sample(robots.saturating_sub(1).max(1)) * samples as f64;
        let speedup = median(r.iter().zip(&d).map(|(r, d)| r / d).collect());
        let rate = |ms: Vec<f64>| UpdateRate { samples, ms_per_update: median(ms), flop_per_update, build_us };
        PathRates { threads, dense: rate(d), burn: rate(r), speedup }
    })
}

/// The dense pass's matrix product (the `gemm` crate on one thread, [`crate::dense::gemm`])
/// and burn's (`Tensor::matmul`, its own threads) at `[m, k] · [k, n]`, GFLOP/s, medians of
/// `runs` runs of 50 products: the rate of the update's largest products (`[180, 480] ·
/// [480, 300]`) at their own shape.
pub fn matmul_at_shape(m: usize, k: usize, n: usize, runs: usize) -> (f64, f64) {
    let mut rng = Rng::new(7);
    let a: Vec<f32> = (0..m * k).map(|_| rng.range(-1.0, 1.0)).collect();
    let b: Vec<f32> = (0..k * n).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut c = vec![0.0; m * n];
    let flop = 2.0 * (m * n * k) as f64 * 50.0;
    let rate = |mut f: Box<dyn FnMut() + '_>| {
        median(
            (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    for _ in 0..50 {
                        f();
                    }
                    flop / t.elapsed().as_secs_f64() / 1e9
                })
                .collect(),
        )
    };
    let direct = rate(Box::new(|| matmul(MatMut::new(&mut c, m, n), MatRef::new(&a, m, k), MatRef::new(&b, k, n), Write::Overwrite)));
    let device = Device::flex();
    let (ta, tb) = (Tensor::<1>::from_floats(&a[..], &device).reshape([m, k]), Tensor::<1>::from_floats(&b[..], &device).reshape([k, n]));
    let burn = rate(Box::new(|| drop(ta.clone().matmul(tb.clone()).into_data())));
    (direct, burn)
}

/// Milliseconds to adopt published actor weights into an inference actor and act once with
/// them (what an actor process does with a new version: `actor::policy::Policy::load`, then
/// the next scene's forward pass on the dense pass), p50 of `reps`: `(burnpack record, flat
/// weights, the forward pass alone)`, for the paper's actor with the edge embedder and a
/// 3-robot scene (`yana_shared::flat_weights::decode_any`, as the policy does).
pub fn weight_adoption_ms(reps: usize) -> (f64, f64, f64) {
    use crate::dense::actor::{forward, ActorActs};
    use crate::dense::layout::ActorLayout;
    use crate::dense::ObsView;
    let device = Device::flex();
    let net = NetConfig::new(true);
    let td3 = Td3::new(Td3Config::default(), 3, &device);
    let (burnpack, flat) = (td3.actor_weights_bytes().expect("burnpack"), td3.actor_weights_flat());
    let (scene_batch, _) = batches(3, 1, 1);
    let obs = &scene_batch[0].obs;
    let (template, layout) = (net.init_actor(&device), ActorLayout::new(net));
    let mut weights = layout.read(&template);
    let mut acts = ActorActs::default();
    let mut time = |bytes: Option<&[u8]>| {
        median(
            (0..reps)
                .map(|_| {
                    let t = Instant::now();
                    if let Some(b) = bytes {
                        weights = yana_shared::flat_weights::decode_any(&template, b).expect("either form");
                    }
                    forward(&weights, &layout, ObsView::of(obs), &mut acts);
                    std::hint::black_box(acts.pre.iter().map(|p| p.tanh()).sum::<f32>());
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect(),
        )
    };
    (time(Some(&burnpack)), time(Some(&flat)), time(None))
}

/// The learner's rows of `launcher bench` (name, value, unit): for 1 and 2 threads, ego
/// samples/s of the learner's update and, with the `reference` feature, of the burn update it
/// replaced (interleaved) and their ratio, at the paper's batch (60 scenes × 3 robots); beside them the matrix-product
/// rates at the update's main shape (dense and burn) and burn's 1024² rate, in the same run,
/// and the time an actor takes to adopt published weights (burnpack and flat).
/// `quick`: tiny runs that only check the rows are produced.
pub fn learner_rows(quick: bool) -> Vec<(String, f64, &'static str)> {
    let (runs, per_run) = if quick { (1, 3) } else { (5, 100) };
    let mut rows = Vec::new();
    for threads in [1, 2] {
        #[cfg(feature = "reference")]
        let (dense, burn) = {
            let r = compare_paths(threads, 3, 60, runs, per_run);
            (r.dense, Some((r.burn, r.speedup)))
        };
        #[cfg(not(feature = "reference"))]
        let (dense, burn): (UpdateRate, Option<(UpdateRate, f64)>) = {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
            (pool.install(|| td3_update(3, 60, runs, per_run)), None)
        };
        rows.push((format!("learner_ego_samples_per_s_{threads}thread"), dense.samples_per_s(), "ego samples/s"));
        rows.push((format!("learner_updates_per_s_{threads}thread"), dense.updates_per_s(), "updates/s"));
        rows.push((format!("learner_gflops_{threads}thread"), dense.gflops(), "GFLOP/s"));
        if let Some((burn, speedup)) = burn {
            rows.push((format!("learner_burn_ego_samples_per_s_{threads}thread"), burn.samples_per_s(), "ego samples/s"));
            rows.push((format!("learner_speedup_over_burn_{threads}thread"), speedup, "x"));
        }
    }
    let (direct, burn) = matmul_at_shape(180, 480, 300, runs.max(3));
    rows.push(("matmul_gflops_180x480x300_gemm_1thread".into(), direct, "GFLOP/s"));
    rows.push(("matmul_gflops_180x480x300_burn".into(), burn, "GFLOP/s"));
    let (burnpack, flat, forward) = weight_adoption_ms(if quick { 3 } else { 50 });
    rows.push(("weights_adopt_and_act_ms_p50_burnpack".into(), burnpack, "ms"));
    rows.push(("weights_adopt_and_act_ms_p50_flat".into(), flat, "ms"));
    rows.push(("weights_act_only_ms_p50".into(), forward, "ms"));
    rows.push(("matmul_gflops_1024_burn".into(), matmul_gflops(&Device::flex(), if quick { 128 } else { 1024 }, runs.max(3)), "GFLOP/s"));
    rows
}
