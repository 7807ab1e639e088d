//! The networks of Section 4.2: the actor (Table 1) and the twin critics (Table 2), one
//! definition for training (the learner, on an autodiff device) and inference (the actor
//! process, on a plain device).
//!
//! # Edge embedder and padding
//! A batch of ego samples has a different number of other agents per sample. Edges are padded
//! to the batch's largest count `K` ([`ObsBatch`]). [`ObsBatch::pack`] pads a sample that
//! has at least one other agent with *copies of its first edge*: max is idempotent, so the
//! copies cannot change the aggregated embedding (nor its gradient, since every copy is the
//! same function of the weights), and no mask is needed. A sample with no other agents gets
//! zero rows and a mask row of zeros, and the masked-out slots are set to −1 before the max.
//! Attention (`td3.edge_attention`) is not idempotent (a copy would double its agent's
//! weight), so a batch for it ([`ObsBatch::for_net`]) pads with masked-out zero rows instead.
//!
//! **An ego with no other robots gets an edge embedding of −1 in all 80 entries.** CELU
//! outputs lie in (−1, ∞), so −1 is the identity of max over that range: the embedding of the
//! empty set is the limit below every set's embedding, and adding an agent can only raise it.
//!
//! # Twin critics in one pass
//! [`TwinCritic`] holds both critics of TD3 with their weights stacked on a leading axis of
//! size 2 (`[2, in, out]`). Slice `g` of every parameter is exactly the network of Table 2;
//! stacking only lets one batched matrix product and one CELU serve both critics, which halves
//! the number of tensor operations in the critic update (see `learner/PERF.md`).

use burn::module::{Module, Param};
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::{Bytes, Device, Tensor, TensorData};
use burn::store::{ModuleRecord, RecordError};

use crate::config::Td3Config;
use crate::{ACTION_DIM, EDGE_DIM, EDGE_KINDS, EDGE_WIDTH, NODE_DIM};

/// Width of the edge encoder's hidden layer (Table 1: 40).
pub const EDGE_HIDDEN: usize = 40;
/// Width of one agent's edge embedding (Table 1: 80).
pub const EDGE_EMBED: usize = 80;
/// Width of the node encoder (Table 1: 400).
pub const NODE_EMBED: usize = 400;
/// Width of the decoders' hidden layer (Tables 1–2: 300).
pub const DECODER_HIDDEN: usize = 300;

/// CELU with α = 1: one backend operation with its own backward (`crate::kernels::celu`).
pub use crate::kernels::celu::celu;
/// The max over other agents: one backend operation with its own backward (`crate::kernels::agent_max`).
pub use crate::kernels::agent_max::agent_max;
/// Attention over other agents (`td3.edge_attention`): one backend operation with its own
/// backward (`crate::kernels::agent_attention`).
pub use crate::kernels::agent_attention::agent_attention;

/// How far below every real score a masked-out slot's attention score is put (its weight is
/// then exactly 0; a sample with no other agents weighs its masked slots alike).
pub const MASKED_SCORE: f32 = 1e9;

/// Which values of a computed edge a batch copies: up to two `(start, end)` column ranges,
/// in order (an empty one is `(0, 0)`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EdgeColumns(pub [(usize, usize); 2]);

impl EdgeColumns {
    /// The first `d` values.
    pub const fn first(d: usize) -> Self {
        Self([(0, d), (0, 0)])
    }

    /// How many values these are.
    pub fn width(&self) -> usize {
        self.0.iter().map(|(a, b)| b - a).sum()
    }

    /// One past the last column read.
    fn end(&self) -> usize {
        self.0.iter().map(|&(_, b)| b).max().unwrap_or(0)
    }
}

/// A batch of ego observations: node features and padded edge features.
///
/// Built from plain `f32` buffers with [`ObsBatch::pack`] (or by hand), then moved to a device
/// with [`ObsBatch::to_tensors`].
#[derive(Clone, Debug, PartialEq)]
pub struct ObsBatch {
    /// Number of ego samples B.
    pub n: usize,
    /// Edge slots per sample K, at least 1.
    pub k: usize,
    /// Values per edge D: the paper's 7, 10 with the kinds one-hot, 11 with the prediction, 14
    /// with both ([`NetConfig::edge_width`]).
    pub d: usize,
    /// Which of each pushed edge's values [`ObsBatch::push`] copies (`d` of them).
    pub columns: EdgeColumns,
    /// Node features, row-major `[B, 25]`.
    pub node: Vec<f32>,
    /// Edge features, row-major `[B, K, D]`.
    pub edges: Vec<f32>,
    /// `[B, K]`: 1 for a slot whose content takes part in the aggregation (max or attention), 0 for one that does not.
    /// `None` means every slot takes part (the packer pads with copies, so it is only needed
    /// when some sample has no other agents at all, or with [`Self::pad_masked`]).
    pub mask: Option<Vec<f32>>,
    /// Pad a sample's free slots with masked-out zero rows rather than copies of its first
    /// edge (attention's batches: [`NetConfig::edge_attention`]).
    pub pad_masked: bool,
}

impl Default for ObsBatch {
    fn default() -> Self {
        Self { n: 0, k: 1, d: EDGE_DIM, columns: EdgeColumns::first(EDGE_DIM), node: Vec::new(), edges: Vec::new(), mask: None, pad_masked: false }
    }
}

