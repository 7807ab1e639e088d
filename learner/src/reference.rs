//! The TD3 update through burn's autodiff, as it was before the hand-derived pass of
//! [`crate::dense`]: kept as the reference that pass is checked against (its gradients, and
//! whole updates from the same initial weights, in `crate::dense` and `crate::td3` tests) and
//! benchmarked beside (`crate::bench`). The same algorithm, losses, noise streams, Adam and
//! soft updates as [`crate::td3::Td3`]; not used for training.
//!
//! Reads top to bottom like CleanRL's `td3_continuous_action.py`: target actions with clipped
//! noise, the min of the twin target critics, the critic loss, then every `policy_delay`
//! updates the actor loss and the soft target updates.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use yana_shared::config::Td3Config;
use yana_shared::model::{Actor, NetConfig, Obs, TwinCritic};
use yana_shared::rng::{Rng, Stream};
use yana_shared::ACTION_DIM;

use crate::batch::EgoBatch;
use crate::td3::{Td3Error, UpdateStats};

/// TD3's networks (burn modules), optimizers and counters.
pub struct BurnTd3 {
    pub(crate) cfg: Td3Config,
    pub(crate) seed: u64,
    pub(crate) device: Device,
    pub(crate) actor: Slot<Actor>,
    pub(crate) critic: Slot<TwinCritic>,
    /// Target networks live on the plain (non-autodiff) device: nothing differentiates them.
    pub(crate) target_actor: Slot<Actor>,
    pub(crate) target_critic: Slot<TwinCritic>,
    pub(crate) actor_optim: ModuleOptimizer,
    pub(crate) critic_optim: ModuleOptimizer,
    /// Critic updates done.
    pub(crate) updates: u64,
    /// Actor (and target) updates done.
    pub(crate) actor_updates: u64,
}

/// Adam as PyTorch's defaults (β = (0.9, 0.999), ε = 1e-8), fused into one pass per tensor
/// (`crate::adam`; the same arithmetic and state record as burn's `AdamConfig` would give).
pub(crate) fn adam() -> ModuleOptimizer {
    ModuleOptimizer::from(crate::adam::FusedAdam::default())
}

impl BurnTd3 {
    /// Fresh networks (targets equal to the online networks) seeded by `seed`, on the
    /// autodiff version of `device` (pass `Device::flex()`): the same weights
    /// `crate::td3::Td3::new` starts from.
    pub fn new(cfg: Td3Config, seed: u64, device: &Device) -> Self {
        let device = device.clone().inner().autodiff();
        device.seed(seed);
        let net = NetConfig::from(&cfg);
        let actor = net.init_actor(&device);
        let critic = net.init_critics(&device);
        Self {
            target_actor: Slot::new(actor.valid()),
            target_critic: Slot::new(critic.valid()),
            actor: Slot::new(actor),
            critic: Slot::new(critic),
            actor_optim: adam(),
            critic_optim: adam(),
            cfg,
            seed,
            device,
            updates: 0,
            actor_updates: 0,
        }
    }

