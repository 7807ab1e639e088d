//! The models `launcher eval`, `validate` and `select` drive with: a trained network's
//! weights (`best/` of a run, a model directory, or one per seed of a `seed-K/` directory), or
//! the ORCA baseline.

use anyhow::{Context, Result, anyhow};
use std::path::{Path, PathBuf};
use yana_actor::orca::{Controller, Orca};
use yana_actor::policy::Policy;
use yana_actor::shield::{NodeShielded, Shielded};
use yana_shared::config::RunConfig;
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;

/// How a model drives.
#[derive(Clone, Debug)]
pub enum Method {
    /// A trained actor network.
    Network {
        /// The weights (burnpack bytes).
        weights: Vec<u8>,
        /// The variant.
        net: NetConfig,
        /// Driven through the stranger shield ([`yana_actor::shield`]), and which.
        shield: Shield,
    },
    /// The ORCA baseline (weight-free; it sees every agent's true state).
    Orca,
}

/// Which stranger shield a network drives behind, if any, and what it steps in for besides
/// the machinery and walkers (`[shield] robots` and `room`, `model.toml`'s `shield_robots` and
/// `shield_room`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shield {
    /// None: the network alone.
    Off,
    /// The simulator's ([`yana_actor::shield::Shielded`]: every agent's state, the room's
    /// shapes): what `[shield] enabled` and `model.toml`'s `shield = true` mean.
    Scene(ShieldFor),
    /// The drive node's ([`yana_actor::shield::NodeShielded`]: strangers as 0.5 m discs, the
    /// walls the lidar sees): what a ROS 2 robot behind `launcher drive --strangers` gets.
    Node(ShieldFor),
}

/// What a shield steps in for besides the machinery and walkers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShieldFor {
    /// The other robots (`[shield] robots`).
    pub robots: bool,
    /// The room's walls and obstacles (`[shield] room`).
    pub room: bool,
}

impl ShieldFor {
    /// The shield for `cfg`'s robots that steps in for this.
    pub fn shield(self, cfg: &yana_shared::config::RunConfig) -> yana_actor::shield::Shield {
        yana_actor::shield::Shield::new(&cfg.sim, &cfg.reward).with_robots(self.robots).with_room(self.room)
    }

    /// The words a log line adds for it: ", for the other robots too", and so on.
    fn describe(self) -> String {
        match (self.robots, self.room) {
            (false, false) => String::new(),
            (true, false) => ", for the other robots too".into(),
            (false, true) => ", for the room too".into(),
            (true, true) => ", for the other robots and the room too".into(),
        }
    }
}

impl Shield {
    /// The shield a run's `[shield]` evaluates with.
    pub fn of(cfg: &yana_shared::config::ShieldConfig) -> Self {
        if cfg.enabled { Self::Scene(ShieldFor { robots: cfg.robots, room: cfg.room }) } else { Self::Off }
    }

    /// What it steps in for, if it is on.
    pub fn options(self) -> Option<ShieldFor> {
        match self {
            Self::Off => None,
            Self::Scene(f) | Self::Node(f) => Some(f),
        }
    }
}

/// A method to evaluate: a trained model (actor weights and the network variant) or ORCA.
#[derive(Clone, Debug)]
pub struct Model {
    /// Name in tables and file names.
    pub name: String,
    /// How it drives.
    pub method: Method,
    /// The training run's per-epoch evaluations, when DIR is (or is inside) a run directory.
    pub curve: Option<PathBuf>,
    /// The method this is one seed of (`NAME` of `NAME=DIR` where DIR holds `seed-K/` runs);
    /// its rows are aggregated over the seeds.
    pub group: Option<String>,
}

/// `NAME=DIR` as (NAME, DIR); a bare `DIR` is named after its last component.
fn name_and_dir(spec: &str) -> (String, PathBuf) {
    match spec.split_once('=') {
        Some((n, d)) => (n.to_string(), PathBuf::from(d)),
        None => {
            let d = PathBuf::from(spec);
            (d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| spec.into()), d)
        }
    }
}

pub use yana_shared::model_info::weights_dir;

/// The run configuration model `dir` was trained with, if it has one: `config.toml` beside
/// its weights (a model directory), or in the run directory above its `best/`.
pub fn own_config(dir: &Path) -> Option<PathBuf> {
    let w = weights_dir(dir);
    [w.join("config.toml"), w.join("..").join("config.toml")].into_iter().find(|p| p.exists())
}

/// The name `--model` takes for the ORCA baseline (any case; `NAME=ORCA` renames it).
pub const ORCA: &str = "ORCA";

/// What ends a `--model` DIR to drive the model through the stranger shield
/// (`NAME=DIR+shield`), through the drive node's (`NAME=DIR+nodeshield`), or without one
/// whatever its `model.toml` says (`NAME=DIR+noshield`); after `+shield` or `+nodeshield`, in
/// any order, `+robots` (stepping in for the other robots too) and `+room` (for the room's
/// walls and obstacles too). A directory of that very name is taken as it is.
///
/// Returns `dir` without the suffix, and the suffix as written with what it asks for.
pub fn shield_suffix(dir: &Path) -> (PathBuf, Option<(String, Shield)>) {
    let Some(text) = dir.to_str().filter(|_| !dir.exists()) else { return (dir.to_path_buf(), None) };
    let (mut rest, mut with) = (text, ShieldFor::default());
    loop {
        if let Some(r) = rest.strip_suffix("+robots").filter(|_| !with.robots) {
            (rest, with.robots) = (r, true);
        } else if let Some(r) = rest.strip_suffix("+room").filter(|_| !with.room) {
            (rest, with.room) = (r, true);
        } else {
            break;
        }
    }
    let flags = with != ShieldFor::default();
    let shield = if let Some(r) = rest.strip_suffix("+shield") {
        Some((r, Shield::Scene(with)))
    } else if let Some(r) = rest.strip_suffix("+nodeshield") {
        Some((r, Shield::Node(with)))
    } else {
        rest.strip_suffix("+noshield").filter(|_| !flags).map(|r| (r, Shield::Off))
    };
    match shield {
        Some((plain, on)) => (PathBuf::from(plain), Some((text[plain.len()..].to_string(), on))),
        None => (dir.to_path_buf(), None),
    }
}

