//! `launcher select`: the checkpoint choice after training, by a validation set.
//!
//! The evaluator scores every epoch's closing weights on the run's evaluation episodes
//! (`runner.eval_episodes`, 10 by default, 100 in the recipes), too few to tell good epochs
//! apart: it only nominates. Here the `runner.select_candidates` epochs with the best
//! evaluation scores, and the last epoch, are scored again on `runner.select_episodes`
//! validation episodes ([`EpisodeSet::Validation`]: drawn like training episodes from the run
//! seed, a set of their own, never the test scenarios of `launcher eval`), and the best of them
//! becomes `best/`. Every candidate sees the same episodes, so their differences are measured
//! far more precisely than their scores; `selection.csv` states both noises: each score's
//! standard error and that of the chosen one's lead over the runner-up (bootstrap over
//! episodes, paired).
//!
//! The launcher runs it when a training run finishes its budget; `launcher select --run-dir`
//! runs it on any run directory with `snapshots/` (again after a resume, say).

use crate::evaluate::Model;
use crate::evaluate::validate;
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use yana_actor::evaluate::{EpisodeSet, EvalSummary};
use yana_shared::config::RunConfig;
use yana_shared::csv_file::{self, CsvTable};
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;
use yana_shared::run::{RunPaths, write_atomic};

/// Arguments of `launcher select`.
#[derive(Debug, Clone, clap::Args)]
pub struct SelectArgs {
    /// The run directory (its `epochs.csv`, `snapshots/` and `config.toml` are read; `best/`
    /// and `selection.csv` are written).
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Candidates besides the last epoch (overrides `runner.select_candidates`).
    #[arg(long)]
    pub candidates: Option<u32>,
    /// Validation episodes per candidate (overrides `runner.select_episodes`).
    #[arg(long)]
    pub episodes: Option<u32>,
}

/// One candidate's validation.
#[derive(Clone, Debug, PartialEq)]
pub struct Scored {
    /// The epoch whose closing weights these are.
    pub epoch: u32,
    /// Their weights version.
    pub version: u64,
    /// Critic updates before them.
    pub updates: u64,
    /// The score the evaluator gave them (its episodes).
    pub eval_score: f32,
    /// What the validation episodes came to.
    pub summary: EvalSummary,
    /// Standard error of the validation score (bootstrap over episodes).
    pub score_se: f64,
}

/// The checkpoint choice of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// The candidates in the order they were scored (by evaluation score, best first; the last
    /// epoch last if it was not among them).
    pub candidates: Vec<Scored>,
    /// Index of the chosen one in `candidates`.
    pub chosen: usize,
    /// Standard error of the chosen one's lead in score over the runner-up, paired over the
    /// same episodes; `None` with a single candidate.
    pub lead_se: Option<f64>,
}

impl Selection {
    /// The chosen candidate.
    pub fn best(&self) -> &Scored {
        &self.candidates[self.chosen]
    }

    /// The best of the others, by validation score.
    pub fn runner_up(&self) -> Option<&Scored> {
        self.candidates.iter().enumerate().filter(|(i, _)| *i != self.chosen).map(|(_, c)| c).max_by(|a, b| order(a, b))
    }

    /// One line for the launcher's log and `model.toml`.
    pub fn describe(&self) -> String {
        let b = self.best();
        let lead = match (self.runner_up(), self.lead_se) {
            (Some(r), Some(se)) => format!("; runner-up epoch {} scored {:.4}, lead {:.4} ± {:.4} (SE, paired)", r.epoch, r.summary.score(), b.summary.score() - r.summary.score(), se),
            _ => String::new(),
        };
        format!(
            "epoch {} chosen by {} validation episodes ({} robot-episodes) among {} candidates: score {:.4} ± {:.4} (SE), success {:.4}, collisions {:.4}{lead}",
            b.epoch, b.summary.episodes, b.summary.robot_episodes, self.candidates.len(), b.summary.score(), b.score_se,
            b.summary.success_rate(), b.summary.collision_rate()
        )
    }
}

/// Higher validation score first; on a tie fewer collisions, then the later epoch.
fn order(a: &Scored, b: &Scored) -> std::cmp::Ordering {
    validate::better(&a.summary, &b.summary).then(a.epoch.cmp(&b.epoch))
}

/// A row of `epochs.csv` that was evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
struct EvalRow {
    epoch: u32,
    version: u64,
    updates: u64,
    score: f32,
}

