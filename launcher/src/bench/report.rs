//! The bench's output: the table it prints, `bench.csv` (`name,value,unit`), the check of a
//! CSV's well-formedness (the CI test), and `bench.png`.

use crate::plot;
use anyhow::{Context, Result, anyhow, bail};
use std::path::Path;

/// One figure of the bench.
struct Row {
    name: String,
    value: f64,
    unit: &'static str,
}

/// The figures of one bench run, in the order measured.
#[derive(Default)]
pub(super) struct Table {
    rows: Vec<Row>,
}

impl Table {
    /// Records a figure and prints it as it comes.
    pub(super) fn push(&mut self, name: impl Into<String>, value: f64, unit: &'static str) {
        let name = name.into();
        eprintln!("  {name:<44} {value:>14.1} {unit}");
        self.rows.push(Row { name, value, unit });
    }

    /// Writes `bench.csv` and `bench.png` into `out` and prints the table as Markdown.
    pub(super) fn write(&self, out: &Path) -> Result<()> {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let csv = yana_shared::csv_file::to_string(&["name", "value", "unit"], self.rows.iter().map(|r| vec![r.name.clone(), r.value.to_string(), r.unit.to_string()]));
        let csv_path = out.join("bench.csv");
        yana_shared::run::write_atomic(&csv_path, csv.as_bytes()).with_context(|| format!("cannot write {}", csv_path.display()))?;
        let png = out.join("bench.png");
        plot_scaling(&csv_path, &png)?;
        self.print()?;
        eprintln!("bench: {} figures in {} and {}", self.rows.len(), csv_path.display(), png.display());
        Ok(())
    }

    /// Prints the table as Markdown.
    pub(super) fn print(&self) -> Result<()> {
        println!("| name | value | unit |\n|---|---|---|");
        for r in &self.rows {
            println!("| {} | {:.3} | {} |", r.name, r.value, r.unit);
        }
        Ok(())
    }
}

/// Checks a bench CSV: the stable names are there, every value finite and non-negative.
pub fn check_csv(path: &Path) -> Result<()> {
    let table = yana_shared::csv_file::read(path)?;
    if table.header != ["name", "value", "unit"] {
        bail!("{}: header is not name,value,unit", path.display());
    }
    let mut names = std::collections::HashSet::new();
    for (i, f) in table.rows.iter().enumerate() {
        let v: f64 = f.get(1).and_then(|v| v.parse().ok()).ok_or_else(|| anyhow!("{}: record {}: no value", path.display(), i + 1))?;
        if f.len() != 3 || !v.is_finite() || v < 0.0 {
            bail!("{}: record {}: {f:?} is not name,finite value,unit", path.display(), i + 1);
        }
        names.insert(f[0].to_string());
    }
    for n in [
        "sim_robot_steps_per_s_3robots", "actor_robot_steps_per_s_3robots", "transport_transitions_per_s_1pub",
        "socket_transitions_per_s_1pub", "zenoh_transitions_per_s_1pub", "learner_ego_samples_per_s", "learner_gflops", "matmul_gflops",
        "weights_latency_ms_p50", "weights_latency_ms_p99", "e2e_scene_steps_per_s_actors_1", "e2e_scene_steps_per_s_actors_2",
    ] {
        if !names.contains(n) {
            bail!("{}: figure {n} is missing", path.display());
        }
    }
    Ok(())
}

/// `bench.png`: end-to-end speed-up over one actor, from a bench CSV. x = actors (1, 2, 4),
/// y = 0 to 2.5 with grid lines every 0.25; grey: ideal (y = x); blue: scene steps/s while
/// training; green: scene steps/s with the learner only ingesting; red: learner updates/s.
pub fn plot_scaling(csv: &Path, png: &Path) -> Result<()> {
    let text = std::fs::read_to_string(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let get = |name: &str| -> Option<f64> {
        text.lines().find_map(|l| l.strip_prefix(&format!("{name},"))?.split(',').next()?.parse().ok())
    };
    let speedup = |prefix: &str, actors: &[usize]| -> Vec<(f64, f64)> {
        let base = get(&format!("{prefix}1"));
        actors
            .iter()
            .filter_map(|&n| Some((n as f64, get(&format!("{prefix}{n}"))? / base?)))
            .collect()
    };
    let series = [
        ([160, 160, 160], vec![(1.0, 1.0), (2.0, 2.0), (2.5, 2.5)]),
        (plot::ROBOT_COLOURS[2], speedup("e2e_scene_steps_per_s_actors_", &[1, 2, 4])),
        (plot::ROBOT_COLOURS[1], speedup("e2e_ingest_only_scene_steps_per_s_actors_", &[1, 2])),
        (plot::ROBOT_COLOURS[0], speedup("e2e_updates_per_s_actors_", &[1, 2, 4])),
    ];
    plot::line_chart(png, &series, 0.0, 2.5).with_context(|| format!("cannot write {}", png.display()))
}
