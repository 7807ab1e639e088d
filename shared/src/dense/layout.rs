//! Where each weight of the actor (Table 1) and of one critic (Table 2) sits in a flat `f32`
//! buffer, and the conversions between those buffers and burn's modules.
//!
//! The dense pass keeps every network as one flat buffer (an actor, or both critics as
//! `[critic 0 | critic 1]`), so that Adam and the soft updates are single loops and a critic's
//! parameters are one contiguous slice that a thread can own. Each layer's weight is
//! row-major `[in, out]`, as burn's `Linear` stores it. burn's modules stay the format of
//! checkpoints and of the published weights: [`ActorLayout::read`] / [`ActorLayout::write`]
//! (and the twin-critic pair) copy between the two, keeping the modules' parameter ids.

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Tensor, TensorData};
use crate::model::{Actor, NetConfig, TwinCritic, TwinLinear, DECODER_HIDDEN, EDGE_EMBED, EDGE_HIDDEN, NODE_EMBED};
use crate::{ACTION_DIM, NODE_DIM};

/// One dense layer's place in a flat buffer: weight `[d_in, d_out]` at `w`, bias `[d_out]` at
/// `b` (if it has one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dense {
    /// Input width.
    pub d_in: usize,
    /// Output width.
    pub d_out: usize,
    /// Offset of the weight.
    pub w: usize,
    /// Offset of the bias, if any.
    pub b: Option<usize>,
}

impl Dense {
    /// Allocates the layer at `*at`, moving `*at` past it.
    fn at(at: &mut usize, d_in: usize, d_out: usize, bias: bool) -> Self {
        let w = *at;
        *at += d_in * d_out;
        let b = bias.then(|| {
            let b = *at;
            *at += d_out;
            b
        });
        Self { d_in, d_out, w, b }
    }

    /// The weight, `[d_in, d_out]`.
    pub fn w<'a>(&self, p: &'a [f32]) -> &'a [f32] {
        &p[self.w..self.w + self.d_in * self.d_out]
    }

    /// The weight, writable.
    pub fn w_mut<'a>(&self, p: &'a mut [f32]) -> &'a mut [f32] {
        &mut p[self.w..self.w + self.d_in * self.d_out]
    }

    /// The bias, `[d_out]`.
    ///
    /// # Panics
    /// If the layer has none (the critic's action path).
    pub fn b<'a>(&self, p: &'a [f32]) -> &'a [f32] {
        let b = self.b.expect("a layer with a bias");
        &p[b..b + self.d_out]
    }

    /// The bias, writable.
    ///
    /// # Panics
    /// If the layer has none.
    pub fn b_mut<'a>(&self, p: &'a mut [f32]) -> &'a mut [f32] {
        let b = self.b.expect("a layer with a bias");
        &mut p[b..b + self.d_out]
    }
}

/// The node encoder and the edge embedder, shared in shape by the actor and the critics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EncoderLayout {
    /// Edge encoder 7→40 (10→40 with edge types) and 40→80, `None` without the edge embedder.
    pub edge: Option<[Dense; 2]>,
    /// The attention score 80→1 (no bias), with `td3.edge_attention` only: the edge
    /// embedder aggregates by attention instead of max.
    pub attention: Option<Dense>,
    /// Node encoder 25→400.
    pub node: Dense,
}

impl EncoderLayout {
    fn at(at: &mut usize, net: NetConfig) -> Self {
        let edge = net.edge_embedder.then(|| [Dense::at(at, net.edge_width(), EDGE_HIDDEN, true), Dense::at(at, EDGE_HIDDEN, EDGE_EMBED, true)]);
        let attention = (net.edge_embedder && net.edge_attention).then(|| Dense::at(at, EDGE_EMBED, 1, false));
        Self { edge, attention, node: Dense::at(at, NODE_DIM, NODE_EMBED, true) }
    }

    /// Width of the state embedding: 480 with the edge embedder, 400 without.
    pub fn width(&self) -> usize {
        NODE_EMBED + if self.edge.is_some() { EDGE_EMBED } else { 0 }
    }
}

/// The actor of Table 1 in a flat buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActorLayout {
    /// Encoders.
    pub enc: EncoderLayout,
    /// Decoder hidden layer (480 or 400 → 300).
    pub hidden: Dense,
    /// Output layer (300 → 2), before the tanh.
    pub out: Dense,
    /// Length of the buffer.
    pub len: usize,
}

impl ActorLayout {
    /// The layout of `net`'s actor.
    pub fn new(net: NetConfig) -> Self {
        let mut at = 0;
        let enc = EncoderLayout::at(&mut at, net);
        let hidden = Dense::at(&mut at, enc.width(), DECODER_HIDDEN, true);
        let out = Dense::at(&mut at, DECODER_HIDDEN, ACTION_DIM, true);
        Self { enc, hidden, out, len: at }
    }

