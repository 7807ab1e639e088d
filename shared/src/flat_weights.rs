//! The actor's weights as flat `f32` values: the format of the learner's weight broadcasts.
//!
//! A burnpack record (`Actor::to_bytes`) took about 12 ms to adopt in an actor process, nearly
//! all of it burn deserialising 637 KB; the learner keeps its weights flat anyway
//! (`shared/src/dense/layout.rs`), so it publishes them as they are and an actor takes them
//! straight into the flat buffer its policy runs on.
//!
//! # Format, all little-endian
//! ```text
//! magic    8 bytes  "YANAFLT1"
//! variant  u32      1: edge embedder (YANA), 0: without (YA(n)A, TD3), 2: edge embedder
//!                   reading the kinds one-hot (`td3.edge_types`), 3: reading the predicted
//!                   positions (`td3.edge_prediction`), 4: both; 5-8: 1-4 aggregated by
//!                   attention (`td3.edge_attention`)
//! count    u32      number of f32 values that follow
//! values   count × f32, layer by layer in the order edge1, edge2 (with the edge embedder),
//!          attention (with attention), node, hidden, out; each layer's weight `[in, out]`
//!          row-major, then its bias
//! ```
//! [`is_flat`] tells this format from a burnpack record, so a receiver takes either.

use burn::nn::Linear;
use burn::tensor::{Tensor, TensorData};

use crate::dense::layout::ActorLayout;
use crate::model::{Actor, NetConfig};

/// The first 8 bytes of flat actor weights.
pub const MAGIC: &[u8; 8] = b"YANAFLT1";
const HEADER: usize = 16;

/// Why flat weights could not be adopted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlatWeightsError {
    /// Not flat actor weights (no magic, or shorter than the header).
    #[error("not flat actor weights")]
    NotFlat,
    /// Weights of another network variant.
    #[error("flat weights of variant {in_bytes} ({}), the actor is variant {actor} ({})", variant_name(*in_bytes), variant_name(*actor))]
    Variant {
        /// The variant number in the bytes.
        in_bytes: u32,
        /// The receiving actor's.
        actor: u32,
    },
    /// The value count does not fit the network, or the bytes do not hold it.
    #[error("{found} values (in {bytes} bytes) where the actor has {expected}")]
    Size {
        /// Values the header announces.
        found: usize,
        /// Bytes after the header.
        bytes: usize,
        /// Values the actor has.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("a weight is not finite")]
    NonFinite,
}

/// The format's variant number of `net`.
pub fn variant(net: NetConfig) -> u32 {
    let inputs = match (net.edge_embedder, net.edge_types, net.edge_prediction) {
        (false, _, _) => return 0,
        (true, false, false) => 1,
        (true, true, false) => 2,
        (true, false, true) => 3,
        (true, true, true) => 4,
    };
    if net.edge_attention { inputs + 4 } else { inputs }
}

fn variant_name(v: u32) -> &'static str {
    NetConfig::ALL
        .into_iter()
        .find(|&n| variant(n) == v)
        .map_or("unknown", |n| n.describe())
}

