//! `launcher bench --ros2`: the drive node's latency, scan in to `cmd_vel` out. A drive node
//! (the recommended model, 3 neighbours) runs in a thread on its own DDS participant; a robot
//! on another participant of this process publishes odometry, the neighbours' odometry and a
//! 360-beam scan, and waits for the command each time. Rows: inside the node (from taking the
//! scan to publishing the command: sector mapping, features, the forward pass, the write),
//! the robot's round trip (that, plus DDS both ways over the loopback), and the forward pass
//! alone; p50 and p99 over `--quick` 100 / 1,000 scans. Twice, in one run: as a plain node
//! (goal on `goal_pose`, everything in one frame, a `Twist`), and as Nav2's controller
//! (`--follow-path`: the goal a `follow_path` action goal in `map`, odometry in `odom` with
//! `map→odom` on `/tf` each scan, a `TwistStamped` on `cmd_vel_nav`: every pose through a tf
//! lookup, the action's feedback after every command). Writes `bench-ros2.csv`.

use super::{BenchArgs, Table, percentile};
use crate::ros2::drive::{DriveNode, Wiring, load_model};
use crate::ros2::follow_path::{self, FollowPathFeedback, FollowPathGoal, FollowPathResult};
use crate::ros2::msgs::{Header, LaserScan, Odometry, Path, PoseStamped, Quaternion, TFMessage, Time, Transform, TransformStamped, Twist, TwistStamped, Vector3};
use crate::ros2::pilot::{Pilot, PilotConfig};
use crate::ros2::topics;
use anyhow::{Context, Result, bail};
use ros2_client::action::ActionClientQosPolicies;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{ActionTypeName, Name, ServiceMapping};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn odom(frame: &str, x: f64, y: f64, yaw: f64, t: f64) -> Odometry {
    Odometry::planar(Time::from_secs(t), frame, "base_link", x, y, yaw, 0.2, 0.0)
}

/// `launcher bench --ros2`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let n = if a.quick { 100 } else { 1000 };
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/models/yana");
    let model = if model.exists() { model } else { std::path::PathBuf::from("results/models/yana") };
    let (mut policy, _, _) = load_model(&model, None)?;
    // The forward pass alone, on the same input size (3 edges).
    let node_in = [1.0f32; yana_shared::NODE_DIM];
    let edges = [[0.5f32; yana_shared::EDGE_WIDTH]; 3];
    let forward: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(policy.act_one(&node_in, &edges));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    let domain = 200 + (std::process::id() % 30) as u16;
    let (inside, round_trip) = measure(&model, domain, n, false)?;
    let (nav2_inside, nav2_round_trip) = measure(&model, domain + 1, n, true)?;
    let mut t = Table::default();
    eprintln!("the drive node's latency over {n} scans (360 beams, 3 neighbours)");
    t.push("ros2_node_scan_to_cmd_vel_us_p50", percentile(inside.clone(), 0.5), "us");
    t.push("ros2_node_scan_to_cmd_vel_us_p99", percentile(inside, 0.99), "us");
    t.push("ros2_round_trip_us_p50", percentile(round_trip.clone(), 0.5), "us");
    t.push("ros2_round_trip_us_p99", percentile(round_trip, 0.99), "us");
    t.push("ros2_nav2_node_scan_to_cmd_vel_us_p50", percentile(nav2_inside.clone(), 0.5), "us");
    t.push("ros2_nav2_node_scan_to_cmd_vel_us_p99", percentile(nav2_inside, 0.99), "us");
    t.push("ros2_nav2_round_trip_us_p50", percentile(nav2_round_trip.clone(), 0.5), "us");
    t.push("ros2_nav2_round_trip_us_p99", percentile(nav2_round_trip, 0.99), "us");
    t.push("ros2_forward_pass_us_p50", percentile(forward.clone(), 0.5), "us");
    t.push("ros2_forward_pass_us_p99", percentile(forward, 0.99), "us");
    t.push("cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64, "cores");
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let csv = a.out.join("bench-ros2.csv");
    t.write_csv(&csv)?;
    eprintln!("{}", csv.display());
    Ok(())
}

