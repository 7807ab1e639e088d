//! `launcher export-model`: the actor of a run (its latest checkpoint) or of a model
//! directory, as burn's record (`actor.bpk`, what `launcher eval` loads) or as safetensors
//! (`actor.safetensors`, for PyTorch, NumPy or any robot stack) or as an ONNX graph
//! (`actor.onnx`, for onnxruntime and the runtimes of robot stacks; [`onnx`]).
//!
//! # safetensors
//! PyTorch's names and layouts: one `torch.nn.Linear` per layer, `edge1`, `edge2` (with the
//! edge embedder), `node`, `hidden`, `out`, each `NAME.weight` `[out, in]` and `NAME.bias`
//! `[out]`, f32. The forward pass they make (`deploy/python/yana_policy.py` has it in NumPy
//! and PyTorch): `n = celu(node(x_node))`; with the edge embedder `h = celu(edge2(celu(edge1(
//! x_edges))))` per other agent, masked-out slots set to −1, `e = max over agents` (−1 with
//! none), `s = [n, e]`; `action = tanh(out(celu(hidden(s))))`, CELU with α = 1. The metadata
//! holds the variant and the values that shape the inputs and scale the outputs (lidar
//! sectors and range, the node and edge widths, v and ω limits), all as strings, as the
//! format wants.

pub(crate) mod onnx;
pub(crate) mod safetensors;

pub use onnx::to_onnx;
pub use safetensors::to_safetensors;

use anyhow::{Context, Result};
use std::path::Path;
use yana_shared::config::RunConfig;
use yana_shared::model::Actor;

/// The format `export-model` writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// burn's record, `actor.bpk`, with `model.toml` (what `launcher eval` loads).
    #[default]
    Burnpack,
    /// `actor.safetensors`: PyTorch names and `[out, in]` layouts, with metadata.
    Safetensors,
    /// `actor.onnx`: the forward pass as an ONNX graph, opset 13 ([`onnx`]).
    Onnx,
}

/// The metadata of an exported actor: its variant and the values its inputs and outputs
/// depend on, from `cfg`.
pub fn metadata(actor: &Actor, cfg: &RunConfig, source: &str) -> Vec<(String, String)> {
    let s = &cfg.sim;
    let edge = actor.net_config().edge_embedder;
    [
        ("format", "yana actor: torch.nn.Linear weights [out, in]; CELU(alpha=1) after every hidden layer; max over agents; tanh output".to_string()),
        ("variant", if edge { "YANA (edge embedder)" } else { "YA(n)A or TD3 (no edge embedder)" }.to_string()),
        ("edge_embedder", edge.to_string()),
        ("yana_version", env!("CARGO_PKG_VERSION").to_string()),
        ("source", source.to_string()),
        ("node_dim", yana_shared::NODE_DIM.to_string()),
        ("edge_types", actor.net_config().edge_types.to_string()),
        ("edge_prediction", actor.net_config().edge_prediction.to_string()),
        ("edge_attention", actor.net_config().edge_attention.to_string()),
        ("edge_dim", actor.net_config().edge_width().to_string()),
        // `true`: yana evaluates this actor behind its stranger shield (`[shield]`,
        // actor/src/shield.rs), which is not in the file: the network here drives alone.
        ("shield", cfg.shield.enabled.to_string()),
        ("shield_robots", cfg.shield.robots.to_string()),
        ("shield_room", cfg.shield.room.to_string()),
        ("lidar_sectors", yana_shared::LIDAR_SECTORS.to_string()),
        ("lidar_range_m", s.lidar_range.to_string()),
        ("v_min", s.v_min.to_string()),
        ("v_max", s.v_max.to_string()),
        ("omega_min", s.omega_min.to_string()),
        ("omega_max", s.omega_max.to_string()),
        ("dt_s", s.dt.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The run configuration that goes with a model directory: its run's `config.toml` when the
/// directory is a run's `best/` (or beside one), else the defaults.
pub fn config_near(model_dir: &Path) -> Result<(RunConfig, String)> {
    match crate::evaluate::model::own_config(model_dir) {
        Some(p) => Ok((RunConfig::load(&p)?, p.display().to_string())),
        None => Ok((RunConfig::default(), "the embedded defaults".into())),
    }
}

/// `launcher export-model`.
pub fn run(args: &crate::cli::ExportArgs) -> Result<()> {
    let (actor, info, cfg, source) = match (&args.run_dir, &args.model) {
        (Some(run_dir), _) => {
            let paths = yana_shared::run::RunPaths::new(run_dir);
            let cfg = yana_shared::config::RunConfig::load(&paths.config())?;
            let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex())?;
            let info = yana_shared::model_info::ModelInfo { updates: Some(td3.updates()), ..yana_shared::model_info::ModelInfo::of_net(yana_shared::model::NetConfig::from(&cfg.td3)) };
            (td3.actor(), info, cfg, format!("the latest checkpoint of {} ({} updates)", run_dir.display(), td3.updates()))
        }
        (None, Some(dir)) => {
            let (actor, info) = yana_shared::model_info::load_actor(dir).with_context(|| format!("--model {}", dir.display()))?;
            let (cfg, from) = config_near(dir)?;
            (actor, info, cfg, format!("{} (limits from {from})", dir.display()))
        }
        (None, None) => anyhow::bail!("export-model needs --run-dir DIR or --model DIR"),
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let write = |name: &str, data: &[u8]| {
        let p = args.out.join(name);
        yana_shared::run::write_atomic(&p, data).with_context(|| format!("cannot write {}", p.display()))
    };
    match args.format {
        Format::Burnpack => {
            write("actor.bpk", &actor.to_bytes().map_err(|e| anyhow::anyhow!("serialise the actor of {source}: {e}"))?)?;
            info.save(&args.out.join("model.toml"), &format!("the actor of {source}; weights in actor.bpk"))?;
        }
        Format::Safetensors => write("actor.safetensors", &to_safetensors(&actor, &metadata(&actor, &cfg, &source))?)?,
        Format::Onnx => write("actor.onnx", &to_onnx(&actor, &metadata(&actor, &cfg, &source)))?,
    }
    tracing::info!("the actor of {source} in {} ({:?})", args.out.display(), args.format);
    Ok(())
}
