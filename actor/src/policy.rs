//! Acting: the actor network's inference on a scene's records, plus the exploration of
//! Section 5.3 (decaying Gaussian noise, and with probability p a uniformly random action).

use burn::tensor::Device;
use yana_shared::config::ExplorationConfig;
use crate::sim::Scene;
use crate::sim::perception::Observation;
use yana_shared::features::{Edge, ego_sample, retarget, view_sample};
use yana_shared::dense::actor::{self as dense_actor, ActorActs};
use yana_shared::dense::layout::ActorLayout;
use yana_shared::dense::ObsView;
use yana_shared::flat_weights;
use yana_shared::model::{Actor, NetConfig, ObsBatch};
use yana_shared::rng::Rng;
use yana_shared::state::{AgentRecord, StrangerRecord};
use yana_shared::ACTION_DIM;

/// Weights could not be adopted.
#[derive(Debug, thiserror::Error)]
#[error("cannot load actor weights version {version}: {message}")]
pub struct LoadError {
    /// The version offered.
    pub version: u64,
    /// Why.
    pub message: String,
}

/// The deterministic policy: an inference copy of the actor network and its version.
///
/// The network runs on the dense pass of `yana_shared::dense` (the learner's own forward, on
/// the weights as one flat buffer), which gives burn's `Actor::forward` values bit for bit
/// (`yana_shared::dense`'s tests) without burn's per-operation overhead, and keeps the actors'
/// inference off burn's backend, which the workspace compiles unoptimised (its `Cargo.toml`,
/// issue #45). Flat weights (the learner's broadcasts) are adopted without burn; a burnpack
/// record (an exported file) loads through the burn module `template` first.
pub struct Policy {
    /// The network's structure, for burnpack records (its own values are not used).
    template: Actor,
    net: NetConfig,
    version: u64,
    edges: Vec<Edge>,
    layout: ActorLayout,
    /// The weights in use, in `layout`.
    flat: Vec<f32>,
    acts: ActorActs,
}

impl Policy {
    /// A policy of the given variant with freshly initialised weights, version 0.
    pub fn new(net: NetConfig) -> Self {
        let template = net.init_actor(&Device::flex());
        let layout = ActorLayout::new(net);
        let flat = layout.read(&template);
        Self { template, net, version: 0, edges: Vec::new(), layout, flat, acts: ActorActs::default() }
    }

    /// The version of the weights in use (0: not yet received from the learner).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Which variant it is.
    pub fn net_config(&self) -> NetConfig {
        self.net
    }

    /// Adopts weights broadcast by the learner: flat weights (`yana_shared::flat_weights`,
    /// what the learner publishes, taken as they are) or a burnpack record (`Actor::to_bytes`,
    /// as exported files hold). On failure the old weights stay in use.
    pub fn load(&mut self, version: u64, bytes: &[u8]) -> Result<(), LoadError> {
        let flat = flat_weights::decode_any(&self.template, bytes).map_err(|e| LoadError { version, message: e.to_string() })?;
        self.flat = flat;
        self.version = version;
        Ok(())
    }

    /// The network's normalised action for every robot of the scene, each in [−1, 1]²; the
    /// non-learning agents are edges of every robot.
    pub fn act(&mut self, records: &[AgentRecord], strangers: &[StrangerRecord]) -> Vec<[f32; ACTION_DIM]> {
        let mut batch = ObsBatch::for_net(records.len(), records.len().saturating_sub(1) + strangers.len(), self.net);
        for ego in 0..records.len() {
            let node = ego_sample(records, strangers, ego, &mut self.edges);
            batch.push(&node, &self.edges);
        }
        self.forward(&batch)
    }

    /// The network's normalised action for one robot from its node features and its edges
    /// (one per other agent, [`yana_shared::features::edge_features`]): a robot that builds its
    /// own input, as the ROS 2 drive node does from its messages.
    pub fn act_one(&mut self, node: &[f32; yana_shared::NODE_DIM], edges: &[Edge]) -> [f32; ACTION_DIM] {
        let mut batch = ObsBatch::for_net(1, edges.len(), self.net);
        batch.push(node, edges);
        self.forward(&batch)[0]
    }

