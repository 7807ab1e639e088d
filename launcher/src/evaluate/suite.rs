//! What `launcher eval` runs: experiments grouped in parts, each part with its robot counts.
//!
//! An experiment is either a scenario file (its first k robots, every repeat the same scene
//! with a small seeded perturbation) or a set of seeded random test episodes, every repeat a
//! new scene drawn from the suite's own distribution. `--suite standard` is the field's usual test
//! beside the paper's:
//!
//! | part | experiments | robots | repeats |
//! |---|---|---|---|
//! | `paper` | the paper's six scenarios (`deploy/scenarios/`) | 2, 3, 4 | `--repeats` (20) |
//! | `crossing` | circle and square crossing (`deploy/scenarios-standard/`) | 4, 8 | `--repeats` |
//! | `random` | [`TEST_EPISODES`] random test episodes, without and with machinery and walkers | 2, 3, 4 | [`TEST_EPISODES`] |
//!
//! The random test episodes are CrowdNav's test phase in yana's rooms: a fixed, seeded list
//! of episodes (`Stream::Test`, a random domain of its own under `--seed`), so that no
//! training, in-training evaluation or validation episode is among them. Their distribution
//! is the suite's own, fixed here whatever `--config` says (a test must not move with a
//! training setting): the default room and obstacles ([`SimConfig::default`]), goals up to
//! [`TEST_MAX_GOAL_DISTANCE`] from their starts, [`TEST_ENCOUNTER_RATE`] of the episodes
//! encounters, the robot count fixed per row. The set with strangers has [`TEST_MACHINERY`]
//! machines and [`TEST_WALKERS`] walkers in every episode, with the default `[strangers]`
//! speeds and sizes, half of the walkers seeing the robots. These are the episodes the seeds
//! study drew through its config (`deploy/configs/study/*.toml`); before issue #28 they
//! followed `--config`'s training episodes, so that without a config they had no encounters.
//!
//! `--suite crowd` is CrowdNav's protocol in yana's room (issue #42):
//!
//! | part | experiments | robots | repeats |
//! |---|---|---|---|
//! | `crowd` | circle and square crossing with [`CROWD_WALKERS`] walkers | 1, 4 | [`CROWD_EPISODES`] |
//!
//! Each episode is drawn from its own seed ([`CrowdTests::layout`]): the robots evenly spaced
//! on a 4 m circle (`yana_actor::sim::crowd`, which draws them; the first at the bottom, as
//! CrowdNav's robot), each going to the point opposite; the walkers, every other one blind to the robots (CrowdNav's
//! invisible robot), at random on the same circle going to its opposite point (circle
//! crossing), or on one side of a `CROWD_SQUARE_M` (8 m) square going to a random point on the
//! other (square crossing), back and forth until the episode ends, at 0.8–1.0 m/s; an empty
//! room (CrowdNav has no obstacles). `--suite crowd-validation` draws the same distribution
//! from another random domain: the episodes to choose on, never the test ones.
//!
//! `--config` still sets the world the trials run in: the robots' limits and size, the time
//! step, the step limit, the thresholds (`[sim]`'s physics, `[reward]`'s η_c); and a trial's
//! perturbation depends only on the experiment, the robot count, the repeat and `--seed`.

use anyhow::{Context, Result};
use std::borrow::Cow;
use yana_actor::sim::crowd::{Crossing, crowd_layout};
use yana_actor::sim::layout::{Layout, LayoutError, random_layout, random_strangers};
use yana_actor::sim::scenario::Scenario;
use yana_shared::config::{RunConfig, SimConfig, StrangersConfig};
use yana_shared::rng::{Rng, Stream};