impl ObsBatch {
    /// Packs ego samples `(node features, edges of the other agents)`, every value of each
    /// edge (`D = W`); see the module docs for the padding rule.
    pub fn pack<'a, const W: usize>(samples: impl IntoIterator<Item = (&'a [f32; NODE_DIM], &'a [[f32; W]])>) -> Self {
        let samples: Vec<_> = samples.into_iter().collect();
        let k = samples.iter().map(|(_, e)| e.len()).max().unwrap_or(0).max(1);
        let mut out = Self::with_capacity(samples.len(), k, W);
        for (node, edges) in samples {
            out.push(node, edges);
        }
        out
    }

    /// An empty batch for `net`'s networks with room for `n` samples of `k` edge slots: each
    /// pushed edge gives the values `net` reads ([`NetConfig::edge_columns`]), padded as `net`'s
    /// aggregation needs.
    pub fn for_net(n: usize, k: usize, net: NetConfig) -> Self {
        Self { pad_masked: net.edge_embedder && net.edge_attention, ..Self::with_columns(n, k, net.edge_columns()) }
    }

    /// An empty batch with room for `n` samples of `k` edge slots of the first `d` values of
    /// each pushed edge.
    pub fn with_capacity(n: usize, k: usize, d: usize) -> Self {
        Self::with_columns(n, k, EdgeColumns::first(d))
    }

    fn with_columns(n: usize, k: usize, columns: EdgeColumns) -> Self {
        let d = columns.width();
        Self {
            n: 0,
            k: k.max(1),
            d,
            columns,
            node: Vec::with_capacity(n * NODE_DIM),
            edges: Vec::with_capacity(n * k.max(1) * d),
            mask: None,
            pad_masked: false,
        }
    }

    /// Appends one sample: its node features and the [`Self::columns`] of each edge.
    /// `edges.len()` must not exceed `self.k`, nor the columns the edges' width.
    pub fn push<const W: usize>(&mut self, node: &[f32; NODE_DIM], edges: &[[f32; W]]) {
        assert!(edges.len() <= self.k, "{} edges in a batch of {} slots", edges.len(), self.k);
        assert!(self.columns.end() <= W, "edges of {W} values in a batch of {:?}", self.columns);
        self.node.extend_from_slice(node);
        let (cols, free) = (self.columns.0, self.k - edges.len());
        // Free slots hold copies of the first edge where the aggregation allows it (the max),
        // else masked-out zeros (attention, or a sample with no edge to copy).
        let copied = edges.first().filter(|_| !self.pad_masked);
        let out = &mut self.edges;
        let mut put = |e: &[f32; W]| cols.iter().for_each(|&(a, b)| out.extend_from_slice(&e[a..b]));
        edges.iter().for_each(&mut put);
        match copied {
            Some(first) => (0..free).for_each(|_| put(first)),
            None => out.extend(std::iter::repeat_n(0.0, free * self.d)),
        }
        let masked = if copied.is_some() { 0 } else { free };
        if masked > 0 || self.mask.is_some() {
            let (n, k) = (self.n, self.k);
            let mask = self.mask.get_or_insert_with(|| vec![1.0; n * k]);
            mask.extend(std::iter::repeat_n(1.0, k - masked));
            mask.extend(std::iter::repeat_n(0.0, masked));
        }
        self.n += 1;
    }

    /// The batch as tensors on `device`.
    pub fn to_tensors(&self, device: &Device) -> Obs {
        let (n, k, d) = (self.n, self.k, self.d);
        Obs {
            node: Tensor::from_data(TensorData::new(self.node.clone(), [n, NODE_DIM]), device),
            edges: Tensor::from_data(TensorData::new(self.edges.clone(), [n, k, d]), device),
            mask: self
                .mask
                .as_ref()
                .map(|m| Tensor::from_data(TensorData::new(m.clone(), [n, k, 1]), device)),
        }
    }
}

/// A batch of ego observations as tensors.
#[derive(Clone, Debug)]
pub struct Obs {
    /// `[B, 25]` node features.
    pub node: Tensor<2>,
    /// `[B, K, D]` edge features (D = 7, or 10 with edge types).
    pub edges: Tensor<3>,
    /// `[B, K, 1]`: 1 where a slot takes part in the aggregation, 0 where not; `None`: all take part.
    pub mask: Option<Tensor<3>>,
}

/// Sets the masked-out slots of `h` (`[.., B, K, C]`, CELU outputs) to −1, the identity of
/// the max over CELU's range. `mask` is `[B, K, 1]`.
fn apply_mask<const D: usize>(h: Tensor<D>, mask: &Option<Tensor<3>>) -> Tensor<D> {
    match mask {
        None => h,
        Some(m) => {
            let m: Tensor<D> = m.clone().unsqueeze();
            h * m.clone() + (m - 1.0)
        }
    }
}

/// Sets the attention scores of masked-out slots (`s`: `[.., B, K, 1]`) to −[`MASKED_SCORE`]:
/// `s · m + (m − 1) · MASKED_SCORE`. `mask` is `[B, K, 1]`.
fn mask_scores<const D: usize>(s: Tensor<D>, mask: &Option<Tensor<3>>) -> Tensor<D> {
    match mask {
        None => s,
        Some(m) => {
            let m: Tensor<D> = m.clone().unsqueeze();
            s * m.clone() + (m - 1.0) * MASKED_SCORE
        }
    }
}