/// Whether `bytes` are flat actor weights (rather than a burnpack record).
pub fn is_flat(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Why actor weights in either form could not be adopted.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// Flat weights that do not fit the actor.
    #[error(transparent)]
    Flat(#[from] FlatWeightsError),
    /// A burnpack record that does not load.
    #[error(transparent)]
    Record(#[from] burn::store::RecordError),
}

/// `actor` with its weights replaced by `bytes` in either form yana writes: flat weights
/// (what the learner broadcasts and the evaluator keeps as each epoch's snapshot, so every
/// `best/` chosen from snapshots) or a burnpack record ([`Actor::to_bytes`], what
/// `export-model` and the checkpoints write).
pub fn load_any(actor: Actor, bytes: &[u8]) -> Result<Actor, WeightsError> {
    if is_flat(bytes) { Ok(load(actor, bytes)?) } else { Ok(actor.load_bytes(bytes)?) }
}

/// The weights in `bytes`, in either form [`load_any`] takes, as flat values in the format's
/// order (which is [`ActorLayout`]'s): flat weights decoded and checked without burn
/// ([`decode`]), a burnpack record loaded into a copy of `template` (whose structure it needs;
/// its values are not used) and read out of it. What an actor's policy adopts.
pub fn decode_any(template: &Actor, bytes: &[u8]) -> Result<Vec<f32>, WeightsError> {
    let layout = ActorLayout::new(template.net_config());
    if is_flat(bytes) {
        Ok(decode(template.net_config(), layout.len, bytes)?)
    } else {
        Ok(layout.read(&template.clone().load_bytes(bytes)?))
    }
}

/// The layers of `actor` in the format's order.
fn layers(actor: &Actor) -> Vec<&Linear> {
    actor.named_layers().into_iter().map(|(_, l)| l).collect()
}

/// Number of values of `net`'s actor.
pub fn len(actor: &Actor) -> usize {
    layers(actor).iter().map(|l| l.weight.shape().num_elements() + l.bias.as_ref().map_or(0, |b| b.shape().num_elements())).sum()
}

/// `values` (the actor's weights in the format's order) as flat weights of variant `net`.
pub fn encode(net: NetConfig, values: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + 4 * values.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&variant(net).to_le_bytes());
    out.extend_from_slice(&(values.len() as u32).to_le_bytes());
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// `actor`'s weights as flat weights (read through burn: for tests and benches; the learner
/// encodes its flat buffer directly with [`encode`]).
pub fn encode_actor(actor: &Actor) -> Vec<u8> {
    let mut v = Vec::with_capacity(len(actor));
    for l in layers(actor) {
        v.extend(l.weight.val().into_data().iter::<f32>());
        if let Some(b) = &l.bias {
            v.extend(b.val().into_data().iter::<f32>());
        }
    }
    encode(actor.net_config(), &v)
}

/// The values of flat weights of variant `net` whose actor has `expected` values, checked as
/// [`load`] checks them, without a burn module: what an actor's policy adopts (it runs on the
/// flat values, `yana_shared::dense`).
pub fn decode(net: NetConfig, expected: usize, bytes: &[u8]) -> Result<Vec<f32>, FlatWeightsError> {
    if !is_flat(bytes) || bytes.len() < HEADER {
        return Err(FlatWeightsError::NotFlat);
    }
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (in_bytes, have) = (u32_at(8), variant(net));
    if in_bytes != have {
        return Err(FlatWeightsError::Variant { in_bytes, actor: have });
    }
    let (found, body) = (u32_at(12) as usize, &bytes[HEADER..]);
    if found != expected || body.len() != 4 * expected {
        return Err(FlatWeightsError::Size { found, bytes: body.len(), expected });
    }
    #[cfg(target_endian = "little")]
    let v: Vec<f32> = bytemuck::pod_collect_to_vec(body);
    #[cfg(not(target_endian = "little"))]
    let v: Vec<f32> = body.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    if v.iter().all(|x| x.is_finite()) { Ok(v) } else { Err(FlatWeightsError::NonFinite) }
}

/// `actor` with its weights replaced by the flat weights in `bytes` (parameter ids kept).
/// Fails, with `actor` unchanged in the caller's copy, if the bytes are not flat weights of
/// this variant and size or hold a non-finite value.
pub fn load(actor: Actor, bytes: &[u8]) -> Result<Actor, FlatWeightsError> {
    let values = decode(actor.net_config(), len(&actor), bytes)?;
    let mut at = 0;
    let mut lin = |l: Linear| {
        let weight = l.weight.map(|t| next(t, &values, &mut at));
        let bias = l.bias.map(|b| b.map(|t| next(t, &values, &mut at)));
        Linear { weight, bias }
    };
    Ok(Actor {
        edge1: actor.edge1.map(&mut lin),
        edge2: actor.edge2.map(&mut lin),
        attention: actor.attention.map(&mut lin),
        node: lin(actor.node),
        hidden: lin(actor.hidden),
        out: lin(actor.out),
    })
}

/// The next `t.shape()` of `values` from `*at`, as a tensor on `t`'s device.
fn next<const D: usize>(t: Tensor<D>, values: &[f32], at: &mut usize) -> Tensor<D> {
    let shape = t.shape();
    let n = shape.num_elements();
    let v = values[*at..*at + n].to_vec();
    *at += n;
    Tensor::from_data(TensorData::new(v, shape), &t.device())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ObsBatch;
    use crate::rng::Rng;
    use burn::tensor::Device;

    #[test]
    fn flat_weights_give_the_same_actor_as_its_burnpack_record() {
        let dev = Device::flex();
        let mut rng = Rng::new(1);
        for net in NetConfig::ALL {
            let trained = net.init_actor(&dev);
            let bytes = encode_actor(&trained);
            assert!(is_flat(&bytes) && !is_flat(&trained.to_bytes().expect("burnpack")));
            let loaded = load(net.init_actor(&dev), &bytes).expect("load");
            let nodes: Vec<[f32; crate::NODE_DIM]> = (0..4).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect();
            let edges: Vec<Vec<[f32; crate::EDGE_WIDTH]>> = (0..4).map(|i| (0..i).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect()).collect();
            let mut obs = ObsBatch::for_net(4, 3, net);
            nodes.iter().zip(&edges).for_each(|(n, e)| obs.push(n, e));
            let obs = obs.to_tensors(&dev);
            let out = |a: &Actor| a.forward(&obs).into_data().try_to_vec::<f32>().expect("f32");
            assert_eq!(out(&trained), out(&loaded));
            // The other variant, a short body, a NaN and a burnpack record are refused.
            let other_net = NetConfig::ALL.into_iter().find(|&o| o != net && o.edge_embedder).expect("another variant");
            let other = other_net.init_actor(&dev);
            assert!(matches!(load(other, &bytes), Err(FlatWeightsError::Variant { .. })));
            assert!(matches!(load(net.init_actor(&dev), &bytes[..bytes.len() - 4]), Err(FlatWeightsError::Size { .. })));
            let mut nan = bytes.clone();
            nan[HEADER..HEADER + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            assert_eq!(load(net.init_actor(&dev), &nan).err(), Some(FlatWeightsError::NonFinite));
            assert_eq!(load(net.init_actor(&dev), &trained.to_bytes().expect("burnpack")).err(), Some(FlatWeightsError::NotFlat));
            // `decode` gives the values in the format's order (encoding them again gives the
            // same bytes) and refuses what `load` refuses.
            let n = len(&trained);
            assert_eq!(encode(net, &decode(net, n, &bytes).expect("decode")), bytes);
            assert!(matches!(decode(other_net, len(&other_net.init_actor(&dev)), &bytes), Err(FlatWeightsError::Variant { .. })));
            assert!(matches!(decode(net, n, &bytes[..bytes.len() - 4]), Err(FlatWeightsError::Size { .. })));
            assert_eq!(decode(net, n, &nan).err(), Some(FlatWeightsError::NonFinite));
            assert_eq!(decode(net, n, b"neither form").err(), Some(FlatWeightsError::NotFlat));
            // `load_any` takes both forms, to the same actions, and refuses either form of the
            // other variant and bytes that are neither.
            let record = trained.to_bytes().expect("burnpack");
            assert_eq!(out(&load_any(net.init_actor(&dev), &bytes).expect("flat")), out(&trained));
            assert_eq!(out(&load_any(net.init_actor(&dev), &record).expect("burnpack")), out(&trained));
            let other = || other_net.init_actor(&dev);
            assert!(matches!(load_any(other(), &bytes), Err(WeightsError::Flat(FlatWeightsError::Variant { .. }))));
            assert!(matches!(load_any(other(), &record), Err(WeightsError::Record(_))));
            assert!(matches!(load_any(net.init_actor(&dev), b"neither form"), Err(WeightsError::Record(_))));
            // `decode_any` gives both forms' values, the same ones, and refuses what `load_any`
            // refuses.
            let template = net.init_actor(&dev);
            assert_eq!(encode(net, &decode_any(&template, &bytes).expect("flat")), bytes);
            assert_eq!(encode(net, &decode_any(&template, &record).expect("burnpack")), bytes);
            assert!(matches!(decode_any(&other(), &bytes), Err(WeightsError::Flat(FlatWeightsError::Variant { .. }))));
            assert!(matches!(decode_any(&other(), &record), Err(WeightsError::Record(_))));
            assert!(matches!(decode_any(&template, b"neither form"), Err(WeightsError::Record(_))));
        }
    }
}
