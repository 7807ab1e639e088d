//! The dense pass's gradients against burn's autodiff (the losses of `crate::reference`) on
//! random networks and batches: both variants (edge embedder on and off), batches of 1 to 180
//! samples with 0 other agents (masked), 7 other agents, and a mix (masks and padding).
//!
//! Stated tolerance: for every parameter tensor, the largest |dense − burn| is at most 1e-5
//! of the largest |burn| gradient of that tensor (an ∞-norm relative error), and the forward
//! values (Q, pre-activations) agree to 1e-5 of their largest magnitude.

use super::layout::{ActorLayout, CriticLayout};
use super::{actor, critic, ObsView};
use burn::module::{Module, ModuleMapper, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use yana_shared::model::{NetConfig, ObsBatch};
use yana_shared::rng::Rng;
use yana_shared::{ACTION_DIM, EDGE_WIDTH, NODE_DIM};

/// `module` with every parameter replaced by its gradient in `grads` (zeros where none).
fn grads_as_module<M: Module>(module: M, grads: &GradientsParams) -> M {
    struct G<'a>(&'a GradientsParams);
    impl ModuleMapper for G<'_> {
        fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
            let g = self.0.get::<D>(p.id);
            p.map(|t| match g {
                Some(g) => g.to_device(&t.device()),
                None => t.zeros_like(),
            })
        }
    }
    module.map(&mut G(grads))
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.inner().into_data().try_to_vec::<f32>().expect("f32")
}

