//! Tests of `launcher eval`'s metrics, tables, scenarios and curves.

use crate::evaluate::suite::Part;
use std::path::Path;
use yana_actor::sim::{CollisionKind, Ending};
use yana_actor::trial::Trial;
use yana_shared::config::RunConfig;
use yana_shared::csv_file;
use yana_shared::model::NetConfig;
use yana_shared::model_info::ModelInfo;
use super::{curves::*, metrics::*, model::*, report::*, scenarios::*, stats::*, trials::*};
use yana_shared::config::SimConfig;

fn trial(distance: f32, steps: u32, endings: Vec<Ending>) -> Trial {
    let n = endings.len();
    Trial {
        paths: vec![vec![[0.0, 0.0]]; n],
        goals: vec![[1.0, 1.0]; n],
        collisions: endings.iter().filter(|e| **e == Ending::Collision).count() as u32,
        reached: endings.iter().filter(|e| **e == Ending::Goal).count() as u32,
        collided_with: endings.iter().map(|e| (*e == Ending::Collision).then_some(CollisionKind::Robot)).collect(),
        min_stranger_gap: vec![f32::INFINITY; n],
        near_walker: vec![(steps, 0); n],
        stranger_paths: vec![],
        endings,
        distance,
        steps,
    }
}

#[test]
fn metrics_of_shared_spaces_count_collisions_by_kind_separation_and_discomfort() {
    use yana_actor::trial::StrangerPath;
    let walker = StrangerPath { machinery: false, radius: 0.25, points: vec![[0.0, 0.0]] };
    let mut a = trial(5.0, 100, vec![Ending::Collision, Ending::Goal]);
    (a.collided_with[0], a.min_stranger_gap, a.near_walker) = (Some(CollisionKind::Walker), vec![-0.01, 0.8], vec![(50, 10), (100, 0)]);
    a.stranger_paths = vec![walker.clone()];
    let mut b = trial(5.0, 100, vec![Ending::Collision, Ending::Collision]);
    b.collided_with = vec![Some(CollisionKind::Machinery), Some(CollisionKind::Static)];
    (b.min_stranger_gap, b.near_walker) = (vec![0.3, 0.4], vec![(40, 5), (10, 0)]);
    b.stranger_paths = vec![walker];
    let s = summarise("ORCA", 2, "crowd", &[a, b], &SimConfig::default());
    assert_eq!(s.collisions_by_kind, [0.0, 0.5, 0.5, 0.5]);
    assert!((s.min_separation.expect("strangers") - (-0.01 + 0.3) / 2.0).abs() < 1e-6);
    assert!((s.discomfort.expect("walkers") - 15.0 / 200.0).abs() < 1e-12);
    let md = to_markdown(&[s.clone()], &["crowd".into()]);
    assert!(md.contains("among machinery and walkers") && md.contains("| ORCA | crowd | 0.00 | 0.50 | 0.50 | 0.50 | 0.15 | 0.075 |"), "{md}");
    assert!(md.contains("ORCA is the classical baseline"));
    let row = to_csv(&[s]).lines().nth(1).expect("row").to_string();
    let at = row.find(",0.000,0.500,0.500,0.500,0.1450,0.0750,,,,,").expect("the shared-space columns, then no seeds");
    assert_eq!(row[at..].split(',').count(), 1 + 6 + 5 + 7, "then the 7 field metrics: {row}");
}

#[test]
fn the_shared_space_scenarios_load_and_orca_gets_through_them() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios-shared");
    let cfg = RunConfig::default();
    let scenarios = load_scenarios(Some(&dir), &cfg).expect("deploy/scenarios-shared");
    assert!(scenarios.len() >= 6);
    assert!(scenarios.iter().all(|s| !s.machinery.is_empty() || !s.walkers.is_empty()), "every one shares the room");
    assert!(scenarios.iter().any(|s| !s.machinery.is_empty() && !s.walkers.is_empty()), "one has both");
    let cfg_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/configs/yana-shared.toml");
    let shared = RunConfig::load(&cfg_path).expect("yana-shared.toml");
    assert!(shared.strangers.any());
    let out = std::env::temp_dir().join(format!("yana-eval-shared-{}", std::process::id()));
    let orca = Model::load("ORCA").expect("built in");
    let parts = [Part::of_scenarios(scenarios.clone(), &[2])];
    let rows = evaluate(&EvalPlan { models: &[orca], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None, only: None, waypoints: None }).expect("evaluates");
    assert_eq!(rows.len(), scenarios.len());
    assert!(rows.iter().all(|r| r.min_separation.is_some()));
    let success = rows.iter().map(|r| r.success_rate).sum::<f64>() / rows.len() as f64;
    assert!(success > 0.7, "ORCA gets most robots through: {success}");
    assert!(out.join("trajectories_ORCA_2robots.png").exists());
    std::fs::remove_dir_all(&out).expect("clean up");
}

