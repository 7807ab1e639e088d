//! What one experiment (method, robots, scenario) came to over its repeats: the paper's
//! metrics, the shared-space ones and the field's (timeouts, navigation and extra time, path
//! length, robot gap), and the same aggregated over the seeds of a method.

use yana_actor::sim::{CollisionKind, Ending};
use yana_actor::trial::Trial;
use super::stats::{bootstrap_ci, mean_std};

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
    /// Each seed's success rate, in seed order.
    pub seed_success: Vec<f64>,
    /// Interval of the mean collisions per run.
    pub collisions: (f64, f64),
    /// Interval of the success rate.
    pub success_rate: (f64, f64),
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
            seed_success: per_seed.iter().map(|s| s.success_rate).collect(),
            collisions: bootstrap_ci(&per_seed.iter().map(|s| s.collisions.0).collect::<Vec<_>>()),
            success_rate: bootstrap_ci(&per_seed.iter().map(|s| s.success_rate).collect::<Vec<_>>()),
        }),
    }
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
