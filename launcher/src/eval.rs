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

use crate::plot::{Canvas, Panel, ROBOT_COLOURS};
use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use yana_actor::orca::{Controller, Orca};
use yana_actor::policy::Policy;
use yana_actor::sim::{CollisionKind, Ending};
use yana_actor::sim::scenario::Scenario;
use yana_actor::trial::{Perturbation, Trial, run_trial_observed};
use yana_shared::config::RunConfig;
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
        let net = NetConfig { edge_embedder };
        Policy::new(net).load(1, &weights).map_err(|e| anyhow!("--model {spec}: {}: {e}", weights_path.display()))?;
        Ok(Self { name, method: Method::Network { weights, net }, curve, group: None })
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
    /// For a method trained with several seeds: the means above are over the seeds' means,
    /// and these are their 95 % bootstrap confidence intervals.
    pub seeds: Option<SeedSpread>,
}

/// How a metric spreads over the seeds of a method: 95 % bootstrap confidence intervals of
/// the mean over seeds ([`bootstrap_ci`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedSpread {
    /// Seeds aggregated.
    pub seeds: usize,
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
        seeds: Some(SeedSpread {
            seeds: per_seed.len(),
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
pub fn summarise(method: &str, robots: usize, scenario: &str, trials: &[Trial]) -> Summary {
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
        seeds: None,
    }
}

/// The CSV of summaries (the columns of `results/eval.csv`).
pub fn to_csv(rows: &[Summary]) -> String {
    let mut s = String::from("method,robots,scenario,runs,success_rate,mean_distance,std_distance,mean_steps,std_steps,mean_collisions,std_collisions,collisions_robot,collisions_machinery,collisions_walker,collisions_static,min_separation,discomfort,seeds,collisions_ci_lo,collisions_ci_hi,success_ci_lo,success_ci_hi\n");
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
    for r in rows {
        let k = r.collisions_by_kind;
        s += &format!(
            "{},{},{},{},{:.4},{:.3},{:.3},{:.2},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{}\n",
            r.method, r.robots, r.scenario, r.runs, r.success_rate, r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.0, r.collisions.1,
            k[0], k[1], k[2], k[3], opt(r.min_separation), opt(r.discomfort),
            r.seeds.map(|s| format!("{},{:.4},{:.4},{:.4},{:.4}", s.seeds, s.collisions.0, s.collisions.1, s.success_rate.0, s.success_rate.1)).unwrap_or_else(|| ",,,,".into())
        );
    }
    s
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
                let (collisions, success) = match r.seeds {
                    Some(sp) => (
                        format!("{:.3} [{:.2}, {:.2}]", r.collisions.0, sp.collisions.0, sp.collisions.1),
                        format!("{:.2} [{:.2}, {:.2}]", r.success_rate, sp.success_rate.0, sp.success_rate.1),
                    ),
                    None => (format!("{:.3}", r.collisions.0), format!("{:.2}", r.success_rate)),
                };
                let method = r.seeds.map_or(r.method.clone(), |sp| format!("{} ({} seeds)", r.method, sp.seeds));
                s += &format!(
                    "| {method} | {:.3} | {:.3} | {:.2} | {:.3} | {collisions} | {:.3} | {success} |\n",
                    r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.1
                );
            }
        }
        let total: Vec<String> = rows
            .iter()
            .filter(|r| r.robots == k)
            .fold(Vec::<(String, f64)>::new(), |mut acc, r| {
                match acc.iter_mut().find(|(m, _)| *m == r.method) {
                    Some(e) => e.1 += r.collisions.0,
                    None => acc.push((r.method.clone(), r.collisions.0)),
                }
                acc
            })
            .into_iter()
            .map(|(m, c)| format!("{m} {c:.2}"))
            .collect();
        s += &format!("\nSum of mean collisions over the experiments: {}.\n", total.join(", "));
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

