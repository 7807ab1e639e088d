//! The max over other agents of Section 4.2 (the edge embedder's aggregation) as one backend
//! operation with its own backward.
//!
//! burn's `max_dim` under autodiff computes the maximum with its indices (an argmax and a
//! gather), and its backward scatters the incoming gradient into a zeroed tensor through those
//! indices with a generic scatter (3.5 % of a TD3 update in `perf` alone). This
//! operation reduces the agent axis in one pass, and its backward finds, for every output
//! element, the first agent slot that equals the maximum and routes the gradient there, in one
//! pass that writes the input gradient once. The TD3 update got 1.14× faster (`learner/PERF.md`).
//!
//! Ties (the padding copies of `ObsBatch::pack`) send the whole gradient to the first of the
//! equal slots, as `max_dim` does: the copies are the same function of the weights, so the
//! weights' gradient is the same whichever copy receives it.
//!
//! Like [`crate::kernels::celu`], a burn backend extension for flex and, with the `autodiff`
//! feature, for `Autodiff` over it; other backends use burn's `max_dim` (the trait's default
//! bodies).

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, TensorMetadata, backend_extension};
use burn::tensor::{DType, Tensor};

use crate::kernels::flex::f32_tensor;
use crate::kernels::simd::vectorized;

/// The maximum over the second-to-last axis (the agent slots), that axis kept with size 1.
#[backend_extension(Flex, Autodiff: cfg(any(test, feature = "autodiff")))]
pub trait AgentMaxBackend: Backend {
    /// `y[.., 0, c] = max_k x[.., k, c]`.
    fn agent_max(x: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_max::<Self>(x)
    }

    /// The gradient with respect to `x` of [`AgentMaxBackend::agent_max`], from its input
    /// `x`, its output `y` and the incoming gradient `grad` (shaped like `y`): `grad` at the
    /// first slot `k` where `x[.., k, c] == y[.., 0, c]`, zero elsewhere.
    fn agent_max_backward(x: FloatTensor<Self>, y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_backward::<Self>(x, y, grad)
    }
}

/// The forward from burn's operations.
fn composed_max<B: Backend>(x: FloatTensor<B>) -> FloatTensor<B> {
    let d = x.shape().num_dims();
    B::float_max_dim(x, d - 2)
}

/// The backward from burn's operations, in float arithmetic only: `hit = 1 − sign(y − x)`
/// (1 where `x` is the maximum, as `x ≤ y`), the first hit where the running count of hits
/// along the slots is 1, times `grad`.
fn composed_backward<B: Backend>(x: FloatTensor<B>, y: FloatTensor<B>, grad: FloatTensor<B>) -> FloatTensor<B> {
    let shape = x.shape();
    let d = shape.num_dims();
    let below = B::float_sign(B::float_sub(B::float_expand(y, shape.clone()), x));
    let hits = B::float_add_scalar(B::float_neg(below), 1.0.into());
    let seen = B::float_cumsum(hits.clone(), d - 2);
    let first = B::float_mul(hits, B::float_clamp(B::float_add_scalar(B::float_neg(seen), 2.0.into()), 0.0.into(), 1.0.into()));
    B::float_mul(first, B::float_expand(grad, shape))
}

/// Max over the agent axis of every row: the edge embedder's aggregation.
///
/// # Shapes
/// - `x`: `[.., K, C]`, output `[.., 1, C]` (as `x.max_dim(D - 2)`)
pub fn agent_max<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as AgentMaxBackend>::agent_max(x.into_dispatch()))
}

/// `(outer, K, C)` of a shape `[.., K, C]`.
fn split(dims: &[usize]) -> (usize, usize, usize) {
    let d = dims.len();
    (dims[..d - 2].iter().product(), dims[d - 2], dims[d - 1])
}

/// `y[o, c] = max_k x[o, k, c]` over row-major slices.
fn max_rows(x: &[f32], y: &mut [f32], dims: (usize, usize, usize)) {
    struct Op<'a>(&'a [f32], &'a mut [f32], (usize, usize, usize));
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            max_rows_body(self.0, self.1, self.2)
        }
    }
    vectorized(Op(x, y, dims))
}

