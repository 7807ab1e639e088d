//! Adam's state for one network as flat buffers in the layout of its weights, the step over
//! them, and the conversion to and from burn's optimizer record, which stays the checkpoint
//! format (`AdamState` per parameter, keyed by the parameter ids of the online network).
//!
//! The conversion goes through `ModuleOptimizer::step` itself with two tiny optimizers that
//! share `FusedAdam`'s state type: [`Inject`] hands each parameter the state built from the
//! flat moments, [`Extract`] returns each parameter's recorded moment as its new value. So the
//! record is exactly the one `FusedAdam` would write (same state type, same parameter ids,
//! same module paths), with no knowledge of burn's private record layout.

use crate::adam::{step_in_place, FusedAdam};
use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamState, AdaptiveMomentumState, GradientsParams, LearningRate, ModuleOptimizer, Optimizer};
use burn::store::RecordError;
use burn::tensor::{Bytes, Device, Tensor};
use std::sync::{Arc, Mutex};

/// Adam's first and second moments of every weight of a network, and the steps taken.
#[derive(Clone, Debug, PartialEq)]
pub struct Moments {
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
    /// Steps taken (every weight of a network steps together).
    pub steps: u64,
}

impl Moments {
    /// No steps yet: zero moments for `len` weights.
    pub fn zeros(len: usize) -> Self {
        Self { m: vec![0.0; len], v: vec![0.0; len], steps: 0 }
    }
}

/// One Adam step (`FusedAdam`'s arithmetic, PyTorch's defaults) of weights `p` with gradient
/// `g` and moments `m`, `v` (the same range of a network), as the network's step `t`
/// (counting from 1).
///
/// # Shapes
/// - `p`, `g`, `m`, `v`: equal lengths
pub fn adam_step(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], lr: f64, t: u64) {
    let a = FusedAdam::default();
    assert!(p.len() == g.len() && p.len() == m.len() && p.len() == v.len(), "Adam over ranges of different lengths");
    step_in_place(p, g, m, v, lr as f32, a.betas, a.epsilon, u32::try_from(t).unwrap_or(u32::MAX));
}

/// Why an optimizer record could not become flat moments.
#[derive(Debug, thiserror::Error)]
pub enum MomentsError {
    /// burn could not read the record.
    #[error("{0}")]
    Record(#[from] RecordError),
    /// Some parameters had taken another number of steps than others (a record this learner
    /// did not write).
    #[error("the optimizer state holds parameters at different step counts ({0:?})")]
    UnevenSteps(Vec<usize>),
}

/// Zero gradients for every parameter of `module`, or its own values as gradients.
fn gradients<M: Module>(module: &M, zeros: bool) -> GradientsParams {
    struct Register(GradientsParams, bool);
    impl ModuleVisitor for Register {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let v = p.val();
            self.0.register(p.id, if self.1 { v.zeros_like() } else { v });
        }
    }
    let mut r = Register(GradientsParams::new(), zeros);
    module.visit(&mut r);
    r.0
}

/// Gives every parameter the state `(steps, m = its gradient, v = its value)`.
#[derive(Clone)]
struct Inject {
    steps: usize,
}

impl Optimizer for Inject {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(&self, _: LearningRate, v: Tensor<D>, m: Tensor<D>, _: Option<AdamState<D>>) -> (Tensor<D>, Option<AdamState<D>>) {
        (v.clone(), Some(AdamState::new(AdaptiveMomentumState::new(self.steps, m, v))))
    }

    fn to_device<const D: usize>(s: AdamState<D>, _: &Device) -> AdamState<D> {
        s
    }
}

/// burn's optimizer for a network holding Adam moments after `steps` steps: `m_values` and
/// `v_values` are the network (its parameter ids and structure, on an autodiff device, where
/// burn's optimizers step) with the first and second moments as its values. With no steps
/// taken it holds no state, as a fresh one does.
pub fn to_optimizer<M: Module>(m_values: &M, v_values: M, steps: u64) -> ModuleOptimizer {
    let mut optim = ModuleOptimizer::from(Inject { steps: steps as usize });
    if steps > 0 {
        let _ = optim.step(0.0, v_values, gradients(m_values, false));
    }
    optim
}

/// Which moment [`Extract`] returns.
#[derive(Clone, Copy)]
enum Which {
    First,
    Second,
}

/// Returns each parameter's recorded moment as its new value and notes its step count
/// (zeros and 0 where it has no state).
#[derive(Clone)]
struct Extract {
    which: Which,
    steps: Arc<Mutex<Vec<usize>>>,
}