/// One figure: a panel per scenario (left to right, top to bottom in scenario order), the
/// first repeat's trajectories, robots in [`ROBOT_COLOURS`] order, start as a large ring, goal
/// as a small disc, a collision as a black-rimmed disc where the robot stopped; obstacles
/// filled in grey-brown. Machinery is
/// drawn in dark grey (its track, and a ring of its size where it ended), walkers in light
/// grey (thin tracks, a disc where they ended).
pub fn trajectory_figure(path: &Path, panels: &[(&Scenario, &Trial)]) -> std::io::Result<()> {
    let (cols, size, gap) = (3usize, 300.0, 10.0);
    let rows = panels.len().div_ceil(cols);
    let mut c = Canvas::new((cols as f64 * (size + gap) + gap) as usize, (rows as f64 * (size + gap) + gap) as usize);
    for (n, (sc, trial)) in panels.iter().enumerate() {
        let p = Panel { x: gap + (n % cols) as f64 * (size + gap), y: gap + (n / cols) as f64 * (size + gap), size, half: sc.room_size as f64 / 2.0 };
        p.frame(&mut c);
        for o in &sc.obstacles {
            obstacle(&mut c, &p, o);
        }
        let r_px = 0.2 * p.scale();
        for s in &trial.stranger_paths {
            let (colour, width) = if s.machinery { ([90, 90, 90], 3.0) } else { ([175, 175, 175], 1.0) };
            for w in s.points.windows(2) {
                c.line(p.px(w[0][0], w[0][1]), p.px(w[1][0], w[1][1]), width, colour);
            }
            if let Some(end) = s.points.last() {
                let (x, y) = p.px(end[0], end[1]);
                if s.machinery {
                    c.ring(x, y, s.radius as f64 * p.scale(), 2.0, colour);
                } else {
                    c.disc(x, y, s.radius as f64 * p.scale(), colour);
                }
            }
        }
        for (i, path) in trial.paths.iter().enumerate() {
            let colour = ROBOT_COLOURS[i % ROBOT_COLOURS.len()];
            for w in path.windows(2) {
                c.line(p.px(w[0][0], w[0][1]), p.px(w[1][0], w[1][1]), 2.0, colour);
            }
            let (sx, sy) = p.px(path[0][0], path[0][1]);
            c.ring(sx, sy, r_px, 2.0, colour);
            let (gx, gy) = p.px(trial.goals[i][0], trial.goals[i][1]);
            c.disc(gx, gy, r_px * 0.5, colour);
            if trial.endings[i] == Ending::Collision {
                let last = path[path.len() - 1];
                let (x, y) = p.px(last[0], last[1]);
                c.disc(x, y, r_px + 2.0, [0, 0, 0]);
                c.disc(x, y, r_px - 1.0, colour);
            }
        }
    }
    c.save(path)
}

/// Fills an obstacle: a box as lines along its length one pixel apart, a cylinder as a disc.
fn obstacle(c: &mut Canvas, p: &Panel, o: &yana_actor::sim::ObstacleSpec) {
    const FILL: [u8; 3] = [150, 135, 120];
    match *o {
        yana_actor::sim::ObstacleSpec::Box { center, half_extents, angle_deg } => {
            let (s, co) = angle_deg.to_radians().sin_cos();
            let at = |a: f32, b: f32| p.px(center[0] + co * a - s * b, center[1] + s * a + co * b);
            let rows = (2.0 * half_extents[1] as f64 * p.scale()).ceil().max(1.0) as usize;
            for k in 0..=rows {
                let b = -half_extents[1] + 2.0 * half_extents[1] * k as f32 / rows as f32;
                c.line(at(-half_extents[0], b), at(half_extents[0], b), 1.5, FILL);
            }
        }
        yana_actor::sim::ObstacleSpec::Cylinder { center, radius } => {
            let (x, y) = p.px(center[0], center[1]);
            c.disc(x, y, radius as f64 * p.scale(), FILL);
        }
    }
}

