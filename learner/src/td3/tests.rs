use super::*;
use crate::reference::BurnTd3;
use burn::tensor::TensorData;
use yana_shared::model::ObsBatch;
use yana_shared::{EDGE_DIM, NODE_DIM};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.inner().into_data().try_to_vec::<f32>().expect("f32 tensor")
}

/// The best action of the one-step task: a smooth function of the node features.
fn best_action(node: &[f32; NODE_DIM]) -> [f32; 2] {
    [0.6 * node[0], 0.5 * node[1] - 0.3 * node[2]]
}

/// `n` samples of a one-step task (τ = 1) with reward −|a − a*(s)|², a uniform.
fn one_step_batch(rng: &mut Rng, n: usize) -> EgoBatch {
    let mut nodes = Vec::with_capacity(n);
    let mut edges = Vec::with_capacity(n);
    let mut b = EgoBatch { scenes: n, ..Default::default() };
    for _ in 0..n {
        let node: [f32; NODE_DIM] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
        let k = rng.below(3);
        let e: Vec<[f32; EDGE_DIM]> = (0..k).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect();
        let a = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let best = best_action(&node);
        b.action.extend_from_slice(&a);
        b.reward.push(-((a[0] - best[0]).powi(2) + (a[1] - best[1]).powi(2)));
        b.terminal.push(1.0);
        nodes.push(node);
        edges.push(e);
    }
    b.obs = ObsBatch::pack(nodes.iter().zip(&edges).map(|(n, e)| (n, e.as_slice())));
    b.next_obs = b.obs.clone();
    b
}

/// `n` random observations with `others(i)` other agents each.
fn random_obs(rng: &mut Rng, n: usize, others: impl Fn(usize) -> usize) -> ObsBatch {
    let nodes: Vec<[f32; NODE_DIM]> = (0..n).map(|_| std::array::from_fn(|_| rng.range(-2.0, 3.0))).collect();
    let edges: Vec<Vec<[f32; EDGE_DIM]>> = (0..n).map(|i| (0..others(i)).map(|_| std::array::from_fn(|_| rng.range(-3.0, 3.0))).collect()).collect();
    ObsBatch::pack(nodes.iter().zip(&edges).map(|(n, e)| (n, e.as_slice())))
}

/// A batch of `n` samples with `others(i)` other agents each (masks where some have none),
/// random rewards and terminals, and distinct next observations.
fn random_batch(rng: &mut Rng, n: usize, others: impl Fn(usize) -> usize) -> EgoBatch {
    let obs = |rng: &mut Rng| random_obs(rng, n, &others);
    EgoBatch {
        scenes: n,
        obs: obs(rng),
        next_obs: obs(rng),
        action: (0..2 * n).map(|_| rng.range(-1.0, 1.0)).collect(),
        reward: (0..n).map(|_| rng.range(-2.0, 1.0)).collect(),
        terminal: (0..n).map(|i| f32::from(u8::from(i % 5 == 0))).collect(),
        observed: None,
    }
}

/// Mean |π(s) − a*(s)| and mean (Q(s, a) − r)² over both critics on `batch`.
fn errors(td3: &Td3, batch: &EgoBatch) -> (f32, f32) {
    let plain = Device::flex();
    let obs = batch.obs.to_tensors(&plain);
    let a = values(td3.act(&obs));
    let mut act_err = 0.0;
    for (i, node) in batch.obs.node.chunks(NODE_DIM).enumerate() {
        let best = best_action(node.try_into().expect("25 values"));
        act_err += (a[2 * i] - best[0]).abs() + (a[2 * i + 1] - best[1]).abs();
    }
    let n = batch.len();
    let actions = Tensor::<2>::from_data(TensorData::new(batch.action.clone(), [n, 2]), &plain);
    let q = values(td3.critic().forward(&obs, actions));
    let q_err: f32 = q.iter().enumerate().map(|(i, q)| (q - batch.reward[i % n]).powi(2)).sum();
    (act_err / (2 * n) as f32, q_err / (2 * n) as f32)
}