/// Which network variant: with the edge embedder (YANA) or without it (YA(n)A and TD3),
/// whether the edge embedder reads the kinds one-hot and the constant-velocity prediction,
/// and whether it aggregates by max (the paper) or by attention.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetConfig {
    /// Use the edge embedder; `false` drops it and the decoder sees only the 400 node features.
    pub edge_embedder: bool,
    /// The edge embedder's first layer reads 10 values per edge, the paper's 7 then the kinds
    /// one-hot (`td3.edge_types`); `false`: the paper's 7.
    pub edge_types: bool,
    /// The edge embedder's first layer also reads where the other agent will be at constant
    /// velocity (`td3.edge_prediction`, [`crate::EDGE_PREDICTION`] values after the kinds).
    pub edge_prediction: bool,
    /// The edge embedder aggregates the other agents by attention (`td3.edge_attention`: a
    /// softmax over a learned score of each embedding, then their weighted sum); `false`: by
    /// the paper's max.
    pub edge_attention: bool,
}

impl From<&Td3Config> for NetConfig {
    fn from(t: &Td3Config) -> Self {
        Self { edge_embedder: t.edge_embedder, edge_types: t.edge_types, edge_prediction: t.edge_prediction, edge_attention: t.edge_attention }
    }
}

impl NetConfig {
    /// The paper's variants: with the edge embedder (YANA) or without (YA(n)A, TD3), the
    /// edges' 7 values.
    pub const fn new(edge_embedder: bool) -> Self {
        Self { edge_embedder, edge_types: false, edge_prediction: false, edge_attention: false }
    }

    /// The edge embedder with edge types (`types`) and predicted positions (`prediction`),
    /// aggregated by attention (`attention`) or max.
    pub const fn with_edges(types: bool, prediction: bool, attention: bool) -> Self {
        Self { edge_embedder: true, edge_types: types, edge_prediction: prediction, edge_attention: attention }
    }

    /// Every variant: without the edge embedder, then with it and each choice of edge inputs,
    /// aggregated by max, then the same by attention.
    pub const ALL: [Self; 9] = [
        Self::new(false),
        Self::new(true),
        Self::with_edges(true, false, false),
        Self::with_edges(false, true, false),
        Self::with_edges(true, true, false),
        Self::with_edges(false, false, true),
        Self::with_edges(true, false, true),
        Self::with_edges(false, true, true),
        Self::with_edges(true, true, true),
    ];

    /// The variant in words, for messages.
    pub fn describe(&self) -> &'static str {
        match (self.edge_embedder, self.edge_types, self.edge_prediction, self.edge_attention) {
            (false, _, _, _) => "without the edge embedder",
            (true, false, false, false) => "with the edge embedder",
            (true, true, false, false) => "with the edge embedder and edge types",
            (true, false, true, false) => "with the edge embedder and predicted positions",
            (true, true, true, false) => "with the edge embedder, edge types and predicted positions",
            (true, false, false, true) => "with the edge embedder by attention",
            (true, true, false, true) => "with the edge embedder by attention and edge types",
            (true, false, true, true) => "with the edge embedder by attention and predicted positions",
            (true, true, true, true) => "with the edge embedder by attention, edge types and predicted positions",
        }
    }

    /// The values of a computed edge ([`crate::features::Edge`]) the networks read, in order:
    /// up to two ranges of columns, the paper's 7 (and the kinds), then the prediction.
    pub fn edge_columns(&self) -> EdgeColumns {
        let first = EDGE_DIM + if self.edge_types { EDGE_KINDS } else { 0 };
        let prediction = if self.edge_prediction { (EDGE_DIM + EDGE_KINDS, EDGE_WIDTH) } else { (0, 0) };
        EdgeColumns([(0, first), prediction])
    }

    /// Values per edge the networks read: 7, 10 with edge types, 11 with the prediction, 14
    /// with both.
    pub fn edge_width(&self) -> usize {
        self.edge_columns().width()
    }

    /// The variant whose edge embedder's first layer takes `edge_inputs` values per edge
    /// (`None`: no edge embedder) and that has an attention score layer or not, as read back
    /// from a network's weights; `None` for a combination no variant has.
    fn of_edge_inputs(edge_inputs: Option<usize>, attention: bool) -> Option<Self> {
        Self::ALL.into_iter().find(|n| {
            if n.edge_embedder { Some(n.edge_width()) == edge_inputs && n.edge_attention == attention } else { edge_inputs.is_none() && !attention }
        })
    }

    /// Width of the state embedding the decoders see: 480 with the edge embedder, 400 without.
    pub fn state_width(&self) -> usize {
        NODE_EMBED + if self.edge_embedder { EDGE_EMBED } else { 0 }
    }

    /// A freshly initialised actor (PyTorch's default `nn.Linear` initialisation).
    pub fn init_actor(&self, device: &Device) -> Actor {
        let lin = |i, o| LinearConfig::new(i, o).init(device);
        Actor {
            edge1: self.edge_embedder.then(|| lin(self.edge_width(), EDGE_HIDDEN)),
            edge2: self.edge_embedder.then(|| lin(EDGE_HIDDEN, EDGE_EMBED)),
            attention: (self.edge_embedder && self.edge_attention).then(|| LinearConfig::new(EDGE_EMBED, 1).with_bias(false).init(device)),
            node: lin(NODE_DIM, NODE_EMBED),
            hidden: lin(self.state_width(), DECODER_HIDDEN),
            out: lin(DECODER_HIDDEN, ACTION_DIM),
        }
    }

    /// Freshly initialised twin critics, independently initialised.
    pub fn init_critics(&self, device: &Device) -> TwinCritic {
        let w = self.state_width();
        TwinCritic {
            edge1: self.edge_embedder.then(|| TwinLinear::init(self.edge_width(), EDGE_HIDDEN, true, device)),
            edge2: self.edge_embedder.then(|| TwinLinear::init(EDGE_HIDDEN, EDGE_EMBED, true, device)),
            attention: (self.edge_embedder && self.edge_attention).then(|| TwinLinear::init(EDGE_EMBED, 1, false, device)),
            node: TwinLinear::init(NODE_DIM, NODE_EMBED, true, device),
            state: TwinLinear::init(w, DECODER_HIDDEN, true, device),
            // The TFC sum has one bias: the state path's. The action path has none.
            action: TwinLinear::init_fan_in(ACTION_DIM, DECODER_HIDDEN, false, w + ACTION_DIM, device),
            out: TwinLinear::init(DECODER_HIDDEN, 1, true, device),
        }
    }
}

