//! The actor as an ONNX graph (`launcher export-model --format onnx`), opset 13 (CELU exists
//! from 12; `Unsqueeze` takes its axes as an input from 13).
//!
//! Inputs `node [N, 25]`, `edges [N, K, 7]` and `mask [N, K]` (1 for a slot that holds an
//! agent, 0 for padding), N and K dynamic, K from 0; output `action [N, 2]` in [−1, 1]. The
//! graph is yana's forward pass (`shared/src/model.rs`): `n = CELU(node·Wnᵀ + bn)`; with the
//! edge embedder `h = CELU(CELU(edges·W1ᵀ + b1)·W2ᵀ + b2)`, masked slots set to −1
//! (`h·m + (m − 1)`), one more slot of −1 appended (so that the max over no agents is −1, as
//! in yana, and never an empty reduction), `e = ReduceMax over slots`, `s = [n, e]`;
//! `action = tanh(CELU(s·Whᵀ + bh)·Woᵀ + bo)`. With attention (`td3.edge_attention`) the
//! max is instead `α = Softmax over slots of (h·Wa)·m + (m − 1)·10⁹` (the appended slot's
//! score −10⁹) and `e = ReduceSum over slots of α·(masked h)`. The variants without the edge embedder keep
//! the `edges` and `mask` inputs (unused) so that every export has one interface.
//!
//! Only the messages and fields of `onnx.proto` the graph needs are declared, with its field
//! numbers, through `prost`'s derive.

use prost::Message;
use yana_shared::model::Actor;

#[derive(Clone, PartialEq, prost::Message)]
struct ModelProto {
    #[prost(int64, tag = "1")]
    ir_version: i64,
    #[prost(string, tag = "2")]
    producer_name: String,
    #[prost(string, tag = "3")]
    producer_version: String,
    #[prost(message, optional, tag = "7")]
    graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "8")]
    opset_import: Vec<OperatorSetIdProto>,
    #[prost(message, repeated, tag = "14")]
    metadata_props: Vec<StringStringEntryProto>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct OperatorSetIdProto {
    #[prost(string, tag = "1")]
    domain: String,
    #[prost(int64, tag = "2")]
    version: i64,
}

#[derive(Clone, PartialEq, prost::Message)]
struct StringStringEntryProto {
    #[prost(string, tag = "1")]
    key: String,
    #[prost(string, tag = "2")]
    value: String,
}

#[derive(Clone, PartialEq, prost::Message)]
struct GraphProto {
    #[prost(message, repeated, tag = "1")]
    node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    name: String,
    #[prost(message, repeated, tag = "5")]
    initializer: Vec<TensorProto>,
    #[prost(message, repeated, tag = "11")]
    input: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "12")]
    output: Vec<ValueInfoProto>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    output: Vec<String>,
    #[prost(string, tag = "3")]
    name: String,
    #[prost(string, tag = "4")]
    op_type: String,
    #[prost(message, repeated, tag = "5")]
    attribute: Vec<AttributeProto>,
}

/// `AttributeProto` with the kinds used here: a float (type 1), an int (2), ints (7).
#[derive(Clone, PartialEq, prost::Message)]
struct AttributeProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(float, optional, tag = "2")]
    f: Option<f32>,
    #[prost(int64, optional, tag = "3")]
    i: Option<i64>,
    #[prost(int64, repeated, tag = "8")]
    ints: Vec<i64>,
    #[prost(int32, tag = "20")]
    r#type: i32,
}

#[derive(Clone, PartialEq, prost::Message)]
struct TensorProto {
    #[prost(int64, repeated, tag = "1")]
    dims: Vec<i64>,
    /// 1: float, 7: int64.
    #[prost(int32, tag = "2")]
    data_type: i32,
    #[prost(float, repeated, tag = "4")]
    float_data: Vec<f32>,
    #[prost(int64, repeated, tag = "7")]
    int64_data: Vec<i64>,
    #[prost(string, tag = "8")]
    name: String,
}

