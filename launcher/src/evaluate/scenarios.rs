//! The scenario catalogue: the paper's six scenarios built into the binary
//! (`deploy/scenarios/`), and scenario files from a directory.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use yana_actor::sim::scenario::Scenario;
use yana_shared::config::RunConfig;

/// The paper's six test scenarios (Section 5, Fig. 3), built into the binary so that an
/// installed `launcher eval` needs no checkout: the files of `deploy/scenarios/`, in order.
pub const PAPER_SCENARIOS: [(&str, &str); 6] = [
    ("1-diagonal-swap.toml", include_str!("../../../deploy/scenarios/1-diagonal-swap.toml")),
    ("2-head-on.toml", include_str!("../../../deploy/scenarios/2-head-on.toml")),
    ("3-crossing.toml", include_str!("../../../deploy/scenarios/3-crossing.toml")),
    ("4-yield.toml", include_str!("../../../deploy/scenarios/4-yield.toml")),
    ("5-converge.toml", include_str!("../../../deploy/scenarios/5-converge.toml")),
    ("6-parallel-lanes.toml", include_str!("../../../deploy/scenarios/6-parallel-lanes.toml")),
];

/// Scenario files compiled into the binary, `(file name, text)`, parsed in order.
pub fn built_in_scenarios(files: &[(&str, &str)], cfg: &RunConfig) -> Result<Vec<Scenario>> {
    files.iter().map(|(name, text)| Ok(Scenario::parse(text, &format!("the built-in scenario {name}"), &cfg.sim, &cfg.reward)?)).collect()
}

/// The scenarios of `--scenarios DIR` (its `*.toml` files in file-name order), or without
/// it the paper's six built in ([`PAPER_SCENARIOS`]).
pub fn load_scenarios(dir: Option<&Path>, cfg: &RunConfig) -> Result<Vec<Scenario>> {
    let Some(dir) = dir else {
        return built_in_scenarios(&PAPER_SCENARIOS, cfg);
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("--scenarios {}: cannot read the directory", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("--scenarios {}: no .toml scenario files there", dir.display());
    }
    files.iter().map(|f| Ok(Scenario::load(f, &cfg.sim, &cfg.reward)?)).collect()
}
