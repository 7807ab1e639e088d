//! TD3 (Fujimoto et al. 2018) with the networks of Section 4.2, written to read top to bottom
//! like CleanRL's `td3_continuous_action.py`: target actions with clipped noise, the min of the
//! twin target critics, the critic loss, then every `policy_delay` updates the actor loss and
//! the soft target updates. Pure: no IPC, no clocks; randomness from the seeded [`Rng`].
//!
//! The forward and backward passes are the hand-derived ones of [`crate::dense`] over flat
//! weights, not burn's autodiff; [`crate::reference`] keeps the burn version of this same
//! update, which the tests hold this one to. burn's modules remain the format of checkpoints
//! and published weights ([`Td3::actor`], [`Td3::networks`]).
//!
//! Learning rates: 1e-3 for both networks (`Td3Config::actor_lr`, `critic_lr`). The paper
//! names none; the authors' TD3 navigation code uses PyTorch Adam's default, 1e-3, as does
//! CleanRL's TD3 (3e-4 there for MuJoCo, 1e-3 in the original TD3 code). Adam's ε is PyTorch's
//! 1e-8 (burn's default is 1e-5).
//!
//! # Threads
//! The passes that do not depend on each other run side by side through [`rayon::join`]: the
//! TD target beside the online critics' forward passes, the two critics' backward passes and
//! Adam steps, the two halves of the batch through the actor loss, the target critic's soft
//! update beside the actor's step. With [`Td3::run_sequentially`] they run one after the
//! other on the calling thread: each pass writes only its own buffers, so both orders give
//! the same results, bit for bit (`sequential_and_parallel_updates_are_bit_identical`).

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::tensor::{Device, Tensor};
use yana_shared::config::Td3Config;
use yana_shared::model::{Actor, NetConfig, Obs, TwinCritic};
use yana_shared::rng::{Rng, Stream};
use yana_shared::ACTION_DIM;

use crate::batch::EgoBatch;
use crate::dense::actor::{self, ActorActs, ActorScratch};
use crate::dense::critic::{self, CriticActs, CriticScratch};
use crate::dense::elementwise::{add_assign, soft_update};
use crate::dense::encoder::sized;
use crate::dense::layout::{ActorLayout, CriticLayout};
use crate::dense::moments::{self, adam_step, Moments, MomentsError};
use crate::dense::ObsView;

/// What one update measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateStats {
    /// `losses/qf_loss`: MSE of Q1 plus MSE of Q2 against the TD target.
    pub critic_loss: f32,
    /// `losses/actor_loss`: −mean Q1(s, π(s)); only on the updates that train the actor.
    pub actor_loss: Option<f32>,
    /// `losses/q_mean`: mean of both critics' Q(s, a) over the batch.
    pub q_mean: f32,
    /// `losses/qf1_loss` and `losses/qf2_loss` (CleanRL's tags): each critic's MSE against
    /// the TD target; their sum is `critic_loss`.
    pub qf_loss: [f32; 2],
    /// `losses/qf1_values` and `losses/qf2_values`: each critic's mean Q(s, a) over the batch.
    pub qf_values: [f32; 2],
    /// Ego samples in the batch.
    pub samples: usize,
}

/// Why an update was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Td3Error {
    /// A loss was NaN or infinite; the step it would have taken was not applied. Non-finite
    /// weights show up here too, at the first update that uses them.
    #[error("update {update}: {what} is not finite ({value}); the step was not applied")]
    NonFinite {
        /// Index of the refused update (counting from 0).
        update: u64,
        /// `critic loss` or `actor loss`.
        what: &'static str,
        /// The value.
        value: f32,
    },
    /// The batch holds no ego samples.
    #[error("update {update}: the batch holds no ego samples")]
    EmptyBatch {
        /// Index of the refused update.
        update: u64,
    },
}

/// The four networks as burn modules: what checkpoints store.
#[derive(Clone, Debug)]
pub struct Networks {
    /// The online actor.
    pub actor: Actor,
    /// The online twin critics.
    pub critic: TwinCritic,
    /// The target actor.
    pub target_actor: Actor,
    /// The target twin critics.
    pub target_critic: TwinCritic,
}