/// The actor, Table 1: edge encoder 7→40→80 (CELU, shared over agents, max), node encoder
/// 25→400 (CELU), decoder 480→300 (CELU) →2 (tanh). Without the edge embedder the decoder
/// starts at 400. With attention (`td3.edge_attention`) a score 80→1 of each agent's
/// embedding weighs the agents instead of the max.
#[derive(Module, Debug)]
pub struct Actor {
    /// Edge encoder, first layer (7→40).
    pub edge1: Option<Linear>,
    /// Edge encoder, second layer (40→80).
    pub edge2: Option<Linear>,
    /// Attention score of an agent's embedding (80→1, no bias: a softmax ignores one), with
    /// `td3.edge_attention` only.
    pub attention: Option<Linear>,
    /// Node encoder (25→400).
    pub node: Linear,
    /// Action decoder, hidden layer (480→300 or 400→300).
    pub hidden: Linear,
    /// Action decoder, output layer (300→2).
    pub out: Linear,
}

impl Actor {
    /// Which variant this actor is.
    pub fn net_config(&self) -> NetConfig {
        NetConfig::of_edge_inputs(self.edge1.as_ref().map(|l| l.weight.dims()[0]), self.attention.is_some()).expect("an actor is built from a NetConfig")
    }

    /// The normalised action of each ego sample.
    ///
    /// # Shapes
    /// - `obs.node`: `[B, 25]`, `obs.edges`: `[B, K, D]` (D = [`NetConfig::edge_width`]),
    ///   `obs.mask`: `[B, K, 1]`
    /// - output: `[B, 2]`, every value in [−1, 1]
    pub fn forward(&self, obs: &Obs) -> Tensor<2> {
        self.forward_preactivation(obs).tanh()
    }

    /// The output layer's values before the final tanh (what [`Actor::forward`] squashes).
    ///
    /// # Shapes
    /// - `obs` as in [`Actor::forward`]; output `[B, 2]`, unbounded
    pub fn forward_preactivation(&self, obs: &Obs) -> Tensor<2> {
        let node = celu(self.node.forward(obs.node.clone()));
        let state = match self.edge_embedding(obs) {
            Some(e) => Tensor::cat(vec![node, e], 1),
            None => node,
        };
        self.out.forward(celu(self.hidden.forward(state)))
    }

    /// The aggregated edge embedding (max over the other agents, or their attention-weighted
    /// sum), `None` without the edge embedder.
    ///
    /// # Shapes
    /// - `obs` as in [`Actor::forward`]; output `[B, 80]`, −1 everywhere for an ego alone
    pub fn edge_embedding(&self, obs: &Obs) -> Option<Tensor<2>> {
        let (e1, e2) = (self.edge1.as_ref()?, self.edge2.as_ref()?);
        let [b, _, _] = obs.edges.dims();
        let h = celu(e2.forward(celu(e1.forward(obs.edges.clone()))));
        let e = match &self.attention {
            None => agent_max(apply_mask(h, &obs.mask)),
            Some(a) => {
                let s = mask_scores(a.forward(h.clone()), &obs.mask);
                agent_attention(apply_mask(h, &obs.mask), s)
            }
        };
        Some(e.reshape([b, EDGE_EMBED]))
    }

