//! CELU (α = 1) as one backend operation with its own backward, instead of the six
//! elementwise operations (and their autodiff nodes) that `relu(x) + exp(−relu(−x)) − 1` takes.
//!
//! Forward: `y = x` where `x > 0`, else `exp(x) − 1`, in one pass with an exponential that the
//! compiler vectorises (flex's own `exp` is a scalar libm call per element, about 14 % of a
//! TD3 update in `perf`). Backward: `CELU'(x) = 1` where `x > 0`, else `exp(x) = y + 1`, so it
//! needs only the output and no exponential at all.
//!
//! It is a burn backend extension: implemented for the flex backend and, with the `autodiff`
//! feature (the learner's burn reference and the tests), for `Autodiff` over it (whose
//! backward calls [`CeluBackend::celu_backward`]); other backends compute the same function
//! from burn's operations (the trait's default bodies). The production binaries run no burn
//! autodiff and build without it.

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::tensor::{DType, Tensor};

use crate::kernels::flex::dense_owned_f32;
use crate::kernels::simd::vectorized;

/// CELU with α = 1 as a backend operation.
#[backend_extension(Flex, Autodiff: cfg(any(test, feature = "autodiff")))]
pub trait CeluBackend: Backend {
    /// `y = x` where `x > 0`, else `exp(x) − 1`.
    fn celu(x: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_celu::<Self>(x)
    }

    /// `grad · CELU'(x)` from CELU's output `y`: `grad` where `y > 0`, else `grad · (y + 1)`.
    fn celu_backward(y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_backward::<Self>(y, grad)
    }
}

/// CELU from burn's operations: `relu(x) + exp(−relu(−x)) − 1`.
fn composed_celu<B: Backend>(x: FloatTensor<B>) -> FloatTensor<B> {
    let pos = B::relu(x.clone());
    let neg = B::float_exp(B::float_neg(B::relu(B::float_neg(x))));
    B::float_sub_scalar(B::float_add(pos, neg), 1.0.into())
}

/// CELU's backward from burn's operations: `grad · (1 − relu(−y))`.
fn composed_backward<B: Backend>(y: FloatTensor<B>, grad: FloatTensor<B>) -> FloatTensor<B> {
    let d = B::float_add_scalar(B::float_neg(B::relu(B::float_neg(y))), 1.0.into());
    B::float_mul(grad, d)
}

/// CELU (α = 1) of every element: the activation of every hidden layer of Tables 1–2.
pub fn celu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as CeluBackend>::celu(x.into_dispatch()))
}

/// `exp(x)` for `x ≤ 0`, to about 2 ulp: Cephes' range reduction and degree-5 polynomial,
/// branch-free so that loops over it vectorise. Below −87 it returns exp(−87) ≈ 1.6e−38.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Round to nearest by the 1.5·2²³ trick (no libm call, vectorises on SSE2).
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    // Plain products and sums: `mul_add` without the FMA target feature is a libm call.
    let p = 1.987_569_1e-4_f32;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 0.5;
    let e = p * r * r + r + 1.0;
    // 2ⁿ for n in −126..=0: the float whose exponent field is n + 127. t's low mantissa bits
    // hold n (t = 1.5·2²³ + n), and its high bits shift out, so integer operations alone
    // make it (a float-to-int `as` would be a scalar, saturating conversion per element).
    let scale = f32::from_bits(t.to_bits().wrapping_add(127) << 23);
    e * scale
}

#[inline(always)]
fn celu_value(x: f32) -> f32 {
    let e = exp_nonpositive(x.min(0.0)) - 1.0;
    if x > 0.0 { x } else { e }
}

/// CELU of one value: the loop body of [`celu_in_place`], for fused loops elsewhere (the
/// learner's bias + CELU epilogues). Call it inside a `crate::kernels::simd::vectorized` body.
#[inline(always)]
pub fn celu_scalar(x: f32) -> f32 {
    celu_value(x)
}

/// `CELU'(x)` from the output `y = CELU(x)`: 1 where `y > 0`, else `y + 1` (= `exp(x)`).
#[inline(always)]
pub fn celu_derivative_from_output(y: f32) -> f32 {
    if y > 0.0 { 1.0 } else { y + 1.0 }
}

/// CELU over a slice, in place, vectorised for this CPU (`crate::kernels::simd`).
pub fn celu_in_place(v: &mut [f32]) {
    vectorized(|| {
        for x in v.iter_mut() {
            *x = celu_value(*x);
        }
    })
}

/// `grad · CELU'(x)` from the output `y`, in place in `grad`, vectorised for this CPU.
pub fn celu_backward_in_place(y: &[f32], grad: &mut [f32]) {
    vectorized(|| {
        for (g, &y) in grad.iter_mut().zip(y) {
            *g *= celu_derivative_from_output(y);
        }
    })
}

impl CeluBackend for Flex {
    fn celu(x: FloatTensor<Self>) -> FloatTensor<Self> {
        if x.dtype() != DType::F32 {
            return composed_celu::<Self>(x);
        }
        let mut x = dense_owned_f32(x);
        celu_in_place(x.storage_mut::<f32>());
        x
    }