/// TD3's networks (flat weights), optimizers and counters.
pub struct Td3 {
    pub(crate) cfg: Td3Config,
    pub(crate) seed: u64,
    actor_layout: ActorLayout,
    critic_layout: CriticLayout,
    /// Online and target weights; the twin critics as `[critic 0 | critic 1]`.
    pub(crate) actor: Vec<f32>,
    pub(crate) critic: Vec<f32>,
    pub(crate) target_actor: Vec<f32>,
    pub(crate) target_critic: Vec<f32>,
    actor_adam: Moments,
    critic_adam: Moments,
    /// burn modules (on the autodiff device, where burn's optimizers step) whose parameter ids
    /// and structure the flat weights are saved under; their values are stale.
    ids: Networks,
    ws: Workspace,
    sequential: bool,
    /// Critic updates done.
    pub(crate) updates: u64,
    /// Actor (and target) updates done.
    pub(crate) actor_updates: u64,
}

/// Activations, gradients and scratch of every pass, kept from update to update.
#[derive(Default)]
struct Workspace {
    /// Target actor (half the batch each), smoothed target actions, twin target critics, TD
    /// target.
    target_actor: [ActorActs; 2],
    next_action: Vec<f32>,
    target_critics: [CriticActs; 2],
    y: Vec<f32>,
    /// The online critics' passes.
    critics: [CriticPass; 2],
    critic_grad: Vec<f32>,
    /// The actor loss, half the batch each.
    actor: [ActorPass; 2],
}

#[derive(Default)]
struct CriticPass {
    acts: CriticActs,
    dq: Vec<f32>,
    scratch: CriticScratch,
}

#[derive(Default)]
struct ActorPass {
    acts: ActorActs,
    action: Vec<f32>,
    q1: CriticActs,
    dq: Vec<f32>,
    da: Vec<f32>,
    dpre: Vec<f32>,
    grad: Vec<f32>,
    scratch: ActorScratch,
    critic_scratch: CriticScratch,
}

/// Runs two closures side by side (rayon) or one after the other.
#[derive(Clone, Copy)]
struct Join(bool);

