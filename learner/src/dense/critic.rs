//! One critic of Table 2, forward and backward: the encoders, the TFC layer (state path
//! 480→300 with the layer's bias plus action path 2→300, CELU) and the output (300→1). The
//! twin critics are two independent passes over their own halves of the flat buffer.

use super::elementwise::{add_bias, outer_celu_backward, tfc_celu};
use super::encoder::{self, dense_param_grads, sized, EncoderActs, EncoderScratch};
use super::gemm::{matmul, MatMut, MatRef, Write};
use super::layout::CriticLayout;
use super::ObsView;
use yana_shared::model::DECODER_HIDDEN;
use yana_shared::ACTION_DIM;

/// What a critic's forward pass keeps for its backward pass.
#[derive(Clone, Debug, Default)]
pub struct CriticActs {
    /// The encoders' activations.
    pub enc: EncoderActs,
    /// TFC layer outputs `[B, 300]`.
    hidden: Vec<f32>,
    /// Q values `[B]`.
    pub q: Vec<f32>,
}

/// A critic backward pass's scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct CriticScratch {
    /// `[B, 300]`.
    dz: Vec<f32>,
    /// `[B, width]`.
    ds: Vec<f32>,
    enc: EncoderScratch,
}

/// Q(s, a) into `acts.q`.
///
/// # Shapes
/// - `obs` as in [`encoder::forward`], `action`: `[B, 2]`; `acts.q`: `[B]`
pub fn forward(p: &[f32], lay: &CriticLayout, obs: ObsView<'_>, action: &[f32], acts: &mut CriticActs) {
    let b = obs.n;
    encoder::forward(p, &lay.enc, obs, &mut acts.enc);
    let width = lay.enc.width();
    let hidden = sized(&mut acts.hidden, b * DECODER_HIDDEN);
    matmul(MatMut::new(hidden, b, DECODER_HIDDEN), MatRef::new(&acts.enc.s[..b * width], b, width), MatRef::new(lay.state.w(p), width, DECODER_HIDDEN), Write::Overwrite);
    tfc_celu(hidden, b, lay.state.b(p), &action[..b * ACTION_DIM], lay.action.w(p));
    let q = sized(&mut acts.q, b);
    matmul(MatMut::new(q, b, 1), MatRef::new(hidden, b, DECODER_HIDDEN), MatRef::new(lay.out.w(p), DECODER_HIDDEN, 1), Write::Overwrite);
    add_bias(q, b, lay.out.b(p));
}

/// The gradients of every weight of this critic from `dq`, the loss's gradient with respect
/// to its Q values, written into `g` (same layout as `p`).
///
/// # Shapes
/// - `obs`, `action`, `acts` as the forward pass had them; `dq`: `[B]`; `g`: `[lay.len]`
#[allow(clippy::too_many_arguments)] // the pass's inputs, outputs and scratch, each a borrow of its own
pub fn backward(p: &[f32], lay: &CriticLayout, obs: ObsView<'_>, action: &[f32], acts: &CriticActs, dq: &[f32], g: &mut [f32], scratch: &mut CriticScratch) {
    let (b, width) = (obs.n, lay.enc.width());
    let hidden = &acts.hidden[..b * DECODER_HIDDEN];
    dense_param_grads(g, lay.out, hidden, b, dq, 1);
    let dz = sized(&mut scratch.dz, b * DECODER_HIDDEN);
    outer_celu_backward(dq, lay.out.w(p), hidden, dz);
    let s = &acts.enc.s[..b * width];
    dense_param_grads(g, lay.state, s, b, dz, DECODER_HIDDEN);
    matmul(MatMut::new(lay.action.w_mut(g), ACTION_DIM, DECODER_HIDDEN), MatRef::new(&action[..b * ACTION_DIM], b, ACTION_DIM).t(), MatRef::new(dz, b, DECODER_HIDDEN), Write::Overwrite);
    let ds = sized(&mut scratch.ds, b * width);
    matmul(MatMut::new(ds, b, width), MatRef::new(dz, b, DECODER_HIDDEN), MatRef::new(lay.state.w(p), width, DECODER_HIDDEN).t(), Write::Overwrite);
    encoder::backward(p, &lay.enc, obs, &acts.enc, ds, g, &mut scratch.enc);
}

/// The gradient of the loss with respect to the action input only (the critic frozen, as in
/// TD3's actor loss): `da = ((dq ⊗ w_out) ⊙ CELU') · W_actionᵀ`.
///
/// # Shapes
/// - `acts` as the forward pass left it; `dq`: `[B]`; `da`: `[B, 2]`
pub fn action_grad(p: &[f32], lay: &CriticLayout, acts: &CriticActs, dq: &[f32], da: &mut [f32], scratch: &mut CriticScratch) {
    let b = dq.len();
    let dz = sized(&mut scratch.dz, b * DECODER_HIDDEN);
    outer_celu_backward(dq, lay.out.w(p), &acts.hidden[..b * DECODER_HIDDEN], dz);
    matmul(MatMut::new(&mut da[..b * ACTION_DIM], b, ACTION_DIM), MatRef::new(dz, b, DECODER_HIDDEN), MatRef::new(lay.action.w(p), ACTION_DIM, DECODER_HIDDEN).t(), Write::Overwrite);
}
