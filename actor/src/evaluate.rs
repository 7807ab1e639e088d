//! Evaluation on a fixed set of seeded episodes: the deterministic policy (no exploration),
//! goals at the curriculum's final distance. The same seeds every epoch, so epochs compare.

use crate::orca::Controller;
use crate::sim::layout::{Layout, LayoutError, random_episode};
use crate::sim::scene::RobotStats;
use crate::sim::{Ending, Scene};
use yana_shared::config::RunConfig;
use yana_shared::rng::{Rng, Stream};


/// What an evaluation found, summed over its episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EvalSummary {
    /// Episodes run.
    pub episodes: u32,
    /// Robot-episodes (episodes × robots).
    pub robot_episodes: u32,
    /// Robots that reached their goal.
    pub goals: u32,
    /// Robots that collided.
    pub collisions: u32,
    /// Robots still driving at the step limit.
    pub timeouts: u32,
    /// Mean over robot-episodes of the return.
    pub mean_return: f32,
}

impl EvalSummary {
    /// Fraction of robot-episodes that reached the goal.
    pub fn success_rate(&self) -> f32 {
        self.goals as f32 / self.robot_episodes.max(1) as f32
    }

    /// Fraction of robot-episodes that ended in a collision.
    pub fn collision_rate(&self) -> f32 {
        self.collisions as f32 / self.robot_episodes.max(1) as f32
    }

    /// Fraction of robot-episodes still driving at the step limit.
    pub fn timeout_rate(&self) -> f32 {
        self.timeouts as f32 / self.robot_episodes.max(1) as f32
    }

    /// The figure "best model" is judged by: success rate minus collision rate.
    pub fn score(&self) -> f32 {
        self.success_rate() - self.collision_rate()
    }

    /// The summary of episodes' robot stats, in episode order.
    pub fn of_episodes<'a>(episodes: impl IntoIterator<Item = &'a [RobotStats]>) -> Self {
        let mut s = EvalSummary::default();
        let mut return_sum = 0.0f64;
        for robots in episodes {
            s.episodes += 1;
            for r in robots {
                s.robot_episodes += 1;
                return_sum += r.episode_return as f64;
                match r.ending {
                    Some(Ending::Goal) => s.goals += 1,
                    Some(Ending::Collision) => s.collisions += 1,
                    Some(Ending::Timeout) | None => s.timeouts += 1,
                }
            }
        }
        s.mean_return = (return_sum / s.robot_episodes.max(1) as f64) as f32;
        s
    }
}

/// Which seeded episodes of a run: both are drawn like training episodes from the run seed,
/// each from a stream of its own, so that the two sets never share an episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EpisodeSet {
    /// The in-training evaluation after each epoch (`launcher validate --episodes-from
    /// evaluation`).
    Evaluation,
    /// The checkpoint choice after training (`launcher select`, and `launcher validate`).
    Validation,
}

impl EpisodeSet {
    /// The random stream of episode `i` of the set.
    pub fn stream(self, i: u32) -> Stream {
        match self {
            EpisodeSet::Evaluation => Stream::Evaluation { episode: i },
            EpisodeSet::Validation => Stream::Validation { episode: i },
        }
    }
}

/// The layout of evaluation episode `i` of a run with `cfg`: drawn like a training episode
/// (robot counts, encounters, machinery and walkers, the share of crowd episodes) from the run
/// seed's evaluation stream, goals at the curriculum's final distance, the whole walkers'
/// range (no density curriculum).
pub fn eval_layout(cfg: &RunConfig, i: u32) -> Result<Layout, LayoutError> {
    episode_layout(cfg, EpisodeSet::Evaluation, i)
}

/// The layout of episode `i` of `set` (see [`eval_layout`]).
pub fn episode_layout(cfg: &RunConfig, set: EpisodeSet, i: u32) -> Result<Layout, LayoutError> {
    let mut rng = Rng::of(cfg.train.seed, set.stream(i));
    random_episode(&cfg.sim, &cfg.strangers, cfg.curriculum.end, &mut rng)
}

/// Runs evaluation episode `i` in `scene` with every robot driven by `controller` (the
/// policy's deterministic action, or ORCA), and returns its robots' stats.
pub fn run_eval_episode(controller: &mut dyn Controller, scene: &mut Scene, cfg: &RunConfig, i: u32) -> Result<Vec<RobotStats>, LayoutError> {
    run_episode(controller, scene, cfg, EpisodeSet::Evaluation, i)
}

/// Runs episode `i` of `set` (see [`run_eval_episode`]).
pub fn run_episode(controller: &mut dyn Controller, scene: &mut Scene, cfg: &RunConfig, set: EpisodeSet, i: u32) -> Result<Vec<RobotStats>, LayoutError> {
    scene.reset_to(episode_layout(cfg, set, i)?);
    while !scene.episode_over() {
        let actions = controller.drive(scene);
        scene.step(&actions);
    }
    Ok(scene.stats().to_vec())
}

/// Runs `episodes` seeded episodes ([`eval_layout`] `0..episodes`), every robot driven by the
/// policy's deterministic action.
pub fn evaluate(policy: &mut dyn Controller, cfg: &RunConfig, episodes: u32) -> Result<EvalSummary, LayoutError> {
    evaluate_with(policy, cfg, episodes, &mut || {})
}

/// [`evaluate`], calling `between` before each episode (the evaluator's heartbeat).
pub fn evaluate_with(policy: &mut dyn Controller, cfg: &RunConfig, episodes: u32, between: &mut dyn FnMut()) -> Result<EvalSummary, LayoutError> {
    let mut scene = Scene::new(cfg, cfg.train.seed)?;
    let runs = (0..episodes)
        .map(|i| {
            between();
            run_eval_episode(policy, &mut scene, cfg, i)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(EvalSummary::of_episodes(runs.iter().map(Vec::as_slice)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Policy;
    use yana_shared::model::NetConfig;

    #[test]
    fn episodes_drawn_like_training_ones_hold_its_share_of_crowds_and_its_whole_range() {
        let mut cfg = RunConfig::default();
        (cfg.strangers.walkers, cfg.strangers.walkers_ramp_episodes, cfg.strangers.crowd_episodes) = ([2, 9], 1000, 0.25);
        let layouts: Vec<Layout> = (0..200).map(|i| episode_layout(&cfg, EpisodeSet::Validation, i).expect("layout")).collect();
        let crowds = layouts.iter().filter(|l| l.obstacles.is_empty()).count();
        assert!((30..=70).contains(&crowds), "a quarter of 200 are crowds: {crowds}");
        assert!(layouts.iter().any(|l| l.walkers.len() == 9), "the whole walkers' range, not the ramp's start");
        assert_eq!(episode_layout(&cfg, EpisodeSet::Validation, 7).expect("layout"), layouts[7], "the same episode again");
        // Without the share, the rooms the episodes always were.
        cfg.strangers.crowd_episodes = 0.0;
        assert!((0..50).all(|i| !episode_layout(&cfg, EpisodeSet::Validation, i).expect("layout").obstacles.is_empty()));
    }

    #[test]
    fn evaluation_is_repeatable_and_accounts_for_every_robot() {
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 60;
        let mut p = Policy::new(NetConfig::new(true));
        let a = evaluate(&mut p, &cfg, 3).expect("layouts");
        let b = evaluate(&mut p, &cfg, 3).expect("layouts");
        assert_eq!(a, b);
        assert_eq!(a.robot_episodes, 9);
        assert_eq!(a.goals + a.collisions + a.timeouts, 9);
    }
}
