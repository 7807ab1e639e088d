//! Training in the imperfect world (`[observation]`): the learner trains the actor on what each
//! robot observed, which the transition carries; it must rebuild the actor's input bit for bit,
//! through every way a transition goes (the journal's encoding, replay, the wire between hosts).

use yana_actor::policy::Policy;
use yana_actor::sim::Scene;
use yana_learner::replay::Replay;
use yana_learner::transition_codec;
use yana_shared::config::{EdgeSource, ObservationConfig, RunConfig};
use yana_shared::model::{NetConfig, ObsBatch};
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;
use yana_shared::{EDGE_DIM, NODE_DIM};
use yana_tests::{IpcFiles, exclusive, read_csv, temp_dir};

/// Sample `row` of `b`: its node features and its first `edges` edge slots, as bits.
fn row_bits(b: &ObsBatch, row: usize, edges: usize) -> (Vec<u32>, Vec<u32>) {
    let node = b.node[row * NODE_DIM..(row + 1) * NODE_DIM].iter().map(|v| v.to_bits()).collect();
    let e = &b.edges[row * b.k * EDGE_DIM..(row * b.k + edges) * EDGE_DIM];
    (node, e.iter().map(|v| v.to_bits()).collect())
}

/// A scene of 4 robots among machinery and walkers, the realistic level with `edges`.
fn config(edges: EdgeSource) -> RunConfig {
    let mut cfg = RunConfig::default();
    (cfg.sim.robots, cfg.sim.robots_min) = (4, Some(4));
    cfg.strangers.machinery = [1, 1];
    cfg.strangers.walkers = [3, 3];
    cfg.observation = ObservationConfig { edges, ..ObservationConfig::realistic() };
    cfg
}

#[test]
fn the_learner_rebuilds_the_actors_observation_bit_for_bit_with_noise_on() {
    for edges in [EdgeSource::Shared, EdgeSource::Perceived] {
        let cfg = config(edges);
        let mut scene = Scene::new(&cfg, 11).expect("scene");
        let mut policy = Policy::new(NetConfig::new(true));
        let mut rng = Rng::new(3);
        let (mut compared, mut noisy) = (0, 0);
        let mut before = policy.observed_batch(scene.observations().expect("observations under noise"));
        for step in 0..120 {
            if scene.episode_over() {
                scene.reset().expect("reset");
                before = policy.observed_batch(scene.observations().expect("observations"));
            }
            let actions: Vec<[f32; 2]> = (0..scene.robots().len()).map(|_| [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]).collect();
            let out = scene.step(&actions);
            let after = policy.observed_batch(scene.observations().expect("observations"));
            let t = out.transition;
            assert!(t.views.is_set(), "step {step}: a transition under noise carries the views");
            // Through the journal's encoding and the replay buffer, as the learner gets it.
            let mut bytes = Vec::new();
            transition_codec::encode(&t, &mut bytes);
            let (decoded, _) = transition_codec::decode(&bytes).expect("decodes");
            decoded.validate().expect("valid");
            let mut replay = Replay::new(4);
            replay.push(decoded);
            let mut sampled: Vec<SceneTransition> = Vec::new();
            replay.sample(1, &mut rng, &mut sampled);
            let batch = yana_learner::batch::build(&sampled, yana_shared::model::NetConfig::new(true));
            let (seen, next_seen) = batch.observed.as_ref().expect("the actor's input from the views");
            for (row, i) in t.active_agents().enumerate() {
                let k = t.views.views[i].n_others as usize;
                assert_eq!(row_bits(seen, row, k), row_bits(&before, i, k), "{edges:?}, step {step}, robot {i}: s");
                let k = t.views.next_views[i].n_others as usize;
                assert_eq!(row_bits(next_seen, row, k), row_bits(&after, i, k), "{edges:?}, step {step}, robot {i}: s'");
                // The critics' input is the truth, which the noise moved away from.
                noisy += usize::from(row_bits(&batch.obs, row, 0).0 != row_bits(seen, row, 0).0);
                compared += 1;
            }
            before = after;
        }
        assert!(compared > 200 && noisy * 10 > compared * 9, "{edges:?}: {noisy} of {compared} observations differ from the truth");
    }
}