#[derive(Clone, PartialEq, prost::Message)]
struct ValueInfoProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(message, optional, tag = "2")]
    r#type: Option<TypeProto>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct TypeProto {
    #[prost(message, optional, tag = "1")]
    tensor_type: Option<TensorTypeProto>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct TensorTypeProto {
    #[prost(int32, tag = "1")]
    elem_type: i32,
    #[prost(message, optional, tag = "2")]
    shape: Option<TensorShapeProto>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct TensorShapeProto {
    #[prost(message, repeated, tag = "1")]
    dim: Vec<Dimension>,
}

#[derive(Clone, PartialEq, prost::Message)]
struct Dimension {
    #[prost(int64, optional, tag = "1")]
    dim_value: Option<i64>,
    #[prost(string, optional, tag = "2")]
    dim_param: Option<String>,
}

const FLOAT: i32 = 1;
const INT64: i32 = 7;
/// The opset the graph is written for.
pub const OPSET: i64 = 13;

fn value_info(name: &str, dims: &[Result<i64, &str>]) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| match d {
            Ok(v) => Dimension { dim_value: Some(*v), dim_param: None },
            Err(p) => Dimension { dim_value: None, dim_param: Some(p.to_string()) },
        })
        .collect();
    ValueInfoProto { name: name.into(), r#type: Some(TypeProto { tensor_type: Some(TensorTypeProto { elem_type: FLOAT, shape: Some(TensorShapeProto { dim }) }) }) }
}

/// Builds the graph's nodes and initializers.
#[derive(Default)]
struct Graph {
    nodes: Vec<NodeProto>,
    init: Vec<TensorProto>,
}

