//! `launcher bench --scaling`: training runs swept over the actor count and the settings that
//! decide where the time goes (robots per scene, `rate.updates_per_step`, learner threads, the
//! rate limiter on and off), each beside what [`super::model`] predicts from costs measured in
//! the same command. Writes `scaling.csv` (one row per point, with the machine's cores and CPU),
//! `scaling.png` (scene steps/s against actors with the rate limiter off, measured and
//! predicted, and the ideal line), `scaling_rate_limited.png` (the same for the rate-limited
//! settings, at the learner's pace), `scaling_hosts.png` (with `--hosts`: one host against
//! two at a very low update ratio), `scaling_learner.png` (learner utilisation) and
//! `scaling_model.png` (the model to 64 actors on 8 hosts of this machine's cores). With
//! `--hosts`, also points where the actors are split over two hosts in network namespaces of
//! this machine ([`super::hosts`]), beside one host at the same settings.

use super::e2e::e2e_with;
use super::model::{Costs, Setup, predict};
use super::{BenchArgs, cpu_model, median};
use crate::plot::{LineChart, Series, colour};
use anyhow::{Context, Result};
use std::path::Path;
use yana_actor::bench::robot_steps_per_second;
use yana_learner::bench::td3_update;

/// One setting of the sweep: what it sets, and at which actor counts.
#[derive(Clone, Debug)]
struct Setting {
    name: String,
    robots: usize,
    learner_threads: usize,
    rate: Option<f64>,
    ingest_only: bool,
    /// 1, or 2: half the actors (rounded down) on a second host in a network namespace.
    hosts: usize,
    actors: Vec<usize>,
}

impl Setting {
    fn sets(&self) -> Vec<String> {
        let mut s = vec![format!("sim.robots={}", self.robots), format!("runner.learner_threads={}", self.learner_threads)];
        match self.rate {
            Some(r) => s.push(format!("rate.updates_per_step={r}")),
            None => s.push("rate.enabled=false".into()),
        }
        if self.ingest_only {
            s.push("rate.learning_starts=1000000000".into());
        }
        s
    }

    fn setup(&self, actors: usize, cores: usize, ego_share: f64) -> Setup {
        let (robots, learner_threads, rate, ingest_only, hosts) = (self.robots, self.learner_threads, self.rate, self.ingest_only, self.hosts);
        Setup { actors, hosts, cores, robots, learner_threads, rate, ingest_only, ego_share, same_machine: hosts > 1 }
    }

    /// What decides the ego share of the update batches: the scenes and the update ratio.
    fn batch_key(&self) -> (usize, usize, Option<u64>) {
        (self.robots, self.learner_threads, self.rate.map(f64::to_bits))
    }
}

/// The sweep's settings, actors up to `max` (1, 2, 4, ...); with `hosts`, the two-host points
/// and the one-host points they are compared with.
fn settings(max: usize, quick: bool, hosts: bool) -> Vec<Setting> {
    let counts: Vec<usize> = std::iter::successors(Some(1usize), |n| Some(n * 2)).take_while(|&n| n <= max.max(1)).collect();
    let upto = |m: usize| counts.iter().copied().filter(|&n| n <= m).collect::<Vec<_>>();
    if quick {
        let mut v = vec![Setting { name: "rate limiter off".into(), robots: 3, learner_threads: 2, rate: None, ingest_only: false, hosts: 1, actors: vec![1] }];
        if hosts {
            v.push(Setting { name: "two hosts on this machine, rate limiter off".into(), hosts: 2, actors: vec![2], ..v[0].clone() });
        }
        return v;
    }
    let mut v = vec![
        Setting { name: "rate limiter off".into(), robots: 3, learner_threads: 2, rate: None, ingest_only: false, hosts: 1, actors: counts.clone() },
        Setting { name: "learner only ingesting".into(), robots: 3, learner_threads: 2, rate: None, ingest_only: true, hosts: 1, actors: counts.clone() },
        Setting { name: "rate limiter off, 1 learner thread".into(), robots: 3, learner_threads: 1, rate: None, ingest_only: false, hosts: 1, actors: upto(2) },
        Setting { name: "rate limiter on, 1 update per step (default)".into(), robots: 3, learner_threads: 2, rate: Some(1.0), ingest_only: false, hosts: 1, actors: upto(2) },
        Setting { name: "rate limiter on, 0.25 updates per step, 8 robots".into(), robots: 8, learner_threads: 2, rate: Some(0.25), ingest_only: false, hosts: 1, actors: counts.clone() },
    ];
    if hosts {
        // Where a second host pays by the model (the actors limit: a very low update ratio)
        // and where it does not (the learner limits at 0.25), each beside one host.
        let eight = |name: &str, rate: f64, hosts: usize, actors: Vec<usize>| Setting { name: name.into(), robots: 8, learner_threads: 2, rate: Some(rate), ingest_only: false, hosts, actors };
        v.push(eight("rate limiter on, 0.002 updates per step, 8 robots", 0.002, 1, upto(2)));
        v.push(eight("two hosts on this machine, 0.002 updates per step, 8 robots", 0.002, 2, vec![2]));
        v.push(eight("two hosts on this machine, 0.25 updates per step, 8 robots", 0.25, 2, vec![2]));
    }
    v
}