/// A one-step task with a known answer. Stated tolerance: after 1,500 updates the actor's
/// mean absolute error to a*(s) on held-out states is below 0.1 (actions span [−1, 1]),
/// and the critics' mean squared value error has fallen by at least 10×.
#[test]
fn learns_a_one_step_task_with_a_known_best_action() {
    let mut rng = Rng::new(11);
    let held_out = one_step_batch(&mut rng, 400);
    let mut td3 = Td3::new(Td3Config::default(), 3, &Device::flex());
    let (act0, q0) = errors(&td3, &held_out);
    for _ in 0..1_500 {
        td3.update(&one_step_batch(&mut rng, 128)).expect("finite update");
    }
    let (act, q) = errors(&td3, &held_out);
    eprintln!("actor |a - a*|: {act0:.3} -> {act:.3}; critic (Q - r)^2: {q0:.4} -> {q:.4}");
    assert!(act < 0.1, "actor error {act0} -> {act}");
    assert!(q < q0 / 10.0, "critic error {q0} -> {q}");
    assert_eq!((td3.updates(), td3.actor_updates()), (1_500, 750));
}

#[test]
fn targets_follow_by_tau_only_on_policy_delay_steps() {
    let mut rng = Rng::new(5);
    let mut td3 = Td3::new(Td3Config::default(), 9, &Device::flex());
    let w = |td3: &Td3| (td3.actor.clone(), td3.target_actor.clone(), td3.target_critic.clone());
    let (a0, t0, tc0) = w(&td3);
    assert_eq!(a0, t0);
    let batch = one_step_batch(&mut rng, 32);
    let s = td3.update(&batch).expect("update 0");
    assert!(s.actor_loss.is_some(), "update 0 trains the actor (0 % 2 == 0)");
    let (a1, t1, tc1) = w(&td3);
    for ((t0, a1), t1) in t0.iter().zip(&a1).zip(&t1) {
        assert!((t1 - (0.995 * t0 + 0.005 * a1)).abs() < 1e-7);
    }
    for ((t0, c1), t1) in tc0.iter().zip(&td3.critic).zip(&tc1) {
        assert!((t1 - (0.995 * t0 + 0.005 * c1)).abs() < 1e-7);
    }
    let s = td3.update(&batch).expect("update 1");
    assert!(s.actor_loss.is_none());
    assert_eq!(w(&td3), (a1, t1, tc1), "a critic-only update leaves actor and targets alone");
}

#[test]
fn non_finite_losses_are_refused_without_applying_the_step() {
    let mut rng = Rng::new(6);
    let mut td3 = Td3::new(Td3Config::default(), 1, &Device::flex());
    let mut batch = one_step_batch(&mut rng, 16);
    batch.reward[3] = f32::NAN;
    let before = (td3.critic.clone(), td3.critic_adam.clone());
    let err = td3.update(&batch).expect_err("NaN reward");
    assert!(matches!(err, Td3Error::NonFinite { update: 0, what: "critic loss", .. }), "{err}");
    assert_eq!((td3.critic.clone(), td3.critic_adam.clone()), before);
    assert_eq!(td3.updates(), 0);
    assert!(matches!(td3.update(&EgoBatch::default()), Err(Td3Error::EmptyBatch { .. })));
    // An actor whose output is infinite: the critic steps, the actor and the targets do not.
    let mut td3 = Td3::new(Td3Config::default(), 1, &Device::flex());
    let out_bias = td3.actor_layout.out.b.expect("bias");
    td3.actor[out_bias] = f32::INFINITY;
    let (actor, targets) = (td3.actor.clone(), (td3.target_actor.clone(), td3.target_critic.clone()));
    let err = td3.update(&one_step_batch(&mut rng, 16)).expect_err("infinite action pre-activation");
    assert!(matches!(err, Td3Error::NonFinite { update: 0, what: "actor loss", .. }), "{err}");
    assert_eq!(td3.updates(), 1, "the critic step was taken");
    assert_eq!((td3.actor.clone(), (td3.target_actor.clone(), td3.target_critic.clone())), (actor, targets));
}

/// Every flat buffer of a `Td3`, for exact comparisons.
fn state(td3: &Td3) -> Vec<Vec<f32>> {
    vec![
        td3.actor.clone(),
        td3.critic.clone(),
        td3.target_actor.clone(),
        td3.target_critic.clone(),
        td3.actor_adam.m.clone(),
        td3.actor_adam.v.clone(),
        td3.critic_adam.m.clone(),
        td3.critic_adam.v.clone(),
    ]
}

#[test]
fn sequential_and_parallel_updates_are_bit_identical() {
    assert!(rayon::current_num_threads() >= 1);
    let mut rng = Rng::new(8);
    for edge_embedder in [true, false] {
        let cfg = Td3Config { edge_embedder, ..Td3Config::default() };
        let (mut par, mut seq) = (Td3::new(cfg.clone(), 4, &Device::flex()), Td3::new(cfg, 4, &Device::flex()));
        seq.run_sequentially(true);
        for i in 0..6 {
            let b = random_batch(&mut rng, [37, 1, 180, 2, 9, 64][i], |j| (i + j) % 8);
            assert_eq!(par.update(&b), seq.update(&b), "update {i}");
        }
        assert!(state(&par) == state(&seq), "the weights and moments are bit-identical");
    }
}

