//! `model.toml`: what a saved actor (`actor.bpk` beside it) is. One struct for every writer:
//! the evaluator's `best/` (weights version, epoch, evaluation), `launcher export-model`
//! (updates) and hand-made averages (`sources`); only `edge_embedder` is required, since a
//! reader cannot build the network without it.
//!
//! ```toml
//! # the best evaluation so far; weights in actor.bpk
//! edge_embedder = true
//! version = 12
//! epoch = 4
//! updates = 2000
//! score = 0.25
//! success_rate = 0.5
//! collision_rate = 0.25
//! ```

use crate::run::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The contents of a `model.toml`. Unknown keys are refused, so a misspelt key is an error
/// rather than a value silently missing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// The network variant: with the edge embedder (YANA) or without (YA(n)A, TD3).
    pub edge_embedder: bool,
    /// The edge embedder reads the kinds one-hot after the paper's 7 values
    /// (`td3.edge_types`); absent: it does not.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub edge_types: bool,
    /// The edge embedder also reads the other agents' constant-velocity predicted positions
    /// (`td3.edge_prediction`); absent: it does not.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub edge_prediction: bool,
    /// The edge embedder aggregates by attention (`td3.edge_attention`); absent: by max.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub edge_attention: bool,
    /// The model drives through the stranger shield (`shield.enabled` of its run, the
    /// shield that chose it); absent: it drives alone.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shield: bool,
    /// Its shield steps in for the other robots too (`shield.robots` of its run); absent:
    /// for the machinery and walkers only.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shield_robots: bool,
    /// Its shield steps in for the room's walls and obstacles too (`shield.room` of its run).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shield_room: bool,
    /// The weights version the learner broadcast (the evaluator's models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<u64>,
    /// The epoch the weights closed (the evaluator's models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epoch: Option<u32>,
    /// Critic updates made before these weights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub updates: Option<u64>,
    /// The evaluation score, success rate minus collision rate (the evaluator's models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<f32>,
    /// The evaluation's success rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_rate: Option<f32>,
    /// The evaluation's collision rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision_rate: Option<f32>,
    /// The models these weights were made from (an average of several, say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<Vec<String>>,
    /// How the weights were chosen, when a validation set chose them (`launcher select`):
    /// the episodes, the candidates, the score's standard error and the lead over the
    /// runner-up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen_by: Option<String>,
}

/// Why a `model.toml` could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ModelInfoError {
    /// Reading or writing failed (a missing file is this).
    #[error("model info {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed TOML, an unknown key, a missing `edge_embedder` or a value of the wrong type.
    #[error("model info {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, which names the key and the line.
        message: String,
    },
}

/// The directory holding a model's `actor.bpk`: `dir` itself, or a run directory's `best/`.
pub fn weights_dir(dir: &Path) -> PathBuf {
    if dir.join("actor.bpk").exists() { dir.to_path_buf() } else { dir.join("best") }
}

/// Why a saved actor could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SavedActorError {
    /// Its `model.toml`.
    #[error(transparent)]
    Info(#[from] ModelInfoError),
    /// Its `actor.bpk` could not be read.
    #[error("actor weights {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Its `actor.bpk` is not weights of the actor `model.toml` describes.
    #[error("actor weights {path}: {source}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: crate::flat_weights::WeightsError,
    },
}

/// The actor saved in the model directory `dir` (`model.toml` read first, then `actor.bpk` in
/// either form yana writes, [`crate::flat_weights::load_any`]), with its `model.toml`.
pub fn load_actor(dir: &Path) -> Result<(crate::model::Actor, ModelInfo), SavedActorError> {
    let info = ModelInfo::load(&dir.join("model.toml"))?;
    let path = dir.join("actor.bpk");
    let bytes = std::fs::read(&path).map_err(|source| SavedActorError::Read { path: path.clone(), source })?;
    let net = info.net_config();
    let actor = crate::flat_weights::load_any(net.init_actor(&burn::tensor::Device::flex()), &bytes).map_err(|source| SavedActorError::Weights { path, source })?;
    Ok((actor, info))
}

impl ModelInfo {
    /// The network these weights are.
    pub fn net_config(&self) -> crate::model::NetConfig {
        crate::model::NetConfig { edge_embedder: self.edge_embedder, edge_types: self.edge_types, edge_prediction: self.edge_prediction, edge_attention: self.edge_attention }
    }