/// The costs the model takes, measured here: an actor's step (1 thread, inference included)
/// at 3 and 8 robots, the update on 1 and 2 threads at 3 robots and on 2 at 8 robots.
fn measure_costs(quick: bool) -> Costs {
    let steps = if quick { 20 } else { 2_000 };
    let step_s = [3usize, 8]
        .iter()
        .map(|&r| {
            let robot_steps = median((0..3).map(|k| robot_steps_per_second(r, steps, 42 + k, true)).collect());
            (r, r as f64 / robot_steps)
        })
        .collect();
    let per_run = if quick { 3 } else { 60 };
    let mut update_s = Vec::new();
    let mut learner_cores = Vec::new();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
        let (cpu0, t0) = (own_cpu_seconds(), std::time::Instant::now());
        let r = pool.install(|| td3_update(3, 60, 3, per_run));
        let cores = (own_cpu_seconds() - cpu0) / t0.elapsed().as_secs_f64();
        update_s.push((threads, r.ms_per_update / 1e3));
        learner_cores.push((threads, cores.clamp(1.0, threads as f64)));
    }
    // The update at 8 robots a scene (480 ego samples, 7 edges each) on the 2-thread pool, as a
    // factor on the 3-robot one: larger batches run the products more efficiently than their
    // FLOP alone says.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("a rayon pool");
    let eight = pool.install(|| td3_update(8, 60, 3, per_run.div_ceil(3))).ms_per_update / 1e3;
    let three = update_s.last().map_or(f64::NAN, |u: &(usize, f64)| u.1);
    // A transition through the Zenoh link: the gateways' bench, publisher and receiver each on
    // a core, so one side's core-seconds per transition is at most the wall time of one.
    let link_s = match crate::gateway::bench::transport(if quick { 2_000 } else { 100_000 }) {
        Ok((per_s, _)) if per_s > 0.0 => 1.0 / per_s,
        Ok(_) | Err(_) => f64::NAN,
    };
    Costs { step_s, update_s, learner_cores, update_robots: vec![(3, 1.0), (8, eight / three)], link_s }
}

/// CPU seconds (user + system) this process has used so far.
fn own_cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = stat.rfind(')').map_or("", |i| &stat[i + 2..]);
    let f: Vec<f64> = rest.split_whitespace().skip(11).take(2).filter_map(|v| v.parse().ok()).collect();
    f.iter().sum::<f64>() / 100.0
}

/// The header of `scaling.csv`. `ego_share`: the measured share of the update batches' robot
/// slots that were ego samples; `model_ego_share`: the share the model was given (the first
/// point measured at the same robots, threads and update ratio).
pub const SCALING_CSV_HEADER: [&str; 20] = [
    "setting", "actors", "hosts", "robots", "updates_per_step", "learner_threads", "scene_steps_per_s", "updates_per_s", "policy_lag",
    "learner_cpu", "learner_utilisation", "ego_share", "model_ego_share", "predicted_scene_steps_per_s", "predicted_updates_per_s", "predicted_limit", "error_scene_steps",
    "error_updates", "cores", "cpu_model",
];

