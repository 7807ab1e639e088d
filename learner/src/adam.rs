//! Adam in one pass per parameter tensor: the same arithmetic as burn's `Adam` (PyTorch's
//! defaults, no weight decay, no AMSGrad), and the same state record (`AdamState`), so that
//! checkpoints are unchanged, but one loop that updates both moments and the parameter in
//! place instead of thirteen tensor operations, each a pass over memory and an allocation.
//!
//! Per element, at step t (from 1):
//! `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
//! `p ← p − lr · m·c / (√v + ε·√(1−β₂ᵗ))` with `c = √(1−β₂ᵗ) / (1−β₁ᵗ)`,
//! which is burn's formulation of the bias-corrected update.

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::optim::{AdamState, AdaptiveMomentumState, LearningRate, Optimizer};
use burn::tensor::{DType, Device, Tensor};
use yana_shared::kernels::flex::dense_owned_f32;

/// One fused Adam step as a backend operation: returns the new parameter and moments.
#[backend_extension(Flex, Autodiff: cfg(any(test, feature = "reference")))]
pub trait AdamBackend: Backend {
    /// See the module documentation; `step` counts from 1.
    #[allow(clippy::too_many_arguments)]
    fn adam_step(
        param: FloatTensor<Self>,
        grad: FloatTensor<Self>,
        m: FloatTensor<Self>,
        v: FloatTensor<Self>,
        lr: f64,
        betas: (f32, f32),
        epsilon: f32,
        step: u32,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        composed_step::<Self>(param, grad, m, v, lr, betas, epsilon, step)
    }
}

/// The step from burn's operations (what burn's `Adam` computes).
#[allow(clippy::too_many_arguments)]
fn composed_step<B: Backend>(
    p: FloatTensor<B>,
    g: FloatTensor<B>,
    m: FloatTensor<B>,
    v: FloatTensor<B>,
    lr: f64,
    (b1, b2): (f32, f32),
    eps: f32,
    t: u32,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let m = B::float_add(B::float_mul_scalar(m, b1.into()), B::float_mul_scalar(g.clone(), (1.0 - b1).into()));
    let v = B::float_add(B::float_mul_scalar(v, b2.into()), B::float_mul_scalar(B::float_mul(g.clone(), g), (1.0 - b2).into()));
    let (c, e) = factors(b1, b2, eps, t);
    let step = B::float_div(B::float_mul_scalar(m.clone(), c.into()), B::float_add_scalar(B::float_sqrt(v.clone()), e.into()));
    (B::float_sub(p, B::float_mul_scalar(step, lr.into())), m, v)
}

/// `(√(1−β₂ᵗ)/(1−β₁ᵗ), ε·√(1−β₂ᵗ))`, as burn computes them.
fn factors(b1: f32, b2: f32, eps: f32, t: u32) -> (f32, f32) {
    let t = t as i32;
    let bc2 = (1.0 - b2.powi(t)).sqrt();
    (bc2 / (1.0 - b1.powi(t)), eps * bc2)
}

/// The step over slices, in place, vectorised for this CPU (`yana_shared::kernels::simd`; Rust does not
/// contract `a * b + c` into FMA, so every lane computes exactly what the scalar loop would).
pub(crate) fn step_in_place(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], lr: f32, (b1, b2): (f32, f32), eps: f32, t: u32) {
    let (c, e) = factors(b1, b2, eps, t);
    let (k1, k2) = (1.0 - b1, 1.0 - b2);
    yana_shared::kernels::simd::vectorized(|| {
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            *m = b1 * *m + k1 * g;
            *v = b2 * *v + k2 * (g * g);
            *p -= lr * ((*m * c) / (v.sqrt() + e));
        }
    })
}