#[test]
fn the_paper_s_world_carries_no_views_and_its_batches_train_the_actor_on_the_truth() {
    let cfg = RunConfig::default();
    let mut scene = Scene::new(&cfg, 11).expect("scene");
    assert!(scene.observations().is_none());
    let t = scene.step(&[[0.5, 0.0]; 3]).transition;
    assert!(!t.views.is_set() && t.views == Default::default());
    let mut bytes = Vec::new();
    transition_codec::encode(&t, &mut bytes);
    assert_eq!(bytes.len(), transition_codec::encoded_len(&t));
    assert!(yana_learner::batch::build(&[t], yana_shared::model::NetConfig::new(true)).observed.is_none());
}

#[test]
fn a_run_trains_with_randomised_noise_and_perceived_edges_every_transition_arrives_and_best_is_shielded() {
    let _lock = exclusive();
    let dir = temp_dir("noisy-train");
    let ipc = IpcFiles::new("noisytrain");
    let out = ipc
        .command(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["--actors", "2", "--steps", "1200", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(["--set", "train.steps_per_epoch=600", "--set", "runner.eval_episodes=1", "--set", "runner.select_episodes=4", "--set", "runner.end_check=false"])
        .args(["--set", "sim.robots=3", "--set", "strangers.walkers=[0, 2]", "--set", "observation.edges=\"perceived\""])
        .args(["--set", "observation.lidar_std_m=0.02", "--set", "observation.edge_position_std_m=0.1", "--set", "observation.edge_loss=0.1"])
        .args(["--set", "observation.level_range=[0.0, 2.5]", "--set", "shield.enabled=true", "--set", "shield.in_training=true"])
        .output()
        .expect("launcher runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let counts = read_csv(&yana_shared::run::RunPaths::new(&dir).counts());
    assert_eq!(counts.len(), 2);
    for row in &counts {
        assert_eq!(row["sent"], row["received"], "{row:?}");
        assert_eq!(row["lost"], "0");
    }
    let metrics = read_csv(&yana_shared::run::RunPaths::new(&dir).metrics());
    assert!(metrics.iter().any(|r| r["name"] == "losses/actor_loss"), "the actor trained");
    // ... on what the robots observed: nearly every batch holds views (an episode whose drawn
    // level is exactly 0 would have none).
    let on_obs: Vec<f64> = metrics.iter().filter(|r| r["name"] == "charts/actor_on_observations").map(|r| r["value"].parse().expect("value")).collect();
    assert!(!on_obs.is_empty() && on_obs.iter().all(|&v| v == 1.0), "{on_obs:?}");
    // Its actors explored behind the stranger shield (it replaced some of their actions), its
    // evaluations and its choice drove through it, and `best/` says so.
    let changed: Vec<f64> = metrics.iter().filter(|r| r["name"] == "charts/shield_changed").map(|r| r["value"].parse().expect("value")).collect();
    assert!(!changed.is_empty() && changed.iter().any(|&c| c > 0.0) && changed.iter().all(|&c| (0.0..=1.0).contains(&c)), "{changed:?}");
    let best = yana_shared::model_info::ModelInfo::load(&yana_shared::run::RunPaths::new(&dir).best_info()).expect("best/model.toml");
    assert!(best.shield && best.chosen_by.is_some(), "{best:?}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn randomised_levels_are_drawn_per_episode_and_the_same_seed_draws_the_same() {
    let mut cfg = config(EdgeSource::Shared);
    cfg.observation.level_range = [0.0, 2.5];
    let run = |seed: u64| {
        let mut scene = Scene::new(&cfg, seed).expect("scene");
        let (mut bytes, mut levels) = (Vec::new(), Vec::new());
        for _ in 0..400 {
            if scene.episode_over() {
                scene.reset().expect("reset");
            }
            if levels.last() != Some(&scene.observation_config().expect("perception").edge_position_std_m) {
                levels.push(scene.observation_config().expect("perception").edge_position_std_m);
            }
            transition_codec::encode(&scene.step(&[[0.3, 0.1]; 4]).transition, &mut bytes);
        }
        (bytes, levels)
    };
    let (a, levels) = run(5);
    assert_eq!(a, run(5).0, "the same seed, the same transitions, views and all");
    assert_ne!(a, run(6).0);
    assert!(levels.len() >= 3 && levels.iter().all(|&l| (0.0..=0.25 + 1e-6).contains(&l)), "one level per episode within 0-2.5x realistic: {levels:?}");
}