impl Join {
    fn join<RA: Send, RB: Send>(self, a: impl FnOnce() -> RA + Send, b: impl FnOnce() -> RB + Send) -> (RA, RB) {
        if self.0 { rayon::join(a, b) } else { (a(), b()) }
    }
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Td3 {
    /// Fresh networks (targets equal to the online networks) seeded by `seed`, initialised
    /// on `device` (pass `Device::flex()`) exactly as burn's modules initialise them.
    pub fn new(cfg: Td3Config, seed: u64, device: &Device) -> Self {
        let device = device.clone().inner().autodiff();
        device.seed(seed);
        let net = NetConfig::from(&cfg);
        let actor = net.init_actor(&device);
        let critic = net.init_critics(&device);
        let nets = Networks { target_actor: actor.clone(), target_critic: critic.clone(), actor, critic };
        Self::from_networks(cfg, seed, nets, [Moments::zeros(0), Moments::zeros(0)])
    }

    /// A `Td3` holding `nets` and Adam `moments` (actor, critic); zero-length moments mean
    /// none yet.
    fn from_networks(cfg: Td3Config, seed: u64, nets: Networks, moments: [Moments; 2]) -> Self {
        let net = NetConfig::from(&cfg);
        let (al, cl) = (ActorLayout::new(net), CriticLayout::new(net));
        let [mut actor_adam, mut critic_adam] = moments;
        if actor_adam.m.is_empty() {
            actor_adam = Moments::zeros(al.len);
        }
        if critic_adam.m.is_empty() {
            critic_adam = Moments::zeros(2 * cl.len);
        }
        Self {
            actor: al.read(&nets.actor),
            critic: cl.read_twin(&nets.critic),
            target_actor: al.read(&nets.target_actor),
            target_critic: cl.read_twin(&nets.target_critic),
            actor_layout: al,
            critic_layout: cl,
            actor_adam,
            critic_adam,
            ids: nets,
            ws: Workspace::default(),
            sequential: false,
            cfg,
            seed,
            updates: 0,
            actor_updates: 0,
        }
    }

    /// Starts the online and target actor from `actor`'s weights (`train.init_actor`), keeping
    /// the critics, the optimizers' state and the counters.
    ///
    /// # Panics
    /// If `actor` is not of this run's variant (`td3.edge_embedder`).
    pub fn start_actor_from(&mut self, actor: &Actor) {
        self.actor = self.actor_layout.read(actor);
        self.target_actor = self.actor.clone();
    }

    /// Runs the update's independent passes one after the other on the calling thread
    /// (`true`) or side by side through rayon (`false`, the default). Both give the same
    /// results, bit for bit.
    pub fn run_sequentially(&mut self, sequential: bool) {
        self.sequential = sequential;
    }

    /// One TD3 step on a batch of ego samples: a critic update, and on every
    /// `policy_delay`-th call an actor update and soft target updates.
    pub fn update(&mut self, batch: &EgoBatch) -> Result<UpdateStats, Td3Error> {
        if self.sequential || rayon::current_num_threads() == 1 {
            self.step(batch, Join(false))
        } else if rayon::current_thread_index().is_some() {
            self.step(batch, Join(true))
        } else {
            // Called from outside the pool (the learner's main thread): the whole update runs
            // on a pool thread, so that its joins do not each cross to the pool and back.
            rayon::scope(|_| self.step(batch, Join(true)))
        }
    }

    fn step(&mut self, batch: &EgoBatch, par: Join) -> Result<UpdateStats, Td3Error> {
        let update = self.updates;
        if batch.is_empty() {
            return Err(Td3Error::EmptyBatch { update });
        }
        let (cfg, seed, b) = (&self.cfg, self.seed, batch.len());
        let (al, cl) = (&self.actor_layout, &self.critic_layout);
        let (obs, next_obs) = (ObsView::of(&batch.obs), ObsView::of(&batch.next_obs));
        // The actors' input: what the robots observed, where a run trains on observations (an
        // asymmetric actor–critic: the critics judge the true states); else the same states.
        let (seen, next_seen) = match &batch.observed {
            Some((o, n)) => (ObsView::of(o), ObsView::of(n)),
            None => (obs, next_obs),
        };
        // Every policy_delay-th update steps the actor and the targets; while the critics warm
        // up (a trained actor beside fresh critics), only the target critics.
        let delay_turn = update.is_multiple_of(u64::from(cfg.policy_delay));
        let actor_turn = delay_turn && update >= cfg.critic_warmup;
        let ws = &mut self.ws;
        // The two halves of the batch the actors' passes are split into, one per thread.
        let halves = [0..b.div_ceil(2), b.div_ceil(2)..b];

        // The target actor's forward pass needs only the target actor, the online critics' only
        // the online critics, and the actor's only the actor: all run side by side (the actors
        // on half the batch each, so that two threads share the work evenly).
        let (target_actor, target_critic) = (&self.target_actor, &self.target_critic);
        let (critic_w, actor_w) = (&self.critic, &self.actor);
        let (n0, n1) = (next_seen.rows(halves[0].clone()), next_seen.rows(halves[1].clone()));
        let (r0, r1) = (seen.rows(halves[0].clone()), seen.rows(halves[1].clone()));
        // The critic's rows of the same samples, for Q1(s, π(o)) in the actor's loss.
        let (s0, s1) = (obs.rows(halves[0].clone()), obs.rows(halves[1].clone()));
        {
            let [ta0, ta1] = &mut ws.target_actor;
            let (c0, c1) = critic_w.split_at(cl.len);
            let [p0, p1] = &mut ws.critics;
            let [h0, h1] = &mut ws.actor;
            let target = || par.join(|| actor::forward(target_actor, al, n0, ta0), || actor::forward(target_actor, al, n1, ta1));
            let critics = || par.join(|| critic::forward(c0, cl, obs, &batch.action, &mut p0.acts), || critic::forward(c1, cl, obs, &batch.action, &mut p1.acts));
            let actor = || {
                if actor_turn {
                    par.join(|| actor::forward(actor_w, al, r0, &mut h0.acts), || actor::forward(actor_w, al, r1, &mut h1.acts));
                }
            };
            par.join(target, || par.join(critics, actor));
        }

        // Target policy smoothing: a' = clip(π_targ(s') + clip(ε, ±c), −1, 1), ε ~ N(0, σ²).
        // The noise of update i comes from its own stream of the seed, so a resumed run draws the same.
        let mut rng = Rng::of(seed, Stream::TargetNoise { update });
        let next_action = sized(&mut ws.next_action, b * ACTION_DIM);
        let target_pre = ws.target_actor[0].pre.iter().chain(&ws.target_actor[1].pre);
        for (a, pre) in next_action.iter_mut().zip(target_pre) {
            let noise = (rng.normal() * cfg.policy_noise).clamp(-cfg.noise_clip, cfg.noise_clip);
            *a = (pre.tanh() + noise).clamp(-1.0, 1.0);
        }
        // y = r + γ (1 − τ) min(Q1_targ, Q2_targ)(s', a').
        let (t0, t1) = target_critic.split_at(cl.len);
        let [q0, q1] = &mut ws.target_critics;
        let next_action = &*next_action;
        par.join(|| critic::forward(t0, cl, next_obs, next_action, q0), || critic::forward(t1, cl, next_obs, next_action, q1));
        let y = sized(&mut ws.y, b);
        for (i, y) in y.iter_mut().enumerate() {
            let q_next = q0.q[i].min(q1.q[i]);
            *y = batch.reward[i] + (1.0 - batch.terminal[i]) * q_next * cfg.gamma;
        }

        // Critic loss: MSE(Q1, y) + MSE(Q2, y), and its gradient 2 (Q − y) / B for each critic.
        let y = &ws.y[..b];
        let (mut sq, mut q_sum) = ([0.0f64; 2], [0.0f64; 2]);
        for (k, pass) in ws.critics.iter_mut().enumerate() {
            let dq = sized(&mut pass.dq, b);
            for ((dq, &q), &y) in dq.iter_mut().zip(&pass.acts.q).zip(y) {
                sq[k] += f64::from((q - y) * (q - y));
                q_sum[k] += f64::from(q);
                *dq = 2.0 * (q - y) / b as f32;
            }
        }
        let qf_loss = sq.map(|v| (v / b as f64) as f32);
        let qf_values = q_sum.map(|v| (v / b as f64) as f32);
        let (critic_loss, q_mean) = (((sq[0] + sq[1]) / b as f64) as f32, ((q_sum[0] + q_sum[1]) / (2 * b) as f64) as f32);
        if !(critic_loss.is_finite() && q_mean.is_finite()) {
            return Err(Td3Error::NonFinite { update, what: "critic loss", value: critic_loss });
        }

        // The critics' backward passes and Adam steps, each critic on its own half of the
        // buffers.
        let t = self.critic_adam.steps + 1;
        {
            let n = cl.len;
            let grad = sized(&mut ws.critic_grad, 2 * n);
            let (p0, p1) = self.critic.split_at_mut(n);
            let (g0, g1) = grad.split_at_mut(n);
            let (m0, m1) = self.critic_adam.m.split_at_mut(n);
            let (v0, v1) = self.critic_adam.v.split_at_mut(n);
            let [c0, c1] = &mut ws.critics;
            let lr = cfg.critic_lr;
            let step = |p: &mut [f32], g: &mut [f32], m: &mut [f32], v: &mut [f32], pass: &mut CriticPass| {
                critic::backward(p, cl, obs, &batch.action, &pass.acts, &pass.dq, g, &mut pass.scratch);
                adam_step(p, g, m, v, lr, t);
            };
            par.join(|| step(p0, g0, m0, v0, c0), || step(p1, g1, m1, v1, c1));
        }
        self.critic_adam.steps = t;
        self.updates += 1;
        if delay_turn && !actor_turn {
            soft_update(&mut self.target_critic, &self.critic, cfg.tau);
        }
        if !actor_turn {
            return Ok(UpdateStats { critic_loss, actor_loss: None, q_mean, qf_loss, qf_values, samples: b });
        }

        // Actor loss: −mean Q1(s, π(o)) through the stepped critic 1, frozen (only the gradient
        // to the action is computed), on half the batch per thread; o = s unless the run trains
        // on observations.
        let (q1_w, actor_w) = (&self.critic[..cl.len], &self.actor);
        let q1 = |pass: &mut ActorPass, rows: ObsView<'_>| {
            let n = rows.n;
            let action = sized(&mut pass.action, n * ACTION_DIM);
            for (a, pre) in action.iter_mut().zip(&pass.acts.pre) {
                *a = pre.tanh();
            }
            critic::forward(q1_w, cl, rows, action, &mut pass.q1);
        };
        let [h0, h1] = &mut ws.actor;
        par.join(|| q1(h0, s0), || q1(h1, s1));
        let q1_sum: f64 = h0.q1.q.iter().chain(&h1.q1.q).map(|&q| f64::from(q)).sum();
        let pre_sq: f64 = h0.acts.pre.iter().chain(&h1.acts.pre).map(|&p| f64::from(p * p)).sum();
        // Keeps the tanh out of saturation, where no gradient could bring it back.
        let l2 = cfg.preactivation_l2;
        // TD3+BC: the Q term scaled by λ = α / mean |Q|, plus the squared distance to the
        // batch's own actions (off: λ = 1 and no distance, TD3's loss).
        let (lambda, bc) = match cfg.bc_alpha {
            None => (1.0, 0.0),
            Some(alpha) => {
                let q_abs: f64 = h0.q1.q.iter().chain(&h1.q1.q).map(|&q| f64::from(q.abs())).sum::<f64>() / b as f64;
                let pi = h0.action.iter().chain(&h1.action);
                let dist: f64 = pi.zip(&batch.action).map(|(&p, &a)| f64::from((p - a) * (p - a))).sum::<f64>() / b as f64;
                ((f64::from(alpha) / q_abs.max(1e-6)) as f32, dist)
            }
        };
        let actor_loss = (-f64::from(lambda) * q1_sum / b as f64 + bc + f64::from(l2) * pre_sq / (b * ACTION_DIM) as f64) as f32;
        if !actor_loss.is_finite() {
            return Err(Td3Error::NonFinite { update, what: "actor loss", value: actor_loss });
        }

        // The actor's backward pass (each half into its own gradient, then summed) and Adam
        // step; beside it the target critic's soft update, θ_targ ← τ θ + (1 − τ) θ_targ.
        let bc_on = cfg.bc_alpha.is_some();
        let backward = |pass: &mut ActorPass, rows: ObsView<'_>, taken: &[f32]| {
            let n = rows.n;
            let dq = sized(&mut pass.dq, n);
            dq.fill(-lambda / b as f32);
            let da = sized(&mut pass.da, n * ACTION_DIM);
            critic::action_grad(q1_w, cl, &pass.q1, dq, da, &mut pass.critic_scratch);
            if bc_on {
                for ((da, &a), &t) in da.iter_mut().zip(&pass.action).zip(taken) {
                    *da += 2.0 * (a - t) / b as f32;
                }
            }
            let dpre = sized(&mut pass.dpre, n * ACTION_DIM);
            for (((d, &da), &a), &pre) in dpre.iter_mut().zip(&*da).zip(&pass.action).zip(&pass.acts.pre) {
                *d = da * (1.0 - a * a) + l2 * pre / b as f32;
            }
            let grad = sized(&mut pass.grad, al.len);
            actor::backward(actor_w, al, rows, &pass.acts, dpre, grad, &mut pass.scratch);
        };
        let tau = cfg.tau;
        let (critic_w, target_critic) = (&self.critic, &mut self.target_critic);
        let (t0, t1) = batch.action.split_at(halves[1].start * ACTION_DIM);
        par.join(|| par.join(|| backward(h0, r0, t0), || backward(h1, r1, t1)), || soft_update(target_critic, critic_w, tau));
        // The halves' gradients summed, Adam, and the target actor's soft update: elementwise,
        // so each thread takes half of every buffer.
        let [h0, h1] = &mut ws.actor;
        let t = self.actor_adam.steps + 1;
        let half = al.len / 2;
        let (g0, g1) = (h0.grad.split_at_mut(half), h1.grad.split_at(half));
        let (p, m, v) = (self.actor.split_at_mut(half), self.actor_adam.m.split_at_mut(half), self.actor_adam.v.split_at_mut(half));
        let target = self.target_actor.split_at_mut(half);
        let lr = cfg.actor_lr;
        let step = |g: &mut [f32], g1: &[f32], p: &mut [f32], m: &mut [f32], v: &mut [f32], target: &mut [f32]| {
            add_assign(g, g1);
            adam_step(p, g, m, v, lr, t);
            soft_update(target, p, tau);
        };
        par.join(|| step(g0.0, g1.0, p.0, m.0, v.0, target.0), || step(g0.1, g1.1, p.1, m.1, v.1, target.1));
        self.actor_adam.steps = t;
        self.actor_updates += 1;
        Ok(UpdateStats { critic_loss, actor_loss: Some(actor_loss), q_mean, qf_loss, qf_values, samples: b })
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

