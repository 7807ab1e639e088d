//! `launcher validate`: models on seeded random episodes drawn like training ones, at any size
//! and any episode mix: by default the validation set that `launcher select` chooses
//! checkpoints by ([`EpisodeSet::Validation`]), or with `--episodes-from evaluation` the
//! in-training evaluation's episodes (`actor/src/evaluate.rs`). Either is apart from the test
//! scenarios of `launcher eval`.

use crate::evaluate::Model;
use crate::evaluate::stats::bootstrap_se;
use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use std::path::PathBuf;
use yana_actor::evaluate::{EpisodeSet, EvalSummary, run_episode};
use yana_actor::sim::Scene;
use yana_actor::sim::layout::LayoutError;
use yana_actor::sim::scene::RobotStats;
use yana_shared::config::RunConfig;

/// Arguments of `launcher validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// A model: `NAME=DIR` or `DIR`, as for `launcher eval`. Repeat to compare.
    #[arg(long = "model", required = true)]
    pub models: Vec<String>,
    /// Run configuration whose `[sim]` draws the episodes (robot counts, obstacles,
    /// `sim.encounter_rate`); the embedded defaults if absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config key, e.g. `--set sim.encounter_rate=1.0` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Episodes per model.
    #[arg(long, default_value_t = 1000)]
    pub episodes: u32,
    /// Seed of the episodes. Pick one other than the run's `train.seed` for episodes the
    /// in-training evaluation never showed.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Which seeded episodes of that seed: `validation`, the set `launcher select` scores
    /// checkpoints on, or `evaluation`, the in-training evaluation's (its `epochs.csv`). The
    /// two never share an episode.
    #[arg(long, value_enum, default_value_t = EpisodesFrom::Validation)]
    pub episodes_from: EpisodesFrom,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The episode sets `launcher validate` draws from (`--episodes-from`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EpisodesFrom {
    /// The validation set (`launcher select`).
    Validation,
    /// The in-training evaluation's episodes.
    Evaluation,
}

impl From<EpisodesFrom> for EpisodeSet {
    fn from(e: EpisodesFrom) -> Self {
        match e {
            EpisodesFrom::Validation => EpisodeSet::Validation,
            EpisodesFrom::Evaluation => EpisodeSet::Evaluation,
        }
    }
}

/// One model's validation.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    /// Model name.
    pub name: String,
    /// What the episodes came to.
    pub summary: EvalSummary,
    /// Standard error of the score (bootstrap over episodes).
    pub score_se: f64,
    /// How far the score is below the best model's, and the standard error of that gap,
    /// paired over the same episodes (every model sees the same ones); `None` for the best
    /// model itself.
    pub below_best: Option<(f64, f64)>,
}

/// Runs episodes `0..episodes` of `set` of `cfg` (with `cfg.train.seed`) for each model, in
/// parallel over episodes; the result does not depend on the thread count.
pub fn validate(models: &[Model], cfg: &RunConfig, set: EpisodeSet, episodes: u32) -> Result<Vec<Validation>> {
    let mut out = Vec::with_capacity(models.len());
    let mut t = Vec::with_capacity(models.len());
    for m in models {
        let runs = run_episodes(m, cfg, set, episodes).with_context(|| format!("--model {}", m.name))?;
        let summary = EvalSummary::of_episodes(runs.iter().map(Vec::as_slice));
        out.push(Validation { name: m.name.clone(), summary, score_se: 0.0, below_best: None });
        t.push(tallies(&runs));
    }
    // The best; on a full tie the first named.
    let Some(best) = (0..out.len()).rev().max_by(|&a, &b| better(&out[a].summary, &out[b].summary)) else {
        return Ok(out);
    };
    let pairs: Vec<(usize, usize)> = (0..out.len()).filter(|&i| i != best).map(|i| (best, i)).collect();
    let (se, gaps) = bootstrap_se(&t, &pairs);
    for (v, e) in out.iter_mut().zip(se) {
        v.score_se = e;
    }
    let best_score = out[best].summary.score() as f64;
    for (&(_, i), g) in pairs.iter().zip(gaps) {
        out[i].below_best = Some((best_score - out[i].summary.score() as f64, g));
    }
    Ok(out)
}