/// `launcher bench --scaling`.
pub(super) fn sweep(a: &BenchArgs) -> Result<()> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let cpu = cpu_model();
    let secs = a.e2e_seconds.unwrap_or(if a.quick { 2.0 } else { 20.0 });
    eprintln!("scaling sweep on {cpu} ({cores} cores), {secs} s a point");
    let costs = measure_costs(a.quick);
    eprintln!(
        "  costs: step {:?} s, update {:?} s (× {:?} by robots), learner cores busy {:?}, link {:.2e} s",
        costs.step_s, costs.update_s, costs.update_robots, costs.learner_cores, costs.link_s
    );
    let batch_scenes = yana_shared::config::Td3Config::default().batch_scenes as f64;
    let mut rows = Vec::new();
    let mut measured: Vec<(Setting, Points)> = Vec::new();
    let mut shares: Vec<((usize, usize, Option<u64>), f64)> = Vec::new();
    for s in settings(a.max_actors, a.quick, a.hosts) {
        let mut pts = Vec::new();
        for &n in &s.actors {
            let sets = s.sets();
            let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
            let e = if s.hosts > 1 { super::hosts::two_host_run(n.div_ceil(2), n / 2, secs, &sets)? } else { e2e_with(n, secs, s.ingest_only, &sets)? };
            let learner_cpu = e.cpu.iter().find(|(r, _)| r == "learner").map_or(f64::NAN, |c| c.1);
            let share = if s.ingest_only { f64::NAN } else { (e.ego_samples / (batch_scenes * s.robots as f64)).clamp(0.0, 1.0) };
            if !shares.iter().any(|(k, _)| *k == s.batch_key()) && share > 0.0 {
                shares.push((s.batch_key(), share));
            }
            let model_share = shares.iter().find(|(k, _)| *k == s.batch_key()).map_or(1.0, |x| x.1);
            let p = predict(&costs, &s.setup(n, cores, model_share));
            let update = costs.update(s.learner_threads, s.robots) * model_share;
            let utilisation = if s.ingest_only { 0.0 } else { (e.updates_per_s * update).min(1.0) };
            let err = |m: f64, p: f64| if m > 0.0 && m.is_finite() { format!("{:.3}", p / m - 1.0) } else { String::new() };
            eprintln!(
                "  {:<48} {n:>2} actors: {:>8.1} steps/s (model {:>8.1}), {:>6.1} updates/s (model {:>6.1}), lag {:.1}, learner {:.0} % busy",
                s.name, e.steps_per_s, p.steps_per_s, e.updates_per_s, p.updates_per_s, e.policy_lag, utilisation * 100.0
            );
            rows.push(vec![
                s.name.clone(),
                n.to_string(),
                s.hosts.to_string(),
                s.robots.to_string(),
                s.rate.map_or("off".into(), |r| r.to_string()),
                s.learner_threads.to_string(),
                format!("{:.2}", e.steps_per_s),
                if s.ingest_only { String::new() } else { format!("{:.2}", e.updates_per_s) },
                if e.policy_lag.is_finite() { format!("{:.2}", e.policy_lag) } else { String::new() },
                format!("{:.3}", learner_cpu),
                format!("{utilisation:.3}"),
                if share.is_finite() { format!("{share:.3}") } else { String::new() },
                if s.ingest_only { String::new() } else { format!("{model_share:.3}") },
                format!("{:.2}", p.steps_per_s),
                format!("{:.2}", p.updates_per_s),
                p.limit.to_string(),
                err(e.steps_per_s, p.steps_per_s),
                if s.ingest_only { String::new() } else { err(e.updates_per_s, p.updates_per_s) },
                cores.to_string(),
                cpu.clone(),
            ]);
            pts.push((n, e.steps_per_s, p.steps_per_s, utilisation, e.policy_lag));
        }
        measured.push((s, pts));
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let csv = a.out.join("scaling.csv");
    yana_shared::run::write_atomic(&csv, yana_shared::csv_file::to_string(&SCALING_CSV_HEADER, rows).as_bytes()).with_context(|| format!("cannot write {}", csv.display()))?;
    // The model beyond this machine at the 0.25-ratio, 8-robot setting's measured ego share.
    let share = shares.iter().find(|(k, _)| *k == model_setting().batch_key()).map_or(1.0, |x| x.1);
    figures(&measured, &costs, cores, share, &a.out)?;
    eprintln!("scaling.csv, scaling.png, scaling_rate_limited.png, scaling_learner.png and scaling_model.png in {}", a.out.display());
    Ok(())
}