    fn celu_backward(y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        if y.dtype() != DType::F32 || grad.dtype() != DType::F32 || y.layout().shape() != grad.layout().shape() {
            return composed_backward::<Self>(y, grad);
        }
        let y = y.to_contiguous();
        let Some(ys) = y.as_slice::<f32>() else { return composed_backward::<Self>(y, grad) };
        let mut grad = dense_owned_f32(grad);
        celu_backward_in_place(ys, grad.storage_mut::<f32>());
        grad
    }
}

/// [`CeluBackend::celu`] under burn's autodiff, with its own backward step.
#[cfg(any(test, feature = "autodiff"))]
mod autodiff {
    use burn::backend::Autodiff;
    use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, unary};
    use burn::backend::tensor::FloatTensor;

    use super::CeluBackend;

    /// The backward step of [`CeluBackend::celu`] under autodiff: its state is the output.
    #[derive(Debug)]
    struct CeluStep;

    impl<B: CeluBackend> Backward<B, 1> for CeluStep {
        type State = FloatTensor<B>;

        fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
            let y = ops.state;
            unary::<B, _>(ops.parents, ops.node, grads, |grad| B::celu_backward(y, grad));
        }
    }

    impl<B: CeluBackend, C: CheckpointStrategy> CeluBackend for Autodiff<B, C> {
        fn celu(x: FloatTensor<Self>) -> FloatTensor<Self> {
            let (x, node) = x.into_parts();
            match CeluStep.prepare::<C>([node]).compute_bound().stateful() {
                OpsKind::Tracked(prep) => {
                    let y = B::celu(x);
                    prep.finish(y.clone(), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::celu(x)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::activation::relu;
    use burn::tensor::{Device, Tensor};

    /// The composition this operation replaces.
    fn reference<const D: usize>(x: Tensor<D>) -> Tensor<D> {
        relu(x.clone()) + relu(-x).neg().exp() - 1.0
    }

    fn inputs() -> Vec<f32> {
        let mut v: Vec<f32> = (-400..=400).map(|i| i as f32 * 0.05).collect();
        v.extend([-100.0, -87.5, -30.0, -1e-6, 0.0, 1e-6, 50.0]);
        v
    }

    #[test]
    fn the_exponential_is_accurate_over_the_nonpositive_range() {
        let (mut worst, mut at) = (0.0f64, 0.0f32);
        for i in 0..87_000 {
            let x = -(i as f32) * 1e-3;
            let want = (x as f64).exp();
            let rel = ((exp_nonpositive(x) as f64 - want) / want).abs();
            if rel > worst {
                (worst, at) = (rel, x);
            }
        }
        assert!(worst < 5e-7, "worst relative error {worst:e} at {at}");
        assert!(exp_nonpositive(-200.0) < 2e-38);
    }

    #[test]
    fn forward_and_gradient_match_the_composed_celu() {
        let device = Device::flex().autodiff();
        let v = inputs();
        let n = v.len();
        let a = Tensor::<1>::from_floats(&v[..], &device).reshape([1, n]).require_grad();
        let b = Tensor::<1>::from_floats(&v[..], &device).reshape([1, n]).require_grad();
        // A downstream weighting, so the incoming gradient is not all ones.
        let w = Tensor::<1>::from_floats(&(0..n).map(|i| 1.0 + (i % 7) as f32).collect::<Vec<_>>()[..], &device).reshape([1, n]);
        let ya = celu(a.clone());
        let yb = reference(b.clone());
        let (fa, fb): (Vec<f32>, Vec<f32>) = (ya.clone().into_data().try_to_vec::<f32>().expect("f32"), yb.clone().into_data().try_to_vec::<f32>().expect("f32"));
        for (i, (p, q)) in fa.iter().zip(&fb).enumerate() {
            assert!((p - q).abs() <= 1e-6 * (1.0 + q.abs()), "forward at {}: {p} vs {q}", v[i]);
        }
        let ga = (ya * w.clone()).sum().backward();
        let gb = (yb * w).sum().backward();
        let da: Vec<f32> = a.grad(&ga).expect("grad").into_data().try_to_vec::<f32>().expect("f32");
        let db: Vec<f32> = b.grad(&gb).expect("grad").into_data().try_to_vec::<f32>().expect("f32");
        for (i, (p, q)) in da.iter().zip(&db).enumerate() {
            if v[i] == 0.0 {
                // CELU'(0) = 1 from both sides; the composed form's relu subgradients give 0.
                assert_eq!(*p, 1.0 + (i % 7) as f32);
                continue;
            }
            assert!((p - q).abs() <= 2e-6 * (1.0 + q.abs()), "gradient at {}: {p} vs {q}", v[i]);
        }
    }

    #[test]
    fn views_and_shared_tensors_are_not_overwritten() {
        let device = Device::flex();
        let x = Tensor::<2>::from_floats([[-1.0, 2.0, -3.0], [4.0, -5.0, 6.0]], &device);
        let kept = x.clone();
        let t = x.transpose();
        let y = celu(t);
        // The input, still held, is unchanged; the transposed view's result is right.
        assert_eq!(kept.into_data().try_to_vec::<f32>().expect("f32"), vec![-1.0, 2.0, -3.0, 4.0, -5.0, 6.0]);
        let got: Vec<f32> = y.into_data().try_to_vec::<f32>().expect("f32");
        let want: Vec<f32> = [-1.0f32, 4.0, 2.0, -5.0, -3.0, 6.0].iter().map(|&x| if x > 0.0 { x } else { x.exp() - 1.0 }).collect();
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-6, "{got:?} vs {want:?}");
        }
    }
}
