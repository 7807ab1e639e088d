use yana_actor::policy::Policy;
use yana_actor::sim::Scene;
use yana_shared::config::RunConfig;
use yana_shared::model::NetConfig;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut p = Policy::new(NetConfig { edge_embedder: true });
    p.load(1, &bytes).unwrap();
    let cfg = RunConfig::default();
    let mut s = Scene::new(&cfg, 5).unwrap();
    for _ in 0..5 {
        let a = p.act(s.records());
        println!("{:?}", a);
        let r = &s.records()[0];
        println!("  rec0 d={} cos={} sin={} lmin={}", r.goal_dist, r.cos_theta, r.sin_theta, r.lidar_min());
        s.step(&a);
    }
}