    /// The network's normalised action for every robot from what it observes
    /// ([`Observation`]: its own noisy record, the agents it believes around it).
    pub fn act_observed(&mut self, observations: &[Observation]) -> Vec<[f32; ACTION_DIM]> {
        let batch = self.observed_batch(observations);
        self.forward(&batch)
    }

    /// The network's input for `observations`: each robot's view as the transition carries
    /// it, through the one function the learner builds the actor's input with.
    pub fn observed_batch(&mut self, observations: &[Observation]) -> ObsBatch {
        let k = observations.iter().map(|o| o.others.len()).max().unwrap_or(0);
        let mut batch = ObsBatch::for_net(observations.len(), k, self.net);
        for o in observations {
            let node = view_sample(&o.view(), &mut self.edges);
            batch.push(&node, &self.edges);
        }
        batch
    }

    /// The action for every robot of `scene` from what it observes: its observations under
    /// `[observation]`, else the true records (the paper).
    pub fn act_in(&mut self, scene: &Scene) -> Vec<[f32; ACTION_DIM]> {
        match scene.observations() {
            Some(o) => self.act_observed(o),
            None => self.act(scene.records(), scene.strangers()),
        }
    }

    /// [`Policy::act_in`] with robot i's goal features toward `targets[i]` (a waypoint), from
    /// the pose it acts on (its believed pose under `[observation]`).
    pub fn act_toward(&mut self, scene: &Scene, targets: &[[f32; 2]]) -> Vec<[f32; ACTION_DIM]> {
        match scene.observations() {
            Some(o) => {
                let mut o = o.to_vec();
                for (ob, t) in o.iter_mut().zip(targets) {
                    retarget(&mut ob.me, *t);
                }
                self.act_observed(&o)
            }
            None => {
                let mut records = scene.records().to_vec();
                for (r, t) in records.iter_mut().zip(targets) {
                    retarget(r, *t);
                }
                self.act(&records, scene.strangers())
            }
        }
    }

    fn forward(&mut self, batch: &ObsBatch) -> Vec<[f32; ACTION_DIM]> {
        dense_actor::forward(&self.flat, &self.layout, ObsView::of(batch), &mut self.acts);
        self.acts.pre.chunks_exact(ACTION_DIM).map(|c| [c[0].tanh(), c[1].tanh()]).collect()
    }
}

/// Exploration noise of Section 5.3, with its own seeded generator.
#[derive(Clone, Debug)]
pub struct Exploration {
    cfg: ExplorationConfig,
    variance: f32,
    rng: Rng,
}

impl Exploration {
    /// Starts at the configured initial variance.
    pub fn new(cfg: &ExplorationConfig, rng: Rng) -> Self {
        Self { cfg: cfg.clone(), variance: cfg.noise_start, rng }
    }

    /// Goes on from a noise of standard deviation `std` (where an earlier incarnation of this
    /// actor stood, [`yana_shared::ipc::ActorSchedule`]), kept within the configured start and
    /// end variances.
    pub fn resume_at(&mut self, std: f32) {
        self.variance = (std * std).clamp(self.cfg.noise_end, self.cfg.noise_start);
    }

    /// Current standard deviation of the Gaussian noise.
    pub fn noise_std(&self) -> f32 {
        self.variance.sqrt()
    }

    /// The action to execute for policy action `a`: with probability p (Eq. (7)) a uniformly
    /// random action, otherwise `a` plus zero-mean Gaussian noise of the current variance,
    /// clipped to [−1, 1].
    pub fn perturb(&mut self, a: [f32; ACTION_DIM]) -> [f32; ACTION_DIM] {
        if (self.rng.uniform() as f32) < self.cfg.random_action_prob {
            return [self.rng.range(-1.0, 1.0), self.rng.range(-1.0, 1.0)];
        }
        let std = self.noise_std();
        [(a[0] + std * self.rng.normal()).clamp(-1.0, 1.0), (a[1] + std * self.rng.normal()).clamp(-1.0, 1.0)]
    }

