//! The records the paper stores: one per agent (Eq. (2)) and one per scene step (Eq. (1)).
//!
//! Both are plain `#[repr(C)]` values of fixed size, so that the same bytes serve the
//! simulator, the shared-memory transport and the replay buffer without conversion. Every
//! bit pattern is a value of them (they are [`Pod`]): what arrives from another process is
//! never undefined, only possibly invalid, which [`SceneTransition::validate`] checks.

use crate::{ACTION_DIM, LIDAR_SECTORS, MAX_AGENTS, MAX_STRANGERS};

/// The most other agents one robot's observation holds: every other robot and every
/// non-learning agent of a scene.
pub const MAX_OTHERS: usize = MAX_AGENTS - 1 + MAX_STRANGERS;
use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// One agent's observation at time t, Eq. (2):
/// `(l_t, d_t, cos θ_t, sin θ_t, v_{t−1}, ω_{t−1}, x_t, y_t, α_t)`.
///
/// Everything is in SI units and unscaled: lidar and distances in metres, velocities in m/s
/// and rad/s (the physical command last executed, not the normalised action), pose in the
/// world frame. The first 25 values are the node features of Eq. (5) in order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::AgentRecord.v1")]
pub struct AgentRecord {
    /// Lidar: the minimum range over each 9° sector, index 0 the rightmost sector
    /// (−90°..−81° from the heading), index 19 the leftmost (81°..90°); capped at the range.
    pub lidar: [f32; LIDAR_SECTORS],
    /// Distance to the goal d_t in metres.
    pub goal_dist: f32,
    /// cos θ, Eq. (3): θ is the angle from the heading to the direction of the goal.
    pub cos_theta: f32,
    /// sin θ, Eq. (4): positive when the goal is to the left.
    pub sin_theta: f32,
    /// Linear velocity executed in the previous step, m/s.
    pub v_prev: f32,
    /// Angular velocity executed in the previous step, rad/s (positive turns left).
    pub omega_prev: f32,
    /// World x in metres.
    pub x: f32,
    /// World y in metres.
    pub y: f32,
    /// World heading α in radians, counter-clockwise from +x.
    pub heading: f32,
}

impl AgentRecord {
    /// The smallest lidar value: the l_min of Eqs. (8) and (10).
    pub fn lidar_min(&self) -> f32 {
        self.lidar.iter().copied().fold(f32::INFINITY, f32::min)
    }

    /// Whether every value is finite (a record from outside the process must be checked).
    pub fn is_finite(&self) -> bool {
        self.lidar.iter().all(|v| v.is_finite())
            && [
                self.goal_dist,
                self.cos_theta,
                self.sin_theta,
                self.v_prev,
                self.omega_prev,
                self.x,
                self.y,
                self.heading,
            ]
            .iter()
            .all(|v| v.is_finite())
    }
}

/// What kind of agent a [`StrangerRecord`] is.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrangerKind {
    /// A machine on its route (never yields).
    Machinery = 1,
    /// A pedestrian.
    Walker = 2,
}

/// What another agent in a robot's edges is: the one-hot after the paper's 7 edge values
/// (`td3.edge_types`), and its number in a view ([`EgoView::others`]).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EdgeKind {
    /// Another robot (of the same team: it runs the same policy).
    #[default]
    Robot = 0,
    /// A machine ([`StrangerKind::Machinery`]).
    Machinery = 1,
    /// A walker ([`StrangerKind::Walker`]).
    Walker = 2,
}

impl EdgeKind {
    /// The kind numbered `k` (0, 1, 2), robot for any other number.
    pub fn from_number(k: u32) -> Self {
        match k {
            1 => Self::Machinery,
            2 => Self::Walker,
            _ => Self::Robot,
        }
    }
}

/// A non-learning agent (machinery or walker) as the robots observe it: what a robot could
/// measure with its sensors, its pose and its velocity.
///
/// It has no goal, no lidar and no last action, so it has no node features and is never an
/// ego sample; it appears only as an edge of the robots' observations (Eq. 6), where
/// `(v, ω)` take the place of a robot's last command: a machine's own drive command; a
/// walker's speed and the turn rate of its walking direction (it moves holonomically, so its
/// heading is the direction it walks). The edge's other five values come from the pose, as
/// for a robot. Its footprint is not in the edge (the paper's 7 values stay): robots see it
/// through their lidars.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::StrangerRecord.v1")]
pub struct StrangerRecord {
    /// World x in metres.
    pub x: f32,
    /// World y in metres.
    pub y: f32,
    /// World heading in radians, counter-clockwise from +x.
    pub heading: f32,
    /// Speed along the heading, m/s.
    pub v: f32,
    /// Turn rate, rad/s.
    pub omega: f32,
    /// A [`StrangerKind`] as its number.
    pub kind: u32,
}