impl AdamBackend for Flex {
    fn adam_step(
        p: FloatTensor<Self>,
        g: FloatTensor<Self>,
        m: FloatTensor<Self>,
        v: FloatTensor<Self>,
        lr: f64,
        betas: (f32, f32),
        eps: f32,
        t: u32,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let shape = p.layout().shape().clone();
        let same = [&g, &m, &v].iter().all(|x| x.layout().shape() == &shape);
        if !same || [&p, &g, &m, &v].iter().any(|x| x.dtype() != DType::F32) {
            return composed_step::<Self>(p, g, m, v, lr, betas, eps, t);
        }
        let (mut p, mut m, mut v) = (dense_owned_f32(p), dense_owned_f32(m), dense_owned_f32(v));
        let g = g.to_contiguous();
        let Some(gs) = g.as_slice::<f32>() else { return composed_step::<Self>(p, g, m, v, lr, betas, eps, t) };
        step_in_place(p.storage_mut::<f32>(), gs, m.storage_mut::<f32>(), v.storage_mut::<f32>(), lr as f32, betas, eps, t);
        (p, m, v)
    }
}

// Optimizers see the parameters without autodiff; this only routes a stray autodiff tensor to
// burn's operations (the reference's optimizer steps modules trained under autodiff).
#[cfg(any(test, feature = "reference"))]
impl<B: AdamBackend, C: burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy> AdamBackend for burn::backend::Autodiff<B, C> {}

/// Adam with PyTorch's defaults (β = (0.9, 0.999), ε = 1e-8), fused.
#[derive(Clone, Debug)]
pub struct FusedAdam {
    /// β₁, β₂.
    pub betas: (f32, f32),
    /// ε.
    pub epsilon: f32,
}

impl Default for FusedAdam {
    fn default() -> Self {
        Self { betas: (0.9, 0.999), epsilon: 1e-8 }
    }
}

impl Optimizer for FusedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(&self, lr: LearningRate, tensor: Tensor<D>, grad: Tensor<D>, state: Option<Self::State<D>>) -> (Tensor<D>, Option<Self::State<D>>) {
        let (time, m, v) = match state {
            Some(s) => (s.momentum.time + 1, s.momentum.moment_1, s.momentum.moment_2),
            None => (1, grad.zeros_like(), grad.zeros_like()),
        };
        let (p, m, v) = <Dispatch as AdamBackend>::adam_step(
            tensor.into_dispatch(),
            grad.into_dispatch(),
            m.into_dispatch(),
            v.into_dispatch(),
            lr,
            self.betas,
            self.epsilon,
            time as u32,
        );
        let state = AdamState::new(AdaptiveMomentumState::new(time, Tensor::from_dispatch(m), Tensor::from_dispatch(v)));
        (Tensor::from_dispatch(p), Some(state))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum.moment_1 = state.momentum.moment_1.to_device(device);
        state.momentum.moment_2 = state.momentum.moment_2.to_device(device);
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::AdamConfig;

    #[test]
    fn fused_steps_match_burns_adam() {
        let device = Device::flex();
        let n = 1000;
        let p0: Vec<f32> = (0..n).map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0).collect();
        let burn_adam = AdamConfig::new().with_epsilon(1e-8).build();
        let fused = FusedAdam::default();
        let (mut a, mut b) = (Tensor::<1>::from_floats(&p0[..], &device), Tensor::<1>::from_floats(&p0[..], &device));
        let (mut sa, mut sb) = (None, None);
        for step in 0..50 {
            let g: Vec<f32> = (0..n).map(|i| (((i + step * 13) * 71) % 97) as f32 / 48.0 - 1.0).collect();
            let g = Tensor::<1>::from_floats(&g[..], &device);
            (a, sa) = burn_adam.step(1e-3, a, g.clone(), sa);
            (b, sb) = fused.step(1e-3, b, g, sb);
        }
        let (va, vb): (Vec<f32>, Vec<f32>) = (a.into_data().try_to_vec::<f32>().expect("f32"), b.into_data().try_to_vec::<f32>().expect("f32"));
        for (x, y) in va.iter().zip(&vb) {
            assert!((x - y).abs() < 1e-6, "{x} vs {y}");
        }
        let (sa, sb) = (sa.expect("state"), sb.expect("state"));
        assert_eq!(sa.momentum.time, sb.momentum.time);
    }
}