    /// The layers in forward order with their PyTorch names: `edge1`, `edge2` (with the edge
    /// embedder), `attention` (with attention), `node`, `hidden`, `out`. The order of flat
    /// weights and of exports.
    pub fn named_layers(&self) -> Vec<(&'static str, &Linear)> {
        let mut v: Vec<(&'static str, &Linear)> = Vec::with_capacity(6);
        if let (Some(e1), Some(e2)) = (&self.edge1, &self.edge2) {
            v.extend([("edge1", e1), ("edge2", e2)]);
        }
        if let Some(a) = &self.attention {
            v.push(("attention", a));
        }
        v.extend([("node", &self.node), ("hidden", &self.hidden), ("out", &self.out)]);
        v
    }

    /// The weights as bytes (burnpack), for broadcasting to actors and for checkpoints.
    pub fn to_bytes(&self) -> Result<Vec<u8>, RecordError> {
        module_to_bytes(self)
    }

    /// These weights replaced by `bytes` from [`Actor::to_bytes`]. Fails, leaving nothing
    /// changed, if the bytes are malformed or hold another variant's tensors.
    pub fn load_bytes(self, bytes: &[u8]) -> Result<Self, RecordError> {
        module_from_bytes(self, bytes)
    }
}

/// A module's parameters as burnpack bytes.
pub fn module_to_bytes<M: Module>(m: &M) -> Result<Vec<u8>, RecordError> {
    Ok(m.clone().into_record().into_bytes()?.to_vec())
}

/// `m` with its parameters (and parameter ids) replaced by those in `bytes`.
pub fn module_from_bytes<M: Module>(m: M, bytes: &[u8]) -> Result<M, RecordError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))?;
    m.try_load_record(record)
}

/// A linear layer for both critics at once: `x[g] · W[g] + b[g]` for g ∈ {0, 1}.
#[derive(Module, Debug)]
pub struct TwinLinear {
    /// `[2, in, out]`.
    pub weight: Param<Tensor<3>>,
    /// `[2, 1, out]`, or none.
    pub bias: Option<Param<Tensor<3>>>,
}

impl TwinLinear {
    fn init(d_in: usize, d_out: usize, bias: bool, device: &Device) -> Self {
        Self::init_fan_in(d_in, d_out, bias, d_in, device)
    }

    /// PyTorch's `nn.Linear` initialisation, U(±1/√fan_in), for weight and bias.
    fn init_fan_in(d_in: usize, d_out: usize, bias: bool, fan_in: usize, device: &Device) -> Self {
        let init = Initializer::KaimingUniform { gain: 1.0 / 3f64.sqrt(), fan_out_only: false };
        Self {
            weight: init.init_with([2, d_in, d_out], Some(fan_in), Some(d_out), device),
            bias: bias.then(|| init.init_with([2, 1, d_out], Some(fan_in), Some(d_out), device)),
        }
    }

    /// # Shapes
    /// - `x`: `[2, N, in]` (or `[1, N, in]`, shared by both critics)
    /// - output: `[2, N, out]`
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let y = x.matmul(self.weight.val());
        match &self.bias {
            Some(b) => y + b.val(),
            None => y,
        }
    }

    /// Only critic `g`'s layer. # Shapes: `x` `[1, N, in]` → `[1, N, out]`.
    pub fn forward_one(&self, x: Tensor<3>, g: usize) -> Tensor<3> {
        let y = x.matmul(self.weight.val().narrow(0, g, 1));
        match &self.bias {
            Some(b) => y + b.val().narrow(0, g, 1),
            None => y,
        }
    }
}

/// Both critics of TD3, Table 2, stacked (see the module docs): edge encoder 7→40→80, node
/// encoder 25→400, state path 480→300 plus action path 2→300 summed with one bias (the TFC
/// layer), CELU, then 300→1.
#[derive(Module, Debug)]
pub struct TwinCritic {
    /// Edge encoder, first layer (7→40).
    pub edge1: Option<TwinLinear>,
    /// Edge encoder, second layer (40→80).
    pub edge2: Option<TwinLinear>,
    /// Attention score of an agent's embedding (80→1, no bias), with `td3.edge_attention`.
    pub attention: Option<TwinLinear>,
    /// Node encoder (25→400).
    pub node: TwinLinear,
    /// Q decoder, state path (480→300 or 400→300), with the TFC layer's bias.
    pub state: TwinLinear,
    /// Q decoder, action path (2→300), no bias.
    pub action: TwinLinear,
    /// Q decoder output (300→1).
    pub out: TwinLinear,
}

impl TwinCritic {
    /// Which variant these critics are.
    pub fn net_config(&self) -> NetConfig {
        NetConfig::of_edge_inputs(self.edge1.as_ref().map(|l| l.weight.dims()[1]), self.attention.is_some()).expect("critics are built from a NetConfig")
    }

    /// Both critics' Q values.
    ///
    /// # Shapes
    /// - `obs` as in [`Actor::forward`], `action`: `[B, 2]`
    /// - output: `[2, B, 1]`: `[0]` is Q1, `[1]` is Q2
    pub fn forward(&self, obs: &Obs, action: Tensor<2>) -> Tensor<3> {
        self.forward_impl(obs, action, None)
    }

    /// Only critic `g`'s Q values (TD3's actor loss uses Q1).
    ///
    /// # Shapes
    /// - as [`TwinCritic::forward`]; output `[B, 1]`
    pub fn forward_one(&self, obs: &Obs, action: Tensor<2>, g: usize) -> Tensor<2> {
        let q = self.forward_impl(obs, action, Some(g));
        let [_, b, _] = q.dims();
        q.reshape([b, 1])
    }

