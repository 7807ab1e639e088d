//! The evaluator process: evaluates the weights that close each epoch on the fixed seeded
//! episodes of [`crate::evaluate`], appends the result to `eval.csv`, and keeps the best model
//! so far in `best/` (written atomically, so a crash never leaves half a model there).

use crate::evaluate::{EvalSummary, evaluate};
use crate::policy::Policy;
use anyhow::{Result, anyhow};
use std::io::Write;
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::ipc::{self, RunServices, WeightsHeader};
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;
use yana_shared::run::{ParentWatch, RunPaths, write_atomic};

/// Runs the evaluator of run `run_id` in `run_dir` until the run stops.
pub fn run(run_dir: &std::path::Path, run_id: &str) -> Result<()> {
    let paths = RunPaths::new(run_dir);
    let cfg = RunConfig::load(&paths.config())?;
    ipc::quiet_logs();
    let node = ipc::node("evaluator")?;
    let svc = RunServices::open(&node, run_id)?;
    let weights = ipc::weights_subscriber(&svc.weights)?;
    let control = ipc::control_subscriber(&svc.control)?;
    let wake = ipc::wake_listener(&svc.wake_actors)?;
    let mut policy = Policy::new(NetConfig { edge_embedder: cfg.td3.edge_embedder });
    let start = Instant::now();
    let parent = ParentWatch::new();
    let mut last_epoch = 0u32;
    let mut best = f32::NEG_INFINITY;
    if paths.best_info().exists() {
        // Resuming a run: only beat what is already there. A damaged file is an error, not a
        // best score of minus infinity that the next evaluation would silently replace.
        best = ModelInfo::load(&paths.best_info())?.score.unwrap_or(best);
    }
    loop {
        let mut stop = false;
        while let Some(c) = control.receive().map_err(|e| anyhow!("{e:?}"))? {
            stop |= c.stop != 0;
        }
        stop |= node.wait(Duration::ZERO).is_err() || parent.parent_gone();
        let mut closing: Option<(WeightsHeader, Vec<u8>)> = None;
        while let Some(s) = weights.receive().map_err(|e| anyhow!("{e:?}"))? {
            let h = *s.user_header();
            if h.epoch > last_epoch {
                closing = Some((h, s.payload().to_vec()));
            }
        }
        if let Some((h, bytes)) = closing {
            policy.load(h.version, &bytes)?;
            let summary = evaluate(&mut policy, &cfg, cfg.runner.eval_episodes)?;
            append_eval(&paths, &h, &summary, start.elapsed().as_secs_f64())?;
            if summary.score() > best {
                best = summary.score();
                write_atomic(&paths.best_actor(), &bytes)?;
                let info = ModelInfo {
                    edge_embedder: h.edge_embedder == 1,
                    version: Some(h.version),
                    epoch: Some(h.epoch),
                    updates: Some(h.updates),
                    score: Some(summary.score()),
                    success_rate: Some(summary.success_rate()),
                    collision_rate: Some(summary.collision_rate()),
                    sources: None,
                };
                info.save(&paths.best_info(), "the best evaluation so far; weights in actor.bpk")?;
            }
            last_epoch = h.epoch;
            continue;
        }
        if stop {
            return Ok(());
        }
        let _ = wake.timed_wait(|_| {}, Duration::from_millis(200));
    }
}

fn append_eval(paths: &RunPaths, h: &WeightsHeader, s: &EvalSummary, wall_s: f64) -> Result<()> {
    let path = paths.eval();
    let new = !path.exists();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path)
        .map_err(|e| anyhow!("cannot append to {}: {e}", path.display()))?;
    if new {
        writeln!(f, "epoch,version,updates,episodes,robot_episodes,success_rate,collision_rate,timeout_rate,mean_return,wall_s")?;
    }
    writeln!(
        f,
        "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.1}",
        h.epoch, h.version, h.updates, s.episodes, s.robot_episodes, s.success_rate(), s.collision_rate(),
        s.timeout_rate(), s.mean_return, wall_s
    )?;
    Ok(())
}