#[test]
fn seeds_aggregate_to_means_with_bootstrap_intervals() {
    assert_eq!(bootstrap_ci(&[0.5, 0.5, 0.5]), (0.5, 0.5));
    let (lo, hi) = bootstrap_ci(&[0.0, 0.1, 0.2, 0.3]);
    assert!(lo >= 0.0 && lo < 0.1 && hi > 0.2 && hi <= 0.3, "[{lo}, {hi}]");
    assert_eq!(bootstrap_ci(&[0.0, 0.1, 0.2, 0.3]), (lo, hi), "seeded: the same values, the same interval");
    let seed = |c: f32| summarise("YANA/seed-1", 2, "head-on", &[trial(1.0, 10, vec![Ending::Goal, if c > 0.0 { Ending::Collision } else { Ending::Goal }])], &SimConfig::default());
    let (a, b, c) = (seed(0.0), seed(1.0), seed(0.0));
    let agg = aggregate_seeds("YANA", &[&a, &b, &c]);
    assert_eq!((agg.method.as_str(), agg.runs), ("YANA", 3));
    assert!((agg.collisions.0 - 1.0 / 3.0).abs() < 1e-12);
    let sp = agg.seeds.clone().expect("spread");
    assert_eq!(sp.seeds, 3);
    assert_eq!(sp.seed_collisions, vec![0.0, 1.0, 0.0]);
    // A sum over experiments takes its interval from each seed's own sum: seeds 1 and 3
    // collide in a second experiment, seed 2 does not (sums 1, 1, 1: no spread at all).
    let other = |c: f32| summarise("YANA/seed-1", 2, "yield", &[trial(1.0, 10, vec![Ending::Goal, if c > 0.0 { Ending::Collision } else { Ending::Goal }])], &SimConfig::default());
    let agg2 = aggregate_seeds("YANA", &[&other(1.0), &other(0.0), &other(1.0)]);
    assert_eq!(collision_sums(&[&agg, &agg2]), vec!["YANA 1.00 [1.00, 1.00]".to_string()]);
    assert_eq!(collision_sums(&[&a]), vec!["YANA/seed-1 0.00".to_string()], "one run: no interval");
    assert!(sp.collisions.0 == 0.0 && sp.collisions.1 == 1.0, "{:?}", sp.collisions);
    let md = to_markdown(&[agg.clone()], &["head-on".into()]);
    assert!(md.contains("| YANA (3 seeds) |") && md.contains("0.333 [0.00, 1.00]"), "{md}");
    assert!(to_csv(&[agg]).lines().nth(1).expect("row").contains(",3,0.0000,1.0000,0.5000,1.0000,"));
}

