//! `launcher eval --perturb KEY=V1,V2,...`: the same test episodes at each level of one
//! `[observation]` knob, for every method (ORCA given the same imperfect observations), and
//! what each method's collisions and success come to against the level.
//!
//! Each level is a whole evaluation on top of `--config`'s world (its tables in
//! `perturb/<KEY>=<V>/`); `robustness.csv` has one row per knob, level, method and experiment
//! (collisions summed over the robot counts, success pooled over them), `robustness.md` the
//! same as tables, and `robustness_<KEY>_collisions.png` / `_success.png` one line per method
//! and experiment, with the 95 % bootstrap interval over the seeds of a method trained with
//! several as a band.

use crate::plot::{LineChart, Series, colour};
use anyhow::{Context, Result, anyhow, bail};
use std::path::Path;
use yana_shared::config::{ObservationConfig, RunConfig};

use super::metrics::Summary;
use super::model::Model;
use super::report::distinct;
use super::stats::bootstrap_ci;
use super::suite::Part;
use super::trials::{EvalPlan, evaluate};

/// One knob and its levels, e.g. `lidar_std_m=0,0.05,0.1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Knob {
    /// The field of `[observation]`, without the section.
    pub key: String,
    /// Its levels as written (TOML values; `shared`/`perceived` for `edges`).
    pub levels: Vec<String>,
}

impl Knob {
    /// Parses `KEY=V1,V2,...` (KEY with or without `observation.`) and checks every level
    /// against `cfg`: an unknown key or a bad value is an error naming `--perturb` and the
    /// field.
    pub fn parse(spec: &str, cfg: &RunConfig) -> Result<Self> {
        let (key, values) = spec.split_once('=').ok_or_else(|| anyhow!("--perturb {spec:?}: expected KEY=V1,V2,..., e.g. lidar_std_m=0,0.05,0.1"))?;
        let key = key.trim().trim_start_matches("observation.").to_string();
        let levels: Vec<String> = values.split(',').map(|v| v.trim().to_string()).filter(|v| !v.is_empty()).collect();
        if key.is_empty() || levels.is_empty() {
            bail!("--perturb {spec:?}: expected KEY=V1,V2,..., e.g. lidar_std_m=0,0.05,0.1");
        }
        let knob = Self { key, levels };
        for l in 0..knob.levels.len() {
            knob.config(cfg, l).with_context(|| format!("--perturb {spec}"))?;
        }
        Ok(knob)
    }

    /// `cfg` with this knob at level `l`. The knob `preset` sets the whole section: `exact`
    /// (the paper's world) or `realistic` ([`ObservationConfig::realistic`]).
    pub fn config(&self, cfg: &RunConfig, l: usize) -> Result<RunConfig> {
        let value = &self.levels[l];
        if self.key == "preset" {
            let observation = match value.as_str() {
                "exact" => ObservationConfig::default(),
                "realistic" => ObservationConfig::realistic(),
                other => bail!("preset {other:?}: expected exact or realistic"),
            };
            return Ok(RunConfig { observation, ..cfg.clone() });
        }
        let value = if self.key == "edges" { format!("\"{value}\"") } else { value.clone() };
        crate::overrides::apply(cfg, &[format!("observation.{}={value}", self.key)])
    }

    /// Level `l` on the figure's x axis: its number, or its index for a word (`edges`).
    fn x(&self, l: usize) -> f64 {
        self.levels[l].parse().unwrap_or(l as f64)
    }
}

/// What one method came to on one experiment at one level, over the robot counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The method.
    pub method: String,
    /// The experiment (scenario or random test set).
    pub scenario: String,
    /// Robot counts summed over.
    pub robots: Vec<usize>,
    /// Sum of mean collisions per run over the robot counts, and its interval over seeds.
    pub collisions: (f64, Option<(f64, f64)>),
    /// Success pooled over the robot counts (weighted by robots), and its interval over seeds.
    pub success: (f64, Option<(f64, f64)>),
}