    /// The layers paired with the module's, in one order.
    fn pairs<'a>(&self, a: &'a Actor) -> Vec<(Dense, &'a Linear)> {
        let mut v = Vec::with_capacity(6);
        if let (Some([e1, e2]), Some(l1), Some(l2)) = (self.enc.edge, &a.edge1, &a.edge2) {
            v.extend([(e1, l1), (e2, l2)]);
        }
        if let (Some(d), Some(l)) = (self.enc.attention, &a.attention) {
            v.push((d, l));
        }
        v.extend([(self.enc.node, &a.node), (self.hidden, &a.hidden), (self.out, &a.out)]);
        v
    }

    /// The actor's weights as a flat buffer.
    ///
    /// # Panics
    /// If `actor` is another variant than this layout's.
    pub fn read(&self, actor: &Actor) -> Vec<f32> {
        assert_eq!(Self::new(actor.net_config()), *self, "actor variant");
        let mut flat = vec![0.0; self.len];
        for (d, l) in self.pairs(actor) {
            d.w_mut(&mut flat).copy_from_slice(&values(&l.weight));
            if let Some(b) = &l.bias {
                d.b_mut(&mut flat).copy_from_slice(&values(b));
            }
        }
        flat
    }

    /// `template` with its weights replaced by `flat` (its parameter ids and devices kept).
    ///
    /// # Panics
    /// If `flat` is not `self.len` long or `template` is another variant.
    pub fn write(&self, template: Actor, flat: &[f32]) -> Actor {
        assert_eq!(flat.len(), self.len, "flat actor length");
        assert_eq!(Self::new(template.net_config()), *self, "actor variant");
        let lin = |l: Linear, d: Dense| Linear {
            weight: replaced(l.weight, d.w(flat)),
            bias: l.bias.map(|b| replaced(b, d.b(flat))),
        };
        let edge = self.enc.edge;
        Actor {
            edge1: template.edge1.zip(edge).map(|(l, [d, _])| lin(l, d)),
            edge2: template.edge2.zip(edge).map(|(l, [_, d])| lin(l, d)),
            attention: template.attention.zip(self.enc.attention).map(|(l, d)| lin(l, d)),
            node: lin(template.node, self.enc.node),
            hidden: lin(template.hidden, self.hidden),
            out: lin(template.out, self.out),
        }
    }
}

/// One critic of Table 2 in a flat buffer; the twin critics are two of them back to back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CriticLayout {
    /// Encoders.
    pub enc: EncoderLayout,
    /// TFC layer, state path (480 or 400 → 300), with the layer's one bias.
    pub state: Dense,
    /// TFC layer, action path (2 → 300), no bias.
    pub action: Dense,
    /// Output layer (300 → 1).
    pub out: Dense,
    /// Length of one critic's buffer (the twin buffer is twice this).
    pub len: usize,
}

impl CriticLayout {
    /// The layout of one of `net`'s critics.
    pub fn new(net: NetConfig) -> Self {
        let mut at = 0;
        let enc = EncoderLayout::at(&mut at, net);
        let state = Dense::at(&mut at, enc.width(), DECODER_HIDDEN, true);
        let action = Dense::at(&mut at, ACTION_DIM, DECODER_HIDDEN, false);
        let out = Dense::at(&mut at, DECODER_HIDDEN, 1, true);
        Self { enc, state, action, out, len: at }
    }

