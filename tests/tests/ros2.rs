//! `launcher drive` and `launcher sim --ros2` against DDS implementations and readers that are
//! not yana's: Cyclone DDS (the PyPI `cyclonedds` package) plays the robot; the recordings are
//! read by Python `mcap` + `mcap-ros2-support`; the simulator and three drive nodes run an
//! episode over DDS only. `deploy/setup.sh` installs the Python packages.
//!
//! Each test takes its own DDS domain (from the process id), so that runs beside each other,
//! or a robot on the same network, do not cross.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use yana_actor::policy::Policy;
use yana_actor::sim::robot::command_from_action;
use yana_shared::config::RunConfig;
use yana_shared::features::{ego_sample, relative_bearing};
use yana_shared::model::NetConfig;
use yana_shared::state::AgentRecord;
use yana_shared::LIDAR_SECTORS;
use yana_tests::temp_dir;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A DDS domain of this test process's own (10..=229), `offset` apart for each test.
fn domain(offset: u32) -> u16 {
    (10 + (std::process::id() * 7 + offset) % 220) as u16
}

fn python(script: &str, args: &[&Path]) -> Result<String, String> {
    let out = Command::new("python3")
        .arg(repo().join("deploy/python").join(script))
        .args(args)
        .output()
        .map_err(|e| format!("python3 does not run ({e}); deploy/setup.sh installs it with cyclonedds and mcap-ros2-support"))?;
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.success() { Ok(said) } else { Err(said) }
}

