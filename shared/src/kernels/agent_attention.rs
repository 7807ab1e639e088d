//! Attention over other agents (`td3.edge_attention`, not in the paper): the edge embedder's
//! aggregation as a softmax over one score per agent slot, then the weighted sum of the slots'
//! embeddings, as one backend operation with its own backward.
//!
//! `y[.., 0, c] = Σ_k α_k x[.., k, c]` with `α = softmax_k(s[.., k, 0])`. The scores come
//! from a learned linear map of each embedding (`crate::model`), so each agent's weight is a
//! function of what the agent is; SARL (Chen et al., ICRA 2019) pools the humans this way
//! against max pooling. Masked-out slots are given scores far below every real one before this
//! operation (`crate::model::mask_scores`), so their weight is exactly 0.
//!
//! One operation rather than burn's `softmax`, `mul` and `sum_dim`: its forward is one loop
//! ([`pool_row`]) that the hand-derived dense pass (`crate::dense::encoder`) calls too, so the
//! actors' inference gives burn's actions bit for bit; the operations' composition is its
//! oracle in the tests, forward and gradients. Like [`crate::kernels::agent_max`], a burn
//! backend extension for flex and, with the `autodiff` feature, for `Autodiff` over it; other
//! backends use the composition (the trait's default bodies).

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, TensorMetadata, backend_extension};
use burn::tensor::{DType, Tensor};

use crate::kernels::flex::f32_tensor;

/// The attention-weighted sum over the second-to-last axis (the agent slots).
#[backend_extension(Flex, Autodiff: cfg(any(test, feature = "autodiff")))]
pub trait AgentAttentionBackend: Backend {
    /// `y[.., 0, c] = Σ_k softmax_k(s[.., k, 0]) · x[.., k, c]`.
    fn agent_attention(x: FloatTensor<Self>, s: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_forward::<Self>(x, s)
    }

    /// The gradients with respect to `x` and `s` of [`AgentAttentionBackend::agent_attention`]
    /// from its inputs and the incoming gradient `grad` (shaped like its output):
    /// `dx[k, c] = α_k g_c`, `ds[k] = α_k (Σ_c g_c x[k, c] − Σ_c g_c y_c)`.
    fn agent_attention_backward(x: FloatTensor<Self>, s: FloatTensor<Self>, grad: FloatTensor<Self>) -> (FloatTensor<Self>, FloatTensor<Self>) {
        composed_backward::<Self>(x, s, grad)
    }
}

/// The softmax weights over the slot axis from burn's operations.
fn composed_weights<B: Backend>(s: FloatTensor<B>) -> FloatTensor<B> {
    let d = s.shape().num_dims();
    let shape = s.shape();
    let m = B::float_expand(B::float_max_dim(s.clone(), d - 2), shape.clone());
    let e = B::float_exp(B::float_sub(s, m));
    let z = B::float_expand(B::float_sum_dim(e.clone(), d - 2), shape);
    B::float_div(e, z)
}

/// The forward from burn's operations.
fn composed_forward<B: Backend>(x: FloatTensor<B>, s: FloatTensor<B>) -> FloatTensor<B> {
    let shape = x.shape();
    let d = shape.num_dims();
    let a = B::float_expand(composed_weights::<B>(s), shape);
    B::float_sum_dim(B::float_mul(a, x), d - 2)
}

/// The backward from burn's operations.
fn composed_backward<B: Backend>(x: FloatTensor<B>, s: FloatTensor<B>, grad: FloatTensor<B>) -> (FloatTensor<B>, FloatTensor<B>) {
    let shape = x.shape();
    let d = shape.num_dims();
    let a = composed_weights::<B>(s);
    let ax = B::float_expand(a.clone(), shape.clone());
    let y = B::float_sum_dim(B::float_mul(ax.clone(), x.clone()), d - 2);
    let g = B::float_expand(grad, shape.clone());
    let dx = B::float_mul(ax, g.clone());
    // Σ_c g_c x[k, c] − Σ_c g_c y_c, one value per slot.
    let gx = B::float_sum_dim(B::float_mul(g.clone(), x), d - 1);
    let gy = B::float_sum_dim(B::float_mul(g, B::float_expand(y, shape)), d - 1);
    let ds = B::float_mul(a, B::float_sub(gx, gy));
    (dx, ds)
}