#[inline(always)]
fn max_rows_body(x: &[f32], y: &mut [f32], (outer, k, c): (usize, usize, usize)) {
    for (rows, out) in x.chunks_exact(k * c).zip(y.chunks_exact_mut(c)).take(outer) {
        out.copy_from_slice(&rows[..c]);
        for row in rows.chunks_exact(c).skip(1) {
            for (m, &v) in out.iter_mut().zip(row) {
                *m = if v > *m { v } else { *m };
            }
        }
    }
}

/// `dx[o, k, c] = g[o, c]` at the first `k` with `x[o, k, c] == y[o, c]`, else 0.
fn route_rows(x: &[f32], y: &[f32], g: &[f32], dx: &mut [f32], dims: (usize, usize, usize)) {
    struct Op<'a>([&'a [f32]; 3], &'a mut [f32], &'a mut [f32], (usize, usize, usize));
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            let [x, y, g] = self.0;
            route_rows_body(x, y, g, self.1, self.2, self.3)
        }
    }
    let mut left = vec![0.0f32; dims.2];
    vectorized(Op([x, y, g], dx, &mut left, dims))
}

/// `left[c]` is the gradient not yet routed: `g` until the first maximal slot takes it, then 0,
/// so the loop is branch-free selects that vectorise.
#[inline(always)]
fn route_rows_body(x: &[f32], y: &[f32], g: &[f32], dx: &mut [f32], left: &mut [f32], (outer, k, c): (usize, usize, usize)) {
    for o in 0..outer {
        let (y, g) = (&y[o * c..(o + 1) * c], &g[o * c..(o + 1) * c]);
        left.copy_from_slice(g);
        for s in 0..k {
            let base = (o * k + s) * c;
            let (xs, ds) = (&x[base..base + c], &mut dx[base..base + c]);
            for (((d, &xv), &yv), l) in ds.iter_mut().zip(xs).zip(y).zip(left.iter_mut()) {
                let hit = xv == yv;
                *d = if hit { *l } else { 0.0 };
                *l = if hit { 0.0 } else { *l };
            }
        }
    }
}

impl AgentMaxBackend for Flex {
    fn agent_max(x: FloatTensor<Self>) -> FloatTensor<Self> {
        if x.dtype() != DType::F32 {
            return composed_max::<Self>(x);
        }
        let x = x.to_contiguous();
        let Some(xs) = x.as_slice::<f32>() else { return composed_max::<Self>(x) };
        let mut shape = x.layout().shape().clone();
        let dims = split(&shape);
        let d = shape.num_dims();
        shape[d - 2] = 1;
        let mut y = vec![0.0; dims.0 * dims.2];
        max_rows(xs, &mut y, dims);
        f32_tensor(y, shape)
    }

    fn agent_max_backward(x: FloatTensor<Self>, y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        if [&x, &y, &grad].iter().any(|t| t.dtype() != DType::F32) || grad.layout().shape() != y.layout().shape() {
            return composed_backward::<Self>(x, y, grad);
        }
        let (x, y, grad) = (x.to_contiguous(), y.to_contiguous(), grad.to_contiguous());
        let (Some(xs), Some(ys), Some(gs)) = (x.as_slice::<f32>(), y.as_slice::<f32>(), grad.as_slice::<f32>()) else {
            return composed_backward::<Self>(x, y, grad);
        };
        let shape = x.layout().shape().clone();
        let dims = split(&shape);
        let mut dx = vec![0.0; xs.len()];
        route_rows(xs, ys, gs, &mut dx, dims);
        f32_tensor(dx, shape)
    }
}