/// The evaluated rows of a run's `epochs.csv` (columns found by name, so files with and
/// without the `status` column read alike); none if the evaluator never wrote the file.
fn eval_rows(paths: &RunPaths) -> Result<Vec<EvalRow>> {
    if !paths.epochs().exists() {
        return Ok(Vec::new());
    }
    let t = csv_file::read(&paths.epochs())?;
    let (e, v, u, s, c) = (t.column("epoch")?, t.column("version")?, t.column("updates")?, t.column("success_rate")?, t.column("collision_rate")?);
    let status = t.column("status").ok();
    let mut rows = Vec::new();
    for (n, f) in t.rows.iter().enumerate() {
        if status.is_some_and(|i| CsvTable::field(f, i) != "ok") {
            continue;
        }
        let get = |i: usize| CsvTable::field(f, i);
        let bad = |name: &str| format!("{}: record {}: bad `{name}`", t.path.display(), n + 1);
        rows.push(EvalRow {
            epoch: get(e).parse().with_context(|| bad("epoch"))?,
            version: get(v).parse().with_context(|| bad("version"))?,
            updates: get(u).parse().with_context(|| bad("updates"))?,
            score: get(s).parse::<f32>().with_context(|| bad("success_rate"))? - get(c).parse::<f32>().with_context(|| bad("collision_rate"))?,
        });
    }
    Ok(rows)
}

/// The candidates: the `k` best evaluation scores (ties to the later epoch) and the last
/// epoch, of the rows whose snapshot exists.
fn nominate(rows: &[EvalRow], k: usize, has_snapshot: impl Fn(u32) -> bool) -> Vec<EvalRow> {
    let mut rows: Vec<EvalRow> = rows.iter().copied().filter(|r| has_snapshot(r.epoch)).collect();
    let last = rows.iter().copied().max_by_key(|r| r.epoch);
    rows.sort_by(|a, b| b.score.total_cmp(&a.score).then(b.epoch.cmp(&a.epoch)));
    rows.truncate(k);
    if let Some(l) = last
        && !rows.iter().any(|r| r.epoch == l.epoch)
    {
        rows.push(l);
    }
    rows
}

/// The choice for the run in `paths` with its configuration `cfg`, without writing anything;
/// `None` if no evaluated epoch has a snapshot (a run from before snapshots were kept, or none
/// closed yet).
pub fn choose(paths: &RunPaths, cfg: &RunConfig, candidates: u32, episodes: u32) -> Result<Option<Selection>> {
    if episodes == 0 {
        bail!("{}: select_episodes is 0: nothing to choose by", paths.config().display());
    }
    let net = NetConfig::from(&cfg.td3);
    let nominated = nominate(&eval_rows(paths)?, candidates as usize, |e| paths.snapshot(e).exists());
    if nominated.is_empty() {
        return Ok(None);
    }
    let mut runs = Vec::with_capacity(nominated.len());
    for r in &nominated {
        let path = paths.snapshot(r.epoch);
        let weights = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let model = Model::network(format!("epoch {}", r.epoch), weights, net).with_context(|| path.display().to_string())?.shielded(crate::evaluate::model::Shield::of(&cfg.shield));
        runs.push(validate::run_episodes(&model, cfg, EpisodeSet::Validation, episodes).with_context(|| path.display().to_string())?);
    }
    let mut scored: Vec<Scored> = nominated
        .iter()
        .zip(&runs)
        .map(|(r, eps)| Scored {
            epoch: r.epoch,
            version: r.version,
            updates: r.updates,
            eval_score: r.score,
            summary: EvalSummary::of_episodes(eps.iter().map(Vec::as_slice)),
            score_se: 0.0,
        })
        .collect();
    let chosen = (0..scored.len()).max_by(|&a, &b| order(&scored[a], &scored[b])).expect("not empty");
    let runner_up = (0..scored.len()).filter(|&i| i != chosen).max_by(|&a, &b| order(&scored[a], &scored[b]));
    let t: Vec<_> = runs.iter().map(|e| validate::tallies(e)).collect();
    let pair: Vec<(usize, usize)> = runner_up.map(|r| (chosen, r)).into_iter().collect();
    let (se, leads) = crate::evaluate::stats::bootstrap_se(&t, &pair);
    let lead_se = leads.first().copied();
    for (s, e) in scored.iter_mut().zip(se) {
        s.score_se = e;
    }
    Ok(Some(Selection { candidates: scored, chosen, lead_se }))
}