/// Each setting's points: (actors, scene steps/s, predicted scene steps/s, learner
/// utilisation, policy lag).
type Points = Vec<(usize, f64, f64, f64, f64)>;

fn figures(measured: &[(Setting, Points)], costs: &Costs, cores: usize, ego_share: f64, out: &Path) -> Result<()> {
    measured_figures(measured, cores, out)?;
    model_figure(costs, cores, ego_share, out)
}

/// `launcher bench --scaling --replot`: the measured figures again from `scaling.csv` in `out`
/// (the model's figure needs the costs of a sweep, so it stays as it is).
pub(super) fn replot(out: &Path) -> Result<()> {
    let csv = out.join("scaling.csv");
    let t = yana_shared::csv_file::read(&csv)?;
    let col = |n: &str| t.column(n);
    let (name, actors, hosts, robots, ratio, threads, steps, updates, predicted, util, lag, cores) = (
        col("setting")?, col("actors")?, col("hosts")?, col("robots")?, col("updates_per_step")?, col("learner_threads")?, col("scene_steps_per_s")?,
        col("updates_per_s")?, col("predicted_scene_steps_per_s")?, col("learner_utilisation")?, col("policy_lag")?, col("cores")?,
    );
    let num = |r: &[String], k: usize| r.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    let mut measured: Vec<(Setting, Points)> = Vec::new();
    let mut machine_cores = 1;
    for r in &t.rows {
        machine_cores = num(r, cores) as usize;
        let setting = Setting {
            name: r[name].clone(),
            robots: num(r, robots) as usize,
            learner_threads: num(r, threads) as usize,
            rate: r[ratio].parse().ok(),
            ingest_only: r[updates].is_empty(),
            hosts: num(r, hosts) as usize,
            actors: Vec::new(),
        };
        let point = (num(r, actors) as usize, num(r, steps), num(r, predicted), num(r, util), num(r, lag));
        match measured.iter_mut().find(|(s, _)| s.name == setting.name) {
            Some((_, pts)) => pts.push(point),
            None => measured.push((setting, vec![point])),
        }
    }
    measured_figures(&measured, machine_cores, out).with_context(|| format!("figures of {}", csv.display()))
}

/// The measured and predicted scene steps/s of the settings `pick` keeps (solid and dashed,
/// one colour a setting), and the highest value among them.
fn steps_series(measured: &[(Setting, Points)], pick: impl Fn(&Setting) -> bool) -> (Vec<Series>, f64) {
    let mut series = Vec::new();
    let mut top: f64 = 1.0;
    for (i, (s, pts)) in measured.iter().enumerate().filter(|(_, (s, _))| pick(s)) {
        let m: Vec<(f64, f64)> = pts.iter().map(|p| (p.0 as f64, p.1)).collect();
        let model: Vec<(f64, f64)> = pts.iter().map(|p| (p.0 as f64, p.2)).collect();
        top = top.max(m.iter().chain(&model).map(|p| p.1).filter(|v| v.is_finite()).fold(0.0, f64::max));
        series.push(Series { markers: true, ..Series::line(format!("{} (measured)", s.name), colour(i), m) });
        // A setting of one point (the two-host ones) shows its model as a marker too.
        series.push(Series { dashed: true, markers: model.len() == 1, ..Series::line(format!("{} (model)", s.name), colour(i), model) });
    }
    (series, top)
}

/// A chart against actor processes, 0 to `max_actors`.
fn against_actors(title: String, y_label: &str, y_top: f64, max_actors: f64, series: Vec<Series>) -> LineChart {
    LineChart { title, x_label: "actor processes".into(), y_label: y_label.into(), x_range: Some((0.0, max_actors + 0.5)), y_range: (0.0, y_top), x_ticks: max_actors as usize + 1, series }
}