    /// One TD3 step on a batch of ego samples: a critic update, and on every
    /// `policy_delay`-th call an actor update and soft target updates.
    pub fn update(&mut self, batch: &EgoBatch) -> Result<UpdateStats, Td3Error> {
        let update = self.updates;
        if batch.is_empty() {
            return Err(Td3Error::EmptyBatch { update });
        }
        let cfg = &self.cfg;
        let b = batch.len();
        let plain = self.device.clone().inner();
        let column = |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [b, 1]), &plain);
        let (target_actor, target_critic, critic) = (&*self.target_actor, &*self.target_critic, &*self.critic);

        // The TD target needs only the target networks and the online critic's forward needs
        // only the online critic, so the two run side by side on two rayon threads (with one
        // thread, one after the other). Neither reads what the other writes.
        let target = || {
            // Target policy smoothing: a' = clip(π_targ(s') + clip(ε, ±c), −1, 1), ε ~ N(0, σ²).
            // The noise of update i comes from its own stream of the seed, so a resumed run draws the same.
            let next_obs = batch.next_obs.to_tensors(&plain);
            // The target actor acts on what the robots observed of s' (an asymmetric
            // actor–critic where the run trains on observations); the critics judge s'.
            let next_seen = batch.observed.as_ref().map_or_else(|| next_obs.clone(), |(_, n)| n.to_tensors(&plain));
            let mut rng = Rng::of(self.seed, Stream::TargetNoise { update });
            let noise: Vec<f32> = (0..b * ACTION_DIM)
                .map(|_| (rng.normal() * cfg.policy_noise).clamp(-cfg.noise_clip, cfg.noise_clip))
                .collect();
            let noise = Tensor::<2>::from_data(TensorData::new(noise, [b, ACTION_DIM]), &plain);
            let next_action = (target_actor.forward(&next_seen) + noise).clamp(-1.0, 1.0);

            // y = r + γ (1 − τ) min(Q1_targ, Q2_targ)(s', a').
            let q_next = target_critic.forward(&next_obs, next_action); // [2, B, 1]
            let q_next: Tensor<2> = q_next.min_dim(0).reshape([b, 1]);
            let not_done = column(&batch.terminal).neg() + 1.0;
            column(&batch.reward) + not_done * q_next * cfg.gamma
        };
        let online = || {
            let obs = batch.obs.to_tensors(&self.device);
            let actions = Tensor::<2>::from_data(TensorData::new(batch.action.clone(), [b, ACTION_DIM]), &self.device);
            let q = critic.forward(&obs, actions); // [2, B, 1]
            (obs, q)
        };
        let (y, (obs, q)) = rayon::join(target, online);
        let y: Tensor<3> = Tensor::from_inner(y).unsqueeze(); // [1, B, 1]

        // Critic loss: MSE(Q1, y) + MSE(Q2, y), both critics in one stacked pass.
        let q_mean = q.clone().inner().mean().into_scalar::<f32>();
        let pair = |t: Tensor<3>| -> [f32; 2] {
            let v = t.into_data().try_to_vec::<f32>().unwrap_or_default();
            [v.first().copied().unwrap_or(f32::NAN), v.get(1).copied().unwrap_or(f32::NAN)]
        };
        let qf_values = pair(q.clone().inner().mean_dim(1));
        let qf_loss = pair((q.clone().inner() - y.clone().inner()).square().mean_dim(1));
        let critic_loss = (q - y).square().mean() * 2.0;
        let critic_loss_value = critic_loss.clone().inner().into_scalar::<f32>();
        if !(critic_loss_value.is_finite() && q_mean.is_finite()) {
            return Err(Td3Error::NonFinite { update, what: "critic loss", value: critic_loss_value });
        }
        // The critic's backward pass and Adam step. On the updates that train the actor, the
        // actor's forward pass runs beside it: it reads only the actor, which this step does
        // not touch (the loss through the critic comes after, with the stepped critic).
        let actor_turn = update.is_multiple_of(u64::from(cfg.policy_delay));
        let (critic, critic_optim, actor) = (&mut self.critic, &mut self.critic_optim, &*self.actor);
        let critic_step = || {
            let grads = GradientsParams::from_grads(critic_loss.backward(), &**critic);
            critic.apply(|c| critic_optim.step(cfg.critic_lr, c, grads));
        };
        let seen = batch.observed.as_ref().map_or_else(|| obs.clone(), |(o, _)| o.to_tensors(&self.device));
        let ((), pre) = rayon::join(critic_step, || actor_turn.then(|| actor.forward_preactivation(&seen)));
        self.updates += 1;

        let mut actor_loss_value = None;
        if let Some(pre) = pre {
            // Actor loss: −mean Q1(s, π(o)), o = s unless the run trains on observations. The critic is frozen for this backward pass, so
            // no gradient of its weights is computed, only the one through it to the action.
            let (actor, critic) = (&*self.actor, &*self.critic);
            let actor_step = || {
                let frozen = critic.clone().no_grad();
                let mut actor_loss = -frozen.forward_one(&obs, pre.clone().tanh(), 0).mean();
                if cfg.preactivation_l2 > 0.0 {
                    // Keeps the tanh out of saturation, where no gradient could bring it back.
                    actor_loss = actor_loss + pre.square().mean() * cfg.preactivation_l2;
                }
                let value = actor_loss.clone().inner().into_scalar::<f32>();
                if !value.is_finite() {
                    return Err(Td3Error::NonFinite { update, what: "actor loss", value });
                }
                Ok((value, GradientsParams::from_grads(actor_loss.backward(), actor)))
            };
            // Soft updates: θ_targ ← τ θ + (1 − τ) θ_targ. The critic has already stepped, so its
            // target moves beside the actor's backward pass (on a second rayon thread), and is
            // kept only if the actor step is taken.
            let tau = f64::from(cfg.tau);
            let target_critic = &*self.target_critic;
            let (actor_result, moved_target_critic) =
                rayon::join(actor_step, || soft_update(target_critic.clone(), critic, tau));
            let (value, grads) = actor_result?;
            let optim = &mut self.actor_optim;
            self.actor.apply(|actor| optim.step(cfg.actor_lr, actor, grads));
            self.actor_updates += 1;
            actor_loss_value = Some(value);
            let actor = &*self.actor;
            self.target_actor.apply(|t| soft_update(t, actor, tau));
            self.target_critic = Slot::new(moved_target_critic);
        }
        Ok(UpdateStats { critic_loss: critic_loss_value, actor_loss: actor_loss_value, q_mean, qf_loss, qf_values, samples: b })
    }

    /// Critic updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Actor updates done.
    pub fn actor_updates(&self) -> u64 {
        self.actor_updates
    }

    /// The configuration.
    pub fn config(&self) -> &Td3Config {
        &self.cfg
    }

    /// The online actor (on the autodiff device).
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The online twin critics (on the autodiff device).
    pub fn critic(&self) -> &TwinCritic {
        &self.critic
    }

    /// The online actor's weights as burnpack bytes, for broadcasting to actor processes:
    /// `NetConfig::init_actor(&Device::flex()).load_bytes(&bytes)` rebuilds it there.
    pub fn actor_weights_bytes(&self) -> Result<Vec<u8>, burn::store::RecordError> {
        self.actor.to_bytes()
    }

    /// Whether every weight of the online actor is finite: checked before each broadcast, so
    /// that no actor ever receives NaN or infinite weights.
    pub fn actor_is_finite(&self) -> bool {
        all_finite(&*self.actor)
    }

    /// Whether every weight of all four networks is finite: checked before each checkpoint,
    /// so that a good checkpoint is never replaced by a diverged one.
    pub fn is_finite(&self) -> bool {
        all_finite(&*self.actor) && all_finite(&*self.critic) && all_finite(&*self.target_actor) && all_finite(&*self.target_critic)
    }

    /// The online actor's actions for a batch, without autodiff.
    pub fn act(&self, obs: &Obs) -> Tensor<2> {
        self.actor.valid().forward(obs)
    }
}

