//! The actor of Table 1, forward and backward: the encoders, the decoder's hidden layer
//! (480→300, CELU) and its output layer (300→2) before the tanh.

use super::elementwise::{add_bias, bias_celu, celu_backward};
use super::encoder::{self, dense_param_grads, sized, EncoderActs, EncoderScratch};
use super::gemm::{matmul, MatMut, MatRef, Write};
use super::layout::ActorLayout;
use super::ObsView;
use crate::model::DECODER_HIDDEN;
use crate::ACTION_DIM;

/// What the actor's forward pass keeps for its backward pass.
#[derive(Clone, Debug, Default)]
pub struct ActorActs {
    /// The encoders' activations (the state embedding among them).
    pub enc: EncoderActs,
    /// Decoder hidden outputs `[B, 300]`.
    hidden: Vec<f32>,
    /// The output layer's values before the tanh, `[B, 2]`.
    pub pre: Vec<f32>,
}

/// The actor backward pass's scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct ActorScratch {
    /// `[B, 300]`.
    dz: Vec<f32>,
    /// `[B, width]`.
    ds: Vec<f32>,
    enc: EncoderScratch,
}

/// The actor's pre-activations `acts.pre` (the action is their tanh).
///
/// # Shapes
/// - `obs` as in [`encoder::forward`]; `acts.pre`: `[B, 2]`
pub fn forward(p: &[f32], lay: &ActorLayout, obs: ObsView<'_>, acts: &mut ActorActs) {
    let b = obs.n;
    encoder::forward(p, &lay.enc, obs, &mut acts.enc);
    let width = lay.enc.width();
    let hidden = sized(&mut acts.hidden, b * DECODER_HIDDEN);
    matmul(MatMut::new(hidden, b, DECODER_HIDDEN), MatRef::new(&acts.enc.s[..b * width], b, width), MatRef::new(lay.hidden.w(p), width, DECODER_HIDDEN), Write::Overwrite);
    bias_celu(hidden, b, DECODER_HIDDEN, lay.hidden.b(p));
    let pre = sized(&mut acts.pre, b * ACTION_DIM);
    matmul(MatMut::new(pre, b, ACTION_DIM), MatRef::new(hidden, b, DECODER_HIDDEN), MatRef::new(lay.out.w(p), DECODER_HIDDEN, ACTION_DIM), Write::Overwrite);
    add_bias(pre, b, lay.out.b(p));
}

/// The gradients of every actor weight from `dpre`, the loss's gradient with respect to the
/// pre-activations, written into `g` (same layout as `p`).
///
/// # Shapes
/// - `obs`, `acts` as the forward pass left them; `dpre`: `[B, 2]`; `g`: `[lay.len]`
pub fn backward(p: &[f32], lay: &ActorLayout, obs: ObsView<'_>, acts: &ActorActs, dpre: &[f32], g: &mut [f32], scratch: &mut ActorScratch) {
    let (b, width) = (obs.n, lay.enc.width());
    let hidden = &acts.hidden[..b * DECODER_HIDDEN];
    dense_param_grads(g, lay.out, hidden, b, dpre, ACTION_DIM);
    let dz = sized(&mut scratch.dz, b * DECODER_HIDDEN);
    matmul(MatMut::new(dz, b, DECODER_HIDDEN), MatRef::new(dpre, b, ACTION_DIM), MatRef::new(lay.out.w(p), DECODER_HIDDEN, ACTION_DIM).t(), Write::Overwrite);
    celu_backward(hidden, dz, b, DECODER_HIDDEN, DECODER_HIDDEN);
    let s = &acts.enc.s[..b * width];
    dense_param_grads(g, lay.hidden, s, b, dz, DECODER_HIDDEN);
    let ds = sized(&mut scratch.ds, b * width);
    matmul(MatMut::new(ds, b, width), MatRef::new(dz, b, DECODER_HIDDEN), MatRef::new(lay.hidden.w(p), width, DECODER_HIDDEN).t(), Write::Overwrite);
    encoder::backward(p, &lay.enc, obs, &acts.enc, ds, g, &mut scratch.enc);
}
