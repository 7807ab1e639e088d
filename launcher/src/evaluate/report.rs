//! The tables `launcher eval` writes: `eval.csv` (one row per method, robots and scenario)
//! and `eval.md` (the paper's layout, one block per part), and the file-safe model names of
//! its figures.

use crate::evaluate::suite::Part;
use yana_shared::csv_file;
use super::metrics::Summary;
use super::model::ORCA;
use super::stats::bootstrap_ci;

/// A model name as it appears in file names: letters, digits, `-` and `_` kept, the rest `_`.
pub fn file_safe(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}


/// The columns of `results/eval.csv` (and `eval_seeds.csv`).
pub const EVAL_CSV_HEADER: [&str; 29] = [
    "method", "robots", "scenario", "runs", "success_rate", "mean_distance", "std_distance", "mean_steps", "std_steps", "mean_collisions", "std_collisions",
    "collisions_robot", "collisions_machinery", "collisions_walker", "collisions_static", "min_separation", "discomfort", "seeds", "collisions_ci_lo",
    "collisions_ci_hi", "success_ci_lo", "success_ci_hi", "timeout_rate", "nav_time_s", "extra_time_p50_s", "extra_time_p75_s", "extra_time_p90_s",
    "path_length_m", "min_robot_gap_m",
];

/// The distinct items of `items`, in the order they first appear (methods and experiments in
/// table order).
pub(crate) fn distinct<T: PartialEq>(items: impl IntoIterator<Item = T>) -> Vec<T> {
    let mut out = Vec::new();
    for x in items {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

/// The CSV of summaries (the columns of `results/eval.csv`), fields quoted where needed.
pub fn to_csv(rows: &[Summary]) -> String {
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
    csv_file::to_string(
        &EVAL_CSV_HEADER,
        rows.iter().map(|r| {
            let k = r.collisions_by_kind;
            let mut f = vec![
                r.method.clone(),
                r.robots.to_string(),
                r.scenario.clone(),
                r.runs.to_string(),
                format!("{:.4}", r.success_rate),
                format!("{:.3}", r.distance.0),
                format!("{:.3}", r.distance.1),
                format!("{:.2}", r.steps.0),
                format!("{:.3}", r.steps.1),
                format!("{:.3}", r.collisions.0),
                format!("{:.3}", r.collisions.1),
            ];
            f.extend(k.iter().map(|v| format!("{v:.3}")));
            f.extend([opt(r.min_separation), opt(r.discomfort)]);
            match &r.seeds {
                Some(s) => f.extend([s.seeds.to_string(), format!("{:.4}", s.collisions.0), format!("{:.4}", s.collisions.1), format!("{:.4}", s.success_rate.0), format!("{:.4}", s.success_rate.1)]),
                None => f.extend(std::iter::repeat_n(String::new(), 5)),
            }
            let m = r.field;
            f.push(format!("{:.4}", m.timeout_rate));
            f.push(opt(m.nav_time_s));
            f.extend((0..3).map(|q| opt(m.extra_time_s.map(|e| e[q]))));
            f.extend([opt(m.path_length_m), opt(m.min_robot_gap_m)]);
            f
        }),
    )
}

/// Markdown tables in the paper's layout: one table per robot count, a block of method rows
/// per experiment.
pub fn to_markdown(rows: &[Summary], scenarios: &[String]) -> String {
    let mut robots: Vec<usize> = rows.iter().map(|r| r.robots).collect();
    robots.sort_unstable();
    robots.dedup();
    let mut s = String::new();
    for k in robots {
        s += &format!("\n### Experiments with {k} robots\n\n| Method | Av. Distance | Std. Distance | Av. Steps | Std. Steps | Av. Collisions | Std. Collisions | Success |\n|---|---|---|---|---|---|---|---|\n");
        for (i, sc) in scenarios.iter().enumerate() {
            s += &format!("| **Exp. {}: {sc}** | | | | | | | |\n", i + 1);
            for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                let (collisions, success) = match &r.seeds {
                    Some(sp) => (
                        format!("{:.3} [{:.2}, {:.2}]", r.collisions.0, sp.collisions.0, sp.collisions.1),
                        format!("{:.2} [{:.2}, {:.2}]", r.success_rate, sp.success_rate.0, sp.success_rate.1),
                    ),
                    None => (format!("{:.3}", r.collisions.0), format!("{:.2}", r.success_rate)),
                };
                let method = r.seeds.as_ref().map_or(r.method.clone(), |sp| format!("{} ({} seed{})", r.method, sp.seeds, if sp.seeds == 1 { "" } else { "s" }));
                s += &format!(
                    "| {method} | {:.3} | {:.3} | {:.2} | {:.3} | {collisions} | {:.3} | {success} |\n",
                    r.distance.0, r.distance.1, r.steps.0, r.steps.1, r.collisions.1
                );
            }
        }
        let of_k: Vec<&Summary> = rows.iter().filter(|r| r.robots == k).collect();
        let total = collision_sums(&of_k);
        s += &format!("\nSum of mean collisions over the experiments: {}.\n", total.join(", "));
        s += &format!(
            "\n#### {k} robots: the field's metrics\n\nRates over all robots of all runs; times and path lengths of the robots that arrived; extra time = time to goal minus the straight line at v_max (50th / 75th / 90th percentiles); robot gap = the smallest distance between two robots' discs in a run, mean over runs.\n\n| Method | Experiment | Success | Collision | Timeout | Nav. time (s) | Extra time (s) | Path (m) | Robot gap (m) |\n|---|---|---|---|---|---|---|---|---|\n"
        );
        for sc in scenarios {
            for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                let m = r.field;
                let opt = |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
                let collision_rate = r.collisions.0 / r.robots.max(1) as f64;
                let extra = m.extra_time_s.map(|e| format!("{:.1} / {:.1} / {:.1}", e[0], e[1], e[2])).unwrap_or_else(|| "-".into());
                s += &format!(
                    "| {} | {sc} | {:.2} | {:.2} | {:.2} | {} | {extra} | {} | {} |\n",
                    r.method, r.success_rate, collision_rate, m.timeout_rate, opt(m.nav_time_s, 1), opt(m.path_length_m, 2), opt(m.min_robot_gap_m, 2)
                );
            }
        }
        if rows.iter().any(|r| r.robots == k && r.min_separation.is_some()) {
            s += &format!("\n#### {k} robots among machinery and walkers\n\n| Method | Experiment | Collisions: robot | machinery | walker | static | Min. separation (m) | Discomfort |\n|---|---|---|---|---|---|---|---|\n");
            for sc in scenarios {
                for r in rows.iter().filter(|r| r.robots == k && &r.scenario == sc) {
                    let c = r.collisions_by_kind;
                    let opt = |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
                    s += &format!("| {} | {sc} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |\n", r.method, c[0], c[1], c[2], c[3], opt(r.min_separation, 2), opt(r.discomfort, 3));
                }
            }
        }
    }
    if rows.iter().any(|r| r.method.eq_ignore_ascii_case(ORCA)) {
        s += "\nORCA is the classical baseline: it sees the true position and velocity of every agent and the exact obstacles; the networks see their lidar and the edges.\n";
    }
    s
}