/// The largest |a − b| over two buffers, relative to the largest |b| (at least 1e-30).
fn rel_err(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1e-30f32, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Whole updates against burn's autodiff: from the same initial weights, 8 updates of both
/// (4 with the actor) on random batches with 0 to 7 other agents give losses within 1e-5
/// relative and weights within 2e-5 of each buffer's largest value, but for the few entries
/// (at most 0.1 %) where Adam's step, ±lr-sized wherever a gradient is near 0, took the other
/// sign in one of them: those differ by at most 2 lr per update. The same with the actors on
/// observations of their own (an asymmetric actor–critic), with other edge counts than the
/// critics' true states, aggregated by max and by attention.
#[test]
fn updates_match_the_burn_reference() {
    let mut rng = Rng::new(12);
    for (edge_embedder, observed, edge_attention) in [(true, false, false), (false, false, false), (true, true, false), (true, true, true)] {
        let cfg = Td3Config { edge_embedder, edge_attention, ..Td3Config::default() };
        let mut burn = BurnTd3::new(cfg.clone(), 21, &Device::flex());
        // The same initial weights (taken from burn's modules: `Device::seed` is shared by the
        // tests running beside this one).
        let (actor, critic) = (burn.actor().valid(), burn.critic().valid());
        let nets = Networks { target_actor: actor.clone(), target_critic: critic.clone(), actor, critic };
        let mut dense = Td3::from_networks(cfg, 21, nets, [Moments::zeros(0), Moments::zeros(0)]);
        let (al, cl) = (dense.actor_layout, dense.critic_layout);
        for i in 0..8 {
            let n = [60, 180, 7, 33, 1, 90, 15, 120][i];
            let mut b = random_batch(&mut rng, n, |j| [0, 7, (i + j) % 8][i % 3]);
            if observed {
                b.observed = Some((random_obs(&mut rng, n, |j| (i + 2 * j) % 15), random_obs(&mut rng, n, |j| j % 4)));
            }
            let (x, y) = (burn.update(&b).expect("burn update"), dense.update(&b).expect("dense update"));
            assert!((x.critic_loss - y.critic_loss).abs() <= 1e-5 * x.critic_loss.abs(), "update {i}: {x:?} vs {y:?}");
            assert!((x.q_mean - y.q_mean).abs() <= 1e-5 * x.q_mean.abs().max(1e-3), "update {i}: {x:?} vs {y:?}");
            // Each critic on its own: a single-sample batch averages nothing away, and after a
            // few steps the two sums of f32 products differ by up to 2e-5 relative there.
            for k in 0..2 {
                assert!((x.qf_loss[k] - y.qf_loss[k]).abs() <= 1e-4 * x.qf_loss[k].abs(), "update {i}, critic {k}: {x:?} vs {y:?}");
                assert!((x.qf_values[k] - y.qf_values[k]).abs() <= 1e-4 * x.qf_values[k].abs().max(1e-3), "update {i}, critic {k}: {x:?} vs {y:?}");
            }
            assert!((y.qf_loss[0] + y.qf_loss[1] - y.critic_loss).abs() <= 1e-5 * y.critic_loss.abs(), "the two critics' losses add up: {y:?}");
            match (x.actor_loss, y.actor_loss) {
                (Some(p), Some(q)) => assert!((p - q).abs() <= 1e-5 * p.abs().max(1e-3), "update {i}: {p} vs {q}"),
                (None, None) => {}
                other => panic!("update {i}: actor steps differ: {other:?}"),
            }
        }
        let pairs = [
            (&dense.actor, al.read(burn.actor())),
            (&dense.critic, cl.read_twin(burn.critic())),
            (&dense.target_actor, al.read(&burn.target_actor)),
            (&dense.target_critic, cl.read_twin(&burn.target_critic)),
        ];
        let e: Vec<f32> = pairs.iter().map(|(a, b)| rel_err(a, b)).collect();
        eprintln!("edge_embedder {edge_embedder}, observed {observed}, attention {edge_attention}: weight errors (relative to the largest weight) {e:?}");
        for (a, b) in &pairs {
            let scale = b.iter().fold(1e-30f32, |m, v| m.max(v.abs()));
            let off: Vec<f32> = a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs()).filter(|d| *d > 2e-5 * scale).collect();
            let worst = off.iter().copied().fold(0.0f32, f32::max);
            assert!(off.len() * 1000 <= a.len() && worst <= 2.0 * 1e-3 * 8.0, "{} of {} weights off, worst {worst}", off.len(), a.len());
        }
    }
}