/// Random test episodes per robot count and set (CrowdNav's test phase has 500).
pub const TEST_EPISODES: usize = 500;
/// Machines in every episode of the random set with strangers, `[lo, hi]`.
pub const TEST_MACHINERY: [usize; 2] = [1, 1];
/// Walkers in every episode of the random set with strangers, `[lo, hi]`.
pub const TEST_WALKERS: [usize; 2] = [2, 4];
/// The share of random test episodes that are encounters (`sim.encounter_rate`).
pub const TEST_ENCOUNTER_RATE: f32 = 0.5;
/// The farthest a random test episode's goal is from its start, metres (the end of the
/// default curriculum).
pub const TEST_MAX_GOAL_DISTANCE: f32 = 4.5;

/// Episodes per setting of the crowd suite (CrowdNav's test phase has 500).
pub const CROWD_EPISODES: usize = 500;
/// Walkers of the crowd suite's settings.
pub const CROWD_WALKERS: [usize; 3] = [5, 10, 16];
/// Robots of the crowd suite's settings.
pub const CROWD_ROBOTS: [usize; 2] = [1, 4];
/// The first random-domain set of the crowd suite's validation episodes (its test sets are
/// 10..16; the standard suite's 0 and 1).
pub const CROWD_VALIDATION_SET: u32 = 100;

/// A set of crowd episodes (the module docs).
#[derive(Clone, Debug)]
pub struct CrowdTests {
    /// Name in tables (`circle-5`, `square-16`).
    pub name: String,
    /// The episodes' random domain: `Stream::Test { set }`.
    pub set: u32,
    /// Episodes per robot count.
    pub episodes: usize,
    /// Walkers in every episode.
    pub walkers: usize,
    /// How they cross.
    pub crossing: Crossing,
}

impl CrowdTests {
    /// Episode `episode` with `k` robots, drawn from `seed`.
    pub fn layout(&self, k: usize, episode: usize, seed: u64) -> Layout {
        let mut rng = Rng::of(seed, Stream::Test { set: self.set, robots: k as u32, episode: episode as u32 });
        crowd_layout(SimConfig::default().room_size, k, self.walkers, self.crossing, &mut rng)
    }
}

/// Where an experiment's scenes come from.
#[derive(Clone, Debug)]
pub enum Experiment {
    /// A scenario file: its first k robots, every repeat perturbed.
    Scenario(Scenario),
    /// Seeded random test episodes: every repeat a scene of its own.
    Random(RandomTests),
    /// Seeded crowd episodes: every repeat a crowd of its own.
    Crowd(CrowdTests),
}

/// A set of seeded random test episodes (see the module docs).
#[derive(Clone, Debug)]
pub struct RandomTests {
    /// Name in tables (`random`, `random-strangers`).
    pub name: String,
    /// Index of the set in its suite: the episodes' random domain is `Stream::Test { set }`.
    pub set: u32,
    /// Episodes per robot count.
    pub episodes: usize,
    /// The machinery and walkers of every episode.
    pub strangers: StrangersConfig,
}

impl Experiment {
    /// Name in tables and figures.
    pub fn name(&self) -> &str {
        match self {
            Experiment::Scenario(s) => &s.name,
            Experiment::Random(r) => &r.name,
            Experiment::Crowd(c) => &c.name,
        }
    }

    /// Repeats of the experiment: `repeats` for a scenario, its episodes for a random set.
    pub fn repeats(&self, repeats: usize) -> usize {
        match self {
            Experiment::Scenario(_) => repeats,
            Experiment::Random(r) => r.episodes,
            Experiment::Crowd(c) => c.episodes,
        }
    }

    /// The robots an experiment with `k` robots has (a scenario has at most its own).
    pub fn robots(&self, k: usize) -> usize {
        match self {
            Experiment::Scenario(s) => k.min(s.robots.len()),
            Experiment::Random(_) | Experiment::Crowd(_) => k,
        }
    }

