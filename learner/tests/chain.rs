//! A multi-step task with a known answer, exercising the bootstrapped target (target
//! networks, γ, terminal masking) that a one-step task cannot: a point on a line at x ∈ [0, 1)
//! moves by 0.1·a₀ per step and earns +1 when it crosses x = 1, which ends its episode; every
//! other step earns 0. The optimal policy is a₀ = +1 everywhere, and its value from x is
//! γ^(n(x)−1) with n(x) = ⌈(1 − x)/0.1⌉ steps to cross.

use burn::tensor::Device;
use yana_learner::batch;
use yana_learner::replay::Replay;
use yana_learner::td3::Td3;
use yana_shared::config::Td3Config;
use yana_shared::model::ObsBatch;
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;
use yana_shared::NODE_DIM;

fn transition(x: f32, a: [f32; 2]) -> SceneTransition {
    let mut t = SceneTransition::default();
    t.meta.n_agents = 1;
    t.state[0].lidar[0] = x;
    let next = x + 0.1 * a[0].clamp(-1.0, 1.0);
    let done = next >= 1.0;
    t.next_state[0].lidar[0] = next.max(0.0);
    t.action[0] = a;
    t.reward[0] = if done { 1.0 } else { 0.0 };
    t.terminal[0] = done as u8;
    t
}

#[test]
fn td3_learns_the_values_and_the_policy_of_a_ten_step_chain() {
    // A faster target (τ = 0.05) lets values travel the ten steps within the test's budget.
    let cfg = Td3Config { gamma: 0.9, batch_scenes: 128, tau: 0.05, ..Td3Config::default() };
    let gamma = cfg.gamma;
    let mut td3 = Td3::new(cfg, 7, &Device::flex());
    let mut rng = Rng::new(8);
    let mut replay = Replay::new(50_000);
    for _ in 0..50_000 {
        let x = rng.range(0.0, 1.0);
        replay.push(transition(x, [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]));
    }
    for _ in 0..3000 {
        let mut s = Vec::new();
        replay.sample(128, &mut rng, &mut s);
        td3.update(&batch::build(&s, yana_shared::model::NetConfig::new(true))).expect("finite");
    }
    let xs: Vec<f32> = (0..20).map(|i| 0.025 + 0.05 * i as f32).collect();
    let nodes: Vec<[f32; NODE_DIM]> = xs.iter().map(|&x| { let mut n = [0.0; NODE_DIM]; n[0] = x; n }).collect();
    let obs = ObsBatch::pack::<{ yana_shared::EDGE_DIM }>(nodes.iter().map(|n| (n, &[][..]))).to_tensors(&Device::flex());
    let act = td3.act(&obs).into_data().try_to_vec::<f32>().expect("f32");
    let best = burn::tensor::Tensor::<2>::from_data(burn::tensor::TensorData::new(xs.iter().flat_map(|_| [1.0f32, 0.0]).collect::<Vec<_>>(), [xs.len(), 2]), &Device::flex());
    let q = {
        use burn::module::Module;
        td3.critic().valid().forward_one(&obs, best, 0).into_data().try_to_vec::<f32>().expect("f32")
    };
    let mut worst_q = 0.0f32;
    for (i, &x) in xs.iter().enumerate() {
        let n = ((1.0 - x) / 0.1).ceil();
        let want = gamma.powf(n - 1.0);
        worst_q = worst_q.max((q[i] - want).abs());
        println!("x {x:.3}: a0 {:.3}, Q {:.3} (Q* {want:.3})", act[2 * i], q[i]);
    }
    let mean_a0 = xs.iter().enumerate().map(|(i, _)| act[2 * i]).sum::<f32>() / xs.len() as f32;
    assert!(mean_a0 > 0.8, "the policy should push right everywhere: mean a0 {mean_a0}");
    assert!(worst_q < 0.1, "Q(x, +1) should match γ^(n−1) within 0.1: worst error {worst_q}");
}