/// The points of one evaluation's rows: one per method and experiment, in row order.
pub fn points(rows: &[Summary]) -> Vec<Point> {
    distinct(rows.iter().map(|r| (r.method.clone(), r.scenario.clone())))
        .into_iter()
        .map(|(method, scenario)| {
            let of: Vec<&Summary> = rows.iter().filter(|r| r.method == method && r.scenario == scenario).collect();
            let weight: f64 = of.iter().map(|r| r.robots as f64).sum();
            let pooled = |s: &dyn Fn(&Summary) -> f64| of.iter().map(|r| s(r) * r.robots as f64).sum::<f64>() / weight;
            // Per seed, where every row has the same seeds.
            let seeds = of.iter().map(|r| r.seeds.as_ref()).collect::<Option<Vec<_>>>().filter(|v| v.iter().all(|s| s.seeds == v[0].seeds && s.seeds > 1));
            let interval = |per: &dyn Fn(usize) -> f64| seeds.as_ref().map(|v| bootstrap_ci(&(0..v[0].seeds).map(per).collect::<Vec<_>>()));
            let collisions = interval(&|k| seeds.as_ref().map_or(0.0, |v| v.iter().map(|s| s.seed_collisions[k]).sum()));
            let success = interval(&|k| seeds.as_ref().map_or(0.0, |v| v.iter().zip(&of).map(|(s, r)| s.seed_success[k] * r.robots as f64).sum::<f64>() / weight));
            Point {
                robots: of.iter().map(|r| r.robots).collect(),
                collisions: (of.iter().map(|r| r.collisions.0).sum(), collisions),
                success: (pooled(&|r| r.success_rate), success),
                method,
                scenario,
            }
        })
        .collect()
}

/// The header of `robustness.csv`.
pub const ROBUSTNESS_CSV_HEADER: [&str; 11] =
    ["knob", "level", "method", "scenario", "robots", "collisions", "collisions_ci_lo", "collisions_ci_hi", "success", "success_ci_lo", "success_ci_hi"];

/// Runs every knob's levels with `plan`'s models, parts and seed, writes the files of the
/// module's documentation into `out`, and returns each knob's points per level.
pub fn sweep(knobs: &[Knob], plan: &EvalPlan, out: &Path) -> Result<Vec<(Knob, Vec<Vec<Point>>)>> {
    let mut all = Vec::new();
    // A level whose world was evaluated already (every knob's 0 is the exact world) is not
    // run again: its tables are copied.
    let mut done: Vec<(RunConfig, std::path::PathBuf, Vec<Point>)> = Vec::new();
    for knob in knobs {
        let mut per_level = Vec::new();
        for l in 0..knob.levels.len() {
            let cfg = knob.config(plan.cfg, l)?;
            let dir = out.join("perturb").join(format!("{}={}", knob.key, knob.levels[l]));
            if let Some((_, before, pts)) = done.iter().find(|(c, _, _)| c.observation == cfg.observation) {
                tracing::info!("--perturb {}={}: the same world as {}, not run again", knob.key, knob.levels[l], before.display());
                std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
                for f in ["eval.csv", "eval.md"] {
                    std::fs::copy(before.join(f), dir.join(f)).with_context(|| format!("cannot copy {} into {}", before.join(f).display(), dir.display()))?;
                }
                per_level.push(pts.clone());
                continue;
            }
            tracing::info!("--perturb {}={}: evaluating into {}", knob.key, knob.levels[l], dir.display());
            let rows = evaluate(&EvalPlan { cfg: &cfg, out: &dir, record: None, ..*plan })?;
            let pts = points(&rows);
            done.push((cfg, dir, pts.clone()));
            per_level.push(pts);
        }
        all.push((knob.clone(), per_level));
    }
    write(&all, out)?;
    Ok(all)
}

