//! A small, portable, seedable random number generator.
//!
//! yana promises bit-identical episodes for a seed, so the generator is ours: xoshiro256**
//! seeded through SplitMix64, with no dependence on a crate's version or on the platform.
//! Independent streams (one per actor, one per episode, ...) come from [`Rng::of`], and every
//! purpose that draws from a run's seed is a [`Stream`], named here and only here, so that no
//! two purposes can draw the same sequence.

/// Every stream a run draws from its seed (or from an actor incarnation's seed), each in a
/// domain of its own: the id's top byte is the domain, the rest the index within it, so the
/// ids of two purposes never meet.
///
/// The two evaluation domains keep the ids they had before the streams were named here
/// (domain 0, told apart by the robot count, which is at least 1 in a trial and absent in an
/// evaluation episode), so that the committed evaluation tables reproduce draw for draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// The scenes (layouts, obstacles) of one actor incarnation, under the run seed; its
    /// first draw seeds that incarnation ([`Stream::Exploration`] is under that seed).
    Actor {
        /// The actor's index (below 2^24).
        actor_id: u32,
        /// Its incarnation (restarts and launches).
        incarnation: u32,
    },
    /// The exploration noise of an actor incarnation, under that incarnation's seed.
    Exploration,
    /// TD3's target policy smoothing noise of one update, under the run seed (a resumed run
    /// draws the same noise for the same update).
    TargetNoise {
        /// The update's index, counting from 0.
        update: u64,
    },
    /// The replay sampling of a learner that starts (or resumes) at this update.
    ReplaySampling {
        /// The update the learner starts at.
        from_update: u64,
    },
    /// Evaluation episode `episode` of a run (the in-training evaluator and `launcher
    /// validate`), under the run seed; `episode` below 2^20.
    Evaluation {
        /// The episode's index.
        episode: u32,
    },
    /// Validation episode `episode` of a run, under the run seed: drawn like the evaluation
    /// episodes but a set of its own, which the checkpoint choice after training scores its
    /// candidates on (they were picked by the evaluation episodes, so scoring them there again
    /// would favour the luckiest).
    Validation {
        /// The episode's index.
        episode: u32,
    },
    /// One trial of `launcher eval`: scenario, robot count (at least 1, below 2^20) and
    /// repeat (below 2^20), under the eval command's `--seed`.
    Trial {
        /// The scenario's index in the list evaluated (below 2^16).
        scenario: u32,
        /// The robots in the scene.
        robots: u32,
        /// The repeat.
        repeat: u32,
    },
    /// Test episode `episode` of random test set `set` with `robots` robots (`launcher eval
    /// --suite standard`), under the eval command's `--seed`: drawn from the suite's own
    /// distribution, in a domain no training, evaluation or validation episode draws from.
    Test {
        /// The set's index in the suite (below 2^16).
        set: u32,
        /// The robots in the scene (below 2^20).
        robots: u32,
        /// The episode's index (below 2^20).
        episode: u32,
    },
    /// The scene's own generator in a trial of `launcher eval` (its lidar noise), under that
    /// trial's seed: apart from the trial's start jitter, and from any training episode.
    TrialScene,
    /// A scene's observation noise, losses and actuation noise (`[observation]`), under the
    /// scene's seed: apart from everything the scene draws for its episodes.
    Perception,
}

impl Stream {
    const INDEX_BITS: u32 = 56;

    /// The stream's id for [`Rng::stream`]: domain in the top byte, index below.
    pub fn id(self) -> u64 {
        let domain = |d: u64, index: u64| {
            debug_assert!(index < 1 << Self::INDEX_BITS, "stream index {index} out of its domain");
            (d << Self::INDEX_BITS) | (index & ((1 << Self::INDEX_BITS) - 1))
        };
        match self {
            Stream::Actor { actor_id, incarnation } => domain(1, (u64::from(actor_id) << 32) | u64::from(incarnation)),
            Stream::Exploration => domain(2, 0),
            Stream::TargetNoise { update } => domain(3, update),
            Stream::ReplaySampling { from_update } => domain(4, from_update),
            Stream::Validation { episode } => domain(5, u64::from(episode)),
            Stream::Evaluation { episode } => {
                debug_assert!(episode < 1 << 20);
                (1 << 40) + u64::from(episode & 0xF_FFFF)
            }
            Stream::Trial { scenario, robots, repeat } => {
                debug_assert!(scenario < 1 << 16 && (1..1 << 20).contains(&robots) && repeat < 1 << 20);
                (u64::from(scenario & 0xFFFF) << 40) | (u64::from(robots & 0xF_FFFF) << 20) | u64::from(repeat & 0xF_FFFF)
            }
            Stream::TrialScene => domain(7, 0),
            Stream::Perception => domain(8, 0),
            Stream::Test { set, robots, episode } => {
                debug_assert!(set < 1 << 16 && robots < 1 << 20 && episode < 1 << 20);
                domain(6, (u64::from(set & 0xFFFF) << 40) | (u64::from(robots & 0xF_FFFF) << 20) | u64::from(episode & 0xF_FFFF))
            }
        }
    }
}