fn measured_figures(measured: &[(Setting, Points)], cores: usize, out: &Path) -> Result<()> {
    let max_actors = measured.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).max().unwrap_or(1) as f64;
    const STEPS: &str = "scene steps/s into the replay";
    // The rate-limited settings run at the learner's pace, two orders of magnitude below the
    // others: a figure of their own; those of a very low ratio (where the actors limit, and a
    // second host is tried) one more.
    let actor_paced = |s: &Setting| s.rate.is_some_and(|r| r < 0.1);
    let (limited, top) = steps_series(measured, |s| s.rate.is_some() && !actor_paced(s));
    if !limited.is_empty() {
        let chart = against_actors(format!("Rate limiter on: scene steps/s against actor processes ({cores} cores)"), STEPS, top * 1.15, max_actors, limited);
        crate::plot::line_chart(&out.join("scaling_rate_limited.png"), &chart)?;
    }
    let (hosts, top) = steps_series(measured, actor_paced);
    if !hosts.is_empty() {
        let title = format!("0.002 updates per step, 8 robots: one host against two on this machine ({cores} cores)");
        crate::plot::line_chart(&out.join("scaling_hosts.png"), &against_actors(title, STEPS, top * 1.15, max_actors, hosts))?;
    }
    let (mut series, top) = steps_series(measured, |s| s.rate.is_none());
    if let Some((_, pts)) = measured.first()
        && let Some(one) = pts.iter().find(|p| p.0 == 1)
    {
        let ideal: Vec<(f64, f64)> = pts.iter().map(|p| (p.0 as f64, one.1 * p.0 as f64)).collect();
        series.push(Series { dashed: true, ..Series::line("ideal for the rate limiter off (1-actor rate × actors)", [150, 150, 150], ideal) });
    }
    let chart = against_actors(format!("Rate limiter off: scene steps/s against actor processes ({cores} cores)"), STEPS, top * 1.15, max_actors, series);
    crate::plot::line_chart(&out.join("scaling.png"), &chart)?;
    let series = measured
        .iter()
        .enumerate()
        .filter(|(_, (s, _))| !s.ingest_only)
        .map(|(i, (s, pts))| Series { markers: true, ..Series::line(format!("{}: learner busy", s.name), colour(i), pts.iter().map(|p| (p.0 as f64, p.3)).collect()) })
        .collect();
    let chart = against_actors("Learner utilisation (share of wall time updating) against actor processes".into(), "learner utilisation", 1.05, max_actors, series);
    crate::plot::line_chart(&out.join("scaling_learner.png"), &chart)?;
    Ok(())
}

/// The setting the model is drawn at beyond this machine (`scaling_model.png`).
fn model_setting() -> Setting {
    Setting { name: "rate limiter on, 0.25 updates per step, 8 robots".into(), robots: 8, learner_threads: 2, rate: Some(0.25), ingest_only: false, hosts: 1, actors: vec![] }
}

/// `scaling_model.png`: the model beyond this machine.
fn model_figure(costs: &Costs, cores: usize, ego_share: f64, out: &Path) -> Result<()> {
    // The model beyond this machine: 1 to 64 actors on 1, 2, 4 and 8 hosts of these cores,
    // the settings that show where a second machine pays.
    let mut series = Vec::new();
    let mut top: f64 = 1.0;
    let spread = [1usize, 2, 4, 8];
    let ratio = model_setting();
    for (i, hosts) in spread.iter().enumerate() {
        let pts: Vec<(f64, f64)> = [1usize, 2, 4, 8, 16, 32, 64]
            .iter()
            .filter(|&&n| n >= *hosts)
            .map(|&n| {
                let p = predict(costs, &Setup { hosts: *hosts, ..ratio.setup(n, cores, ego_share) });
                top = top.max(p.steps_per_s);
                (n as f64, p.steps_per_s)
            })
            .collect();
        series.push(Series { markers: true, ..Series::line(format!("{hosts} host(s) of {cores} cores"), colour(i), pts) });
    }
    let chart = LineChart {
        title: "The model: 0.25 updates per step, 8 robots a scene, up to 64 actors".into(),
        x_label: "actor processes, all hosts".into(),
        y_label: "predicted scene steps/s".into(),
        x_range: Some((0.0, 66.0)),
        y_range: (0.0, top * 1.15),
        x_ticks: 9,
        series,
    };
    crate::plot::line_chart(&out.join("scaling_model.png"), &chart)?;
    Ok(())
}
