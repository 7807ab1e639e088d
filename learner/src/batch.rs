//! Sampled scenes into ego samples (Section 5.2, Figure 2): every agent of a scene whose
//! completion flag c is unset becomes one ego sample, with its node features and the edges of
//! all the other agents of the scene (completed agents still broadcast, so they stay edges).

use std::borrow::Borrow;
use yana_shared::features::{Edge, edges_of, node_features, view_sample};
use yana_shared::model::{NetConfig, ObsBatch};
use yana_shared::state::SceneTransition;
use yana_shared::{ACTION_DIM, MAX_AGENTS, MAX_STRANGERS};

/// A training batch of ego samples as flat buffers, ready for [`crate::td3::Td3::update`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EgoBatch {
    /// Scenes the samples came from (the batch size of Table 3 counts these).
    pub scenes: usize,
    /// Observations s: node and padded edge features.
    pub obs: ObsBatch,
    /// Normalised actions a, `[B, 2]`.
    pub action: Vec<f32>,
    /// Rewards r, `[B]`.
    pub reward: Vec<f32>,
    /// Terminal flags τ as 0.0/1.0, `[B]`: 1 stops the bootstrap.
    pub terminal: Vec<f32>,
    /// Next observations s'.
    pub next_obs: ObsBatch,
    /// What the robots observed of s and s', where that was not the truth (runs under
    /// `[observation]`): the actor's input, while the critics take `obs` and `next_obs` (an
    /// asymmetric actor–critic). `None`: the actor takes the true states too.
    pub observed: Option<(ObsBatch, ObsBatch)>,
}

impl EgoBatch {
    /// Number of ego samples B.
    pub fn len(&self) -> usize {
        self.obs.n
    }

    /// Whether there are no ego samples (every sampled agent had completed).
    pub fn is_empty(&self) -> bool {
        self.obs.n == 0
    }
}

/// The ego samples of `scenes`, edges padded to the largest scene's `n − 1` other robots plus
/// its non-learning agents (at least 1).
/// Where any scene carries the robots' observed views, the actor's input is built from them
/// (and from the true states for a scene without views).
/// Each edge is the values `net` reads (`NetConfig::edge_columns`: the paper's 7, with the
/// kinds one-hot and the predicted positions where the variant has them).
/// Transitions must have passed [`SceneTransition::validate`].
pub fn build<T: Borrow<SceneTransition>>(scenes: &[T], net: NetConfig) -> EgoBatch {
    let scenes: Vec<&SceneTransition> = scenes.iter().map(Borrow::borrow).collect();
    let egos: usize = scenes.iter().map(|t| t.active_agents().count()).sum();
    let k = scenes.iter().map(|t| t.n_agents().saturating_sub(1) + t.n_strangers()).max().unwrap_or(0).max(1);
    let mut b = EgoBatch {
        scenes: scenes.len(),
        obs: ObsBatch::for_net(egos, k, net),
        action: Vec::with_capacity(egos * ACTION_DIM),
        reward: Vec::with_capacity(egos),
        terminal: Vec::with_capacity(egos),
        next_obs: ObsBatch::for_net(egos, k, net),
        observed: None,
    };
    let mut edges = Vec::with_capacity(MAX_AGENTS + MAX_STRANGERS);
    for t in &scenes {
        for i in t.active_agents() {
            push_truth(t, i, &mut edges, &mut b.obs, &mut b.next_obs);
            b.action.extend_from_slice(&t.action[i]);
            b.reward.push(t.reward[i]);
            b.terminal.push(f32::from(t.terminal[i]));
        }
    }
    if scenes.iter().any(|t| t.views.is_set()) {
        b.observed = Some(observed(&scenes, egos, net));
    }
    b
}

/// Agent `i`'s true samples of s and s' in `t` (its node features and edges), onto `obs` and
/// `next`.
fn push_truth(t: &SceneTransition, i: usize, edges: &mut Vec<Edge>, obs: &mut ObsBatch, next: &mut ObsBatch) {
    let (n, m) = (t.n_agents(), t.n_strangers());
    edges_of(&t.state[..n], &t.strangers[..m], i, edges);
    obs.push(&node_features(&t.state[i]), edges);
    edges_of(&t.next_state[..n], &t.next_strangers[..m], i, edges);
    next.push(&node_features(&t.next_state[i]), edges);
}

