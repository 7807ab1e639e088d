//! The replay buffer of Section 4: whole-scene transitions, Eq. (1), in a ring of fixed
//! capacity (the oldest is overwritten), sampled uniformly by scene.

use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;

/// A ring buffer of scene transitions. Memory grows with use up to the capacity, so a large
/// configured capacity (Table 3's runs use 10⁶) costs nothing until it is filled.
#[derive(Clone, Debug)]
pub struct Replay {
    buf: Vec<SceneTransition>,
    capacity: usize,
    /// Slot the next push writes once the ring is full.
    next: usize,
}

impl Replay {
    /// An empty buffer holding at most `capacity` (≥ 1) transitions.
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "replay capacity must be positive");
        Self { buf: Vec::new(), capacity, next: 0 }
    }

    /// Stores a transition, overwriting the oldest when full.
    pub fn push(&mut self, t: SceneTransition) {
        if self.buf.len() < self.capacity {
            self.buf.push(t);
        } else {
            self.buf[self.next] = t;
            self.next = (self.next + 1) % self.capacity;
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// The configured capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The held transitions from oldest to newest.
    pub fn iter(&self) -> impl Iterator<Item = &SceneTransition> {
        let (newer, older) = self.buf.split_at(self.next);
        older.iter().chain(newer)
    }

    /// `scenes` transitions drawn uniformly with replacement (as CleanRL's and the authors'
    /// buffers do), appended to `out` after clearing it. Empty buffer: `out` stays empty.
    pub fn sample<'a>(&'a self, scenes: usize, rng: &mut Rng, out: &mut Vec<&'a SceneTransition>) {
        out.clear();
        if self.buf.is_empty() {
            return;
        }
        out.extend((0..scenes).map(|_| &self.buf[rng.below(self.buf.len())]));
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
