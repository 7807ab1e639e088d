//! The bench's output: the table it prints, `bench.csv` (`name,value,unit`), the check of a
//! CSV's well-formedness (the CI test), and `bench.png`.

use crate::plot::{self, LineChart, Series};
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

    /// Writes the table as a `name,value,unit` CSV at `path`, atomically.
    pub(super) fn write_csv(&self, path: &Path) -> Result<()> {
        let csv = yana_shared::csv_file::to_string(&["name", "value", "unit"], self.rows.iter().map(|r| vec![r.name.clone(), r.value.to_string(), r.unit.to_string()]));
        yana_shared::run::write_atomic(path, csv.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
    }

    /// Writes `bench.csv` and `bench.png` into `out` and prints the table as Markdown.
    pub(super) fn write(&self, out: &Path) -> Result<()> {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let csv_path = out.join("bench.csv");
        self.write_csv(&csv_path)?;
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
/// y = the rate with that many actors over the rate with one; dashed grey: ideal (speed-up =
/// actors); blue: scene steps/s while training; green: scene steps/s with the learner only
/// ingesting; red: learner updates/s while training; each speed-up written at its point.
pub fn plot_scaling(csv: &Path, png: &Path) -> Result<()> {
    let table = yana_shared::csv_file::read(csv)?;
    let get = |name: &str| -> Option<f64> { table.rows.iter().find(|r| r.first().map(String::as_str) == Some(name))?.get(1)?.parse().ok() };
    let speedup = |name: &str, colour: plot::Rgb, prefix: &str, actors: &[usize]| -> Series {
        let base = get(&format!("{prefix}1"));
        let points: Vec<(f64, f64)> = actors.iter().filter_map(|&n| Some((n as f64, get(&format!("{prefix}{n}"))? / base?))).collect();
        let point_labels = points.iter().map(|&(x, y)| if x == 1.0 { String::new() } else { format!("{y:.2}×") }).collect();
        Series { markers: true, point_labels, ..Series::line(name, colour, points) }
    };
    let series = vec![
        Series { dashed: true, ..Series::line("ideal: speed-up = actors", [150, 150, 150], vec![(1.0, 1.0), (4.0, 4.0)]) },
        speedup("scene steps/s while training", plot::colour(2), "e2e_scene_steps_per_s_actors_", &[1, 2, 4]),
        speedup("scene steps/s, learner only ingesting", plot::colour(1), "e2e_ingest_only_scene_steps_per_s_actors_", &[1, 2]),
        speedup("learner updates/s while training", plot::colour(0), "e2e_updates_per_s_actors_", &[1, 2, 4]),
    ];
    let top = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).fold(4.0, f64::max);
    let chart = LineChart {
        title: "End-to-end speed-up over one actor (rate limiter off)".into(),
        x_label: "actor processes".into(),
        y_label: "speed-up over 1 actor (×)".into(),
        x_range: Some((0.0, 4.5)),
        y_range: (0.0, top * 1.08),
        x_ticks: 5,
        series,
    };
    Ok(plot::line_chart(png, &chart)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scaling_plot_of_a_bench_csv_is_a_png_with_text() {
        let dir = std::env::temp_dir().join(format!("yana-bench-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let csv = dir.join("bench.csv");
        let rows = [("e2e_scene_steps_per_s_actors_1", 100.0), ("e2e_scene_steps_per_s_actors_2", 180.0), ("e2e_scene_steps_per_s_actors_4", 300.0), ("e2e_updates_per_s_actors_1", 50.0), ("e2e_updates_per_s_actors_2", 60.0), ("e2e_updates_per_s_actors_4", 20.0)];
        let text: String = std::iter::once("name,value,unit\n".to_string()).chain(rows.iter().map(|(n, v)| format!("{n},{v},x\n"))).collect();
        std::fs::write(&csv, text).expect("csv");
        let png = dir.join("bench.png");
        plot_scaling(&csv, &png).expect("drawn");
        let mut reader = ::png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).expect("png"))).read_info().expect("header");
        let mut px = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut px).expect("frame");
        assert_eq!((info.width, info.height), plot::line_chart::SIZE);
        let w = info.width as usize;
        let dark_title = px[..44 * w * 3].chunks_exact(3).filter(|p| p.iter().all(|&c| c < 100)).count();
        assert!(dark_title > 100, "the title is written: {dark_title}");
        let blue = px.chunks_exact(3).filter(|p| *p == plot::colour(2)).count();
        assert!(blue > 300, "the scene-steps line is drawn: {blue}");
        let err = plot_scaling(&dir.join("missing.csv"), &png).expect_err("no csv").to_string();
        assert!(err.contains("missing.csv"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
