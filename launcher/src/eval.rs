//! `launcher eval`: every scenario × robot count × repeat, every robot driven by a trained
//! model; the paper's metrics (Tables 4–6) as CSV and markdown, and trajectory figures.
//!
//! Metrics of one experiment (method, robots, scenario) over its repeats:
//! - distance: the combined distance travelled by all robots of a run, metres;
//! - steps: the scene steps of a run until its last robot finished (reached its goal or
//!   collided), or the step limit if one was still driving (the paper's "combined number of
//!   steps");
//! - collisions: the robots of a run that collided;
//! - success rate: robots that reached their goal over all robots of all runs;
//!
//! and, for scenes with machinery and walkers (`deploy/scenarios-shared/`):
//! - collisions by kind: per run, the robots that collided with another robot, a machine, a
//!   walker, or a wall or static obstacle;
//! - minimum separation: the smallest gap between a robot's disc and a machine's or walker's
//!   shape over the whole run, metres (the mean over the repeats of each run's minimum);
//! - discomfort: the share of the robots' driving steps spent within 0.5 m (gap between the
//!   discs) of a walker, CrowdNav's measure.
//!
//! Means and (population) standard deviations are over the repeats. `--model ORCA` is the
//! classical baseline (`actor/src/orca.rs`): weight-free, and it sees every agent's true
//! position and velocity, which the policies do not.

use crate::plot::{LineChart, Series, colour};
use crate::suite::Part;
use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use yana_actor::orca::{Controller, Orca};
use yana_actor::policy::Policy;
use yana_actor::sim::{CollisionKind, Ending};
use yana_actor::sim::scenario::Scenario;
use yana_actor::trial::{Perturbation, Trial, run_trial_observed};
use yana_shared::config::RunConfig;
use yana_shared::csv_file;
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;
use yana_shared::rng::{Rng, Stream};

/// How a model drives.
#[derive(Clone, Debug)]
pub enum Method {
    /// A trained actor network.
    Network {
        /// The weights (burnpack bytes).
        weights: Vec<u8>,
        /// The variant.
        net: NetConfig,
    },
    /// The ORCA baseline (weight-free; it sees every agent's true state).
    Orca,
}

/// A method to evaluate: a trained model (actor weights and the network variant) or ORCA.
#[derive(Clone, Debug)]
pub struct Model {
    /// Name in tables and file names.
    pub name: String,
    /// How it drives.
    pub method: Method,
    /// The training run's per-epoch evaluations, when DIR is (or is inside) a run directory.
    pub curve: Option<PathBuf>,
    /// The method this is one seed of (`NAME` of `NAME=DIR` where DIR holds `seed-K/` runs);
    /// its rows are aggregated over the seeds.
    pub group: Option<String>,
}

/// `NAME=DIR` as (NAME, DIR); a bare `DIR` is named after its last component.
fn name_and_dir(spec: &str) -> (String, PathBuf) {
    match spec.split_once('=') {
        Some((n, d)) => (n.to_string(), PathBuf::from(d)),
        None => {
            let d = PathBuf::from(spec);
            (d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| spec.into()), d)
        }
    }
}

/// The name `--model` takes for the ORCA baseline (any case; `NAME=ORCA` renames it).
pub const ORCA: &str = "ORCA";

impl Model {
    /// Reads `NAME=DIR` or `DIR`. DIR holds `actor.bpk` and `model.toml`, or is a run
    /// directory whose `best/` does; `ORCA` (where no such directory exists) is the built-in
    /// baseline.
    pub fn load(spec: &str) -> Result<Self> {
        let (name, dir) = name_and_dir(spec);
        if dir.as_os_str().eq_ignore_ascii_case(ORCA) && !dir.exists() {
            return Ok(Self { name, method: Method::Orca, curve: None, group: None });
        }
        let dir = if dir.join("actor.bpk").exists() { dir } else { dir.join("best") };
        let weights_path = dir.join("actor.bpk");
        let weights = std::fs::read(&weights_path).with_context(|| format!("--model {spec}: cannot read {}", weights_path.display()))?;
        let info_path = dir.join("model.toml");
        let edge_embedder = ModelInfo::load(&info_path).with_context(|| format!("--model {spec}"))?.edge_embedder;
        let curve = [dir.join("eval.csv"), dir.join("..").join("eval.csv")].into_iter().find(|p| p.exists());
        let model = Self::network(name, weights, NetConfig { edge_embedder }).map_err(|e| anyhow!("--model {spec}: {}: {e}", weights_path.display()))?;
        Ok(Self { curve, ..model })
    }

    /// A trained network of `weights` (checked to load), named `name`, with no curve and no
    /// group.
    pub fn network(name: String, weights: Vec<u8>, net: NetConfig) -> Result<Self, yana_actor::policy::LoadError> {
        Policy::new(net).load(1, &weights)?;
        Ok(Self { name, method: Method::Network { weights, net }, curve: None, group: None })
    }

    /// [`Model::load`], or for a DIR of several seeds (`seed-K/` run directories, as
    /// `launcher train --seeds` makes them) one model per seed, each named `NAME/seed-K`
    /// and grouped under `NAME`.
    pub fn load_all(spec: &str) -> Result<Vec<Self>> {
        let (name, dir) = name_and_dir(spec);
        let mut seeds: Vec<(u64, PathBuf)> = std::fs::read_dir(&dir)
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok())
                    .filter_map(|e| Some((e.file_name().to_str()?.strip_prefix("seed-")?.parse::<u64>().ok()?, e.path())))
                    .collect()
            })
            .unwrap_or_default();
        if seeds.is_empty() {
            return Ok(vec![Self::load(spec)?]);
        }
        seeds.sort();
        seeds
            .into_iter()
            .map(|(k, d)| {
                let mut m = Self::load(&format!("{name}/seed-{k}={}", d.display()))?;
                m.group = Some(name.clone());
                Ok(m)
            })
            .collect()
    }

    /// A controller that drives robots of `cfg` the way this model does.
    pub fn controller(&self, cfg: &RunConfig) -> Box<dyn Controller> {
        match &self.method {
            Method::Network { weights, net } => {
                let mut p = Policy::new(*net);
                p.load(1, weights).expect("checked at load");
                Box::new(p)
            }
            Method::Orca => Box::new(Orca::new(&cfg.sim, &cfg.reward)),
        }
    }
}

