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
    let configs = files("deploy/configs");
    assert!(configs.len() >= 3);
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
