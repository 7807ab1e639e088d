//! The evaluator process: evaluates the weights that close each epoch on the fixed seeded
//! episodes of [`crate::evaluate`], appends the result to `eval.csv`, keeps the best model
//! so far in `best/` (written atomically, so a crash never leaves half a model there), and
//! keeps each epoch's weights in `snapshots/` for the checkpoint choice after training.
//!
//! It sends the launcher a heartbeat (a report from [`ipc::EVALUATOR_ID`]) at least every
//! second, between evaluation episodes too, so that a hung evaluator is found and restarted.
//! An epoch whose closing weights it never saw (it was down, or busy with an earlier one) gets
//! a row with status `missed` in `eval.csv`.

use crate::evaluate::{EvalSummary, evaluate_with};
use crate::policy::Policy;
use anyhow::{Context, Result, anyhow};
use std::io::Write;
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::ipc::{self, ActorReport, ReportKind, RunServices, WeightsHeader};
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
    let heartbeat = ipc::heartbeat_publisher(&svc.reports)?;
    let mut last_beat: Option<Instant> = None;
    let mut beat = move || {
        if last_beat.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            let _ = heartbeat.send_copy(ActorReport { kind: ReportKind::Heartbeat as u32, actor_id: ipc::EVALUATOR_ID, ..ActorReport::default() });
            last_beat = Some(Instant::now());
        }
    };
    let mut policy = Policy::new(NetConfig { edge_embedder: cfg.td3.edge_embedder });
    let start = Instant::now();
    let parent = ParentWatch::new();
    // The last epoch with a row in eval.csv (a restarted evaluator goes on after it).
    let mut last_epoch = last_row_epoch(&paths);
    let mut best = f32::NEG_INFINITY;
    if paths.best_info().exists() {
        // Resuming a run: only beat what is already there. A damaged file is an error, not a
        // best score of minus infinity that the next evaluation would silently replace.
        best = ModelInfo::load(&paths.best_info())?.score.unwrap_or(best);
    }
    loop {
        beat();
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
            for missed in last_epoch + 1..h.epoch {
                eprintln!("evaluator: epoch {missed} was not evaluated (its closing weights never reached this evaluator)");
                append_missed(&paths, missed)?;
            }
            policy.load(h.version, &bytes)?;
            // Every epoch's closing weights, for the checkpoint choice after training.
            std::fs::create_dir_all(paths.dir.join("snapshots")).with_context(|| format!("cannot create {}", paths.dir.join("snapshots").display()))?;
            write_atomic(&paths.snapshot(h.epoch), &bytes).with_context(|| format!("cannot write {}", paths.snapshot(h.epoch).display()))?;
            let summary = evaluate_with(&mut policy, &cfg, cfg.runner.eval_episodes, &mut beat)?;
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
                    chosen_by: None,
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

/// The columns of `eval.csv`; `status` is `ok`, or `missed` for an epoch that was not
/// evaluated (its other columns then empty).
pub const EVAL_HEADER: &str = "epoch,version,updates,episodes,robot_episodes,success_rate,collision_rate,timeout_rate,mean_return,wall_s,status";

/// The epochs of the rows of a run's `eval.csv`, in file order, each with whether it was
/// missed (status `missed`) rather than evaluated; none if there is no file.
pub fn eval_epochs(paths: &RunPaths) -> Vec<(u32, bool)> {
    let text = std::fs::read_to_string(paths.eval()).unwrap_or_default();
    text.lines().skip(1).filter_map(|l| Some((l.split(',').next()?.parse().ok()?, l.ends_with(",missed")))).collect()
}

/// The epoch of the last row of `eval.csv`, or 0.
fn last_row_epoch(paths: &RunPaths) -> u32 {
    eval_epochs(paths).iter().map(|&(e, _)| e).max().unwrap_or(0)
}

/// Appends one row (and the header to a new file). A file of an older run without the
/// `status` column gets rows without it.
fn append_row(paths: &RunPaths, row: &str, status: &str) -> Result<()> {
    let path = paths.eval();
    let header = std::fs::read_to_string(&path).ok().and_then(|t| t.lines().next().map(str::to_string));
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).with_context(|| format!("cannot append to {}", path.display()))?;
    let with_status = header.as_deref().is_none_or(|h| h.ends_with(",status"));
    if header.is_none() {
        writeln!(f, "{EVAL_HEADER}").with_context(|| format!("cannot append to {}", path.display()))?;
    }
    let line = if with_status { format!("{row},{status}") } else { row.to_string() };
    writeln!(f, "{line}").with_context(|| format!("cannot append to {}", path.display()))?;
    Ok(())
}

fn append_eval(paths: &RunPaths, h: &WeightsHeader, s: &EvalSummary, wall_s: f64) -> Result<()> {
    let row = format!(
        "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.1}",
        h.epoch, h.version, h.updates, s.episodes, s.robot_episodes, s.success_rate(), s.collision_rate(),
        s.timeout_rate(), s.mean_return, wall_s
    );
    append_row(paths, &row, "ok")
}

fn append_missed(paths: &RunPaths, epoch: u32) -> Result<()> {
    append_row(paths, &format!("{epoch},,,,,,,,,"), "missed")
}
