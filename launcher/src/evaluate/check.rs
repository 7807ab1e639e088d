//! The end-of-run check: a model on a short fixed suite, beside the recommended model's
//! figures on the same episodes (`results/models/yana/check.toml`, built into the binary). A
//! finished `launcher train` run checks its `best/` and prints the comparison; `launcher
//! check --model DIR` does it for any model.
//!
//! The suite: the paper's six scenarios with 2, 3 and 4 robots, [`REPEATS`] seeded repeats
//! each, and the first [`RANDOM_EPISODES`] random test episodes per robot count of the
//! standard suite's two random sets (without, and with machinery and walkers), seed [`SEED`]:
//! about 700 episodes, a minute on two cores. Test episodes: a check, never a choice.
//!
//! Each figure comes with its 95 % interval over the check's episodes (normal approximation,
//! at least the rule of three's where none or all were seen: [`sum_of_means_ci`],
//! [`mean_of_rates_ci`]), and the report says where a model's figure
//! falls against the recommended model's interval: within it, better, or worse.

use super::model::Model;
use super::suite::{Experiment, Part, RandomTests, TEST_MACHINERY, TEST_WALKERS};
use super::stats::{mean_of_rates_ci, sum_of_means_ci};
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
    /// Each figure's 95 % interval over the check's episodes.
    pub interval: Intervals,
}

/// The 95 % intervals (low, high) of [`Figures`], field by field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intervals {
    /// Of [`Figures::paper_collisions`].
    pub paper_collisions: (f64, f64),
    /// Of [`Figures::random_collisions`].
    pub random_collisions: (f64, f64),
    /// Of [`Figures::random_success`].
    pub random_success: (f64, f64),
    /// Of [`Figures::strangers_collisions`].
    pub strangers_collisions: (f64, f64),
    /// Of [`Figures::strangers_success`].
    pub strangers_success: (f64, f64),
}

/// Where a figure falls against a reference interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// In the interval.
    Within,
    /// Outside it, on the good side.
    Better,
    /// Outside it, on the bad side.
    Worse,
}

impl Verdict {
    /// `value` against `interval`, for a figure where lower is better (collisions) or not.
    pub fn of(value: f64, (lo, hi): (f64, f64), lower_is_better: bool) -> Verdict {
        match (value < lo, value > hi) {
            (false, false) => Verdict::Within,
            (below, _) => {
                if below == lower_is_better {
                    Verdict::Better
                } else {
                    Verdict::Worse
                }
            }
        }
    }

    fn word(self) -> &'static str {
        match self {
            Verdict::Within => "within",
            Verdict::Better => "better",
            Verdict::Worse => "worse",
        }
    }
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
    let rows = evaluate(&EvalPlan { models: std::slice::from_ref(model), parts: &parts, repeats: REPEATS, seed: SEED, cfg, out, record: None, only: None, waypoints: None })?;
    let of = |scenario: &'static str| -> Vec<&super::metrics::Summary> { rows.iter().filter(|r| r.scenario == scenario).collect() };
    let paper = rows.iter().filter(|r| r.scenario != "random" && r.scenario != "random-strangers");
    let paper: Vec<&super::metrics::Summary> = paper.collect();
    let sum = |v: &[&super::metrics::Summary]| v.iter().map(|r| r.collisions.0).sum::<f64>();
    let success = |v: &[&super::metrics::Summary]| v.iter().map(|r| r.success_rate).sum::<f64>() / v.len().max(1) as f64;
    let sum_ci = |v: &[&super::metrics::Summary]| sum_of_means_ci(&v.iter().map(|r| (r.collisions.0, r.collisions.1, r.runs)).collect::<Vec<_>>());
    let success_ci = |v: &[&super::metrics::Summary]| mean_of_rates_ci(&v.iter().map(|r| (r.success_rate, r.runs * r.robots)).collect::<Vec<_>>());
    let (random, strangers) = (of("random"), of("random-strangers"));
    Ok(Figures {
        paper_collisions: sum(&paper),
        random_collisions: sum(&random),
        random_success: success(&random),
        strangers_collisions: sum(&strangers),
        strangers_success: success(&strangers),
        interval: Intervals {
            paper_collisions: sum_ci(&paper),
            random_collisions: sum_ci(&random),
            random_success: success_ci(&random),
            strangers_collisions: sum_ci(&strangers),
            strangers_success: success_ci(&strangers),
        },
    })
}

/// The recommended model's committed figures.
pub fn recommended() -> Result<Figures> {
    toml::from_str(RECOMMENDED).context("results/models/yana/check.toml (built in)")
}

/// Each figure of `f` against `reference`'s interval, in [`report`]'s order.
pub fn verdicts(f: &Figures, reference: &Figures) -> [Verdict; 5] {
    let r = &reference.interval;
    [
        Verdict::of(f.paper_collisions, r.paper_collisions, true),
        Verdict::of(f.random_collisions, r.random_collisions, true),
        Verdict::of(f.random_success, r.random_success, false),
        Verdict::of(f.strangers_collisions, r.strangers_collisions, true),
        Verdict::of(f.strangers_success, r.strangers_success, false),
    ]
}

