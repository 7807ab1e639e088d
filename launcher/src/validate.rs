//! `launcher validate`: models on seeded random episodes drawn like training ones: the
//! in-training evaluation of `actor/src/evaluate.rs` at any size and any episode mix. A
//! validation set to choose checkpoints by, apart from the test scenarios of `launcher eval`.

use crate::eval::Model;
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
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One model's validation.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    /// Model name.
    pub name: String,
    /// What the episodes came to.
    pub summary: EvalSummary,
}

/// Runs `episodes` evaluation episodes of `cfg` (with `cfg.train.seed`) for each model, in
/// parallel over episodes; the result does not depend on the thread count.
pub fn validate(models: &[Model], cfg: &RunConfig, episodes: u32) -> Result<Vec<Validation>> {
    let mut out = Vec::with_capacity(models.len());
    for m in models {
        let runs = run_episodes(m, cfg, EpisodeSet::Evaluation, episodes).with_context(|| format!("--model {}", m.name))?;
        out.push(Validation { name: m.name.clone(), summary: EvalSummary::of_episodes(runs.iter().map(Vec::as_slice)) });
    }
    Ok(out)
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

/// The table `launcher validate` prints, as markdown.
pub fn to_markdown(rows: &[Validation]) -> String {
    let mut s = String::from("| model | episodes | robot-episodes | success | collisions | timeouts | score |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        let v = &r.summary;
        s += &format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} |\n",
            r.name, v.episodes, v.robot_episodes, v.success_rate(), v.collision_rate(),
            v.timeout_rate(), v.score()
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
    let rows = validate(&models, &cfg, args.episodes)?;
    println!("{}", to_markdown(&rows));
    tracing::info!(
        "{} episode(s) per model, robots {}, encounter rate {}, seed {}, {:.1} s",
        args.episodes, cfg.sim.robots_label(), cfg.sim.encounter_rate, args.seed, start.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.out {
        let csv = yana_shared::csv_file::to_string(
            &["model", "episodes", "robot_episodes", "success_rate", "collision_rate", "timeout_rate", "score"],
            rows.iter().map(|r| {
                let v = &r.summary;
                vec![r.name.clone(), v.episodes.to_string(), v.robot_episodes.to_string(), v.success_rate().to_string(), v.collision_rate().to_string(), v.timeout_rate().to_string(), v.score().to_string()]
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
        let net = NetConfig { edge_embedder: true };
        let weights = net.init_actor(&Device::flex()).to_bytes().expect("bytes");
        let mut p = Policy::new(net);
        p.load(1, &weights).expect("loads");
        let model = Model { name: "m".into(), method: crate::eval::Method::Network { weights, net }, curve: None, group: None };
        let v = validate(std::slice::from_ref(&model), &cfg, 12).expect("validates");
        assert_eq!(v[0].summary, evaluate(&mut p, &cfg, 12).expect("evaluates"));
        assert_eq!(v[0].summary.robot_episodes, 36);
        assert!(to_markdown(&v).contains("| m | 12 | 36 |"));
    }

    #[test]
    fn orca_validates_on_episodes_with_machinery_and_walkers() {
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 300;
        (cfg.strangers.machinery, cfg.strangers.walkers) = ([1, 1], [2, 4]);
        let orca = Model::load("ORCA").expect("built in");
        let v = validate(std::slice::from_ref(&orca), &cfg, 8).expect("validates");
        let s = &v[0].summary;
        assert_eq!(s.robot_episodes, 24);
        assert!(s.success_rate() > 0.5, "ORCA reaches most goals among them: {}", s.success_rate());
        assert_eq!(validate(std::slice::from_ref(&orca), &cfg, 8).expect("again")[0].summary, *s, "repeatable");
    }
}