/// Options of one evaluation.
pub struct EvalPlan<'a> {
    /// Models to compare.
    pub models: &'a [Model],
    /// Scenarios, in table order.
    pub scenarios: &'a [Scenario],
    /// Robot counts.
    pub robots: &'a [usize],
    /// Repeats per experiment.
    pub repeats: usize,
    /// Seed of the perturbations.
    pub seed: u64,
    /// Simulator settings (step limit, robot radius, thresholds).
    pub cfg: &'a RunConfig,
    /// Output directory.
    pub out: &'a Path,
    /// Where to write every trial as a Rerun recording
    /// (`DIR/<model>/<scenario>_<k>robots_r<repeat>.rrd`), and how to draw it; none if `None`.
    pub record: Option<(&'a Path, crate::record::SceneStyle)>,
}

/// Runs every experiment (in parallel over runs) and writes `eval.csv`, `eval.md` and a
/// trajectory figure per method and robot count into `plan.out`.
pub fn evaluate(plan: &EvalPlan) -> Result<Vec<Summary>> {
    std::fs::create_dir_all(plan.out).with_context(|| format!("cannot create {}", plan.out.display()))?;
    let mut rows = Vec::new();
    let names: Vec<String> = plan.scenarios.iter().map(|s| s.name.clone()).collect();
    for model in plan.models {
        for &k in plan.robots {
            let jobs: Vec<(usize, usize)> = (0..plan.scenarios.len()).flat_map(|s| (0..plan.repeats).map(move |r| (s, r))).collect();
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
                    |controller, &(s, r)| -> Result<(usize, Trial)> {
                        let sc = &plan.scenarios[s];
                        let seed = Rng::of(plan.seed, Stream::Trial { scenario: s as u32, robots: k as u32, repeat: r as u32 }).next_u64();
                        let mut recorder = match (&record_dir, plan.record) {
                            (Some(d), Some((_, style))) => Some(crate::record::RrdRecorder::one(d.join(format!("{}_{k}robots_r{r:02}.rrd", file_safe(&sc.name))), style)?),
                            _ => None,
                        };
                        let observer = recorder.as_mut().map(|r| r as &mut dyn yana_actor::observer::SceneObserver);
                        let trial = run_trial_observed(controller.as_mut(), plan.cfg, &sc.layout(k), seed, &Perturbation::default(), observer);
                        if let Some(rec) = recorder {
                            rec.finish()?;
                        }
                        Ok((s, trial))
                    },
                )
                .collect::<Result<_>>()?;
            let mut firsts = Vec::new();
            for (s, sc) in plan.scenarios.iter().enumerate() {
                let of: Vec<Trial> = trials.iter().filter(|(i, _)| *i == s).map(|(_, t)| t.clone()).collect();
                rows.push(summarise(&model.name, k.min(sc.robots.len()), &sc.name, &of));
                firsts.push(of[0].clone());
            }
            let panels: Vec<(&Scenario, &Trial)> = plan.scenarios.iter().zip(firsts.iter()).collect();
            let fig = plan.out.join(format!("trajectories_{}_{k}robots.png", file_safe(&model.name)));
            trajectory_figure(&fig, &panels).with_context(|| format!("cannot write {}", fig.display()))?;
        }
    }
    learning_curves(plan.models, plan.out)?;
    let rows = with_seeds_aggregated(plan.models, rows, plan.out)?;
    let csv = plan.out.join("eval.csv");
    yana_shared::run::write_atomic(&csv, to_csv(&rows).as_bytes()).with_context(|| format!("cannot write {}", csv.display()))?;
    let md = plan.out.join("eval.md");
    yana_shared::run::write_atomic(&md, to_markdown(&rows, &names).as_bytes()).with_context(|| format!("cannot write {}", md.display()))?;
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