    /// The scene of repeat `repeat` with `k` robots, as a scenario (a random set's episode is
    /// drawn from `seed`).
    pub fn scene(&self, k: usize, repeat: usize, seed: u64) -> Result<Cow<'_, Scenario>, LayoutError> {
        match self {
            Experiment::Scenario(s) => Ok(Cow::Borrowed(s)),
            Experiment::Random(r) => Ok(Cow::Owned(Scenario::of_layout(&r.name, &r.layout(k, repeat, seed)?))),
            Experiment::Crowd(c) => Ok(Cow::Owned(Scenario::of_layout(&c.name, &c.layout(k, repeat, seed)))),
        }
    }
}

impl RandomTests {
    /// Episode `episode` with `k` robots, drawn from `seed` from the suite's own distribution
    /// (the module docs), with this set's strangers.
    pub fn layout(&self, k: usize, episode: usize, seed: u64) -> Result<Layout, LayoutError> {
        let sim = SimConfig { robots: k, robots_min: Some(k), encounter_rate: TEST_ENCOUNTER_RATE, ..SimConfig::default() };
        let mut rng = Rng::of(seed, Stream::Test { set: self.set, robots: k as u32, episode: episode as u32 });
        let mut layout = random_layout(&sim, TEST_MAX_GOAL_DISTANCE, &mut rng)?;
        random_strangers(&sim, &self.strangers, &mut layout, &mut rng);
        Ok(layout)
    }
}

/// Experiments evaluated with the same robot counts: one block of `eval.md`.
#[derive(Clone, Debug)]
pub struct Part {
    /// The part's name (`paper`, `crossing`, `random`), in figure names and headings; `None`
    /// for a plain `launcher eval` (one part, the figures named as before).
    pub name: Option<String>,
    /// A heading for `eval.md`.
    pub title: String,
    /// Its experiments, in table order.
    pub experiments: Vec<Experiment>,
    /// Its robot counts.
    pub robots: Vec<usize>,
}

impl Part {
    /// One part of scenario files (a plain `launcher eval`).
    pub fn of_scenarios(scenarios: Vec<Scenario>, robots: &[usize]) -> Self {
        Self { name: None, title: String::new(), experiments: scenarios.into_iter().map(Experiment::Scenario).collect(), robots: robots.to_vec() }
    }

    /// Each scenario with fewer robots than a count asked of it: its name, the count, and the
    /// robots it runs with instead (its own).
    pub fn short_scenarios(&self) -> Vec<(&str, usize, usize)> {
        let mut out = Vec::new();
        for e in &self.experiments {
            if let Experiment::Scenario(s) = e {
                out.extend(self.robots.iter().filter(|&&k| k > s.robots.len()).map(|&k| (s.name.as_str(), k, s.robots.len())));
            }
        }
        out
    }
}

/// The built-in scenarios of the standard suite (the same as `deploy/scenarios-standard/`).
pub const STANDARD_SCENARIOS: [(&str, &str); 2] = [
    ("1-circle-crossing.toml", include_str!("../../../deploy/scenarios-standard/1-circle-crossing.toml")),
    ("2-square-crossing.toml", include_str!("../../../deploy/scenarios-standard/2-square-crossing.toml")),
];

/// `--suite standard`: the paper's six scenarios with 2, 3 and 4 robots, circle and square
/// crossing with 4 and 8, and [`TEST_EPISODES`] random test episodes with 2, 3 and 4
/// robots, without and with machinery and walkers.
pub fn standard(cfg: &RunConfig) -> Result<Vec<Part>> {
    let crossing = super::scenarios::built_in_scenarios(&STANDARD_SCENARIOS, cfg)
        .context("the standard suite's crossing scenarios")?
        .into_iter()
        .map(Experiment::Scenario)
        .collect();
    let strangers = StrangersConfig { machinery: TEST_MACHINERY, walkers: TEST_WALKERS, ..StrangersConfig::default() };
    let random = |set: u32, name: &str, strangers: StrangersConfig| Experiment::Random(RandomTests { name: name.into(), set, episodes: TEST_EPISODES, strangers });
    Ok(vec![
        Part {
            name: Some("paper".into()),
            title: "The paper's six scenarios (Tables 4-6)".into(),
            experiments: super::scenarios::load_scenarios(None, cfg)?.into_iter().map(Experiment::Scenario).collect(),
            robots: vec![2, 3, 4],
        },
        Part { name: Some("crossing".into()), title: "Circle and square crossing".into(), experiments: crossing, robots: vec![4, 8] },
        Part {
            name: Some("random".into()),
            title: format!("{TEST_EPISODES} random test episodes per robot count, without and with machinery and walkers"),
            experiments: vec![
                random(0, "random", StrangersConfig::default()),
                random(1, "random-strangers", strangers),
            ],
            robots: vec![2, 3, 4],
        },
    ])
}