/// A child process stopped (SIGTERM, then a wait) when dropped.
struct Running(Child, &'static str);

impl Running {
    fn spawn(mut c: Command, what: &'static str) -> Self {
        Self(c.spawn().unwrap_or_else(|e| panic!("{what} does not start: {e}")), what)
    }

    /// Stops it with SIGTERM and returns its exit status and stderr.
    fn stop(mut self) -> (std::process::ExitStatus, String) {
        let _ = Command::new("kill").arg("-TERM").arg(self.0.id().to_string()).status();
        let start = Instant::now();
        loop {
            if let Some(s) = self.0.try_wait().expect("wait") {
                let mut err = String::new();
                if let Some(mut e) = self.0.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut err);
                }
                return (s, err);
            }
            assert!(start.elapsed() < Duration::from_secs(20), "{} did not stop on SIGTERM", self.1);
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn launcher() -> Command {
    Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
}

/// The recommended model's directory and its config.
fn recommended() -> (PathBuf, RunConfig) {
    let model = repo().join("results/models/yana");
    let cfg = RunConfig::load(&model.join("config.toml")).expect("the model's config");
    (model, cfg)
}

/// The network of the model in `model`.
fn network(model: &Path) -> Policy {
    let mut p = Policy::new(NetConfig::new(true));
    p.load(1, &std::fs::read(model.join("actor.bpk")).expect("weights")).expect("loads");
    p
}

/// No perturbation: the scenario's layout exactly.
const EXACT: yana_actor::trial::Perturbation = yana_actor::trial::Perturbation { start_std_m: 0.0, heading_std_deg: 0.0, lidar_std_m: 0.0 };

/// `sim` run to its end, then every drive node stopped: what the simulator said, and the
/// nodes' logs (each node must have exited cleanly).
fn run_sim(mut sim: Command, nodes: Vec<Running>) -> (std::process::Output, String, String) {
    let out = sim.output().expect("sim --ros2 runs");
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let mut node_logs = String::new();
    for node in nodes {
        let (status, err) = node.stop();
        assert!(status.success(), "a drive node: {status:?}\n{err}");
        node_logs.push_str(&err);
    }
    (out, said, node_logs)
}

/// The scan a case sends: 180 beams a degree apart from −89.5° (nine per sector, none on a
/// sector's edge), some of them NaN or ±inf (REP 117), and the sectors yana must make of them,
/// computed here without yana's scan mapping: the minimum over each nine valid beams, −inf as
/// `range_min`, and the cap where a sector has none.
fn scan_case(seed: u64, cap: f32) -> (serde_json::Value, [f32; LIDAR_SECTORS]) {
    let mut rng = yana_shared::rng::Rng::new(seed);
    let range_min = 0.12f32;
    let mut ranges: Vec<serde_json::Value> = Vec::new();
    let mut sectors = [cap; LIDAR_SECTORS];
    for j in 0..180 {
        let k = j / 9;
        let u = rng.range(0.0, 1.0);
        if u < 0.05 {
            ranges.push("nan".into());
        } else if u < 0.15 || k == 4 {
            // Sector 4 sees nothing at all: +inf is "no return".
            ranges.push("inf".into());
        } else if u < 0.17 {
            ranges.push("-inf".into());
            sectors[k] = sectors[k].min(range_min);
        } else {
            let r = rng.range(0.4, 9.0);
            ranges.push(serde_json::json!(r));
            sectors[k] = sectors[k].min(r);
        }
    }
    let deg = std::f32::consts::PI / 180.0;
    (serde_json::json!({"angle_min": -89.5 * deg, "angle_increment": deg, "range_min": range_min, "range_max": 12.0, "ranges": ranges}), sectors)
}

#[test]
fn a_robot_on_cyclone_dds_gets_yanas_own_action_for_0_1_and_3_neighbours_and_a_stop_when_the_scan_stops_and_the_recording_reads_back() {
    let dir = temp_dir("ros2-cyclone");
    let model = repo().join("results/models/yana");
    let cfg = RunConfig::load(&model.join("config.toml")).expect("the model's config");
    let d = domain(1);
    let neighbours = ["robot_2", "robot_3", "robot_4"];
    let goal = [3.0f32, 1.5];
    // Three cases: no neighbour, one, three; the robot a little further on each time.
    let all_n = [[1.2f32, 0.4, 2.5, 0.3, -0.2], [-0.8, 1.9, -1.0, 0.1, 0.5], [2.0, -1.0, 0.3, 0.45, 0.0]];
    let mut cases = Vec::new();
    let mut expected_inputs = Vec::new();
    for (i, k) in [0usize, 1, 3].into_iter().enumerate() {
        let own = [0.1 * i as f32, -0.2, 0.6 + 0.05 * i as f32];
        let (scan, sectors) = scan_case(40 + i as u64, cfg.sim.lidar_range);
        cases.push(serde_json::json!({"stamp": 0.1 * (i + 1) as f64, "own": own, "neighbours": &all_n[..k], "scan": scan}));
        expected_inputs.push((own, sectors, k));
    }
    let spec = serde_json::json!({"domain": d, "ns": "robot_1", "neighbours": neighbours, "goal": goal, "cases": cases});
    let spec_path = dir.join("cases.json");
    std::fs::write(&spec_path, spec.to_string()).expect("write cases");
    let mcap = dir.join("drive.mcap");
    let mut c = launcher();
    // The network alone (`+noshield`: the recommended model's shield would step in for the
    // neighbours): its action is what crosses DDS here.
    c.args(["drive", "--model"]).arg(format!("{}+noshield", model.display())).args(["--namespace", "robot_1", "--neighbours", &neighbours.join(","), "--domain-id", &d.to_string(), "--record"]).arg(&mcap);
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    let node = Running::spawn(c, "launcher drive");
    let out_path = dir.join("out.json");
    let robot = python("ros2_robot.py", &[&spec_path, &out_path]);
    let (status, stderr) = node.stop();
    robot.unwrap_or_else(|e| panic!("the Cyclone DDS robot failed: {e}\nthe node said: {stderr}"));
    assert!(status.success(), "drive exits 0 on SIGTERM: {status:?}\n{stderr}");
    let out: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out_path).expect("out.json")).expect("json");
    let twists: Vec<[f64; 2]> = serde_json::from_value(out["twists"].clone()).expect("twists");
    assert_eq!(twists.len(), 3);

    // yana's own action for each case, in-process, from the records the simulator would hold.
    let mut policy = Policy::new(NetConfig::new(true));
    policy.load(1, &std::fs::read(model.join("actor.bpk")).expect("weights")).expect("loads");
    let mut prev = (0.0f32, 0.0f32);
    for (i, ((own, sectors, k), t)) in expected_inputs.iter().zip(&twists).enumerate() {
        let (dx, dy) = (goal[0] - own[0], goal[1] - own[1]);
        let (s, co) = own[2].sin_cos();
        let (ct, st) = relative_bearing(co, s, dx, dy);
        let ego = AgentRecord { lidar: *sectors, goal_dist: (dx * dx + dy * dy).sqrt(), cos_theta: ct, sin_theta: st, v_prev: prev.0, omega_prev: prev.1, x: own[0], y: own[1], heading: own[2] };
        let mut scene = vec![ego];
        scene.extend(all_n[..*k].iter().map(|n| AgentRecord { x: n[0], y: n[1], heading: n[2], v_prev: n[3], omega_prev: n[4], ..Default::default() }));
        let mut edges = Vec::new();
        let node = ego_sample(&scene, &[], 0, &mut edges);
        assert_eq!(edges.len(), *k);
        let (v, w) = command_from_action(policy.act_one(&node, &edges), &cfg.sim);
        assert!((t[0] - f64::from(v)).abs() < 1e-5 && (t[1] - f64::from(w)).abs() < 1e-5, "case {i} ({k} neighbours): DDS {t:?}, in-process ({v}, {w})");
        assert!(t[0] != 0.0 || t[1] != 0.0, "case {i}: the robot drives");
        prev = (t[0] as f32, t[1] as f32);
    }
    let stop_after = out["stop_after_s"].as_f64().unwrap_or_else(|| panic!("no zero Twist after the scans stopped: {out}"));
    assert!((0.45..2.0).contains(&stop_after), "stopped {stop_after} s after the last scan (timeout 0.5 s)");
    assert!(stderr.contains("no scan for"), "the stop is logged: {stderr}");
    assert!(stderr.contains("dropped a malformed scan message"), "a scan with no angle increment is dropped with a warning: {stderr}");

    // The recording, read by mcap + mcap-ros2-support: every cmd_vel the node sent, the scans
    // and odometry it took.
    let said = python("check_mcap.py", &[&mcap]).unwrap_or_else(|e| panic!("check_mcap.py: {e}"));
    let rec: serde_json::Value = serde_json::from_str(said.trim()).unwrap_or_else(|e| panic!("{e}: {said}"));
    let topics = &rec["topics"];
    assert_eq!(topics["/robot_1/cmd_vel"]["schema"], "geometry_msgs/msg/Twist");
    assert_eq!(topics["/robot_1/scan"]["encoding"], "cdr");
    assert!(topics["/robot_1/scan"]["count"].as_u64().expect("scans") >= 3);
    assert!(topics["/robot_2/odom"]["count"].as_u64().expect("neighbour odom") >= 2);
    let sent: Vec<[f64; 2]> = serde_json::from_value(rec["cmd_vel"]["/robot_1/cmd_vel"].clone()).expect("cmd_vel");
    let driving: Vec<[f64; 2]> = sent.iter().copied().filter(|t| t[0] != 0.0 || t[1] != 0.0).collect();
    assert_eq!(driving, twists, "the recording's commands are the ones the robot received");
    assert!(sent.last().is_some_and(|t| *t == [0.0, 0.0]), "and the stop: {sent:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn three_drive_nodes_and_the_simulator_over_dds_run_head_on_crossing_and_a_wall_detour_on_waypoints_as_the_in_process_eval_does() {
    let dir = temp_dir("ros2-closed-loop");
    let (model, cfg) = recommended();
    // The paper's head-on and crossing, and a detour round a wall on a global path
    // (`--waypoints`: the nodes follow the simulator's `plan`, as `eval --waypoints` does).
    let wall = repo().join("deploy/scenarios-waypoints/1-wall-detour.toml").display().to_string();
    for (n, (spec, waypoints)) in [("head-on", false), ("crossing", false), (wall.as_str(), true)].into_iter().enumerate() {
        let sc = yana_launcher::ros2::sim_bridge::scenario(spec, &cfg).expect("the scenario");
        let d = domain(10 + n as u32);
        // In-process: the same layout, the same model.
        let trial = yana_actor::trial::run_trial_guided(&mut network(&model), &cfg, &sc.layout(3), 1, &EXACT, None, waypoints.then_some(yana_actor::sim::follow::TARGET_REACH_M));
        assert_eq!((trial.reached, trial.collisions), (3, 0), "{}: the in-process eval", sc.name);
        // Over DDS: three nodes, each told the other two.
        let names = ["robot_1", "robot_2", "robot_3"];
        let nodes: Vec<Running> = (0..3)
            .map(|k| {
                let others: Vec<&str> = names.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, n)| *n).collect();
                let mut c = launcher();
                // The network alone, as in-process: the local planner over DDS.
                c.args(["drive", "--model"]).arg(format!("{}+noshield", model.display())).args(["--namespace", names[k], "--neighbours", &others.join(","), "--domain-id", &d.to_string()]);
                c.stdout(Stdio::null()).stderr(Stdio::piped());
                Running::spawn(c, "launcher drive")
            })
            .collect();
        let mcap = dir.join(format!("{}.mcap", sc.name));
        let mut sim = launcher();
        sim.args(["sim", "--ros2", "--scenario", spec, "--robots", "3", "--domain-id", &d.to_string(), "--config"]).arg(model.join("config.toml")).arg("--mcap").arg(&mcap);
        if waypoints {
            sim.arg("--waypoints");
        }
        let (out, said, node_logs) = run_sim(sim, nodes);
        assert!(out.status.success(), "{}: sim --ros2 failed:\n{said}\nnodes:\n{node_logs}", sc.name);
        assert!(said.contains("3 of 3 at their goals, 0 collided"), "{}: over DDS\n{said}", sc.name);
        // About as long as in-process (the same policy on the same states; the first step
        // over DDS may see a neighbour's odometry a step late).
        let steps: u32 = said.split("collided, ").nth(1).and_then(|s| s.split_whitespace().next()).and_then(|s| s.parse().ok()).expect("scene steps");
        assert!(steps.abs_diff(trial.steps) <= 5, "{}: {steps} scene steps over DDS, {} in-process", sc.name, trial.steps);
        assert!(node_logs.contains("goal reached"), "the nodes log their arrival");
        let rec = python("check_mcap.py", &[&mcap]).unwrap_or_else(|e| panic!("check_mcap.py: {e}"));
        assert!(rec.contains("\"/robot_3/cmd_vel\"") && rec.contains("\"/clock\""), "{rec}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn drive_nodes_behind_the_shield_let_two_loaders_pass_over_dds_as_in_process_where_the_network_alone_runs_into_one() {
    let dir = temp_dir("ros2-shield");
    let (model, cfg) = recommended();
    let spec = repo().join("deploy/scenarios-shared/6-two-loaders.toml").display().to_string();
    let sc = yana_launcher::ros2::sim_bridge::scenario(&spec, &cfg).expect("the scenario");
    let layout = sc.layout(2);
    // In-process: alone, robot 1 drives into a loader; behind the node's shield (every
    // stranger a 0.5 m disc, as `drive`'s default; the walls its scan sees) both arrive.
    let alone = yana_actor::trial::run_trial(&mut network(&model), &cfg, &layout, 1, &EXACT);
    assert_eq!(alone.collided_with[0], Some(yana_actor::sim::CollisionKind::Machinery), "{alone:?}");
    // The recommended model's shield steps in for the other robots too (`shield_robots`).
    let mut inproc = yana_actor::shield::NodeShielded::behind(network(&model), yana_actor::shield::Shield::of(&cfg));
    let trial = yana_actor::trial::run_trial(&mut inproc, &cfg, &layout, 1, &EXACT);
    assert_eq!((trial.reached, trial.collisions), (2, 0), "in-process behind the shield");
    assert!(inproc.counts().changed > 0);
    // Over DDS: two nodes, each told of the other robot and of the two loaders and the walker
    // (`stranger_1..3`, whose `odom` the simulator publishes); then the same with the walker
    // from a people tracker's `people_msgs/People` (`/people`, which the simulator publishes
    // for its walkers) instead of its odometry.
    for (n, (strangers, people)) in [("stranger_1,stranger_2,stranger_3", None), ("stranger_1,stranger_2", Some("/people"))].into_iter().enumerate() {
        let d = domain(40 + n as u32);
        let names = ["robot_1", "robot_2"];
        let nodes: Vec<Running> = (0..2)
            .map(|k| {
                let mut c = launcher();
                c.args(["drive", "--model"]).arg(&model).args(["--namespace", names[k], "--neighbours", names[1 - k], "--strangers", strangers]);
                if let Some(p) = people {
                    c.args(["--people", p]);
                }
                c.args(["--domain-id", &d.to_string()]).stdout(Stdio::null()).stderr(Stdio::piped());
                Running::spawn(c, "launcher drive")
            })
            .collect();
        let mcap = dir.join(format!("two-loaders-{n}.mcap"));
        let mut sim = launcher();
        sim.args(["sim", "--ros2", "--scenario", &spec, "--robots", "2", "--domain-id", &d.to_string(), "--config"]).arg(model.join("config.toml")).arg("--mcap").arg(&mcap);
        let (out, said, node_logs) = run_sim(sim, nodes);
        assert!(out.status.success(), "sim --ros2 failed:\n{said}\nnodes:\n{node_logs}");
        assert!(said.contains("strangers /stranger_1, /stranger_2, /stranger_3"), "{said}");
        assert!(said.contains("2 of 2 at their goals, 0 collided"), "over DDS ({strangers}, people {people:?})\n{said}\nnodes:\n{node_logs}");
        let steps: u32 = said.split("collided, ").nth(1).and_then(|s| s.split_whitespace().next()).and_then(|s| s.parse().ok()).expect("scene steps");
        // About as long as in-process: the first step over DDS may see a neighbour or a stranger a
        // step late, and a robot that waits for a loader to pass then waits a little longer.
        assert!(steps.abs_diff(trial.steps) <= 15, "{steps} scene steps over DDS, {} in-process", trial.steps);
        let told = if people.is_some() { "2 stranger(s) and the people on /people behind the stranger shield" } else { "3 stranger(s) behind the stranger shield" };
        assert!(node_logs.contains(told) && node_logs.contains("shielded: ORCA's velocity instead of the policy's"), "{node_logs}");
        let rec = python("check_mcap.py", &[&mcap]).unwrap_or_else(|e| panic!("check_mcap.py: {e}"));
        assert!(rec.contains("\"/stranger_3/odom\"") && rec.contains("\"/robot_2/cmd_vel\"") && rec.contains("\"/people\""), "{rec}");
        println!("two loaders over DDS, strangers {strangers}, people {people:?}: {steps} scene steps ({} in-process)", trial.steps);
    }
    // A model that is not evaluated behind the shield takes no --strangers.
    let refused = launcher()
        .args(["drive", "--model"])
        .arg(format!("{}+noshield", model.display()))
        .args(["--strangers", "stranger_1", "--max-runtime-s", "1"])
        .output()
        .expect("drive runs");
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--strangers"), "{}", String::from_utf8_lossy(&refused.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `nav2_bt.py` (Nav2's behaviour tree, the localiser and with `relay` the velocity
/// smoother, over Cyclone DDS) with `spec` beside `sim`; returns what it saw and what the
/// simulator said (`sim` is run to its end, or stopped once the script is done if `stop_sim`).
fn play_nav2(dir: &Path, name: &str, spec: serde_json::Value, mut sim: Command, stop_sim: bool) -> (serde_json::Value, String) {
    let spec_path = dir.join(format!("{name}.json"));
    let out_path = dir.join(format!("{name}-out.json"));
    std::fs::write(&spec_path, spec.to_string()).expect("write the spec");
    let mut bt = Command::new("python3");
    bt.arg(repo().join("deploy/python/nav2_bt.py")).arg(&spec_path).arg(&out_path).stdout(Stdio::piped()).stderr(Stdio::piped());
    let bt = bt.spawn().expect("python3 runs (deploy/setup.sh installs it with cyclonedds)");
    let (sim_out, bt_out) = if stop_sim {
        sim.stdout(Stdio::piped()).stderr(Stdio::piped());
        let sim = sim.spawn().expect("sim --ros2 starts");
        let bt_out = bt.wait_with_output().expect("nav2_bt.py");
        let _ = Command::new("kill").arg("-TERM").arg(sim.id().to_string()).status();
        (sim.wait_with_output().expect("sim"), bt_out)
    } else {
        let sim_out = sim.output().expect("sim --ros2 runs");
        (sim_out, bt.wait_with_output().expect("nav2_bt.py"))
    };
    let text = |o: &std::process::Output| format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let said = format!("{}\n--- nav2_bt.py:\n{}", text(&sim_out), text(&bt_out));
    let out: serde_json::Value = std::fs::read_to_string(&out_path).ok().and_then(|s| serde_json::from_str(&s).ok()).unwrap_or_else(|| panic!("{name}: nav2_bt.py wrote nothing:\n{said}"));
    assert!(out["error"].is_null(), "{name}: nav2_bt.py: {}\n{said}\n{out}", out["error"]);
    (out, said)
}

#[test]
fn nav2s_behaviour_tree_on_cyclone_dds_drives_the_robot_through_follow_path_in_map_with_odometry_in_odom_and_a_cancel_or_a_stale_transform_stops_it() {
    let dir = temp_dir("ros2-nav2");
    let (model, cfg) = recommended();
    let wall = repo().join("deploy/scenarios-waypoints/1-wall-detour.toml").display().to_string();
    let sc = yana_launcher::ros2::sim_bridge::scenario(&wall, &cfg).expect("the scenario");
    let layout = sc.layout(1);
    // The global planner's path (what Nav2's planner server would give), in map.
    let spawn = &layout.robots[0];
    let planner = yana_actor::sim::planner::Planner::new(&layout, &cfg.reward);
    let path = planner.path([spawn.start.x, spawn.start.y], [spawn.goal.x, spawn.goal.y]).expect("a path round the wall");
    // A decoy: the path's first part, ending 3 m or more from the start.
    let k = path.iter().position(|p| ((p[0] - spawn.start.x).powi(2) + (p[1] - spawn.start.y).powi(2)).sqrt() > 3.0).expect("a path longer than 3 m");
    let decoy = path[..=k].to_vec();
    // Odometry drifted from the map: odom lies at (1.5, -0.8), turned 0.6 rad, in map.
    let map_to_odom = [1.5, -0.8, 0.6];
    let in_process = yana_actor::trial::run_trial_guided(&mut network(&model), &cfg, &layout, 1, &EXACT, None, Some(yana_actor::sim::follow::TARGET_REACH_M));
    assert_eq!(in_process.reached, 1, "in-process on waypoints");
    let sim = |d: u16, real_time: bool| {
        let mut c = launcher();
        c.args(["sim", "--ros2", "--scenario", &wall, "--robots", "1", "--domain-id", &d.to_string(), "--map-to-odom", "1.5,-0.8,0.6", "--no-tf", "--answer-timeout-s", "30", "--config"]).arg(model.join("config.toml"));
        if real_time {
            c.arg("--real-time");
        }
        c
    };
    let node = |d: u16, extra: &[&str]| {
        let mut c = launcher();
        c.args(["drive", "--model"]).arg(format!("{}+noshield", model.display())).args(["--namespace", "robot_1", "--follow-path", "--domain-id", &d.to_string()]).args(extra);
        c.stdout(Stdio::null()).stderr(Stdio::piped());
        Running::spawn(c, "launcher drive --follow-path")
    };

    // 1. A goal for another controller is aborted; a decoy path is replaced by the path, the
    //    robot follows it to its end, the result says success.
    let d = domain(50);
    let drive = node(d, &[]);
    let spec = serde_json::json!({"domain": d, "ns": "robot_1", "phase": "follow", "map_to_odom": map_to_odom, "path": path, "decoy": decoy});
    let (out, said) = play_nav2(&dir, "follow", spec, sim(d, false), false);
    let (status, log) = drive.stop();
    assert!(status.success(), "drive: {status:?}\n{log}");
    assert!(said.contains("1 of 1 at their goals, 0 collided"), "through follow_path:\n{said}\n{log}");
    assert_eq!(out["wrong_controller"]["status"], "ABORTED", "{out}");
    assert_eq!(out["wrong_controller"]["error_code"], 101, "INVALID_CONTROLLER: {out}");
    assert_eq!(out["decoy"]["status"], "ABORTED", "a new goal replaces the one in progress: {out}");
    assert_eq!((out["goal"]["status"].as_str(), out["goal"]["error_code"].as_u64()), (Some("SUCCEEDED"), Some(0)), "{out}");
    let goal_id = out["ids"]["goal"].as_str().expect("the goal's id");
    let statuses: Vec<String> = serde_json::from_value(out["statuses"][goal_id].clone()).expect("statuses");
    assert_eq!(statuses.first().map(String::as_str), Some("EXECUTING"), "{statuses:?}");
    assert_eq!(statuses.last().map(String::as_str), Some("SUCCEEDED"), "{statuses:?}");
    let feedback: Vec<[f64; 3]> = serde_json::from_value(out["feedback"][goal_id].clone()).expect("feedback");
    assert!(feedback.len() >= 20, "feedback on every command: {}", feedback.len());
    let (first, last) = (feedback[0][1], feedback[feedback.len() - 1][1]);
    let length: f32 = path.windows(2).map(|s| ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt()).sum();
    assert!(first > 0.6 * f64::from(length) && last < 0.5, "distance_to_goal from {first} to {last} (the path is {length} m)");
    let steps: u32 = said.split("collided, ").nth(1).and_then(|s| s.split_whitespace().next()).and_then(|s| s.parse().ok()).expect("scene steps");
    assert!(steps <= in_process.steps + 15, "{steps} scene steps through the action, {} in-process", in_process.steps);
    assert!(log.contains("serving follow_path as /robot_1/follow_path") && log.contains("succeeded"), "{log}");
    println!("follow_path: {steps} scene steps ({} in-process on the plan), {} feedback messages, distance_to_goal {first:.2} to {last:.2} m", in_process.steps, feedback.len());

    // 2. Behind a velocity smoother (TwistStamped on cmd_vel_nav), in real time: a cancel
    //    stops the robot; a transform that stops coming stops it, and it drives on when the
    //    transform is back.
    let d = domain(51);
    let drive = node(d, &["--cmd-vel", "cmd_vel_nav", "--stamped"]);
    let spec = serde_json::json!({"domain": d, "ns": "robot_1", "phase": "cancel", "map_to_odom": map_to_odom, "path": path, "decoy": decoy, "relay": true});
    let (out, said) = play_nav2(&dir, "cancel", spec, sim(d, true), true);
    let (status, log) = drive.stop();
    assert!(status.success(), "drive: {status:?}\n{log}");
    assert_eq!(out["cancel"]["return_code"], 0, "{out}");
    assert_eq!(out["cancel"]["canceling"].as_array().map(Vec::len), Some(1), "{out}");
    assert_eq!(out["canceled"]["status"], "CANCELED", "{out}");
    let commands: Vec<(f64, f64, f64, String)> = serde_json::from_value(out["commands"].clone()).expect("commands");
    assert!(commands.iter().all(|c| c.3 == "robot_1/base_link"), "TwistStamped in the base frame: {:?}", commands.first());
    let (off, on) = (out["tf_off_at"].as_f64().expect("tf off"), out["tf_on_at"].as_f64().expect("tf on"));
    let first_stop = commands.iter().find(|c| c.0 >= off && c.1 == 0.0 && c.2 == 0.0).expect("a stop").0 - off;
    assert!((0.8..2.5).contains(&first_stop), "stopped {first_stop:.2} s after /tf stopped (--tf-timeout-s 1)");
    assert!(commands.iter().filter(|c| c.0 > off + first_stop + 0.05 && c.0 < on).all(|c| c.1 == 0.0 && c.2 == 0.0), "stopped until /tf was back");
    assert!(commands.iter().any(|c| c.0 > on && c.1 != 0.0), "drives again");
    assert!(log.contains("map → odom is stale") && log.contains("goal canceled"), "{log}\n{said}");
    println!("cancel → CANCELED; /tf stopped: the first zero command {first_stop:.2} s later (--tf-timeout-s 1)");
    let _ = std::fs::remove_dir_all(&dir);
}