/// Each method's sum of mean collisions over `rows` (in first-appearance order), as `NAME
/// SUM`, or for a method of several seeds `NAME SUM [LO, HI]`: the 95 % bootstrap interval of
/// the seeds' own sums.
pub fn collision_sums(rows: &[&Summary]) -> Vec<String> {
    distinct(rows.iter().map(|r| r.method.as_str()))
        .into_iter()
        .map(|m| {
            let of: Vec<&&Summary> = rows.iter().filter(|r| r.method == m).collect();
            let sum: f64 = of.iter().map(|r| r.collisions.0).sum();
            // Each seed's own sum, where every row has the same seeds.
            let seeds: Option<Vec<&[f64]>> = of.iter().map(|r| r.seeds.as_ref().map(|sp| sp.seed_collisions.as_slice())).collect();
            let per_seed = seeds
                .filter(|v| v.iter().all(|c| c.len() == v[0].len()))
                .map(|v| (0..v[0].len()).map(|k| v.iter().map(|c| c[k]).sum::<f64>()).collect::<Vec<f64>>());
            match per_seed {
                Some(v) if v.len() > 1 => {
                    let (lo, hi) = bootstrap_ci(&v);
                    format!("{m} {sum:.2} [{lo:.2}, {hi:.2}]")
                }
                _ => format!("{m} {sum:.2}"),
            }
        })
        .collect()
}


/// The tables of `eval.md`: [`to_markdown`] of each part's rows (under the part's title when
/// there are several parts).
pub fn parts_markdown(rows: &[Summary], parts: &[Part]) -> String {
    let mut s = String::new();
    for part in parts {
        let names: Vec<String> = part.experiments.iter().map(|e| e.name().to_string()).collect();
        let of: Vec<Summary> = rows.iter().filter(|r| names.contains(&r.scenario) && part.robots.contains(&r.robots)).cloned().collect();
        if parts.len() > 1 {
            s += &format!("\n## {}\n", part.title);
        }
        s += &to_markdown(&of, &names);
        if part.robots.len() > 1 {
            let all: Vec<&Summary> = of.iter().collect();
            let mut experiments: Vec<(&str, usize)> = of.iter().map(|r| (r.scenario.as_str(), r.robots)).collect();
            experiments.sort_unstable();
            experiments.dedup();
            s += &format!("\nSum of mean collisions over all {} experiments of this part: {}.\n", experiments.len(), collision_sums(&all).join(", "));
        }
    }
    s
}
