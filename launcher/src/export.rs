//! `launcher export-model`: the actor of a run (its latest checkpoint) or of a model
//! directory, as burn's record (`actor.bpk`, what `launcher eval` loads) or as safetensors
//! (`actor.safetensors`, for PyTorch, NumPy or any robot stack) or as an ONNX graph
//! (`actor.onnx`, for onnxruntime and the runtimes of robot stacks; `crate::onnx`).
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

use anyhow::{Context, Result, bail};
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
    /// `actor.onnx`: the forward pass as an ONNX graph, opset 13 (`crate::onnx`).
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
        ("edge_dim", yana_shared::EDGE_DIM.to_string()),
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

/// `actor` as a safetensors file: an 8-byte little-endian header length, the JSON header
/// (padded with spaces to a multiple of 8), the tensors' bytes in header order.
pub fn to_safetensors(actor: &Actor, metadata: &[(String, String)]) -> Result<Vec<u8>> {
    let mut header = serde_json::Map::new();
    let mut data: Vec<u8> = Vec::new();
    let mut put = |name: String, shape: Vec<usize>, values: Vec<f32>| {
        let start = data.len();
        for v in &values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        header.insert(name, serde_json::json!({ "dtype": "F32", "shape": shape, "data_offsets": [start, data.len()] }));
    };
    for (name, l) in actor.named_layers() {
        let [fan_in, fan_out] = l.weight.dims();
        let w: Vec<f32> = l.weight.val().into_data().iter::<f32>().collect();
        // burn's Linear keeps [in, out]; PyTorch's [out, in].
        let transposed: Vec<f32> = (0..fan_out).flat_map(|o| (0..fan_in).map(move |i| (o, i))).map(|(o, i)| w[i * fan_out + o]).collect();
        put(format!("{name}.weight"), vec![fan_out, fan_in], transposed);
        let Some(b) = &l.bias else { bail!("layer {name} has no bias") };
        put(format!("{name}.bias"), vec![fan_out], b.val().into_data().iter::<f32>().collect());
    }
    let meta: serde_json::Map<String, serde_json::Value> = metadata.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect();
    header.insert("__metadata__".into(), serde_json::Value::Object(meta));
    let mut json = serde_json::to_vec(&header).context("safetensors header")?;
    while json.len() % 8 != 0 {
        json.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + json.len() + data.len());
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&data);
    Ok(out)
}

/// The run configuration that goes with a model directory: its run's `config.toml` when the
/// directory is a run's `best/` (or beside one), else the defaults.
pub fn config_near(model_dir: &Path) -> Result<(RunConfig, String)> {
    for p in [model_dir.join("config.toml"), model_dir.join("..").join("config.toml")] {
        if p.exists() {
            return Ok((RunConfig::load(&p)?, p.display().to_string()));
        }
    }
    Ok((RunConfig::default(), "the embedded defaults".into()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;
    use yana_shared::model::NetConfig;

    #[test]
    fn safetensors_hold_every_layer_transposed_with_aligned_header_and_metadata() {
        let actor = NetConfig { edge_embedder: true }.init_actor(&Device::flex());
        let bytes = to_safetensors(&actor, &metadata(&actor, &RunConfig::default(), "test")).expect("bytes");
        let n = u64::from_le_bytes(bytes[..8].try_into().expect("8")) as usize;
        assert_eq!(n % 8, 0);
        let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("json");
        let hidden = &header["hidden.weight"];
        assert_eq!(hidden["shape"], serde_json::json!([300, 480]));
        let [s, e] = [0, 1].map(|i| hidden["data_offsets"][i].as_u64().expect("offset") as usize);
        assert_eq!(e - s, 4 * 300 * 480);
        // Row o of the exported [out, in] weight is column o of burn's [in, out] one.
        let w: Vec<f32> = actor.hidden.weight.val().into_data().iter::<f32>().collect();
        let at = |o: usize, i: usize| f32::from_le_bytes(bytes[8 + n + s + 4 * (o * 480 + i)..][..4].try_into().expect("4"));
        assert_eq!((at(7, 3), at(299, 479)), (w[3 * 300 + 7], w[479 * 300 + 299]));
        assert_eq!(header["__metadata__"]["edge_embedder"], "true");
        assert_eq!(header["__metadata__"]["v_max"], "0.5");
        let total: usize = header.as_object().expect("map").iter().filter(|(k, _)| *k != "__metadata__").map(|(_, v)| 4 * v["shape"].as_array().expect("shape").iter().map(|d| d.as_u64().expect("dim") as usize).product::<usize>()).sum();
        assert_eq!(bytes.len(), 8 + n + total, "every byte belongs to a tensor");
        let plain = NetConfig { edge_embedder: false }.init_actor(&Device::flex());
        let bytes = to_safetensors(&plain, &[]).expect("bytes");
        let n = u64::from_le_bytes(bytes[..8].try_into().expect("8")) as usize;
        let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("json");
        assert!(header.get("edge1.weight").is_none() && header["hidden.weight"]["shape"] == serde_json::json!([300, 400]));
    }
}