    fn forward_impl(&self, obs: &Obs, action: Tensor<2>, g: Option<usize>) -> Tensor<3> {
        let lin = |l: &TwinLinear, x: Tensor<3>| match g {
            None => l.forward(x),
            Some(g) => l.forward_one(x, g),
        };
        let groups = if g.is_some() { 1 } else { 2 };
        let [b, _] = obs.node.dims();
        let node = celu(lin(&self.node, obs.node.clone().unsqueeze()));
        let state = match (&self.edge1, &self.edge2) {
            (Some(e1), Some(e2)) => {
                let [_, k, d] = obs.edges.dims();
                let x: Tensor<3> = obs.edges.clone().reshape([1, b * k, d]);
                let h = celu(lin(e1, x));
                let h: Tensor<3> = celu(lin(e2, h));
                let e = match &self.attention {
                    None => agent_max(apply_mask(h.reshape([groups, b, k, EDGE_EMBED]), &obs.mask)),
                    Some(a) => {
                        let s: Tensor<4> = lin(a, h.clone()).reshape([groups, b, k, 1]);
                        let h: Tensor<4> = h.reshape([groups, b, k, EDGE_EMBED]);
                        agent_attention(apply_mask(h, &obs.mask), mask_scores(s, &obs.mask))
                    }
                };
                let e: Tensor<3> = e.reshape([groups, b, EDGE_EMBED]);
                Tensor::cat(vec![node, e], 2)
            }
            _ => node,
        };
        let h = celu(lin(&self.state, state) + lin(&self.action, action.unsqueeze()));
        lin(&self.out, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn dev() -> Device {
        Device::flex()
    }

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32 tensor")
    }

    fn random_sample(rng: &mut Rng, others: usize) -> ([f32; NODE_DIM], Vec<[f32; EDGE_DIM]>) {
        let mut node = [0.0; NODE_DIM];
        node.iter_mut().for_each(|v| *v = rng.range(-2.0, 5.0));
        let edges = (0..others)
            .map(|_| std::array::from_fn(|_| rng.range(-3.0, 3.0)))
            .collect();
        (node, edges)
    }

    /// The action of a batch's first sample.
    fn first_action(actor: &Actor, b: &ObsBatch) -> Vec<f32> {
        values(actor.forward(&b.to_tensors(&dev())))[..2].to_vec()
    }

    /// Both critics' values of a batch's first sample at a fixed action.
    fn first_values(critics: &TwinCritic, b: &ObsBatch) -> Vec<f32> {
        let o = b.to_tensors(&dev());
        let a = Tensor::from_data(TensorData::new([0.3f32, -0.7].repeat(b.n), [b.n, 2]), &dev());
        let q = critics.forward(&o, a).into_data().try_to_vec::<f32>().expect("f32");
        vec![q[0], q[b.n]]
    }

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn celu_matches_its_definition() {
        let xs = [-30.0f32, -2.0, -0.5, 0.0, 0.3, 4.0];
        let t = Tensor::<1>::from_data(TensorData::new(xs.to_vec(), [xs.len()]), &dev());
        let got = celu(t).into_data().try_to_vec::<f32>().expect("f32");
        for (x, y) in xs.iter().zip(got) {
            let want = x.max(0.0) + (x.min(0.0).exp() - 1.0);
            assert!((y - want).abs() < 1e-6, "celu({x}) = {y}, want {want}");
        }
    }

    #[test]
    fn shapes_and_actor_range() {
        let mut rng = Rng::new(1);
        for edge_embedder in [true, false] {
            let cfg = NetConfig::new(edge_embedder);
            let actor = cfg.init_actor(&dev());
            let critics = cfg.init_critics(&dev());
            let samples: Vec<_> = (0..7).map(|i| random_sample(&mut rng, i % 4)).collect();
            let mut batch = ObsBatch::pack(samples.iter().map(|(n, e)| (n, e.as_slice())));
            // Huge inputs saturate tanh but must stay in range.
            batch.node.iter_mut().step_by(3).for_each(|v| *v *= 1e4);
            let obs = batch.to_tensors(&dev());
            let a = actor.forward(&obs);
            assert_eq!(a.dims(), [7, ACTION_DIM]);
            assert!(values(a.clone()).iter().all(|v| (-1.0..=1.0).contains(v)));
            let q = critics.forward(&obs, a.clone());
            assert_eq!(q.dims(), [2, 7, 1]);
            let q = q.into_data().try_to_vec::<f32>().expect("f32");
            for g in 0..2 {
                let q1 = values(critics.forward_one(&obs, a.clone(), g));
                assert!(close(&q1, &q[g * 7..(g + 1) * 7], 1e-4), "{q1:?} vs {q:?}");
            }
            assert_eq!(actor.hidden.weight.dims(), [cfg.state_width(), DECODER_HIDDEN]);
            assert_eq!(critics.state.weight.dims(), [2, cfg.state_width(), DECODER_HIDDEN]);
            assert!(critics.action.bias.is_none() && critics.state.bias.is_some());
        }
    }

    #[test]
    fn padding_never_changes_the_result() {
        let mut rng = Rng::new(2);
        let cfg = NetConfig::new(true);
        let actor = cfg.init_actor(&dev());
        let critics = cfg.init_critics(&dev());
        let (node, edges) = random_sample(&mut rng, 2);
        let alone = ObsBatch::pack([(&node, edges.as_slice())]);
        // Same sample in a batch padded to 6 slots (by copies), and by hand with garbage
        // padding and an explicit mask.
        let (n2, e2) = random_sample(&mut rng, 6);
        let padded = ObsBatch::pack([(&node, edges.as_slice()), (&n2, e2.as_slice())]);
        let mut garbage = padded.clone();
        garbage.edges[2 * EDGE_DIM..6 * EDGE_DIM].iter_mut().for_each(|v| *v = 1e3);
        let mut mask = vec![1.0; 12];
        mask[2..6].iter_mut().for_each(|m| *m = 0.0);
        garbage.mask = Some(mask);
        let act = |b: &ObsBatch| first_action(&actor, b);
        let q = |b: &ObsBatch| first_values(&critics, b);
        for other in [&padded, &garbage] {
            assert!(close(&act(&alone), &act(other), 1e-6));
            assert!(close(&q(&alone), &q(other), 1e-5));
        }
    }

    #[test]
    fn order_of_the_other_agents_does_not_matter() {
        let mut rng = Rng::new(3);
        let cfg = NetConfig::new(true);
        let actor = cfg.init_actor(&dev());
        let critics = cfg.init_critics(&dev());
        let (node, edges) = random_sample(&mut rng, 4);
        let perm: Vec<_> = [2, 0, 3, 1].iter().map(|&i| edges[i]).collect();
        let b = ObsBatch::pack([(&node, edges.as_slice()), (&node, perm.as_slice())]);
        let o = b.to_tensors(&dev());
        let a = values(actor.forward(&o));
        assert_eq!(a[..2], a[2..]);
        let q = critics.forward(&o, actor.forward(&o)).into_data().try_to_vec::<f32>().expect("f32");
        // `[2, B, 1]`: each critic gives both samples the same value.
        assert!(q[0] == q[1] && q[2] == q[3], "{q:?}");
    }

    #[test]
    fn an_ego_alone_gets_an_edge_embedding_of_minus_one() {
        let mut rng = Rng::new(4);
        let actor = NetConfig::new(true).init_actor(&dev());
        let (n1, _) = random_sample(&mut rng, 0);
        let (n2, e2) = random_sample(&mut rng, 3);
        let b = ObsBatch::pack([(&n1, &[][..]), (&n2, e2.as_slice())]);
        assert_eq!(b.mask.as_deref(), Some(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0][..]));
        let e = values(actor.edge_embedding(&b.to_tensors(&dev())).expect("edge embedder"));
        assert!(e[..EDGE_EMBED].iter().all(|&v| v == -1.0));
        assert!(e[EDGE_EMBED..].iter().all(|&v| v > -1.0));
        // A batch of only lone egos (the single-robot TD3 baseline) works too.
        let b = ObsBatch::pack::<EDGE_DIM>([(&n1, &[][..])]);
        assert_eq!((b.k, b.mask.as_deref()), (1, Some(&[0.0][..])));
        let a = values(actor.forward(&b.to_tensors(&dev())));
        assert!(a.iter().all(|v| v.is_finite()));
    }

