//! The encoders every network of Section 4.2 starts with, forward and backward: the node
//! encoder (25→400, CELU) and the edge embedder (7→40→80, CELU, shared over the other agents,
//! then the max over them), written side by side into the state embedding `s = [node | edge]`.
//!
//! The max over agents keeps, for every output element, the first slot that attains it
//! (burn's `max_dim` tie rule, and `crate::kernels::agent_max`'s): the backward routes the
//! gradient there. Masked-out slots (a sample with no other agents, `ObsBatch::mask`) enter
//! the max as `h · m + (m − 1)`, i.e. −1 for `m = 0`, and their gradient is multiplied by `m`,
//! so a sample alone gets an edge embedding of −1 and no gradient through the edge embedder.
//!
//! With attention (`td3.edge_attention`) the aggregation is instead a softmax over one score
//! per slot (`h · w`, masked-out slots put at −`MASKED_SCORE`) and the weighted sum of the
//! masked embeddings, the loop of `crate::kernels::agent_attention::pool_row` that burn's
//! operation runs too. Its backward: `dh = α g m + ds w`, `ds = α (g · h − g · y) m`.

use super::elementwise::{bias_celu, celu_backward, column_sums};
use super::gemm::{matmul, MatMut, MatRef, Write};
use super::layout::{Dense, EncoderLayout};
use super::ObsView;
use pulp::{Simd, WithSimd};
use crate::kernels::celu::celu_derivative_from_output;
use crate::kernels::agent_attention::pool_row;
use crate::model::{EDGE_EMBED, EDGE_HIDDEN, MASKED_SCORE, NODE_EMBED};
use crate::kernels::simd::vectorized;
use crate::NODE_DIM;

/// What the encoder's forward pass keeps for its backward pass. Buffers grow to the largest
/// batch seen and are reused.
#[derive(Clone, Debug, Default)]
pub struct EncoderActs {
    /// The state embedding `[B, width]`: CELU outputs of the node encoder in columns 0..400,
    /// the aggregated edge embedding in 400..480.
    pub s: Vec<f32>,
    /// Edge encoder hidden outputs `[B·K, 40]`.
    h1: Vec<f32>,
    /// Edge embeddings per slot `[B·K, 80]` (CELU outputs, before the mask).
    h2: Vec<f32>,
    /// The slot each aggregated element came from, `[B, 80]` (max).
    arg: Vec<u32>,
    /// Attention scores `[B·K]`, masked (attention).
    scores: Vec<f32>,
    /// Attention weights `[B·K]` (attention).
    alpha: Vec<f32>,
    /// Masked embeddings `[B·K, 80]` (attention with a mask; without one they are `h2`).
    hm: Vec<f32>,
}

/// The encoder backward pass's scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct EncoderScratch {
    /// `[B·K, 80]`.
    dz2: Vec<f32>,
    /// `[B·K, 40]`.
    dz1: Vec<f32>,
    /// The attention scores' gradient `[B·K]`.
    dscore: Vec<f32>,
}

/// `v.len() = n`, keeping its allocation.
pub fn sized<T: Copy + Default>(v: &mut Vec<T>, n: usize) -> &mut [T] {
    v.resize(n, T::default());
    &mut v[..n]
}

/// `y = CELU(x · W + b)` into `y` with row stride `stride`.
///
/// # Shapes
/// - `x`: `[rows, d.d_in]`, `y`: `[rows, d.d_out]` (row stride `stride`)
pub fn dense_celu(p: &[f32], d: Dense, x: &[f32], rows: usize, y: &mut [f32], stride: usize) {
    matmul(MatMut::strided(y, rows, d.d_out, stride), MatRef::new(x, rows, d.d_in), MatRef::new(d.w(p), d.d_in, d.d_out), Write::Overwrite);
    bias_celu(y, rows, stride, d.b(p));
}

/// Weight and bias gradients of a dense layer from its input and pre-activation gradient:
/// `dW = xᵀ · dz`, `db = Σ_rows dz`, written (not added) into `g`.
///
/// # Shapes
/// - `x`: `[rows, d.d_in]`, `dz`: `[rows, d.d_out]` (row stride `stride`)
pub fn dense_param_grads(g: &mut [f32], d: Dense, x: &[f32], rows: usize, dz: &[f32], stride: usize) {
    matmul(MatMut::new(d.w_mut(g), d.d_in, d.d_out), MatRef::new(x, rows, d.d_in).t(), MatRef::strided(dz, rows, d.d_out, stride, 1), Write::Overwrite);
    if d.b.is_some() {
        column_sums(dz, rows, stride, d.b_mut(g));
    }
}

