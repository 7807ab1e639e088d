//! The learning curves of the models evaluated: each run's per-epoch in-training evaluation
//! (its `epochs.csv`), one line per model, the seeds of a method as a mean with a band.

use crate::plot::{LineChart, Series, colour};
use anyhow::Result;
use std::path::Path;
use yana_shared::csv_file;
use super::model::Model;

/// One training run's per-epoch evaluation (its `epochs.csv`): (epoch, success rate, collision
/// rate) of each row.
fn read_curve(path: &Path) -> Result<Vec<(f64, f64, f64)>> {
    let t = csv_file::read(path)?;
    let (e, s, c) = (t.column("epoch")?, t.column("success_rate")?, t.column("collision_rate")?);
    Ok(t.rows
        .iter()
        .filter_map(|f| {
            let get = |k: usize| csv_file::CsvTable::field(f, k).parse::<f64>().ok();
            Some((get(e)?, get(s)?, get(c)?))
        })
        .collect())
}

/// The mean over several seeds' curves at each x that every one of them has, and the band
/// from their least to their greatest value there.
pub fn mean_and_band(curves: &[Vec<(f64, f64)>]) -> (Vec<(f64, f64)>, Vec<(f64, f64, f64)>) {
    let Some(first) = curves.first() else { return (Vec::new(), Vec::new()) };
    let mut mean = Vec::new();
    let mut band = Vec::new();
    for &(x, _) in first {
        let ys: Vec<f64> = curves.iter().filter_map(|c| c.iter().find(|p| p.0 == x).map(|p| p.1)).collect();
        if ys.len() == curves.len() {
            mean.push((x, ys.iter().sum::<f64>() / ys.len() as f64));
            band.push((x, ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
        }
    }
    (mean, band)
}

/// Learning curves of the models that came from run directories: `learning_success.png` and
/// `learning_collisions.png`, the rate of each epoch's seeded evaluation, one line per model
/// in model order (colours in [`crate::plot::COLOURS`] order); the seeds of a method trained
/// with several (models with a `group`) as one line, their mean, over a band from their
/// least to their greatest rate (epochs that every seed evaluated); models whose curve is one
/// file (one run, alone and shielded) as one line named after all of them.
pub fn learning_curves(models: &[Model], out: &Path) -> Result<()> {
    // (legend name, group, one curve per seed, the file of an ungrouped model's curve)
    let mut lines: Vec<(String, Option<&str>, Vec<Vec<(f64, f64, f64)>>, Option<&Path>)> = Vec::new();
    for m in models {
        let Some(path) = &m.curve else { continue };
        // Models from one run (the same network alone and behind its shield) trained once:
        // one line, named after all of them, rather than lines drawn over each other.
        if m.group.is_none() {
            if let Some(l) = lines.iter_mut().find(|l| l.3 == Some(path.as_path())) {
                l.0 = format!("{}, {} (one run)", l.0.trim_end_matches(" (one run)"), m.name);
                continue;
            }
        }
        let curve = read_curve(path)?;
        match m.group.as_deref() {
            Some(g) => match lines.iter_mut().find(|l| l.1 == Some(g)) {
                Some(l) => l.2.push(curve),
                None => lines.push((g.to_string(), Some(g), vec![curve], None)),
            },
            None => lines.push((m.name.clone(), None, vec![curve], Some(path.as_path()))),
        }
    }
    if lines.is_empty() {
        return Ok(());
    }
    let charts = [
        ("learning_success.png", "Success rate of the evaluation after each training epoch", "success rate (robots at their goal / robots)"),
        ("learning_collisions.png", "Collision rate of the evaluation after each training epoch", "collision rate (robots that collided / robots)"),
    ];
    for (metric, (file, title, y_label)) in charts.into_iter().enumerate() {
        let series = lines
            .iter()
            .enumerate()
            .map(|(i, (name, group, curves, _))| {
                let pick: Vec<Vec<(f64, f64)>> = curves.iter().map(|c| c.iter().map(|p| (p.0, if metric == 0 { p.1 } else { p.2 })).collect()).collect();
                let (points, band) = mean_and_band(&pick);
                let markers = points.len() < 2;
                match group {
                    Some(_) if curves.len() > 1 => Series { band, markers, ..Series::line(format!("{name}: mean of {} seeds, band min–max", curves.len()), colour(i), points) },
                    _ => Series { markers, ..Series::line(name.clone(), colour(i), points) },
                }
            })
            .collect();
        let chart = LineChart { title: title.into(), x_label: "training epoch".into(), y_label: y_label.into(), x_range: None, y_range: (0.0, 1.0), x_ticks: 14, series };
        crate::plot::line_chart(&out.join(file), &chart)?;
    }
    Ok(())
}
