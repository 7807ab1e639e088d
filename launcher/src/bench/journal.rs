//! `launcher bench --journal`: the replay journal's cost in a real run, against the same run
//! with the journal off (its baseline), and the journal's own work beside a TD3 update.

use super::e2e::{E2e, e2e_with};
use super::{BenchArgs, bench_id, cpu_model, median};
use anyhow::Result;
use std::time::Instant;
use yana_learner::bench::{random_scene, td3_update};
use yana_shared::rng::Rng;
use yana_shared::state::SceneTransition;

/// The replay journal's cost in a real run: the default configuration (rate limiter on, 2
/// actors, evaluator), journal on and off interleaved; a table of the medians.
pub(super) fn journal_cost(a: &BenchArgs) -> Result<()> {
    let secs = a.e2e_seconds.unwrap_or(40.0);
    let (mut on, mut off) = (Vec::new(), Vec::new());
    eprintln!("journal A/B: {} rounds of {secs} s each way, rate limiter on, 2 actors, on {}", a.rounds, cpu_model());
    for round in 0..a.rounds.max(1) {
        for journal in [true, false] {
            let set = format!("runner.replay_journal={journal}");
            let e = e2e_with(2, secs, false, &[&set])?;
            eprintln!("  round {round}: journal {:<5} {:>7.1} updates/s {:>7.1} scene steps/s", journal, e.updates_per_s, e.steps_per_s);
            if journal { on.push(e) } else { off.push(e) }
        }
    }
    // The journal's own work, in this process: append 3-robot scenes and commit every 8 (what
    // arrives in one 50 ms commit interval at about 150 steps/s), beside one TD3 update.
    let jdir = std::env::temp_dir().join(bench_id("j"));
    let mut rng = Rng::new(7);
    let scenes: Vec<SceneTransition> = (0..4096).map(|_| random_scene(&mut rng, 3)).collect();
    let per_transition_us = median(
        (0..5)
            .map(|_| {
                let _ = std::fs::remove_dir_all(&jdir);
                let mut j = yana_learner::journal::Journal::open(&jdir, 0).expect("journal");
                let t0 = Instant::now();
                for (k, t) in scenes.iter().enumerate() {
                    j.append(t);
                    if k % 8 == 7 {
                        j.commit().expect("commit");
                    }
                }
                t0.elapsed().as_secs_f64() * 1e6 / scenes.len() as f64
            })
            .collect(),
    );
    let _ = std::fs::remove_dir_all(&jdir);
    let update_ms = td3_update(3, 60, 3, 20).ms_per_update;
    let med = |v: &[E2e], f: fn(&E2e) -> f64| median(v.iter().map(f).collect());
    let (u_on, u_off) = (med(&on, |e| e.updates_per_s), med(&off, |e| e.updates_per_s));
    let (s_on, s_off) = (med(&on, |e| e.steps_per_s), med(&off, |e| e.steps_per_s));
    println!("| name | value | unit |\n|---|---|---|");
    println!("| e2e_rate_limited_updates_per_s_journal_on | {u_on:.1} | updates/s |");
    println!("| e2e_rate_limited_updates_per_s_journal_off | {u_off:.1} | updates/s |");
    println!("| e2e_rate_limited_scene_steps_per_s_journal_on | {s_on:.1} | scene steps/s |");
    println!("| e2e_rate_limited_scene_steps_per_s_journal_off | {s_off:.1} | scene steps/s |");
    println!("| journal_cost_updates | {:.2} | % |", 100.0 * (1.0 - u_on / u_off));
    // Each round's pair ran back to back: the median of their ratios is the least noisy figure
    // on a machine whose speed drifts.
    let paired = median(on.iter().zip(&off).map(|(a, b)| a.updates_per_s / b.updates_per_s).collect());
    println!("| journal_cost_updates_paired_median | {:.2} | % |", 100.0 * (1.0 - paired));
    println!("| journal_append_commit_us_per_transition | {per_transition_us:.1} | µs (of which the sync is most) |");
    println!("| td3_update_ms | {update_ms:.2} | ms (one update per transition at ratio 1) |");
    println!("| journal_share_of_learner_time | {:.2} | % |", 100.0 * per_transition_us / (per_transition_us + 1e3 * update_ms));
    Ok(())
}