/// `--suite crowd` (test) or `--suite crowd-validation`: circle and square crossing with
/// [`CROWD_WALKERS`] walkers, [`CROWD_EPISODES`] episodes each, with [`CROWD_ROBOTS`] robots.
pub fn crowd(validation: bool) -> Vec<Part> {
    let base = if validation { CROWD_VALIDATION_SET } else { 10 };
    let mut experiments = Vec::new();
    for (c, crossing) in [(0u32, Crossing::Circle), (1, Crossing::Square)] {
        for (w, &walkers) in CROWD_WALKERS.iter().enumerate() {
            let name = format!("{}-{walkers}", if crossing == Crossing::Circle { "circle" } else { "square" });
            experiments.push(Experiment::Crowd(CrowdTests { name, set: base + c * 3 + w as u32, episodes: CROWD_EPISODES, walkers, crossing }));
        }
    }
    let what = if validation { "validation" } else { "test" };
    vec![Part {
        name: Some(if validation { "crowd-validation".into() } else { "crowd".into() }),
        title: format!("Crowds: circle and square crossing with 5, 10 and 16 walkers (half blind to the robots), {CROWD_EPISODES} {what} episodes per setting"),
        experiments,
        robots: CROWD_ROBOTS.to_vec(),
    }]
}

#[cfg(test)]
mod tests {
    use super::*;
    use yana_actor::sim::crowd::{CROWD_RADIUS_M, CROWD_SQUARE_M};

    #[test]
    fn the_crowd_suite_draws_its_crowds_seeded_apart_and_clear_of_the_robots() {
        let parts = crowd(false);
        let names: Vec<&str> = parts[0].experiments.iter().map(Experiment::name).collect();
        assert_eq!(names, ["circle-5", "circle-10", "circle-16", "square-5", "square-10", "square-16"]);
        assert_eq!(parts[0].robots, vec![1, 4]);
        let Experiment::Crowd(c16) = &parts[0].experiments[2] else { panic!("crowd") };
        let a = c16.layout(4, 3, 42);
        assert_eq!(a, c16.layout(4, 3, 42), "seeded");
        assert_ne!(a.walkers, c16.layout(4, 4, 42).walkers);
        assert_eq!((a.robots.len(), a.walkers.len(), a.obstacles.len()), (4, 16, 0));
        assert_eq!(a.walkers.iter().filter(|w| !w.sees_robots).count(), 8, "half blind");
        // The robots on the circle, each bound for the opposite point; the first at the bottom.
        assert!((a.robots[0].start.y + CROWD_RADIUS_M).abs() < 1e-5 && (a.robots[0].goal.y - CROWD_RADIUS_M).abs() < 1e-5);
        for s in &a.robots {
            assert!((s.start.x + s.goal.x).abs() < 1e-5 && (s.start.y + s.goal.y).abs() < 1e-5);
        }
        // No walker starts on a robot or on another walker.
        for (i, w) in a.walkers.iter().enumerate() {
            for s in &a.robots {
                assert!((w.start[0] - s.start.x).hypot(w.start[1] - s.start.y) > 0.5, "walker {i} on a robot");
            }
            for v in &a.walkers[..i] {
                assert!((w.start[0] - v.start[0]).hypot(w.start[1] - v.start[1]) > 0.5, "walker {i} on another");
            }
        }
        // Validation draws other crowds.
        let Experiment::Crowd(v16) = &crowd(true)[0].experiments[2] else { panic!("crowd") };
        assert_ne!(v16.layout(4, 3, 42).walkers, a.walkers);
        let Experiment::Crowd(sq) = &parts[0].experiments[3] else { panic!("crowd") };
        let b = sq.layout(1, 0, 42);
        assert!(b.walkers.iter().all(|w| w.start[0].abs() <= CROWD_SQUARE_M / 2.0 && w.start[0] * w.goals[0][0] <= 0.0), "square crossing: from one side to the other");
    }

