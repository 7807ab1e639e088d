//! `launcher export-model --format safetensors|onnx`, read back by the tools their users use:
//! the `safetensors` package with the NumPy forward pass of deploy/python/yana_policy.py, and
//! onnxruntime, against yana's own actions on random observations with 0, 1 and 7 other
//! agents, for every network variant.

use burn::tensor::Device;
use std::process::Command;
use yana_shared::model::{NetConfig, ObsBatch};
use yana_shared::rng::Rng;
use yana_shared::{EDGE_WIDTH, NODE_DIM};
use yana_tests::temp_dir;

/// Runs `deploy/python/SCRIPT ARGS...` (python3 and the packages deploy/setup.sh installs);
/// its output, or what it said when it failed.
fn python(script: &str, args: &[&std::path::Path]) -> Result<String, String> {
    let out = Command::new("python3")
        .arg(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/python").join(script))
        .args(args)
        .output()
        .map_err(|e| format!("python3 does not run ({e}); deploy/setup.sh installs it with numpy, safetensors and onnxruntime"))?;
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.success() { Ok(said) } else { Err(said) }
}

fn cases(actor: &yana_shared::model::Actor, rng: &mut Rng) -> serde_json::Value {
    let mut out = Vec::new();
    for k in [0usize, 1, 7] {
        let n = 100;
        let nodes: Vec<[f32; NODE_DIM]> = (0..n).map(|_| std::array::from_fn(|_| rng.range(-1.0, 5.0))).collect();
        let d = actor.net_config().edge_width();
        let edges: Vec<Vec<[f32; EDGE_WIDTH]>> = (0..n).map(|_| (0..k).map(|_| std::array::from_fn(|_| rng.range(-1.0, 3.0))).collect()).collect();
        let mut batch = ObsBatch::for_net(n, k, actor.net_config());
        nodes.iter().zip(&edges).for_each(|(a, e)| batch.push(a, e));
        let action: Vec<f32> = actor.forward(&batch.to_tensors(&Device::flex())).into_data().iter::<f32>().collect();
        // The batch as its inputs, K slots (none for K = 0), every slot a real agent.
        let flat_edges: Vec<f32> = if k == 0 { Vec::new() } else { batch.edges.clone() };
        out.push(serde_json::json!({
            "n": n, "k": k, "d": d,
            "node": nodes.iter().flatten().collect::<Vec<_>>(),
            "edges": flat_edges,
            "mask": vec![1.0f32; n * k],
            "action": action,
        }));
    }
    serde_json::Value::Array(out)
}

#[test]
fn exported_safetensors_reproduce_yanas_actions_in_numpy() {
    let dir = temp_dir("export");
    std::fs::create_dir_all(&dir).expect("dir");
    let mut rng = Rng::new(17);
    let names = ["false", "true", "true-types", "true-prediction", "true-types-prediction"];
    let attention = names[1..].iter().map(|n| format!("{n}-attention"));
    for (net, name) in NetConfig::ALL.into_iter().zip(names.iter().map(|n| n.to_string()).chain(attention)) {
        let (edge_embedder, actor) = (net.edge_embedder, net.init_actor(&Device::flex()));
        let cfg = yana_shared::config::RunConfig::default();
        let file = dir.join(format!("actor-{name}.safetensors"));
        std::fs::write(&file, yana_launcher::export::to_safetensors(&actor, &yana_launcher::export::metadata(&actor, &cfg, "test")).expect("export")).expect("write");
        let case_file = dir.join(format!("cases-{name}.json"));
        std::fs::write(&case_file, serde_json::to_vec(&cases(&actor, &mut rng)).expect("json")).expect("write");
        let said = python("check_safetensors.py", &[&file, &case_file]).unwrap_or_else(|e| panic!("safetensors, {name}: {e}"));
        assert!(said.contains("300 observations"), "{said}");

        let model = dir.join(format!("actor-{name}.onnx"));
        std::fs::write(&model, yana_launcher::export::to_onnx(&actor, &yana_launcher::export::metadata(&actor, &cfg, "test"))).expect("write");
        let said = python("check_onnx.py", &[&model, &case_file]).unwrap_or_else(|e| panic!("onnx, {name}: {e}"));
        assert!(said.contains("300 observations") && said.contains(&format!("edge_embedder {edge_embedder}")), "{said}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `export-model --model DIR` takes a model directory in either form yana writes one: a run's
/// `best/` (flat weights: it is chosen from the evaluator's snapshots, which hold what the
/// learner broadcast) and an exported `actor.bpk` (a burnpack record). The ONNX of each gives
/// the actor's own actions in onnxruntime.
#[test]
fn export_model_takes_a_best_dir_of_flat_weights_and_an_exported_record() {
    let dir = temp_dir("export-cli");
    let mut rng = Rng::new(29);
    let actor = NetConfig::new(true).init_actor(&Device::flex());
    let case_file = dir.join("cases.json");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(&case_file, serde_json::to_vec(&cases(&actor, &mut rng)).expect("json")).expect("write");
    let info = yana_shared::model_info::ModelInfo { edge_embedder: true, ..Default::default() };
    for (form, bytes) in [("flat", yana_shared::flat_weights::encode_actor(&actor)), ("burnpack", actor.to_bytes().expect("record"))] {
        let model = dir.join(form);
        std::fs::create_dir_all(&model).expect("dir");
        std::fs::write(model.join("actor.bpk"), bytes).expect("write");
        info.save(&model.join("model.toml"), "test").expect("model.toml");
        let out_dir = dir.join(format!("{form}-onnx"));
        let out = Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
            .args(["export-model", "--format", "onnx", "--model"])
            .arg(&model)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .expect("launcher runs");
        assert!(out.status.success(), "export-model of {form} weights: {}", String::from_utf8_lossy(&out.stderr));
        let said = python("check_onnx.py", &[&out_dir.join("actor.onnx"), &case_file]).unwrap_or_else(|e| panic!("onnx of {form} weights: {e}"));
        assert!(said.contains("300 observations"), "{said}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_policy_py_computes_the_features_yana_computes_on_recorded_observations() {
    use yana_actor::sim::Scene;
    use yana_shared::config::RunConfig;
    use yana_shared::features::ego_sample;
    let mut cfg = RunConfig::default();
    (cfg.strangers.machinery, cfg.strangers.walkers) = ([1, 1], [2, 3]);
    let mut scene = Scene::new(&cfg, 5).expect("layout");
    let mut rng = Rng::new(23);
    let mut records = Vec::new();
    let mut edges = Vec::new();
    for _ in 0..60 {
        let actions: Vec<[f32; 2]> = (0..scene.records().len()).map(|_| [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]).collect();
        if scene.step(&actions).episode_over {
            scene.reset().expect("layout");
        }
        let (recs, strangers) = (scene.records(), scene.strangers());
        for (i, robot) in scene.robots().iter().enumerate() {
            let node = ego_sample(recs, strangers, i, &mut edges);
            let r = &recs[i];
            // What the robot stack has: its pose, its last command, its goal, the others'
            // poses and velocities (robots: their last command; strangers: as measured) and
            // what each is (for a model with edge types).
            let others: Vec<[f32; 6]> = recs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, o)| [o.x, o.y, o.heading, o.v_prev, o.omega_prev, 0.0])
                .chain(strangers.iter().map(|s| [s.x, s.y, s.heading, s.v, s.omega, s.kind as f32]))
                .collect();
            // The records take turns over the edge embedder's variants: the paper's 7 values,
            // with the one-hot, with the predicted positions, with both.
            let net = NetConfig::ALL[1 + records.len() % 4];
            let mut batch = yana_shared::model::ObsBatch::for_net(1, edges.len(), net);
            batch.push(&node, &edges);
            records.push(serde_json::json!({
                "lidar": r.lidar, "pose": [r.x, r.y, r.heading], "last_cmd": [r.v_prev, r.omega_prev],
                "goal": [robot.goal.x, robot.goal.y], "others": others, "edge_width": net.edge_width(),
                "edge_types": net.edge_types, "edge_prediction": net.edge_prediction,
                "node": node.to_vec(), "edges": if edges.is_empty() { Vec::new() } else { batch.edges },
            }));
        }
    }
    let dir = temp_dir("run-policy");
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("recorded.json");
    std::fs::write(&file, serde_json::to_vec(&records).expect("json")).expect("write");
    let said = python("run_policy.py", &[std::path::Path::new("--check"), &file]).unwrap_or_else(|e| panic!("{e}"));
    assert!(said.contains("features agree"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}