    /// The online actor as a burn module (plain device).
    pub fn actor(&self) -> Actor {
        self.actor_layout.write(self.ids.actor.clone(), &self.actor).valid()
    }

    /// The online twin critics as a burn module (plain device).
    pub fn critic(&self) -> TwinCritic {
        self.critic_layout.write_twin(self.ids.critic.clone(), &self.critic).valid()
    }

    /// All four networks as burn modules (autodiff device), under the parameter ids they were
    /// created or loaded with.
    pub fn networks(&self) -> Networks {
        Networks {
            actor: self.actor_layout.write(self.ids.actor.clone(), &self.actor),
            critic: self.critic_layout.write_twin(self.ids.critic.clone(), &self.critic),
            target_actor: self.actor_layout.write(self.ids.target_actor.clone(), &self.target_actor),
            target_critic: self.critic_layout.write_twin(self.ids.target_critic.clone(), &self.target_critic),
        }
    }

    /// Both optimizers as burn's `ModuleOptimizer`s (actor, critic), keyed by the online
    /// networks' parameter ids: what checkpoints store.
    pub fn optimizers(&self) -> (ModuleOptimizer, ModuleOptimizer) {
        let (al, cl) = (&self.actor_layout, &self.critic_layout);
        let a = &self.actor_adam;
        let actor = moments::to_optimizer(&al.write(self.ids.actor.clone(), &a.m), al.write(self.ids.actor.clone(), &a.v), a.steps);
        let c = &self.critic_adam;
        let critic = moments::to_optimizer(&cl.write_twin(self.ids.critic.clone(), &c.m), cl.write_twin(self.ids.critic.clone(), &c.v), c.steps);
        (actor, critic)
    }

