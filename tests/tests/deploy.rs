//! Every file the project ships in `deploy/` is valid: the run configs and the scenarios.

use std::path::Path;
use yana_actor::sim::scenario::Scenario;
use yana_shared::config::RunConfig;

fn files(dir: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(dir);
    let mut v: Vec<_> = std::fs::read_dir(&dir).expect("deploy dir").filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    v.sort();
    v
}

#[test]
fn every_shipped_config_is_valid() {
    // The top folder and its studies' and recipe search's folders.
    let configs: Vec<_> = ["deploy/configs", "deploy/configs/study", "deploy/configs/recipes"].iter().flat_map(|d| files(d)).collect();
    assert!(configs.len() >= 12, "{configs:?}");
    for f in configs {
        RunConfig::load(&f).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn the_six_scenarios_load_with_four_robots_each() {
    let cfg = RunConfig::default();
    let scenarios = files("deploy/scenarios");
    assert_eq!(scenarios.len(), 6);
    for f in scenarios {
        let s = Scenario::load(&f, &cfg.sim, &cfg.reward).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.robots.len(), 4, "{}", f.display());
    }
}

#[test]
fn the_diagnostic_scenarios_load() {
    let cfg = RunConfig::default();
    let scenarios = files("deploy/scenarios-diagnostic");
    assert_eq!(scenarios.len(), 2);
    for f in scenarios {
        let s = Scenario::load(&f, &cfg.sim, &cfg.reward).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.robots.len(), 3, "{}", f.display());
    }
}

#[test]
fn the_yield_probe_scenarios_load_and_keep_yields_first_two_robots() {
    let cfg = RunConfig::default();
    let scenarios = files("deploy/scenarios-diagnostic/yield-4");
    assert_eq!(scenarios.len(), 7);
    let yield_ = Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios/4-yield.toml"), &cfg.sim, &cfg.reward).expect("yield");
    for f in scenarios {
        let s = Scenario::load(&f, &cfg.sim, &cfg.reward).unwrap_or_else(|e| panic!("{e}"));
        assert!((2..=4).contains(&s.robots.len()), "{}", f.display());
        // Robot 1 is always yield's robot 1; robot 2 too, except where it starts further back.
        assert_eq!(s.robots[0], yield_.robots[0], "{}", f.display());
        assert_eq!(s.robots[1].goal, yield_.robots[1].goal, "{}", f.display());
    }
}

/// The systemd units' command lines, with the values of the shipped env files, are command
/// lines the launcher accepts (so the multi-host docs cannot drift from the CLI).
#[test]
fn the_systemd_units_run_command_lines_the_launcher_accepts() {
    use clap::Parser;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (unit, env) in [("yana-learner.service", "learner.env"), ("yana-actors.service", "actors.env")] {
        let unit_text = std::fs::read_to_string(root.join("deploy/systemd").join(unit)).expect("unit");
        let env_text = std::fs::read_to_string(root.join("deploy/multihost").join(env)).expect("env");
        let vars: Vec<(String, String)> = env_text
            .lines()
            .filter(|l| !l.trim_start().starts_with('#'))
            .filter_map(|l| l.split_once('=').map(|(k, v)| (k.trim().to_string(), v.trim().to_string())))
            .collect();
        let exec = unit_text.lines().find_map(|l| l.strip_prefix("ExecStart=")).unwrap_or_else(|| panic!("{unit}: no ExecStart"));
        let mut line = exec.to_string();
        for (k, v) in &vars {
            line = line.replace(&format!("${{{k}}}"), v);
        }
        assert!(!line.contains("${"), "{unit}: a variable the env file does not set: {line}");
        let args: Vec<&str> = line.split_whitespace().collect();
        assert!(args[0].ends_with("/launcher"), "{unit}: {line}");
        yana_launcher::cli::Cli::try_parse_from(&args).unwrap_or_else(|e| panic!("{unit}: {line}: {e}"));
    }
}