/// `n` scans answered by a drive node on `domain`: the times inside the node and the robot's
/// round trips, µs. `nav2`: the node as Nav2's controller (see the module's doc).
fn measure(model: &std::path::Path, domain: u16, n: usize, nav2: bool) -> Result<(Vec<f64>, Vec<f64>)> {
    let (policy, cfg, _) = load_model(model, None)?;
    let neighbours: Vec<String> = ["robot_2", "robot_3", "robot_4"].map(String::from).to_vec();
    let pilot = Pilot::new(PilotConfig::new(cfg.sim.clone()), policy, neighbours.len());
    // Both ends are ros2-client's here, so the services' mapping is its own (Enhanced); the
    // node's Cyclone mapping is tested against Cyclone DDS in tests/tests/ros2.rs.
    let wiring = if nav2 {
        Wiring { cmd_vel: topics::CMD_VEL_NAV.into(), stamped: true, follow_path: Some((topics::FOLLOW_PATH.into(), "FollowPath".into(), ServiceMapping::Enhanced)), people: None }
    } else {
        Wiring::default()
    };
    let node = DriveNode::open(pilot, domain, "robot_1", &neighbours, &[], &wiring, None)?;
    let stop = Arc::new(AtomicBool::new(false));
    let stop_node = stop.clone();
    let worker = std::thread::spawn(move || node.run_until(|| stop_node.load(Ordering::Relaxed)));

    // The robot (and with `nav2`, Nav2's behaviour tree and localiser).
    let mut robot = topics::node(domain, "/", "bench_robot")?;
    let (sensor, reliable) = (topics::sensor_qos(), topics::reliable_qos());
    let scan_pub = robot.create_publisher::<LaserScan>(&topics::topic::<LaserScan>(&robot, "/robot_1", topics::SCAN, &sensor)?, Some(sensor.clone()))?;
    let odom_pub = robot.create_publisher::<Odometry>(&topics::topic::<Odometry>(&robot, "/robot_1", topics::ODOM, &reliable)?, Some(reliable.clone()))?;
    let goal_pub = robot.create_publisher::<PoseStamped>(&topics::topic::<PoseStamped>(&robot, "/robot_1", topics::GOAL, &reliable)?, Some(reliable.clone()))?;
    let tf_pub = robot.create_publisher::<TFMessage>(&topics::topic::<TFMessage>(&robot, "/", topics::TF, &topics::tf_qos())?, Some(topics::tf_qos()))?;
    let mut n_pubs = Vec::new();
    for ns in &neighbours {
        n_pubs.push(robot.create_publisher::<Odometry>(&topics::topic::<Odometry>(&robot, &format!("/{ns}"), topics::ODOM, &reliable)?, Some(reliable.clone()))?);
    }
    let mut plain = None;
    let mut stamped = None;
    let mut poll = Poll::new()?;
    if nav2 {
        let mut c = robot.create_subscription::<TwistStamped>(&topics::topic::<TwistStamped>(&robot, "/robot_1", topics::CMD_VEL_NAV, &reliable)?, Some(reliable.clone()))?;
        poll.registry().register(&mut c, Token(0), Interest::READABLE)?;
        stamped = Some(c);
    } else {
        let mut c = robot.create_subscription::<Twist>(&topics::topic::<Twist>(&robot, "/robot_1", topics::CMD_VEL, &reliable)?, Some(reliable.clone()))?;
        poll.registry().register(&mut c, Token(0), Interest::READABLE)?;
        plain = Some(c);
    }
    let take = || -> bool {
        match (&plain, &stamped) {
            (Some(c), _) => c.take().ok().flatten().is_some(),
            (_, Some(c)) => c.take().ok().flatten().is_some(),
            _ => false,
        }
    };
    let mut events = Events::with_capacity(8);
    // odom lies at (1, 2), turned 0.5 rad, in map; the goal 50 m ahead.
    let map_to_odom = TransformStamped {
        header: Header { frame_id: "map".into(), ..Default::default() },
        child_frame_id: "odom".into(),
        transform: Transform { translation: Vector3 { x: 1.0, y: 2.0, z: 0.0 }, rotation: Quaternion::from_yaw(0.5) },
    };
    let frame = if nav2 { "odom" } else { "map" };
    let action = if nav2 {
        let (pkg, ty) = follow_path::ACTION_TYPE;
        let q = topics::action_qos();
        let qos = ActionClientQosPolicies { goal_service: q.goal_service, result_service: q.result_service, cancel_service: q.cancel_service, feedback_subscription: q.feedback_publisher, status_subscription: q.status_publisher };
        let name = Name::new("/robot_1", topics::FOLLOW_PATH)?;
        Some(robot.create_action_client::<FollowPathGoal, FollowPathResult, FollowPathFeedback>(ServiceMapping::Enhanced, &name, &ActionTypeName::new(pkg, ty), qos)?)
    } else {
        None
    };
    let path = Path { header: Header { frame_id: "map".into(), ..Default::default() }, poses: (0..=50).map(|i| PoseStamped::at(Header { frame_id: "map".into(), ..Default::default() }, 1.0 + f64::from(i), 2.0)).collect() };
    let mut goal = PoseStamped::default();
    goal.pose.position.x = 50.0;
    let mut goal_accepted = false;
    let mut pending_goal = None;
    let beams = 360;
    let inc = std::f32::consts::TAU / beams as f32;
    let mut round_trip = Vec::new();
    let warm = 20;
    let start = Instant::now();
    let mut k = 0usize;
    while round_trip.len() < n {
        if start.elapsed() > Duration::from_secs(120) {
            bail!("bench --ros2: only {} of {n} commands came back in 120 s", round_trip.len());
        }
        let t = 0.1 * (k + 1) as f64;
        k += 1;
        match &action {
            None => {
                let _ = goal_pub.publish(goal.clone());
            }
            Some(client) => {
                let mut tf = map_to_odom.clone();
                tf.header.stamp = Time::from_secs(t);
                let _ = tf_pub.publish(TFMessage { transforms: vec![tf] });
                // Until the node has the goal: send it (again), as a client waiting for the
                // server would.
                if !goal_accepted {
                    if let Some(req) = pending_goal
                        && let Ok(Some(r)) = client.receive_goal_response(req)
                    {
                        goal_accepted = r.accepted;
                    }
                    if !goal_accepted && k % 5 == 1 {
                        pending_goal = client.send_goal(FollowPathGoal { path: path.clone(), controller_id: "FollowPath".into(), ..Default::default() }).ok().map(|(r, _)| r);
                    }
                }
            }
        }
        for (j, p) in n_pubs.iter().enumerate() {
            let _ = p.publish(odom(frame, 1.0 + j as f64, 2.0, 0.5, t));
        }
        let _ = odom_pub.publish(odom(frame, 0.01 * k as f64, 0.0, 0.0, t));
        // Let the odometry land first: the node acts on the scan once its odometry is there.
        std::thread::sleep(Duration::from_millis(2));
        let scan = LaserScan {
            header: Header { stamp: Time::from_secs(t), frame_id: "base_scan".into() },
            angle_min: -std::f32::consts::PI,
            angle_max: std::f32::consts::PI - inc,
            angle_increment: inc,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 12.0,
            ranges: (0..beams).map(|b| 2.0 + (b as f32 * 0.1).sin()).collect(),
            ..Default::default()
        };
        while take() {}
        let sent = Instant::now();
        scan_pub.publish(scan).map_err(|e| anyhow::anyhow!("scan: {e:?}"))?;
        let mut got = false;
        while sent.elapsed() < Duration::from_millis(500) && !got {
            poll.poll(&mut events, Some(Duration::from_millis(5))).context("poll")?;
            got = take();
        }
        if got && k > warm {
            round_trip.push(sent.elapsed().as_secs_f64() * 1e6);
        }
    }
    stop.store(true, Ordering::Relaxed);
    let summary = worker.join().map_err(|_| anyhow::anyhow!("the drive node's thread panicked"))??;
    let inside: Vec<f64> = summary.answer_us.iter().copied().skip(warm).collect();
    Ok((inside, round_trip))
}