impl Model {
    /// Reads `NAME=DIR` or `DIR`. DIR holds `actor.bpk` and `model.toml`, or is a run
    /// directory whose `best/` does; `ORCA` (where no such directory exists) is the built-in
    /// baseline.
    pub fn load(spec: &str) -> Result<Self> {
        let (name, dir) = name_and_dir(spec);
        if dir.as_os_str().eq_ignore_ascii_case(ORCA) && !dir.exists() {
            return Ok(Self { name, method: Method::Orca, curve: None, group: None });
        }
        let (dir, asked) = shield_suffix(&dir);
        if asked.is_some() && dir.as_os_str().eq_ignore_ascii_case(ORCA) {
            anyhow::bail!("--model {spec}: ORCA has no shield (it avoids every agent itself)");
        }
        let dir = weights_dir(&dir);
        let weights_path = dir.join("actor.bpk");
        let weights = std::fs::read(&weights_path).with_context(|| format!("--model {spec}: cannot read {}", weights_path.display()))?;
        let info_path = dir.join("model.toml");
        let info = ModelInfo::load(&info_path).with_context(|| format!("--model {spec}"))?;
        let own = if info.shield { Shield::Scene(ShieldFor { robots: info.shield_robots, room: info.shield_room }) } else { Shield::Off };
        let (net, shield) = (info.net_config(), asked.as_ref().map_or(own, |(_, kind)| *kind));
        let curve = [dir.join("epochs.csv"), dir.join("..").join("epochs.csv")].into_iter().find(|p| p.exists());
        let model = Self::network(name, weights, net).map_err(|e| anyhow!("--model {spec}: {}: {e}", weights_path.display()))?;
        match shield {
            Shield::Scene(with) => tracing::info!(
                "--model {spec}: drives through the stranger shield{}{}",
                with.describe(),
                if asked.is_none() { " (as its model.toml says)" } else { "" }
            ),
            Shield::Node(with) => tracing::info!("--model {spec}: drives through the drive node's stranger shield{}", with.describe()),
            Shield::Off if info.shield => tracing::info!("--model {spec}: drives without the stranger shield its model.toml asks for"),
            Shield::Off => {}
        }
        Ok(Self { curve, ..model.shielded(shield) })
    }

    /// A trained network of `weights` (checked to load), named `name`, with no curve and no
    /// group.
    pub fn network(name: String, weights: Vec<u8>, net: NetConfig) -> Result<Self, yana_actor::policy::LoadError> {
        Policy::new(net).load(1, &weights)?;
        Ok(Self { name, method: Method::Network { weights, net, shield: Shield::Off }, curve: None, group: None })
    }

    /// This model, driven through `shield` (a network only; ORCA stays).
    pub fn shielded(mut self, shield: Shield) -> Self {
        if let Method::Network { shield: s, .. } = &mut self.method {
            *s = shield;
        }
        self
    }

    /// Whether it drives through a stranger shield (the simulator's or the drive node's).
    pub fn is_shielded(&self) -> bool {
        matches!(self.method, Method::Network { shield: Shield::Scene(_) | Shield::Node(_), .. })
    }

    /// [`Model::load`], or for a DIR of several seeds (`seed-K/` run directories, as
    /// `launcher train --seeds` makes them) one model per seed, each named `NAME/seed-K`
    /// and grouped under `NAME`.
    pub fn load_all(spec: &str) -> Result<Vec<Self>> {
        let (name, dir) = name_and_dir(spec);
        let (dir, asked) = shield_suffix(&dir);
        let suffix = asked.map_or(String::new(), |(s, _)| s);
        let mut seeds: Vec<(u64, PathBuf)> = std::fs::read_dir(&dir)
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok())
                    .filter_map(|e| Some((e.file_name().to_str()?.strip_prefix("seed-")?.parse::<u64>().ok()?, e.path())))
                    .collect()
            })
            .unwrap_or_default();
        if seeds.is_empty() {
            return Ok(vec![Self::load(spec)?]);
        }
        seeds.sort();
        seeds
            .into_iter()
            .map(|(k, d)| {
                let mut m = Self::load(&format!("{name}/seed-{k}={}{suffix}", d.display()))?;
                m.group = Some(name.clone());
                Ok(m)
            })
            .collect()
    }

    /// A controller that drives robots of `cfg` the way this model does.
    pub fn controller(&self, cfg: &RunConfig) -> Box<dyn Controller> {
        match &self.method {
            Method::Network { weights, net, shield } => {
                let mut p = Policy::new(*net);
                p.load(1, weights).expect("checked at load");
                match shield {
                    Shield::Off => Box::new(p),
                    Shield::Scene(w) => Box::new(Shielded::behind(p, w.shield(cfg))),
                    Shield::Node(w) => Box::new(NodeShielded::behind(p, w.shield(cfg))),
                }
            }
            Method::Orca => Box::new(Orca::new(&cfg.sim, &cfg.reward)),
        }
    }
}
