//! The trial runner of `launcher eval`: every experiment of a plan, in parallel over its
//! repeats, then the tables and the trajectory figures.

use crate::evaluate::suite::Part;
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::path::Path;
use yana_actor::sim::scenario::Scenario;
use yana_actor::trial::{Perturbation, Trial, run_trial_guided};
use yana_shared::config::RunConfig;
use yana_shared::rng::{Rng, Stream};
use super::curves::learning_curves;
use super::metrics::{Summary, aggregate_seeds, summarise};
use super::model::Model;
use super::report::{file_safe, parts_markdown, to_csv};

/// Options of one evaluation.
pub struct EvalPlan<'a> {
    /// Models to compare.
    pub models: &'a [Model],
    /// What to run: experiments and their robot counts ([`Part::of_scenarios`] for one list
    /// of scenarios, [`crate::evaluate::suite::standard`] for `--suite standard`).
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
    /// Run only the part of this name; the others keep their experiments' indices (and so
    /// every trial its seed), as in the whole plan.
    pub only: Option<&'a str>,
    /// Every robot follows a global path on the static map, its goal at most this far along
    /// the bearing of the next waypoint (`--waypoints`, `--waypoint-reach-m`;
    /// [`yana_actor::trial::run_trial_guided`]).
    pub waypoints: Option<f32>,
}

/// Runs every experiment (in parallel over runs) and writes `eval.csv`, `eval.md` and a
/// trajectory figure per method, part and robot count into `plan.out`.
pub fn evaluate(plan: &EvalPlan) -> Result<Vec<Summary>> {
    std::fs::create_dir_all(plan.out).with_context(|| format!("cannot create {}", plan.out.display()))?;
    let mut rows = Vec::new();
    // Experiment indices run on across parts: each trial's seed stream is its own.
    let mut first = 0;
    let runs = |part: &Part| plan.only.is_none_or(|n| part.name.as_deref() == Some(n));
    for part in plan.parts {
        if !runs(part) {
            first += part.experiments.len();
            continue;
        }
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
    let shown: Vec<Part> = plan.parts.iter().filter(|p| runs(p)).cloned().collect();
    yana_shared::run::write_atomic(&md, parts_markdown(&rows, &shown).as_bytes()).with_context(|| format!("cannot write {}", md.display()))?;
    Ok(rows)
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
                let trial = run_trial_guided(controller.as_mut(), plan.cfg, &sc.layout(k), seed, &Perturbation::default(), observer, plan.waypoints);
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
    let title = format!("{}: {k} robot{}, first repeat of each experiment", model.name, if k == 1 { "" } else { "s" });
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