    #[test]
    fn the_standard_suite_has_its_parts_and_its_random_episodes_are_seeded() {
        let cfg = RunConfig::default();
        let parts = standard(&cfg).expect("builds");
        let names: Vec<Vec<&str>> = parts.iter().map(|p| p.experiments.iter().map(Experiment::name).collect()).collect();
        assert_eq!(names[0].len(), 6);
        assert_eq!(names[1], vec!["circle-crossing", "square-crossing"]);
        assert_eq!(names[2], vec!["random", "random-strangers"]);
        assert_eq!(parts[1].robots, vec![4, 8]);
        let Experiment::Random(plain) = &parts[2].experiments[0] else { panic!("random") };
        let Experiment::Random(with) = &parts[2].experiments[1] else { panic!("random") };
        assert_eq!(parts[2].experiments[0].repeats(20), TEST_EPISODES);
        // Seeded: the same episode twice; another episode, seed or set differs.
        let a = plain.layout(3, 7, 42).expect("draws");
        assert_eq!(a, plain.layout(3, 7, 42).expect("draws"));
        assert_eq!(a.robots.len(), 3);
        assert!(a.machinery.is_empty() && a.walkers.is_empty());
        assert_ne!(a.robots, plain.layout(3, 8, 42).expect("draws").robots);
        assert_ne!(a.robots, plain.layout(3, 7, 43).expect("draws").robots);
        let b = with.layout(3, 7, 42).expect("draws");
        assert_eq!(b.machinery.len(), 1);
        assert!((2..=4).contains(&b.walkers.len()));
        // The suite's own distribution is the one the seeds study drew through its config
        // (issue #28): the committed tables' random episodes are these.
        let study = RunConfig::from_toml(include_str!("../../../deploy/configs/study/yana.toml"), "study/yana.toml").expect("parses");
        for (set, k, e) in [(0, 2, 0), (0, 3, 7), (1, 4, 499), (1, 2, 3)] {
            let mut sim = study.sim.clone();
            (sim.robots, sim.robots_min) = (k, Some(k));
            let mut rng = Rng::of(42, Stream::Test { set, robots: k as u32, episode: e as u32 });
            let mut old = random_layout(&sim, study.curriculum.end, &mut rng).expect("draws");
            let strangers = if set == 0 { StrangersConfig::default() } else { StrangersConfig { machinery: TEST_MACHINERY, walkers: TEST_WALKERS, ..study.strangers.clone() } };
            random_strangers(&sim, &strangers, &mut old, &mut rng);
            let of = if set == 0 { plain } else { with };
            assert_eq!(of.layout(k, e, 42).expect("draws"), old, "set {set}, {k} robots, episode {e}");
        }
        // A random episode as a scenario keeps its scene.
        let sc = parts[2].experiments[0].scene(3, 7, 42).expect("draws");
        let back = sc.layout(3);
        assert_eq!(back.obstacles, a.obstacles);
        for (x, y) in back.robots.iter().zip(&a.robots) {
            assert_eq!((x.start.x, x.start.y, x.goal), (y.start.x, y.start.y, y.goal));
            assert!((x.start.heading - y.start.heading).abs() < 1e-5);
        }
    }
}