#[test]
fn the_broadcast_flat_weights_are_the_online_actor() {
    let mut rng = Rng::new(13);
    for edge_embedder in [true, false] {
        let mut td3 = Td3::new(Td3Config { edge_embedder, ..Td3Config::default() }, 2, &Device::flex());
        td3.update(&random_batch(&mut rng, 20, |i| i % 4)).expect("update");
        let net = NetConfig::new(edge_embedder);
        let received = yana_shared::flat_weights::load(net.init_actor(&Device::flex()), &td3.actor_weights_flat()).expect("flat weights");
        let obs = random_batch(&mut rng, 9, |i| i % 3).obs.to_tensors(&Device::flex());
        assert_eq!(values(received.forward(&obs)), values(td3.act(&obs)));
    }
}

#[test]
fn a_warm_started_actor_waits_for_its_critics_while_the_target_critics_follow() {
    let mut rng = Rng::new(21);
    // The actor of another run's weights, then 4 critic-only updates.
    let trained = Td3::new(Td3Config::default(), 77, &Device::flex());
    let mut td3 = Td3::new(Td3Config { critic_warmup: 4, ..Td3Config::default() }, 9, &Device::flex());
    assert_ne!(td3.actor, trained.actor);
    td3.start_actor_from(&trained.actor());
    assert_eq!((&td3.actor, &td3.target_actor), (&trained.actor, &trained.actor), "online and target actor start from it");
    let batch = one_step_batch(&mut rng, 32);
    for update in 0..4 {
        let (critic, target_critic) = (td3.critic.clone(), td3.target_critic.clone());
        let s = td3.update(&batch).expect("warm-up update");
        assert!(s.actor_loss.is_none(), "update {update} is a critic-only one");
        assert_eq!((&td3.actor, &td3.target_actor), (&trained.actor, &trained.actor), "update {update} left the actor alone");
        assert_ne!(td3.critic, critic, "the critics learn");
        if update % 2 == 0 {
            for ((t0, c1), t1) in target_critic.iter().zip(&td3.critic).zip(&td3.target_critic) {
                assert!((t1 - (0.995 * t0 + 0.005 * c1)).abs() < 1e-7, "the target critics follow on policy-delay turns");
            }
        } else {
            assert_eq!(td3.target_critic, target_critic);
        }
    }
    let s = td3.update(&batch).expect("update 4");
    assert!(s.actor_loss.is_some(), "the actor learns once the warm-up is over");
    assert_ne!(td3.actor, trained.actor);
}

#[test]
fn td3_bc_with_a_tiny_alpha_clones_the_batch_s_actions() {
    // The batch's actions are a function of the state that its rewards say nothing of (all
    // zero): only the behaviour-cloning term can teach it.
    let mut rng = Rng::new(31);
    let nodes: Vec<[f32; NODE_DIM]> = (0..64).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect();
    let mut b = EgoBatch { scenes: 64, ..Default::default() };
    for node in &nodes {
        b.action.extend_from_slice(&best_action(node));
        b.reward.push(0.0);
        b.terminal.push(1.0);
    }
    b.obs = ObsBatch::pack::<EDGE_DIM>(nodes.iter().map(|n| (n, &[][..])));
    b.next_obs = b.obs.clone();
    let obs = b.obs.to_tensors(&Device::flex());
    let error = |td3: &Td3| values(td3.act(&obs)).iter().zip(&b.action).map(|(p, t)| (p - t).powi(2)).sum::<f32>() / 64.0;
    let mut td3 = Td3::new(Td3Config { bc_alpha: Some(1e-6), policy_delay: 1, ..Td3Config::default() }, 3, &Device::flex());
    let before = error(&td3);
    for _ in 0..300 {
        let s = td3.update(&b).expect("update");
        assert!(s.actor_loss.is_some_and(f32::is_finite));
    }
    let after = error(&td3);
    assert!(after < 0.1 * before, "squared error to the batch's actions {before} -> {after}");
    // Without the term the same updates do not clone them.
    let mut plain = Td3::new(Td3Config { policy_delay: 1, ..Td3Config::default() }, 3, &Device::flex());
    for _ in 0..300 {
        plain.update(&b).expect("update");
    }
    assert!(error(&plain) > 3.0 * after, "{} against {after}", error(&plain));
}
