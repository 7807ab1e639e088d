//! The end-of-run check: a model on a short fixed suite, beside the recommended model's
//! figures on the same episodes (`results/models/yana/check.toml`, built into the binary). A
//! finished `launcher train` run checks its `best/` and prints the comparison; `launcher
//! check --model DIR` does it for any model.
//!
//! The suite: the paper's six scenarios with 2, 3 and 4 robots, [`REPEATS`] seeded repeats
//! each, and the first [`RANDOM_EPISODES`] random test episodes per robot count of the
//! standard suite's two random sets (without, and with machinery and walkers), seed [`SEED`]:
//! about 700 episodes, a minute on two cores. Test episodes: a check, never a choice.

use super::model::Model;
use super::suite::{Experiment, Part, RandomTests, TEST_MACHINERY, TEST_WALKERS};
use super::trials::{EvalPlan, evaluate};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use yana_shared::config::{RunConfig, StrangersConfig};

/// The seed of the check's episodes (the standard suite's committed one).
pub const SEED: u64 = 42;
/// Repeats of each of the paper's scenarios.
pub const REPEATS: usize = 5;
/// Random test episodes per robot count and set.
pub const RANDOM_EPISODES: usize = 100;

/// The recommended model's figures, committed beside it.
pub const RECOMMENDED: &str = include_str!("../../../results/models/yana/check.toml");

/// What the check measures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figures {
    /// The paper's 18 experiments: summed mean collisions (Table 4's sum).
    pub paper_collisions: f64,
    /// Random test episodes: summed mean collisions over 2, 3 and 4 robots.
    pub random_collisions: f64,
    /// Random test episodes: success rate, the mean over 2, 3 and 4 robots.
    pub random_success: f64,
    /// Random test episodes among machinery and walkers: summed mean collisions.
    pub strangers_collisions: f64,
    /// Random test episodes among machinery and walkers: success rate.
    pub strangers_success: f64,
}

/// The check's suite.
pub fn suite(cfg: &RunConfig) -> Result<Vec<Part>> {
    let strangers = StrangersConfig { machinery: TEST_MACHINERY, walkers: TEST_WALKERS, ..StrangersConfig::default() };
    let random = |set: u32, name: &str, strangers: StrangersConfig| Experiment::Random(RandomTests { name: name.into(), set, episodes: RANDOM_EPISODES, strangers });
    Ok(vec![
        Part {
            name: Some("paper".into()),
            title: format!("The paper's six scenarios, {REPEATS} repeats"),
            experiments: super::scenarios::load_scenarios(None, cfg)?.into_iter().map(Experiment::Scenario).collect(),
            robots: vec![2, 3, 4],
        },
        Part {
            name: Some("random".into()),
            title: format!("The standard suite's first {RANDOM_EPISODES} random test episodes per robot count"),
            experiments: vec![random(0, "random", StrangersConfig::default()), random(1, "random-strangers", strangers)],
            robots: vec![2, 3, 4],
        },
    ])
}

/// `model`'s figures on the check's suite in `cfg`'s world; its tables go to `out`.
pub fn measure(model: &Model, cfg: &RunConfig, out: &Path) -> Result<Figures> {
    let parts = suite(cfg)?;
    let rows = evaluate(&EvalPlan { models: std::slice::from_ref(model), parts: &parts, repeats: REPEATS, seed: SEED, cfg, out, record: None, only: None, waypoints: false })?;
    let of = |scenario: &'static str| -> Vec<&super::metrics::Summary> { rows.iter().filter(|r| r.scenario == scenario).collect() };
    let paper = rows.iter().filter(|r| r.scenario != "random" && r.scenario != "random-strangers");
    let sum = |v: &[&super::metrics::Summary]| v.iter().map(|r| r.collisions.0).sum::<f64>();
    let success = |v: &[&super::metrics::Summary]| v.iter().map(|r| r.success_rate).sum::<f64>() / v.len().max(1) as f64;
    let (random, strangers) = (of("random"), of("random-strangers"));
    Ok(Figures {
        paper_collisions: paper.map(|r| r.collisions.0).sum(),
        random_collisions: sum(&random),
        random_success: success(&random),
        strangers_collisions: sum(&strangers),
        strangers_success: success(&strangers),
    })
}

