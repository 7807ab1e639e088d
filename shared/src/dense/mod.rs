//! A hand-derived forward and backward pass of the paper's networks on flat `f32` weights
//! ([`layout`]), without burn's tensors: matrix products straight through the `gemm` crate
//! ([`gemm`]), bias + CELU fused into each product's epilogue ([`elementwise`]), the max over
//! agents with its argmax kept for the backward pass ([`encoder`]), and activations in buffers
//! that are reused from call to call, so that a pass allocates nothing once the buffers have
//! grown to the batch.
//!
//! Two users: the actors' inference ([`actor::forward`] in `yana_actor::policy`, the same
//! values as burn's `Actor::forward` bit for bit, a test says so) and the learner's TD3 update
//! (`yana_learner::dense` adds the critic and Adam's moments; its gradients are checked against
//! burn's autodiff there). Every function here is pure: weights and inputs in, activations and
//! gradients out.

pub mod actor;
pub mod elementwise;
pub mod encoder;
pub mod gemm;
pub mod layout;

use std::ops::Range;
use crate::model::ObsBatch;
use crate::NODE_DIM;

/// A batch of ego observations (or some of its rows) as slices.
#[derive(Clone, Copy, Debug)]
pub struct ObsView<'a> {
    /// Samples B.
    pub n: usize,
    /// Edge slots per sample K.
    pub k: usize,
    /// Values per edge D (7, 10 with edge types, 11 with the prediction, 14 with both).
    pub d: usize,
    /// `[B, 25]`.
    pub node: &'a [f32],
    /// `[B, K, D]`.
    pub edges: &'a [f32],
    /// `[B, K]`, `None`: every slot takes part in the aggregation.
    pub mask: Option<&'a [f32]>,
}

impl<'a> ObsView<'a> {
    /// The whole batch.
    pub fn of(b: &'a ObsBatch) -> Self {
        Self { n: b.n, k: b.k, d: b.d, node: &b.node, edges: &b.edges, mask: b.mask.as_deref() }
    }

    /// Samples `r` only.
    pub fn rows(self, r: Range<usize>) -> Self {
        let (k, d) = (self.k, self.d);
        Self {
            n: r.len(),
            k,
            d,
            node: &self.node[r.start * NODE_DIM..r.end * NODE_DIM],
            edges: &self.edges[r.start * k * d..r.end * k * d],
            mask: self.mask.map(|m| &m[r.start * k..r.end * k]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::actor::{forward, ActorActs};
    use super::layout::ActorLayout;
    use super::ObsView;
    use crate::model::{NetConfig, ObsBatch};
    use crate::rng::Rng;
    use crate::{EDGE_WIDTH, NODE_DIM};
    use burn::tensor::Device;

    /// The actors' inference runs on the dense pass and not on burn's module: every action it
    /// gives must be the one burn's `Actor::forward` gives, bit for bit, or a committed result
    /// would no longer be what its command reproduces. Every variant, batches of 1 to 64
    /// samples (a scene's robots, up to four times the most a config allows) with 0 to 31 other
    /// agents, masked and padded, inputs from small to saturating.
    #[test]
    fn the_dense_actor_gives_burns_actions_bit_for_bit() {
        let dev = Device::flex();
        let mut rng = Rng::new(17);
        let (mut compared, mut cases) = (0, 0);
        for net in NetConfig::ALL {
            let lay = ActorLayout::new(net);
            for n in [1, 2, 3, 4, 7, 12, 16, 33, 64] {
                for others in [0, 1, 3, 8, 15, 31] {
                    dev.seed(rng.below(1 << 30) as u64);
                    let actor = net.init_actor(&dev);
                    let scale = [0.1, 1.0, 30.0][cases % 3];
                    let mut batch = ObsBatch::for_net(n, others, net);
                    for i in 0..n {
                        let node: [f32; NODE_DIM] = std::array::from_fn(|_| scale * rng.range(-1.0, 1.0));
                        // Every other sample has fewer others than the batch's slots (padding),
                        // and with 0 others the batch is masked.
                        let k = if i % 2 == 0 { others } else { others / 2 };
                        let edges: Vec<[f32; EDGE_WIDTH]> = (0..k).map(|_| std::array::from_fn(|_| scale * rng.range(-1.0, 1.0))).collect();
                        batch.push(&node, &edges);
                    }
                    let burn: Vec<f32> = actor.forward(&batch.to_tensors(&dev)).into_data().try_to_vec::<f32>().expect("f32");
                    let mut acts = ActorActs::default();
                    forward(&lay.read(&actor), &lay, ObsView::of(&batch), &mut acts);
                    let dense: Vec<f32> = acts.pre.iter().map(|p| p.tanh()).collect();
                    assert_eq!(dense.len(), burn.len());
                    for (i, (d, b)) in dense.iter().zip(&burn).enumerate() {
                        assert_eq!(d.to_bits(), b.to_bits(), "{} with {n} samples, {others} others: value {i}: dense {d} burn {b}", net.describe());
                    }
                    compared += dense.len();
                    cases += 1;
                }
            }
        }
        assert_eq!(compared, NetConfig::ALL.len() * 6 * 2 * [1, 2, 3, 4, 7, 12, 16, 33, 64].iter().sum::<usize>());
    }
}
