//! `--set key=value` overrides of a run configuration, applied on its TOML form so that each
//! key is checked by the same parser as a config file.

use anyhow::{Context, Result, anyhow, bail};
use yana_shared::config::RunConfig;

/// Applies `KEY=VALUE` overrides (dotted keys, TOML values) to `cfg` and validates the result.
pub fn apply(cfg: &RunConfig, overrides: &[String]) -> Result<RunConfig> {
    if overrides.is_empty() {
        return Ok(cfg.clone());
    }
    let mut doc: toml::Table = toml::from_str(&cfg.to_toml()).context("config as TOML")?;
    for o in overrides {
        let (key, raw) = o.split_once('=').ok_or_else(|| anyhow!("--set {o:?}: expected KEY=VALUE, e.g. td3.batch_scenes=30"))?;
        let key = key.trim();
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", raw.trim()))
            .map(|mut t| t.remove("v").expect("parsed key"))
            .unwrap_or_else(|_| toml::Value::String(raw.trim().to_string()));
        let mut parts = key.split('.').collect::<Vec<_>>();
        let leaf = parts.pop().filter(|l| !l.is_empty()).ok_or_else(|| anyhow!("--set {o:?}: empty key"))?;
        let mut table = &mut doc;
        for p in parts {
            table = match table.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())) {
                toml::Value::Table(t) => t,
                _ => bail!("--set {o:?}: {p} is not a section"),
            };
        }
        table.insert(leaf.to_string(), value);
    }
    let text = toml::to_string(&doc).context("overridden config as TOML")?;
    Ok(RunConfig::from_toml(&text, "--set overrides")?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_set_nested_keys_and_bad_ones_name_the_key() {
        let c = apply(&RunConfig::default(), &["td3.batch_scenes=30".into(), "sim.robots = 4".into(), "td3.edge_embedder=false".into()]).expect("valid");
        assert_eq!((c.td3.batch_scenes, c.sim.robots, c.td3.edge_embedder), (30, 4, false));
        let e = apply(&RunConfig::default(), &["sim.robotz=4".into()]).unwrap_err().to_string();
        assert!(e.contains("robotz"), "{e}");
        let e = apply(&RunConfig::default(), &["sim.robots=99".into()]).unwrap_err().to_string();
        assert!(e.contains("sim.robots"), "{e}");
        assert!(apply(&RunConfig::default(), &["nonsense".into()]).is_err());
    }
}