/// Attention over other agents: `softmax` of the scores `s` over the slots, then the
/// weighted sum of the slots of `x`.
///
/// # Shapes
/// - `x`: `[.., K, C]`, `s`: `[.., K, 1]`, output `[.., 1, C]`
pub fn agent_attention<const D: usize>(x: Tensor<D>, s: Tensor<D>) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as AgentAttentionBackend>::agent_attention(x.into_dispatch(), s.into_dispatch()))
}

/// The softmax of one sample's scores `s` (`[K]`) into `alpha`, and the weighted sum of its
/// slots `x` (`[K, C]`, row-major) into `y` (`[C]`): the one loop of the forward, for the
/// backend operation and the dense pass alike. The maximum is subtracted before `exp`; sums
/// run over the slots in order.
#[inline(always)]
pub fn pool_row(x: &[f32], s: &[f32], alpha: &mut [f32], y: &mut [f32]) {
    let c = y.len();
    let m = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut z = 0.0f32;
    for (a, &v) in alpha.iter_mut().zip(s) {
        *a = (v - m).exp();
        z += *a;
    }
    for a in alpha.iter_mut() {
        *a /= z;
    }
    y.fill(0.0);
    for (row, &a) in x.chunks_exact(c).zip(alpha.iter()) {
        for (o, &v) in y.iter_mut().zip(row) {
            *o += a * v;
        }
    }
}

/// `(outer, K, C)` of a shape `[.., K, C]`.
fn split(dims: &[usize]) -> (usize, usize, usize) {
    let d = dims.len();
    (dims[..d - 2].iter().product(), dims[d - 2], dims[d - 1])
}

/// Both gradients of every row, from the inputs and the incoming gradient `g` (`[outer, C]`).
fn backward_rows(x: &[f32], s: &[f32], g: &[f32], dx: &mut [f32], ds: &mut [f32], (outer, k, c): (usize, usize, usize)) {
    let (mut alpha, mut y) = (vec![0.0; k], vec![0.0; c]);
    for o in 0..outer {
        let (xs, g) = (&x[o * k * c..(o + 1) * k * c], &g[o * c..(o + 1) * c]);
        pool_row(xs, &s[o * k..(o + 1) * k], &mut alpha, &mut y);
        let gy: f32 = g.iter().zip(&y).map(|(a, b)| a * b).sum();
        for (slot, (&a, row)) in alpha.iter().zip(xs.chunks_exact(c)).enumerate() {
            let base = (o * k + slot) * c;
            let mut gx = 0.0f32;
            for ((d, &gc), &v) in dx[base..base + c].iter_mut().zip(g).zip(row) {
                *d = a * gc;
                gx += gc * v;
            }
            ds[o * k + slot] = a * (gx - gy);
        }
    }
}

impl AgentAttentionBackend for Flex {
    fn agent_attention(x: FloatTensor<Self>, s: FloatTensor<Self>) -> FloatTensor<Self> {
        if x.dtype() != DType::F32 || s.dtype() != DType::F32 {
            return composed_forward::<Self>(x, s);
        }
        let (x, s) = (x.to_contiguous(), s.to_contiguous());
        let (Some(xs), Some(ss)) = (x.as_slice::<f32>(), s.as_slice::<f32>()) else { return composed_forward::<Self>(x, s) };
        let mut shape = x.layout().shape().clone();
        let (outer, k, c) = split(&shape);
        let d = shape.num_dims();
        shape[d - 2] = 1;
        let (mut y, mut alpha) = (vec![0.0; outer * c], vec![0.0; k]);
        for (o, out) in y.chunks_exact_mut(c).enumerate() {
            pool_row(&xs[o * k * c..(o + 1) * k * c], &ss[o * k..(o + 1) * k], &mut alpha, out);
        }
        f32_tensor(y, shape)
    }