fn all_finite<M: Module>(m: &M) -> bool {
    struct Finite(bool);
    impl ModuleVisitor for Finite {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if self.0 {
                self.0 = param.val().into_data().iter::<f32>().all(f32::is_finite);
            }
        }
    }
    let mut v = Finite(true);
    m.visit(&mut v);
    v.0
}

/// A module the optimizer can consume and give back without a clone: holding the only
/// reference lets the backend update weight buffers in place.
pub(crate) struct Slot<M>(Option<M>);

impl<M> Slot<M> {
    pub(crate) fn new(m: M) -> Self {
        Self(Some(m))
    }

    /// Replaces the module by `f(module)`.
    pub(crate) fn apply(&mut self, f: impl FnOnce(M) -> M) {
        let m = self.0.take().expect("a slot is refilled before anyone reads it");
        self.0 = Some(f(m));
    }
}

impl<M> std::ops::Deref for Slot<M> {
    type Target = M;
    fn deref(&self) -> &M {
        self.0.as_ref().expect("a slot is refilled before anyone reads it")
    }
}

/// Collects a module's float parameters, flattened, in traversal order, without autodiff.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.push(param.val().inner().flatten(0, D - 1));
    }
}

/// Moves each float parameter a fraction `tau` towards the collected online values.
struct Lerp {
    online: std::vec::IntoIter<Tensor<1>>,
    tau: f64,
}

impl ModuleMapper for Lerp {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let online = self.online.next().expect("target and online networks have the same parameters");
        let tau = self.tau;
        param.map(|t| {
            let shape = t.shape();
            t.clone() + (online.reshape(shape) - t) * tau
        })
    }
}

/// `target ← target + τ (online − target)` for every parameter: TD3's soft update.
pub fn soft_update<M: Module>(target: M, online: &M, tau: f64) -> M {
    let mut c = Collect(Vec::new());
    online.visit(&mut c);
    target.map(&mut Lerp { online: c.0.into_iter(), tau })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.inner().into_data().try_to_vec::<f32>().expect("f32 tensor")
    }

    #[test]
    fn soft_update_moves_each_weight_tau_of_the_way() {
        let dev = Device::flex();
        let net = NetConfig::new(true);
        dev.seed(1);
        let (target, online) = (net.init_actor(&dev), net.init_actor(&dev));
        let (t0, o0) = (values(target.hidden.weight.val()), values(online.hidden.weight.val()));
        let moved = soft_update(target, &online, 0.25);
        let t1 = values(moved.hidden.weight.val());
        for ((t0, o0), t1) in t0.iter().zip(&o0).zip(&t1) {
            assert!((t1 - (0.75 * t0 + 0.25 * o0)).abs() < 1e-7);
        }
        let critics = (net.init_critics(&dev), net.init_critics(&dev));
        let (c0, d0) = (values(critics.0.state.weight.val()), values(critics.1.state.weight.val()));
        let moved = soft_update(critics.0, &critics.1, 1.0);
        let moved = values(moved.state.weight.val());
        assert!(moved.iter().zip(&d0).all(|(m, d)| (m - d).abs() < 1e-7), "τ = 1 copies");
        assert_ne!(c0, d0);
    }
}