fn write(all: &[(Knob, Vec<Vec<Point>>)], out: &Path) -> Result<()> {
    let f = |v: f64| format!("{v:.4}");
    let ci = |c: Option<(f64, f64)>| c.map_or([String::new(), String::new()], |(lo, hi)| [f(lo), f(hi)]);
    let mut rows = Vec::new();
    let mut md = String::new();
    for (knob, levels) in all {
        md += &format!("\n## observation.{}\n\nSummed mean collisions per run over the robot counts (95 % interval over seeds), then success:\n\n| method | experiment |", knob.key);
        for l in &knob.levels {
            md += &format!(" {l} |");
        }
        md += "\n|---|---|";
        md += &"---|".repeat(knob.levels.len());
        md += "\n";
        for (l, points) in levels.iter().enumerate() {
            for p in points {
                let robots = p.robots.iter().map(usize::to_string).collect::<Vec<_>>().join("+");
                let mut r = vec![knob.key.clone(), knob.levels[l].clone(), p.method.clone(), p.scenario.clone(), robots, f(p.collisions.0)];
                r.extend(ci(p.collisions.1));
                r.push(f(p.success.0));
                r.extend(ci(p.success.1));
                rows.push(r);
            }
        }
        for p in &levels[0] {
            md += &format!("| {} | {} |", p.method, p.scenario);
            for points in levels {
                let q = points.iter().find(|q| q.method == p.method && q.scenario == p.scenario);
                md += &match q {
                    Some(q) => match q.collisions.1 {
                        Some((lo, hi)) => format!(" {:.2} [{lo:.2}, {hi:.2}]; {:.3} |", q.collisions.0, q.success.0),
                        None => format!(" {:.2}; {:.3} |", q.collisions.0, q.success.0),
                    },
                    None => " |".into(),
                };
            }
            md += "\n";
        }
        figures(knob, levels, out)?;
    }
    let csv = out.join("robustness.csv");
    yana_shared::run::write_atomic(&csv, yana_shared::csv_file::to_string(&ROBUSTNESS_CSV_HEADER, rows).as_bytes()).with_context(|| format!("cannot write {}", csv.display()))?;
    let path = out.join("robustness.md");
    yana_shared::run::write_atomic(&path, format!("# Robustness: the same test episodes at each level of one `[observation]` knob\n{md}").as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// `launcher eval --replot`: the figures again from the `robustness.csv` in `out`.
pub fn replot(out: &Path) -> Result<()> {
    let csv = out.join("robustness.csv");
    let t = yana_shared::csv_file::read(&csv)?;
    let col = |n: &str| t.column(n);
    let (knob, level, method, scenario, robots) = (col("knob")?, col("level")?, col("method")?, col("scenario")?, col("robots")?);
    let (c, c_lo, c_hi, s, s_lo, s_hi) = (col("collisions")?, col("collisions_ci_lo")?, col("collisions_ci_hi")?, col("success")?, col("success_ci_lo")?, col("success_ci_hi")?);
    let num = |r: &[String], k: usize| r[k].parse::<f64>().with_context(|| format!("{}: {} is not a number", csv.display(), t.header[k]));
    let ci = |r: &[String], lo: usize, hi: usize| r[lo].parse::<f64>().ok().zip(r[hi].parse::<f64>().ok());
    let mut all: Vec<(Knob, Vec<Vec<Point>>)> = Vec::new();
    for r in &t.rows {
        let point = Point {
            method: r[method].clone(),
            scenario: r[scenario].clone(),
            robots: r[robots].split('+').filter_map(|k| k.parse().ok()).collect(),
            collisions: (num(r, c)?, ci(r, c_lo, c_hi)),
            success: (num(r, s)?, ci(r, s_lo, s_hi)),
        };
        if !all.iter().any(|(k, _)| k.key == r[knob]) {
            all.push((Knob { key: r[knob].clone(), levels: Vec::new() }, Vec::new()));
        }
        let (k, levels) = all.iter_mut().find(|(k, _)| k.key == r[knob]).expect("just added");
        let l = match k.levels.iter().position(|v| *v == r[level]) {
            Some(l) => l,
            None => {
                k.levels.push(r[level].clone());
                levels.push(Vec::new());
                k.levels.len() - 1
            }
        };
        levels[l].push(point);
    }
    for (knob, levels) in &all {
        figures(knob, levels, out).with_context(|| format!("figures of {}", csv.display()))?;
    }
    Ok(())
}

/// `robustness_<key>_collisions.png` and `robustness_<key>_success.png`.
fn figures(knob: &Knob, levels: &[Vec<Point>], out: &Path) -> Result<()> {
    let Some(first) = levels.first() else { return Ok(()) };
    let methods = distinct(first.iter().map(|p| p.method.as_str()));
    let scenarios = distinct(first.iter().map(|p| p.scenario.as_str()));
    let words = knob.levels.iter().any(|l| l.parse::<f64>().is_err());
    let x_label = if words {
        format!("observation.{} ({})", knob.key, knob.levels.iter().enumerate().map(|(i, l)| format!("{i} = {l}")).collect::<Vec<_>>().join(", "))
    } else {
        format!("observation.{}", knob.key)
    };
    for (metric, file, title, y_label) in [
        (0, "collisions", "Collisions against the noise level", "sum over robot counts of mean collisions per episode"),
        (1, "success", "Success against the noise level", "success rate (robots at their goal / robots)"),
    ] {
        let mut series = Vec::new();
        let mut top: f64 = if metric == 0 { 0.5 } else { 1.0 };
        for (mi, m) in methods.iter().enumerate() {
            for (si, s) in scenarios.iter().enumerate() {
                let mut points = Vec::new();
                let mut band = Vec::new();
                for (l, pts) in levels.iter().enumerate() {
                    let Some(p) = pts.iter().find(|p| p.method == *m && p.scenario == *s) else { continue };
                    let (v, ci) = if metric == 0 { p.collisions } else { p.success };
                    points.push((knob.x(l), v));
                    top = top.max(v);
                    if let Some((lo, hi)) = ci {
                        band.push((knob.x(l), lo, hi));
                        top = top.max(hi);
                    }
                }
                let name = if scenarios.len() > 1 { format!("{m}, {s}") } else { m.to_string() };
                series.push(Series { band, dashed: si > 0, markers: true, ..Series::line(name, colour(mi), points) });
            }
        }
        let chart = LineChart {
            title: format!("{title}: observation.{}", knob.key),
            x_label: x_label.clone(),
            y_label: y_label.into(),
            x_range: None,
            y_range: (0.0, if metric == 0 { top * 1.1 } else { 1.0 }),
            x_ticks: knob.levels.len().max(2),
            series,
        };
        crate::plot::line_chart(&out.join(format!("robustness_{}_{file}.png", knob.key)), &chart)?;
    }
    Ok(())
}

/// `launcher eval --perturb`: `parts` (or only the part named `only`: with `--suite standard`,
/// its random test episodes) at each level of each knob.
pub fn run(specs: &[String], models: &[Model], parts: &[Part], only: Option<&str>, cfg: &RunConfig, args: &crate::cli::EvalArgs) -> Result<()> {
    let knobs = specs.iter().map(|s| Knob::parse(s, cfg)).collect::<Result<Vec<_>>>()?;
    let plan = EvalPlan { models, parts, repeats: args.repeats, seed: args.seed, cfg, out: &args.out, record: None, only, waypoints: args.waypoints.then_some(args.waypoint_reach_m) };
    let start = std::time::Instant::now();
    let all = sweep(&knobs, &plan, &args.out)?;
    for (knob, levels) in &all {
        println!("observation.{}: {}", knob.key, knob.levels.join(", "));
        for p in &levels[0] {
            let line: Vec<String> = levels
                .iter()
                .filter_map(|pts| pts.iter().find(|q| q.method == p.method && q.scenario == p.scenario).map(|q| format!("{:.2}", q.collisions.0)))
                .collect();
            println!("  {} on {}: collisions {}", p.method, p.scenario, line.join(" → "));
        }
    }
    tracing::info!("robustness sweep in {:.1} s; robustness.csv, robustness.md and robustness_*.png in {}", start.elapsed().as_secs_f64(), args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replot_draws_the_same_figures_from_the_csv() {
        let point = |m: &str, x: &str, c: f64, ci: Option<(f64, f64)>| Point { method: m.into(), scenario: x.into(), robots: vec![2, 3], collisions: (c, ci), success: (0.9 - c / 10.0, ci.map(|_| (0.8, 0.95))) };
        let levels = |f: f64| vec![point("YANA", "random", 1.0 * f, Some((0.8 * f, 1.2 * f))), point("ORCA", "random", 0.5 + f, None), point("ORCA", "random-strangers", 1.5 + f, None)];
        let all = vec![(Knob { key: "edge_loss".into(), levels: vec!["0".into(), "0.5".into()] }, vec![levels(1.0), levels(2.0)])];
        let dir = std::env::temp_dir().join(format!("yana-robustness-replot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        write(&all, &dir).expect("written");
        let png = |f: &str| std::fs::read(dir.join(f)).expect(f);
        let drawn = (png("robustness_edge_loss_collisions.png"), png("robustness_edge_loss_success.png"));
        std::fs::remove_file(dir.join("robustness_edge_loss_collisions.png")).expect("removed");
        replot(&dir).expect("redrawn");
        assert_eq!((png("robustness_edge_loss_collisions.png"), png("robustness_edge_loss_success.png")), drawn);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_knob_parses_and_a_bad_level_names_the_flag_and_the_field() {
        let cfg = RunConfig::default();
        let k = Knob::parse("observation.lidar_std_m=0, 0.05,0.1", &cfg).expect("parses");
        assert_eq!((k.key.as_str(), k.levels.len()), ("lidar_std_m", 3));
        assert_eq!(k.config(&cfg, 1).expect("level").observation.lidar_std_m, 0.05);
        let e = Knob::parse("edges=shared,perceived", &cfg).expect("words");
        assert_eq!(e.config(&cfg, 1).expect("level").observation.edges, yana_shared::config::EdgeSource::Perceived);
        assert_eq!((e.x(0), e.x(1)), (0.0, 1.0));
        let p = Knob::parse("preset=exact,realistic", &cfg).expect("presets");
        assert_eq!(p.config(&cfg, 1).expect("level").observation, ObservationConfig::realistic());
        assert!(Knob::parse("preset=noisy", &cfg).is_err());
        for bad in ["edge_loss=0,2", "no_such_knob=1", "lidar_std_m", "lidar_std_m="] {
            let msg = format!("{:#}", Knob::parse(bad, &cfg).expect_err(bad));
            assert!(msg.contains("--perturb"), "{bad}: {msg}");
        }
        let msg = format!("{:#}", Knob::parse("edge_loss=0,2", &cfg).expect_err("range"));
        assert!(msg.contains("observation.edge_loss"), "{msg}");
    }
}
