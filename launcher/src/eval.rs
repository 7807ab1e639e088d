//! `launcher eval`: every scenario × robot count × repeat, every robot driven by a trained
//! model; the paper's metrics (Tables 4–6) as CSV and markdown, and trajectory figures.
//!
//! Metrics of one experiment (method, robots, scenario) over its repeats:
//! - distance: the combined distance travelled by all robots of a run, metres;
//! - steps: the scene steps of a run until its last robot finished (reached its goal or
//!   collided), or the step limit if one was still driving (the paper's "combined number of
//!   steps");
//! - collisions: the robots of a run that collided;
//! - success rate: robots that reached their goal over all robots of all runs.
//!
//! Means and (population) standard deviations are over the repeats.

use crate::plot::{Canvas, Panel, ROBOT_COLOURS};
use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use yana_actor::policy::Policy;
use yana_actor::sim::Ending;
use yana_actor::sim::scenario::Scenario;
use yana_actor::trial::{Perturbation, Trial, run_trial};
use yana_shared::config::RunConfig;
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;
use yana_shared::rng::{Rng, Stream};

/// A trained model to evaluate: actor weights and the network variant.
#[derive(Clone, Debug)]
pub struct Model {
    /// Name in tables and file names.
    pub name: String,
    /// The weights (burnpack bytes).
    pub weights: Vec<u8>,
    /// The variant.
    pub net: NetConfig,
    /// The training run's per-epoch evaluations, when DIR is (or is inside) a run directory.
    pub curve: Option<PathBuf>,
}

impl Model {
    /// Reads `NAME=DIR` or `DIR`. DIR holds `actor.bpk` and `model.toml`, or is a run
    /// directory whose `best/` does.
    pub fn load(spec: &str) -> Result<Self> {
        let (name, dir) = match spec.split_once('=') {
            Some((n, d)) => (n.to_string(), PathBuf::from(d)),
            None => {
                let d = PathBuf::from(spec);
                (d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| spec.into()), d)
            }
        };
        let dir = if dir.join("actor.bpk").exists() { dir } else { dir.join("best") };
        let weights_path = dir.join("actor.bpk");
        let weights = std::fs::read(&weights_path).with_context(|| format!("--model {spec}: cannot read {}", weights_path.display()))?;
        let info_path = dir.join("model.toml");
        let edge_embedder = ModelInfo::load(&info_path).with_context(|| format!("--model {spec}"))?.edge_embedder;
        let curve = [dir.join("eval.csv"), dir.join("..").join("eval.csv")].into_iter().find(|p| p.exists());
        let model = Self { name, weights, net: NetConfig { edge_embedder }, curve };
        Policy::new(model.net).load(1, &model.weights).map_err(|e| anyhow!("--model {spec}: {}: {e}", weights_path.display()))?;
        Ok(model)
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
    }
}

/// The CSV of summaries (the columns of `results/eval.csv`).
pub fn to_csv(rows: &[Summary]) -> String {
    let mut s = String::from("method,robots,scenario,runs,success_rate,mean_distance,std_distance,mean_steps,std_steps,mean_collisions,std_collisions\n");
    for r in rows {
        s += &format!(
            "{},{},{},{},{:.4},{:.3},{:.3},{:.2},{:.3},{:.3},{:.3}\n",
            r.method, r.robots, r.scenario, r.runs, r.success_rate, r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.0, r.collisions.1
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
                s += &format!(
                    "| {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} | {:.2} |\n",
                    r.method, r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.0, r.collisions.1, r.success_rate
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
    }
    s
}

/// One figure: a panel per scenario (left to right, top to bottom in scenario order), the
/// first repeat's trajectories, robots in [`ROBOT_COLOURS`] order, start as a large ring, goal
/// as a small disc, a collision as a black-rimmed disc where the robot stopped.
pub fn trajectory_figure(path: &Path, panels: &[(&Scenario, &Trial)]) -> std::io::Result<()> {
    let (cols, size, gap) = (3usize, 300.0, 10.0);
    let rows = panels.len().div_ceil(cols);
    let mut c = Canvas::new((cols as f64 * (size + gap) + gap) as usize, (rows as f64 * (size + gap) + gap) as usize);
    for (n, (sc, trial)) in panels.iter().enumerate() {
        let p = Panel { x: gap + (n % cols) as f64 * (size + gap), y: gap + (n / cols) as f64 * (size + gap), size, half: sc.room_size as f64 / 2.0 };
        p.frame(&mut c);
        let r_px = 0.2 * p.scale();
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
            let trials: Vec<(usize, Trial)> = jobs
                .par_iter()
                .map_init(
                    || {
                        let mut p = Policy::new(model.net);
                        p.load(1, &model.weights).expect("checked at load");
                        p
                    },
                    |policy, &(s, r)| {
                        let sc = &plan.scenarios[s];
                        let seed = Rng::of(plan.seed, Stream::Trial { scenario: s as u32, robots: k as u32, repeat: r as u32 }).next_u64();
                        (s, run_trial(policy, plan.cfg, &sc.layout(k), seed, &Perturbation::default()))
                    },
                )
                .collect();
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
    let csv = plan.out.join("eval.csv");
    yana_shared::run::write_atomic(&csv, to_csv(&rows).as_bytes()).with_context(|| format!("cannot write {}", csv.display()))?;
    let md = plan.out.join("eval.md");
    yana_shared::run::write_atomic(&md, to_markdown(&rows, &names).as_bytes()).with_context(|| format!("cannot write {}", md.display()))?;
    Ok(rows)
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

/// Reads every `*.toml` of a directory (sorted by file name) as a scenario.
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
            endings,
            distance,
            steps,
        }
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
