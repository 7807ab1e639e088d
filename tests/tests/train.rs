//! `launcher --actors 2` end to end, as separate OS processes over shared memory.

use std::process::Command;
use std::time::{Duration, Instant};
use yana_shared::config::RunConfig;
use yana_shared::run::RunPaths;
use yana_tests::{IpcFiles, exclusive, read_csv, temp_dir};

fn launcher(ipc: &IpcFiles) -> Command {
    ipc.command(env!("CARGO_BIN_EXE_yana-test-launcher"))
}

/// A small budget: 3 epochs of 400 scene steps, weights every 20 updates.
const SMALL: [&str; 12] = [
    "--set", "train.steps_per_epoch=400",
    "--set", "runner.eval_episodes=1",
    "--set", "runner.select_episodes=4",
    "--set", "runner.end_check=false",
    "--set", "runner.weights_every=20",
    "--set", "rate.tolerance_steps=600",
];

#[test]
fn two_actors_train_end_to_end_and_every_transition_arrives() {
    let _lock = exclusive();
    let dir = temp_dir("e2e");
    let ipc = IpcFiles::new("e2e");
    let out = launcher(&ipc)
        .args(["--actors", "2", "--steps", "1200", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(SMALL)
        .output()
        .expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "launcher failed:\n{log}");
    let paths = RunPaths::new(&dir);

    // Transitions arrived from both actors, and every one that was sent was received.
    let counts = read_csv(&paths.counts());
    assert_eq!(counts.len(), 2, "{counts:?}");
    let total = all_arrived(&paths);
    for row in &counts {
        // A weights version newer than the first (1) reached both actors and was used.
        let newest: u64 = row["newest_policy_version"].parse().expect("version");
        assert!(newest > 1, "actor {} never adopted new weights", row["actor"]);
    }
    assert!(total >= 1200, "{total} transitions for a 1200-step budget");

    // Updates happened, at the configured ratio (one per scene step, within the tolerance).
    let metrics = read_csv(&paths.metrics());
    let updates: u64 = metrics.last().expect("metrics rows")["updates"].parse().expect("updates");
    assert!(updates >= 1200 - 600 && updates <= 1200, "{updates} updates for 1200 steps");
    assert!(metrics.iter().any(|r| r["name"] == "losses/critic_loss"));
    assert!(metrics.iter().any(|r| r["name"] == "charts/episodic_return"));

    // A loadable checkpoint, the config in force, an evaluation per epoch, a best model.
    let cfg = RunConfig::load(&paths.config()).expect("config in the run dir");
    assert_eq!((cfg.runner.actors, cfg.train.total_steps()), (2, 1200));
    let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("checkpoint loads");
    assert_eq!(td3.updates(), updates);
    assert_eq!(read_csv(&paths.epochs()).len(), 3, "one evaluation per epoch");
    assert!(paths.best_actor().exists() && paths.best_info().exists());

    // best/ was chosen by the validation set among every epoch (3 < 5 candidates + the last):
    // its weights are the chosen epoch's snapshot, its model.toml says how it was chosen.
    let selection = read_csv(&paths.selection());
    assert_eq!(selection.iter().map(|r| r["epoch"].parse::<u32>().expect("epoch")).collect::<std::collections::BTreeSet<_>>(), [1, 2, 3].into());
    let chosen: Vec<_> = selection.iter().filter(|r| r["chosen"] == "true").collect();
    assert_eq!(chosen.len(), 1, "{selection:?}");
    assert!(selection.iter().all(|r| r["episodes"] == "4"), "{selection:?}");
    let best_score: f32 = chosen[0]["score"].parse().expect("score");
    assert!(selection.iter().all(|r| r["score"].parse::<f32>().expect("score") <= best_score), "{selection:?}");
    let epoch: u32 = chosen[0]["epoch"].parse().expect("epoch");
    assert_eq!(std::fs::read(paths.best_actor()).expect("best"), std::fs::read(paths.snapshot(epoch)).expect("snapshot"));
    let info = yana_shared::model_info::ModelInfo::load(&paths.best_info()).expect("model.toml");
    assert_eq!(info.epoch, Some(epoch));
    assert!(info.chosen_by.as_deref().is_some_and(|c| c.contains("4 validation episodes")), "{info:?}");
    assert!(log.contains("chosen by 4 validation episodes"), "{log}");

    // The latest actor exports as a model that `launcher eval` loads, and it is the
    // checkpoint's own actor, byte for byte.
    let latest = dir.join("latest");
    let out = launcher(&ipc).args(["export-model", "--run-dir"]).arg(&dir).arg("--out").arg(&latest).output().expect("export runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(latest.join("actor.bpk")).expect("exported"), td3.actor_weights_bytes().expect("bytes"));
    yana_launcher::evaluate::Model::load(&latest.display().to_string()).expect("eval loads the export");

    // TensorBoard's own reader finds every metric of metrics.csv in the run's event files.
    let check = std::process::Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/python/check_tensorboard.py"))
        .arg(&dir)
        .output()
        .expect("python3 runs (deploy/setup.sh installs it and the tensorboard package)");
    let said = format!("{}{}", String::from_utf8_lossy(&check.stdout), String::from_utf8_lossy(&check.stderr));
    assert!(check.status.success(), "TensorBoard's reader disagrees with metrics.csv (deploy/setup.sh installs the tensorboard package):\n{said}");
    assert!(said.contains("charts/episodic_return") && said.contains("losses/critic_loss: ") && said.contains("losses/qf1_loss: ") && said.contains("losses/qf2_loss: ") && said.contains("losses/qf1_values: ") && said.contains("counts/received"), "{said}");

    // No shared memory of the run is left behind.
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The counts of a finished run: every actor sent something and lost nothing; the total.
fn all_arrived(paths: &RunPaths) -> u64 {
    let counts = read_csv(&paths.counts());
    assert!(!counts.is_empty());
    counts.iter().map(|row| {
        let (sent, received): (u64, u64) = (row["sent"].parse().expect("sent"), row["received"].parse().expect("received"));
        assert!(sent > 0 && sent == received && row["lost"] == "0", "actor {}: {row:?}", row["actor"]);
        received
    }).sum()
}

#[test]
fn a_crowd_of_12_robots_among_16_strangers_trains_on_its_views_with_edge_types_and_every_transition_arrives() {
    let _lock = exclusive();
    let dir = temp_dir("crowd");
    let ipc = IpcFiles::new("crowd");
    // The record's limits: 12 robots (each robot's view then holds 27 others) and 16 machines
    // and walkers, with noisy poses so that every transition carries the robots' views, each
    // agent of a view with its kind, which the networks read (td3.edge_types).
    let out = launcher(&ipc)
        .args(["--actors", "2", "--steps", "800", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(SMALL)
        .args(["--set", "sim.robots=12", "--set", "sim.robots_min=12", "--set", "strangers.machinery=[4,4]", "--set", "strangers.walkers=[12,12]"])
        .args(["--set", "observation.pose_std_m=0.05", "--set", "rate.learning_starts=200", "--set", "td3.edge_types=true"])
        .output()
        .expect("launcher runs");
    assert!(out.status.success(), "launcher failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let paths = RunPaths::new(&dir);
    assert!(all_arrived(&paths) >= 800);
    let typed = yana_shared::model::NetConfig::with_edges(true, false, false);
    let (best, info) = yana_shared::model_info::load_actor(&paths.best_dir()).expect("best/ loads");
    assert!(info.edge_types && best.net_config() == typed, "best/ is an actor with edge types: {info:?}");
    let cfg = RunConfig::load(&paths.config()).expect("config");
    assert_eq!((cfg.sim.robots, cfg.strangers.machinery[1] + cfg.strangers.walkers[1]), (yana_shared::MAX_AGENTS, yana_shared::MAX_STRANGERS));
    let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("checkpoint loads");
    assert!(td3.updates() > 0, "the learner trained on the crowd's transitions");
    assert_eq!(td3.actor().net_config(), typed);
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_started_from_a_saved_actor_keeps_it_while_its_critics_warm_up() {
    let _lock = exclusive();
    let dir = temp_dir("warm");
    let ipc = IpcFiles::new("warm");
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/models/yana");
    // Every update of the run is a warm-up one: the actor must come out as it went in.
    let out = launcher(&ipc)
        .args(["--actors", "1", "--steps", "800", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(SMALL)
        .args(["--set", &format!("train.init_actor=\"{model}\""), "--set", "td3.critic_warmup=100000", "--set", "rate.learning_starts=200"])
        .output()
        .expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "launcher failed:\n{log}");
    let paths = RunPaths::new(&dir);
    all_arrived(&paths);
    let cfg = RunConfig::load(&paths.config()).expect("config");
    let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("checkpoint loads");
    assert!(td3.updates() > 0 && td3.actor_updates() == 0, "{} updates, {} of the actor", td3.updates(), td3.actor_updates());
    let saved = std::fs::read(format!("{model}/actor.bpk")).expect("actor.bpk");
    let saved = yana_shared::flat_weights::load_any(yana_shared::model::NetConfig::new(true).init_actor(&burn::tensor::Device::flex()), &saved).expect("loads");
    assert_eq!(yana_shared::flat_weights::encode_actor(&td3.actor()), yana_shared::flat_weights::encode_actor(&saved), "the run's actor is the saved one");
    // The actors drove with it from the first step: its evaluations are the saved model's, not a fresh network's.
    let epochs = read_csv(&paths.epochs());
    assert!(epochs.iter().all(|r| r["success_rate"].parse::<f64>().expect("rate") > 0.0), "{epochs:?}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_stops_the_run_with_a_loadable_checkpoint_and_no_shared_memory() {
    let _lock = exclusive();
    let dir = temp_dir("sigint");
    let ipc = IpcFiles::new("sigint");
    let child = launcher(&ipc)
        .args(["--actors", "2", "--steps", "1000000", "--quiet", "--run-dir"])
        .arg(&dir)
        .args(SMALL)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("launcher starts");
    let paths = RunPaths::new(&dir);
    // Wait until training is under way: the first epoch's checkpoint exists.
    let t0 = Instant::now();
    while !paths.checkpoint().exists() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint after 120 s");
        std::thread::sleep(Duration::from_millis(100));
    }
    // ... and steps past it have arrived, so that the stop has something to checkpoint.
    let at = yana_learner::worker::saved_state(&paths).map_or(0, |s| s.inserted);
    let mut watch = yana_tests::RunWatch::open(&ipc, &dir);
    watch.wait_for("steps past the first checkpoint", Duration::from_secs(120), |p| p.inserted > at);
    drop(watch);
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(status.success());
    let out = child.wait_with_output().expect("launcher exits");
    let log = String::from_utf8_lossy(&out.stderr);
    // An interrupted run exits 130 (128 + SIGINT), after a clean stop.
    assert_eq!(out.status.code(), Some(yana_shared::exit::Exit::Interrupted.code()), "launcher after SIGINT:\n{log}");
    assert!(log.contains("interrupted") && log.contains("--resume"), "{log}");

    let cfg = RunConfig::load(&paths.config()).expect("config");
    let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex()).expect("checkpoint loads");
    assert!(td3.updates() > 0);
    let state = std::fs::read_to_string(paths.learner_state()).expect("learner state");
    assert!(state.contains("inserted = "), "{state}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn several_seeds_train_one_after_the_other_go_on_where_they_stood_and_evaluate_together() {
    let _lock = exclusive();
    let dir = temp_dir("seeds");
    let ipc = IpcFiles::new("seeds");
    let seeds = |cmd: &mut Command| {
        cmd.args(["--actors", "1", "--steps", "800", "--quiet", "--seeds", "4,9", "--run-dir"]).arg(&dir).args(SMALL);
    };
    let run = |extra: &[&str]| {
        let mut cmd = launcher(&ipc);
        seeds(&mut cmd);
        let out = cmd.args(extra).output().expect("launcher runs");
        assert!(out.status.success(), "launcher failed:\n{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let log = run(&[]);
    for k in [4u64, 9] {
        let paths = RunPaths::new(&dir.join(format!("seed-{k}")));
        assert_eq!(RunConfig::load(&paths.config()).expect("config").train.seed, k);
        assert!(paths.best_actor().exists(), "seed {k} has a best model:\n{log}");
        assert!(read_csv(&paths.counts()).iter().all(|r| r["lost"] == "0"));
    }
    // The same command again finds both seeds finished and trains nothing.
    let again = run(&[]);
    assert_eq!(again.matches("finished already").count(), 2, "{again}");
    // A seed that is missing is trained, the finished one skipped; and by the executable the
    // run began with, although its file is deleted as soon as the launcher has started (a
    // rebuild during a multi-seed run replaces it).
    std::fs::remove_dir_all(dir.join("seed-9")).expect("remove seed 9");
    let copy = dir.join("launcher-copy");
    std::fs::copy(env!("CARGO_BIN_EXE_yana-test-launcher"), &copy).expect("copy the launcher");
    let mut cmd = ipc.command(&copy);
    seeds(&mut cmd);
    let child = cmd.stderr(std::process::Stdio::piped()).spawn().expect("launcher starts");
    std::fs::remove_file(&copy).expect("delete the launcher's file");
    let out = child.wait_with_output().expect("launcher runs");
    let third = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "launcher from a deleted file failed:\n{third}");
    assert!(third.contains("seed 4 (1 of 2): finished already") && third.contains("seed 9 (2 of 2): training into"), "{third}");
    assert!(RunPaths::new(&dir.join("seed-9")).best_actor().exists(), "{third}");

    // launcher eval takes the directory as one method of two seeds.
    let out_dir = dir.join("eval");
    let out = launcher(&ipc)
        .args(["eval", "--model", &format!("YANA={}", dir.display()), "--robots", "2", "--repeats", "2", "--out"])
        .arg(&out_dir)
        .output()
        .expect("eval runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = String::from_utf8_lossy(&out.stdout);
    assert!(md.contains("| YANA (2 seeds) |"), "{md}");
    let rows = read_csv(&out_dir.join("eval.csv"));
    assert!(rows.iter().all(|r| r["method"] == "YANA" && r["seeds"] == "2"), "{rows:?}");
    assert_eq!(read_csv(&out_dir.join("eval_seeds.csv")).len(), 2 * 6, "per seed, per scenario");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

/// A first try with a small `--steps` (issue #28): a budget shorter than one epoch of the
/// embedded default config (5,000 scene steps) still ends with its one, partial epoch
/// evaluated, a `best/` chosen by validation, and exit 0.
#[test]
fn a_run_shorter_than_one_epoch_is_evaluated_and_has_a_best_model() {
    let _lock = exclusive();
    let dir = temp_dir("short");
    let ipc = IpcFiles::new("short");
    let out = launcher(&ipc)
        .args(["--actors", "2", "--steps", "300", "--quiet", "--set", "runner.select_episodes=8", "--set", "runner.end_check=false", "--run-dir"])
        .arg(&dir)
        .output()
        .expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "launcher failed:\n{log}");
    assert!(!log.contains("were not evaluated") && !log.contains("no best model"), "{log}");
    let paths = RunPaths::new(&dir);
    let cfg = RunConfig::load(&paths.config()).expect("config");
    assert!(cfg.train.total_steps() < cfg.train.steps_per_epoch, "the budget is shorter than an epoch");
    let eval = read_csv(&paths.epochs());
    assert_eq!(eval.len(), 1, "{eval:?}");
    assert_eq!((eval[0]["epoch"].as_str(), eval[0]["status"].as_str()), ("1", "ok"));
    assert!(paths.snapshot(1).exists() && paths.best_actor().exists() && paths.best_info().exists());
    let selection = read_csv(&paths.selection());
    assert_eq!(selection.len(), 1, "{selection:?}");
    assert_eq!((selection[0]["epoch"].as_str(), selection[0]["chosen"].as_str(), selection[0]["episodes"].as_str()), ("1", "true", "8"));
    assert!(read_csv(&paths.counts()).iter().all(|r| r["lost"] == "0" && r["sent"] == r["received"]));
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_resumed_run_goes_on_with_its_actors_exploration_noise_where_it_stood() {
    let _lock = exclusive();
    let dir = temp_dir("resume-schedule");
    let ipc = IpcFiles::new("resume-schedule");
    let paths = RunPaths::new(&dir);
    // The noise decays 30 times as fast as the paper's, in episodes of at most 200 steps: its
    // variance reaches the end's 0.1 (std 0.32) after 300 steps, in the first launch's third
    // episode or sooner; a schedule started again would be above 1 - 0.003 * 200 = 0.4 (std
    // 0.63) all through the resumed launch's first episode.
    let fast = ["--set", "exploration.noise_decrement=0.003", "--set", "sim.max_episode_steps=200"];
    let out = launcher(&ipc)
        .args(["--actors", "1", "--steps", "800", "--quiet"])
        .args(fast)
        .arg("--run-dir")
        .arg(&dir)
        .args(SMALL)
        .output()
        .expect("launcher runs");
    assert!(out.status.success(), "launcher failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let noise = |rows: &[std::collections::HashMap<String, String>]| -> Vec<f64> {
        rows.iter().filter(|r| r["name"] == "charts/noise_std").map(|r| r["value"].parse().expect("a number")).collect()
    };
    let before = noise(&read_csv(&paths.metrics()));
    let stood = *before.last().expect("episodes were reported");
    assert!(stood < 0.33, "the noise decayed to its end in the first launch: {before:?}");
    let state = std::fs::read_to_string(paths.learner_state()).expect("learner state");
    assert!(state.contains("noise_std = ") && state.contains("episodes = "), "the checkpoint keeps the actor's schedule:\n{state}");

    let out = launcher(&ipc).arg("--resume").arg(&dir).args(["--quiet", "--set", "train.total_steps=1600"]).output().expect("resume runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && log.contains("(resumed)"), "resume:\n{log}");
    let after = noise(&read_csv(&paths.metrics()));
    let resumed = &after[before.len()..];
    assert!(!resumed.is_empty(), "the resumed launch reported episodes: {after:?}");
    assert!(resumed[0] <= stood + 1e-6, "the resumed actor went on from noise std {stood}, not from the start: {resumed:?}");
    assert!(std::fs::read_to_string(paths.log("actor-0")).expect("actor log").contains("going on from episode"));
    assert!(read_csv(&paths.counts()).iter().all(|r| r["lost"] == "0" && r["sent"] == r["received"]));
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&dir);
}