/// The actor's input of each ego sample of `scenes`, of s and of s': the robot's view where the
/// scene has views, else its true sample.
fn observed(scenes: &[&SceneTransition], egos: usize, net: NetConfig) -> (ObsBatch, ObsBatch) {
    let k = scenes
        .iter()
        .flat_map(|t| {
            let truth = t.n_agents().saturating_sub(1) + t.n_strangers();
            t.active_agents().map(move |i| if t.views.is_set() { t.views.views[i].n_others.max(t.views.next_views[i].n_others) as usize } else { truth })
        })
        .max()
        .unwrap_or(0)
        .max(1);
    let (mut obs, mut next) = (ObsBatch::for_net(egos, k, net), ObsBatch::for_net(egos, k, net));
    let mut edges = Vec::with_capacity(k);
    for t in scenes {
        for i in t.active_agents() {
            if t.views.is_set() {
                let node = view_sample(&t.views.views[i], &mut edges);
                obs.push(&node, &edges);
                let node = view_sample(&t.views.next_views[i], &mut edges);
                next.push(&node, &edges);
            } else {
                push_truth(t, i, &mut edges, &mut obs, &mut next);
            }
        }
    }
    (obs, next)
}

#[cfg(test)]
mod tests {
    use super::*;
    use yana_shared::features::edge_features;
    use yana_shared::rng::Rng;
    use yana_shared::state::{EdgeKind, StrangerKind, StrangerRecord};
    use yana_shared::{EDGE_DIM, EDGE_KINDS, EDGE_PREDICTION, EDGE_WIDTH, NODE_DIM};
    const ROBOT: EdgeKind = EdgeKind::Robot;

    fn scene(rng: &mut Rng, n: usize) -> SceneTransition {
        let mut t = SceneTransition::default();
        t.meta.n_agents = n as u32;
        for i in 0..n {
            for rec in [&mut t.state[i], &mut t.next_state[i]] {
                rec.lidar.iter_mut().for_each(|l| *l = rng.range(0.0, 10.0));
                rec.goal_dist = rng.range(0.0, 5.0);
                rec.x = rng.range(-5.0, 5.0);
                rec.y = rng.range(-5.0, 5.0);
                rec.heading = rng.range(-3.0, 3.0);
                rec.v_prev = rng.range(0.0, 0.5);
            }
            t.action[i] = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            t.reward[i] = 10.0 * i as f32 + rng.range(0.0, 1.0);
        }
        t
    }

    #[test]
    fn only_agents_with_c_unset_become_ego_samples() {
        let mut rng = Rng::new(1);
        let mut a = scene(&mut rng, 3);
        a.completed[1] = 1;
        a.terminal[2] = 1;
        let mut b = scene(&mut rng, 2);
        b.completed = [1; MAX_AGENTS];
        let c = scene(&mut rng, 1);
        let batch = build(&[&a, &b, &c], NetConfig::new(true));
        assert_eq!(batch.scenes, 3);
        // Scene a gives agents 0 and 2, scene b none, scene c its lone agent.
        assert_eq!(batch.len(), 3);
        assert_eq!(batch.reward, vec![a.reward[0], a.reward[2], c.reward[0]]);
        assert_eq!(batch.terminal, vec![0.0, 1.0, 0.0]);
        assert_eq!(batch.action, [a.action[0], a.action[2], c.action[0]].concat());
        assert_eq!(&batch.obs.node[NODE_DIM..2 * NODE_DIM], &node_features(&a.state[2])[..]);
        assert_eq!(&batch.next_obs.node[..NODE_DIM], &node_features(&a.next_state[0])[..]);
        // Edges padded to 2 slots; the completed agent 1 is still an edge of agent 2.
        assert_eq!(batch.obs.k, 2);
        let e = &batch.obs.edges[2 * EDGE_DIM..];
        assert_eq!(&e[..EDGE_DIM], &edge_features(&a.state[2], &a.state[0], ROBOT)[..EDGE_DIM]);
        assert_eq!(&e[EDGE_DIM..2 * EDGE_DIM], &edge_features(&a.state[2], &a.state[1], ROBOT)[..EDGE_DIM]);
        // The lone agent has no edges: its row is masked out.
        assert_eq!(batch.obs.mask.as_deref(), Some(&[1.0, 1.0, 1.0, 1.0, 0.0, 0.0][..]));
    }