    /// A `Td3` holding `nets` (on the autodiff device) and the optimizer records `actor_optim` and `critic_optim`
    /// (`ModuleOptimizer::into_bytes` of optimizers keyed by `nets`' online parameter ids),
    /// with these counters: what a checkpoint restores.
    pub fn from_parts(cfg: Td3Config, seed: u64, (updates, actor_updates): (u64, u64), nets: Networks, actor_optim: &[u8], critic_optim: &[u8]) -> Result<Self, (&'static str, MomentsError)> {
        let net = NetConfig::from(&cfg);
        let (al, cl) = (ActorLayout::new(net), CriticLayout::new(net));
        let (m, v, steps) = moments::from_optimizer_bytes(actor_optim, &nets.actor).map_err(|e| ("actor optimizer", e))?;
        let actor_adam = Moments { m: al.read(&m), v: al.read(&v), steps };
        let (m, v, steps) = moments::from_optimizer_bytes(critic_optim, &nets.critic).map_err(|e| ("critic optimizer", e))?;
        let critic_adam = Moments { m: cl.read_twin(&m), v: cl.read_twin(&v), steps };
        let mut td3 = Self::from_networks(cfg, seed, nets, [actor_adam, critic_adam]);
        (td3.updates, td3.actor_updates) = (updates, actor_updates);
        Ok(td3)
    }