/// The columns of `selection.csv`.
pub const SELECTION_HEADER: [&str; 12] =
    ["epoch", "version", "updates", "eval_score", "episodes", "robot_episodes", "success_rate", "collision_rate", "timeout_rate", "score", "score_se", "chosen"];

/// `selection.csv`'s text.
pub fn to_csv(s: &Selection) -> String {
    let rows = s.candidates.iter().enumerate().map(|(i, c)| {
        let v = &c.summary;
        vec![
            c.epoch.to_string(),
            c.version.to_string(),
            c.updates.to_string(),
            format!("{:.4}", c.eval_score),
            v.episodes.to_string(),
            v.robot_episodes.to_string(),
            format!("{:.4}", v.success_rate()),
            format!("{:.4}", v.collision_rate()),
            format!("{:.4}", v.timeout_rate()),
            format!("{:.4}", v.score()),
            format!("{:.4}", c.score_se),
            (i == s.chosen).to_string(),
        ]
    });
    csv_file::to_string(&SELECTION_HEADER, rows)
}

/// Chooses `best/` for the run in `paths` (configuration `cfg`) and writes it (weights, then `model.toml`, each
/// atomically) and `selection.csv`. `None` (and nothing written) without snapshots.
pub fn select(paths: &RunPaths, cfg: &RunConfig, candidates: u32, episodes: u32) -> Result<Option<Selection>> {
    let Some(s) = choose(paths, cfg, candidates, episodes)? else { return Ok(None) };
    let b = s.best();
    let weights = std::fs::read(paths.snapshot(b.epoch)).with_context(|| format!("cannot read {}", paths.snapshot(b.epoch).display()))?;
    std::fs::create_dir_all(paths.best_dir()).with_context(|| format!("cannot create {}", paths.best_dir().display()))?;
    write_atomic(&paths.best_actor(), &weights).with_context(|| format!("cannot write {}", paths.best_actor().display()))?;
    let info = ModelInfo {
        shield: cfg.shield.enabled,
        shield_robots: cfg.shield.robots,
        shield_room: cfg.shield.room,
        version: Some(b.version),
        epoch: Some(b.epoch),
        updates: Some(b.updates),
        score: Some(b.summary.score()),
        success_rate: Some(b.summary.success_rate()),
        collision_rate: Some(b.summary.collision_rate()),
        sources: None,
        chosen_by: Some(s.describe()),
        ..ModelInfo::of_net(NetConfig::from(&cfg.td3))
    };
    info.save(&paths.best_info(), "chosen by the validation set after training (selection.csv); weights in actor.bpk")?;
    write_atomic(&paths.selection(), to_csv(&s).as_bytes()).with_context(|| format!("cannot write {}", paths.selection().display()))?;
    Ok(Some(s))
}

/// `launcher select`.
pub fn run(a: &SelectArgs) -> Result<()> {
    let paths = RunPaths::new(&a.run_dir);
    let cfg = RunConfig::load(&paths.config())?;
    let candidates = a.candidates.unwrap_or(cfg.runner.select_candidates);
    let episodes = a.episodes.unwrap_or(cfg.runner.select_episodes);
    match select(&paths, &cfg, candidates, episodes)? {
        Some(s) => {
            eprint!("{}", to_csv(&s));
            tracing::info!("best/ of {}: {}", a.run_dir.display(), s.describe());
            Ok(())
        }
        None => bail!("{}: no epoch to choose from (no evaluated epoch has its weights in snapshots/)", a.run_dir.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(epoch: u32, score: f32) -> EvalRow {
        EvalRow { epoch, version: u64::from(epoch) * 10, updates: u64::from(epoch) * 100, score }
    }

    #[test]
    fn the_best_evaluations_and_the_last_epoch_are_nominated() {
        let rows = [row(1, 0.1), row(2, 0.5), row(3, 0.5), row(4, 0.9), row(5, 0.2), row(6, 0.3)];
        let epochs = |v: Vec<EvalRow>| v.iter().map(|r| r.epoch).collect::<Vec<_>>();
        assert_eq!(epochs(nominate(&rows, 3, |_| true)), [4, 3, 2, 6], "ties go to the later epoch; the last epoch joins");
        assert_eq!(epochs(nominate(&rows, 2, |e| e != 4)), [3, 2, 6], "an epoch without a snapshot is passed over");
        assert_eq!(epochs(nominate(&rows, 0, |_| true)), [6]);
        assert!(nominate(&rows, 3, |_| false).is_empty());
    }
}