/// How `a` compares with `b` on validation: the higher score is better, on a tie the one with
/// fewer collisions.
pub(crate) fn better(a: &EvalSummary, b: &EvalSummary) -> std::cmp::Ordering {
    a.score().total_cmp(&b.score()).then(b.collisions.cmp(&a.collisions))
}

/// Episodes `0..episodes` of `set` of `cfg` (with `cfg.train.seed`), every robot driven by
/// `model`, in parallel over episodes: each episode's robot stats, in episode order. The
/// result does not depend on the thread count.
pub fn run_episodes(model: &Model, cfg: &RunConfig, set: EpisodeSet, episodes: u32) -> Result<Vec<Vec<RobotStats>>, LayoutError> {
    (0..episodes)
        .into_par_iter()
        .map_init(
            || (model.controller(cfg), Scene::new(cfg, cfg.train.seed)),
            |(controller, scene), i| match scene {
                Ok(scene) => run_episode(controller.as_mut(), scene, cfg, set, i),
                Err(e) => Err(e.clone()),
            },
        )
        .collect()
}

/// Per episode: robots, and goals minus collisions.
pub(crate) fn tallies(episodes: &[Vec<RobotStats>]) -> Vec<(f64, f64)> {
    episodes
        .iter()
        .map(|e| {
            let s = EvalSummary::of_episodes([e.as_slice()]);
            (s.robot_episodes as f64, s.goals as f64 - s.collisions as f64)
        })
        .collect()
}


/// The table `launcher validate` prints, as markdown.
pub fn to_markdown(rows: &[Validation]) -> String {
    let mut s = String::from(
        "| model | episodes | robot-episodes | success | collisions | timeouts | score ± SE | below the best ± SE (paired) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let v = &r.summary;
        let gap = match r.below_best {
            Some((gap, se)) => format!("{gap:.4} ± {se:.4}"),
            None if rows.len() > 1 => "best".into(),
            None => "-".into(),
        };
        s += &format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} ± {:.4} | {gap} |\n",
            r.name, v.episodes, v.robot_episodes, v.success_rate(), v.collision_rate(),
            v.timeout_rate(), v.score(), r.score_se
        );
    }
    s
}