    /// One scene step passed: lower the variance by the decrement, down to the final value.
    pub fn step(&mut self) {
        self.variance = (self.variance - self.cfg.noise_decrement).max(self.cfg.noise_end);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exploration_resumes_where_it_stood_within_its_range() {
        let cfg = ExplorationConfig::default();
        let mut e = Exploration::new(&cfg, Rng::new(1));
        e.resume_at(0.5);
        assert!((e.noise_std() - 0.5).abs() < 1e-6);
        e.step();
        assert!((e.variance - (0.25 - 1e-4)).abs() < 1e-7, "it goes on decaying: {}", e.variance);
        e.resume_at(0.0);
        assert_eq!(e.variance, 0.1, "never below the end");
        e.resume_at(3.0);
        assert_eq!(e.variance, 1.0, "never above the start");
    }

    #[test]
    fn exploration_decays_from_start_to_end_variance() {
        let cfg = ExplorationConfig::default();
        let mut e = Exploration::new(&cfg, Rng::new(1));
        assert_eq!(e.noise_std(), 1.0);
        for _ in 0..4500 {
            e.step();
        }
        assert!((e.variance - 0.55).abs() < 1e-3, "{}", e.variance);
        for _ in 0..10_000 {
            e.step();
        }
        assert_eq!(e.variance, 0.1);
    }

    #[test]
    fn random_actions_come_at_rate_p_and_noise_stays_in_range() {
        let cfg = ExplorationConfig { noise_start: 0.0, noise_end: 0.0, ..ExplorationConfig::default() };
        let mut e = Exploration::new(&cfg, Rng::new(2));
        let n = 20_000;
        let changed = (0..n).filter(|_| e.perturb([0.3, -0.3]) != [0.3, -0.3]).count();
        let rate = changed as f64 / n as f64;
        assert!((rate - 0.1).abs() < 0.01, "{rate}");
        let mut e = Exploration::new(&ExplorationConfig::default(), Rng::new(3));
        for _ in 0..1000 {
            let a = e.perturb([0.9, -0.9]);
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
        }
    }

    #[test]
    fn the_policy_acts_for_every_agent_and_adopts_new_weights() {
        let mut p = Policy::new(NetConfig::new(true));
        let recs = vec![AgentRecord { x: 1.0, ..Default::default() }, AgentRecord::default(), AgentRecord { y: 2.0, ..Default::default() }];
        let a = p.act(&recs, &[]);
        assert_eq!(a.len(), 3);
        assert!(a.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
        // Weights of another network: adopting them changes the actions and the version.
        let other = NetConfig::new(true).init_actor(&Device::flex());
        p.load(7, &other.to_bytes().expect("bytes")).expect("load");
        assert_eq!(p.version(), 7);
        assert_ne!(p.act(&recs, &[]), a);
        // Garbage is refused and the weights in use stay.
        let before = p.act(&recs, &[]);
        assert!(p.load(8, b"not weights").is_err());
        assert_eq!(p.version(), 7);
        assert_eq!(p.act(&recs, &[]), before);
        // The learner's flat weights are adopted too, to the same actions as the same weights'
        // burnpack record; flat weights of the other variant are refused.
        let third = NetConfig::new(true).init_actor(&Device::flex());
        p.load(9, &third.to_bytes().expect("bytes")).expect("burnpack");
        let want = p.act(&recs, &[]);
        p.load(6, &other.to_bytes().expect("bytes")).expect("back");
        p.load(10, &flat_weights::encode_actor(&third)).expect("flat");
        assert_eq!((p.version(), p.act(&recs, &[])), (10, want));
        let ablated = NetConfig::new(false).init_actor(&Device::flex());
        assert!(p.load(11, &flat_weights::encode_actor(&ablated)).is_err());
        assert_eq!(p.version(), 10);
        // A single robot (no edges) works too.
        assert_eq!(p.act(&recs[..1], &[]).len(), 1);
        // A walker next to it is an edge: it changes the action of an edge embedder.
        let walker = StrangerRecord { x: 0.5, v: 1.0, kind: yana_shared::state::StrangerKind::Walker as u32, ..Default::default() };
        assert_eq!(p.act(&recs[..1], &[walker]).len(), 1);
        assert_ne!(p.act(&recs[..1], &[walker]), p.act(&recs[..1], &[]));
    }
}
