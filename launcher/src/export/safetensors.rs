//! safetensors files of an actor: PyTorch's names and `[out, in]` layouts (the layout is
//! documented in [`super`]).

use anyhow::{Context, Result, bail};
use yana_shared::model::Actor;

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
        // Every layer has a bias but the attention score (a softmax ignores a constant).
        match &l.bias {
            Some(b) => put(format!("{name}.bias"), vec![fan_out], b.val().into_data().iter::<f32>().collect()),
            None if name == "attention" => {}
            None => bail!("layer {name} has no bias"),
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::metadata;
    use yana_shared::config::RunConfig;
    use burn::tensor::Device;
    use yana_shared::model::NetConfig;

    #[test]
    fn safetensors_hold_every_layer_transposed_with_aligned_header_and_metadata() {
        let actor = NetConfig::new(true).init_actor(&Device::flex());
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
        assert_eq!(header["__metadata__"]["shield"], "false", "the defaults drive alone");
        let shielded = RunConfig { shield: yana_shared::config::ShieldConfig { enabled: true, ..Default::default() }, ..RunConfig::default() };
        assert!(metadata(&actor, &shielded, "test").contains(&("shield".into(), "true".into())), "a shielded recipe says so");
        let total: usize = header.as_object().expect("map").iter().filter(|(k, _)| *k != "__metadata__").map(|(_, v)| 4 * v["shape"].as_array().expect("shape").iter().map(|d| d.as_u64().expect("dim") as usize).product::<usize>()).sum();
        assert_eq!(bytes.len(), 8 + n + total, "every byte belongs to a tensor");
        let plain = NetConfig::new(false).init_actor(&Device::flex());
        let bytes = to_safetensors(&plain, &[]).expect("bytes");
        let n = u64::from_le_bytes(bytes[..8].try_into().expect("8")) as usize;
        let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("json");
        assert!(header.get("edge1.weight").is_none() && header["hidden.weight"]["shape"] == serde_json::json!([300, 400]));
    }
}