/// xoshiro256** (Blackman & Vigna), seeded through SplitMix64.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator whose whole sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Self { s }
    }

    /// The generator of stream `id` under `seed`: different ids give unrelated sequences.
    pub fn stream(seed: u64, id: u64) -> Self {
        let mut sm = seed ^ id.wrapping_mul(0xD1B5_4A32_D192_ED03);
        Self::new(splitmix64(&mut sm))
    }

    /// The generator of a named [`Stream`] under `seed`.
    pub fn of(seed: u64, stream: Stream) -> Self {
        Self::stream(seed, stream.id())
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 bits of precision.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform() as f32
    }

    /// Uniform integer in [0, n); `n` must be positive.
    pub fn below(&mut self, n: usize) -> usize {
        debug_assert!(n > 0);
        // Lemire's multiply-shift; the bias for n far below 2^64 is negligible.
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }

    /// Standard normal sample (Box–Muller).
    pub fn normal(&mut self) -> f32 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_named_streams_never_share_an_id() {
        let mut ids = std::collections::HashMap::new();
        let mut add = |s: Stream| {
            if let Some(other) = ids.insert(s.id(), s) {
                panic!("{s:?} and {other:?} share stream id {:#x}", s.id());
            }
        };
        for a in 0..8 {
            for inc in [0, 1, 2, 1 << 16, (1 << 16) + 1, u32::MAX] {
                add(Stream::Actor { actor_id: a, incarnation: inc });
            }
        }
        add(Stream::Exploration);
        add(Stream::TrialScene);
        add(Stream::Perception);
        for u in [0, 1, 2, 3, 1 << 16, 1 << 32, 0x1ea2_0000] {
            add(Stream::TargetNoise { update: u });
            add(Stream::ReplaySampling { from_update: u });
        }
        for e in [0, 1, 2, 255, (1 << 20) - 1] {
            add(Stream::Evaluation { episode: e });
            add(Stream::Validation { episode: e });
        }
        for s in [0, 1, 2, 5] {
            for k in [1, 2, 3, 8] {
                for r in [0, 1, 19] {
                    add(Stream::Trial { scenario: s, robots: k, repeat: r });
                    add(Stream::Test { set: s, robots: k, episode: r });
                }
            }
        }
        // Before they were named here, actor 0's first incarnation and update 0's noise drew
        // the same stream (id 0).
        assert_ne!(Stream::Actor { actor_id: 0, incarnation: 0 }.id(), Stream::TargetNoise { update: 0 }.id());
        // The evaluation domains keep their earlier ids (the committed tables reproduce).
        assert_eq!(Stream::Evaluation { episode: 7 }.id(), (1 << 40) + 7);
        assert_eq!(Stream::Trial { scenario: 2, robots: 3, repeat: 4 }.id(), (2 << 40) | (3 << 20) | 4);
    }

    #[test]
    fn same_seed_same_sequence_other_seed_differs() {
        let a: Vec<u64> = (0..8).scan(Rng::new(42), |r, _| Some(r.next_u64())).collect();
        let b: Vec<u64> = (0..8).scan(Rng::new(42), |r, _| Some(r.next_u64())).collect();
        let c: Vec<u64> = (0..8).scan(Rng::new(43), |r, _| Some(r.next_u64())).collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(Rng::stream(42, 0), Rng::stream(42, 1));
    }

    #[test]
    fn uniform_and_normal_have_the_right_moments() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let g = r.normal() as f64;
            sn += g;
            sn2 += g * g;
        }
        let n = n as f64;
        assert!((su / n - 0.5).abs() < 0.01);
        assert!((sn / n).abs() < 0.01);
        assert!((sn2 / n - 1.0).abs() < 0.02);
        for _ in 0..1000 {
            assert!(r.below(3) < 3);
        }
    }
}