impl StrangerRecord {
    /// The record's pose and velocity in the place of a robot's, for the edge features: the
    /// lidar, goal and bearing are zero (an edge does not use them).
    pub fn as_agent(&self) -> AgentRecord {
        AgentRecord { v_prev: self.v, omega_prev: self.omega, x: self.x, y: self.y, heading: self.heading, ..AgentRecord::default() }
    }

    /// What it is as an edge.
    pub fn edge_kind(&self) -> EdgeKind {
        EdgeKind::from_number(self.kind)
    }

    /// Whether every value is finite and the kind known.
    pub fn is_valid(&self) -> bool {
        [self.x, self.y, self.heading, self.v, self.omega].iter().all(|v| v.is_finite()) && matches!(self.kind, 1 | 2)
    }
}

/// One robot's observation under `[observation]`, as its policy saw it: its own record as its
/// sensors gave it (noisy lidar, pose and last command) and the agents it believed around it,
/// each as the pose and velocities of Eq. (6) and what it is. The learner rebuilds the actor's
/// input from this, bit for bit.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::EgoView.v3")]
pub struct EgoView {
    /// The robot's own record as observed; `x`, `y`, `heading` its believed pose.
    pub me: AgentRecord,
    /// The agents it believed in, `others[..n_others]`: `(x, y, heading, v, ω, kind)` each,
    /// the kind an [`EdgeKind`]'s number.
    pub others: [[f32; 6]; MAX_OTHERS],
    /// How many of `others` are set, 0..=[`MAX_OTHERS`].
    pub n_others: u32,
}

impl Default for EgoView {
    fn default() -> Self {
        Zeroable::zeroed()
    }
}

impl EgoView {
    /// The believed agents as records (pose and velocities set, the rest zero) with what
    /// each is: what `features::edge_features` takes.
    pub fn others(&self) -> impl Iterator<Item = (AgentRecord, EdgeKind)> + '_ {
        self.others[..(self.n_others as usize).min(MAX_OTHERS)].iter().map(|o| {
            (AgentRecord { x: o[0], y: o[1], heading: o[2], v_prev: o[3], omega_prev: o[4], ..AgentRecord::default() }, EdgeKind::from_number(o[5] as u32))
        })
    }

    /// Sets the believed agents from records (their pose and velocities) and kinds; at most
    /// [`MAX_OTHERS`] are kept.
    pub fn set_others<'a>(&mut self, others: impl IntoIterator<Item = (&'a AgentRecord, EdgeKind)>) {
        let mut n = 0;
        for (slot, (r, kind)) in self.others.iter_mut().zip(others) {
            *slot = [r.x, r.y, r.heading, r.v_prev, r.omega_prev, kind as u32 as f32];
            n += 1;
        }
        self.others[n..].fill([0.0; 6]);
        self.n_others = n as u32;
    }

    fn is_valid(&self) -> bool {
        self.me.is_finite() && (self.n_others as usize) <= MAX_OTHERS && self.others[..self.n_others as usize].iter().all(|o| o.iter().all(|v| v.is_finite()) && matches!(o[5], 0.0 | 1.0 | 2.0))
    }
}

/// Every robot's observation before and after a step, for runs that train on what the robots
/// observe (`[observation]` not exact): the actor network learns on these, the critics on the
/// true states (an asymmetric actor–critic). All zero, with `observed == 0`, in the paper's
/// runs, where the observation is the true state.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::SceneViews.v3")]
pub struct SceneViews {
    /// 1: the views are set; 0: the robots observed the true states.
    pub observed: u32,
    /// Unused (keeps the records aligned).
    pub reserved: u32,
    /// Each robot's observation of s.
    pub views: [EgoView; MAX_AGENTS],
    /// Each robot's observation of s'.
    pub next_views: [EgoView; MAX_AGENTS],
}

impl Default for SceneViews {
    fn default() -> Self {
        Zeroable::zeroed()
    }
}

impl SceneViews {
    /// Whether the views are set.
    pub fn is_set(&self) -> bool {
        self.observed == 1
    }
}

/// Where a transition came from: which actor, which of its steps, which policy chose the
/// actions. Sample Factory's "every transition knows the policy version that made it".
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::TransitionMeta.v3")]
pub struct TransitionMeta {
    /// Index of the actor process that simulated the scene.
    pub actor_id: u32,
    /// Number of agents in the scene, 1..=MAX_AGENTS; slots beyond it are unused.
    pub n_agents: u32,
    /// Which start of that actor index simulated it: `seq` counts within an incarnation, so
    /// the two together name a transition within a run (a late one from a dead incarnation
    /// is never taken for the new incarnation's).
    pub incarnation: u32,
    /// Number of non-learning agents in the scene, 0..=MAX_STRANGERS (it fills what was
    /// padding before, so the record keeps its size).
    pub n_strangers: u32,
    /// Version of the actor weights that chose the actions (0: the initial weights).
    pub policy_version: u64,
    /// Sequence number of this transition within its actor incarnation, from 0, without gaps.
    pub seq: u64,
}