    /// A model.toml that says `net` and nothing else yet.
    pub fn of_net(net: crate::model::NetConfig) -> Self {
        Self { edge_embedder: net.edge_embedder, edge_types: net.edge_types, edge_prediction: net.edge_prediction, edge_attention: net.edge_attention, ..Self::default() }
    }

    /// Parses the text of `path` (which only names it in errors).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ModelInfoError> {
        toml::from_str(text).map_err(|e| ModelInfoError::Parse { path: path.to_path_buf(), message: e.to_string() })
    }

    /// Reads and parses `path`.
    pub fn load(path: &Path) -> Result<Self, ModelInfoError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelInfoError::Io { path: path.to_path_buf(), source })?;
        Self::from_toml(&text, path)
    }

    /// The TOML text, after `comment` as `#` lines (one per line of `comment`).
    pub fn to_toml(&self, comment: &str) -> String {
        let mut text: String = comment.lines().map(|l| format!("# {l}\n")).collect();
        text += &toml::to_string(self).expect("a ModelInfo always serialises");
        text
    }

    /// Writes `path` atomically (see [`write_atomic`]), with `comment` above the values.
    pub fn save(&self, path: &Path, comment: &str) -> Result<(), ModelInfoError> {
        let text = self.to_toml(comment);
        write_atomic(path, text.as_bytes()).map_err(|source| ModelInfoError::Io { path: path.to_path_buf(), source })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_writers_round_trip_and_hand_written_files_parse() {
        let dir = std::env::temp_dir().join(format!("yana-model-info-{}", std::process::id()));
        let path = dir.join("model.toml");
        let best = ModelInfo {
            edge_embedder: true,
            edge_types: true,
            edge_prediction: true,
            edge_attention: true,
            shield: true,
            shield_robots: true,
            shield_room: true,
            version: Some(12),
            epoch: Some(4),
            updates: Some(2000),
            score: Some(0.3),
            success_rate: Some(0.5),
            collision_rate: Some(0.2),
            sources: None,
            chosen_by: Some("epoch 4 chosen by 500 validation episodes".into()),
        };
        best.save(&path, "the best evaluation so far; weights in actor.bpk").expect("save");
        let text = std::fs::read_to_string(&path).expect("read");
        assert!(text.starts_with("# the best evaluation so far; weights in actor.bpk\n"), "{text}");
        assert!(text.contains("score = 0.3\n"), "f32 values are written as they print: {text}");
        assert!(text.contains("shield = true\n") && text.contains("shield_robots = true\n") && text.contains("shield_room = true\n"), "{text}");
        assert_eq!(ModelInfo::load(&path).expect("load"), best);
        let export = ModelInfo { edge_embedder: false, updates: Some(7), ..ModelInfo::default() };
        assert_eq!(ModelInfo::from_toml(&export.to_toml(""), &path).expect("parse"), export);
        assert!(!export.to_toml("").contains("shield"), "a model without the shield says nothing of it");
        let huge = ModelInfo { edge_embedder: true, version: Some(u64::MAX), ..ModelInfo::default() };
        assert_eq!(ModelInfo::from_toml(&huge.to_toml(""), &path).expect("u64 beyond i64"), huge);
        let averaged = ModelInfo::from_toml("edge_embedder = true\nsources = [\"a\", \"b\"]\n", &path).expect("parse");
        assert_eq!(averaged.sources, Some(vec!["a".into(), "b".into()]));
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn malformed_files_are_errors_naming_the_file_and_the_key() {
        let path = Path::new("/runs/r1/best/model.toml");
        for (text, key) in [
            ("edge_embedder = true\nscroe = 1.0\n", "scroe"),
            ("version = 3\n", "edge_embedder"),
            ("edge_embedder = \"yes\"\n", "edge_embedder"),
            ("edge_embedder = true\nepoch = -1\n", "epoch"),
            ("edge_embedder = true\nscore = \n", "score"),
        ] {
            let e = ModelInfo::from_toml(text, path).expect_err(text).to_string();
            assert!(e.contains("/runs/r1/best/model.toml") && e.contains(key), "{text:?}: {e}");
        }
        let e = ModelInfo::load(Path::new("/no/such/model.toml")).expect_err("missing");
        assert!(matches!(e, ModelInfoError::Io { .. }) && e.to_string().contains("/no/such/model.toml"));
    }
}