    /// Attention is not idempotent: its batches pad with masked-out rows, and neither the
    /// padding, nor garbage in it, nor the agents' order changes what a sample gets; an ego
    /// alone gets −1 as with the max; and the score weighs the agents: the aggregate lies
    /// between their embeddings and is not their max.
    #[test]
    fn attention_pads_with_masked_slots_and_ignores_padding_and_order() {
        let mut rng = Rng::new(14);
        let net = NetConfig::with_edges(false, false, true);
        let (actor, critics) = (net.init_actor(&dev()), net.init_critics(&dev()));
        assert_eq!((actor.net_config(), critics.net_config()), (net, net));
        let wide = |e: &[[f32; EDGE_DIM]]| -> Vec<[f32; crate::EDGE_WIDTH]> {
            e.iter().map(|v| std::array::from_fn(|i| if i < EDGE_DIM { v[i] } else { 0.0 })).collect()
        };
        let (node, edges) = random_sample(&mut rng, 3);
        let (n2, e2) = random_sample(&mut rng, 7);
        let mut alone = ObsBatch::for_net(1, 3, net);
        alone.push(&node, &wide(&edges));
        assert!(alone.mask.is_none(), "no slot is free");
        let mut padded = ObsBatch::for_net(2, 7, net);
        padded.push(&node, &wide(&edges));
        padded.push(&n2, &wide(&e2));
        assert_eq!(padded.mask.as_deref(), Some(&[[1.0; 3].as_slice(), &[0.0; 4], &[1.0; 7]].concat()[..]));
        assert!(padded.edges[3 * EDGE_DIM..7 * EDGE_DIM].iter().all(|&v| v == 0.0), "free slots are zeros");
        let mut garbage = padded.clone();
        garbage.edges[3 * EDGE_DIM..7 * EDGE_DIM].iter_mut().for_each(|v| *v = 1e3);
        let perm: Vec<_> = [2, 0, 1].iter().map(|&i| edges[i]).collect();
        let mut permuted = ObsBatch::for_net(1, 3, net);
        permuted.push(&node, &wide(&perm));
        let act = |b: &ObsBatch| first_action(&actor, b);
        let q = |b: &ObsBatch| first_values(&critics, b);
        for other in [&padded, &garbage, &permuted] {
            assert!(close(&act(&alone), &act(other), 1e-6), "{:?} {:?}", act(&alone), act(other));
            assert!(close(&q(&alone), &q(other), 1e-5));
        }
        // The aggregate is a convex combination of the agents' embeddings, not their max.
        let e = values(actor.edge_embedding(&alone.to_tensors(&dev())).expect("edge embedder"));
        let max = values(NetConfig::new(true).init_actor(&dev()).edge_embedding(&alone.to_tensors(&dev())).expect("edge embedder"));
        assert_eq!(e.len(), EDGE_EMBED);
        assert_ne!(e, max);
        // An ego alone gets −1 (masked slots alike share the weight of their −1 rows).
        let mut lone = ObsBatch::for_net(2, 4, net);
        lone.push::<{ crate::EDGE_WIDTH }>(&node, &[]);
        lone.push(&n2, &wide(&e2[..4]));
        let e = values(actor.edge_embedding(&lone.to_tensors(&dev())).expect("edge embedder"));
        assert!(e[..EDGE_EMBED].iter().all(|&v| (v + 1.0).abs() < 1e-6), "{:?}", &e[..4]);
        assert!(e[EDGE_EMBED..].iter().all(|&v| v > -1.0));
    }