/// One whole-scene transition, Eq. (1): `(s, a, r, τ, c, s')`, each element holding every
/// agent of the scene.
///
/// Agent `i` is an ego sample for learning only when `completed[i] == 0`: it was still
/// driving, so it acted, got `reward[i]`, and `terminal[i]` says whether `next_state[i]`
/// ended its episode (goal or collision). Agents with `completed[i] == 1` finished earlier;
/// they stay in the scene, their records still feed the others' edge features, and their
/// action, reward and terminal flag are zero.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ZeroCopySend, Zeroable, Pod)]
#[type_name("yana::SceneTransition.v6")]
pub struct SceneTransition {
    /// Origin and size of the scene.
    pub meta: TransitionMeta,
    /// s: every agent's record before the step.
    pub state: [AgentRecord; MAX_AGENTS],
    /// a: every agent's normalised action in [−1, 1]², as the actor network outputs it.
    pub action: [[f32; ACTION_DIM]; MAX_AGENTS],
    /// r: every agent's reward, Eqs. (8)–(10).
    pub reward: [f32; MAX_AGENTS],
    /// τ: 1 where this step ended the agent's episode (goal reached or collision).
    pub terminal: [u8; MAX_AGENTS],
    /// c: 1 where the agent had already finished before this step.
    pub completed: [u8; MAX_AGENTS],
    /// s': every agent's record after the step.
    pub next_state: [AgentRecord; MAX_AGENTS],
    /// The non-learning agents before the step, as the robots observe them.
    pub strangers: [StrangerRecord; MAX_STRANGERS],
    /// The non-learning agents after the step.
    pub next_strangers: [StrangerRecord; MAX_STRANGERS],
    /// What each robot observed before and after the step, when that was not the truth.
    pub views: SceneViews,
}

impl Default for SceneTransition {
    fn default() -> Self {
        Self {
            meta: TransitionMeta::default(),
            state: [AgentRecord::default(); MAX_AGENTS],
            action: [[0.0; ACTION_DIM]; MAX_AGENTS],
            reward: [0.0; MAX_AGENTS],
            terminal: [0; MAX_AGENTS],
            completed: [0; MAX_AGENTS],
            next_state: [AgentRecord::default(); MAX_AGENTS],
            strangers: [StrangerRecord::default(); MAX_STRANGERS],
            next_strangers: [StrangerRecord::default(); MAX_STRANGERS],
            views: SceneViews::default(),
        }
    }
}

/// Why a transition from outside the process cannot be trained on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransitionError {
    /// The agent count is 0 or above [`MAX_AGENTS`].
    #[error("transition from actor {actor_id} has {n_agents} agents; expected 1..={MAX_AGENTS}")]
    AgentCount {
        /// Sending actor.
        actor_id: u32,
        /// The count it claimed.
        n_agents: u32,
    },
    /// A state, action or reward value is NaN or infinite.
    #[error("transition {seq} from actor {actor_id} holds a non-finite value in {field}")]
    NonFinite {
        /// Sending actor.
        actor_id: u32,
        /// Its sequence number.
        seq: u64,
        /// Which element of the tuple.
        field: &'static str,
    },
    /// The count of non-learning agents is above [`MAX_STRANGERS`], or one of them is not
    /// finite or of no known kind.
    #[error("transition {seq} from actor {actor_id} has a bad non-learning agent ({n_strangers} of them; at most {MAX_STRANGERS}, finite, of a known kind)")]
    Stranger {
        /// Sending actor.
        actor_id: u32,
        /// Its sequence number.
        seq: u64,
        /// The count it claimed.
        n_strangers: u32,
    },
    /// The observed views are flagged neither set nor unset, or one is not finite or holds
    /// more agents than there can be.
    #[error("transition {seq} from actor {actor_id} has bad observed views")]
    Views {
        /// Sending actor.
        actor_id: u32,
        /// Its sequence number.
        seq: u64,
    },
    /// A flag is neither 0 nor 1.
    #[error("transition {seq} from actor {actor_id} has a {field} flag that is not 0 or 1")]
    BadFlag {
        /// Sending actor.
        actor_id: u32,
        /// Its sequence number.
        seq: u64,
        /// `terminal` or `completed`.
        field: &'static str,
    },
}

impl SceneTransition {
    /// Number of agents in the scene.
    pub fn n_agents(&self) -> usize {
        self.meta.n_agents as usize
    }