#[test]
fn a_suite_runs_its_parts_with_their_robot_counts_and_random_episodes() {
    use crate::evaluate::suite::{Experiment, standard};
    let mut cfg = RunConfig::default();
    cfg.sim.max_episode_steps = 150;
    let mut parts = standard(&cfg).expect("the standard suite");
    // A small copy of it: two paper scenarios, both crossings, 6 random episodes a set.
    parts[0].experiments.truncate(2);
    parts[0].robots = vec![2];
    parts[1].robots = vec![4];
    for x in &mut parts[2].experiments {
        if let Experiment::Random(r) = x {
            r.episodes = 6;
        }
    }
    parts[2].robots = vec![3];
    let out = std::env::temp_dir().join(format!("yana-eval-suite-{}", std::process::id()));
    let orca = Model::load("ORCA").expect("built in");
    let rows = evaluate(&EvalPlan { models: &[orca], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None, only: None, waypoints: None }).expect("evaluates");
    let got: Vec<(&str, usize, usize)> = rows.iter().map(|r| (r.scenario.as_str(), r.robots, r.runs)).collect();
    let paper: Vec<&str> = parts[0].experiments.iter().map(Experiment::name).collect();
    assert_eq!(
        got,
        vec![(paper[0], 2, 2), (paper[1], 2, 2), ("circle-crossing", 4, 2), ("square-crossing", 4, 2), ("random", 3, 6), ("random-strangers", 3, 6)]
    );
    let strangers = &rows[5];
    assert!(strangers.min_separation.is_some() && strangers.discomfort.is_some(), "the set with strangers has them");
    assert!(rows[4].min_separation.is_none(), "the plain set has none");
    let md = std::fs::read_to_string(out.join("eval.md")).expect("eval.md");
    for title in parts.iter().map(|p| &p.title) {
        assert!(md.contains(&format!("## {title}")), "{title} in eval.md");
    }
    assert!(md.contains("random-strangers"));
    for f in ["trajectories_ORCA_paper_2robots.png", "trajectories_ORCA_crossing_4robots.png", "trajectories_ORCA_random_3robots.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The same seed gives the same table.
    let again = evaluate(&EvalPlan { models: &[Model::load("ORCA").expect("built in")], parts: &parts, repeats: 2, seed: 1, cfg: &cfg, out: &out, record: None, only: None, waypoints: None }).expect("evaluates");
    assert_eq!(rows, again);
    std::fs::remove_dir_all(&out).expect("clean up");
}

#[test]
fn a_directory_of_seeds_loads_as_one_model_per_seed() {
    let dir = std::env::temp_dir().join(format!("yana-eval-seeds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let net = NetConfig::new(true);
    for k in [3, 1] {
        let best = dir.join(format!("seed-{k}")).join("best");
        std::fs::create_dir_all(&best).expect("dir");
        std::fs::write(best.join("actor.bpk"), net.init_actor(&burn::tensor::Device::flex()).to_bytes().expect("bytes")).expect("weights");
        ModelInfo { edge_embedder: true, ..Default::default() }.save(&best.join("model.toml"), "test").expect("info");
    }
    let models = Model::load_all(&format!("YANA={}", dir.display())).expect("seeds");
    let names: Vec<_> = models.iter().map(|m| (m.name.as_str(), m.group.as_deref())).collect();
    assert_eq!(names, vec![("YANA/seed-1", Some("YANA")), ("YANA/seed-3", Some("YANA"))]);
    assert!(models.iter().all(|m| !m.is_shielded()), "their model.toml says nothing of a shield");
    assert_eq!(Model::load_all("ORCA").expect("one").len(), 1);
    // `+shield` drives every seed through the stranger shield, as does `shield = true` in a
    // model.toml; ORCA has none.
    let shielded = Model::load_all(&format!("YANA={}+shield", dir.display())).expect("seeds");
    assert_eq!(shielded.len(), 2);
    assert!(shielded.iter().all(Model::is_shielded) && shielded[0].name == "YANA/seed-1");
    let one = dir.join("seed-1").join("best");
    ModelInfo { edge_embedder: true, shield: true, ..Default::default() }.save(&one.join("model.toml"), "test").expect("info");
    assert!(Model::load(&one.display().to_string()).expect("loads").is_shielded());
    assert!(!Model::load(&format!("{}+noshield", one.display())).expect("loads").is_shielded(), "+noshield drives it alone");
    let node = Model::load(&format!("{}+nodeshield", one.display())).expect("loads");
    assert!(matches!(node.method, Method::Network { shield: Shield::Node(ShieldFor { robots: false, room: false }), .. }), "+nodeshield drives it behind the drive node's shield");
    let all = Model::load(&format!("{}+shield+robots", one.display())).expect("loads");
    assert!(matches!(all.method, Method::Network { shield: Shield::Scene(ShieldFor { robots: true, room: false }), .. }), "+shield+robots: for the other robots too");
    for suffix in ["+shield+robots+room", "+shield+room+robots"] {
        let both = Model::load(&format!("{}{suffix}", one.display())).expect("loads");
        assert!(matches!(both.method, Method::Network { shield: Shield::Scene(ShieldFor { robots: true, room: true }), .. }), "{suffix}: for the robots and the room too");
    }
    let room = Model::load(&format!("{}+nodeshield+room", one.display())).expect("loads");
    assert!(matches!(room.method, Method::Network { shield: Shield::Node(ShieldFor { robots: false, room: true }), .. }), "+nodeshield+room");
    assert!(Model::load(&format!("{}+noshield+room", one.display())).is_err(), "no flags after +noshield: a directory of that name, which is not there");
    assert!(Model::load(&format!("{}+room", one.display())).is_err(), "a flag without a shield: a directory of that name");
    ModelInfo { edge_embedder: true, shield: true, shield_robots: true, shield_room: true, ..Default::default() }.save(&one.join("model.toml"), "test").expect("info");
    assert!(matches!(Model::load(&one.display().to_string()).expect("loads").method, Method::Network { shield: Shield::Scene(ShieldFor { robots: true, room: true }), .. }), "as its model.toml says");
    let seeds = Model::load_all(&format!("YANA={}+shield+robots+room", dir.display())).expect("seeds");
    assert!(seeds.iter().all(|m| matches!(m.method, Method::Network { shield: Shield::Scene(ShieldFor { robots: true, room: true }), .. })), "every seed with the suffix's flags");
    let err = Model::load("ORCA+shield").expect_err("no shield for ORCA").to_string();
    assert!(err.contains("ORCA has no shield"), "{err}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn the_standard_crossing_scenarios_load_with_eight_robots() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios-standard");
    let scenarios = load_scenarios(Some(&dir), &RunConfig::default()).expect("deploy/scenarios-standard");
    let names: Vec<&str> = scenarios.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, vec!["circle-crossing", "square-crossing"]);
    assert!(scenarios.iter().all(|s| s.robots.len() == 8));
}

#[test]
fn a_count_beyond_a_scenarios_robots_is_named_with_what_it_runs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios-crowd");
    let scenarios = load_scenarios(Some(&dir), &RunConfig::default()).expect("deploy/scenarios-crowd");
    let counts: Vec<(String, usize)> = scenarios.iter().map(|s| (s.name.clone(), s.robots.len())).collect();
    let part = super::suite::Part::of_scenarios(scenarios, &[4, 12]);
    // Every scene with fewer than 12 robots, and only those, is named with its own count.
    let want: Vec<(&str, usize, usize)> = counts.iter().filter(|(_, n)| *n < 12).map(|(name, n)| (name.as_str(), 12, *n)).collect();
    assert!(!want.is_empty() && want.len() < counts.len(), "the crowd scenes hold a 12-robot and a smaller scene: {counts:?}");
    assert_eq!(part.short_scenarios(), want);
    assert!(super::suite::Part::of_scenarios(Vec::new(), &[12]).short_scenarios().is_empty());
}

#[test]
fn field_metrics_of_hand_built_trials() {
    let sim = SimConfig::default();
    // Robot 0 drives 2 m straight to a goal 2 m away in 50 steps (5 s; 4 s at 0.5 m/s);
    // robot 1 times out, passing robot 0 at 1 m (0.6 m between their discs).
    let mut t = trial(3.0, 50, vec![Ending::Goal, Ending::Timeout]);
    t.paths[0] = (0..=50).map(|i| [i as f32 * 0.04, 0.0]).collect();
    t.goals[0] = [2.0, 0.0];
    t.paths[1] = (0..=60).map(|i| [1.0, 1.0 - i as f32 * 0.0]).collect();
    let m = field_metrics(&[t], &sim);
    assert!((m.timeout_rate - 0.5).abs() < 1e-12);
    assert!((m.nav_time_s.expect("one arrived") - 5.0).abs() < 1e-4, "{m:?}");
    let e = m.extra_time_s.expect("one arrived");
    assert!(e.iter().all(|x| (x - 1.0).abs() < 1e-4), "{e:?}");
    assert!((m.path_length_m.expect("one arrived") - 2.0).abs() < 1e-4);
    let gap = m.min_robot_gap_m.expect("two robots");
    assert!((gap - (1.0 - 2.0 * f64::from(sim.robot_radius))).abs() < 1e-4, "{gap}");
    // Nobody arrived: no arrival metrics, and a lone robot has no gap.
    let m = field_metrics(&[trial(0.0, 10, vec![Ending::Collision])], &sim);
    assert_eq!((m.nav_time_s, m.extra_time_s, m.path_length_m, m.min_robot_gap_m), (None, None, None, None));
}

#[test]
fn a_model_name_with_a_comma_stays_one_field_of_eval_csv() {
    let s = summarise("a,b \"quoted\"", 2, "head-on", &[trial(9.0, 200, vec![Ending::Goal, Ending::Collision])], &SimConfig::default());
    let text = to_csv(&[s]);
    let t = csv_file::read_from(text.as_bytes(), Path::new("eval.csv")).expect("parses");
    assert_eq!(t.header, EVAL_CSV_HEADER);
    assert_eq!(t.rows.len(), 1);
    assert_eq!(t.rows[0].len(), EVAL_CSV_HEADER.len(), "{text}");
    assert_eq!((t.rows[0][0].as_str(), t.rows[0][2].as_str()), ("a,b \"quoted\"", "head-on"));
}

#[test]
fn seeds_make_one_learning_curve_a_mean_over_a_min_max_band_on_the_epochs_all_have() {
    let (mean, band) = mean_and_band(&[vec![(1.0, 0.2), (2.0, 0.4), (3.0, 0.9)], vec![(1.0, 0.6), (2.0, 0.8)]]);
    assert_eq!(mean.len(), 2, "epoch 3 is missing from one seed");
    assert!((mean[0].1 - 0.4).abs() < 1e-12 && (mean[1].1 - 0.6).abs() < 1e-12, "{mean:?}");
    assert_eq!(band, vec![(1.0, 0.2, 0.6), (2.0, 0.4, 0.8)]);
    assert_eq!(mean_and_band(&[]), (vec![], vec![]));
}

#[test]
fn orca_is_a_method_of_its_own() {
    let m = Model::load("ORCA").expect("built in");
    assert!(matches!(m.method, Method::Orca) && m.name == "ORCA");
    assert!(matches!(Model::load("classic=orca").expect("renamed").method, Method::Orca));
}

#[test]
fn the_built_in_scenarios_are_the_files_of_deploy_scenarios() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios");
    let cfg = RunConfig::default();
    let files = load_scenarios(Some(&dir), &cfg).expect("deploy/scenarios");
    let built_in = load_scenarios(None, &cfg).expect("built in");
    assert_eq!(built_in.len(), files.len(), "every file of deploy/scenarios is built in");
    for (a, b) in built_in.iter().zip(&files) {
        assert_eq!(a, b, "{}", a.name);
    }
}