/// The state embedding of `obs` into `acts.s`.
///
/// # Shapes
/// - `obs.node`: `[B, 25]`, `obs.edges`: `[B, K, 7]`, `obs.mask`: `[B, K]`
/// - `acts.s`: `[B, 480]` (or `[B, 400]` without the edge embedder)
pub fn forward(p: &[f32], lay: &EncoderLayout, obs: ObsView<'_>, acts: &mut EncoderActs) {
    let (b, k, width) = (obs.n, obs.k, lay.width());
    let s = sized(&mut acts.s, b * width);
    dense_celu(p, lay.node, obs.node, b, s, width);
    let Some([e1, e2]) = lay.edge else { return };
    let h1 = sized(&mut acts.h1, b * k * EDGE_HIDDEN);
    dense_celu(p, e1, obs.edges, b * k, h1, EDGE_HIDDEN);
    let h2 = sized(&mut acts.h2, b * k * EDGE_EMBED);
    dense_celu(p, e2, h1, b * k, h2, EDGE_EMBED);
    let Some(att) = lay.attention else {
        let arg = sized(&mut acts.arg, b * EDGE_EMBED);
        vectorized(MaxOp { h2, mask: obs.mask, s, arg, k, width });
        return;
    };
    // One product per sample, `[K, 80] · [80, 1]`, as burn's batched product of `[B, K, 80]`
    // computes it (one `[B·K, 80]` product sums in another order for some sizes).
    let scores = sized(&mut acts.scores, b * k);
    for (sc, h) in scores.chunks_exact_mut(k).zip(h2.chunks_exact(k * EDGE_EMBED)) {
        matmul(MatMut::new(sc, k, 1), MatRef::new(h, k, EDGE_EMBED), MatRef::new(att.w(p), EDGE_EMBED, 1), Write::Overwrite);
    }
    let alpha = sized(&mut acts.alpha, b * k);
    let hm: &[f32] = match obs.mask {
        None => h2,
        Some(mask) => {
            let hm = sized(&mut acts.hm, b * k * EDGE_EMBED);
            for ((row, out), (&m, sc)) in h2.chunks_exact(EDGE_EMBED).zip(hm.chunks_exact_mut(EDGE_EMBED)).zip(mask.iter().zip(scores.iter_mut())) {
                for (o, &v) in out.iter_mut().zip(row) {
                    *o = v * m + (m - 1.0);
                }
                *sc = *sc * m + (m - 1.0) * MASKED_SCORE;
            }
            hm
        }
    };
    for (i, s) in s.chunks_exact_mut(width).enumerate() {
        let r = i * k..(i + 1) * k;
        pool_row(&hm[r.start * EDGE_EMBED..r.end * EDGE_EMBED], &scores[r.clone()], &mut alpha[r], &mut s[NODE_EMBED..]);
    }
}

/// The masked max over slots of every sample, with the slot it came from.
struct MaxOp<'a> {
    h2: &'a [f32],
    mask: Option<&'a [f32]>,
    s: &'a mut [f32],
    arg: &'a mut [u32],
    k: usize,
    width: usize,
}

impl WithSimd for MaxOp<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let MaxOp { h2, mask, s, arg, k, width } = self;
        let rows = s.chunks_exact_mut(width).zip(arg.chunks_exact_mut(EDGE_EMBED)).zip(h2.chunks_exact(k * EDGE_EMBED));
        for (i, ((s, arg), h)) in rows.enumerate() {
            let out = &mut s[NODE_EMBED..];
            let masked = |slot: usize, v: f32| match mask {
                Some(m) => {
                    let m = m[i * k + slot];
                    v * m + (m - 1.0)
                }
                None => v,
            };
            for ((o, a), &v) in out.iter_mut().zip(arg.iter_mut()).zip(&h[..EDGE_EMBED]) {
                *o = masked(0, v);
                *a = 0;
            }
            for (slot, row) in h.chunks_exact(EDGE_EMBED).enumerate().skip(1) {
                for ((o, a), &v) in out.iter_mut().zip(arg.iter_mut()).zip(row) {
                    let v = masked(slot, v);
                    let take = v > *o;
                    *o = if take { v } else { *o };
                    *a = if take { slot as u32 } else { *a };
                }
            }
        }
    }
}

