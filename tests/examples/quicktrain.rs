//! In-process training loop (no IPC) for fast experiments: `quicktrain STEPS ROBOTS OBST [k=v...]`.
use burn::module::Module;
use burn::tensor::Device;
use yana_actor::policy::{Exploration, Policy};
use yana_actor::sim::Scene;
use yana_learner::{batch, replay::Replay, td3::Td3};
use yana_shared::config::RunConfig;
use yana_shared::model::NetConfig;
use yana_shared::rng::Rng;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let steps: u64 = a[1].parse().unwrap();
    let mut cfg = RunConfig::default();
    cfg.sim.robots = a[2].parse().unwrap();
    let obst: usize = a[3].parse().unwrap();
    cfg.sim.boxes = obst / 2;
    cfg.sim.cylinders = obst - obst / 2;
    let mut starts = 500usize;
    for kv in &a[4..] {
        let (k, v) = kv.split_once('=').unwrap();
        match k {
            "alr" => cfg.td3.actor_lr = v.parse().unwrap(),
            "clr" => cfg.td3.critic_lr = v.parse().unwrap(),
            "noise" => { cfg.exploration.noise_start = v.parse().unwrap(); }
            "edge" => cfg.td3.edge_embedder = v.parse().unwrap(),
            "starts" => starts = v.parse().unwrap(),
            "l2" => cfg.td3.preactivation_l2 = v.parse().unwrap(),
            _ => panic!("{k}"),
        }
    }
    let dev = Device::flex();
    let mut td3 = Td3::new(cfg.td3.clone(), 1, &dev);
    let mut policy = Policy::new(NetConfig::from(&cfg.td3));
    policy.load(1, &td3.actor_weights_bytes().unwrap()).unwrap();
    let mut scene = Scene::new(&cfg, 3).unwrap();
    let mut expl = Exploration::new(&cfg.exploration, Rng::new(4));
    let mut replay = Replay::new(100_000);
    let mut rng = Rng::new(5);
    let (mut goals, mut cols, mut robots) = (0, 0, 0);
    for step in 1..=steps {
        let acts: Vec<[f32; 2]> = policy.act(scene.records(), scene.strangers()).into_iter().map(|x| expl.perturb(x)).collect();
        expl.step();
        let out = scene.step(&acts);
        let mut t = out.transition;
        t.meta.n_agents = scene.robots().len() as u32;
        replay.push(t);
        if out.episode_over {
            for s in scene.stats() {
                robots += 1;
                match s.ending { Some(yana_actor::sim::Ending::Goal) => goals += 1, Some(yana_actor::sim::Ending::Collision) => cols += 1, _ => {} }
            }
            scene.reset().unwrap();
        }
        if replay.len() >= starts {
            let mut s = Vec::new();
            replay.sample(60, &mut rng, &mut s);
            let st = td3.update(&batch::build(&s, yana_shared::model::NetConfig::new(true))).unwrap();
            if step % 50 == 0 {
                policy.load(step, &td3.actor_weights_bytes().unwrap()).unwrap();
            }
            if step % 2500 == 0 {
                let probe = policy.act(scene.records(), scene.strangers());
                let obs = batch::build(&s, yana_shared::model::NetConfig::new(true)).obs.to_tensors(&dev);
                let a = td3.actor().valid();
                let node = yana_shared::model::celu(a.node.forward(obs.node.clone()));
                let state = match a.edge_embedding(&obs) { Some(e) => burn::tensor::Tensor::cat(vec![node, e], 1), None => node };
                let pre = a.out.forward(yana_shared::model::celu(a.hidden.forward(state)));
                let pre_abs = pre.abs().mean().into_scalar::<f32>();
                print!("pre|{pre_abs:.2}| step {step}: success {:.2} collisions {:.2} ({robots} robot-eps) q {:.2} closs {:.3} curr {:.1} act {:?}",
                    goals as f32 / robots.max(1) as f32, cols as f32 / robots.max(1) as f32, st.q_mean, st.critic_loss, scene.curriculum().max_distance(), probe[0]);
                println!();
                goals = 0; cols = 0; robots = 0;
            }
        }
    }
}