#[test]
fn metrics_of_hand_built_trials() {
    let trials = [
        trial(10.0, 100, vec![Ending::Goal, Ending::Goal]),
        trial(6.0, 60, vec![Ending::Goal, Ending::Collision]),
        trial(8.0, 500, vec![Ending::Collision, Ending::Timeout]),
        trial(12.0, 140, vec![Ending::Goal, Ending::Goal]),
    ];
    let s = summarise("YANA", 2, "head-on", &trials, &SimConfig::default());
    assert_eq!(s.runs, 4);
    assert!((s.success_rate - 5.0 / 8.0).abs() < 1e-12);
    assert!((s.distance.0 - 9.0).abs() < 1e-9 && (s.distance.1 - 5f64.sqrt()).abs() < 1e-9);
    assert!((s.steps.0 - 200.0).abs() < 1e-9);
    assert!((s.collisions.0 - 0.5).abs() < 1e-9 && (s.collisions.1 - 0.5).abs() < 1e-9);
    let csv = to_csv(&[s.clone()]);
    assert!(csv.lines().nth(1).expect("row").starts_with("YANA,2,head-on,4,0.6250,9.000,2.236,200.00,"), "{csv}");
    let md = to_markdown(&[s], &["head-on".into()]);
    assert!(md.contains("Experiments with 2 robots") && md.contains("| YANA | 9.000 | 2.236 |"), "{md}");
}