/// The gradients of the encoder's weights from the gradient `ds` of its output, written
/// into `g` (same layout as `p`). `ds` is overwritten (it becomes the pre-activation gradient).
///
/// # Shapes
/// - `obs` and `acts` as the forward pass left them; `ds`: `[B, width]`
pub fn backward(p: &[f32], lay: &EncoderLayout, obs: ObsView<'_>, acts: &EncoderActs, ds: &mut [f32], g: &mut [f32], scratch: &mut EncoderScratch) {
    let (b, k, width) = (obs.n, obs.k, lay.width());
    let s = &acts.s[..b * width];
    // Node encoder: dz = ds ⊙ CELU', dW = xᵀ dz.
    celu_backward(s, ds, b, NODE_EMBED, width);
    dense_param_grads(g, lay.node, obs.node, b, ds, width);
    let Some([e1, e2]) = lay.edge else { return };
    let (h1, h2) = (&acts.h1[..b * k * EDGE_HIDDEN], &acts.h2[..b * k * EDGE_EMBED]);
    let dz2 = sized(&mut scratch.dz2, b * k * EDGE_EMBED);
    match lay.attention {
        // The max: each element's gradient to the slot it came from, times its mask and CELU'.
        None => vectorized(RouteOp { ds, arg: &acts.arg[..b * EDGE_EMBED], h2, mask: obs.mask, dz2, k, width }),
        Some(att) => {
            let hm = if obs.mask.is_some() { &acts.hm[..b * k * EDGE_EMBED] } else { h2 };
            let dscore = sized(&mut scratch.dscore, b * k);
            attention_backward(AttentionGrad { s, ds, h2, hm, alpha: &acts.alpha[..b * k], mask: obs.mask, w: att.w(p), dz2, dscore, k, width });
            dense_param_grads(g, att, h2, b * k, dscore, 1);
        }
    }
    dense_param_grads(g, e2, h1, b * k, dz2, EDGE_EMBED);
    // Edge encoder's first layer: dh1 = dz2 · W2ᵀ, dz1 = dh1 ⊙ CELU'.
    let dz1 = sized(&mut scratch.dz1, b * k * EDGE_HIDDEN);
    matmul(MatMut::new(dz1, b * k, EDGE_HIDDEN), MatRef::new(dz2, b * k, EDGE_EMBED), MatRef::new(e2.w(p), EDGE_HIDDEN, EDGE_EMBED).t(), Write::Overwrite);
    celu_backward(h1, dz1, b * k, EDGE_HIDDEN, EDGE_HIDDEN);
    dense_param_grads(g, e1, obs.edges, b * k, dz1, EDGE_HIDDEN);
    debug_assert_eq!(obs.edges.len(), b * k * obs.d);
    debug_assert_eq!(obs.node.len(), b * NODE_DIM);
}

/// What attention's backward reads and writes.
struct AttentionGrad<'a> {
    /// The state embedding (the aggregate `y` in columns 400..480).
    s: &'a [f32],
    /// Its gradient `g` in the same columns.
    ds: &'a [f32],
    h2: &'a [f32],
    hm: &'a [f32],
    alpha: &'a [f32],
    mask: Option<&'a [f32]>,
    /// The score's weight `[80, 1]`.
    w: &'a [f32],
    dz2: &'a mut [f32],
    /// The scores' gradient (before the mask's factor, after it: the same slots are zero).
    dscore: &'a mut [f32],
    k: usize,
    width: usize,
}

/// `ds_k = α_k (g · hm_k − g · y) m_k`; `dz2[k, c] = (α_k g_c m_k + ds_k w_c) · CELU'(h2[k, c])`.
fn attention_backward(a: AttentionGrad<'_>) {
    let AttentionGrad { s, ds, h2, hm, alpha, mask, w, dz2, dscore, k, width } = a;
    for i in 0..s.len() / width {
        let (y, g) = (&s[i * width + NODE_EMBED..(i + 1) * width], &ds[i * width + NODE_EMBED..(i + 1) * width]);
        let gy: f32 = g.iter().zip(y).map(|(a, b)| a * b).sum();
        for slot in 0..k {
            let j = i * k + slot;
            let rows = j * EDGE_EMBED..(j + 1) * EDGE_EMBED;
            let m = mask.map_or(1.0, |m| m[j]);
            let gx: f32 = g.iter().zip(&hm[rows.clone()]).map(|(a, b)| a * b).sum();
            let d = alpha[j] * (gx - gy) * m;
            dscore[j] = d;
            let am = alpha[j] * m;
            for (((dz, &h), &gc), &wc) in dz2[rows.clone()].iter_mut().zip(&h2[rows]).zip(g).zip(w) {
                *dz = (am * gc + d * wc) * celu_derivative_from_output(h);
            }
        }
    }
}

/// `dz2[i, slot, c] = ds[i, 400 + c] · m[i, slot] · CELU'(h2[i, slot, c])` where `slot` is the
/// one element `(i, c)` came from, 0 elsewhere.
struct RouteOp<'a> {
    ds: &'a [f32],
    arg: &'a [u32],
    h2: &'a [f32],
    mask: Option<&'a [f32]>,
    dz2: &'a mut [f32],
    k: usize,
    width: usize,
}

impl WithSimd for RouteOp<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let RouteOp { ds, arg, h2, mask, dz2, k, width } = self;
        let rows = ds.chunks_exact(width).zip(arg.chunks_exact(EDGE_EMBED)).zip(h2.chunks_exact(k * EDGE_EMBED)).zip(dz2.chunks_exact_mut(k * EDGE_EMBED));
        for (i, (((ds, arg), h), dz)) in rows.enumerate() {
            let de = &ds[NODE_EMBED..];
            for (slot, (h, dz)) in h.chunks_exact(EDGE_EMBED).zip(dz.chunks_exact_mut(EDGE_EMBED)).enumerate() {
                let m = mask.map_or(1.0, |m| m[i * k + slot]);
                for (((dz, &h), &g), &a) in dz.iter_mut().zip(h).zip(de).zip(arg) {
                    let v = (g * m) * celu_derivative_from_output(h);
                    *dz = if a == slot as u32 { v } else { 0.0 };
                }
            }
        }
    }
}