/// [`AgentMaxBackend::agent_max`] under burn's autodiff, with its own backward step.
#[cfg(any(test, feature = "autodiff"))]
mod autodiff {
    use burn::backend::Autodiff;
    use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, unary};
    use burn::backend::tensor::FloatTensor;

    use super::AgentMaxBackend;

    /// The backward step of [`AgentMaxBackend::agent_max`] under autodiff: its state is the input
    /// and the output.
    #[derive(Debug)]
    struct AgentMaxStep;

    impl<B: AgentMaxBackend> Backward<B, 1> for AgentMaxStep {
        type State = (FloatTensor<B>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
            let (x, y) = ops.state;
            unary::<B, _>(ops.parents, ops.node, grads, |grad| B::agent_max_backward(x, y, grad));
        }
    }

    impl<B: AgentMaxBackend, C: CheckpointStrategy> AgentMaxBackend for Autodiff<B, C> {
        fn agent_max(x: FloatTensor<Self>) -> FloatTensor<Self> {
            let (x, node) = x.into_parts();
            match AgentMaxStep.prepare::<C>([node]).compute_bound().stateful() {
                OpsKind::Tracked(prep) => {
                    let y = B::agent_max(x.clone());
                    prep.finish((x, y.clone()), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::agent_max(x)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use burn::tensor::{Device, TensorData};

    fn vec_of<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32")
    }

    /// `[g, b, k, c]` values with ties: slot k ≥ 1 of every other row copies slot 0, as the
    /// batch packer's padding does.
    fn input(rng: &mut Rng, [g, b, k, c]: [usize; 4]) -> Vec<f32> {
        let mut v: Vec<f32> = (0..g * b * k * c).map(|_| rng.range(-1.0, 3.0)).collect();
        for row in 0..g * b {
            if row % 2 == 0 {
                for s in 1..k {
                    for i in 0..c {
                        v[(row * k + s) * c + i] = v[row * k * c + i];
                    }
                }
            }
        }
        v
    }

    #[test]
    fn forward_and_gradient_equal_burns_max_dim_with_ties() {
        let device = Device::flex().autodiff();
        let mut rng = Rng::new(3);
        for dims in [[1, 5, 1, 3], [1, 6, 3, 80], [2, 7, 2, 80], [2, 4, 4, 5]] {
            let v = input(&mut rng, dims);
            let t = || Tensor::<4>::from_data(TensorData::new(v.clone(), dims), &device).require_grad();
            let (a, b) = (t(), t());
            let ya = agent_max(a.clone());
            let yb = b.clone().max_dim(2);
            assert_eq!(ya.dims(), yb.dims());
            assert_eq!(vec_of(ya.clone()), vec_of(yb.clone()), "{dims:?} forward");
            // A downstream weighting, so the incoming gradient is not all ones.
            let n = dims[0] * dims[1] * dims[3];
            let w = Tensor::<1>::from_floats(&(0..n).map(|i| 1.0 + (i % 5) as f32).collect::<Vec<_>>()[..], &device)
                .reshape([dims[0], dims[1], 1, dims[3]]);
            let ga = (ya * w.clone()).sum().backward();
            let gb = (yb * w).sum().backward();
            let da = vec_of(a.grad(&ga).expect("grad"));
            let db = vec_of(b.grad(&gb).expect("grad"));
            assert_eq!(da, db, "{dims:?} gradient");
        }
    }

    #[test]
    fn burns_operations_give_the_same_backward() {
        let device = Device::flex();
        let mut rng = Rng::new(4);
        let dims = [2, 9, 3, 11];
        let x = Tensor::<4>::from_data(TensorData::new(input(&mut rng, dims), dims), &device);
        let y = agent_max(x.clone());
        let g = Tensor::<4>::from_data(TensorData::new((0..2 * 9 * 11).map(|i| i as f32).collect::<Vec<_>>(), [2, 9, 1, 11]), &device);
        let (xs, ys, gs) = (x.into_dispatch(), y.into_dispatch(), g.into_dispatch());
        let fast = <Dispatch as AgentMaxBackend>::agent_max_backward(xs.clone(), ys.clone(), gs.clone());
        let composed = composed_backward::<Dispatch>(xs, ys, gs);
        assert_eq!(vec_of(Tensor::<4>::from_dispatch(fast)), vec_of(Tensor::<4>::from_dispatch(composed)));
    }

    #[test]
    fn a_view_is_reduced_as_its_values() {
        let device = Device::flex();
        let x = Tensor::<3>::from_floats([[[1.0, 5.0], [4.0, 2.0]], [[-1.0, -3.0], [-2.0, 0.5]]], &device);
        // Swapping the last two axes makes a strided view.
        let y = agent_max(x.swap_dims(1, 2));
        assert_eq!(vec_of(y), vec![5.0, 4.0, -1.0, 0.5]);
    }
}