    /// The online actor's weights as burnpack bytes, for broadcasting to actor processes:
    /// `NetConfig::init_actor(&Device::flex()).load_bytes(&bytes)` rebuilds it there.
    pub fn actor_weights_bytes(&self) -> Result<Vec<u8>, burn::store::RecordError> {
        self.actor().to_bytes()
    }

    /// The online actor's weights as flat weights (`yana_shared::flat_weights`), what the
    /// learner broadcasts: an actor copies them straight into its network (well under a
    /// millisecond, where a burnpack record took about 12 ms to deserialise).
    pub fn actor_weights_flat(&self) -> Vec<u8> {
        yana_shared::flat_weights::encode(NetConfig::from(&self.cfg), &self.actor)
    }

    /// Whether every weight of the online actor is finite: checked before each broadcast, so
    /// that no actor ever receives NaN or infinite weights.
    pub fn actor_is_finite(&self) -> bool {
        all_finite(&self.actor)
    }

    /// Whether every weight of all four networks is finite: checked before each checkpoint,
    /// so that a good checkpoint is never replaced by a diverged one.
    pub fn is_finite(&self) -> bool {
        [&self.actor, &self.critic, &self.target_actor, &self.target_critic].iter().all(|w| all_finite(w))
    }

    /// The online actor's actions for a batch.
    pub fn act(&self, obs: &Obs) -> Tensor<2> {
        self.actor().forward(obs)
    }
}

#[cfg(test)]
mod tests;
