//! The replay buffer of Section 4: whole-scene transitions, Eq. (1), in a ring of fixed
//! capacity (the oldest is overwritten), sampled uniformly by scene.
//!
//! A transition is held as the bytes of its scene (3.7 KB with room for 12 robots and 16
//! strangers); the robots' observed views (only in runs that train on observations) beside it,
//! just the scene's robots' (0.7 KB a robot and a step, where the record has room for 12), so
//! that a run that observes the truth holds only its scenes.

use bytemuck::Zeroable;
use yana_shared::rng::Rng;
use yana_shared::state::{EgoView, SceneTransition};

/// Bytes of a transition before its views: what every slot holds.
const SCENE_BYTES: usize = std::mem::offset_of!(SceneTransition, views);

/// A ring buffer of scene transitions. Memory grows with use up to the capacity, so a large
/// configured capacity (Table 3's runs use 10⁶) costs nothing until it is filled.
#[derive(Clone, Debug)]
pub struct Replay {
    scenes: Vec<[u8; SCENE_BYTES]>,
    /// The views of each slot: its robots' views of s, then of s' (`2 × n_agents`); empty
    /// where the transition had none (a run that observes the truth allocates none).
    views: Vec<Box<[EgoView]>>,
    capacity: usize,
    /// Slot the next push writes once the ring is full.
    next: usize,
}

impl Replay {
    /// An empty buffer holding at most `capacity` (≥ 1) transitions.
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "replay capacity must be positive");
        Self { scenes: Vec::new(), views: Vec::new(), capacity, next: 0 }
    }

    /// Stores a transition, overwriting the oldest when full.
    pub fn push(&mut self, t: SceneTransition) {
        let scene: [u8; SCENE_BYTES] = bytemuck::bytes_of(&t)[..SCENE_BYTES].try_into().expect("the scene's bytes");
        let n = t.n_agents().min(t.views.views.len());
        let views: Box<[EgoView]> = if t.views.is_set() { t.views.views[..n].iter().chain(&t.views.next_views[..n]).copied().collect() } else { Box::default() };
        if self.scenes.len() < self.capacity {
            self.scenes.push(scene);
            self.views.push(views);
        } else {
            let slot = self.next;
            (self.scenes[slot], self.views[slot]) = (scene, views);
            self.next = (self.next + 1) % self.capacity;
        }
    }

    /// The transition in `slot`.
    fn get(&self, slot: usize) -> SceneTransition {
        let mut t = SceneTransition::zeroed();
        bytemuck::bytes_of_mut(&mut t)[..SCENE_BYTES].copy_from_slice(&self.scenes[slot]);
        let views = &self.views[slot];
        if !views.is_empty() {
            let (before, after) = views.split_at(views.len() / 2);
            t.views.observed = 1;
            t.views.views[..before.len()].copy_from_slice(before);
            t.views.next_views[..after.len()].copy_from_slice(after);
        }
        t
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.scenes.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.scenes.is_empty()
    }

    /// The configured capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Bytes the held transitions take.
    pub fn bytes(&self) -> usize {
        self.scenes.len() * SCENE_BYTES + self.views.iter().map(|v| v.len() * std::mem::size_of::<EgoView>()).sum::<usize>()
    }

    /// The held transitions from oldest to newest (copies).
    pub fn iter(&self) -> impl Iterator<Item = SceneTransition> + '_ {
        let n = self.scenes.len();
        let start = if n < self.capacity { 0 } else { self.next };
        (0..n).map(move |k| self.get((start + k) % n))
    }

    /// `scenes` transitions drawn uniformly with replacement (as CleanRL's and the authors'
    /// buffers do), copied into `out` after clearing it. Empty buffer: `out` stays empty.
    pub fn sample(&self, scenes: usize, rng: &mut Rng, out: &mut Vec<SceneTransition>) {
        out.clear();
        if self.scenes.is_empty() {
            return;
        }
        out.extend((0..scenes).map(|_| self.get(rng.below(self.scenes.len()))));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tagged(seq: u64) -> SceneTransition {
        let mut t = SceneTransition::default();
        t.meta.seq = seq;
        t.meta.n_agents = 1;
        t
    }

    #[test]
    fn wraps_around_overwriting_the_oldest() {
        let mut r = Replay::new(3);
        for s in 0..5 {
            r.push(tagged(s));
        }
        assert_eq!((r.len(), r.capacity()), (3, 3));
        let held: Vec<u64> = r.iter().map(|t| t.meta.seq).collect();
        assert_eq!(held, vec![2, 3, 4]);
        r.push(tagged(5));
        assert_eq!(r.iter().map(|t| t.meta.seq).collect::<Vec<_>>(), vec![3, 4, 5]);
    }

    #[test]
    fn views_are_held_only_once_a_transition_has_them_and_come_back_as_they_went_in() {
        let mut t = tagged(1);
        t.views.observed = 1;
        t.views.views[0].me.x = 1.5;
        t.views.next_views[0].n_others = 1;
        let mut first = Replay::new(2);
        first.push(t);
        assert_eq!(first.iter().collect::<Vec<_>>(), vec![t], "views of the very first transition");
        let mut r = Replay::new(3);
        r.push(tagged(0));
        assert_eq!(r.bytes(), SCENE_BYTES, "no views held for a run that observes the truth");
        r.push(t);
        r.push(tagged(2));
        r.push(t);
        let held: Vec<SceneTransition> = r.iter().collect();
        assert_eq!(held, vec![t, tagged(2), t]);
        assert_eq!(r.bytes(), 3 * SCENE_BYTES + 2 * 2 * std::mem::size_of::<EgoView>(), "only the scene's robot's views");
    }

    #[test]
    fn samples_scenes_uniformly_and_reproducibly() {
        let mut r = Replay::new(10);
        let mut none = Vec::new();
        r.sample(4, &mut Rng::new(0), &mut none);
        assert!(none.is_empty());
        for s in 0..10 {
            r.push(tagged(s));
        }
        let mut out = Vec::new();
        let mut counts = [0u32; 10];
        let mut rng = Rng::new(1);
        for _ in 0..2000 {
            r.sample(60, &mut rng, &mut out);
            assert_eq!(out.len(), 60);
            out.iter().for_each(|t| counts[t.meta.seq as usize] += 1);
        }
        // 12,000 draws per scene expected; 5 sigma is about 520.
        assert!(counts.iter().all(|&c| (11_400..=12_600).contains(&c)), "{counts:?}");
        let draw = |seed| {
            let mut o = Vec::new();
            r.sample(8, &mut Rng::new(seed), &mut o);
            o.iter().map(|t| t.meta.seq).collect::<Vec<_>>()
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
    }
}