/// The aggregated metrics of one experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Method (model name).
    pub method: String,
    /// Robots in the experiment.
    pub robots: usize,
    /// Scenario name.
    pub scenario: String,
    /// Repeats.
    pub runs: usize,
    /// Robots that reached their goal / all robots of all runs.
    pub success_rate: f64,
    /// Mean and std of the combined distance.
    pub distance: (f64, f64),
    /// Mean and std of the steps until the last robot finished.
    pub steps: (f64, f64),
    /// Mean and std of the collisions per run.
    pub collisions: (f64, f64),
    /// Mean collisions per run by what was hit, in [`CollisionKind::ALL`] order.
    pub collisions_by_kind: [f64; 4],
    /// Mean over runs of the smallest gap between a robot and a machine or walker, metres
    /// (`None` without them).
    pub min_separation: Option<f64>,
    /// Share of the robots' driving steps within 0.5 m of a walker (`None` without walkers).
    pub discomfort: Option<f64>,
    /// The field's usual navigation metrics (CrowdNav, GA3C-CADRL).
    pub field: FieldMetrics,
    /// For a method trained with several seeds: the means above are over the seeds' means,
    /// and these are their 95 % bootstrap confidence intervals.
    pub seeds: Option<SeedSpread>,
}

/// The navigation metrics the field reports (CrowdNav's success, collision and timeout rates
/// and navigation time; GA3C-CADRL's extra time to goal), over the robots of an experiment's
/// runs. A metric of the arriving robots is `None` where none arrived.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FieldMetrics {
    /// Robots still driving at the step limit / all robots of all runs.
    pub timeout_rate: f64,
    /// Mean time to goal of the robots that arrived, seconds.
    pub nav_time_s: Option<f64>,
    /// Extra time to goal of the robots that arrived: their time minus the straight line from
    /// start to goal at `v_max`, seconds; 50th, 75th and 90th percentiles.
    pub extra_time_s: Option<[f64; 3]>,
    /// Mean path length of the robots that arrived, metres.
    pub path_length_m: Option<f64>,
    /// Mean over runs of the smallest gap between two robots (centre distance minus both
    /// radii) while both drove, metres; `None` with one robot.
    pub min_robot_gap_m: Option<f64>,
}

/// The `q`-quantile of sorted values (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The [`FieldMetrics`] of an experiment's trials, with the simulator's `dt`, `v_max` and
/// robot radius.
pub fn field_metrics(trials: &[Trial], sim: &yana_shared::config::SimConfig) -> FieldMetrics {
    let dist = |a: [f32; 2], b: [f32; 2]| f64::from(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
    let robots: usize = trials.iter().map(|t| t.endings.len()).sum();
    let timeouts = trials.iter().flat_map(|t| &t.endings).filter(|e| **e == Ending::Timeout).count();
    let (mut times, mut extra, mut lengths) = (Vec::new(), Vec::new(), Vec::new());
    for t in trials {
        for (i, e) in t.endings.iter().enumerate() {
            let path = &t.paths[i];
            if *e != Ending::Goal || path.is_empty() {
                continue;
            }
            let time = (path.len() - 1) as f64 * f64::from(sim.dt);
            times.push(time);
            extra.push(time - dist(path[0], t.goals[i]) / f64::from(sim.v_max));
            lengths.push(path.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>());
        }
    }
    extra.sort_by(f64::total_cmp);
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let gaps: Vec<f64> = trials
        .iter()
        .filter(|t| t.paths.len() > 1)
        .map(|t| {
            let steps = t.paths.iter().map(Vec::len).max().unwrap_or(0);
            let mut gap = f64::INFINITY;
            for s in 0..steps {
                for i in 0..t.paths.len() {
                    for j in i + 1..t.paths.len() {
                        if let (Some(a), Some(b)) = (t.paths[i].get(s), t.paths[j].get(s)) {
                            gap = gap.min(dist(*a, *b) - 2.0 * f64::from(sim.robot_radius));
                        }
                    }
                }
            }
            gap
        })
        .filter(|g| g.is_finite())
        .collect();
    FieldMetrics {
        timeout_rate: timeouts as f64 / robots.max(1) as f64,
        nav_time_s: mean(&times),
        extra_time_s: (!extra.is_empty()).then(|| [quantile(&extra, 0.5), quantile(&extra, 0.75), quantile(&extra, 0.9)]),
        path_length_m: mean(&lengths),
        min_robot_gap_m: mean(&gaps),
    }
}

/// How a metric spreads over the seeds of a method: 95 % bootstrap confidence intervals of
/// the mean over seeds ([`bootstrap_ci`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SeedSpread {
    /// Seeds aggregated.
    pub seeds: usize,
    /// Each seed's mean collisions per run, in seed order (sums over experiments take their
    /// intervals from these).
    pub seed_collisions: Vec<f64>,
    /// Interval of the mean collisions per run.
    pub collisions: (f64, f64),
    /// Interval of the success rate.
    pub success_rate: (f64, f64),
}