    fn agent_attention_backward(x: FloatTensor<Self>, s: FloatTensor<Self>, grad: FloatTensor<Self>) -> (FloatTensor<Self>, FloatTensor<Self>) {
        if [&x, &s, &grad].iter().any(|t| t.dtype() != DType::F32) {
            return composed_backward::<Self>(x, s, grad);
        }
        let (x, s, grad) = (x.to_contiguous(), s.to_contiguous(), grad.to_contiguous());
        let (Some(xs), Some(ss), Some(gs)) = (x.as_slice::<f32>(), s.as_slice::<f32>(), grad.as_slice::<f32>()) else {
            return composed_backward::<Self>(x, s, grad);
        };
        let (xshape, sshape) = (x.layout().shape().clone(), s.layout().shape().clone());
        let dims = split(&xshape);
        let (mut dx, mut ds) = (vec![0.0; xs.len()], vec![0.0; ss.len()]);
        backward_rows(xs, ss, gs, &mut dx, &mut ds, dims);
        (f32_tensor(dx, xshape), f32_tensor(ds, sshape))
    }
}

/// [`AgentAttentionBackend::agent_attention`] under burn's autodiff, with its own backward
/// step.
#[cfg(any(test, feature = "autodiff"))]
mod autodiff {
    use burn::backend::Autodiff;
    use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
    use burn::backend::tensor::FloatTensor;

    use super::AgentAttentionBackend;

    /// The backward step: its state is the two inputs.
    #[derive(Debug)]
    struct AgentAttentionStep;

    impl<B: AgentAttentionBackend> Backward<B, 2> for AgentAttentionStep {
        type State = (FloatTensor<B>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
            let (x, s) = ops.state;
            let grad = grads.consume::<B>(&ops.node);
            let (dx, ds) = B::agent_attention_backward(x, s, grad);
            let [px, ps] = ops.parents;
            if let Some(p) = px {
                grads.register::<B>(p.id, dx);
            }
            if let Some(p) = ps {
                grads.register::<B>(p.id, ds);
            }
        }
    }