/// The comparison as lines: each figure for `name` beside the recommended model's, with its
/// 95 % interval over the episodes, and where `name`'s figure falls against it.
pub fn report(name: &str, f: &Figures, reference: &Figures) -> String {
    let r = &reference.interval;
    let rows = [
        ("paper's 18 experiments: summed collisions", f.paper_collisions, reference.paper_collisions, r.paper_collisions),
        ("random episodes: summed collisions", f.random_collisions, reference.random_collisions, r.random_collisions),
        ("random episodes: success", f.random_success, reference.random_success, r.random_success),
        ("with machinery and walkers: summed collisions", f.strangers_collisions, reference.strangers_collisions, r.strangers_collisions),
        ("with machinery and walkers: success", f.strangers_success, reference.strangers_success, r.strangers_success),
    ];
    let w = name.len().max(10);
    let mut s = format!(
        "check ({REPEATS} repeats of the paper's 18 experiments, {RANDOM_EPISODES} random test episodes per robot count without and with strangers, seed {SEED}):\n  {:<48} {name:>w$} {:>26}  against it\n",
        "", "recommended [95 % interval]"
    );
    for ((what, mine, theirs, (lo, hi)), verdict) in rows.into_iter().zip(verdicts(f, reference)) {
        let theirs = format!("{theirs:.2} [{lo:.2}, {hi:.2}]");
        s.push_str(&format!("  {what:<48} {mine:>w$.2} {theirs:>26}  {}\n", verdict.word()));
    }
    let worse = verdicts(f, reference).iter().filter(|v| **v == Verdict::Worse).count();
    s.push_str(&match worse {
        0 => format!("  {name}: every figure within the recommended model's interval or better\n"),
        n => format!("  {name}: {n} of 5 figures worse than the recommended model's interval\n"),
    });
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
        assert_eq!(text.lines().count(), 8, "{text}");
        assert!(text.contains("every figure within"), "a model is within its own intervals: {text}");
    }

    fn figures(collisions: f64, success: f64) -> Figures {
        let i = Intervals { paper_collisions: (0.0, 0.1), random_collisions: (0.05, 0.2), random_success: (0.9, 0.98), strangers_collisions: (0.4, 0.7), strangers_success: (0.88, 0.94) };
        Figures { paper_collisions: collisions, random_collisions: collisions, random_success: success, strangers_collisions: collisions, strangers_success: success, interval: i }
    }

    #[test]
    fn a_figure_is_within_better_or_worse_than_the_interval_as_lower_or_higher_is_better() {
        use Verdict::*;
        assert_eq!(Verdict::of(0.5, (0.4, 0.7), true), Within);
        assert_eq!(Verdict::of(0.3, (0.4, 0.7), true), Better);
        assert_eq!(Verdict::of(0.8, (0.4, 0.7), true), Worse);
        assert_eq!(Verdict::of(0.99, (0.88, 0.94), false), Better);
        assert_eq!(Verdict::of(0.80, (0.88, 0.94), false), Worse);
        let reference = figures(0.0, 0.0);
        assert_eq!(verdicts(&figures(0.08, 0.92), &reference), [Within, Within, Within, Better, Within]);
        assert_eq!(verdicts(&figures(0.9, 0.5), &reference), [Worse, Worse, Worse, Worse, Worse]);
        let text = report("this run", &figures(0.9, 0.5), &reference);
        assert!(text.contains("this run: 5 of 5 figures worse"), "{text}");
        assert!(text.contains("0.00 [0.00, 0.10]"), "the reference's interval is printed: {text}");
    }

    #[test]
    fn the_intervals_widen_with_spread_and_shrink_with_episodes() {
        assert_eq!(sum_of_means_ci(&[(0.0, 0.0, 100), (0.0, 0.0, 100)]), (0.0, 0.03), "no collision in 200 episodes: the rule of three");
        let (lo, hi) = sum_of_means_ci(&[(0.3, 0.5, 100), (0.2, 0.4, 100)]);
        assert!(lo < 0.5 && hi > 0.5 && lo > 0.3, "{lo} {hi}");
        let (lo4, hi4) = sum_of_means_ci(&[(0.3, 0.5, 400), (0.2, 0.4, 400)]);
        assert!(((hi4 - lo4) * 2.0 - (hi - lo)).abs() < 0.01, "four times the episodes, about half the width");
        let (lo, hi) = mean_of_rates_ci(&[(0.9, 200), (0.9, 300), (0.9, 400)]);
        assert!(lo < 0.9 && hi > 0.9 && hi - lo < 0.05, "{lo} {hi}");
        assert_eq!(mean_of_rates_ci(&[(1.0, 200)]), (0.985, 1.0), "every robot arrived: the rule of three");
    }
}