/// Resamples of [`bootstrap_ci`].
const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The 95 % percentile bootstrap confidence interval of the mean of `values`: the 2.5th and
/// 97.5th percentiles of the means of [`BOOTSTRAP_RESAMPLES`] resamples with replacement,
/// drawn from a fixed seed (the same values give the same interval).
pub fn bootstrap_ci(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = Rng::new(0x5eed_c1);
    let n = values.len();
    let mut means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES).map(|_| (0..n).map(|_| values[rng.below(n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((BOOTSTRAP_RESAMPLES - 1) as f64 * q).round() as usize];
    (at(0.025), at(0.975))
}

/// One row per (method, robots, scenario) of the seeds of each group: means over the seeds'
/// rows, standard deviations over them, and the bootstrap intervals.
pub fn aggregate_seeds(group: &str, per_seed: &[&Summary]) -> Summary {
    let mean = |f: &dyn Fn(&Summary) -> f64| mean_std(&per_seed.iter().map(|s| f(s)).collect::<Vec<_>>());
    let first = per_seed[0];
    let opt_mean = |f: &dyn Fn(&Summary) -> Option<f64>| {
        let v: Vec<f64> = per_seed.iter().filter_map(|s| f(s)).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    Summary {
        method: group.to_string(),
        robots: first.robots,
        scenario: first.scenario.clone(),
        runs: per_seed.iter().map(|s| s.runs).sum(),
        success_rate: mean(&|s| s.success_rate).0,
        distance: mean(&|s| s.distance.0),
        steps: mean(&|s| s.steps.0),
        collisions: mean(&|s| s.collisions.0),
        collisions_by_kind: std::array::from_fn(|k| mean(&|s| s.collisions_by_kind[k]).0),
        min_separation: opt_mean(&|s| s.min_separation),
        discomfort: opt_mean(&|s| s.discomfort),
        field: FieldMetrics {
            timeout_rate: mean(&|s| s.field.timeout_rate).0,
            nav_time_s: opt_mean(&|s| s.field.nav_time_s),
            extra_time_s: (0..3).map(|q| opt_mean(&|s| s.field.extra_time_s.map(|e| e[q]))).collect::<Option<Vec<f64>>>().map(|v| [v[0], v[1], v[2]]),
            path_length_m: opt_mean(&|s| s.field.path_length_m),
            min_robot_gap_m: opt_mean(&|s| s.field.min_robot_gap_m),
        },
        seeds: Some(SeedSpread {
            seeds: per_seed.len(),
            seed_collisions: per_seed.iter().map(|s| s.collisions.0).collect(),
            collisions: bootstrap_ci(&per_seed.iter().map(|s| s.collisions.0).collect::<Vec<_>>()),
            success_rate: bootstrap_ci(&per_seed.iter().map(|s| s.success_rate).collect::<Vec<_>>()),
        }),
    }
}

/// A model name as it appears in file names: letters, digits, `-` and `_` kept, the rest `_`.
pub fn file_safe(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// The metrics of a set of trials of one experiment.
pub fn summarise(method: &str, robots: usize, scenario: &str, trials: &[Trial], sim: &yana_shared::config::SimConfig) -> Summary {
    let col = |f: &dyn Fn(&Trial) -> f64| mean_std(&trials.iter().map(f).collect::<Vec<_>>());
    let robot_runs: usize = trials.iter().map(|t| t.endings.len()).sum();
    Summary {
        method: method.into(),
        robots,
        scenario: scenario.into(),
        runs: trials.len(),
        success_rate: trials.iter().map(|t| t.reached as f64).sum::<f64>() / robot_runs.max(1) as f64,
        distance: col(&|t| t.distance as f64),
        steps: col(&|t| t.steps as f64),
        collisions: col(&|t| t.collisions as f64),
        collisions_by_kind: CollisionKind::ALL.map(|k| col(&|t| t.collided_with.iter().filter(|c| **c == Some(k)).count() as f64).0),
        min_separation: trials.iter().any(|t| !t.stranger_paths.is_empty()).then(|| {
            col(&|t| t.min_stranger_gap.iter().copied().fold(f32::INFINITY, f32::min).min(1e3) as f64).0
        }),
        discomfort: trials.iter().any(|t| t.stranger_paths.iter().any(|p| !p.machinery)).then(|| {
            let (steps, near) = trials.iter().flat_map(|t| &t.near_walker).fold((0u64, 0u64), |(s, n), &(a, b)| (s + u64::from(a), n + u64::from(b)));
            near as f64 / steps.max(1) as f64
        }),
        field: field_metrics(trials, sim),
        seeds: None,
    }
}

/// The columns of `results/eval.csv` (and `eval_seeds.csv`).
pub const EVAL_CSV_HEADER: [&str; 29] = [
    "method", "robots", "scenario", "runs", "success_rate", "mean_distance", "std_distance", "mean_steps", "std_steps", "mean_collisions", "std_collisions",
    "collisions_robot", "collisions_machinery", "collisions_walker", "collisions_static", "min_separation", "discomfort", "seeds", "collisions_ci_lo",
    "collisions_ci_hi", "success_ci_lo", "success_ci_hi", "timeout_rate", "nav_time_s", "extra_time_p50_s", "extra_time_p75_s", "extra_time_p90_s",
    "path_length_m", "min_robot_gap_m",
];

/// The CSV of summaries (the columns of `results/eval.csv`), fields quoted where needed.
pub fn to_csv(rows: &[Summary]) -> String {
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
    csv_file::to_string(
        &EVAL_CSV_HEADER,
        rows.iter().map(|r| {
            let k = r.collisions_by_kind;
            let mut f = vec![
                r.method.clone(),
                r.robots.to_string(),
                r.scenario.clone(),
                r.runs.to_string(),
                format!("{:.4}", r.success_rate),
                format!("{:.3}", r.distance.0),
                format!("{:.3}", r.distance.1),
                format!("{:.2}", r.steps.0),
                format!("{:.3}", r.steps.1),
                format!("{:.3}", r.collisions.0),
                format!("{:.3}", r.collisions.1),
            ];
            f.extend(k.iter().map(|v| format!("{v:.3}")));
            f.extend([opt(r.min_separation), opt(r.discomfort)]);
            match &r.seeds {
                Some(s) => f.extend([s.seeds.to_string(), format!("{:.4}", s.collisions.0), format!("{:.4}", s.collisions.1), format!("{:.4}", s.success_rate.0), format!("{:.4}", s.success_rate.1)]),
                None => f.extend(std::iter::repeat_n(String::new(), 5)),
            }
            let m = r.field;
            f.push(format!("{:.4}", m.timeout_rate));
            f.push(opt(m.nav_time_s));
            f.extend((0..3).map(|q| opt(m.extra_time_s.map(|e| e[q]))));
            f.extend([opt(m.path_length_m), opt(m.min_robot_gap_m)]);
            f
        }),
    )
}

/// Markdown tables in the paper's layout: one table per robot count, a block of method rows
/// per experiment.
pub fn to_markdown(rows: &[Summary], scenarios: &[String]) -> String {
    let mut robots: Vec<usize> = rows.iter().map(|r| r.robots).collect();
    robots.sort_unstable();
    robots.dedup();
    let mut s = String::new();
    for k in robots {
        s += &format!("\n### Experiments with {k} robots\n\n| Method | Av. Distance | Std. Distance | Av. Steps | Std. Steps | Av. Collisions | Std. Collisions | Success |\n|---|---|---|---|---|---|---|---|\n");
        for (i, sc) in scenarios.iter().enumerate() {
            s += &format!("| **Exp. {}: {sc}** | | | | | | | |\n", i + 1);
            for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                let (collisions, success) = match &r.seeds {
                    Some(sp) => (
                        format!("{:.3} [{:.2}, {:.2}]", r.collisions.0, sp.collisions.0, sp.collisions.1),
                        format!("{:.2} [{:.2}, {:.2}]", r.success_rate, sp.success_rate.0, sp.success_rate.1),
                    ),
                    None => (format!("{:.3}", r.collisions.0), format!("{:.2}", r.success_rate)),
                };
                let method = r.seeds.as_ref().map_or(r.method.clone(), |sp| format!("{} ({} seed{})", r.method, sp.seeds, if sp.seeds == 1 { "" } else { "s" }));
                s += &format!(
                    "| {method} | {:.3} | {:.3} | {:.2} | {:.3} | {collisions} | {:.3} | {success} |\n",
                    r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.1
                );
            }
        }
        let of_k: Vec<&Summary> = rows.iter().filter(|r| r.robots == k).collect();
        let total = collision_sums(&of_k);
        s += &format!("\nSum of mean collisions over the experiments: {}.\n", total.join(", "));
        s += &format!(
            "\n#### {k} robots: the field's metrics\n\nRates over all robots of all runs; times and path lengths of the robots that arrived; extra time = time to goal minus the straight line at v_max (50th / 75th / 90th percentiles); robot gap = the smallest distance between two robots' discs in a run, mean over runs.\n\n| Method | Experiment | Success | Collision | Timeout | Nav. time (s) | Extra time (s) | Path (m) | Robot gap (m) |\n|---|---|---|---|---|---|---|---|---|\n"
        );
        for sc in scenarios {
            for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                let m = r.field;
                let opt = |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
                let collision_rate = r.collisions.0 / r.robots.max(1) as f64;
                let extra = m.extra_time_s.map(|e| format!("{:.1} / {:.1} / {:.1}", e[0], e[1], e[2])).unwrap_or_else(|| "-".into());
                s += &format!(
                    "| {} | {sc} | {:.2} | {:.2} | {:.2} | {} | {extra} | {} | {} |\n",
                    r.method, r.success_rate, collision_rate, m.timeout_rate, opt(m.nav_time_s, 1), opt(m.path_length_m, 2), opt(m.min_robot_gap_m, 2)
                );
            }
        }
        if rows.iter().any(|r| r.robots == k && r.min_separation.is_some()) {
            s += &format!("\n#### {k} robots among machinery and walkers\n\n| Method | Experiment | Collisions: robot | machinery | walker | static | Min. separation (m) | Discomfort |\n|---|---|---|---|---|---|---|---|\n");
            for sc in scenarios {
                for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                    let c = r.collisions_by_kind;
                    let opt = |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
                    s += &format!("| {} | {sc} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |\n", r.method, c[0], c[1], c[2], c[3], opt(r.min_separation, 2), opt(r.discomfort, 3));
                }
            }
        }
    }
    if rows.iter().any(|r| r.method.eq_ignore_ascii_case(ORCA)) {
        s += "\nORCA is the classical baseline: it sees the true position and velocity of every agent and the exact obstacles; the networks see their lidar and the edges.\n";
    }
    s
}

/// Each method's sum of mean collisions over `rows` (in first-appearance order), as `NAME
/// SUM`, or for a method of several seeds `NAME SUM [LO, HI]`: the 95 % bootstrap interval of
/// the seeds' own sums.
pub fn collision_sums(rows: &[&Summary]) -> Vec<String> {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    methods
        .into_iter()
        .map(|m| {
            let of: Vec<&&Summary> = rows.iter().filter(|r| r.method == m).collect();
            let sum: f64 = of.iter().map(|r| r.collisions.0).sum();
            // Each seed's own sum, where every row has the same seeds.
            let seeds: Option<Vec<&[f64]>> = of.iter().map(|r| r.seeds.as_ref().map(|sp| sp.seed_collisions.as_slice())).collect();
            let per_seed = seeds
                .filter(|v| v.iter().all(|c| c.len() == v[0].len()))
                .map(|v| (0..v[0].len()).map(|k| v.iter().map(|c| c[k]).sum::<f64>()).collect::<Vec<f64>>());
            match per_seed {
                Some(v) if v.len() > 1 => {
                    let (lo, hi) = bootstrap_ci(&v);
                    format!("{m} {sum:.2} [{lo:.2}, {hi:.2}]")
                }
                _ => format!("{m} {sum:.2}"),
            }
        })
        .collect()
}

/// Options of one evaluation.
pub struct EvalPlan<'a> {
    /// Models to compare.
    pub models: &'a [Model],
    /// What to run: experiments and their robot counts ([`Part::of_scenarios`] for one list
    /// of scenarios, [`crate::suite::standard`] for `--suite standard`).
    pub parts: &'a [Part],
    /// Repeats per scenario experiment (a random test set has its own count).
    pub repeats: usize,
    /// Seed of the perturbations and of the random test episodes.
    pub seed: u64,
    /// The world the trials run in (`[sim]`'s physics and step limit, `[reward]`'s
    /// thresholds); its training fields change nothing here.
    pub cfg: &'a RunConfig,
    /// Output directory.
    pub out: &'a Path,
    /// Where to write every trial as a Rerun recording
    /// (`DIR/<model>/<scenario>_<k>robots_r<repeat>.rrd`), and how to draw it; none if `None`.
    pub record: Option<(&'a Path, crate::record::SceneStyle)>,
}

/// Runs every experiment (in parallel over runs) and writes `eval.csv`, `eval.md` and a
/// trajectory figure per method, part and robot count into `plan.out`.
pub fn evaluate(plan: &EvalPlan) -> Result<Vec<Summary>> {
    std::fs::create_dir_all(plan.out).with_context(|| format!("cannot create {}", plan.out.display()))?;
    let mut rows = Vec::new();
    // Experiment indices run on across parts: each trial's seed stream is its own.
    let mut first = 0;
    for part in plan.parts {
        for model in plan.models {
            for &k in &part.robots {
                rows.extend(evaluate_part(plan, part, first, model, k)?);
            }
        }
        first += part.experiments.len();
    }
    learning_curves(plan.models, plan.out)?;
    let rows = with_seeds_aggregated(plan.models, rows, plan.out)?;
    let csv = plan.out.join("eval.csv");
    yana_shared::run::write_atomic(&csv, to_csv(&rows).as_bytes()).with_context(|| format!("cannot write {}", csv.display()))?;
    let md = plan.out.join("eval.md");
    yana_shared::run::write_atomic(&md, parts_markdown(&rows, plan.parts).as_bytes()).with_context(|| format!("cannot write {}", md.display()))?;
    Ok(rows)
}

/// The tables of `eval.md`: [`to_markdown`] of each part's rows (under the part's title when
/// there are several parts).
pub fn parts_markdown(rows: &[Summary], parts: &[Part]) -> String {
    let mut s = String::new();
    for part in parts {
        let names: Vec<String> = part.experiments.iter().map(|e| e.name().to_string()).collect();
        let of: Vec<Summary> = rows.iter().filter(|r| names.contains(&r.scenario) && part.robots.contains(&r.robots)).cloned().collect();
        if parts.len() > 1 {
            s += &format!("\n## {}\n", part.title);
        }
        s += &to_markdown(&of, &names);
        if part.robots.len() > 1 {
            let all: Vec<&Summary> = of.iter().collect();
            let mut experiments: Vec<(&str, usize)> = of.iter().map(|r| (r.scenario.as_str(), r.robots)).collect();
            experiments.sort_unstable();
            experiments.dedup();
            s += &format!("\nSum of mean collisions over all {} experiments of this part: {}.\n", experiments.len(), collision_sums(&all).join(", "));
        }
    }
    s
}

/// One model's rows of one part with `k` robots, and its trajectory figure (the first repeat
/// of each experiment); `first` is the index of the part's first experiment in the plan.
fn evaluate_part(plan: &EvalPlan, part: &Part, first: usize, model: &Model, k: usize) -> Result<Vec<Summary>> {
    let jobs: Vec<(usize, usize)> = part.experiments.iter().enumerate().flat_map(|(e, x)| (0..x.repeats(plan.repeats)).map(move |r| (e, r))).collect();
    let record_dir = match plan.record {
        Some((dir, _)) => {
            let d = dir.join(file_safe(&model.name));
            std::fs::create_dir_all(&d).with_context(|| format!("--record: cannot create {}", d.display()))?;
            Some(d)
        }
        None => None,
    };
    let trials: Vec<(usize, Trial)> = jobs
        .par_iter()
        .map_init(
            || model.controller(plan.cfg),
            |controller, &(e, r)| -> Result<(usize, Trial)> {
                let x = &part.experiments[e];
                let sc = x.scene(k, r, plan.seed).with_context(|| format!("{}: episode {r} with {k} robots", x.name()))?;
                let seed = Rng::of(plan.seed, Stream::Trial { scenario: (first + e) as u32, robots: k as u32, repeat: r as u32 }).next_u64();
                let mut recorder = match (&record_dir, plan.record) {
                    (Some(d), Some((_, style))) => Some(crate::record::RrdRecorder::one(d.join(format!("{}_{k}robots_r{r:02}.rrd", file_safe(x.name()))), style)?),
                    _ => None,
                };
                let observer = recorder.as_mut().map(|r| r as &mut dyn yana_actor::observer::SceneObserver);
                let trial = run_trial_observed(controller.as_mut(), plan.cfg, &sc.layout(k), seed, &Perturbation::default(), observer);
                if let Some(rec) = recorder {
                    rec.finish()?;
                }
                Ok((e, trial))
            },
        )
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (e, x) in part.experiments.iter().enumerate() {
        let of: Vec<Trial> = trials.iter().filter(|(i, _)| *i == e).map(|(_, t)| t.clone()).collect();
        rows.push(summarise(&model.name, x.robots(k), x.name(), &of, &plan.cfg.sim));
        panels.push((x.scene(k, 0, plan.seed)?.into_owned(), of[0].clone()));
    }
    let tag = part.name.as_ref().map(|n| format!("{n}_")).unwrap_or_default();
    let fig = plan.out.join(format!("trajectories_{}_{tag}{k}robots.png", file_safe(&model.name)));
    let title = format!("{}: {k} robots, first repeat of each experiment", model.name);
    let panels: Vec<(&Scenario, &Trial)> = panels.iter().map(|(s, t)| (s, t)).collect();
    crate::plot::trajectory_figure(&fig, &title, plan.cfg.sim.robot_radius, &panels)?;
    Ok(rows)
}

/// Replaces the rows of models trained with several seeds by one aggregate per group, robot
/// count and scenario ([`aggregate_seeds`]), in model order; the per-seed rows go to
/// `eval_seeds.csv` in `out`.
fn with_seeds_aggregated(models: &[Model], rows: Vec<Summary>, out: &Path) -> Result<Vec<Summary>> {
    let group_of = |method: &str| models.iter().find(|m| m.name == method).and_then(|m| m.group.clone());
    if rows.iter().all(|r| group_of(&r.method).is_none()) {
        return Ok(rows);
    }
    let per_seed: Vec<&Summary> = rows.iter().filter(|r| group_of(&r.method).is_some()).collect();
    let path = out.join("eval_seeds.csv");
    yana_shared::run::write_atomic(&path, to_csv(&per_seed.iter().map(|r| (*r).clone()).collect::<Vec<_>>()).as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
    let mut result = Vec::new();
    let mut done = std::collections::HashSet::new();
    for r in &rows {
        match group_of(&r.method) {
            None => result.push(r.clone()),
            Some(g) => {
                if done.insert((g.clone(), r.robots, r.scenario.clone())) {
                    let same: Vec<&Summary> = per_seed.iter().copied().filter(|s| group_of(&s.method).as_ref() == Some(&g) && s.robots == r.robots && s.scenario == r.scenario).collect();
                    result.push(aggregate_seeds(&g, &same));
                }
            }
        }
    }
    Ok(result)
}

/// One training run's per-epoch evaluation (its `eval.csv`): (epoch, success rate, collision
/// rate) of each row.
fn read_curve(path: &Path) -> Result<Vec<(f64, f64, f64)>> {
    let t = csv_file::read(path)?;
    let (e, s, c) = (t.column("epoch")?, t.column("success_rate")?, t.column("collision_rate")?);
    Ok(t.rows
        .iter()
        .filter_map(|f| {
            let get = |k: usize| csv_file::CsvTable::field(f, k).parse::<f64>().ok();
            Some((get(e)?, get(s)?, get(c)?))
        })
        .collect())
}

/// The mean over several seeds' curves at each x that every one of them has, and the band
/// from their least to their greatest value there.
pub fn mean_and_band(curves: &[Vec<(f64, f64)>]) -> (Vec<(f64, f64)>, Vec<(f64, f64, f64)>) {
    let Some(first) = curves.first() else { return (Vec::new(), Vec::new()) };
    let mut mean = Vec::new();
    let mut band = Vec::new();
    for &(x, _) in first {
        let ys: Vec<f64> = curves.iter().filter_map(|c| c.iter().find(|p| p.0 == x).map(|p| p.1)).collect();
        if ys.len() == curves.len() {
            mean.push((x, ys.iter().sum::<f64>() / ys.len() as f64));
            band.push((x, ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
        }
    }
    (mean, band)
}

/// Learning curves of the models that came from run directories: `learning_success.png` and
/// `learning_collisions.png`, the rate of each epoch's seeded evaluation, one line per model
/// in model order (colours in [`crate::plot::COLOURS`] order); the seeds of a method trained
/// with several (models with a `group`) as one line, their mean, over a band from their
/// least to their greatest rate (epochs that every seed evaluated).
pub fn learning_curves(models: &[Model], out: &Path) -> Result<()> {
    // (legend name, group, one curve per seed)
    let mut lines: Vec<(String, Option<&str>, Vec<Vec<(f64, f64, f64)>>)> = Vec::new();
    for m in models {
        let Some(path) = &m.curve else { continue };
        let curve = read_curve(path)?;
        match m.group.as_deref() {
            Some(g) => match lines.iter_mut().find(|l| l.1 == Some(g)) {
                Some(l) => l.2.push(curve),
                None => lines.push((g.to_string(), Some(g), vec![curve])),
            },
            None => lines.push((m.name.clone(), None, vec![curve])),
        }
    }
    if lines.is_empty() {
        return Ok(());
    }
    let charts = [
        ("learning_success.png", "Success rate of the evaluation after each training epoch", "success rate (robots at their goal / robots)"),
        ("learning_collisions.png", "Collision rate of the evaluation after each training epoch", "collision rate (robots that collided / robots)"),
    ];
    for (metric, (file, title, y_label)) in charts.into_iter().enumerate() {
        let series = lines
            .iter()
            .enumerate()
            .map(|(i, (name, group, curves))| {
                let pick: Vec<Vec<(f64, f64)>> = curves.iter().map(|c| c.iter().map(|p| (p.0, if metric == 0 { p.1 } else { p.2 })).collect()).collect();
                let (points, band) = mean_and_band(&pick);
                let markers = points.len() < 2;
                match group {
                    Some(_) if curves.len() > 1 => Series { band, markers, ..Series::line(format!("{name}: mean of {} seeds, band min–max", curves.len()), colour(i), points) },
                    _ => Series { markers, ..Series::line(name.clone(), colour(i), points) },
                }
            })
            .collect();
        let chart = LineChart { title: title.into(), x_label: "training epoch".into(), y_label: y_label.into(), x_range: None, y_range: (0.0, 1.0), x_ticks: 14, series };
        crate::plot::line_chart(&out.join(file), &chart)?;
    }
    Ok(())
}

/// The paper's six test scenarios (Section 5, Fig. 3), built into the binary so that an
/// installed `launcher eval` needs no checkout: the files of `deploy/scenarios/`, in order.
pub const PAPER_SCENARIOS: [(&str, &str); 6] = [
    ("1-diagonal-swap.toml", include_str!("../../deploy/scenarios/1-diagonal-swap.toml")),
    ("2-head-on.toml", include_str!("../../deploy/scenarios/2-head-on.toml")),
    ("3-crossing.toml", include_str!("../../deploy/scenarios/3-crossing.toml")),
    ("4-yield.toml", include_str!("../../deploy/scenarios/4-yield.toml")),
    ("5-converge.toml", include_str!("../../deploy/scenarios/5-converge.toml")),
    ("6-parallel-lanes.toml", include_str!("../../deploy/scenarios/6-parallel-lanes.toml")),
];

/// Scenario files compiled into the binary, `(file name, text)`, parsed in order.
pub fn built_in_scenarios(files: &[(&str, &str)], cfg: &RunConfig) -> Result<Vec<Scenario>> {
    files.iter().map(|(name, text)| Ok(Scenario::parse(text, &format!("the built-in scenario {name}"), &cfg.sim, &cfg.reward)?)).collect()
}

/// The scenarios of `--scenarios DIR` (its `*.toml` files in file-name order), or without
/// it the paper's six built in ([`PAPER_SCENARIOS`]).
pub fn load_scenarios(dir: Option<&Path>, cfg: &RunConfig) -> Result<Vec<Scenario>> {
    let Some(dir) = dir else {
        return built_in_scenarios(&PAPER_SCENARIOS, cfg);
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("--scenarios {}: cannot read the directory", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("--scenarios {}: no .toml scenario files there", dir.display());
    }
    files.iter().map(|f| Ok(Scenario::load(f, &cfg.sim, &cfg.reward)?)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use yana_actor::sim::Ending;
    use yana_shared::config::SimConfig;

    fn trial(distance: f32, steps: u32, endings: Vec<Ending>) -> Trial {
        let n = endings.len();
        Trial {
            paths: vec![vec![[0.0, 0.0]]; n],
            goals: vec![[1.0, 1.0]; n],
            collisions: endings.iter().filter(|e| **e == Ending::Collision).count() as u32,
            reached: endings.iter().filter(|e| **e == Ending::Goal).count() as u32,
            collided_with: endings.iter().map(|e| (*e == Ending::Collision).then_some(CollisionKind::Robot)).collect(),
            min_stranger_gap: vec![f32::INFINITY; n],
            near_walker: vec![(steps, 0); n],
            stranger_paths: vec![],
            endings,
            distance,
            steps,
        }
    }

    #[test]
    fn metrics_of_shared_spaces_count_collisions_by_kind_separation_and_discomfort() {
        use yana_actor::trial::StrangerPath;
        let walker = StrangerPath { machinery: false, radius: 0.25, points: vec![[0.0, 0.0]] };
        let mut a = trial(5.0, 100, vec![Ending::Collision, Ending::Goal]);
        (a.collided_with[0], a.min_stranger_gap, a.near_walker) = (Some(CollisionKind::Walker), vec![-0.01, 0.8], vec![(50, 10), (100, 0)]);
        a.stranger_paths = vec![walker.clone()];
        let mut b = trial(5.0, 100, vec![Ending::Collision, Ending::Collision]);
        b.collided_with = vec![Some(CollisionKind::Machinery), Some(CollisionKind::Static)];
        (b.min_stranger_gap, b.near_walker) = (vec![0.3, 0.4], vec![(40, 5), (10, 0)]);
        b.stranger_paths = vec![walker];
        let s = summarise("ORCA", 2, "crowd", &[a, b], &SimConfig::default());
        assert_eq!(s.collisions_by_kind, [0.0, 0.5, 0.5, 0.5]);
        assert!((s.min_separation.expect("strangers") - (-0.01 + 0.3) / 2.0).abs() < 1e-6);
        assert!((s.discomfort.expect("walkers") - 15.0 / 200.0).abs() < 1e-12);
        let md = to_markdown(&[s.clone()], &["crowd".into()]);
        assert!(md.contains("among machinery and walkers") && md.contains("| ORCA | crowd | 0.00 | 0.50 | 0.50 | 0.50 | 0.15 | 0.075 |"), "{md}");
        assert!(md.contains("ORCA is the classical baseline"));
        let row = to_csv(&[s]).lines().nth(1).expect("row").to_string();
        let at = row.find(",0.000,0.500,0.500,0.500,0.1450,0.0750,,,,,").expect("the shared-space columns, then no seeds");
        assert_eq!(row[at..].split(',').count(), 1 + 6 + 5 + 7, "then the 7 field metrics: {row}");
    }

    #[test]
    fn the_shared_space_scenarios_load_and_orca_gets_through_them() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios-shared");
        let cfg = RunConfig::default();
        let scenarios = load_scenarios(Some(&dir), &cfg).expect("deploy/scenarios-shared");
        assert!(scenarios.len() >= 6);
        assert!(scenarios.iter().all(|s| !s.machinery.is_empty() || !s.walkers.is_empty()), "every one shares the room");
        assert!(scenarios.iter().any(|s| !s.machinery.is_empty() && !s.walkers.is_empty()), "one has both");
        let cfg_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/configs/yana-shared.toml");
        let shared = RunConfig::load(&cfg_path).expect("yana-shared.toml");
        assert!(shared.strangers.any());
        let out = std::env::temp_dir().join(format!("yana-eval-shared-{}", std::process::id()));
        let orca = Model::load("ORCA").expect("built in");
        let parts = [Part::of_scenarios(scenarios.clone(), &[2])];
        let rows = evaluate(&EvalPlan { models: &[orca], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None }).expect("evaluates");
        assert_eq!(rows.len(), scenarios.len());
        assert!(rows.iter().all(|r| r.min_separation.is_some()));
        let success = rows.iter().map(|r| r.success_rate).sum::<f64>() / rows.len() as f64;
        assert!(success > 0.7, "ORCA gets most robots through: {success}");
        assert!(out.join("trajectories_ORCA_2robots.png").exists());
        std::fs::remove_dir_all(&out).expect("clean up");
    }

    #[test]
    fn seeds_aggregate_to_means_with_bootstrap_intervals() {
        assert_eq!(bootstrap_ci(&[0.5, 0.5, 0.5]), (0.5, 0.5));
        let (lo, hi) = bootstrap_ci(&[0.0, 0.1, 0.2, 0.3]);
        assert!(lo >= 0.0 && lo < 0.1 && hi > 0.2 && hi <= 0.3, "[{lo}, {hi}]");
        assert_eq!(bootstrap_ci(&[0.0, 0.1, 0.2, 0.3]), (lo, hi), "seeded: the same values, the same interval");
        let seed = |c: f32| summarise("YANA/seed-1", 2, "head-on", &[trial(1.0, 10, vec![Ending::Goal, if c > 0.0 { Ending::Collision } else { Ending::Goal }])], &SimConfig::default());
        let (a, b, c) = (seed(0.0), seed(1.0), seed(0.0));
        let agg = aggregate_seeds("YANA", &[&a, &b, &c]);
        assert_eq!((agg.method.as_str(), agg.runs), ("YANA", 3));
        assert!((agg.collisions.0 - 1.0 / 3.0).abs() < 1e-12);
        let sp = agg.seeds.clone().expect("spread");
        assert_eq!(sp.seeds, 3);
        assert_eq!(sp.seed_collisions, vec![0.0, 1.0, 0.0]);
        // A sum over experiments takes its interval from each seed's own sum: seeds 1 and 3
        // collide in a second experiment, seed 2 does not (sums 1, 1, 1: no spread at all).
        let other = |c: f32| summarise("YANA/seed-1", 2, "yield", &[trial(1.0, 10, vec![Ending::Goal, if c > 0.0 { Ending::Collision } else { Ending::Goal }])], &SimConfig::default());
        let agg2 = aggregate_seeds("YANA", &[&other(1.0), &other(0.0), &other(1.0)]);
        assert_eq!(collision_sums(&[&agg, &agg2]), vec!["YANA 1.00 [1.00, 1.00]".to_string()]);
        assert_eq!(collision_sums(&[&a]), vec!["YANA/seed-1 0.00".to_string()], "one run: no interval");
        assert!(sp.collisions.0 == 0.0 && sp.collisions.1 == 1.0, "{:?}", sp.collisions);
        let md = to_markdown(&[agg.clone()], &["head-on".into()]);
        assert!(md.contains("| YANA (3 seeds) |") && md.contains("0.333 [0.00, 1.00]"), "{md}");
        assert!(to_csv(&[agg]).lines().nth(1).expect("row").contains(",3,0.0000,1.0000,0.5000,1.0000,"));
    }

    #[test]
    fn a_suite_runs_its_parts_with_their_robot_counts_and_random_episodes() {
        use crate::suite::{Experiment, standard};
        let mut cfg = RunConfig::default();
        cfg.sim.max_episode_steps = 150;
        let mut parts = standard(&cfg).expect("the standard suite");
        // A small copy of it: two paper scenarios, both crossings, 6 random episodes a set.
        parts[0].experiments.truncate(2);
        parts[0].robots = vec![2];
        parts[1].robots = vec![4];
        for x in &mut parts[2].experiments {
            if let Experiment::Random(r) = x {
                r.episodes = 6;
            }
        }
        parts[2].robots = vec![3];
        let out = std::env::temp_dir().join(format!("yana-eval-suite-{}", std::process::id()));
        let orca = Model::load("ORCA").expect("built in");
        let rows = evaluate(&EvalPlan { models: &[orca], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None }).expect("evaluates");
        let got: Vec<(&str, usize, usize)> = rows.iter().map(|r| (r.scenario.as_str(), r.robots, r.runs)).collect();
        let paper: Vec<&str> = parts[0].experiments.iter().map(Experiment::name).collect();
        assert_eq!(
            got,
            vec![(paper[0], 2, 2), (paper[1], 2, 2), ("circle-crossing", 4, 2), ("square-crossing", 4, 2), ("random", 3, 6), ("random-strangers", 3, 6)]
        );
        let strangers = &rows[5];
        assert!(strangers.min_separation.is_some() && strangers.discomfort.is_some(), "the set with strangers has them");
        assert!(rows[4].min_separation.is_none(), "the plain set has none");
        let md = std::fs::read_to_string(out.join("eval.md")).expect("eval.md");
        for title in parts.iter().map(|p| &p.title) {
            assert!(md.contains(&format!("## {title}")), "{title} in eval.md");
        }
        assert!(md.contains("random-strangers"));
        for f in ["trajectories_ORCA_paper_2robots.png", "trajectories_ORCA_crossing_4robots.png", "trajectories_ORCA_random_3robots.png"] {
            assert!(out.join(f).exists(), "{f}");
        }
        // The same seed gives the same table.
        let again = evaluate(&EvalPlan { models: &[Model::load("ORCA").expect("built in")], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None }).expect("evaluates");
        assert_eq!(rows, again);
        std::fs::remove_dir_all(&out).expect("clean up");
    }

    #[test]
    fn a_directory_of_seeds_loads_as_one_model_per_seed() {
        let dir = std::env::temp_dir().join(format!("yana-eval-seeds-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let net = NetConfig { edge_embedder: true };
        for k in [3, 1] {
            let best = dir.join(format!("seed-{k}")).join("best");
            std::fs::create_dir_all(&best).expect("dir");
            std::fs::write(best.join("actor.bpk"), net.init_actor(&burn::tensor::Device::flex()).to_bytes().expect("bytes")).expect("weights");
            ModelInfo { edge_embedder: true, ..Default::default() }.save(&best.join("model.toml"), "test").expect("info");
        }
        let models = Model::load_all(&format!("YANA={}", dir.display())).expect("seeds");
        let names: Vec<_> = models.iter().map(|m| (m.name.as_str(), m.group.as_deref())).collect();
        assert_eq!(names, vec![("YANA/seed-1", Some("YANA")), ("YANA/seed-3", Some("YANA"))]);
        assert_eq!(Model::load_all("ORCA").expect("one").len(), 1);
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn the_standard_crossing_scenarios_load_with_eight_robots() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios-standard");
        let scenarios = load_scenarios(Some(&dir), &RunConfig::default()).expect("deploy/scenarios-standard");
        let names: Vec<&str> = scenarios.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, vec!["circle-crossing", "square-crossing"]);
        assert!(scenarios.iter().all(|s| s.robots.len() == 8));
    }

    #[test]
    fn field_metrics_of_hand_built_trials() {
        let sim = SimConfig::default();
        // Robot 0 drives 2 m straight to a goal 2 m away in 50 steps (5 s; 4 s at 0.5 m/s);
        // robot 1 times out, passing robot 0 at 1 m (0.6 m between their discs).
        let mut t = trial(3.0, 50, vec![Ending::Goal, Ending::Timeout]);
        t.paths[0] = (0..=50).map(|i| [i as f32 * 0.04, 0.0]).collect();
        t.goals[0] = [2.0, 0.0];
        t.paths[1] = (0..=60).map(|i| [1.0, 1.0 - i as f32 * 0.0]).collect();
        let m = field_metrics(&[t], &sim);
        assert!((m.timeout_rate - 0.5).abs() < 1e-12);
        assert!((m.nav_time_s.expect("one arrived") - 5.0).abs() < 1e-4, "{m:?}");
        let e = m.extra_time_s.expect("one arrived");
        assert!(e.iter().all(|x| (x - 1.0).abs() < 1e-4), "{e:?}");
        assert!((m.path_length_m.expect("one arrived") - 2.0).abs() < 1e-4);
        let gap = m.min_robot_gap_m.expect("two robots");
        assert!((gap - (1.0 - 2.0 * f64::from(sim.robot_radius))).abs() < 1e-4, "{gap}");
        // Nobody arrived: no arrival metrics, and a lone robot has no gap.
        let m = field_metrics(&[trial(0.0, 10, vec![Ending::Collision])], &sim);
        assert_eq!((m.nav_time_s, m.extra_time_s, m.path_length_m, m.min_robot_gap_m), (None, None, None, None));
    }

    #[test]
    fn a_model_name_with_a_comma_stays_one_field_of_eval_csv() {
        let s = summarise("a,b \"quoted\"", 2, "head-on", &[trial(9.0, 200, vec![Ending::Goal, Ending::Collision])], &SimConfig::default());
        let text = to_csv(&[s]);
        let t = csv_file::read_from(text.as_bytes(), Path::new("eval.csv")).expect("parses");
        assert_eq!(t.header, EVAL_CSV_HEADER);
        assert_eq!(t.rows.len(), 1);
        assert_eq!(t.rows[0].len(), EVAL_CSV_HEADER.len(), "{text}");
        assert_eq!((t.rows[0][0].as_str(), t.rows[0][2].as_str()), ("a,b \"quoted\"", "head-on"));
    }

    #[test]
    fn seeds_make_one_learning_curve_a_mean_over_a_min_max_band_on_the_epochs_all_have() {
        let (mean, band) = mean_and_band(&[vec![(1.0, 0.2), (2.0, 0.4), (3.0, 0.9)], vec![(1.0, 0.6), (2.0, 0.8)]]);
        assert_eq!(mean.len(), 2, "epoch 3 is missing from one seed");
        assert!((mean[0].1 - 0.4).abs() < 1e-12 && (mean[1].1 - 0.6).abs() < 1e-12, "{mean:?}");
        assert_eq!(band, vec![(1.0, 0.2, 0.6), (2.0, 0.4, 0.8)]);
        assert_eq!(mean_and_band(&[]), (vec![], vec![]));
    }

    #[test]
    fn orca_is_a_method_of_its_own() {
        let m = Model::load("ORCA").expect("built in");
        assert!(matches!(m.method, Method::Orca) && m.name == "ORCA");
        assert!(matches!(Model::load("classic=orca").expect("renamed").method, Method::Orca));
    }

    #[test]
    fn the_built_in_scenarios_are_the_files_of_deploy_scenarios() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios");
        let cfg = RunConfig::default();
        let files = load_scenarios(Some(&dir), &cfg).expect("deploy/scenarios");
        let built_in = load_scenarios(None, &cfg).expect("built in");
        assert_eq!(built_in.len(), files.len(), "every file of deploy/scenarios is built in");
        for (a, b) in built_in.iter().zip(&files) {
            assert_eq!(a, b, "{}", a.name);
        }
    }

    #[test]
    fn metrics_of_hand_built_trials() {
        let trials = [
            trial(10.0, 100, vec![Ending::Goal, Ending::Goal]),
            trial(6.0, 60, vec![Ending::Goal, Ending::Collision]),
            trial(8.0, 500, vec![Ending::Collision, Ending::Timeout]),
            trial(12.0, 140, vec![Ending::Goal, Ending::Goal]),
        ];
        let s = summarise("YANA", 2, "head-on", &trials, &SimConfig::default());
        assert_eq!(s.runs, 4);
        assert!((s.success_rate - 5.0 / 8.0).abs() < 1e-12);
        assert!((s.distance.0 - 9.0).abs() < 1e-9 && (s.distance.1 - 5f64.sqrt()).abs() < 1e-9);
        assert!((s.steps.0 - 200.0).abs() < 1e-9);
        assert!((s.collisions.0 - 0.5).abs() < 1e-9 && (s.collisions.1 - 0.5).abs() < 1e-9);
        let csv = to_csv(&[s.clone()]);
        assert!(csv.lines().nth(1).expect("row").starts_with("YANA,2,head-on,4,0.6250,9.000,2.236,200.00,"), "{csv}");
        let md = to_markdown(&[s], &["head-on".into()]);
        assert!(md.contains("Experiments with 2 robots") && md.contains("| YANA | 9.000 | 2.236 |"), "{md}");
    }
}