/// The largest |a − b| relative to the largest |b|.
fn rel_err(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1e-30f32, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Every tensor of two flat buffers (in `ranges`) within the stated tolerance.
fn check(what: &str, dense: &[f32], burn: &[f32], ranges: &[(&str, std::ops::Range<usize>)]) -> f32 {
    let mut worst = 0.0f32;
    for (name, r) in ranges {
        let e = rel_err(&dense[r.clone()], &burn[r.clone()]);
        assert!(e <= 1e-5, "{what}: {name}: relative error {e:e}");
        worst = worst.max(e);
    }
    worst
}

fn actor_ranges(l: &ActorLayout) -> Vec<(&'static str, std::ops::Range<usize>)> {
    let mut dense = vec![("node", l.enc.node), ("hidden", l.hidden), ("out", l.out)];
    if let Some([e1, e2]) = l.enc.edge {
        dense.extend([("edge1", e1), ("edge2", e2)]);
    }
    dense.into_iter().flat_map(|(n, d)| {
        let mut v = vec![(n, d.w..d.w + d.d_in * d.d_out)];
        if let Some(b) = d.b {
            v.push((n, b..b + d.d_out));
        }
        v
    }).collect()
}

fn critic_ranges(l: &CriticLayout) -> Vec<(&'static str, std::ops::Range<usize>)> {
    let mut dense = vec![("node", l.enc.node), ("state", l.state), ("action", l.action), ("out", l.out)];
    if let Some([e1, e2]) = l.enc.edge {
        dense.extend([("edge1", e1), ("edge2", e2)]);
    }
    let one: Vec<_> = dense.into_iter().flat_map(|(n, d)| {
        let mut v = vec![(n, d.w..d.w + d.d_in * d.d_out)];
        if let Some(b) = d.b {
            v.push((n, b..b + d.d_out));
        }
        v
    }).collect();
    let mut both = one.clone();
    both.extend(one.into_iter().map(|(n, r)| (n, r.start + l.len..r.end + l.len)));
    both
}

/// `n` random samples of edges as `net` reads them.
fn batch(rng: &mut Rng, n: usize, net: NetConfig, others: impl Fn(usize) -> usize) -> ObsBatch {
    let nodes: Vec<[f32; NODE_DIM]> = (0..n).map(|_| std::array::from_fn(|_| rng.range(-2.0, 3.0))).collect();
    let edges: Vec<Vec<[f32; EDGE_WIDTH]>> = (0..n).map(|i| (0..others(i)).map(|_| std::array::from_fn(|_| rng.range(-3.0, 3.0))).collect()).collect();
    let mut b = ObsBatch::for_net(n, edges.iter().map(Vec::len).max().unwrap_or(0), net);
    nodes.iter().zip(&edges).for_each(|(n, e)| b.push(n, e));
    b
}

#[test]
fn gradients_equal_burns_autodiff() {
    let dev = Device::flex().autodiff();
    let mut rng = Rng::new(31);
    let l2 = 0.05f32;
    let mut worst = (0.0f32, 0.0f32);
    // The paper's two variants, and YANA whose edges add the kinds one-hot, the predicted
    // positions, or both.
    for net in NetConfig::ALL {
        let (edge_embedder, d) = (net.edge_embedder, net.edge_width());
        let (al, cl) = (ActorLayout::new(net), CriticLayout::new(net));
        for (case, n) in [("0 others", 23), ("7 others", 31), ("mixed", 180), ("mixed", 1), ("0 others", 1), ("7 others", 4)] {
            dev.seed(rng.below(1 << 30) as u64);
            let (burn_actor, burn_critic) = (net.init_actor(&dev), net.init_critics(&dev));
            let ob = batch(&mut rng, n, net, |i| match case {
                "0 others" => 0,
                "7 others" => 7,
                _ => (i * 5 + 3) % 8,
            });
            let action: Vec<f32> = (0..n * ACTION_DIM).map(|_| rng.range(-1.0, 1.0)).collect();
            let y: Vec<f32> = (0..n).map(|_| rng.range(-3.0, 2.0)).collect();
            let what = format!("{case}, {n} samples, edge embedder {edge_embedder}, {d} values an edge");
            let (pa, pc) = (al.read(&burn_actor), cl.read_twin(&burn_critic));
            let view = ObsView::of(&ob);

            // The critic loss MSE(Q1, y) + MSE(Q2, y), as crate::reference computes it.
            let obs = ob.to_tensors(&dev);
            let a = Tensor::<2>::from_data(TensorData::new(action.clone(), [n, ACTION_DIM]), &dev);
            let yt: Tensor<3> = Tensor::<2>::from_data(TensorData::new(y.clone(), [n, 1]), &dev).unsqueeze();
            let q = burn_critic.forward(&obs, a);
            let burn_q = values(q.clone());
            let loss = (q - yt).square().mean() * 2.0;
            let grads = GradientsParams::from_grads(loss.backward(), &burn_critic);
            let burn_g = cl.read_twin(&grads_as_module(burn_critic.valid(), &grads));

            let mut g = vec![0.0; 2 * cl.len];
            let mut dense_q = Vec::new();
            for (c, (p, gc)) in pc.chunks(cl.len).zip(g.chunks_mut(cl.len)).enumerate() {
                let mut acts = critic::CriticActs::default();
                critic::forward(p, &cl, view, &action, &mut acts);
                dense_q.extend_from_slice(&acts.q);
                let dq: Vec<f32> = acts.q.iter().zip(&y).map(|(q, y)| 2.0 * (q - y) / n as f32).collect();
                critic::backward(p, &cl, view, &action, &acts, &dq, gc, &mut critic::CriticScratch::default());
                assert!(rel_err(&acts.q, &burn_q[c * n..(c + 1) * n]) <= 1e-5, "{what}: Q{c}");
            }
            worst.0 = worst.0.max(check(&format!("critic, {what}"), &g, &burn_g, &critic_ranges(&cl)));

            // The actor loss −mean Q1(s, tanh(pre)) + l2 · mean(pre²), the critic frozen.
            let pre = burn_actor.forward_preactivation(&obs);
            let burn_pre = values(pre.clone());
            let frozen = burn_critic.clone().no_grad();
            let loss = -frozen.forward_one(&obs, pre.clone().tanh(), 0).mean() + pre.square().mean() * l2;
            let grads = GradientsParams::from_grads(loss.backward(), &burn_actor);
            let burn_g = al.read(&grads_as_module(burn_actor.valid(), &grads));

            let mut acts = actor::ActorActs::default();
            actor::forward(&pa, &al, view, &mut acts);
            assert!(rel_err(&acts.pre, &burn_pre) <= 1e-5, "{what}: actor pre-activations");
            let act: Vec<f32> = acts.pre.iter().map(|p| p.tanh()).collect();
            let mut q1 = critic::CriticActs::default();
            critic::forward(&pc[..cl.len], &cl, view, &act, &mut q1);
            let mut da = vec![0.0; n * ACTION_DIM];
            critic::action_grad(&pc[..cl.len], &cl, &q1, &vec![-1.0 / n as f32; n], &mut da, &mut critic::CriticScratch::default());
            let dpre: Vec<f32> = da.iter().zip(&act).zip(&acts.pre).map(|((d, a), p)| d * (1.0 - a * a) + l2 * p / n as f32).collect();
            let mut g = vec![0.0; al.len];
            actor::backward(&pa, &al, view, &acts, &dpre, &mut g, &mut actor::ActorScratch::default());
            worst.1 = worst.1.max(check(&format!("actor, {what}"), &g, &burn_g, &actor_ranges(&al)));
        }
    }
    eprintln!("worst relative gradient error: critic {:e}, actor {:e}", worst.0, worst.1);
}
