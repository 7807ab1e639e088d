//! `launcher eval` on a tiny (untrained) model: tables, CSV and figures come out well-formed.

use std::process::Command;
use yana_shared::model::NetConfig;
use yana_tests::{read_csv, temp_dir};

#[test]
fn eval_smoke_run_writes_tables_csv_and_figures() {
    let dir = temp_dir("eval");
    let model = dir.join("model");
    std::fs::create_dir_all(&model).expect("model dir");
    let actor = NetConfig::new(true).init_actor(&burn::tensor::Device::flex());
    std::fs::write(model.join("actor.bpk"), actor.to_bytes().expect("bytes")).expect("weights");
    std::fs::write(model.join("model.toml"), "edge_embedder = true\n").expect("info");
    let scenarios = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/scenarios");
    let out = dir.join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["eval", "--robots", "2,4", "--repeats", "2", "--scenarios", scenarios, "--model"])
        .arg(format!("tiny={}", model.display()))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let rows = read_csv(&out.join("eval.csv"));
    assert_eq!(rows.len(), 12, "6 scenarios x 2 robot counts");
    for r in &rows {
        assert_eq!((r["method"].as_str(), r["runs"].as_str()), ("tiny", "2"));
        let steps: f64 = r["mean_steps"].parse().expect("steps");
        assert!((1.0..=500.0).contains(&steps));
        let success: f64 = r["success_rate"].parse().expect("rate");
        assert!((0.0..=1.0).contains(&success));
    }
    let md = std::fs::read_to_string(out.join("eval.md")).expect("markdown");
    assert!(md.contains("### Experiments with 2 robots") && md.contains("### Experiments with 4 robots"));
    assert!(md.contains("Exp. 6: parallel lanes"));
    for k in [2, 4] {
        let png = std::fs::read(out.join(format!("trajectories_tiny_{k}robots.png"))).expect("figure");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
    // A model directory without weights is a clear error naming the file.
    let bad = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["eval", "--scenarios", scenarios, "--model"])
        .arg(dir.join("nowhere"))
        .output()
        .expect("runs");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("actor.bpk"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue #28: a table must not move with a training setting. The same model and `--seed`
/// give byte-identical `eval.csv` without `--config` and with one that changes only
/// training fields (robot count and its range, encounters, epochs, the learner, the
/// checkpoint choice): the trials' perturbations once depended on `sim.robots`.
#[test]
fn eval_tables_do_not_depend_on_training_fields_of_the_config() {
    let dir = temp_dir("eval-config");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let config = dir.join("training-only.toml");
    std::fs::write(
        &config,
        "[sim]\nrobots = 4\nrobots_min = 2\nencounter_rate = 0.5\n[curriculum]\nstart = 0.5\n[td3]\npreactivation_l2 = 0.01\n[train]\nepochs = 61\nseed = 9\n[runner]\neval_episodes = 100\nselect_episodes = 1000\n",
    )
    .expect("config");
    let eval = |extra: &[&std::ffi::OsStr], out: &std::path::Path| {
        let run = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
            .args(["eval", "--robots", "2,3", "--repeats", "3", "--seed", "5", "--model", "ORCA", "--scenarios"])
            .arg(format!("{root}/deploy/scenarios"))
            .arg("--model")
            .arg(format!("YANA={root}/results/models/yana"))
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .expect("launcher runs");
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        std::fs::read(out.join("eval.csv")).expect("eval.csv")
    };
    let plain = eval(&[], &dir.join("plain"));
    let with = eval(&["--config".as_ref(), config.as_os_str()], &dir.join("with"));
    assert_eq!(String::from_utf8_lossy(&plain), String::from_utf8_lossy(&with));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_12_robot_circle_and_a_crowd_of_16_walkers_evaluate() {
    let dir = temp_dir("eval-crowd");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let run = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["eval", "--robots", "12", "--repeats", "2", "--model", "ORCA", "--scenarios"])
        .arg(format!("{root}/deploy/scenarios-crowd"))
        .arg("--model")
        // The network alone: its own generalisation from 2–4 robots to 12 (behind its shield
        // for the robots too, one robot of 24 timed out here in one of two repeats).
        .arg(format!("YANA={root}/results/models/yana+noshield"))
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let rows = read_csv(&dir.join("eval.csv"));
    let row = |method: &str, scenario: &str| rows.iter().find(|r| r["method"] == method && r["scenario"] == scenario).unwrap_or_else(|| panic!("{method} on {scenario}: {rows:?}"));
    for method in ["ORCA", "YANA"] {
        assert_eq!(row(method, "circle-crossing-12")["robots"], "12");
        // The crowd scene has 4 robots among its 16 walkers, and the walkers are met.
        let crowd = row(method, "walkers-16");
        assert_eq!((crowd["robots"].as_str(), crowd["runs"].as_str()), ("4", "2"));
        assert!(crowd["discomfort"].parse::<f64>().is_ok_and(|d| d > 0.0), "{crowd:?}");
    }
    // The recommended model, trained with 2 to 4 robots, gets all 12 across.
    assert_eq!(row("YANA", "circle-crossing-12")["success_rate"], "1.0000");
    let _ = std::fs::remove_dir_all(&dir);
}