    /// Number of non-learning agents in the scene.
    pub fn n_strangers(&self) -> usize {
        self.meta.n_strangers as usize
    }

    /// Indices of the agents that are ego samples (completion flag c unset).
    pub fn active_agents(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.n_agents()).filter(|&i| self.completed[i] == 0)
    }

    /// Checks what a receiver must check before training on a transition.
    pub fn validate(&self) -> Result<(), TransitionError> {
        let (actor_id, seq) = (self.meta.actor_id, self.meta.seq);
        let n = self.meta.n_agents as usize;
        if n == 0 || n > MAX_AGENTS {
            return Err(TransitionError::AgentCount { actor_id, n_agents: self.meta.n_agents });
        }
        let bad = |field| TransitionError::NonFinite { actor_id, seq, field };
        if !self.state[..n].iter().all(AgentRecord::is_finite) {
            return Err(bad("state"));
        }
        if !self.next_state[..n].iter().all(AgentRecord::is_finite) {
            return Err(bad("next_state"));
        }
        if !self.action[..n].iter().flatten().all(|v| v.is_finite()) {
            return Err(bad("action"));
        }
        if !self.reward[..n].iter().all(|v| v.is_finite()) {
            return Err(bad("reward"));
        }
        let m = self.meta.n_strangers as usize;
        if m > MAX_STRANGERS || !self.strangers[..m].iter().chain(&self.next_strangers[..m]).all(StrangerRecord::is_valid) {
            return Err(TransitionError::Stranger { actor_id, seq, n_strangers: self.meta.n_strangers });
        }
        for (field, flags) in [("terminal", &self.terminal), ("completed", &self.completed)] {
            if flags[..n].iter().any(|&f| f > 1) {
                return Err(TransitionError::BadFlag { actor_id, seq, field });
            }
        }
        let v = &self.views;
        if v.observed > 1 || (v.is_set() && !v.views[..n].iter().chain(&v.next_views[..n]).all(EgoView::is_valid)) {
            return Err(TransitionError::Views { actor_id, seq });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn valid() -> SceneTransition {
        let mut t = SceneTransition::default();
        t.meta.n_agents = 3;
        t.completed[1] = 1;
        t
    }

    #[test]
    fn active_agents_are_those_with_c_unset() {
        assert_eq!(valid().active_agents().collect::<Vec<_>>(), vec![0, 2]);
    }

    #[test]
    fn validation_rejects_bad_counts_non_finite_values_and_flags() {
        assert_eq!(valid().validate(), Ok(()));
        let mut t = valid();
        t.meta.n_agents = MAX_AGENTS as u32 + 1;
        assert!(matches!(t.validate(), Err(TransitionError::AgentCount { .. })));
        let mut t = valid();
        t.next_state[2].lidar[4] = f32::NAN;
        assert!(matches!(t.validate(), Err(TransitionError::NonFinite { field: "next_state", .. })));
        let mut t = valid();
        t.reward[0] = f32::INFINITY;
        assert!(matches!(t.validate(), Err(TransitionError::NonFinite { field: "reward", .. })));
        let mut t = valid();
        t.terminal[0] = 7;
        assert!(matches!(t.validate(), Err(TransitionError::BadFlag { field: "terminal", .. })));
        let mut t = valid();
        t.meta.n_strangers = 1;
        assert!(matches!(t.validate(), Err(TransitionError::Stranger { .. })), "a stranger of no known kind");
        (t.strangers[0].kind, t.next_strangers[0].kind) = (StrangerKind::Walker as u32, StrangerKind::Walker as u32);
        assert_eq!(t.validate(), Ok(()));
        t.next_strangers[0].v = f32::NAN;
        assert!(matches!(t.validate(), Err(TransitionError::Stranger { .. })));
        t.meta.n_strangers = MAX_STRANGERS as u32 + 1;
        assert!(matches!(t.validate(), Err(TransitionError::Stranger { .. })));
        // Views: checked only when flagged set, and only the scene's robots.
        let mut t = valid();
        t.views.views[0].me.x = f32::NAN;
        assert_eq!(t.validate(), Ok(()), "unset views are not looked at");
        t.views.observed = 1;
        assert!(matches!(t.validate(), Err(TransitionError::Views { .. })));
        t.views.views[0].me.x = 0.0;
        t.views.next_views[2].n_others = MAX_OTHERS as u32 + 1;
        assert!(matches!(t.validate(), Err(TransitionError::Views { .. })));
        t.views.next_views[2].n_others = 1;
        assert_eq!(t.validate(), Ok(()));
        t.views.observed = 2;
        assert!(matches!(t.validate(), Err(TransitionError::Views { .. })));
        // Slots beyond n_agents are not looked at.
        let mut t = valid();
        t.reward[5] = f32::NAN;
        assert_eq!(t.validate(), Ok(()));
    }
}