impl Graph {
    fn op(&mut self, op: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> String {
        let name = format!("{op}_{}", self.nodes.len());
        self.nodes.push(NodeProto { input: inputs.iter().map(|s| s.to_string()).collect(), output: vec![output.into()], name, op_type: op.into(), attribute });
        output.to_string()
    }

    fn floats(&mut self, name: &str, dims: Vec<i64>, data: Vec<f32>) -> String {
        self.init.push(TensorProto { dims, data_type: FLOAT, float_data: data, int64_data: vec![], name: name.into() });
        name.to_string()
    }

    fn ints(&mut self, name: &str, data: Vec<i64>) -> String {
        self.init.push(TensorProto { dims: vec![data.len() as i64], data_type: INT64, float_data: vec![], int64_data: data, name: name.into() });
        name.to_string()
    }

    /// `x·Wᵀ + b` for a layer, any rank of `x` (MatMul broadcasts), W kept `[in, out]`.
    fn linear(&mut self, layer: &str, l: &burn::nn::Linear, x: &str) -> String {
        let [fan_in, fan_out] = l.weight.dims();
        let w = self.floats(&format!("{layer}.weight_in_out"), vec![fan_in as i64, fan_out as i64], l.weight.val().into_data().iter::<f32>().collect());
        let bias: Vec<f32> = l.bias.as_ref().map_or(vec![0.0; fan_out], |b| b.val().into_data().iter::<f32>().collect());
        let b = self.floats(&format!("{layer}.bias"), vec![fan_out as i64], bias);
        let m = self.op("MatMul", &[x, &w], &format!("{layer}_matmul"), vec![]);
        self.op("Add", &[&m, &b], &format!("{layer}_out"), vec![])
    }

    fn celu(&mut self, x: &str) -> String {
        let attr = AttributeProto { name: "alpha".into(), f: Some(1.0), i: None, ints: vec![], r#type: 1 };
        self.op("Celu", &[x], &format!("{x}_celu"), vec![attr])
    }
}

/// `actor` as an ONNX model (bytes of a `ModelProto`), with `metadata` as its properties.
pub fn to_onnx(actor: &Actor, metadata: &[(String, String)]) -> Vec<u8> {
    let mut g = Graph::default();
    let n = g.linear("node", &actor.node, "node");
    let n = g.celu(&n);
    let state = match (&actor.edge1, &actor.edge2) {
        (Some(e1), Some(e2)) => {
            let h = g.linear("edge1", e1, "edges");
            let h = g.celu(&h);
            let h = g.linear("edge2", e2, &h);
            let h = g.celu(&h);
            let axis2 = g.ints("axis_2", vec![2]);
            let m = g.op("Unsqueeze", &["mask", &axis2], "mask_3d", vec![]);
            let one = g.floats("one", vec![], vec![1.0]);
            let m_minus_one = g.op("Sub", &[&m, &one], "mask_minus_one", vec![]);
            let hm = g.op("Mul", &[&h, &m], "edges_masked", vec![]);
            let hm = g.op("Add", &[&hm, &m_minus_one], "edges_masked_to_minus_one", vec![]);
            // One slot of −1 per sample: [N, 1, 80] from N = shape(node)[0].
            let shape = g.op("Shape", &["node"], "node_shape", vec![]);
            let (zero, one_i) = (g.ints("index_0", vec![0]), g.ints("index_1", vec![1]));
            let batch = g.op("Slice", &[&shape, &zero, &one_i], "batch", vec![]);
            let rest = g.ints("slot_and_width", vec![1, yana_shared::model::EDGE_EMBED as i64]);
            let axis = |i| AttributeProto { name: "axis".into(), f: None, i: Some(i), ints: vec![], r#type: 2 };
            let fill_shape = g.op("Concat", &[&batch, &rest], "fill_shape", vec![axis(0)]);
            let minus_one = g.floats("minus_one", vec![1, 1, yana_shared::model::EDGE_EMBED as i64], vec![-1.0; yana_shared::model::EDGE_EMBED]);
            let fill = g.op("Expand", &[&minus_one, &fill_shape], "empty_slot", vec![]);
            let slots = g.op("Concat", &[&hm, &fill], "slots", vec![axis(1)]);
            let keepdims = AttributeProto { name: "keepdims".into(), f: None, i: Some(0), ints: vec![], r#type: 2 };
            let e = match &actor.attention {
                None => {
                    let axes = AttributeProto { name: "axes".into(), f: None, i: None, ints: vec![1], r#type: 7 };
                    g.op("ReduceMax", &[&slots], "edge_embedding", vec![axes, keepdims])
                }
                Some(a) => {
                    let s = g.linear("attention", a, &h);
                    let sm = g.op("Mul", &[&s, &m], "scores_masked", vec![]);
                    let big = g.floats("masked_score", vec![], vec![yana_shared::model::MASKED_SCORE]);
                    let below = g.op("Mul", &[&m_minus_one, &big], "mask_score_offset", vec![]);
                    let sm = g.op("Add", &[&sm, &below], "scores_masked_down", vec![]);
                    let one_score = g.ints("slot_and_one", vec![1, 1]);
                    let score_shape = g.op("Concat", &[&batch, &one_score], "empty_score_shape", vec![axis(0)]);
                    let down = g.floats("minus_masked_score", vec![1, 1, 1], vec![-yana_shared::model::MASKED_SCORE]);
                    let empty = g.op("Expand", &[&down, &score_shape], "empty_slot_score", vec![]);
                    let scores = g.op("Concat", &[&sm, &empty], "slot_scores", vec![axis(1)]);
                    let alpha = g.op("Softmax", &[&scores], "attention_weights", vec![axis(1)]);
                    let weighted = g.op("Mul", &[&alpha, &slots], "slots_weighted", vec![]);
                    g.op("ReduceSum", &[&weighted, &one_i], "edge_embedding", vec![keepdims])
                }
            };
            g.op("Concat", &[&n, &e], "state", vec![axis(1)])
        }
        _ => n,
    };
    let h = g.linear("hidden", &actor.hidden, &state);
    let h = g.celu(&h);
    let a = g.linear("out", &actor.out, &h);
    g.op("Tanh", &[&a], "action", vec![]);
    let graph = GraphProto {
        node: g.nodes,
        name: "yana_actor".into(),
        initializer: g.init,
        input: vec![
            value_info("node", &[Err("N"), Ok(yana_shared::NODE_DIM as i64)]),
            value_info("edges", &[Err("N"), Err("K"), Ok(actor.net_config().edge_width() as i64)]),
            value_info("mask", &[Err("N"), Err("K")]),
        ],
        output: vec![value_info("action", &[Err("N"), Ok(yana_shared::ACTION_DIM as i64)])],
    };
    ModelProto {
        ir_version: 7,
        producer_name: "yana".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
        metadata_props: metadata.iter().map(|(k, v)| StringStringEntryProto { key: k.clone(), value: v.clone() }).collect(),
    }
    .encode_to_vec()
}