    fn pairs<'a>(&self, c: &'a TwinCritic) -> Vec<(Dense, &'a TwinLinear)> {
        let mut v = Vec::with_capacity(7);
        if let (Some([e1, e2]), Some(l1), Some(l2)) = (self.enc.edge, &c.edge1, &c.edge2) {
            v.extend([(e1, l1), (e2, l2)]);
        }
        if let (Some(d), Some(l)) = (self.enc.attention, &c.attention) {
            v.push((d, l));
        }
        v.extend([(self.enc.node, &c.node), (self.state, &c.state), (self.action, &c.action), (self.out, &c.out)]);
        v
    }

    /// Both critics' weights as one flat buffer `[critic 0 | critic 1]` (burn stacks them on
    /// a leading axis of every tensor instead).
    ///
    /// # Panics
    /// If `critics` is another variant than this layout's.
    pub fn read_twin(&self, critics: &TwinCritic) -> Vec<f32> {
        assert_eq!(Self::new(critics.net_config()), *self, "critic variant");
        let mut flat = vec![0.0; 2 * self.len];
        let (c0, c1) = flat.split_at_mut(self.len);
        for (d, l) in self.pairs(critics) {
            let w = values(&l.weight);
            let (w0, w1) = w.split_at(w.len() / 2);
            d.w_mut(c0).copy_from_slice(w0);
            d.w_mut(c1).copy_from_slice(w1);
            if let Some(b) = &l.bias {
                let b = values(b);
                let (b0, b1) = b.split_at(b.len() / 2);
                d.b_mut(c0).copy_from_slice(b0);
                d.b_mut(c1).copy_from_slice(b1);
            }
        }
        flat
    }

    /// `template` with both critics' weights replaced by `flat` (`[critic 0 | critic 1]`),
    /// its parameter ids and devices kept.
    ///
    /// # Panics
    /// If `flat` is not `2 * self.len` long or `template` is another variant.
    pub fn write_twin(&self, template: TwinCritic, flat: &[f32]) -> TwinCritic {
        assert_eq!(flat.len(), 2 * self.len, "flat twin critic length");
        assert_eq!(Self::new(template.net_config()), *self, "critic variant");
        let (c0, c1) = flat.split_at(self.len);
        let both = |a: &[f32], b: &[f32]| [a, b].concat();
        let lin = |l: TwinLinear, d: Dense| TwinLinear {
            weight: replaced(l.weight, &both(d.w(c0), d.w(c1))),
            bias: l.bias.map(|b| replaced(b, &both(d.b(c0), d.b(c1)))),
        };
        let edge = self.enc.edge;
        TwinCritic {
            edge1: template.edge1.zip(edge).map(|(l, [d, _])| lin(l, d)),
            edge2: template.edge2.zip(edge).map(|(l, [_, d])| lin(l, d)),
            attention: template.attention.zip(self.enc.attention).map(|(l, d)| lin(l, d)),
            node: lin(template.node, self.enc.node),
            state: lin(template.state, self.state),
            action: lin(template.action, self.action),
            out: lin(template.out, self.out),
        }
    }
}

/// A parameter's values, row-major.
fn values<const D: usize>(p: &Param<Tensor<D>>) -> Vec<f32> {
    p.val().into_data().convert::<f32>().try_into_vec::<f32>().expect("an f32 parameter")
}

/// `p` (its id kept) holding `v` in its shape and on its device.
fn replaced<const D: usize>(p: Param<Tensor<D>>, v: &[f32]) -> Param<Tensor<D>> {
    p.map(|t| {
        assert_eq!(t.shape().num_elements(), v.len(), "parameter size");
        Tensor::from_data(TensorData::new(v.to_vec(), t.shape()), &t.device())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::{Module, ModuleVisitor};
    use burn::tensor::Device;

    #[test]
    fn layouts_cover_every_parameter_once_and_round_trip() {
        let dev = Device::flex();
        for net in [NetConfig::new(true), NetConfig::new(false), NetConfig::with_edges(true, false, true)] {
            let (actor, critics) = (net.init_actor(&dev), net.init_critics(&dev));
            let (al, cl) = (ActorLayout::new(net), CriticLayout::new(net));
            assert_eq!(al.len, actor.num_params());
            assert_eq!(2 * cl.len, critics.num_params());
            // Every parameter lands somewhere distinct: the flat buffers hold the same multiset.
            let sorted = |mut v: Vec<f32>| {
                v.sort_by(f32::total_cmp);
                v
            };
            struct All(Vec<f32>);
            impl ModuleVisitor for All {
                fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                    self.0.extend(values(p));
                }
            }
            let (mut a, mut c) = (All(vec![]), All(vec![]));
            actor.visit(&mut a);
            critics.visit(&mut c);
            let (fa, fc) = (al.read(&actor), cl.read_twin(&critics));
            assert_eq!(sorted(fa.clone()), sorted(a.0));
            assert_eq!(sorted(fc.clone()), sorted(c.0));
            // Critic g's slice of the stacked state weight is its [in, out] block.
            let w = values(&critics.state.weight);
            let n = cl.state.d_in * cl.state.d_out;
            assert_eq!(cl.state.w(&fc[cl.len..]), &w[n..]);
            // Writing other values back keeps the ids and gives those values.
            let shifted: Vec<f32> = fa.iter().map(|v| v + 1.0).collect();
            let id = actor.hidden.weight.id;
            let moved = al.write(actor, &shifted);
            assert_eq!(moved.hidden.weight.id, id);
            assert_eq!(al.read(&moved), shifted);
            let shifted: Vec<f32> = fc.iter().map(|v| v * 2.0).collect();
            assert_eq!(cl.read_twin(&cl.write_twin(critics, &shifted)), shifted);
        }
    }
}
