//! The evaluator process: evaluates the weights that close each epoch on the fixed seeded
//! episodes of [`crate::evaluate`], appends the result to `epochs.csv`, keeps the best model
//! so far in `best/` (written atomically, so a crash never leaves half a model there), and
//! keeps each epoch's weights in `snapshots/` for the checkpoint choice after training.
//!
//! It sends the launcher a heartbeat (a report from [`ipc::EVALUATOR_ID`]) at least every
//! second, between evaluation episodes too, so that a hung evaluator is found and restarted.
//! An epoch whose closing weights it never saw (it was down, or busy with an earlier one) gets
//! a row with status `missed` in `epochs.csv`.

use crate::evaluate::{EvalSummary, evaluate_with};
use crate::policy::Policy;
use crate::shield::Shielded;
use anyhow::{Context, Result, anyhow};
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::csv_file::{Appender, CsvTable};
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
    let mut policy = Policy::new(NetConfig::from(&cfg.td3));
    let start = Instant::now();
    let parent = ParentWatch::new();
    // The last epoch with a row in epochs.csv (a restarted evaluator goes on after it).
    let mut last_epoch = last_row_epoch(&paths);
    let mut best = f32::NEG_INFINITY;
    if paths.best_info().exists() {
        // Resuming a run: only beat what is already there. A damaged file is an error, not a
        // best score of minus infinity that the next evaluation would silently replace.
        best = ModelInfo::load(&paths.best_info())?.score.unwrap_or(best);
    }
    // Once told to stop, it stays stopping: it evaluates the closing weights it already has
    // (a run's last, partial epoch is published just before the stop), then exits.
    let mut stop = false;
    loop {
        beat();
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
                tracing::warn!("epoch {missed} was not evaluated (its closing weights never reached this evaluator)");
                append_missed(&paths, missed)?;
            }
            policy.load(h.version, &bytes)?;
            // Every epoch's closing weights, for the checkpoint choice after training.
            std::fs::create_dir_all(paths.snapshots_dir()).with_context(|| format!("cannot create {}", paths.snapshots_dir().display()))?;
            write_atomic(&paths.snapshot(h.epoch), &bytes).with_context(|| format!("cannot write {}", paths.snapshot(h.epoch).display()))?;
            let summary = if cfg.shield.enabled {
                evaluate_with(&mut Shielded::behind(&mut policy, crate::shield::Shield::of(&cfg)), &cfg, cfg.runner.eval_episodes, &mut beat)?
            } else {
                evaluate_with(&mut policy, &cfg, cfg.runner.eval_episodes, &mut beat)?
            };
            append_eval(&paths, &h, &summary, start.elapsed().as_secs_f64())?;
            if summary.score() > best {
                best = summary.score();
                write_atomic(&paths.best_actor(), &bytes)?;
                let info = ModelInfo {
                    edge_embedder: h.edge_embedder == 1,
                    shield: cfg.shield.enabled,
                    shield_robots: cfg.shield.robots,
                    shield_room: cfg.shield.room,
                    version: Some(h.version),
                    epoch: Some(h.epoch),
                    updates: Some(h.updates),
                    score: Some(summary.score()),
                    success_rate: Some(summary.success_rate()),
                    collision_rate: Some(summary.collision_rate()),
                    sources: None,
                    chosen_by: None,
                    ..ModelInfo::of_net(NetConfig::from(&cfg.td3))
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

/// The columns of `epochs.csv`; `status` is `ok`, or `missed` for an epoch that was not
/// evaluated (its other columns then empty).
pub const EVAL_HEADER: [&str; 11] =
    ["epoch", "version", "updates", "episodes", "robot_episodes", "success_rate", "collision_rate", "timeout_rate", "mean_return", "wall_s", "status"];

/// The epochs of the rows of a run's `epochs.csv`, in file order, each with whether it was
/// missed (status `missed`) rather than evaluated; none if there is no file (or it cannot be
/// read).
pub fn eval_epochs(paths: &RunPaths) -> Vec<(u32, bool)> {
    let Ok(t) = yana_shared::csv_file::read(&paths.epochs()) else { return Vec::new() };
    let (Ok(e), status) = (t.column("epoch"), t.column("status").ok()) else { return Vec::new() };
    t.rows
        .iter()
        .filter_map(|r| Some((CsvTable::field(r, e).parse().ok()?, status.is_some_and(|s| CsvTable::field(r, s) == "missed"))))
        .collect()
}

/// The epoch of the last row of `epochs.csv`, or 0.
fn last_row_epoch(paths: &RunPaths) -> u32 {
    eval_epochs(paths).iter().map(|&(e, _)| e).max().unwrap_or(0)
}

/// Appends one row (and the header to a new file). A file of an older run without the
/// `status` column gets rows without it.
fn append_row(paths: &RunPaths, mut row: Vec<String>, status: &str) -> Result<()> {
    let mut f = Appender::open(&paths.epochs(), &EVAL_HEADER)?;
    if f.header().last().map(String::as_str) == Some("status") {
        row.push(status.to_string());
    }
    f.write(&row)?;
    f.flush()?;
    Ok(())
}

fn append_eval(paths: &RunPaths, h: &WeightsHeader, s: &EvalSummary, wall_s: f64) -> Result<()> {
    let row = vec![
        h.epoch.to_string(),
        h.version.to_string(),
        h.updates.to_string(),
        s.episodes.to_string(),
        s.robot_episodes.to_string(),
        format!("{:.4}", s.success_rate()),
        format!("{:.4}", s.collision_rate()),
        format!("{:.4}", s.timeout_rate()),
        format!("{:.3}", s.mean_return),
        format!("{wall_s:.1}"),
    ];
    append_row(paths, row, "ok")
}

fn append_missed(paths: &RunPaths, epoch: u32) -> Result<()> {
    let mut row = vec![String::new(); EVAL_HEADER.len() - 1];
    row[0] = epoch.to_string();
    append_row(paths, row, "missed")
}