impl Optimizer for Extract {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(&self, _: LearningRate, p: Tensor<D>, _: Tensor<D>, s: Option<AdamState<D>>) -> (Tensor<D>, Option<AdamState<D>>) {
        let (steps, value) = match &s {
            Some(s) => (s.momentum.time, match self.which {
                Which::First => s.momentum.moment_1.clone(),
                Which::Second => s.momentum.moment_2.clone(),
            }),
            None => (0, p.zeros_like()),
        };
        self.steps.lock().unwrap_or_else(|e| e.into_inner()).push(steps);
        (value, s)
    }

    fn to_device<const D: usize>(s: AdamState<D>, _: &Device) -> AdamState<D> {
        s
    }
}

/// The moments in an optimizer record (`ModuleOptimizer::into_bytes`) of the network whose
/// parameter ids `ids` has (on an autodiff device): `(ids with the first moments as values,
/// ids with the second moments, steps)`.
pub fn from_optimizer_bytes<M: Module>(bytes: &[u8], ids: &M) -> Result<(M, M, u64), MomentsError> {
    let steps = Arc::new(Mutex::new(Vec::new()));
    let read = |which| -> Result<M, MomentsError> {
        let extract = Extract { which, steps: steps.clone() };
        let mut optim = ModuleOptimizer::from(extract).from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))?;
        Ok(optim.step(0.0, ids.clone(), gradients(ids, true)))
    };
    let (m, v) = (read(Which::First)?, read(Which::Second)?);
    let mut seen = steps.lock().unwrap_or_else(|e| e.into_inner()).clone();
    seen.dedup();
    match seen[..] {
        [] => Ok((m, v, 0)),
        [t] => Ok((m, v, t as u64)),
        _ => Err(MomentsError::UnevenSteps(seen)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::layout::ActorLayout;
    use yana_shared::model::NetConfig;
    use yana_shared::rng::Rng;

    fn random(rng: &mut Rng, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        (0..n).map(|_| rng.range(lo, hi)).collect()
    }

    /// burn's own `FusedAdam` stepping a module, and the flat step, from the same state: the
    /// records each side writes are read by the other, and both reach the same weights.
    #[test]
    fn records_round_trip_and_agree_with_fused_adams_own_steps() {
        let dev = Device::flex().autodiff();
        let net = NetConfig::new(false);
        let lay = ActorLayout::new(net);
        let module = net.init_actor(&dev);
        let mut rng = Rng::new(2);
        let (p0, grads): (Vec<f32>, Vec<Vec<f32>>) = (lay.read(&module), (0..3).map(|_| random(&mut rng, lay.len, -1.0, 1.0)).collect());

        // burn: three steps of FusedAdam through ModuleOptimizer.
        let mut optim = ModuleOptimizer::from(FusedAdam::default());
        let mut stepped = module.clone();
        for g in &grads {
            stepped = optim.step(1e-3, stepped, gradients(&lay.write(module.clone(), g), false));
        }
        let burn_record = optim.into_bytes().expect("record").to_vec();

        // Flat: the same three steps.
        let (mut p, mut mo) = (p0.clone(), Moments::zeros(lay.len));
        for (t, g) in grads.iter().enumerate() {
            adam_step(&mut p, g, &mut mo.m, &mut mo.v, 1e-3, t as u64 + 1);
        }
        mo.steps = 3;
        assert_eq!(p, lay.read(&stepped), "the flat step is FusedAdam's arithmetic");

        // burn's record read flat gives the flat moments.
        let (m, v, steps) = from_optimizer_bytes(&burn_record, &module).expect("burn's record");
        assert_eq!((lay.read(&m), lay.read(&v), steps), (mo.m.clone(), mo.v.clone(), 3));

        // The flat moments written as a record: read back exactly, and burn continues from it
        // as from its own.
        let ours = to_optimizer(&lay.write(module.clone(), &mo.m), lay.write(module.clone(), &mo.v), mo.steps).into_bytes().expect("record");
        let (m, v, steps) = from_optimizer_bytes(&ours, &module).expect("our record");
        assert_eq!((lay.read(&m), lay.read(&v), steps), (mo.m.clone(), mo.v.clone(), 3));
        let g = random(&mut rng, lay.len, -1.0, 1.0);
        let mut theirs = ModuleOptimizer::from(FusedAdam::default()).from_bytes(ours).expect("burn reads our record");
        let next = theirs.step(1e-3, lay.write(module.clone(), &p), gradients(&lay.write(module.clone(), &g), false));
        adam_step(&mut p, &g, &mut mo.m, &mut mo.v, 1e-3, 4);
        assert_eq!(lay.read(&next), p);

        // No steps: an empty record, read as zero moments.
        let empty = to_optimizer(&module, module.clone(), 0).into_bytes().expect("record");
        let (m, _, steps) = from_optimizer_bytes(&empty, &module).expect("empty record");
        assert_eq!((lay.read(&m), steps), (vec![0.0; lay.len], 0));
    }
}