    #[test]
    fn machinery_and_walkers_are_edges_after_the_other_robots() {
        let mut rng = Rng::new(3);
        let mut a = scene(&mut rng, 2);
        a.meta.n_strangers = 2;
        let walker = |x: f32, v: f32| StrangerRecord { x, y: 1.0, heading: 0.5, v, omega: 0.1, kind: StrangerKind::Walker as u32 };
        (a.strangers[0], a.strangers[1]) = (walker(1.0, 1.2), walker(-2.0, 0.7));
        (a.next_strangers[0], a.next_strangers[1]) = (walker(1.1, 1.2), walker(-2.1, 0.7));
        a.validate().expect("valid");
        let b = build(&[&a], NetConfig::new(true));
        assert_eq!((b.len(), b.obs.k), (2, 3), "each ego: one robot and two strangers");
        let e = &b.next_obs.edges[3 * EDGE_DIM..];
        let walker = EdgeKind::Walker;
        assert_eq!(&e[..EDGE_DIM], &edge_features(&a.next_state[1], &a.next_state[0], ROBOT)[..EDGE_DIM]);
        assert_eq!(&e[EDGE_DIM..2 * EDGE_DIM], &edge_features(&a.next_state[1], &a.next_strangers[0].as_agent(), walker)[..EDGE_DIM]);
        assert_eq!(e[EDGE_DIM], 1.2, "the walker's speed in the place of v");
        assert_eq!(&e[2 * EDGE_DIM..], &edge_features(&a.next_state[1], &a.next_strangers[1].as_agent(), walker)[..EDGE_DIM]);
        // With edge types each edge is 10 values: the same 7, then what it is; with the
        // prediction too, 14: then where it will be.
        const TYPED: usize = EDGE_DIM + EDGE_KINDS;
        let typed = build(&[&a], NetConfig::ALL[2]);
        assert_eq!(typed.obs.d, TYPED);
        let e = &typed.next_obs.edges[3 * TYPED..];
        assert_eq!(&e[..TYPED], &edge_features(&a.next_state[1], &a.next_state[0], ROBOT)[..TYPED]);
        assert_eq!(&e[TYPED + EDGE_DIM..2 * TYPED], &[0.0, 0.0, 1.0], "a walker");
        let all = build(&[&a], NetConfig::ALL[4]);
        assert_eq!(all.obs.d, EDGE_WIDTH);
        assert_eq!(&all.next_obs.edges[4 * EDGE_WIDTH..5 * EDGE_WIDTH], &edge_features(&a.next_state[1], &a.next_strangers[0].as_agent(), walker)[..]);
        // The prediction without the kinds: the paper's 7 then the 4 predicted values.
        let predicted = build(&[&a], NetConfig::ALL[3]);
        let w = EDGE_DIM + EDGE_PREDICTION;
        let full = edge_features(&a.next_state[1], &a.next_strangers[0].as_agent(), walker);
        assert_eq!(predicted.next_obs.d, w);
        assert_eq!(&predicted.next_obs.edges[4 * w..5 * w], &[&full[..EDGE_DIM], &full[TYPED..]].concat()[..]);
    }

    #[test]
    fn sixty_scenes_of_three_robots_give_180_samples() {
        let mut rng = Rng::new(2);
        let scenes: Vec<_> = (0..60).map(|_| scene(&mut rng, 3)).collect();
        let refs: Vec<_> = scenes.iter().collect();
        let b = build(&refs, NetConfig::new(true));
        assert_eq!((b.len(), b.obs.k, b.obs.mask.is_none()), (180, 2, true));
        assert_eq!(b.obs.edges.len(), 180 * 2 * EDGE_DIM);
        assert_eq!(b.next_obs.edges.len(), 180 * 2 * EDGE_DIM);
    }
}