/// Learning curves of the models that came from run directories: `learning_success.png` and
/// `learning_collisions.png`, rate per epoch of the seeded evaluation, one line per model in
/// [`ROBOT_COLOURS`] order.
pub fn learning_curves(models: &[Model], out: &Path) -> Result<()> {
    let mut success = Vec::new();
    let mut collisions = Vec::new();
    for (i, m) in models.iter().enumerate() {
        let Some(path) = &m.curve else { continue };
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| anyhow!("{}: no column {name}", path.display()));
        let (e, s, c) = (col("epoch")?, col("success_rate")?, col("collision_rate")?);
        let mut sp = Vec::new();
        let mut cp = Vec::new();
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            let get = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
            if let (Some(x), Some(y), Some(z)) = (get(e), get(s), get(c)) {
                sp.push((x, y));
                cp.push((x, z));
            }
        }
        let colour = ROBOT_COLOURS[i % ROBOT_COLOURS.len()];
        success.push((colour, sp));
        collisions.push((colour, cp));
    }
    if success.is_empty() {
        return Ok(());
    }
    for (name, series) in [("learning_success.png", success), ("learning_collisions.png", collisions)] {
        let p = out.join(name);
        crate::plot::line_chart(&p, &series, 0.0, 1.0).with_context(|| format!("cannot write {}", p.display()))?;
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

/// The scenarios of `--scenarios DIR` (its `*.toml` files in file-name order), or without
/// it the paper's six built in ([`PAPER_SCENARIOS`]).
pub fn load_scenarios(dir: Option<&Path>, cfg: &RunConfig) -> Result<Vec<Scenario>> {
    let Some(dir) = dir else {
        return PAPER_SCENARIOS
            .iter()
            .map(|(name, text)| Ok(Scenario::parse(text, &format!("the built-in scenario {name}"), &cfg.sim, &cfg.reward)?))
            .collect();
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
        let s = summarise("ORCA", 2, "crowd", &[a, b]);
        assert_eq!(s.collisions_by_kind, [0.0, 0.5, 0.5, 0.5]);
        assert!((s.min_separation.expect("strangers") - (-0.01 + 0.3) / 2.0).abs() < 1e-6);
        assert!((s.discomfort.expect("walkers") - 15.0 / 200.0).abs() < 1e-12);
        let md = to_markdown(&[s.clone()], &["crowd".into()]);
        assert!(md.contains("among machinery and walkers") && md.contains("| ORCA | crowd | 0.00 | 0.50 | 0.50 | 0.50 | 0.15 | 0.075 |"), "{md}");
        assert!(md.contains("ORCA is the classical baseline"));
        assert!(to_csv(&[s]).lines().nth(1).expect("row").ends_with(",0.000,0.500,0.500,0.500,0.1450,0.0750,,,,,"));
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
        let rows = evaluate(&EvalPlan { models: &[orca], scenarios: &scenarios, robots: &[2], repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None }).expect("evaluates");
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
        let seed = |c: f32| summarise("YANA/seed-1", 2, "head-on", &[trial(1.0, 10, vec![Ending::Goal, if c > 0.0 { Ending::Collision } else { Ending::Goal }])]);
        let (a, b, c) = (seed(0.0), seed(1.0), seed(0.0));
        let agg = aggregate_seeds("YANA", &[&a, &b, &c]);
        assert_eq!((agg.method.as_str(), agg.runs), ("YANA", 3));
        assert!((agg.collisions.0 - 1.0 / 3.0).abs() < 1e-12);
        let sp = agg.seeds.expect("spread");
        assert_eq!(sp.seeds, 3);
        assert!(sp.collisions.0 == 0.0 && sp.collisions.1 == 1.0, "{:?}", sp.collisions);
        let md = to_markdown(&[agg.clone()], &["head-on".into()]);
        assert!(md.contains("| YANA (3 seeds) |") && md.contains("0.333 [0.00, 1.00]"), "{md}");
        assert!(to_csv(&[agg]).lines().nth(1).expect("row").ends_with(",3,0.0000,1.0000,0.5000,1.0000"));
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
        let s = summarise("YANA", 2, "head-on", &trials);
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