    #[test]
    fn weights_round_trip_through_bytes_bit_identically() {
        let mut rng = Rng::new(5);
        let cfg = NetConfig::new(true);
        let trained = cfg.init_actor(&dev().autodiff());
        let bytes = trained.to_bytes().expect("serialise");
        let inference = cfg.init_actor(&dev()).load_bytes(&bytes).expect("load");
        let samples: Vec<_> = (0..5).map(|i| random_sample(&mut rng, i)).collect();
        let b = ObsBatch::pack(samples.iter().map(|(n, e)| (n, e.as_slice())));
        let want = values(trained.forward(&b.to_tensors(&dev().autodiff())).inner());
        let got = values(inference.forward(&b.to_tensors(&dev())));
        assert_eq!(want, got);
        // Another variant's weights, or garbage, are refused.
        let ablated = NetConfig::new(false).init_actor(&dev());
        assert!(ablated.load_bytes(&bytes).is_err());
        let garbage: Vec<u8> = (0..4096).map(|_| rng.below(256) as u8).collect();
        assert!(cfg.init_actor(&dev()).load_bytes(&garbage).is_err());
        assert!(cfg.init_actor(&dev()).load_bytes(&bytes[..bytes.len() / 2]).is_err());
        // Nor do an actor with edge types and one without take each other's weights.
        let typed = NetConfig::with_edges(true, false, false);
        assert!(typed.init_actor(&dev()).load_bytes(&bytes).is_err());
        assert!(cfg.init_actor(&dev()).load_bytes(&typed.init_actor(&dev()).to_bytes().expect("serialise")).is_err());
    }

    #[test]
    fn with_edge_types_the_networks_read_ten_values_an_edge_and_tell_the_kinds_apart() {
        let mut rng = Rng::new(13);
        let typed = NetConfig::with_edges(true, false, false);
        let actor = typed.init_actor(&dev());
        let critics = typed.init_critics(&dev());
        assert_eq!((actor.net_config(), critics.net_config()), (typed, typed), "the variant reads back from the weights");
        assert_eq!(NetConfig::new(true).init_actor(&dev()).net_config(), NetConfig::new(true));
        assert_eq!(typed.edge_width(), EDGE_DIM + EDGE_KINDS);
        for net in NetConfig::ALL {
            assert_eq!((net.init_actor(&dev()).net_config(), net.init_critics(&dev()).net_config()), (net, net), "{}", net.describe());
        }
        // One other agent: the same 7 values as a robot, a machine, a walker.
        let (node, e) = random_sample(&mut rng, 1);
        let kinds: Vec<[f32; crate::EDGE_WIDTH]> = (0..3)
            .map(|k| {
                let mut w = [0.0; crate::EDGE_WIDTH];
                w[..EDGE_DIM].copy_from_slice(&e[0]);
                w[EDGE_DIM + k] = 1.0;
                w
            })
            .collect();
        let mut b = ObsBatch::for_net(3, 1, typed);
        kinds.iter().for_each(|w| b.push(&node, std::slice::from_ref(w)));
        assert_eq!(b.edges.len(), 3 * (EDGE_DIM + EDGE_KINDS));
        let obs = b.to_tensors(&dev());
        let a = values(actor.forward(&obs));
        assert!(a[..2] != a[2..4] && a[2..4] != a[4..6] && a[..2] != a[4..6], "the kind changes the action: {a:?}");
        let q = critics.forward(&obs, Tensor::zeros([3, ACTION_DIM], &dev())).into_data().try_to_vec::<f32>().expect("f32");
        assert!(q[0] != q[1] && q[1] != q[2], "and the value: {q:?}");
        // A batch for the paper's networks takes only the 7 values of the same edges.
        let mut plain = ObsBatch::with_capacity(3, 1, EDGE_DIM);
        kinds.iter().for_each(|w| plain.push(&node, std::slice::from_ref(w)));
        let a = values(NetConfig::new(true).init_actor(&dev()).forward(&plain.to_tensors(&dev())));
        assert!(a[..2] == a[2..4] && a[2..4] == a[4..6], "without edge types the kinds are not seen: {a:?}");
    }
}