/// `launcher validate`.
pub fn run(args: &ValidateArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut cfg = crate::overrides::apply(&RunConfig::load_or_default(args.config.as_deref())?, &args.overrides)?;
    cfg.train.seed = args.seed;
    let models: Vec<Model> = args.models.iter().map(|m| Model::load_all(m)).collect::<Result<Vec<_>>>()?.into_iter().flatten().collect();
    let start = std::time::Instant::now();
    let rows = validate(&models, &cfg, args.episodes_from.into(), args.episodes)?;
    println!("{}", to_markdown(&rows));
    tracing::info!(
        "{} episode(s) per model, robots {}, encounter rate {}, seed {}, {:.1} s",
        args.episodes, cfg.sim.robots_label(), cfg.sim.encounter_rate, args.seed, start.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.out {
        let csv = yana_shared::csv_file::to_string(
            &["model", "episodes", "robot_episodes", "success_rate", "collision_rate", "timeout_rate", "score", "score_se", "below_best", "below_best_se"],
            rows.iter().map(|r| {
                let v = &r.summary;
                let (gap, gap_se) = r.below_best.map_or((String::new(), String::new()), |(g, e)| (format!("{g:.4}"), format!("{e:.4}")));
                vec![
                    r.name.clone(), v.episodes.to_string(), v.robot_episodes.to_string(), v.success_rate().to_string(),
                    v.collision_rate().to_string(), v.timeout_rate().to_string(), v.score().to_string(), format!("{:.4}", r.score_se), gap, gap_se,
                ]
            }),
        );
        yana_shared::run::write_atomic(path, csv.as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use yana_actor::evaluate::evaluate;
    use yana_actor::policy::Policy;
    use burn::tensor::Device;
    use yana_shared::model::NetConfig;

    #[test]
    fn parallel_validation_equals_the_in_training_evaluation() {
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 40;
        cfg.sim.encounter_rate = 0.5;
        let net = NetConfig::new(true);
        let weights = net.init_actor(&Device::flex()).to_bytes().expect("bytes");
        let mut p = Policy::new(net);
        p.load(1, &weights).expect("loads");
        let model = Model { name: "m".into(), method: crate::evaluate::Method::Network { weights, net, shield: crate::evaluate::model::Shield::Off }, curve: None, group: None };
        let v = validate(std::slice::from_ref(&model), &cfg, EpisodeSet::Evaluation, 12).expect("validates");
        assert_eq!(v[0].summary, evaluate(&mut p, &cfg, 12).expect("evaluates"));
        assert_eq!(v[0].summary.robot_episodes, 36);
        assert!(to_markdown(&v).contains("| m | 12 | 36 |"));
    }

    #[test]
    fn the_bootstrap_measures_scores_and_paired_leads() {
        // Candidate 0 wins the same 100 episodes as candidate 1 plus 10 more: a lead the
        // paired bootstrap sees far more precisely than either score.
        let a: Vec<(f64, f64)> = (0..100).map(|i| (2.0, if i % 2 == 0 || i < 10 { 2.0 } else { 0.0 })).collect();
        let b: Vec<(f64, f64)> = (0..100).map(|i| (2.0, if i % 2 == 0 { 2.0 } else { 0.0 })).collect();
        let (se, leads) = bootstrap_se(&[a, b], &[(0, 1)]);
        // A score of 0.55 and 0.50 from 100 episodes of 0 or 1: SE near sqrt(p(1-p)/100) = 0.05.
        assert!((0.04..0.06).contains(&se[0]) && (0.04..0.06).contains(&se[1]), "{se:?}");
        let lead = leads[0];
        // The lead is 5 episodes of 100 that differ: SE near sqrt(0.05 * 0.95 / 100) = 0.022.
        assert!((0.015..0.03).contains(&lead), "{lead}");
    }

    #[test]
    fn every_model_is_measured_against_the_best_on_the_same_episodes() {
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 300;
        let net = NetConfig::new(true);
        let weights = net.init_actor(&Device::flex()).to_bytes().expect("bytes");
        let untrained = |name: &str| Model { name: name.into(), method: crate::evaluate::Method::Network { weights: weights.clone(), net, shield: crate::evaluate::model::Shield::Off }, curve: None, group: None };
        let models = [untrained("a"), Model::load("ORCA").expect("built in"), untrained("b")];
        let v = validate(&models, &cfg, EpisodeSet::Evaluation, 8).expect("validates");
        assert!(v[1].below_best.is_none(), "ORCA, which reaches goals, is the best: {v:?}");
        let (gap, se) = v[0].below_best.expect("below the best");
        assert!((gap - (v[1].summary.score() - v[0].summary.score()) as f64).abs() < 1e-6 && gap > 0.0, "{v:?}");
        assert!(se > 0.0 && v[1].score_se > 0.0, "{v:?}");
        // The same weights on the same episodes: the same score, gap and errors.
        assert_eq!((v[2].summary.clone(), v[2].score_se, v[2].below_best), (v[0].summary.clone(), v[0].score_se, v[0].below_best));
        let md = to_markdown(&v);
        assert!(md.contains("| best |") && md.contains(&format!("{gap:.4} ± {se:.4}")), "{md}");
    }

    #[test]
    fn orca_validates_on_episodes_with_machinery_and_walkers() {
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 300;
        (cfg.strangers.machinery, cfg.strangers.walkers) = ([1, 1], [2, 4]);
        let orca = Model::load("ORCA").expect("built in");
        let v = validate(std::slice::from_ref(&orca), &cfg, EpisodeSet::Evaluation, 8).expect("validates");
        let s = &v[0].summary;
        assert_eq!(s.robot_episodes, 24);
        assert!(s.success_rate() > 0.5, "ORCA reaches most goals among them: {}", s.success_rate());
        assert_eq!(validate(std::slice::from_ref(&orca), &cfg, EpisodeSet::Evaluation, 8).expect("again")[0].summary, *s, "repeatable");
    }
}