/// The recommended model's committed figures.
pub fn recommended() -> Result<Figures> {
    toml::from_str(RECOMMENDED).context("results/models/yana/check.toml (built in)")
}

/// The comparison as lines: each figure for `name` beside the recommended model's.
pub fn report(name: &str, f: &Figures, reference: &Figures) -> String {
    let rows = [
        ("paper's 18 experiments: summed collisions", f.paper_collisions, reference.paper_collisions),
        ("random episodes: summed collisions", f.random_collisions, reference.random_collisions),
        ("random episodes: success", f.random_success, reference.random_success),
        ("with machinery and walkers: summed collisions", f.strangers_collisions, reference.strangers_collisions),
        ("with machinery and walkers: success", f.strangers_success, reference.strangers_success),
    ];
    let w = name.len().max(10);
    let mut s = format!(
        "check ({REPEATS} repeats of the paper's 18 experiments, {RANDOM_EPISODES} random test episodes per robot count without and with strangers, seed {SEED}):\n  {:<48} {name:>w$} {:>12}\n",
        "", "recommended"
    );
    for (what, mine, theirs) in rows {
        s.push_str(&format!("  {what:<48} {mine:>w$.2} {theirs:>12.2}\n"));
    }
    s
}

/// Arguments of `launcher check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The model: a model directory or a run directory (its `best/`).
    #[arg(long)]
    pub model: PathBuf,
    /// The world (`[sim]`, `[reward]`); default: the model's own `config.toml`, else Table 3.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where the check's tables go.
    #[arg(long, default_value = "results/check")]
    pub out: PathBuf,
    /// Write the figures as TOML to this file (how `results/models/yana/check.toml` is made).
    #[arg(long, value_name = "FILE")]
    pub write: Option<PathBuf>,
}

/// `launcher check`.
pub fn run(args: &CheckArgs) -> Result<()> {
    let model = Model::load(&format!("model={}", args.model.display()))?;
    let own = super::model::own_config(&args.model);
    let cfg = RunConfig::load_or_default(args.config.as_deref().or(own.as_deref()))?;
    let f = measure(&model, &cfg, &args.out)?;
    if let Some(path) = &args.write {
        let text = format!("# `launcher check` figures of this model (launcher/src/evaluate/check.rs); written by\n# launcher check --model {} --write {}\n{}", args.model.display(), path.display(), toml::to_string(&f)?);
        yana_shared::run::write_atomic(path, text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
    }
    print!("{}", report(&args.model.display().to_string(), &f, &recommended()?));
    Ok(())
}

/// The end of a finished run: its `best/` checked, the comparison printed (and its tables in
/// `RUN_DIR/check/`).
pub fn after_run(run_dir: &Path, cfg: &RunConfig) -> Result<()> {
    let model = Model::load(&format!("this run={}", run_dir.display()))?;
    let started = std::time::Instant::now();
    let f = measure(&model, cfg, &run_dir.join("check"))?;
    eprint!("{}", report("this run", &f, &recommended()?));
    tracing::info!("check done in {:.1} s; tables in {}", started.elapsed().as_secs_f64(), run_dir.join("check").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_figures_are_what_the_check_gives_the_recommended_model_today() {
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../results/models/yana"));
        let model = Model::load(&format!("YANA={}", dir.display())).expect("the recommended model");
        let cfg = RunConfig::load(&dir.join("config.toml")).expect("its config");
        let out = std::env::temp_dir().join(format!("yana-check-{}", std::process::id()));
        let f = measure(&model, &cfg, &out).expect("checks");
        let _ = std::fs::remove_dir_all(&out);
        assert_eq!(f, recommended().expect("parses"), "results/models/yana/check.toml is stale: `launcher check --model results/models/yana --write results/models/yana/check.toml`");
        let text = report("this run", &f, &f);
        assert_eq!(text.lines().count(), 7, "{text}");
    }
}
