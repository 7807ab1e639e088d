//! Evaluating models: `launcher eval` (every scenario × robot count × repeat, every robot
//! driven by a trained model; the paper's metrics, Tables 4–6, as CSV and markdown, and
//! trajectory figures), `launcher validate` (seeded random episodes of a run's own sets) and
//! `launcher select` (the checkpoint choice after training).
//!
//! | room | what |
//! |---|---|
//! | [`model`] | the models: a network's weights, or ORCA |
//! | [`suite`], [`scenarios`] | what is run: parts of experiments; the scenario catalogue |
//! | [`trials`] | the trial runner |
//! | [`metrics`], [`stats`] | what an experiment came to; means, deviations, bootstrap intervals |
//! | [`report`] | `eval.csv` and `eval.md` |
//! | [`robustness`] | `--perturb`: every method at each level of an `[observation]` knob |
//! | [`curves`] | the learning curves of the models' runs |
//! | [`validate`], [`select`] | `launcher validate`, `launcher select` |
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

pub(crate) mod check;
pub(crate) mod curves;
pub(crate) mod metrics;
pub(crate) mod model;
pub(crate) mod report;
pub(crate) mod robustness;
pub(crate) mod scenarios;
pub(crate) mod select;
pub(crate) mod stats;
pub(crate) mod suite;
pub(crate) mod trials;
pub(crate) mod validate;
#[cfg(test)]
mod tests;

pub use model::{Method, Model, ORCA};

use anyhow::{Result, bail};
use report::parts_markdown;
use scenarios::load_scenarios;
use trials::{EvalPlan, evaluate};

/// `launcher eval`.
pub fn run(args: &crate::cli::EvalArgs) -> Result<()> {
    if args.replot {
        return robustness::replot(&args.out);
    }
    let cfg = yana_shared::config::RunConfig::load_or_default(args.config.as_deref())?;
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if let Some(&k) = args.robots.iter().find(|&&k| k == 0 || k > yana_shared::MAX_AGENTS) {
        bail!("--robots {k}: each count must be in 1..={}", yana_shared::MAX_AGENTS);
    }
    let models: Vec<Model> = args.models.iter().map(|m| Model::load_all(m)).collect::<Result<Vec<_>>>()?.into_iter().flatten().collect();
    let parts = match args.suite {
        Some(crate::cli::Suite::Standard) => suite::standard(&cfg)?,
        Some(crate::cli::Suite::Crowd) => suite::crowd(false),
        Some(crate::cli::Suite::CrowdValidation) => suite::crowd(true),
        None => vec![suite::Part::of_scenarios(load_scenarios(args.scenarios.as_deref(), &cfg)?, &args.robots)],
    };
    if args.suite.is_none() {
        for (name, asked, has) in parts.iter().flat_map(suite::Part::short_scenarios) {
            tracing::warn!("scenario {name} has {has} robots: --robots {asked} runs it with its {has} (its rows say {has})");
        }
    }
    if !args.perturb.is_empty() {
        // The standard suite's random test episodes only (the study's test of robustness),
        // each trial with the seed it has in the whole suite.
        let only = args.suite.is_some().then_some("random");
        return robustness::run(&args.perturb, &models, &parts, only, &cfg, args);
    }
    let start = std::time::Instant::now();
    let rows = evaluate(&EvalPlan {
        models: &models,
        parts: &parts,
        repeats: args.repeats,
        seed: args.seed,
        cfg: &cfg,
        out: &args.out,
        record: args.record.as_deref().map(|dir| (dir, crate::record::SceneStyle { robot_radius: cfg.sim.robot_radius, lidar: args.lidar })),
        only: None,
        waypoints: args.waypoints.then_some(args.waypoint_reach_m),
    })?;
    println!("{}", parts_markdown(&rows, &parts));
    tracing::info!(
        "{} experiments in {:.1} s ({} repeats of each scenario); eval.csv, eval.md and trajectories_*.png in {}",
        rows.len(), start.elapsed().as_secs_f64(), args.repeats, args.out.display()
    );
    Ok(())
}