    impl<B: AgentAttentionBackend, C: CheckpointStrategy> AgentAttentionBackend for Autodiff<B, C> {
        fn agent_attention(x: FloatTensor<Self>, s: FloatTensor<Self>) -> FloatTensor<Self> {
            let (x, nx) = x.into_parts();
            let (s, ns) = s.into_parts();
            match AgentAttentionStep.prepare::<C>([nx, ns]).compute_bound().stateful() {
                OpsKind::Tracked(prep) => {
                    let y = B::agent_attention(x.clone(), s.clone());
                    prep.finish((x, s), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::agent_attention(x, s)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use burn::tensor::activation::softmax;
    use burn::tensor::{Device, TensorData};

    fn vec_of<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32")
    }

    fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{what}: value {i}: {x} against {y}");
        }
    }

    /// The operation against burn's own `softmax`, `mul` and `sum_dim` under burn's autodiff:
    /// the same values and the same gradients for both inputs, with scores from tiny to wide
    /// (one slot taking nearly all the weight) and masked-like slots far below the rest.
    #[test]
    fn forward_and_gradients_equal_burns_softmax_and_weighted_sum() {
        let device = Device::flex().autodiff();
        let mut rng = Rng::new(5);
        for (dims, spread) in [([1, 5, 1, 3], 1.0), ([1, 6, 3, 80], 3.0), ([2, 7, 4, 80], 10.0), ([2, 4, 5, 5], 0.01)] {
            let [g, b, k, c] = dims;
            let xv: Vec<f32> = (0..g * b * k * c).map(|_| rng.range(-1.0, 3.0)).collect();
            let mut sv: Vec<f32> = (0..g * b * k).map(|_| spread * rng.range(-1.0, 1.0)).collect();
            if k > 2 {
                sv[1] = -1e9;
            }
            let x = || Tensor::<4>::from_data(TensorData::new(xv.clone(), dims), &device).require_grad();
            let s = || Tensor::<4>::from_data(TensorData::new(sv.clone(), [g, b, k, 1]), &device).require_grad();
            let (xa, sa, xb, sb) = (x(), s(), x(), s());
            let ya = agent_attention(xa.clone(), sa.clone());
            let yb = (softmax(sb.clone(), 2) * xb.clone()).sum_dim(2);
            assert_eq!(ya.dims(), yb.dims());
            close(&vec_of(ya.clone()), &vec_of(yb.clone()), 1e-6, "forward");
            let w = Tensor::<1>::from_floats(&(0..g * b * c).map(|i| 1.0 + (i % 5) as f32 - 2.0).collect::<Vec<_>>()[..], &device).reshape([g, b, 1, c]);
            let ga = (ya * w.clone()).sum().backward();
            let gb = (yb * w).sum().backward();
            close(&vec_of(xa.grad(&ga).expect("grad")), &vec_of(xb.grad(&gb).expect("grad")), 1e-5, "dx");
            close(&vec_of(sa.grad(&ga).expect("grad")), &vec_of(sb.grad(&gb).expect("grad")), 1e-4, "ds");
        }
    }

    #[test]
    fn burns_operations_give_the_same_forward_and_backward() {
        let device = Device::flex();
        let mut rng = Rng::new(6);
        let dims = [2, 9, 3, 11];
        let x = Tensor::<4>::from_data(TensorData::new((0..2 * 9 * 3 * 11).map(|_| rng.range(-2.0, 2.0)).collect::<Vec<_>>(), dims), &device);
        let s = Tensor::<4>::from_data(TensorData::new((0..2 * 9 * 3).map(|_| rng.range(-4.0, 4.0)).collect::<Vec<_>>(), [2, 9, 3, 1]), &device);
        let g = Tensor::<4>::from_data(TensorData::new((0..2 * 9 * 11).map(|i| (i % 7) as f32 - 3.0).collect::<Vec<_>>(), [2, 9, 1, 11]), &device);
        let (xs, ss, gs) = (x.into_dispatch(), s.into_dispatch(), g.into_dispatch());
        let y = <Dispatch as AgentAttentionBackend>::agent_attention(xs.clone(), ss.clone());
        close(&vec_of(Tensor::<4>::from_dispatch(y)), &vec_of(Tensor::<4>::from_dispatch(composed_forward::<Dispatch>(xs.clone(), ss.clone()))), 1e-6, "forward");
        let (fx, fs) = <Dispatch as AgentAttentionBackend>::agent_attention_backward(xs.clone(), ss.clone(), gs.clone());
        let (cx, cs) = composed_backward::<Dispatch>(xs, ss, gs);
        close(&vec_of(Tensor::<4>::from_dispatch(fx)), &vec_of(Tensor::<4>::from_dispatch(cx)), 1e-5, "dx");
        close(&vec_of(Tensor::<4>::from_dispatch(fs)), &vec_of(Tensor::<4>::from_dispatch(cs)), 1e-4, "ds");
    }

    #[test]
    fn equal_scores_average_and_a_dominant_score_selects() {
        let device = Device::flex();
        let x = Tensor::<3>::from_floats([[[1.0, 5.0], [3.0, -1.0]]], &device);
        let even = agent_attention(x.clone(), Tensor::<3>::from_floats([[[0.5], [0.5]]], &device));
        assert_eq!(vec_of(even), vec![2.0, 2.0]);
        let first = agent_attention(x, Tensor::<3>::from_floats([[[0.0], [-1e9]]], &device));
        assert_eq!(vec_of(first), vec![1.0, 5.0]);
    }
}
